//! Output meshes: vertices, elements and a region tag per element.
//!
//! 2D and 3D share one type: vertices are always 3D points (z = 0 in 2D) so that every
//! writer and the report serve both dimensions.

use glam::DVec3;

/// Which side of the input boundary an element lies on.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
#[repr(u8)]
pub enum Region {
    /// Enclosed by the input curve or surface. Tag 1 in output files.
    Interior = 1,
    /// Between the input and the root box. Tag 2 in output files.
    Exterior = 2,
}

impl Region {
    /// The integer tag written to files (1 inside, 2 outside).
    pub fn tag(self) -> u32 {
        self as u32
    }
}

/// A simplicial mesh with `N` vertices per element: [`TriMesh`] (N = 3) or [`TetMesh`] (N = 4).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh<const N: usize> {
    /// Vertex positions; z = 0 for triangle meshes.
    pub vertices: Vec<DVec3>,
    /// Elements as vertex indices, positively oriented (counter-clockwise triangles,
    /// tetrahedra with positive signed volume).
    pub elements: Vec<[u32; N]>,
    /// One region per element.
    pub regions: Vec<Region>,
}

/// A planar triangle mesh.
pub type TriMesh = Mesh<3>;
/// A tetrahedral mesh.
pub type TetMesh = Mesh<4>;

impl<const N: usize> Mesh<N> {
    /// Spatial dimension of the elements: 2 for triangles, 3 for tetrahedra.
    pub const DIM: usize = N - 1;

    /// Number of elements.
    pub fn len(&self) -> usize {
        self.elements.len()
    }

    /// True when the mesh has no element.
    pub fn is_empty(&self) -> bool {
        self.elements.is_empty()
    }

    /// The sub-mesh of the elements in `region`, with unused vertices dropped.
    pub fn region(&self, region: Region) -> Mesh<N> {
        self.filter(|r| r == region)
    }

    /// The sub-mesh of the elements whose region passes `keep`, with unused vertices dropped.
    pub fn filter(&self, keep: impl Fn(Region) -> bool) -> Mesh<N> {
        let mut remap = vec![u32::MAX; self.vertices.len()];
        let mut out = Mesh::default();
        for (element, &region) in self.elements.iter().zip(&self.regions) {
            if !keep(region) {
                continue;
            }
            let mut new_element = [0u32; N];
            for (slot, &v) in new_element.iter_mut().zip(element) {
                if remap[v as usize] == u32::MAX {
                    remap[v as usize] = out.vertices.len() as u32;
                    out.vertices.push(self.vertices[v as usize]);
                }
                *slot = remap[v as usize];
            }
            out.elements.push(new_element);
            out.regions.push(region);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn region_filter_drops_unused_vertices() {
        let mesh = TriMesh {
            vertices: vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::ONE],
            elements: vec![[0, 1, 2], [1, 3, 2]],
            regions: vec![Region::Interior, Region::Exterior],
        };
        let inner = mesh.region(Region::Interior);
        assert_eq!(inner.vertices.len(), 3);
        assert_eq!(inner.elements, vec![[0, 1, 2]]);
        let outer = mesh.region(Region::Exterior);
        assert_eq!(outer.elements, vec![[0, 1, 2]]);
        assert_eq!(outer.vertices[0], DVec3::X);
    }
}
