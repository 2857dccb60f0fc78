//! The 3D mesher: a closed triangle surface in, a tetrahedral mesh out.

use crate::error::{Error, Result};
use crate::geometry::surface::Surface;
use crate::options::Options;
use crate::report::MeshResult;

/// Meshes a closed surface.
pub fn mesh_surface(_surface: Surface, _options: &Options) -> Result<MeshResult<4>> {
    Err(Error::Geometry("3D meshing is not implemented yet".into()))
}
