//! Abaqus `.inp` writer: nodes, elements (`CPS3` triangles or `C3D4` tetrahedra) in one
//! `*ELEMENT` block and element set per cell group, and one `*SURFACE` per boundary group
//! listing element faces (`S1`..`S4`, Abaqus' face numbering). Node and element numbers are
//! the indices + 1, as in the other formats.

use std::io::{self, Write};

use rustc_hash::FxHashMap;

use super::medit::{Text, check_mesh};
use crate::mesh::Mesh;

/// Abaqus face k (S1, S2, …) of a triangle or tetrahedron, as local vertices.
const TRIANGLE_FACES: [&[usize]; 3] = [&[0, 1], &[1, 2], &[2, 0]];
const TET_FACES: [&[usize]; 4] = [&[0, 1, 2], &[0, 3, 1], &[1, 3, 2], &[2, 3, 0]];

fn key(nodes: impl Iterator<Item = u32>) -> [u32; 3] {
    let mut k = [u32::MAX; 3];
    for (slot, v) in k.iter_mut().zip(nodes) {
        *slot = v;
    }
    k.sort_unstable();
    k
}

/// For every facet, an element having it as a face and that face's Abaqus number (1-based);
/// at an interface, the element of the lower cell tag (the side the facet faces out of).
fn facet_faces<const N: usize>(mesh: &Mesh<N>) -> Vec<Option<(u32, u8, u32)>> {
    let index: FxHashMap<[u32; 3], u32> = mesh
        .facets()
        .enumerate()
        .map(|(i, (f, _))| (key(f.iter().copied()), i as u32))
        .collect();
    let faces: &[&[usize]] = if N == 3 { &TRIANGLE_FACES } else { &TET_FACES };
    let mut out: Vec<Option<(u32, u8, u32)>> = vec![None; mesh.facet_count()];
    for (e, (element, tag)) in mesh.elements.iter().zip(mesh.cell_tags()).enumerate() {
        for (k, face) in faces.iter().enumerate() {
            if let Some(&i) = index.get(&key(face.iter().map(|&l| element[l]))) {
                let slot = &mut out[i as usize];
                if slot.is_none_or(|(_, _, t)| tag < t) {
                    *slot = Some((e as u32, k as u8 + 1, tag));
                }
            }
        }
    }
    out
}

/// Writes `mesh` as an Abaqus input file.
pub fn write<const N: usize>(w: &mut dyn Write, mesh: &Mesh<N>) -> io::Result<()> {
    check_mesh(mesh)?;
    let mut out = Text::new(w);
    out.str("*HEADING\ndcmesh\n*NODE\n");
    for (i, v) in mesh.vertices.iter().enumerate() {
        out.uint(i as u64 + 1)
            .str(", ")
            .float(v.x)
            .str(", ")
            .float(v.y);
        if N == 4 {
            out.str(", ").float(v.z);
        }
        out.end_line()?;
    }
    let element_type = if N == 3 { "CPS3" } else { "C3D4" };
    for (tag, name) in mesh.cell_groups() {
        out.str("*ELEMENT, TYPE=")
            .str(element_type)
            .str(", ELSET=")
            .str(&name);
        out.end_line()?;
        for (i, (element, t)) in mesh.elements.iter().zip(mesh.cell_tags()).enumerate() {
            if t == tag {
                out.uint(i as u64 + 1);
                for &v in element {
                    out.str(", ").uint(v as u64 + 1);
                }
                out.end_line()?;
            }
        }
    }
    let faces = facet_faces(mesh);
    for (tag, name) in mesh.boundary_groups() {
        out.str("*SURFACE, TYPE=ELEMENT, NAME=").str(&name);
        out.end_line()?;
        for ((_, t), face) in mesh.facets().zip(&faces) {
            if let (true, Some((e, k, _))) = (t == tag, face) {
                out.uint(*e as u64 + 1).str(", S").uint(*k as u64);
                out.end_line()?;
            }
        }
    }
    out.finish()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::medit::tests::{two_tets, two_triangles};
    use crate::mesh::BoundaryFacets;

    fn to_string<const N: usize>(mesh: &Mesh<N>) -> String {
        let mut bytes = Vec::new();
        write(&mut bytes, mesh).unwrap();
        String::from_utf8(bytes).unwrap()
    }

    #[test]
    fn tetrahedra_with_surfaces() {
        let mut mesh = two_tets();
        // The shared face as interface (outward from the interior tet), a box face of the
        // exterior tet.
        mesh.boundary = BoundaryFacets {
            indices: vec![0, 2, 1, 0, 1, 4],
            tags: vec![1, 2],
            names: BoundaryFacets::names_for(1),
        };
        let text = to_string(&mesh);
        assert!(text.starts_with("*HEADING\ndcmesh\n*NODE\n1, 0.0, 0.0, 0.0\n"));
        assert!(text.contains("*ELEMENT, TYPE=C3D4, ELSET=interior\n1, 1, 2, 3, 4\n"));
        assert!(text.contains("*ELEMENT, TYPE=C3D4, ELSET=exterior\n2, 1, 3, 2, 5\n"));
        // Face S1 (vertices 1, 2, 3) of element 1; face S4 (3, 4, 1 = 2, 5, 1) of element 2.
        assert!(text.contains("*SURFACE, TYPE=ELEMENT, NAME=interface\n1, S1\n"));
        assert!(text.ends_with("*SURFACE, TYPE=ELEMENT, NAME=box\n2, S4\n"));
    }

    #[test]
    fn triangles() {
        let mut mesh = two_triangles();
        mesh.boundary = BoundaryFacets {
            indices: vec![0, 2],
            tags: vec![1],
            names: BoundaryFacets::names_for(1),
        };
        let text = to_string(&mesh);
        assert!(text.contains("4, 0.0, 1.0\n*ELEMENT, TYPE=CPS3, ELSET=interior\n1, 1, 2, 3\n"));
        // The diagonal is face S3 (3, 1) of triangle 1 and S1 of triangle 2: the interior wins.
        assert!(text.ends_with("NAME=interface\n1, S3\n"));
    }
}
