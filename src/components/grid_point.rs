//! Components of grid-point entities (corners of leaf cells).

use bevy_ecs::prelude::*;
use glam::DVec3;

use super::keys::GridKey;

/// A grid point: a corner of one or more leaf cells, identified by its integer key.
#[derive(Component, Clone, Copy, Debug)]
pub struct GridPoint {
    pub key: GridKey,
}

/// Where a vertex is now (grid points move in the adjust stage). z = 0 in 2D. Grid points and
/// minimizers both have one.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct Position(pub DVec3);

/// The index of a grid point or minimizer among the output mesh's vertices.
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq)]
pub struct VertexId(pub u32);

/// grid(i) of the paper: the shortest cell edge that has this point as an end.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct GridSize(pub f64);

/// Side of the input boundary: inside, outside, or snapped onto it.
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Sign {
    Inside,
    Outside,
    OnBoundary,
}

impl Sign {
    /// True for a point snapped onto the boundary.
    pub fn is_zero(self) -> bool {
        self == Sign::OnBoundary
    }

    /// The sign of a point off the boundary.
    pub fn of_side(inside: bool) -> Sign {
        if inside { Sign::Inside } else { Sign::Outside }
    }
}
