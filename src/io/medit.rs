//! Medit `.mesh` writer (ASCII, `MeshVersionFormatted 2`: double precision).
//!
//! Triangle meshes are written in `Dimension 2` (two coordinates per vertex), tetrahedral
//! meshes in `Dimension 3`. Vertices carry reference 0; every element carries its region tag
//! (1 interior, 2 exterior) as reference. Indices are 1-based.
//!
//! This file also holds the small ASCII formatting buffer shared by the text writers
//! ([`Text`], used by `msh` and `ply` too).

use std::io::{self, Write};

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
    out.str(if N == 3 {
        "\nTriangles\n"
    } else {
        "\nTetrahedra\n"
    })
    .uint(mesh.elements.len() as u64);
    out.end_line()?;
    for (element, region) in mesh.elements.iter().zip(&mesh.regions) {
        for &v in element {
            out.uint(v as u64 + 1).space();
        }
        out.uint(region.tag() as u64);
        out.end_line()?;
    }
    out.str("\nEnd\n");
    out.finish()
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

    /// Ends the line and passes the buffer on once it is large.
    pub(crate) fn end_line(&mut self) -> io::Result<()> {
        self.buf.push(b'\n');
        if self.buf.len() >= FLUSH_AT {
            self.out.write_all(&self.buf)?;
            self.buf.clear();
        }
        Ok(())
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
            ("msh", super::super::msh::write, super::super::msh::write),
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
