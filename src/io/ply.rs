//! PLY: an ASCII writer of a triangle surface with a `region` tag per face, and a reader of
//! surfaces (ASCII or binary little/big endian, polygons split into fans) for `dcmesh tet`.
//!
//! Triangle meshes are written as they are (all vertices, every triangle). Tetrahedral meshes
//! are written as the boundary of each region ([`boundary_faces`]): a face between the
//! interior and the exterior appears twice, once per region, oriented outward from each.
//! Only the vertices of those faces are written.

use std::io::{self, Write};

use super::cells::Cursor;
use super::medit::{Text, check_mesh};
use crate::geometry::surface::Surface;
use crate::mesh::{Mesh, Region, TetMesh};

/// Writes `mesh` as ASCII PLY: `vertex` (double x y z) and `face` (`vertex_indices`,
/// `region` uchar) elements.
pub fn write<const N: usize>(w: &mut dyn Write, mesh: &Mesh<N>) -> io::Result<()> {
    check_mesh(mesh)?;
    if N == 3 {
        let faces = mesh
            .elements
            .iter()
            .zip(&mesh.regions)
            .map(|(e, &r)| ([e[0], e[1], e[2]], r));
        let all: Vec<u32> = (0..mesh.vertices.len() as u32).collect();
        return write_surface(w, mesh, &all, mesh.elements.len(), faces, "triangles");
    }

    let mut faces: Vec<([u32; 3], Region)> = Vec::new();
    for region in [Region::Interior, Region::Exterior] {
        let boundary = boundary_faces_of(&mesh.elements, &mesh.regions, region);
        faces.extend(boundary.into_iter().map(|f| (f, region)));
    }
    // Keep only the vertices of the faces, in order of first use.
    let mut new_index = vec![u32::MAX; mesh.vertices.len()];
    let mut used = Vec::new();
    for (face, _) in &mut faces {
        for v in face.iter_mut() {
            if new_index[*v as usize] == u32::MAX {
                new_index[*v as usize] = used.len() as u32;
                used.push(*v);
            }
            *v = new_index[*v as usize];
        }
    }
    write_surface(
        w,
        mesh,
        &used,
        faces.len(),
        faces.iter().copied(),
        "boundary triangles of each region of a tetrahedral mesh",
    )
}

/// Writes the vertices `used` of `mesh` (in that order) and `faces`, whose indices refer to
/// positions in `used`.
fn write_surface<const N: usize>(
    w: &mut dyn Write,
    mesh: &Mesh<N>,
    used: &[u32],
    face_count: usize,
    faces: impl Iterator<Item = ([u32; 3], Region)>,
    comment: &str,
) -> io::Result<()> {
    let mut out = Text::new(w);
    out.str("ply\nformat ascii 1.0\ncomment dcmesh: ")
        .str(comment);
    out.str("\nelement vertex ").uint(used.len() as u64);
    out.str("\nproperty double x\nproperty double y\nproperty double z\nelement face ");
    out.uint(face_count as u64);
    out.str("\nproperty list uchar int vertex_indices\nproperty uchar region\nend_header");
    out.end_line()?;
    for &v in used {
        let p = mesh.vertices[v as usize];
        out.float(p.x).space().float(p.y).space().float(p.z);
        out.end_line()?;
    }
    for (face, region) in faces {
        out.str("3");
        for v in face {
            out.space().uint(v as u64);
        }
        out.space().uint(region.tag() as u64);
        out.end_line()?;
    }
    out.finish()
}

/// The boundary of the tetrahedra of `mesh` in `region`: the faces that belong to exactly
/// one tetrahedron of that region, oriented outward (counter-clockwise seen from outside)
/// for positively oriented tetrahedra, in the order of their tetrahedra.
pub fn boundary_faces(mesh: &TetMesh, region: Region) -> Vec<[u32; 3]> {
    boundary_faces_of(&mesh.elements, &mesh.regions, region)
}

/// The outward faces of the tetrahedron `[a, b, c, d]`, the k-th opposite its k-th vertex.
const FACES: [[usize; 3]; 4] = [[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]];

