//! Components of minimizer entities (the dual vertices of leaf cells).

use bevy_ecs::prelude::*;

/// A dual vertex of a leaf cell: its centre inside or outside, a point on the boundary in a
/// boundary cell, or an extra minimizer near the centre of a lopsided boundary cell. Its
/// coordinates are in its [`Position`](super::Position).
#[derive(Component, Clone, Copy, Debug)]
pub struct Minimizer {
    /// The cell entity this minimizer belongs to.
    pub cell: Entity,
    /// True when the point lies on the input boundary (boundary cells' primary minimizers).
    pub on_boundary: bool,
    /// True for an extra minimizer.
    pub extra: bool,
}

/// Links a cell to its minimizer entities, with the mesh vertex numbers of both.
#[derive(Component, Clone, Copy, Debug)]
pub struct CellMinimizers {
    pub primary: Entity,
    pub extra: Option<Entity>,
}

/// Which sides of a lopsided cell are coned to its extra minimizer instead of the primary one:
/// bit k stands for the k-th edge (2D) or face (3D) of the cell's boundary, in the order the
/// connect stage walks them.
#[derive(Component, Clone, Copy, Debug, Default)]
pub struct ExtraSides(pub u32);
