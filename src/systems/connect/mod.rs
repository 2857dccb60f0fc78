//! Connect stage: the elements around every grid edge, triangles in [`quadtree`] and
//! tetrahedra in [`octree`].
//!
//! # Contract
//!
//! - Reads: [`Domain`], the leaves with their [`CellMinimizers`](crate::components::CellMinimizers)
//!   and [`ExtraSides`](crate::components::ExtraSides), the grid points and minimizers
//!   (positions, signs, vertex numbers), [`VertexCount`]; the input
//!   ([`CurveInput`](crate::resources::CurveInput) in 2D,
//!   [`InputBoundary`](crate::resources::InputBoundary) in 3D) to give snapped elements their
//!   region.
//! - Writes: [`MeshOutput`] (`MeshOutput<3>` in 2D, `MeshOutput<4>` in 3D): vertex v of the
//!   mesh is the grid point or minimizer numbered v, elements positively oriented with a
//!   region each, both regions. 3D may add vertices (face splits between a uniform inside and
//!   a uniform outside cell) after the minimizers and raises [`VertexCount`] to match.
//! - The pipeline removes [`MeshOutput`] before the stage runs, so the stage must write it.
//! - Checked after the stage ([`contract`]): [`MeshOutput`] exists, has [`VertexCount`]
//!   vertices, one region per element and no element past the vertices.

use bevy_ecs::prelude::*;

use crate::resources::{Domain, MeshOutput, VertexCount};
use crate::systems::contract::resource;

mod edge_removal;
pub mod octree;
pub mod quadtree;

/// The contract after connect (and quality): a mesh over the numbered vertices.
pub fn contract(world: &mut World) -> Result<(), String> {
    match resource::<Domain>(world)?.dim {
        2 => mesh_output::<3>(world),
        _ => mesh_output::<4>(world),
    }
}

fn mesh_output<const N: usize>(world: &World) -> Result<(), String> {
    let count = resource::<VertexCount>(world)?.0 as usize;
    let name = format!("MeshOutput<{N}>");
    let mesh = &world
        .get_resource::<MeshOutput<N>>()
        .ok_or_else(|| format!("resource `{name}` is missing (the elements)"))?
        .0;
    if mesh.vertices.len() != count {
        return Err(format!(
            "`{name}` has {} vertices but `VertexCount` is {count} (vertex v is the grid point \
             or minimizer numbered v)",
            mesh.vertices.len()
        ));
    }
    if mesh.elements.is_empty() {
        return Err(format!("`{name}` has no elements"));
    }
    if mesh.regions.len() != mesh.elements.len() {
        return Err(format!(
            "`{name}` has {} regions for {} elements",
            mesh.regions.len(),
            mesh.elements.len()
        ));
    }
    if let Some(e) = mesh
        .elements
        .iter()
        .position(|e| e.iter().any(|&v| v as usize >= count))
    {
        return Err(format!(
            "element {e} of `{name}` uses a vertex past the {count} vertices"
        ));
    }
    Ok(())
}
