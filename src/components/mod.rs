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

/// Registers every component type, so that queries over a stage's optional components work
/// even before the first entity has one.
pub fn register_all(world: &mut bevy_ecs::world::World) {
    world.register_component::<Cell>();
    world.register_component::<BoundaryPiece>();
    world.register_component::<GridPoint>();
    world.register_component::<Position>();
    world.register_component::<GridSize>();
    world.register_component::<Sign>();
    world.register_component::<VertexId>();
    world.register_component::<Minimizer>();
    world.register_component::<CellMinimizers>();
    world.register_component::<ExtraSides>();
}
