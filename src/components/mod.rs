//! Data only: the components of cell, grid-point and minimizer entities, and their keys.
//!
//! Systems in [`crate::systems`] read and write these; nothing here has behaviour beyond
//! small accessors.

pub mod cell;
pub mod grid_point;
pub mod keys;
pub mod minimizer;

pub use cell::{BoundaryPiece, Cell};
pub use grid_point::{GridPoint, GridSize, Position, Sign, VertexId};
pub use keys::{CellKey, GridKey};
pub use minimizer::{CellMinimizers, ExtraSides, Minimizer};