/// [`boundary_faces`] for elements of `N` = 4 vertices (generic so that writers of
/// `Mesh<N>` can call it).
fn boundary_faces_of<const N: usize>(
    elements: &[[u32; N]],
    regions: &[Region],
    region: Region,
) -> Vec<[u32; 3]> {
    assert_eq!(N, 4, "boundary faces are defined for tetrahedra");
    assert!(
        elements.len() <= (u32::MAX / 4) as usize,
        "too many tetrahedra for boundary extraction"
    );
    let in_region = || {
        elements
            .iter()
            .zip(regions)
            .enumerate()
            .filter(move |(_, (_, r))| **r == region)
            .map(|(t, (element, _))| (t, element))
    };
    let sorted_face = |element: &[u32; N], face: &[usize; 3]| {
        let mut v = [element[face[0]], element[face[1]], element[face[2]]];
        v.sort_unstable();
        v
    };
    // Bucket the faces by their smallest vertex (a counting sort), then sort each small
    // bucket: the copies of a face end up next to each other.
    let vertex_count = in_region()
        .flat_map(|(_, element)| element.iter().copied())
        .max()
        .map_or(0, |v| v as usize + 1);
    let mut bucket_start = vec![0u32; vertex_count + 1];
    for (_, element) in in_region() {
        for face in &FACES {
            bucket_start[sorted_face(element, face)[0] as usize + 1] += 1;
        }
    }
    for v in 0..vertex_count {
        bucket_start[v + 1] += bucket_start[v];
    }
    // Within a bucket, a face is keyed by its two other vertices in the high 64 bits and
    // 4 × tet + face number in the low 32.
    let mut fill = bucket_start.clone();
    let mut keys = vec![0u128; bucket_start[vertex_count] as usize];
    for (t, element) in in_region() {
        for (k, face) in FACES.iter().enumerate() {
            let v = sorted_face(element, face);
            let at = &mut fill[v[0] as usize];
            keys[*at as usize] = (v[1] as u128) << 64 | (v[2] as u128) << 32 | (4 * t + k) as u128;
            *at += 1;
        }
    }
    drop(fill);
    let mut slots: Vec<u32> = Vec::new();
    for bucket in bucket_start.windows(2) {
        let keys = &mut keys[bucket[0] as usize..bucket[1] as usize];
        keys.sort_unstable();
        let mut i = 0;
        while i < keys.len() {
            let face = keys[i] >> 32;
            let mut j = i + 1;
            while j < keys.len() && keys[j] >> 32 == face {
                j += 1;
            }
            if j - i == 1 {
                slots.push(keys[i] as u32);
            }
            i = j;
        }
    }
    drop(keys);
    slots.sort_unstable();
    slots
        .into_iter()
        .map(|slot| {
            let element = &elements[slot as usize / 4];
            FACES[slot as usize % 4].map(|k| element[k])
        })
        .collect()
}

/// A PLY scalar type: its size in bytes and whether it is a float.
fn scalar(name: &str) -> Option<(usize, bool)> {
    Some(match name {
        "char" | "uchar" | "int8" | "uint8" => (1, false),
        "short" | "ushort" | "int16" | "uint16" => (2, false),
        "int" | "uint" | "int32" | "uint32" => (4, false),
        "float" | "float32" => (4, true),
        "double" | "float64" => (8, true),
        _ => return None,
    })
}

/// One property of an element: its name, value type, and for lists the count type.
struct Property {
    name: String,
    kind: &'static str,
    list: Option<&'static str>,
}

fn kind_name(name: &str) -> Option<&'static str> {
    const KINDS: [&str; 16] = [
        "char", "uchar", "int8", "uint8", "short", "ushort", "int16", "uint16", "int", "uint",
        "int32", "uint32", "float", "float32", "double", "float64",
    ];
    KINDS.iter().copied().find(|k| *k == name)
}

/// Reads one value of type `kind` as f64.
fn value(c: &mut Cursor, kind: &str, format: Format) -> Result<f64, String> {
    if format == Format::Ascii {
        return c.parse("a number");
    }
    let (size, float) = scalar(kind).expect("known kind");
    let bytes = c.take(size, "a binary value")?;
    let mut b = [0u8; 8];
    b[..size].copy_from_slice(bytes);
    if format == Format::BigEndian {
        b[..size].reverse();
    }
    let signed = !kind.starts_with('u');
    Ok(match (size, float) {
        (4, true) => f32::from_le_bytes(b[..4].try_into().unwrap()) as f64,
        (8, true) => f64::from_le_bytes(b),
        (1, _) if signed => b[0] as i8 as f64,
        (1, _) => b[0] as f64,
        (2, _) if signed => i16::from_le_bytes([b[0], b[1]]) as f64,
        (2, _) => u16::from_le_bytes([b[0], b[1]]) as f64,
        (4, _) if signed => i32::from_le_bytes(b[..4].try_into().unwrap()) as f64,
        _ => u32::from_le_bytes(b[..4].try_into().unwrap()) as f64,
    })
}

#[derive(Clone, Copy, PartialEq)]
enum Format {
    Ascii,
    LittleEndian,
    BigEndian,
}

