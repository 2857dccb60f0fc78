//! The stages' systems, one folder per stage: its `mod.rs` holds what both dimensions share,
//! `quadtree.rs` the 2D systems and `octree.rs` the 3D ones. The cell topology of each tree is
//! in [`quadtree`] and [`octree`]. Systems use components, resources, geometry and mesh types;
//! they never touch files.
//!
//! Most stages are exclusive systems (`fn(&mut World)`): they read the world, do their work in
//! parallel on rayon over plain data, then write entities back in one batch.

pub mod adjust;
pub mod balance;
pub mod connect;
pub mod contract;
pub mod extra_minimizer;
pub mod minimize;
pub mod octree;
pub mod quadtree;
pub mod quality;
pub mod refine;

use bevy_ecs::prelude::*;
use glam::DVec3;

use crate::components::{GridKey, Position, Sign, VertexId};
use crate::resources::GridIndex;

/// Read access to grid points by key, usable from many threads: from the adjust stage's flat
/// [`GridTable`](adjust::GridTable) when it matches the grid (one hash look-up), else from the
/// entities (a hash and an entity look-up per point).
pub enum GridView<'w> {
    Table(&'w adjust::GridTable),
    Entities {
        world: &'w World,
        index: &'w GridIndex,
    },
}

/// What the later stages need of one grid point.
#[derive(Clone, Copy, Debug)]
pub struct GridSample {
    pub key: GridKey,
    pub position: DVec3,
    pub sign: Sign,
    pub vertex: u32,
}

impl<'w> GridView<'w> {
    /// A view over the grid points of `world`.
    pub fn new(world: &'w World) -> GridView<'w> {
        match world.get_resource::<adjust::GridTable>() {
            Some(table) if table.matches(world) => GridView::Table(table),
            _ => GridView::Entities {
                world,
                index: world.resource::<GridIndex>(),
            },
        }
    }

    /// True when a grid point with this key exists.
    pub fn contains(&self, key: GridKey) -> bool {
        match self {
            GridView::Table(table) => table.contains(key),
            GridView::Entities { index, .. } => index.0.contains_key(&key),
        }
    }

    /// The grid point with this key, if it exists.
    pub fn get(&self, key: GridKey) -> Option<GridSample> {
        match self {
            GridView::Table(table) => table.get(key).copied(),
            GridView::Entities { world, index } => {
                let &entity = index.0.get(&key)?;
                let e = world.entity(entity);
                Some(GridSample {
                    key,
                    position: e.get::<Position>()?.0,
                    sign: *e.get::<Sign>()?,
                    vertex: e.get::<VertexId>()?.0,
                })
            }
        }
    }
}
