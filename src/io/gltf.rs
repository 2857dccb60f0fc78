//! glTF stub (being written).
use std::path::Path;
use crate::error::{Error, Result};
use crate::geometry::surface::Surface;

/// Reads all mesh primitives of a glTF / GLB file.
pub fn read(path: &Path) -> Result<Surface> {
    Err(Error::Parse { path: path.to_owned(), message: "not implemented yet".into() })
}
