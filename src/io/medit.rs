//! Medit `.mesh` (ASCII, `MeshVersionFormatted 2`: double precision): writer and reader.
//!
//! Triangle meshes are written in `Dimension 2` (two coordinates per vertex), tetrahedral
//! meshes in `Dimension 3`. Vertices carry reference 0; every element carries its cell tag
//! as reference, and the boundary facets follow as `Edges` (2D) or `Triangles` (3D) with their
//! boundary tag as reference. Indices are 1-based.
//!
//! This file also holds the small ASCII formatting buffer shared by the text writers
//! (`Text`, used by `msh`, `ply`, `vtk` and `inp` too).

use std::io::{self, Write};

use glam::DVec3;

use super::cells::{Cursor, MeshData, finite_point, one_based};
use crate::mesh::Mesh;

/// Writes `mesh` as a Medit mesh: `Triangles` for N = 3, `Tetrahedra` for N = 4.
pub fn write<const N: usize>(w: &mut dyn Write, mesh: &Mesh<N>) -> io::Result<()> {
    check_mesh(mesh)?;
    let dim = N - 1;
    let mut out = Text::new(w);
    out.str("MeshVersionFormatted 2\n\nDimension ")
        .uint(dim as u64)
        .str("\n\nVertices\n")
        .uint(mesh.vertices.len() as u64);
    out.end_line()?;
    for v in &mesh.vertices {
        out.float(v.x).space().float(v.y);
        if dim == 3 {
            out.space().float(v.z);
        }
        out.str(" 0");
        out.end_line()?;
    }
    let (cells, facets) = if N == 3 {
        ("Triangles", "Edges")
    } else {
        ("Tetrahedra", "Triangles")
    };
    let section = |out: &mut Text,
                   name: &str,
                   count: usize,
                   items: &mut dyn Iterator<Item = (&[u32], u32)>|
     -> io::Result<()> {
        out.str("\n").str(name).str("\n").uint(count as u64);
        out.end_line()?;
        for (nodes, tag) in items {
            for &v in nodes {
                out.uint(v as u64 + 1).space();
            }
            out.uint(tag as u64);
            out.end_line()?;
        }
        Ok(())
    };
    let mut elements = mesh.elements.iter().map(|e| &e[..]).zip(mesh.cell_tags());
    section(&mut out, cells, mesh.elements.len(), &mut elements)?;
    if mesh.facet_count() > 0 {
        section(&mut out, facets, mesh.facet_count(), &mut mesh.facets())?;
    }
    out.str("\nEnd\n");
    out.finish()
}

/// Values per entry of the Medit sections the reader skips.
const SKIPPED: [(&str, usize); 12] = [
    ("Corners", 1),
    ("Ridges", 1),
    ("RequiredVertices", 1),
    ("RequiredEdges", 1),
    ("RequiredTriangles", 1),
    ("Quadrilaterals", 5),
    ("Hexahedra", 9),
    ("Prisms", 7),
    ("Normals", 3),
    ("Tangents", 3),
    ("NormalAtVertices", 2),
    ("TangentAtEdges", 3),
];

