//! Extra-minimizer stage: a second minimizer in lopsided boundary cells. What both dimensions
//! share: the leximin comparison of choices and the spawning of the extra minimizers;
//! [`quadtree`] and [`octree`] choose them.
//!
//! # Contract
//!
//! - Reads: [`Settings`](crate::resources::Settings) (`extra_minimizers`),
//!   [`Domain`](crate::resources::Domain), the leaves with their [`CellMinimizers`] and the
//!   primary minimizers, the grid points ([`GridTable`](crate::systems::adjust::GridTable) and
//!   [`QuadCells`](crate::systems::minimize::quadtree::QuadCells) in 2D,
//!   [`GridIndex`](crate::resources::GridIndex) and [`CellIndex`](crate::resources::CellIndex)
//!   in 3D), [`VertexCount`].
//! - Writes: removes the [`ExtraSides`] of an earlier run; spawns extra minimizers
//!   ([`Minimizer`] with `extra: true`, [`Position`], [`VertexId`]), links them in the cell's
//!   [`CellMinimizers::extra`] and gives the cell its [`ExtraSides`] (which sides are coned to
//!   the extra minimizer, in the order the connect stage walks them); [`VertexCount`] grows.
//!   In 2D, cells whose minimizer does not see the whole polygon and cannot be repaired go to
//!   [`RefineRequests`](crate::resources::RefineRequests).
//! - Numbering: extra minimizers take the numbers after the primary ones.
//! - Optional: a stage that does nothing is valid (it is what `extra_minimizers: false`
//!   does), as long as no [`ExtraSides`] of an earlier run are left.
//! - Checked after the stage ([`contract`]): the minimize contract, every extra link is an
//!   extra minimizer of the cell, every cell with [`ExtraSides`] has one, and the numbering.

pub mod octree;
pub mod quadtree;

use bevy_ecs::prelude::*;
use glam::DVec3;

use crate::components::{CellMinimizers, ExtraSides, Minimizer, Position, VertexId};
use crate::resources::VertexCount;
use crate::systems::contract::{leaves, numbering, some};
use crate::systems::quality::quadtree::SCORE_MARGIN;

/// Leximin comparison: is `a` strictly better than `b`?
pub(crate) fn better(a: &[f64], b: &[f64]) -> bool {
    for (x, y) in a.iter().zip(b) {
        if (x - y).abs() > 1e-9 {
            return x > y;
        }
    }
    a.len() < b.len()
}

/// The score below which a choice loses at once against `reference` (sorted scores): its
/// worst element is clearly below the reference's worst, or inverted.
pub(crate) fn score_floor(reference: &[f64]) -> f64 {
    reference
        .first()
        .map_or(-180.0, |&w| (w - SCORE_MARGIN).max(-179.0))
}

/// Removes the extra sides of an earlier run (the minimize stage has just replaced every
/// minimizer, so a rerun starts from cells without them); false when extra minimizers are off.
pub fn clear_extra_sides(world: &mut World) -> bool {
    let stale: Vec<Entity> = world
        .query_filtered::<Entity, With<ExtraSides>>()
        .iter(world)
        .collect();
    for e in stale {
        world.entity_mut(e).remove::<ExtraSides>();
    }
    world
        .resource::<crate::resources::Settings>()
        .0
        .extra_minimizers
}

/// Spawns the chosen extra minimizers, each (cell, its primary minimizer, position, sides), as
/// new mesh vertices numbered after the existing ones.
pub fn spawn_extra_minimizers(world: &mut World, chosen: &[(Entity, Entity, DVec3, u32)]) {
    let first = world.resource::<VertexCount>().0;
    let extras: Vec<Entity> = world
        .spawn_batch(
            chosen
                .iter()
                .enumerate()
                .map(|(i, &(cell, _, position, _))| {
                    (
                        Minimizer {
                            cell,
                            on_boundary: false,
                            extra: true,
                        },
                        Position(position),
                        VertexId(first + i as u32),
                    )
                }),
        )
        .collect();
    world.insert_batch(
        chosen
            .iter()
            .zip(extras)
            .map(|(&(cell, primary, _, mask), extra)| {
                (
                    cell,
                    (
                        CellMinimizers {
                            primary,
                            extra: Some(extra),
                        },
                        ExtraSides(mask),
                    ),
                )
            }),
    );
    world.resource_mut::<VertexCount>().0 = first + chosen.len() as u32;
}

/// The contract after the extra-minimizer stage.
pub fn contract(world: &mut World) -> Result<(), String> {
    super::minimize::contract(world)?;
    let leaves = leaves(world);
    let (mut broken, mut stale) = (Vec::new(), Vec::new());
    for &(cell, key) in &leaves {
        let extra = world
            .get::<CellMinimizers>(cell)
            .and_then(|links| links.extra);
        match extra {
            Some(e) => {
                let ok = world
                    .get::<Minimizer>(e)
                    .is_some_and(|m| m.extra && m.cell == cell);
                if !ok {
                    broken.push(key);
                }
            }
            None if world.get::<ExtraSides>(cell).is_some() => stale.push(key),
            None => {}
        }
    }
    if !broken.is_empty() {
        return Err(some(
            broken.len(),
            "leaf cells link an extra minimizer that is not an extra `Minimizer` of theirs",
            broken.first(),
        ));
    }
    if !stale.is_empty() {
        return Err(some(
            stale.len(),
            "leaf cells have `ExtraSides` but no extra minimizer (sides of an earlier run left?)",
            stale.first(),
        ));
    }
    numbering(world, true)
}
