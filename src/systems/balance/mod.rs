//! Balance stage: no two leaves that touch (across a side, an edge or a corner) differ by more
//! than one level. The 3D octree needs this *strong* balance; the quadtree uses the same rule,
//! which keeps a cell's polygon to at most eight vertices and its neighbours to a few shapes.
//!
//! # Contract
//!
//! - Reads: [`Domain`] (the dimension), the leaves and [`CellIndex`]; [`SplitSinceBalance`],
//!   the leaves split since the tree was last balanced (without it, every leaf is looked at).
//! - Writes: splits leaves as the refine stage does (same components, same index); leaves an
//!   empty [`SplitSinceBalance`] that [`split_leaves`] fills until the next balance.
//! - Checked after the stage ([`contract`]): the refine stage's contract, and no two touching
//!   leaves more than one level apart.

use bevy_ecs::prelude::*;
use rayon::prelude::*;
use smallvec::SmallVec;

use crate::components::keys::{MAX_DEPTH, neighbor_offsets};
use crate::components::{Cell, CellKey};
use crate::resources::{CellIndex, Domain};

use super::refine::split_leaves;
use crate::systems::contract::some;

/// Splits leaves until every leaf's neighbours are at most one level coarser. Runs from the
/// deepest level up, so each level is settled once.
pub fn balance_tree(world: &mut World) -> Result {
    balance_leaves(world);
    Ok(())
}

/// The leaves [`split_leaves`] made since [`balance_leaves`] last balanced the tree, so that the
/// next balance looks only at them: splitting never makes a leaf's surroundings coarser, so a
/// balanced tree can only lose its balance next to a new leaf. (Rescanning the whole tree on
/// every call cost the China map 0.17 s of its 1.16 s of CPU: the 2D refine stage balances
/// after each of its passes, and the repair rerun does it all again.)
#[derive(Resource, Debug, Default)]
pub struct SplitSinceBalance {
    pub(crate) leaves: Vec<CellKey>,
    /// [`CellIndex`]'s length that the splits recorded here leave: another length means the
    /// tree was changed some other way, and the next balance looks at every leaf.
    pub(crate) index_len: usize,
}

impl SplitSinceBalance {
    /// Records a split of `parents` leaves into `children` (called by [`split_leaves`]).
    pub(crate) fn record(&mut self, parents: usize, children: &[CellKey]) {
        self.leaves.extend_from_slice(children);
        self.index_len = (self.index_len + children.len()).saturating_sub(parents);
    }
}

/// [`balance_tree`]; returns the leaves it made (empty when it split none). Some may have
/// been split again: the keys that are not leaves are not leaves of the tree any more.
pub fn balance_leaves(world: &mut World) -> Vec<CellKey> {
    let mut made = Vec::new();
    let dim = world.resource::<Domain>().dim;
    let offsets = neighbor_offsets(dim);
    // Only the new leaves can touch a too-coarse leaf, if the tree was balanced before them.
    // (It stays in the world to record this balance's own splits.)
    if let Some(since) = world
        .remove_resource::<SplitSinceBalance>()
        .filter(|s| s.index_len == world.resource::<CellIndex>().0.len())
    {
        world.insert_resource(since);
    }
    let deepest = if let Some(new) = world.get_resource::<SplitSinceBalance>() {
        new.leaves.iter().map(|k| k.level).max().unwrap_or(0)
    } else {
        let mut q = world.query::<&Cell>();
        q.iter(world).map(|c| c.key.level).max().unwrap_or(0)
    };
    for level in (2..=deepest).rev() {
        // Splits at this level only make coarser cells finer, so a leaf with no too-coarse
        // neighbour keeps none: each round looks again only at the leaves the last one
        // flagged (a full rescan per round was a scan of the whole index per round).
        let index = world.resource::<CellIndex>();
        let mut leaves = match world.get_resource::<SplitSinceBalance>() {
            Some(new) => new_leaves_at(index, &new.leaves, level),
            None => leaves_at(index, level),
        };
        loop {
            let (targets, flagged) =
                too_coarse_among(world.resource::<CellIndex>(), &leaves, level, &offsets);
            if targets.is_empty() {
                break;
            }
            made.extend(
                split_leaves(world, &targets)
                    .into_iter()
                    .map(|(_, key)| key),
            );
            leaves = flagged;
        }
    }
    // Balanced now: from here on, the splits are recorded for the next balance.
    world.insert_resource(SplitSinceBalance {
        leaves: Vec::new(),
        index_len: world.resource::<CellIndex>().0.len(),
    });
    made
}

