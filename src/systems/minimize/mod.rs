//! Minimize stage: one minimizer per leaf cell. What both dimensions share: the cell classes
//! and the spawning of the minimizers; [`quadtree`] and [`octree`] place them.

pub mod octree;
pub mod quadtree;

use bevy_ecs::prelude::*;
use glam::DVec3;
use rayon::prelude::*;

use crate::components::{CellKey, CellMinimizers, Minimizer, Position, Sign, VertexId};
use crate::resources::{RefineRequests, VertexCount};

/// The side a cell's elements belong to when it is not a boundary cell.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CellClass {
    /// All points off the boundary are on this side: centre minimizer, one region.
    Uniform(Sign),
    /// Points on both sides, or all on the boundary: minimizer on the boundary.
    Boundary,
}

/// Spawns one primary minimizer per cell (replacing any earlier one) and records the cells
/// whose minimizer could not see the whole cell as refinement requests.
pub fn spawn_minimizers(world: &mut World, results: &[(Entity, CellKey, DVec3, bool, bool)]) {
    world.despawn_all::<With<Minimizer>>();
    let first = world.resource::<VertexCount>().0;
    let batch: Vec<(Minimizer, Position, VertexId)> = results
        .par_iter()
        .enumerate()
        .map(|(i, &(cell, _, position, on_boundary, _))| {
            (
                Minimizer {
                    cell,
                    on_boundary,
                    extra: false,
                },
                Position(position),
                VertexId(first + i as u32),
            )
        })
        .collect();
    let entities: Vec<Entity> = world.spawn_batch(batch).collect();
    world.insert_batch(
        results
            .iter()
            .zip(entities)
            .map(|(&(cell, _, _, _, _), minimizer)| {
                (
                    cell,
                    CellMinimizers {
                        primary: minimizer,
                        extra: None,
                    },
                )
            }),
    );
    world.resource_mut::<VertexCount>().0 = first + results.len() as u32;
    let failed: Vec<CellKey> = results.iter().filter(|r| !r.4).map(|r| r.1).collect();
    world.resource_mut::<RefineRequests>().0.extend(failed);
}
