//! Wavefront OBJ: surfaces in (through `tobj`), meshes out as triangle groups.

use std::collections::HashMap;
use std::io::{self, BufRead, BufReader, Read, Write};
use std::path::Path;

use glam::DVec3;

use crate::error::{Error, Result};
use crate::geometry::surface::Surface;
use crate::mesh::{Mesh, Region};

/// A reader that counts the lines handed out, to tell where `tobj` stopped.
struct CountingReader<R> {
    inner: R,
    lines: usize,
}

impl<R: BufRead> Read for CountingReader<R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        self.inner.read(buf)
    }
}

impl<R: BufRead> BufRead for CountingReader<R> {
    fn fill_buf(&mut self) -> io::Result<&[u8]> {
        self.inner.fill_buf()
    }

    fn consume(&mut self, amount: usize) {
        self.inner.consume(amount)
    }

    fn read_line(&mut self, buf: &mut String) -> io::Result<usize> {
        self.lines += 1;
        self.inner.read_line(buf)
    }
}

/// Reads the triangles of every object and group of an OBJ file (polygons are
/// triangulated; points, lines, normals, texture coordinates and materials are ignored).
/// Vertices that `tobj` duplicates per object or per normal/texture index are welded
/// back when their coordinates are identical.
pub fn read(path: &Path) -> Result<Surface> {
    let file = std::fs::File::open(path).map_err(|source| Error::Io {
        path: path.to_owned(),
        source,
    })?;
    let mut reader = CountingReader {
        inner: BufReader::new(file),
        lines: 0,
    };
    // The update keeps this compiling whatever tobj features are enabled.
    #[allow(clippy::needless_update)]
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    // Materials are not needed: skip the .mtl files.
    let loaded = tobj::load_obj_buf(&mut reader, &options, |_| {
        Err(tobj::LoadError::OpenFileFailed)
    });
    let models = match loaded {
        Ok((models, _)) => models,
        Err(error) => {
            return Err(Error::Parse {
                path: path.to_owned(),
                message: describe(path, error, reader.lines),
            });
        }
    };
    let mut surface = Surface::default();
    let mut seen: HashMap<[u64; 3], u32> = HashMap::new();
    for model in &models {
        let mesh = &model.mesh;
        let n = mesh.positions.len() / 3;
        let mut remap = Vec::with_capacity(n);
        for p in mesh.positions.chunks_exact(3) {
            let p = DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64);
            let key = [p.x, p.y, p.z].map(|c| if c == 0.0 { 0 } else { c.to_bits() });
            let vertices = &mut surface.vertices;
            remap.push(*seen.entry(key).or_insert_with(|| {
                vertices.push(p);
                (vertices.len() - 1) as u32
            }));
        }
        for t in mesh.indices.chunks_exact(3) {
            let mut triangle = [0u32; 3];
            for (slot, &i) in triangle.iter_mut().zip(t) {
                *slot = *remap.get(i as usize).ok_or_else(|| Error::Parse {
                    path: path.to_owned(),
                    message: format!("object '{}' refers to a missing vertex", model.name),
                })?;
            }
            surface.triangles.push(triangle);
        }
    }
    Ok(surface)
}

/// A message for a `tobj` error, with the line where it happened when it can be told.
fn describe(path: &Path, error: tobj::LoadError, line: usize) -> String {
    use tobj::LoadError::*;
    match error {
        FaceVertexOutOfBounds
        | FaceTexCoordOutOfBounds
        | FaceNormalOutOfBounds
        | FaceColorOutOfBounds => {
            // tobj checks indices when a group ends: find the face ourselves.
            if let Some(message) = std::fs::read(path)
                .ok()
                .and_then(|bytes| find_bad_face(&String::from_utf8_lossy(&bytes)))
            {
                return message;
            }
            format!("{error} (in the group ending at line {line})")
        }
        ReadError => format!("line {line}: cannot read the line (is the file UTF-8 text?)"),
        _ => format!("line {line}: {error}"),
    }
}

/// The first face referring to a vertex (or normal, texture coordinate) that the file
/// does not define.
fn find_bad_face(text: &str) -> Option<String> {
    let mut totals = [0i64; 3];
    for line in text.lines() {
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => totals[0] += 1,
            Some("vt") => totals[1] += 1,
            Some("vn") => totals[2] += 1,
            _ => {}
        }
    }
    let mut seen = [0i64; 3];
    let names = ["vertex", "texture coordinate", "normal"];
    let plurals = ["vertices", "texture coordinates", "normals"];
    for (number, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => seen[0] += 1,
            Some("vt") => seen[1] += 1,
            Some("vn") => seen[2] += 1,
            Some("f") => {
                for word in words {
                    for (k, part) in word.split('/').enumerate().take(3) {
                        let Ok(i) = part.parse::<i64>() else {
                            continue;
                        };
                        // Negative indices count back from the current position.
                        let bad = if i > 0 {
                            i > totals[k]
                        } else {
                            i == 0 || -i > seen[k]
                        };
                        if bad {
                            return Some(format!(
                                "line {}: the face refers to {} {i}, but the file has {} {}",
                                number + 1,
                                names[k],
                                totals[k],
                                plurals[k]
                            ));
                        }
                    }
                }
            }
            _ => {}
        }
    }
    None
}