/// Reads an ASCII Medit mesh: vertices, edges, triangles and tetrahedra with their references.
pub fn read(bytes: &[u8]) -> Result<MeshData, String> {
    let mut c = Cursor::new(bytes);
    let mut data = MeshData::default();
    let mut dim = 0usize;
    let limit = bytes.len();
    let mut nodes: Vec<u32> = Vec::new();
    while let Some(keyword) = c.token() {
        if keyword.starts_with('#') {
            c.next_line();
            continue;
        }
        match keyword {
            "MeshVersionFormatted" => {
                c.parse::<u32>("the version")?;
            }
            "Dimension" => {
                dim = c.parse("the dimension")?;
                if dim != 2 && dim != 3 {
                    return Err(c.error(format!("dimension {dim} (expected 2 or 3)")));
                }
            }
            "Vertices" => {
                if dim == 0 {
                    return Err(c.error("Vertices before Dimension"));
                }
                let n = c.count("the number of vertices", limit)?;
                for _ in 0..n {
                    let mut p = DVec3::ZERO;
                    for k in 0..dim {
                        p[k] = c.parse("a coordinate")?;
                    }
                    c.parse::<i64>("a vertex reference")?;
                    data.points.push(finite_point(p, &c)?);
                }
            }
            "Edges" | "Triangles" | "Tetrahedra" => {
                let per = match keyword {
                    "Edges" => 2,
                    "Triangles" => 3,
                    _ => 4,
                };
                let n = c.count(&format!("the number of {}", keyword.to_lowercase()), limit)?;
                for _ in 0..n {
                    nodes.clear();
                    for _ in 0..per {
                        let v: u64 = c.parse("a vertex number")?;
                        nodes.push(one_based(v, &c)?);
                    }
                    let tag: i64 = c.parse("a reference")?;
                    data.push(per, &nodes, &[tag.unsigned_abs() as u32]);
                }
            }
            "End" => break,
            other => {
                let Some(&(_, per)) = SKIPPED.iter().find(|(name, _)| *name == other) else {
                    return Err(c.error(format!("unknown section '{other}'")));
                };
                let n = c.count("an entry count", limit)?;
                for _ in 0..n * per {
                    c.parse::<f64>("a value")?;
                }
            }
        }
    }
    if data.points.is_empty() {
        return Err("no Vertices section: not a Medit mesh".into());
    }
    Ok(data)
}

/// Rejects meshes the writers cannot express: elements other than triangles (N = 3) and
/// tetrahedra (N = 4), a region count that differs from the element count, or an element
/// referring to a missing vertex.
pub(crate) fn check_mesh<const N: usize>(mesh: &Mesh<N>) -> io::Result<()> {
    if N != 3 && N != 4 {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("cannot write elements with {N} vertices (only triangles and tetrahedra)"),
        ));
    }
    if mesh.regions.len() != mesh.elements.len() {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!(
                "mesh has {} elements but {} region tags",
                mesh.elements.len(),
                mesh.regions.len()
            ),
        ));
    }
    let n = mesh.vertices.len();
    if let Some(i) = mesh
        .elements
        .iter()
        .position(|e| e.iter().any(|&v| v as usize >= n))
    {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("element {i} refers to a vertex beyond the {n} vertices"),
        ));
    }
    Ok(())
}

/// Buffer size at which [`Text`] hands its content to the writer.
const FLUSH_AT: usize = 1 << 16;

/// ASCII output formatted into one reused buffer, passed to the writer in large chunks:
/// no allocation per line, integers formatted by hand, floats in Rust's shortest
/// round-trip form (`1.0`, `0.1`, `1e-7`).
pub(crate) struct Text<'w> {
    out: &'w mut dyn Write,
    buf: Vec<u8>,
}

impl<'w> Text<'w> {
    pub(crate) fn new(out: &'w mut dyn Write) -> Self {
        Text {
            out,
            buf: Vec::with_capacity(FLUSH_AT + 4096),
        }
    }

    pub(crate) fn str(&mut self, s: &str) -> &mut Self {
        self.buf.extend_from_slice(s.as_bytes());
        self
    }

    pub(crate) fn space(&mut self) -> &mut Self {
        self.buf.push(b' ');
        self
    }

    pub(crate) fn uint(&mut self, mut v: u64) -> &mut Self {
        let mut digits = [0u8; 20];
        let mut i = digits.len();
        loop {
            i -= 1;
            digits[i] = b'0' + (v % 10) as u8;
            v /= 10;
            if v == 0 {
                break;
            }
        }
        self.buf.extend_from_slice(&digits[i..]);
        self
    }

    pub(crate) fn float(&mut self, v: f64) -> &mut Self {
        // Debug is the shortest representation that reads back exactly, with an exponent
        // for very large or small magnitudes (Display would spell out every zero).
        // Writing into a Vec cannot fail.
        let _ = write!(self.buf, "{v:?}");
        self
    }

    /// Appends raw bytes (binary formats).
    pub(crate) fn raw(&mut self, bytes: &[u8]) -> &mut Self {
        self.buf.extend_from_slice(bytes);
        self
    }

    /// Passes the buffer on once it is large.
    pub(crate) fn spill(&mut self) -> io::Result<()> {
        if self.buf.len() >= FLUSH_AT {
            self.out.write_all(&self.buf)?;
            self.buf.clear();
        }
        Ok(())
    }

