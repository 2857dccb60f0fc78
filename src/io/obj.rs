//! OBJ stub (being written).
use std::io::Write;
use std::path::Path;
use crate::error::{Error, Result};
use crate::geometry::surface::Surface;
use crate::mesh::Mesh;

/// Reads a triangle surface.
pub fn read(path: &Path) -> Result<Surface> {
    Err(Error::Parse { path: path.to_owned(), message: "not implemented yet".into() })
}

/// Writes `mesh`.
pub fn write<const N: usize>(_w: &mut dyn Write, _mesh: &Mesh<N>) -> std::io::Result<()> {
    Err(std::io::Error::other("not implemented yet"))
}