/// Reads a PLY surface: the `vertex` element's x, y, z and the `face` element's vertex
/// index list; other elements and properties are skipped.
pub fn read(bytes: &[u8]) -> Result<Surface, String> {
    let mut c = Cursor::new(bytes);
    if c.rest_of_line() != "ply" {
        return Err("the file does not start with 'ply'".into());
    }
    let mut format = None;
    let mut elements: Vec<(String, usize, Vec<Property>)> = Vec::new();
    loop {
        if c.at_end() {
            return Err(c.error("the header has no end_header"));
        }
        let line = c.rest_of_line();
        let words: Vec<&str> = line.split_whitespace().collect();
        match words.as_slice() {
            ["format", f, _] => {
                format = Some(match *f {
                    "ascii" => Format::Ascii,
                    "binary_little_endian" => Format::LittleEndian,
                    "binary_big_endian" => Format::BigEndian,
                    other => return Err(c.error(format!("unknown format '{other}'"))),
                })
            }
            ["element", name, count] => {
                let count: usize = count
                    .parse()
                    .map_err(|_| c.error(format!("bad element count '{count}'")))?;
                let count = c.bounded(count, "the element count", bytes.len())?;
                elements.push((name.to_string(), count, Vec::new()));
            }
            ["property", "list", count, kind, name] => {
                let (Some(count), Some(kind)) = (kind_name(count), kind_name(kind)) else {
                    return Err(c.error(format!("unknown property type in '{line}'")));
                };
                let Some(element) = elements.last_mut() else {
                    return Err(c.error("a property before any element"));
                };
                element.2.push(Property {
                    name: name.to_string(),
                    kind,
                    list: Some(count),
                });
            }
            ["property", kind, name] => {
                let Some(kind) = kind_name(kind) else {
                    return Err(c.error(format!("unknown property type '{kind}'")));
                };
                let Some(element) = elements.last_mut() else {
                    return Err(c.error("a property before any element"));
                };
                element.2.push(Property {
                    name: name.to_string(),
                    kind,
                    list: None,
                });
            }
            ["end_header"] => break,
            ["comment", ..] | ["obj_info", ..] | [] => {}
            _ => return Err(c.error(format!("unexpected header line '{line}'"))),
        }
    }
    let format = format.ok_or_else(|| "the header has no format line".to_string())?;
    let mut vertices = Vec::new();
    let mut triangles = Vec::new();
    let mut polygon: Vec<u32> = Vec::new();
    for (name, count, properties) in &elements {
        for _ in 0..*count {
            let mut p = glam::DVec3::ZERO;
            for property in properties {
                if let Some(count_kind) = property.list {
                    let n = value(&mut c, count_kind, format)? as usize;
                    let n = c.bounded(n, "a list length", bytes.len())?;
                    polygon.clear();
                    for _ in 0..n {
                        let v = value(&mut c, property.kind, format)?;
                        if !(v >= 0.0 && v < u32::MAX as f64) {
                            return Err(c.error(format!("vertex index {v} is out of range")));
                        }
                        polygon.push(v as u32);
                    }
                    let is_faces = name == "face"
                        && (property.name == "vertex_indices" || property.name == "vertex_index");
                    if is_faces {
                        if n < 3 {
                            return Err(c.error(format!("a face with {n} vertices")));
                        }
                        for k in 1..n - 1 {
                            triangles.push([polygon[0], polygon[k], polygon[k + 1]]);
                        }
                    }
                } else {
                    let v = value(&mut c, property.kind, format)?;
                    if name == "vertex" {
                        match property.name.as_str() {
                            "x" => p.x = v,
                            "y" => p.y = v,
                            "z" => p.z = v,
                            _ => {}
                        }
                    }
                }
            }
            if name == "vertex" {
                vertices.push(p);
            }
        }
    }
    if let Some(bad) = triangles
        .iter()
        .flatten()
        .find(|&&v| v as usize >= vertices.len())
    {
        return Err(format!(
            "a face refers to vertex {bad} but there are {} vertices",
            vertices.len()
        ));
    }
    if triangles.is_empty() {
        return Err("the file has no faces".into());
    }
    Ok(Surface::new(vertices, triangles))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::medit::tests::{grid_tets, two_tets, two_triangles};

    fn to_string<const N: usize>(mesh: &Mesh<N>) -> String {
        let mut bytes = Vec::new();
        write(&mut bytes, mesh).unwrap();
        String::from_utf8(bytes).unwrap()
    }

    fn body(text: &str) -> Vec<&str> {
        let lines: Vec<&str> = text.lines().collect();
        let end = lines.iter().position(|l| *l == "end_header").unwrap();
        lines[end + 1..].to_vec()
    }

    #[test]
    fn triangles() {
        let text = to_string(&two_triangles());
        assert!(text.starts_with("ply\nformat ascii 1.0\n"));
        assert!(text.contains("\nelement vertex 4\n"));
        assert!(text.contains("\nelement face 2\nproperty list uchar int vertex_indices\nproperty uchar region\nend_header\n"));
        let body = body(&text);
        assert_eq!(body.len(), 6);
        assert_eq!(body[2], "1.0 1.0 0.0");
        assert_eq!(&body[4..], ["3 0 1 2 1", "3 0 2 3 2"]);
    }

    #[test]
    fn tetrahedra_give_region_boundaries() {
        let text = to_string(&two_tets());
        assert!(text.contains("\nelement vertex 5\n"));
        assert!(text.contains("\nelement face 8\n"));
        let body = body(&text);
        assert_eq!(body.len(), 13);
        assert_eq!(body[5..].iter().filter(|l| l.ends_with(" 1")).count(), 4);
        assert_eq!(body[5..].iter().filter(|l| l.ends_with(" 2")).count(), 4);
    }

    fn signed_volume_of_boundary(mesh: &TetMesh, faces: &[[u32; 3]]) -> f64 {
        faces
            .iter()
            .map(|f| {
                let [a, b, c] = f.map(|v| mesh.vertices[v as usize]);
                a.dot(b.cross(c)) / 6.0
            })
            .sum()
    }

    #[test]
    fn boundary_is_closed_and_outward() {
        let mesh = two_tets();
        let inner = boundary_faces(&mesh, Region::Interior);
        assert_eq!(inner, vec![[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]]);
        assert!((signed_volume_of_boundary(&mesh, &inner) - 1.0 / 6.0).abs() < 1e-12);

        let grid = grid_tets(6);
        for region in [Region::Interior, Region::Exterior] {
            let faces = boundary_faces(&grid, region);
            let tets = grid.regions.iter().filter(|&&r| r == region).count();
            // Each cube is 6 tets of volume 1/6.
            let volume = signed_volume_of_boundary(&grid, &faces);
            assert!(
                (volume - tets as f64 / 6.0).abs() < 1e-9,
                "{region:?} {volume}"
            );
            // Closed: every directed edge is matched by its reverse.
            let mut edges: Vec<(u32, u32)> = faces
                .iter()
                .flat_map(|f| [(f[0], f[1]), (f[1], f[2]), (f[2], f[0])])
                .collect();
            let mut reversed: Vec<(u32, u32)> = edges.iter().map(|&(a, b)| (b, a)).collect();
            edges.sort_unstable();
            reversed.sort_unstable();
            assert_eq!(edges, reversed);
        }
        // The outer boundary of the whole box: 6 sides × 6² squares × 2 triangles.
        let all = TetMesh {
            regions: vec![Region::Interior; grid.elements.len()],
            ..grid
        };
        assert_eq!(boundary_faces(&all, Region::Interior).len(), 6 * 36 * 2);
        assert!(boundary_faces(&all, Region::Exterior).is_empty());
    }

    #[test]
    fn reads_its_own_output_and_binary() {
        let mut out = Vec::new();
        write(
            &mut out,
            &crate::io::medit::tests::two_tets().region(Region::Interior),
        )
        .unwrap();
        let surface = read(&out).unwrap();
        assert_eq!(surface.triangles.len(), 4);
        assert_eq!(surface.vertices.len(), 4);
        surface.validate().unwrap();

        let mut b = b"ply\nformat binary_little_endian 1.0\nelement vertex 3\n\
                      property float x\nproperty float y\nproperty float z\n\
                      element face 1\nproperty list uchar int vertex_indices\nend_header\n"
            .to_vec();
        for v in [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0] {
            b.extend(v.to_le_bytes());
        }
        b.push(3);
        for i in [0i32, 1, 2] {
            b.extend(i.to_le_bytes());
        }
        let surface = read(&b).unwrap();
        assert_eq!(surface.triangles, [[0, 1, 2]]);
        assert_eq!(surface.vertices[1], glam::DVec3::X);
        for (text, expected) in [
            ("off\n", "does not start"),
            ("ply\nformat ascii 1.0\nelement vertex 1\n", "no end_header"),
            (
                "ply\nformat ascii 1.0\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n3 0 1 2\n",
                "refers to vertex 0",
            ),
            (
                "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n",
                "ends where",
            ),
            (
                "ply\nformat ascii 1.0\nproperty float x\nend_header\n",
                "before any element",
            ),
        ] {
            let error = read(text.as_bytes()).unwrap_err();
            assert!(error.contains(expected), "{expected}: {error}");
        }
        assert!(read(&b[..b.len() - 3]).unwrap_err().contains("ends inside"));
    }
}