/// The keys among `new` that are leaves of `level`, each once.
fn new_leaves_at(index: &CellIndex, new: &[CellKey], level: u8) -> Vec<CellKey> {
    let mut leaves: Vec<CellKey> = new
        .iter()
        .filter(|k| k.level == level && index.0.contains_key(k))
        .copied()
        .collect();
    leaves.sort_unstable();
    leaves.dedup();
    leaves
}

/// The leaves of `level`.
fn leaves_at(index: &CellIndex, level: u8) -> Vec<CellKey> {
    index
        .0
        .keys()
        .filter(|k| k.level == level)
        .copied()
        .collect()
}

/// The leaves more than one level coarser than a leaf of `level` they touch, sorted.
fn too_coarse(index: &CellIndex, level: u8, offsets: &[[i32; 3]]) -> Vec<Entity> {
    too_coarse_among(index, &leaves_at(index, level), level, offsets).0
}

/// [`too_coarse`] for the given leaves of `level`, with the leaves that touch such a cell.
fn too_coarse_among(
    index: &CellIndex,
    leaves: &[CellKey],
    level: u8,
    offsets: &[[i32; 3]],
) -> (Vec<Entity>, Vec<CellKey>) {
    let found: Vec<(CellKey, SmallVec<[Entity; 4]>)> = leaves
        .par_iter()
        .filter_map(|&key| {
            let coarse: SmallVec<[Entity; 4]> = offsets
                .iter()
                .filter_map(|&offset| {
                    let wanted = key.neighbor(offset)?.ancestor(level - 1);
                    if index.0.contains_key(&wanted) {
                        return None;
                    }
                    // The leaf covering `wanted`, if it is coarser than `wanted`. Down to
                    // the deepest ancestor `wanted` shares with `key`, the ancestors are the
                    // leaf's own, never leaves: looking only below it saves most look-ups
                    // (walking to the root was a third of the 2D run's time).
                    let shared = shared_level(key, wanted);
                    (shared + 1..level - 1)
                        .rev()
                        .find_map(|l| index.0.get(&wanted.ancestor(l)).copied())
                })
                .collect();
            (!coarse.is_empty()).then_some((key, coarse))
        })
        .collect();
    let flagged = found.iter().map(|(key, _)| *key).collect();
    let mut coarse: Vec<Entity> = found.into_iter().flat_map(|(_, c)| c).collect();
    coarse.par_sort_unstable();
    coarse.dedup();
    (coarse, flagged)
}

/// The deepest level at which `a` and `b` have the same ancestor (0 for the root).
fn shared_level(a: CellKey, b: CellKey) -> u8 {
    let differ = (0..3).fold(0, |bits, axis| bits | (a.origin[axis] ^ b.origin[axis]));
    let level = MAX_DEPTH.saturating_sub((u32::BITS - differ.leading_zeros()) as u8);
    level.min(a.level).min(b.level)
}

