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

/// Side of the input boundary: inside, outside, or snapped onto it. With touching polygons
/// (several materials) the inside is one sign per material: [`Sign::Inside`] is label 1 and
/// [`Sign::Material`] the others ([`crate::geometry::Boundary::label`]).
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Sign {
    Inside,
    Outside,
    OnBoundary,
    /// Inside the material of this label (2 or more).
    Material(u32),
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

    /// The sign of a point off the boundary with material label `label` (0 outside).
    pub fn of_label(label: u32) -> Sign {
        match label {
            0 => Sign::Outside,
            1 => Sign::Inside,
            k => Sign::Material(k),
        }
    }

    /// The material label: 0 outside, 1 inside, k for `Material(k)`; `u32::MAX` on the
    /// boundary.
    pub fn label(self) -> u32 {
        match self {
            Sign::Outside => 0,
            Sign::Inside => 1,
            Sign::Material(k) => k,
            Sign::OnBoundary => u32::MAX,
        }
    }
}
