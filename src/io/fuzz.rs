//! Entry points of the fuzz targets (`fuzz/`) and of their regression tests
//! (`tests/fuzz_regressions.rs`), so that both run exactly the same code.
//!
//! Inputs go through a temporary file and the public readers, as a file given on the command
//! line would.

use std::sync::atomic::{AtomicU64, Ordering};

use crate::options::Options;

/// The readers, by the extension that selects them.
pub const READERS: [&str; 6] = ["svg", "geojson", "obj", "stl", "off", "gltf"];

/// What a reader made of the bytes.
pub enum Parsed {
    Contours(Vec<crate::Contour>),
    Surface(crate::geometry::surface::Surface),
}

/// Reads `data` as a file with extension `ext`; `Err` carries the reader's message.
pub fn read(ext: &str, data: &[u8]) -> Result<Parsed, String> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let dir = std::env::temp_dir();
    let path = dir.join(format!(
        "dcmesh-fuzz-{}-{}.{ext}",
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    std::fs::write(&path, data).map_err(|e| e.to_string())?;
    let parsed = if matches!(ext, "svg" | "geojson" | "json") {
        super::read_contours(&path).map(Parsed::Contours)
    } else {
        super::read_surface(&path).map(Parsed::Surface)
    };
    let _ = std::fs::remove_file(&path);
    parsed.map_err(|e| e.to_string())
}

/// The first byte picks a reader from [`READERS`], the rest is the file; whatever parses is
/// meshed at a small level on one thread and checked. Returns the number of elements, or the
/// message of the refusal. An invalid mesh is not an error here: the CLI refuses to write it.
pub fn mesh(data: &[u8]) -> Result<usize, String> {
    let Some((&selector, file)) = data.split_first() else {
        return Err("no input".into());
    };
    let ext = READERS[selector as usize % READERS.len()];
    let small = |options: Options| Options {
        max_level: 4,
        min_level: 2,
        threads: 1,
        ..options
    };
    match read(ext, file)? {
        Parsed::Contours(contours) => {
            let result = crate::tri::mesh_contours(&contours, &small(Options::tri()))
                .map_err(|e| e.to_string())?;
            Ok(result.report().elements)
        }
        Parsed::Surface(surface) => {
            let result = crate::tet::mesh_surface(surface, &small(Options::tet()))
                .map_err(|e| e.to_string())?;
            Ok(result.report().elements)
        }
    }
}