/// The contract after balance: the refine stage's, and strong balance.
pub fn contract(world: &mut World) -> Result<(), String> {
    super::refine::contract(world)?;
    let dim = world.resource::<Domain>().dim;
    let offsets = neighbor_offsets(dim);
    let index = world.resource::<CellIndex>();
    let deepest = index.0.keys().map(|k| k.level).max().unwrap_or(0);
    for level in (2..=deepest).rev() {
        let coarse = too_coarse(index, level, &offsets);
        if !coarse.is_empty() {
            let example = coarse
                .first()
                .and_then(|&e| world.get::<Cell>(e))
                .map(|c| c.key);
            return Err(some(
                coarse.len(),
                &format!(
                    "leaf cells are more than one level coarser than a level-{level} leaf they touch"
                ),
                example,
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::resources::{InputBoundary, RefineRequests};
    use std::sync::Arc;

    /// A boundary with no primitives: only the tree shape matters here.
    struct Nothing;
    impl crate::geometry::Boundary for Nothing {
        fn primitive_count(&self) -> usize {
            0
        }
        fn closest_among(&self, _: glam::DVec3, _: &[u32]) -> Option<crate::geometry::BoundaryHit> {
            None
        }
        fn distance(&self, _: glam::DVec3) -> f64 {
            f64::INFINITY
        }
        fn closest(&self, p: glam::DVec3) -> crate::geometry::BoundaryHit {
            crate::geometry::BoundaryHit {
                point: p,
                distance: f64::INFINITY,
                primitive: 0,
            }
        }
        fn outward_normal(&self, _: u32) -> glam::DVec3 {
            glam::DVec3::Z
        }
        fn is_inside(&self, _: glam::DVec3) -> bool {
            false
        }
        fn primitive_meets_box(&self, _: u32, _: glam::DVec3, _: glam::DVec3) -> bool {
            false
        }
        fn bounds(&self) -> (glam::DVec3, glam::DVec3) {
            (glam::DVec3::ZERO, glam::DVec3::ONE)
        }
        fn primitive(&self, _: u32) -> smallvec::SmallVec<[glam::DVec3; 3]> {
            smallvec::SmallVec::new()
        }
    }

    fn world(dim: usize) -> World {
        let mut world = World::new();
        world.insert_resource(Domain::around(dim, glam::DVec3::ZERO, glam::DVec3::ONE));
        world.insert_resource(InputBoundary(Arc::new(Nothing)));
        world.init_resource::<CellIndex>();
        world.init_resource::<RefineRequests>();
        world
    }

    fn max_level_jump(world: &World, dim: usize) -> u8 {
        let index = world.resource::<CellIndex>();
        let mut worst = 0;
        for key in index.0.keys() {
            for offset in neighbor_offsets(dim) {
                let Some(n) = key.neighbor(offset) else {
                    continue;
                };
                let p = n.origin;
                if let Some((other, _)) = index.leaf_at(p, key.level) {
                    worst = worst.max(key.level.saturating_sub(other.level));
                }
            }
        }
        worst
    }

    #[test]
    fn shared_level_is_the_deepest_common_ancestor() {
        let root = CellKey::ROOT;
        let quarters: Vec<CellKey> = root.children(2).collect();
        let a = quarters[0].children(2).nth(3).unwrap();
        let b = quarters[0].children(2).nth(1).unwrap();
        assert_eq!(shared_level(a, b), 1, "siblings' parent");
        assert_eq!(
            shared_level(a, quarters[3]),
            0,
            "other quarters meet at the root"
        );
        assert_eq!(shared_level(a, a), a.level);
        assert_eq!(shared_level(a, quarters[0]), 1, "an ancestor");
        for level in 0..=a.level {
            let same = a.ancestor(level) == b.ancestor(level);
            assert_eq!(same, level <= shared_level(a, b), "level {level}");
        }
    }

    #[test]
    fn a_deep_corner_cell_is_balanced() {
        for dim in [2, 3] {
            let mut world = world(dim);
            crate::systems::refine::ensure_root(&mut world);
            // Refine towards the centre of the root down to level 6: the deep cells end up
            // next to level-1 cells across the centre.
            let half = crate::components::keys::ROOT_UNITS / 2;
            let centre = if dim == 3 {
                [half, half, half]
            } else {
                [half, half, 0]
            };
            for _ in 0..6 {
                let deepest = {
                    let index = world.resource::<CellIndex>();
                    let key = index.leaf_at(centre, 0).unwrap();
                    vec![key.1]
                };
                split_leaves(&mut world, &deepest);
            }
            assert!(max_level_jump(&world, dim) > 1);
            balance_tree(&mut world).unwrap();
            assert_eq!(max_level_jump(&world, dim), 1, "dim {dim}");
        }
    }
}
