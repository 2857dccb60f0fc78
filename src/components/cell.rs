//! Components of leaf-cell entities.

use bevy_ecs::prelude::*;
use smallvec::SmallVec;

use super::keys::CellKey;

/// A leaf cell of the quadtree / octree. Only leaves are entities: a split cell is despawned
/// and replaced by its children.
#[derive(Component, Clone, Copy, Debug)]
pub struct Cell {
    pub key: CellKey,
}

/// The input primitives (curve segments in 2D, surface triangles in 3D) that meet the cell,
/// inherited from the parent and filtered at each split. Cells away from the boundary have none.
#[derive(Component, Clone, Debug, Default)]
pub struct BoundaryPiece {
    pub primitives: SmallVec<[u32; 6]>,
}
