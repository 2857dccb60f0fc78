//! Quality stage (3D): the vertex moves of [`crate::systems::quality`] scored by dihedral
//! angles, with surface vertices projected back onto the surface.

use bevy_ecs::prelude::*;

use crate::mesh::TetMesh;
use crate::resources::{InputBoundary, MeshOutput};
use crate::systems::quality::{QualityOutcome, improve, vertex_mobility};

use super::dihedral_score;

/// Range of the dihedral angles of a tet mesh.
pub fn dihedral_range(mesh: &TetMesh) -> (f64, f64) {
    use rayon::prelude::*;
    mesh.elements
        .par_iter()
        .map(|t| {
            let [a, b, c, d] = t.map(|v| mesh.vertices[v as usize]);
            let angles = crate::check::dihedral_angles(a, b, c, d);
            (
                angles.iter().copied().fold(180.0, f64::min),
                angles.iter().copied().fold(0.0, f64::max),
            )
        })
        .reduce(|| (180.0, 0.0), |x, y| (x.0.min(y.0), x.1.max(y.1)))
}

/// Lifts tets outside [12.04°, 129.25°] (with a margin) by moving their vertices.
pub fn quality_octree(world: &mut World) {
    let boundary = world.resource::<InputBoundary>().0.clone();
    let mut mesh = std::mem::take(&mut world.resource_mut::<MeshOutput<4>>().0);
    let mobility = vertex_mobility(world, mesh.vertices.len());
    let (min_before, max_before) = dihedral_range(&mesh);
    let moved = improve(
        &mut mesh,
        &mobility,
        |p| boundary.closest(p).point,
        |[a, b, c, d]| dihedral_score(a, b, c, d),
        0.5,
        6,
    );
    let (min_after, max_after) = dihedral_range(&mesh);
    world.insert_resource(QualityOutcome {
        min_before,
        max_before,
        min_after,
        max_after,
        moved,
    });
    world.resource_mut::<MeshOutput<4>>().0 = mesh;
}
