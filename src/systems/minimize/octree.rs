//! Minimize stage (3D, paper §4.3): one minimizer per leaf cell.
//!
//! A cell whose grid points are all on one side keeps its centre. A boundary cell takes the
//! projection of its centre onto the surface patch inside it; if that leaves the cell, the
//! projection of the mean of the points where its sign-change edges cross the surface (the
//! plane through the crossings); if that also leaves the cell, the cell is asked to refine.

use bevy_ecs::prelude::*;
use glam::DVec3;
use rayon::prelude::*;

use crate::components::{BoundaryPiece, Cell, CellKey};
use crate::geometry::Boundary;
use crate::geometry::qef::Qef;
use crate::resources::{Domain, InputBoundary};
use crate::systems::minimize::{CellClass, spawn_minimizers};
use crate::systems::{GridSample, GridView};

use crate::systems::connect::octree::{cell_samples, classify_signs};
use crate::systems::octree::{Side, face_polygon};

/// True when `p` lies in the cell box shrunk by `margin` on every side.
fn inside_box(domain: &Domain, key: CellKey, p: DVec3, margin: f64) -> bool {
    let (lo, hi) = domain.cell_box(key);
    p.cmpge(lo + DVec3::splat(margin)).all() && p.cmple(hi - DVec3::splat(margin)).all()
}

/// Where the segment between two grid points on opposite sides crosses the surface, by
/// bisection on the side of the surface.
fn crossing(boundary: &dyn Boundary, a: DVec3, b: DVec3, primitives: &[u32]) -> DVec3 {
    // The closest surface point to the midpoint of the edge is a good enough crossing for a
    // plane through the crossings.
    let mid = (a + b) * 0.5;
    boundary
        .closest_among(mid, primitives)
        .map_or(mid, |h| h.point)
}

/// Normals closer than this (cosine) count as one plane in the feature test, so that a face
/// cut into many triangles weighs as much as one cut into a few.
const SAME_PLANE_COS: f64 = 0.985; // 10 degrees

/// Eigenvalues below this fraction of the largest are directions the planes leave free: two
/// planes must turn by about 42 degrees to pin an edge.
const FEATURE_RELATIVE: f64 = 0.15;

/// Where the surface in a cell has a sharp edge or corner (its planes pin two or three
/// directions), the point of that feature nearest `reference` (the centre's projection),
/// projected onto the surface, if it lies well inside the cell. Placing the minimizer on the
/// feature keeps the edge in the mesh and the cell's cones unfolded.
fn feature_point(
    boundary: &dyn Boundary,
    domain: &Domain,
    key: CellKey,
    primitives: &[u32],
    reference: DVec3,
) -> Option<DVec3> {
    if primitives.len() < 2 {
        return None;
    }
    let center = domain.cell_center(key);
    let mut planes: smallvec::SmallVec<[(DVec3, DVec3); 8]> = smallvec::SmallVec::new();
    for &t in primitives {
        let normal = boundary.outward_normal(t);
        if normal == DVec3::ZERO || planes.iter().any(|(n, _)| n.dot(normal) > SAME_PLANE_COS) {
            continue;
        }
        let point = boundary.closest_among(center, &[t])?.point;
        planes.push((normal, point));
    }
    if planes.len() < 2 {
        return None;
    }
    let mut qef = Qef::default();
    for &(normal, point) in &planes {
        qef.add(point, normal, 1.0);
    }
    let (x, rank) = qef.solve(reference, FEATURE_RELATIVE);
    let size = domain.cell_size(key);
    if rank < 2 || !inside_box(domain, key, x, size * 0.05) {
        return None;
    }
    let hit = boundary.closest_among(x, primitives)?;
    (hit.distance < size * 0.05 && inside_box(domain, key, hit.point, size * 0.05))
        .then_some(hit.point)
}

/// The boundary point of a boundary cell, and whether it lies inside the cell.
fn boundary_minimizer(
    boundary: &dyn Boundary,
    domain: &Domain,
    key: CellKey,
    primitives: &[u32],
    grid: &GridView,
) -> (DVec3, bool) {
    let center = domain.cell_center(key);
    let margin = domain.cell_size(key) * 0.05;
    let Some(first) = boundary.closest_among(center, primitives) else {
        return (center, false);
    };
    if let Some(feature) = feature_point(boundary, domain, key, primitives, first.point) {
        return (feature, true);
    }
    if inside_box(domain, key, first.point, margin) {
        return (first.point, true);
    }
    let mut crossings = Vec::new();
    for side in Side::ALL {
        let polygon: Vec<GridSample> = face_polygon(key, side, |k| grid.contains(k))
            .iter()
            .filter_map(|&k| grid.get(k))
            .collect();
        let n = polygon.len();
        for i in 0..n {
            let (a, b) = (&polygon[i], &polygon[(i + 1) % n]);
            if !a.sign.is_zero() && !b.sign.is_zero() && a.sign != b.sign {
                crossings.push(crossing(boundary, a.position, b.position, primitives));
            } else if a.sign.is_zero() {
                crossings.push(a.position);
            }
        }
    }
    if !crossings.is_empty() {
        let mean = crossings.iter().copied().sum::<DVec3>() / crossings.len() as f64;
        if let Some(h) = boundary.closest_among(mean, primitives)
            && inside_box(domain, key, h.point, margin)
        {
            return (h.point, true);
        }
    }
    (first.point, false)
}

/// Computes every leaf's minimizer and spawns it.
pub fn minimize_octree(world: &mut World) -> Result {
    let domain = *world.resource::<Domain>();
    let boundary = world.resource::<InputBoundary>().0.clone();
    let results: Vec<(Entity, CellKey, DVec3, bool, bool)> = {
        let world: &World = world;
        let grid = GridView::new(world);
        let mut query = world
            .try_query::<(Entity, &Cell, &BoundaryPiece)>()
            .unwrap();
        let cells: Vec<_> = query.iter(world).collect();
        cells
            .par_iter()
            .map(|&(entity, cell, piece)| {
                let class = classify_signs(cell_samples(&grid, cell.key).iter().map(|s| s.sign));
                match class {
                    CellClass::Uniform(_) => {
                        (entity, cell.key, domain.cell_center(cell.key), false, true)
                    }
                    CellClass::Boundary => {
                        let (m, ok) = boundary_minimizer(
                            boundary.as_ref(),
                            &domain,
                            cell.key,
                            &piece.primitives,
                            &grid,
                        );
                        (entity, cell.key, m, true, ok)
                    }
                }
            })
            .collect()
    };
    spawn_minimizers(world, &results);
    Ok(())
}
