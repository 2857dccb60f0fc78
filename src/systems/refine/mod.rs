//! Refine stage: split leaf cells level by level until no cell is crowded.
//!
//! The splitting machinery (children inherit the boundary primitives of their parent that
//! meet them) is shared by both dimensions; what makes a cell crowded is not: see [`quadtree`]
//! and [`octree`].
//!
//! # Contract
//!
//! - Reads: [`Settings`](crate::resources::Settings), [`Domain`], [`InputBoundary`] and
//!   [`CurveInput`](crate::resources::CurveInput) (2D) or
//!   [`SolidInput`](crate::resources::SolidInput) (3D); [`RefineRequests`] (cells a later
//!   stage of the previous run found too coarse), which it empties.
//! - Writes: the leaf cells, one entity each with [`Cell`], [`BoundaryPiece`] (the input
//!   primitives meeting the cell) and [`CellMinimizers`] set to [`PENDING_MINIMIZERS`] (a
//!   placeholder until the minimize stage); [`CellIndex`], the leaves by key. Only leaves are
//!   entities: a split cell is despawned. A rerun keeps the tree and splits what is still too
//!   coarse.
//! - `--min-level` is not applied far inside a region that is not kept ([`MinLevel`]).
//! - Checked after the stage ([`contract`]): there are leaves, each has a
//!   [`BoundaryPiece`], [`CellIndex`] lists exactly them, and they tile the root cell.

pub mod octree;
pub mod quadtree;

use bevy_ecs::prelude::*;
use rayon::prelude::*;
use rustc_hash::FxHashSet;
use smallvec::SmallVec;

use crate::components::keys::ROOT_UNITS;
use crate::components::{BoundaryPiece, Cell, CellKey, CellMinimizers};
use crate::geometry::Boundary;
use crate::resources::{CellIndex, Domain, InputBoundary, RefineRequests};
use crate::systems::balance::SplitSinceBalance;
use crate::systems::contract::{leaves, resource, some};

/// The minimizer link a cell has until the minimize stage gives it its minimizers.
pub const PENDING_MINIMIZERS: CellMinimizers = CellMinimizers {
    primary: Entity::PLACEHOLDER,
    extra: None,
};

/// How far from the boundary, in cells of `--min-level`, a cell of a region that is not kept
/// is still split to `--min-level`. Everything the kept region and the quality stage's
/// interface band read lies within a few such cells of the boundary (boundary cells, the two
/// element rings of the band, the cells around their edges), so the tree there, and with it
/// the boundary, is the one `--region both` builds.
pub const KEPT_MARGIN_CELLS: f64 = 8.0;

/// The `--min-level` rule: a cell above that level is split, unless it lies wholly in a region
/// that is not kept, farther than [`KEPT_MARGIN_CELLS`] from the boundary (no element there
/// is output, so the cells stay as coarse as balance allows).
pub struct MinLevel {
    min_level: u8,
    keep: [bool; 2],
    boundary: std::sync::Arc<dyn Boundary>,
    domain: Domain,
}

impl MinLevel {
    pub fn new(world: &World) -> MinLevel {
        let options = &world.resource::<crate::resources::Settings>().0;
        MinLevel {
            min_level: options.min_level.max(2),
            keep: options.kept_regions(),
            boundary: world.resource::<InputBoundary>().0.clone(),
            domain: *world.resource::<Domain>(),
        }
    }

    /// Is `key` split for `--min-level`?
    pub fn splits(&self, key: CellKey) -> bool {
        if key.level >= self.min_level {
            return false;
        }
        if self.keep == [true; 2] {
            return true;
        }
        let (lo, hi) = self.domain.cell_box(key);
        let centre = (lo + hi) * 0.5;
        let reach = KEPT_MARGIN_CELLS * self.domain.root_size / (1u64 << self.min_level) as f64;
        if self.boundary.distance(centre) <= reach + (hi - lo).length() * 0.5 {
            return true;
        }
        self.keep[usize::from(!self.boundary.is_inside(centre))]
    }
}

/// Spawns the root cell with every boundary primitive, if the tree is empty.
pub fn ensure_root(world: &mut World) {
    if !world.resource::<CellIndex>().0.is_empty() {
        return;
    }
    let count = world.resource::<InputBoundary>().0.primitive_count() as u32;
    let piece = BoundaryPiece {
        primitives: (0..count).collect(),
    };
    let entity = world
        .spawn((Cell { key: CellKey::ROOT }, piece, PENDING_MINIMIZERS))
        .id();
    world
        .resource_mut::<CellIndex>()
        .0
        .insert(CellKey::ROOT, entity);
}