    /// Ends the line and passes the buffer on once it is large.
    pub(crate) fn end_line(&mut self) -> io::Result<()> {
        self.buf.push(b'\n');
        self.spill()
    }

    /// Writes what is left and flushes the writer.
    pub(crate) fn finish(mut self) -> io::Result<()> {
        self.out.write_all(&self.buf)?;
        self.buf.clear();
        self.out.flush()
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::mesh::{Region, TetMesh, TriMesh};
    use glam::DVec3;

    /// Two counter-clockwise triangles of the unit square, one per region.
    pub(crate) fn two_triangles() -> TriMesh {
        TriMesh {
            vertices: vec![
                DVec3::new(0.0, 0.0, 0.0),
                DVec3::new(1.0, 0.0, 0.0),
                DVec3::new(1.0, 1.0, 0.0),
                DVec3::new(0.0, 1.0, 0.0),
            ],
            elements: vec![[0, 1, 2], [0, 2, 3]],
            regions: vec![Region::Interior, Region::Exterior],
            ..Default::default()
        }
    }

    /// Two positively oriented tetrahedra sharing the face (0, 1, 2), one per region.
    pub(crate) fn two_tets() -> TetMesh {
        TetMesh {
            vertices: vec![
                DVec3::new(0.0, 0.0, 0.0),
                DVec3::new(1.0, 0.0, 0.0),
                DVec3::new(0.0, 1.0, 0.0),
                DVec3::new(0.0, 0.0, 1.0),
                DVec3::new(0.25, 0.25, -1.5e-7),
            ],
            elements: vec![[0, 1, 2, 3], [0, 2, 1, 4]],
            regions: vec![Region::Interior, Region::Exterior],
            ..Default::default()
        }
    }

    /// The tetrahedra of `data`, which must hold a tetrahedral mesh.
    pub(crate) fn tets_of(data: crate::io::MeshData) -> TetMesh {
        match data.into_mesh().unwrap() {
            crate::io::AnyMesh::Tet(mesh) => mesh,
            crate::io::AnyMesh::Tri(_) => panic!("expected tetrahedra"),
        }
    }

    /// The triangles of `data`, which must hold a triangle mesh.
    pub(crate) fn tris_of(data: crate::io::MeshData) -> TriMesh {
        match data.into_mesh().unwrap() {
            crate::io::AnyMesh::Tri(mesh) => mesh,
            crate::io::AnyMesh::Tet(_) => panic!("expected triangles"),
        }
    }

    /// Asserts that `back` has the vertices, cells and facets of `mesh` (names aside).
    pub(crate) fn assert_same_cells<const N: usize>(back: &Mesh<N>, mesh: &Mesh<N>) {
        assert_eq!(back.vertices, mesh.vertices);
        assert_eq!(back.elements, mesh.elements);
        assert_eq!(back.regions, mesh.regions);
        assert_eq!(back.boundary.indices, mesh.boundary.indices);
        assert_eq!(back.boundary.tags, mesh.boundary.tags);
    }

    /// [`two_tets`] with two boundary facets: one on the interface, one on the box.
    pub(crate) fn tagged_tets() -> TetMesh {
        TetMesh {
            boundary: crate::mesh::BoundaryFacets {
                indices: vec![0, 1, 3, 0, 3, 2],
                tags: vec![1, 2],
                names: crate::mesh::BoundaryFacets::names_for(1),
            },
            ..two_tets()
        }
    }

    fn to_string<const N: usize>(mesh: &Mesh<N>) -> String {
        let mut bytes = Vec::new();
        write(&mut bytes, mesh).unwrap();
        String::from_utf8(bytes).unwrap()
    }

    #[test]
    fn text_formats_numbers() {
        let mut bytes = Vec::new();
        let mut t = Text::new(&mut bytes);
        t.uint(0)
            .space()
            .uint(u64::MAX)
            .space()
            .float(1.0)
            .space()
            .float(-0.1);
        t.space().float(1e-300).space().float(2.5e20);
        t.end_line().unwrap();
        t.finish().unwrap();
        assert_eq!(
            String::from_utf8(bytes).unwrap(),
            "0 18446744073709551615 1.0 -0.1 1e-300 2.5e20\n"
        );
    }

    #[test]
    fn text_flushes_large_output() {
        let mut bytes = Vec::new();
        let mut t = Text::new(&mut bytes);
        for i in 0..100_000u64 {
            t.uint(i);
            t.end_line().unwrap();
        }
        t.finish().unwrap();
        let text = String::from_utf8(bytes).unwrap();
        assert_eq!(text.lines().count(), 100_000);
        assert_eq!(text.lines().last(), Some("99999"));
    }

    #[test]
    fn reads_back_with_facets() {
        let mesh = tagged_tets();
        let text = to_string(&mesh);
        assert!(text.contains("\nTriangles\n2\n1 2 4 1\n1 4 3 2\n"));
        assert_same_cells(&tets_of(read(text.as_bytes()).unwrap()), &mesh);
        let back = tris_of(read(to_string(&two_triangles()).as_bytes()).unwrap());
        assert_eq!(back, two_triangles());
        for (text, expected) in [
            ("Vertices 1 0 0 0", "before Dimension"),
            ("Dimension 4", "dimension 4"),
            ("Dimension 2 Vertices 2 0 0 0", "ends where a coordinate"),
            (
                "Dimension 2 Vertices 1 0 0 0 Triangles 1 1 2 0 1",
                "vertex number 0",
            ),
            (
                "Dimension 2 Vertices 1 0 0 0 Bogus 1",
                "unknown section 'Bogus'",
            ),
            ("Dimension 2 Vertices 1 nan 0 0", "not finite"),
            ("Dimension 2 End", "no Vertices"),
        ] {
            let error = read(text.as_bytes()).unwrap_err();
            assert!(error.contains(expected), "{expected}: {error}");
        }
    }

    #[test]
    fn triangles_in_dimension_2() {
        let text = to_string(&two_triangles());
        let lines: Vec<&str> = text.lines().filter(|l| !l.is_empty()).collect();
        assert_eq!(
            lines,
            vec![
                "MeshVersionFormatted 2",
                "Dimension 2",
                "Vertices",
                "4",
                "0.0 0.0 0",
                "1.0 0.0 0",
                "1.0 1.0 0",
                "0.0 1.0 0",
                "Triangles",
                "2",
                "1 2 3 1",
                "1 3 4 2",
                "End",
            ]
        );
    }

    #[test]
    fn tetrahedra_in_dimension_3() {
        let text = to_string(&two_tets());
        let lines: Vec<&str> = text.lines().filter(|l| !l.is_empty()).collect();
        assert_eq!(lines[1], "Dimension 3");
        assert_eq!(lines[3], "5");
        assert_eq!(lines[8], "0.25 0.25 -1.5e-7 0");
        assert_eq!(
            &lines[9..],
            ["Tetrahedra", "2", "1 2 3 4 1", "1 3 2 5 2", "End"]
        );
    }

    #[test]
    fn inconsistent_meshes_are_refused() {
        let mut mesh = two_triangles();
        mesh.regions.pop();
        assert!(write(&mut Vec::new(), &mesh).is_err());
        let mut mesh = two_triangles();
        mesh.elements[1][2] = 4;
        assert!(write(&mut Vec::new(), &mesh).is_err());
        let segments: Mesh<2> = Mesh::default();
        assert!(write(&mut Vec::new(), &segments).is_err());
    }

    /// A grid of `n`×`n` squares split into counter-clockwise triangles, interior inside
    /// the disk of radius n/3 around the center.
    pub(crate) fn grid_triangles(n: u32) -> TriMesh {
        let mut mesh = TriMesh::default();
        for j in 0..=n {
            for i in 0..=n {
                mesh.vertices.push(DVec3::new(i as f64, j as f64, 0.0));
            }
        }
        let id = |i: u32, j: u32| j * (n + 1) + i;
        let center = n as f64 / 2.0;
        for j in 0..n {
            for i in 0..n {
                let inside =
                    (i as f64 + 0.5 - center).hypot(j as f64 + 0.5 - center) < n as f64 / 3.0;
                let region = if inside {
                    Region::Interior
                } else {
                    Region::Exterior
                };
                mesh.elements
                    .push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                mesh.elements
                    .push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
                mesh.regions.extend([region, region]);
            }
        }
        mesh
    }

    /// A grid of `n`³ cubes, each split into 6 positively oriented tetrahedra around its
    /// main diagonal, interior inside the ball of radius n/3 around the center.
    pub(crate) fn grid_tets(n: u32) -> TetMesh {
        let mut mesh = TetMesh::default();
        for k in 0..=n {
            for j in 0..=n {
                for i in 0..=n {
                    mesh.vertices.push(DVec3::new(i as f64, j as f64, k as f64));
                }
            }
        }
        let id = |p: [u32; 3]| (p[2] * (n + 1) + p[1]) * (n + 1) + p[0];
        let center = DVec3::splat(n as f64 / 2.0);
        let axes = [
            [0, 1, 2],
            [0, 2, 1],
            [1, 0, 2],
            [1, 2, 0],
            [2, 0, 1],
            [2, 1, 0],
        ];
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    let inside = (DVec3::new(i as f64, j as f64, k as f64) + 0.5).distance(center)
                        < n as f64 / 3.0;
                    let region = if inside {
                        Region::Interior
                    } else {
                        Region::Exterior
                    };
                    for order in axes {
                        let mut p = [i, j, k];
                        let mut tet = [id(p); 4];
                        for (step, &axis) in order.iter().enumerate() {
                            p[axis] += 1;
                            tet[step + 1] = id(p);
                        }
                        let v = |t: usize| mesh.vertices[tet[t] as usize];
                        if (v(1) - v(0)).cross(v(2) - v(0)).dot(v(3) - v(0)) < 0.0 {
                            tet.swap(2, 3);
                        }
                        mesh.elements.push(tet);
                        mesh.regions.push(region);
                    }
                }
            }
        }
        mesh
    }

    /// Writes the sample meshes to /tmp/dcmesh_io_samples in every format of this crate
    /// except OBJ, for `python3 tests/meshio_check.py /tmp/dcmesh_io_samples/*`
    /// (run with `cargo test --lib io::medit -- --ignored`).
    #[test]
    #[ignore]
    fn write_sample_files() {
        let dir = std::path::Path::new("/tmp/dcmesh_io_samples");
        std::fs::create_dir_all(dir).unwrap();
        for ext in ["vtu", "msh", "mesh", "ply"] {
            let file = |name: &str| dir.join(format!("{name}.{ext}"));
            crate::io::write_mesh(&file("two_triangles"), &two_triangles()).unwrap();
            crate::io::write_mesh(&file("two_tets"), &two_tets()).unwrap();
            crate::io::write_mesh(&file("grid_triangles"), &grid_triangles(40)).unwrap();
            crate::io::write_mesh(&file("grid_tets"), &grid_tets(12)).unwrap();
        }
    }

    /// Times every writer on about 3 million tetrahedra (`-- --ignored --nocapture`).
    #[test]
    #[ignore]
    fn write_speed() {
        let tets = grid_tets(80);
        let tris = grid_triangles(1200);
        type Writer<const N: usize> = fn(&mut dyn Write, &Mesh<N>) -> io::Result<()>;
        let formats: [(&str, Writer<4>, Writer<3>); 4] = [
            ("vtu", super::super::vtu::write, super::super::vtu::write),
            (
                "msh",
                |w, m| super::super::msh::write(w, m, false),
                |w, m| super::super::msh::write(w, m, false),
            ),
            ("mesh", write, write),
            ("ply", super::super::ply::write, super::super::ply::write),
        ];
        for (name, tet_writer, tri_writer) in formats {
            let mut sink = io::BufWriter::with_capacity(1 << 20, io::sink());
            let start = std::time::Instant::now();
            tet_writer(&mut sink, &tets).unwrap();
            let tet_time = start.elapsed();
            let start = std::time::Instant::now();
            tri_writer(&mut sink, &tris).unwrap();
            eprintln!(
                "{name}: {} tets in {tet_time:?}, {} triangles in {:?}",
                tets.len(),
                tris.len(),
                start.elapsed()
            );
        }
    }
}
