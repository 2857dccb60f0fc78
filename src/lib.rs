//! dcmesh: adaptive triangle and tetrahedral meshes with guaranteed angles, by
//! quadtree / octree dual contouring.
#![doc = include_str!("../README.md")]

pub mod check;
pub mod components;
pub mod enumerate2d;
pub mod enumerate3d;
pub mod error;
pub mod feedback;
pub mod geometry;
pub mod io;
pub mod limits;
pub mod mesh;
pub mod mesher;
pub mod options;
pub mod picture;
pub mod pipeline;
pub mod progress;
pub mod regions;
pub mod report;
pub mod resources;
pub mod shapes;
pub mod systems;
pub mod tet;
pub mod tri;

pub use bevy_ecs;
pub use error::{Error, Result};
pub use geometry::angles::{TET_MAX_DIHEDRAL, TET_MIN_DIHEDRAL, TRI_MAX_ANGLE, TRI_MIN_ANGLE};
pub use geometry::contour::{Contour, Segment};
pub use geometry::curve::Curve;
pub use glam;
pub use mesh::{BoundaryFacets, Mesh, Region, TetMesh, TriMesh};
pub use options::{InsideTest, Options, ProgressHook, RegionMode, RegionSelection};
pub use pipeline::{Pipeline, Stage, StageTiming};
pub use report::{MeshResult, Report};
