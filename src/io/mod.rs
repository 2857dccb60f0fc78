//! Reading inputs and writing meshes, one file per format; the format is chosen by extension.
//!
//! Every writer goes through [`write_atomic`]: the output appears complete or not at all.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::geometry::contour::Contour;
use crate::geometry::surface::Surface;
use crate::mesh::Mesh;

// One Cargo feature per format family (all on with `io`); `cells` and `medit` hold what the
// mesh formats share and have no dependency, so they are always built.
#[cfg_attr(not(feature = "io"), allow(dead_code))]
pub mod cells;
#[cfg(feature = "geojson")]
pub mod geojson;
#[cfg(feature = "gltf")]
pub mod gltf;
#[cfg(feature = "inp")]
pub mod inp;
#[cfg_attr(not(feature = "io"), allow(dead_code))]
pub mod medit;
#[cfg(feature = "msh")]
pub mod msh;
#[cfg(any(feature = "node", feature = "poly"))]
pub mod node;
#[cfg(feature = "obj")]
pub mod obj;
#[cfg(feature = "off")]
pub mod off;
#[cfg(feature = "ply")]
pub mod ply;
#[cfg(feature = "poly")]
pub mod poly;
#[cfg(feature = "stl")]
pub mod stl;
#[cfg(feature = "svg")]
pub mod svg;
#[cfg(feature = "vtk")]
pub mod vtk;
#[cfg(feature = "vtu")]
pub mod vtu;

pub use cells::{AnyMesh, MeshData};

/// Lower-case extension of `path`, or "" when it has none.
pub fn extension(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase()
}

/// A parser's message as an error naming the file.
#[cfg_attr(not(feature = "io"), allow(dead_code))]
fn parse_error(path: &Path) -> impl Fn(String) -> Error + '_ {
    move |message| Error::Parse {
        path: path.to_owned(),
        message,
    }
}

#[cfg_attr(not(feature = "io"), allow(dead_code))]
fn read_text(path: &Path) -> Result<String> {
    let bytes = read_bytes(path)?;
    String::from_utf8(bytes).map_err(|_| Error::Parse {
        path: path.to_owned(),
        message: "the file is not UTF-8 text".into(),
    })
}

#[cfg_attr(not(feature = "io"), allow(dead_code))]
fn read_bytes(path: &Path) -> Result<Vec<u8>> {
    let bytes = std::fs::read(path).map_err(|source| Error::Io {
        path: path.to_owned(),
        source,
    })?;
    if bytes.iter().all(u8::is_ascii_whitespace) {
        return Err(Error::InvalidInput {
            path: path.to_owned(),
            message: "the file is empty".into(),
        });
    }
    Ok(bytes)
}

/// Reads the closed outlines of a 2D input: `.svg`, `.geojson` / `.json`, or Triangle's
/// `.poly` (its segments joined into loops).
#[cfg_attr(not(feature = "io"), allow(unreachable_code, unused_variables))]
pub fn read_contours(path: &Path) -> Result<Vec<Contour>> {
    let contours: Vec<Contour> = match extension(path).as_str() {
        #[cfg(feature = "svg")]
        "svg" => svg::read(path, &read_text(path)?)?,
        #[cfg(feature = "geojson")]
        "geojson" | "json" => geojson::read(path, &read_text(path)?)?,
        #[cfg(feature = "poly")]
        "poly" => poly::read(&read_bytes(path)?).map_err(parse_error(path))?,
        other => {
            return Err(Error::Parse {
                path: path.to_owned(),
                message: format!(
                    "unknown 2D input format '.{other}' (expected .svg, .geojson, .json or .poly)"
                ),
            });
        }
    };
    if contours.is_empty() {
        return Err(Error::InvalidInput {
            path: path.to_owned(),
            message: "no closed outline found".into(),
        });
    }
    Ok(contours)
}

/// Reads a closed triangle surface: `.obj`, `.gltf`, `.glb`, `.stl`, `.off`, `.ply` or the
/// triangles of a Gmsh `.msh`.
/// The surface is not validated here; see [`Surface::validate`].
#[cfg_attr(not(feature = "io"), allow(unreachable_code, unused_variables))]
pub fn read_surface(path: &Path) -> Result<Surface> {
    let surface = match extension(path).as_str() {
        #[cfg(feature = "obj")]
        "obj" => {
            read_bytes(path)?;
            obj::read(path)?
        }
        #[cfg(feature = "gltf")]
        "gltf" | "glb" => {
            read_bytes(path)?;
            gltf::read(path)?
        }
        #[cfg(feature = "stl")]
        "stl" => stl::read(path, &read_bytes(path)?)?,
        #[cfg(feature = "off")]
        "off" => off::read(path, &read_text(path)?)?,
        #[cfg(feature = "ply")]
        "ply" => ply::read(&read_bytes(path)?).map_err(parse_error(path))?,
        #[cfg(feature = "msh")]
        "msh" => msh::read_surface(&read_bytes(path)?).map_err(parse_error(path))?,
        other => {
            return Err(Error::Parse {
                path: path.to_owned(),
                message: format!(
                    "unknown surface format '.{other}' (expected .obj, .gltf, .glb, .stl, .off, \
                     .ply or .msh)"
                ),
            });
        }
    };
    Ok(surface)
}

/// Mesh formats [`read_mesh`] knows, for messages.
const MESH_INPUTS: &str = ".vtu, .vtk, .msh, .mesh, or .node with its .ele";

