//! What the stage contracts check, shared by the stages' `contract` functions: the pipeline
//! calls those after each stage, and turns a failure into an [`Error::Stage`](crate::Error).
//! The checks read the world only; each costs one pass over cells or vertices.

use bevy_ecs::prelude::*;

use crate::components::{Cell, CellKey, CellMinimizers, GridPoint, Minimizer, Position, VertexId};
use crate::resources::VertexCount;

/// The resource, or a message naming it.
pub fn resource<R: Resource>(world: &World) -> Result<&R, String> {
    world
        .get_resource::<R>()
        .ok_or_else(|| format!("resource `{}` is missing", type_name::<R>()))
}

/// The name of a type without its module path.
pub fn type_name<T>() -> &'static str {
    let full = std::any::type_name::<T>();
    let plain = full.split('<').next().unwrap_or(full);
    let start = plain.rfind("::").map_or(0, |i| i + 2);
    &full[start..]
}

/// Every leaf cell with its key.
pub fn leaves(world: &mut World) -> Vec<(Entity, CellKey)> {
    let mut query = world.query::<(Entity, &Cell)>();
    query.iter(world).map(|(e, c)| (e, c.key)).collect()
}

/// "n things, e.g. example" for a failed check over many items.
pub fn some<T: std::fmt::Debug>(count: usize, what: &str, example: Option<T>) -> String {
    match example {
        Some(example) => format!("{count} {what}, e.g. {example:?}"),
        None => format!("{count} {what}"),
    }
}

/// The numbering rule: grid points are mesh vertices 0..g, then the minimizers (primary
/// and extra) g..n, with n in [`VertexCount`]. `minimizers` false checks the grid points only
/// (minimizers of an earlier run may still exist then).
pub fn numbering(world: &mut World, minimizers: bool) -> Result<(), String> {
    let count = resource::<VertexCount>(world)?.0 as usize;
    let mut grid = world.query_filtered::<&VertexId, (With<GridPoint>, With<Position>)>();
    let grid_ids: Vec<u32> = grid.iter(world).map(|v| v.0).collect();
    let grid_points = world.query::<&GridPoint>().iter(world).count();
    if grid_ids.len() != grid_points {
        return Err(format!(
            "{} of {grid_points} grid points lack `VertexId` or `Position`",
            grid_points - grid_ids.len()
        ));
    }
    let mut ids = grid_ids;
    if minimizers {
        let mut query = world.query_filtered::<&VertexId, (With<Minimizer>, With<Position>)>();
        ids.extend(query.iter(world).map(|v| v.0));
        let all = world.query::<&Minimizer>().iter(world).count();
        if ids.len() != grid_points + all {
            return Err(format!(
                "{} of {all} minimizers lack `VertexId` or `Position`",
                grid_points + all - ids.len()
            ));
        }
    }
    if ids.len() != count {
        return Err(format!(
            "`VertexCount` is {count} but there are {} numbered vertices ({grid_points} grid \
             points first, then the minimizers)",
            ids.len()
        ));
    }
    let mut seen = vec![false; count];
    for (i, &v) in ids.iter().enumerate() {
        let expected = if i < grid_points {
            0..grid_points
        } else {
            grid_points..count
        };
        if !expected.contains(&(v as usize)) || std::mem::replace(&mut seen[v as usize], true) {
            let what = if i < grid_points {
                "grid point"
            } else {
                "minimizer"
            };
            return Err(format!(
                "a {what} has vertex number {v}: grid points must be numbered 0..{grid_points} \
                 and minimizers {grid_points}..{count}, each number once"
            ));
        }
    }
    Ok(())
}

/// Leaves whose primary minimizer is not a [`Minimizer`] of theirs, with an example key.
pub fn missing_primaries(
    world: &mut World,
    leaves: &[(Entity, CellKey)],
) -> (usize, Option<CellKey>) {
    let mut bad = 0;
    let mut example = None;
    for &(cell, key) in leaves {
        let ok = world.get::<CellMinimizers>(cell).is_some_and(|links| {
            world
                .get::<Minimizer>(links.primary)
                .is_some_and(|m| m.cell == cell && !m.extra)
        });
        if !ok {
            bad += 1;
            example.get_or_insert(key);
        }
    }
    (bad, example)
}