/// Outward faces of a positively oriented tetrahedron `[a, b, c, d]`.
const TET_FACES: [[usize; 3]; 4] = [[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]];

/// The faces of the tetrahedra of `region` that belong to only one of them (the boundary
/// of the region), oriented outward, in element order.
fn region_boundary<const N: usize>(mesh: &Mesh<N>, region: Region) -> Vec<[u32; 3]> {
    let key = |mut f: [u32; 3]| {
        f.sort_unstable();
        f
    };
    let oriented = |e: &[u32; N]| -> [u32; 4] {
        let [a, b, c, d] = [e[0], e[1], e[2], e[3]];
        let p = [a, b, c, d].map(|v| mesh.vertices[v as usize]);
        let volume = (p[1] - p[0]).dot((p[2] - p[0]).cross(p[3] - p[0]));
        if volume < 0.0 {
            [a, c, b, d]
        } else {
            [a, b, c, d]
        }
    };
    let mut count: HashMap<[u32; 3], u32> = HashMap::new();
    let tets = || {
        mesh.elements
            .iter()
            .zip(&mesh.regions)
            .filter(|(_, r)| **r == region)
            .map(|(e, _)| oriented(e))
    };
    for t in tets() {
        for f in TET_FACES {
            *count.entry(key(f.map(|k| t[k]))).or_default() += 1;
        }
    }
    let mut faces = Vec::new();
    for t in tets() {
        for f in TET_FACES {
            let face = f.map(|k| t[k]);
            if count[&key(face)] == 1 {
                faces.push(face);
            }
        }
    }
    faces
}

/// Writes `mesh` as OBJ: `v x y z` lines, then the faces (1-based) in the groups
/// `interior` and `exterior`. Triangle meshes are written whole; tetrahedral meshes as the
/// boundary of each region (faces in exactly one tetrahedron of the region, outward
/// oriented), so a face between the regions appears once in each group. Only the vertices
/// of the written faces are written.
pub fn write<const N: usize>(w: &mut dyn Write, mesh: &Mesh<N>) -> std::io::Result<()> {
    super::medit::check_mesh(mesh)?;

    let mut groups: Vec<(Region, Vec<[u32; 3]>)> = Vec::new();
    for region in [Region::Interior, Region::Exterior] {
        let faces = if N == 3 {
            mesh.elements
                .iter()
                .zip(&mesh.regions)
                .filter(|(_, r)| **r == region)
                .map(|(e, _)| [e[0], e[1], e[2]])
                .collect()
        } else {
            region_boundary(mesh, region)
        };
        groups.push((region, faces));
    }
    // Keep only the vertices of the faces, in order of first use.
    let mut new_index = vec![u32::MAX; mesh.vertices.len()];
    let mut used = Vec::new();
    for (_, faces) in &mut groups {
        for face in faces.iter_mut() {
            for v in face.iter_mut() {
                if new_index[*v as usize] == u32::MAX {
                    new_index[*v as usize] = used.len() as u32;
                    used.push(*v);
                }
                *v = new_index[*v as usize] + 1;
            }
        }
    }

    let what = if N == 3 {
        "triangles"
    } else {
        "boundary triangles of each region of a tetrahedral mesh"
    };
    writeln!(w, "# dcmesh: {what}")?;
    writeln!(
        w,
        "# {} vertices, {} faces",
        used.len(),
        groups.iter().map(|(_, f)| f.len()).sum::<usize>()
    )?;
    for &v in &used {
        let p = mesh.vertices[v as usize];
        writeln!(w, "v {} {} {}", p.x, p.y, p.z)?;
    }
    for (region, faces) in &groups {
        if faces.is_empty() {
            continue;
        }
        let name = match region {
            Region::Interior => "interior",
            Region::Exterior => "exterior",
        };
        writeln!(w, "g {name}")?;
        for [a, b, c] in faces {
            writeln!(w, "f {a} {b} {c}")?;
        }
    }
    w.flush()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{TetMesh, TriMesh};

    fn read_str(text: &str) -> Result<Surface> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("test.obj");
        std::fs::write(&path, text).unwrap();
        read(&path)
    }

    const CUBE: &str = "# a unit cube with normals, in two groups
