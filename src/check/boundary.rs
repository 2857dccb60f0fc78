//! The boundary of each region of a mesh.

use glam::{DVec2, DVec3};
use rayon::prelude::*;

use crate::mesh::{Mesh, Region, TetMesh, TriMesh};

use super::*;

pub(super) fn boundary_tuples<const N: usize>(mesh: &Mesh<N>, region: Region) -> Vec<[u32; 3]> {
    scanned_boundary(mesh, &scan_faces(mesh), region)
}

/// [`boundary_tuples`] from a face scan already made.
pub(super) fn scanned_boundary<const N: usize>(
    mesh: &Mesh<N>,
    faces: &FaceScan,
    region: Region,
) -> Vec<[u32; 3]> {
    faces.boundary[region_index(region)]
        .par_iter()
        .map(|f| oriented_face(&mesh.elements[f.element()], f.local()))
        .collect()
}

/// Boundary faces of the sub-mesh of `region`, oriented outward (counter-clockwise edges in
/// 2D, triangles with outward normals in 3D), `N - 1` vertex indices each. Faces on the root
/// box and interface faces are included; faces in more than two elements are left out.
pub fn region_boundary<const N: usize>(mesh: &Mesh<N>, region: Region) -> Vec<Vec<u32>> {
    supported!(N);
    boundary_tuples(mesh, region)
        .into_iter()
        .map(|t| t[..N - 1].to_vec())
        .collect()
}

/// Boundary edges of a region of a triangle mesh, oriented so that the region is on their left
/// (outer loops counter-clockwise, holes clockwise).
pub fn boundary_edges(mesh: &TriMesh, region: Region) -> Vec<[u32; 2]> {
    boundary_tuples(mesh, region)
        .into_iter()
        .map(|[a, b, _]| [a, b])
        .collect()
}

/// Boundary triangles of a region of a tetrahedral mesh, with outward normals.
pub fn boundary_triangles(mesh: &TetMesh, region: Region) -> Vec<[u32; 3]> {
    boundary_tuples(mesh, region)
}

/// [`boundary_edges`] as point pairs in the xy plane.
pub fn boundary_segments(mesh: &TriMesh, region: Region) -> Vec<[DVec2; 2]> {
    boundary_edges(mesh, region)
        .into_iter()
        .map(|e| e.map(|v| mesh.vertices[v as usize].truncate()))
        .collect()
}

/// [`boundary_triangles`] as points.
pub fn boundary_surface(mesh: &TetMesh, region: Region) -> Vec<[DVec3; 3]> {
    boundary_triangles(mesh, region)
        .into_iter()
        .map(|t| t.map(|v| mesh.vertices[v as usize]))
        .collect()
}
