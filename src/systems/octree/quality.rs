//! Quality stage (3D): the vertex moves of [`crate::systems::quality`] scored by dihedral
//! angles, with surface vertices projected back onto the surface.

use bevy_ecs::prelude::*;

use crate::mesh::{Region, TetMesh};
use crate::resources::{InputBoundary, MeshOutput};
use crate::systems::quality::{AngleRange, Mobility, QualityOutcome, improve, vertex_mobility};

use super::dihedral_score;

/// Dihedral angle range of each region (interior, exterior) of a tet mesh.
pub fn dihedral_ranges(mesh: &TetMesh) -> [AngleRange; 2] {
    let target = (crate::TET_MIN_DIHEDRAL, crate::TET_MAX_DIHEDRAL);
    let mut ranges = [AngleRange::EMPTY; 2];
    for (t, region) in mesh.elements.iter().zip(&mesh.regions) {
        let [a, b, c, d] = t.map(|v| mesh.vertices[v as usize]);
        let angles = crate::check::dihedral_angles(a, b, c, d);
        let lo = angles.iter().copied().fold(180.0, f64::min);
        let hi = angles.iter().copied().fold(0.0, f64::max);
        ranges[usize::from(*region == Region::Exterior)].add(lo, hi, target);
    }
    ranges
}

/// Tets whose angles stay this many degrees inside the target range are left alone: the 3D
/// stage is costly (dozens of candidate positions per vertex, each scored over its whole
/// star), so it concentrates on the bad tets.
pub const QUALITY_TARGET: f64 = -2.0;
/// Sweeps over the vertices of bad tets.
pub const QUALITY_SWEEPS: usize = 3;

/// Lifts tets outside [12.04°, 129.25°] (with a margin) by moving their vertices.
pub fn quality_octree(world: &mut World) {
    let boundary = world.resource::<InputBoundary>().0.clone();
    let mut mesh = std::mem::take(&mut world.resource_mut::<MeshOutput<4>>().0);
    let mut mobility = vertex_mobility(world, mesh.vertices.len());
    // Vertices the connect stage added: ghosts on the root box stay, points of split faces lie
    // on the surface.
    let entity_vertices = world.query::<&crate::components::VertexId>().iter(world).count();
    let (lo, hi) = world.resource::<crate::resources::Domain>().bounds();
    let eps = (hi - lo).length() * 1e-12;
    for v in entity_vertices..mesh.vertices.len() {
        let p = mesh.vertices[v];
        let on_box = (0..3).any(|a| (p[a] - lo[a]).abs() <= eps || (p[a] - hi[a]).abs() <= eps);
        mobility[v] = if on_box { Mobility::Fixed } else { Mobility::OnBoundary };
    }
    // Only vertices where the two regions meet must stay on the surface; a surface vertex
    // whose elements are all on one side may move freely, which frees slivers whose four
    // vertices all lie on the surface.
    let mut touches = vec![0u8; mesh.vertices.len()];
    for (t, r) in mesh.elements.iter().zip(&mesh.regions) {
        for &v in t {
            touches[v as usize] |= *r as u8;
        }
    }
    for (m, t) in mobility.iter_mut().zip(&touches) {
        if *m == Mobility::OnBoundary && *t != 3 {
            *m = Mobility::Free;
        }
    }
    let before = dihedral_ranges(&mesh);
    let moved = improve(
        &mut mesh,
        &mobility,
        |p| boundary.closest(p).point,
        |[a, b, c, d]| dihedral_score(a, b, c, d),
        QUALITY_TARGET,
        QUALITY_SWEEPS,
    );
    let after = dihedral_ranges(&mesh);
    world.insert_resource(QualityOutcome::from_ranges(before, after, moved, 0));
    world.resource_mut::<MeshOutput<4>>().0 = mesh;
}
