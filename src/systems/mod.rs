//! The stages' systems, one file per stage. Systems use components, resources, geometry and
//! mesh types; they never touch files.
//!
//! Most stages are exclusive systems (`fn(&mut World)`): they read the world, do their work in
//! parallel on rayon over plain data, then write entities back in one batch.

pub mod adjust;
pub mod balance;
pub mod connect;
pub mod extra_minimizer;
pub mod minimize;
pub mod octree;
pub mod quad;
pub mod quality;
pub mod refine;

use bevy_ecs::prelude::*;
use glam::DVec3;

use crate::components::{GridKey, Position, Sign, VertexId};
use crate::resources::GridIndex;

/// Read access to grid points by key, usable from many threads.
pub struct GridView<'w> {
    world: &'w World,
    index: &'w GridIndex,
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
        GridView {
            world,
            index: world.resource::<GridIndex>(),
        }
    }

    /// True when a grid point with this key exists.
    pub fn contains(&self, key: GridKey) -> bool {
        self.index.0.contains_key(&key)
    }

    /// The grid point with this key, if it exists.
    pub fn get(&self, key: GridKey) -> Option<GridSample> {
        let &entity = self.index.0.get(&key)?;
        let e = self.world.entity(entity);
        Some(GridSample {
            key,
            position: e.get::<Position>()?.0,
            sign: *e.get::<Sign>()?,
            vertex: e.get::<VertexId>()?.0,
        })
    }
}

/// Exact orientation of the triangle (a, b, c) in the xy plane: positive when counter-clockwise.
pub fn orient2(a: DVec3, b: DVec3, c: DVec3) -> f64 {
    robust::orient2d(
        robust::Coord { x: a.x, y: a.y },
        robust::Coord { x: b.x, y: b.y },
        robust::Coord { x: c.x, y: c.y },
    )
}

/// Smallest corner angle of a triangle, in degrees; 0 for a degenerate or inverted one.
pub fn min_angle_2d(a: DVec3, b: DVec3, c: DVec3) -> f64 {
    if orient2(a, b, c) <= 0.0 {
        return 0.0;
    }
    let angle = |p: DVec3, q: DVec3, r: DVec3| (q - p).angle_between(r - p).to_degrees();
    angle(a, b, c).min(angle(b, c, a)).min(angle(c, a, b))
}

/// Largest corner angle of a triangle, in degrees.
pub fn max_angle_2d(a: DVec3, b: DVec3, c: DVec3) -> f64 {
    let angle = |p: DVec3, q: DVec3, r: DVec3| (q - p).angle_between(r - p).to_degrees();
    angle(a, b, c).max(angle(b, c, a)).max(angle(c, a, b))
}

/// A quality score of a triangle that prefers angles inside the guaranteed range: the distance
/// (in degrees) by which its worst angle stays inside [19.47, 141.06], negative when outside.
pub fn angle_score_2d(a: DVec3, b: DVec3, c: DVec3) -> f64 {
    if orient2(a, b, c) <= 0.0 {
        return -180.0;
    }
    let low = min_angle_2d(a, b, c) - crate::TRI_MIN_ANGLE;
    let high = crate::TRI_MAX_ANGLE - max_angle_2d(a, b, c);
    low.min(high)
}