/// Splits each given leaf into its children, which inherit the primitives that meet them.
/// Returns the new leaves. Cells are spawned with the [`PENDING_MINIMIZERS`] link, which the
/// minimize stage overwrites in place (no archetype move for every cell).
pub fn split_leaves(world: &mut World, leaves: &[Entity]) -> Vec<(Entity, CellKey)> {
    let domain = *world.resource::<Domain>();
    let boundary = world.resource::<InputBoundary>().0.clone();
    let parents: Vec<(Entity, CellKey, &BoundaryPiece)> = leaves
        .iter()
        .map(|&e| {
            let entity = world.entity(e);
            (
                e,
                entity.get::<Cell>().unwrap().key,
                entity.get::<BoundaryPiece>().unwrap(),
            )
        })
        .collect();
    let children: Vec<(Cell, BoundaryPiece, CellMinimizers)> = parents
        .par_iter()
        .flat_map_iter(|&(_, key, piece)| {
            let boundary = &boundary;
            key.children(domain.dim).map(move |child| {
                (
                    Cell { key: child },
                    BoundaryPiece {
                        primitives: primitives_in(
                            boundary.as_ref(),
                            &domain,
                            child,
                            &piece.primitives,
                        ),
                    },
                    PENDING_MINIMIZERS,
                )
            })
        })
        .collect();
    let parent_keys: Vec<(Entity, CellKey)> = parents.iter().map(|&(e, k, _)| (e, k)).collect();
    for (entity, key) in parent_keys {
        world.despawn(entity);
        world.resource_mut::<CellIndex>().0.remove(&key);
    }
    let keys: Vec<CellKey> = children.iter().map(|(c, _, _)| c.key).collect();
    if let Some(mut since) = world.get_resource_mut::<SplitSinceBalance>() {
        since.record(leaves.len(), &keys);
    }
    let entities: Vec<Entity> = world.spawn_batch(children).collect();
    let mut index = world.resource_mut::<CellIndex>();
    index.0.reserve(keys.len());
    for (&key, &entity) in keys.iter().zip(&entities) {
        index.0.insert(key, entity);
    }
    entities.into_iter().zip(keys).collect()
}

/// The primitives among `candidates` that meet the cell, with a small tolerance so that a
/// primitive on a shared side is seen by both cells.
pub fn primitives_in(
    boundary: &dyn Boundary,
    domain: &Domain,
    key: CellKey,
    candidates: &[u32],
) -> SmallVec<[u32; 6]> {
    if candidates.is_empty() {
        return SmallVec::new();
    }
    let (lo, hi) = domain.cell_box(key);
    let pad = domain.cell_size(key) * 1e-6;
    let (lo, hi) = (lo - pad, hi + pad);
    candidates
        .iter()
        .copied()
        .filter(|&p| boundary.primitive_meets_box(p, lo, hi))
        .collect()
}

/// Splits, level after level, every leaf for which `crowded` says so; `crowded` sees the
/// cell's key and boundary primitives. Leaves listed in [`RefineRequests`] are split first.
/// Stops, leaving [`crate::limits::SizeRefused`], before a level that would pass the element
/// limit.
pub fn refine_with(world: &mut World, crowded: impl Fn(CellKey, &[u32]) -> bool + Sync) {
    refine_among(world, crowded, None);
}

/// [`refine_with`] looking, besides the requests, only at the leaves in `among` (all when
/// `None`) and at the cells their splits make.
pub fn refine_among(
    world: &mut World,
    crowded: impl Fn(CellKey, &[u32]) -> bool + Sync,
    among: Option<&FxHashSet<CellKey>>,
) {
    ensure_root(world);
    let requests = std::mem::take(&mut world.resource_mut::<RefineRequests>().0);
    if !requests.is_empty() {
        let index = world.resource::<CellIndex>();
        let mut entities: Vec<Entity> = requests
            .iter()
            .filter_map(|k| index.0.get(k).copied())
            .collect();
        entities.sort_unstable();
        entities.dedup();
        if crate::limits::refuse_split(world, entities.len()) {
            return;
        }
        split_leaves(world, &entities);
    }
    let mut frontier: Vec<(Entity, CellKey)> = {
        let mut query = world.query::<(Entity, &Cell)>();
        query
            .iter(world)
            .filter(|(_, c)| among.is_none_or(|keys| keys.contains(&c.key)))
            .map(|(e, c)| (e, c.key))
            .collect()
    };
    while !frontier.is_empty() {
        let to_split: Vec<Entity> = {
            let world: &World = world;
            frontier
                .par_iter()
                .filter(|&&(e, key)| {
                    let piece = world.get::<BoundaryPiece>(e).unwrap();
                    crowded(key, &piece.primitives)
                })
                .map(|&(e, _)| e)
                .collect()
        };
        if crate::limits::refuse_split(world, to_split.len()) {
            return;
        }
        frontier = split_leaves(world, &to_split);
    }
}

/// The contract after refine and balance: leaves with their primitives, indexed, tiling the
/// root.
pub fn contract(world: &mut World) -> Result<(), String> {
    let dim = resource::<Domain>(world)?.dim;
    let leaves = leaves(world);
    if leaves.is_empty() {
        return Err("no leaf cells (entities with `Cell`)".into());
    }
    let bare: Vec<CellKey> = leaves
        .iter()
        .filter(|&&(e, _)| world.get::<BoundaryPiece>(e).is_none())
        .map(|&(_, k)| k)
        .collect();
    if !bare.is_empty() {
        return Err(some(
            bare.len(),
            "leaf cells lack `BoundaryPiece`",
            bare.first(),
        ));
    }
    let index = resource::<CellIndex>(world)?;
    let unindexed: Vec<CellKey> = leaves
        .iter()
        .filter(|&&(e, k)| index.0.get(&k) != Some(&e))
        .map(|&(_, k)| k)
        .collect();
    if !unindexed.is_empty() || index.0.len() != leaves.len() {
        return Err(format!(
            "`CellIndex` has {} entries for {} leaf cells; {}",
            index.0.len(),
            leaves.len(),
            some(unindexed.len(), "leaves are not indexed", unindexed.first())
        ));
    }
    let covered: u128 = leaves
        .iter()
        .map(|(_, k)| u128::from(k.size()).pow(dim as u32))
        .sum();
    let root = u128::from(ROOT_UNITS).pow(dim as u32);
    if covered != root {
        return Err(format!(
            "the leaf cells cover {:.6} times the root cell instead of tiling it",
            covered as f64 / root as f64
        ));
    }
    Ok(())
}