/// Reads a triangle or tetrahedral mesh: `.vtu`, legacy `.vtk`, Gmsh `.msh` (2.2 or 4.1,
/// ASCII or binary), Medit `.mesh`, or TetGen / Triangle `.node` with the `.ele` beside it
/// (either name may be given).
#[cfg_attr(not(feature = "io"), allow(unreachable_code, unused_variables))]
pub fn read_mesh(path: &Path) -> Result<AnyMesh> {
    let ext = extension(path);
    let data: Result<MeshData, String> = match ext.as_str() {
        #[cfg(feature = "vtu")]
        "vtu" => vtu::read(&read_bytes(path)?),
        #[cfg(feature = "vtk")]
        "vtk" => vtk::read(&read_bytes(path)?),
        #[cfg(feature = "msh")]
        "msh" => msh::read(&read_bytes(path)?),
        #[cfg(feature = "medit")]
        "mesh" => medit::read(&read_bytes(path)?),
        #[cfg(feature = "node")]
        "node" | "ele" => {
            let nodes = path.with_extension("node");
            let elements = path.with_extension("ele");
            let points = node::read_nodes(&read_bytes(&nodes)?).map_err(parse_error(&nodes))?;
            let data = node::read_elements(&read_bytes(&elements)?, points)
                .map_err(parse_error(&elements))?;
            Ok(data)
        }
        other => {
            return Err(Error::Parse {
                path: path.to_owned(),
                message: format!("unknown mesh format '.{other}' (expected {MESH_INPUTS})"),
            });
        }
    };
    data.and_then(MeshData::into_mesh)
        .map_err(parse_error(path))
}

/// The output formats, for messages.
pub const MESH_OUTPUTS: &str = ".vtu, .vtk, .msh (Gmsh 4.1), .mesh (Medit), .inp (Abaqus), \
                                .obj or .ply";

/// Writes `mesh` in the format given by the extension of `path` (see [`MESH_OUTPUTS`]);
/// `binary` selects the binary form of `.msh` and `.vtk`.
#[cfg_attr(not(feature = "io"), allow(unreachable_code, unused_variables))]
pub fn write_mesh_as<const N: usize>(path: &Path, mesh: &Mesh<N>, binary: bool) -> Result<()> {
    match extension(path).as_str() {
        #[cfg(feature = "vtu")]
        "vtu" => write_atomic(path, |w| vtu::write(w, mesh)),
        #[cfg(feature = "vtk")]
        "vtk" => write_atomic(path, |w| vtk::write(w, mesh, binary)),
        #[cfg(feature = "msh")]
        "msh" => write_atomic(path, |w| msh::write(w, mesh, binary)),
        #[cfg(feature = "medit")]
        "mesh" => write_atomic(path, |w| medit::write(w, mesh)),
        #[cfg(feature = "inp")]
        "inp" => write_atomic(path, |w| inp::write(w, mesh)),
        #[cfg(feature = "obj")]
        "obj" => write_atomic(path, |w| obj::write(w, mesh)),
        #[cfg(feature = "ply")]
        "ply" => write_atomic(path, |w| ply::write(w, mesh)),
        other => Err(Error::Options(format!(
            "{}: unknown output format '.{other}' (expected {MESH_OUTPUTS})",
            path.display()
        ))),
    }
}

/// [`write_mesh_as`] in the ASCII form.
pub fn write_mesh<const N: usize>(path: &Path, mesh: &Mesh<N>) -> Result<()> {
    write_mesh_as(path, mesh, false)
}

/// True when [`write_mesh`] knows the extension of `path`.
pub fn is_mesh_format(path: &Path) -> bool {
    match extension(path).as_str() {
        #[cfg(feature = "vtu")]
        "vtu" => true,
        #[cfg(feature = "vtk")]
        "vtk" => true,
        #[cfg(feature = "msh")]
        "msh" => true,
        #[cfg(feature = "medit")]
        "mesh" => true,
        #[cfg(feature = "inp")]
        "inp" => true,
        #[cfg(feature = "obj")]
        "obj" => true,
        #[cfg(feature = "ply")]
        "ply" => true,
        _ => false,
    }
}

/// Writes through `write` into a temporary file beside `path`, then renames it over `path`,
/// so that a failure never leaves a half-written output behind.
pub fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<()> {
    let io_error = |source| Error::Io {
        path: path.to_owned(),
        source,
    };
    let file_name = path
        .file_name()
        .ok_or_else(|| Error::Options(format!("{}: not a file path", path.display())))?;
    let mut temp_name = std::ffi::OsString::from(".");
    temp_name.push(file_name);
    temp_name.push(format!(".{}.tmp", std::process::id()));
    let temp: PathBuf = path.with_file_name(temp_name);
    let result = (|| {
        let mut out = BufWriter::with_capacity(1 << 20, File::create(&temp)?);
        write(&mut out)?;
        out.into_inner().map_err(|e| e.into_error())?.sync_all()?;
        std::fs::rename(&temp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&temp);
    }
    result.map_err(io_error)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn failed_write_leaves_no_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.vtu");
        let result = write_atomic(&path, |w| {
            w.write_all(b"partial")?;
            Err(std::io::Error::other("boom"))
        });
        assert!(result.is_err());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }

    #[test]
    fn write_replaces_atomically() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.txt");
        write_atomic(&path, |w| w.write_all(b"hello")).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"hello");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }
}
