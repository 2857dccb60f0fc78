//! STL stub (being written).
use std::path::Path;
use crate::error::{Error, Result};
use crate::geometry::surface::Surface;

/// Reads an ASCII or binary STL file.
pub fn read(path: &Path, _bytes: &[u8]) -> Result<Surface> {
    Err(Error::Parse { path: path.to_owned(), message: "not implemented yet".into() })
}
