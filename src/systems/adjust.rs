//! Adjust stage: create the grid points (corners of leaf cells, deduplicated by key) and move
//! those near the boundary (paper §3.2 / §4.2). Both dimensions share this stage.
//!
//! With g = grid(i), the shortest cell edge at the point, and d its distance to the boundary:
//! d <= g/4 snaps the point onto the boundary (sign 0); g/4 < d < g/2 pushes it away along the
//! normal to d = g/2. Every point off the boundary then keeps at least g/2 from it. Points on
//! the root box never move (the box margin keeps them far from the boundary anyway).

use bevy_ecs::prelude::*;
use rayon::prelude::*;

use crate::components::{BoundaryPiece, Cell, GridKey, GridPoint, GridSize, Position, Sign, VertexId};
use crate::resources::{Domain, GridIndex, InputBoundary, VertexCount};

/// The grid points of the current leaves with their grid size g, and for those next to a
/// boundary cell, the primitives of the cells around them.
fn collect_grid_points(world: &mut World) -> Vec<(GridKey, f64, Vec<u32>)> {
    let domain = *world.resource::<Domain>();
    let mut query = world.query::<(&Cell, &BoundaryPiece)>();
    let cells: Vec<(&Cell, &BoundaryPiece)> = query.iter(world).collect();
    let mut corners: Vec<(GridKey, f64, u32)> = cells
        .par_iter()
        .flat_map_iter(|(cell, piece)| {
            let size = domain.cell_size(cell.key);
            let primitives = piece.primitives.clone();
            cell.key.corners(domain.dim).flat_map(move |k| {
                let mut entries: Vec<(GridKey, f64, u32)> =
                    primitives.iter().map(|&p| (k, size, p)).collect();
                if entries.is_empty() {
                    entries.push((k, size, u32::MAX));
                }
                entries
            })
        })
        .collect();
    corners.par_sort_unstable_by(|a, b| a.0.cmp(&b.0).then(a.2.cmp(&b.2)));
    let mut points: Vec<(GridKey, f64, Vec<u32>)> = Vec::new();
    for (key, size, primitive) in corners {
        match points.last_mut() {
            Some(last) if last.0 == key => {
                last.1 = last.1.min(size);
                if primitive != u32::MAX && last.2.last() != Some(&primitive) {
                    last.2.push(primitive);
                }
            }
            _ => points.push((
                key,
                size,
                if primitive == u32::MAX { Vec::new() } else { vec![primitive] },
            )),
        }
    }
    points
}

/// Where a grid point goes and which side it is on.
pub fn adjusted(
    boundary: &dyn crate::geometry::Boundary,
    original: glam::DVec3,
    grid: f64,
    on_root_box: bool,
    candidates: &[u32],
) -> (glam::DVec3, Sign) {
    if !on_root_box && let Some(hit) = boundary.closest_among(original, candidates) {
        if hit.distance <= grid * 0.25 {
            return (hit.point, Sign::OnBoundary);
        }
        let side = Sign::of_side(boundary.is_inside(original));
        if hit.distance < grid * 0.5 {
            let away = (original - hit.point) / hit.distance;
            return (hit.point + away * (grid * 0.5), side);
        }
        return (original, side);
    }
    (original, Sign::of_side(boundary.is_inside(original)))
}

/// Spawns every grid point, already adjusted, and indexes it by key.
pub fn adjust_grid_points(world: &mut World) {
    let domain = *world.resource::<Domain>();
    let boundary = world.resource::<InputBoundary>().0.clone();
    // A rerun (after refinement) starts the grid afresh.
    let old: Vec<Entity> = world.query_filtered::<Entity, With<GridPoint>>().iter(world).collect();
    for e in old {
        world.despawn(e);
    }
    let points = collect_grid_points(world);
    let spawned: Vec<(GridPoint, Position, GridSize, Sign, VertexId)> = points
        .par_iter()
        .enumerate()
        .map(|(i, (key, grid, candidates))| {
            let original = domain.position(*key);
            let (position, sign) = adjusted(
                boundary.as_ref(),
                original,
                *grid,
                key.on_root_boundary(domain.dim),
                candidates,
            );
            (
                GridPoint { key: *key },
                Position(position),
                GridSize(*grid),
                sign,
                VertexId(i as u32),
            )
        })
        .collect();
    let count = spawned.len() as u32;
    let entities: Vec<Entity> = world.spawn_batch(spawned).collect();
    let mut index = GridIndex::default();
    index.0.reserve(points.len());
    for ((key, _, _), entity) in points.iter().zip(entities) {
        index.0.insert(*key, entity);
    }
    world.insert_resource(index);
    world.insert_resource(VertexCount(count));
}
