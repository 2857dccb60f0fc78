//! ASCII PLY writer: a triangle surface with a `region` tag per face.
//!
//! Triangle meshes are written as they are (all vertices, every triangle). Tetrahedral meshes
//! are written as the boundary of each region ([`boundary_faces`]): a face between the
//! interior and the exterior appears twice, once per region, oriented outward from each.
//! Only the vertices of those faces are written.

use std::io::{self, Write};

use super::medit::{Text, check_mesh};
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
}
