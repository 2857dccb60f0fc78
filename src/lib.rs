//! dcmesh: adaptive triangle and tetrahedral meshes with guaranteed angles, by
//! quadtree / octree dual contouring.
#![doc = include_str!("../README.md")]

pub mod check;
pub mod components;
pub mod enumerate2d;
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
pub use geometry::contour::{Contour, Segment};
pub use geometry::curve::Curve;
pub use glam;
pub use mesh::{BoundaryFacets, Mesh, Region, TetMesh, TriMesh};
pub use options::{InsideTest, Options, ProgressHook, RegionMode, RegionSelection};
pub use pipeline::{Pipeline, Stage, StageTiming};
pub use report::{MeshResult, Report};

/// Smallest triangle angle the 2D method guarantees on smooth curves, in degrees.
pub const TRI_MIN_ANGLE: f64 = 19.47;
/// Largest triangle angle the 2D method guarantees on smooth curves, in degrees.
pub const TRI_MAX_ANGLE: f64 = 141.06;
/// Smallest dihedral angle the 3D method aims for on smooth surfaces, in degrees.
pub const TET_MIN_DIHEDRAL: f64 = 12.04;
/// Largest dihedral angle the 3D method aims for on smooth surfaces, in degrees.
pub const TET_MAX_DIHEDRAL: f64 = 129.25;