mtllib missing.mtl
v 0 0 0
v 1 0 0
v 0 1 0
v 1 1 0
v 0 0 1
v 1 0 1
v 0 1 1
v 1 1 1
vn 0 0 1
g bottom_and_top
usemtl nothing
f 1//1 3//1 4//1 2//1
f 5//1 6//1 8//1 7//1
g sides
f 1 2 6 5
f 3 7 8 4
f -8 -4 -2 -6
f 2 4 8 6
l 1 2
";

    #[test]
    fn reads_quads_in_groups() {
        let s = read_str(CUBE).unwrap();
        assert_eq!(s.vertices.len(), 8);
        assert_eq!(s.triangles.len(), 12);
        s.validate().unwrap();
        assert!((s.signed_volume() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn malformed_files_name_the_line() {
        let e = |t: &str| read_str(t).unwrap_err().to_string();
        let m = e("v 0 0 0\nv 1 0 0\nv 0 x 0\nf 1 2 3\n");
        assert!(m.contains("line 3: position parse error"), "{m}");
        let m = e("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 4\n");
        assert!(
            m.contains("line 5: the face refers to vertex 4, but the file has 3 vertices"),
            "{m}"
        );
        let m = e("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 -4\n");
        assert!(m.contains("line 4: the face refers to vertex -4"), "{m}");
        let m = e("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n");
        assert!(m.contains("line 4: face parse error"), "{m}");
        let missing = read(Path::new("/nonexistent/dir/x.obj")).unwrap_err();
        assert!(matches!(missing, Error::Io { .. }));
    }

    #[test]
    fn writes_triangle_groups() {
        let mesh = TriMesh {
            vertices: vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::ONE],
            elements: vec![[0, 1, 2], [1, 3, 2]],
            regions: vec![Region::Interior, Region::Exterior],
            ..Default::default()
        };
        let mut out = Vec::new();
        write(&mut out, &mesh).unwrap();
        let text = String::from_utf8(out).unwrap();
        let body: Vec<&str> = text.lines().filter(|l| !l.starts_with('#')).collect();
        assert_eq!(
            body,
            [
                "v 0 0 0",
                "v 1 0 0",
                "v 0 1 0",
                "v 1 1 1",
                "g interior",
                "f 1 2 3",
                "g exterior",
                "f 2 4 3"
            ]
        );
    }

    #[test]
    fn writes_region_boundaries_of_tets() {
        // Two tetrahedra sharing the face (1, 2, 3): one interior, one exterior.
        let mesh = TetMesh {
            vertices: vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z, DVec3::ONE],
            elements: vec![[0, 1, 2, 3], [1, 2, 3, 4]],
            regions: vec![Region::Interior, Region::Exterior],
            ..Default::default()
        };
        let mut out = Vec::new();
        write(&mut out, &mesh).unwrap();
        let text = String::from_utf8(out).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.obj");
        std::fs::write(&path, &text).unwrap();
        let s = read(&path).unwrap();
        assert_eq!(s.triangles.len(), 8);
        assert_eq!(s.vertices.len(), 5);
        // Each group is a closed outward tetrahedron.
        let groups: Vec<&str> = text.split("g ").skip(1).collect();
        assert_eq!(groups.len(), 2);
        for (g, name) in groups.iter().zip(["interior", "exterior"]) {
            assert!(g.starts_with(name));
            let mut part = Surface {
                vertices: s.vertices.clone(),
                triangles: Vec::new(),
            };
            for line in g.lines().filter(|l| l.starts_with("f ")) {
                let v: Vec<u32> = line[2..]
                    .split(' ')
                    .map(|x| x.parse::<u32>().unwrap() - 1)
                    .collect();
                part.triangles.push([v[0], v[1], v[2]]);
            }
            assert_eq!(part.triangles.len(), 4);
            part.validate().unwrap();
            assert!(part.signed_volume() > 0.0, "{name}");
        }
        // A negatively given tetrahedron is reoriented.
        let flipped = TetMesh {
            elements: vec![[0, 2, 1, 3], [1, 2, 3, 4]],
            ..mesh.clone()
        };
        let mut again = Vec::new();
        write(&mut again, &flipped).unwrap();
        let again = String::from_utf8(again).unwrap();
        assert_eq!(again.lines().filter(|l| l.starts_with("f ")).count(), 8);
        let mut out = Vec::new();
        let bad = TetMesh {
            regions: vec![Region::Interior],
            ..mesh.clone()
        };
        assert!(write(&mut out, &bad).is_err());
    }
}
