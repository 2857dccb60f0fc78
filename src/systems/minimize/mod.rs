//! Minimize stage: one minimizer per leaf cell. What both dimensions share: the cell classes
//! and the spawning of the minimizers; [`quadtree`] and [`octree`] place them.
//!
//! # Contract
//!
//! - Reads: [`Domain`](crate::resources::Domain), [`InputBoundary`](crate::resources::InputBoundary)
//!   and [`CurveInput`](crate::resources::CurveInput) (2D), the leaves with their
//!   [`BoundaryPiece`](crate::components::BoundaryPiece), the grid points through
//!   [`GridIndex`](crate::resources::GridIndex) (3D) or the [`GridTable`](crate::systems::adjust::GridTable)
//!   (2D), [`VertexCount`].
//! - Writes: despawns every minimizer of an earlier run, then spawns one primary minimizer per
//!   leaf ([`Minimizer`] with `extra: false` and the cell's entity, [`Position`],
//!   [`VertexId`]) and points the leaf's [`CellMinimizers`] at it (no extra yet);
//!   [`VertexCount`] grows by the number of leaves; cells that no minimizer can serve go to
//!   [`RefineRequests`].
//! - Numbering: minimizers take the vertex numbers after the grid points (g..g + leaves).
//! - Hidden cache (2D): [`quadtree::QuadCells`], each leaf's polygon and sign-change
//!   neighbours for one grid, which the extra-minimizer and connect stages reuse; they call
//!   [`quadtree::QuadCells::refresh`], which rebuilds it when the grid changed, so a
//!   replacement need not write it.
//! - Checked after the stage ([`contract`]): every leaf has a primary minimizer of its own,
//!   there are no others, and the numbering rule holds.

pub mod octree;
pub mod quadtree;

use bevy_ecs::prelude::*;
use glam::DVec3;
use rayon::prelude::*;

use crate::components::{CellKey, CellMinimizers, Minimizer, Position, Sign, VertexId};
use crate::resources::{RefineRequests, VertexCount};
use crate::systems::contract::{leaves, missing_primaries, numbering, some};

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

/// The contract after minimize: one primary minimizer per leaf, numbered after the grid.
pub fn contract(world: &mut World) -> Result<(), String> {
    let leaves = leaves(world);
    let (bad, example) = missing_primaries(world, &leaves);
    if bad > 0 {
        return Err(some(
            bad,
            "leaf cells have no primary minimizer (`CellMinimizers.primary` is not a `Minimizer` \
             of the cell)",
            example,
        ));
    }
    let primaries = world
        .query::<&Minimizer>()
        .iter(world)
        .filter(|m| !m.extra)
        .count();
    if primaries != leaves.len() {
        return Err(format!(
            "{primaries} primary minimizers for {} leaf cells (minimizers of an earlier run left?)",
            leaves.len()
        ));
    }
    numbering(world, true)
}
