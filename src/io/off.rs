//! OFF stub (being written).
use std::path::Path;
use crate::error::{Error, Result};
use crate::geometry::surface::Surface;

/// Reads an OFF file.
pub fn read(path: &Path, _text: &str) -> Result<Surface> {
    Err(Error::Parse { path: path.to_owned(), message: "not implemented yet".into() })
}
