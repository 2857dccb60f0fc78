//! Connect stage: the elements around every grid edge, triangles in [`quadtree`] and
//! tetrahedra in [`octree`].

pub mod octree;
pub mod quadtree;
