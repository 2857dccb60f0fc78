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

#[cfg(feature = "io")]
pub mod fuzz;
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
/// so that a failure never leaves a half-written output behind and an earlier output stays
/// intact until the new one is complete.
///
/// What a kill leaves: on Linux the data goes into an unnamed file (`O_TMPFILE`), which the
/// kernel frees when the process dies, so even `SIGKILL` while writing leaves nothing. The
/// file gets a name (`.NAME.PID.tmp`) only for the instant between linking and renaming it;
/// elsewhere, or where the file system has no unnamed files, it has that name from the start.
/// A named temporary file whose process is gone is removed by the next write beside it.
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
    remove_stale_temps(path);
    let temp: PathBuf = path.with_file_name(temp_name(file_name, std::process::id()));
    let unnamed = unnamed_file(path);
    let named = unnamed.is_none();
    let result = (|| {
        let file = match unnamed {
            Some(file) => file,
            None => File::create(&temp)?,
        };
        let mut out = BufWriter::with_capacity(1 << 20, file);
        write(&mut out)?;
        let file = out.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        if !named {
            // A file of this name can only be left by a dead process that had our pid.
            let _ = std::fs::remove_file(&temp);
            link_unnamed(&file, &temp)?;
        }
        std::fs::rename(&temp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&temp);
    }
    result.map_err(io_error)
}

/// `.NAME.PID.tmp`: hidden, and tells which process wrote it.
fn temp_name(file_name: &std::ffi::OsStr, pid: u32) -> std::ffi::OsString {
    let mut name = std::ffi::OsString::from(".");
    name.push(file_name);
    name.push(format!(".{pid}.tmp"));
    name
}

/// Removes the temporary files of [`write_atomic`] beside `path` whose process has died
/// (Linux only: elsewhere there is no cheap way to tell, and they are left).
fn remove_stale_temps(path: &Path) {
    if !Path::new("/proc/self").exists() {
        return;
    }
    let (Some(file_name), Some(name)) =
        (path.file_name(), path.file_name().and_then(|n| n.to_str()))
    else {
        return;
    };
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let prefix = format!(".{name}.");
    for entry in entries.flatten() {
        let entry_name = entry.file_name();
        let Some(pid) = entry_name
            .to_str()
            .and_then(|n| n.strip_prefix(&prefix))
            .and_then(|n| n.strip_suffix(".tmp"))
            .and_then(|n| n.parse::<u32>().ok())
        else {
            continue;
        };
        if entry_name == temp_name(file_name, pid) && !Path::new(&format!("/proc/{pid}")).exists() {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

/// An unnamed file in the directory of `path`, when the system has them.
#[cfg(target_os = "linux")]
fn unnamed_file(path: &Path) -> Option<File> {
    use std::os::unix::fs::OpenOptionsExt;
    if !Path::new("/proc/self/fd").exists() {
        return None;
    }
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    std::fs::OpenOptions::new()
        .write(true)
        .custom_flags(libc::O_TMPFILE)
        .open(dir)
        .ok()
}

#[cfg(not(target_os = "linux"))]
fn unnamed_file(_path: &Path) -> Option<File> {
    None
}

/// Gives the unnamed `file` the name `temp` (through its `/proc/self/fd` entry, which needs
/// no privilege).
#[cfg(target_os = "linux")]
fn link_unnamed(file: &File, temp: &Path) -> std::io::Result<()> {
    use std::os::fd::AsRawFd;
    use std::os::unix::ffi::OsStrExt;
    let source = std::ffi::CString::new(format!("/proc/self/fd/{}", file.as_raw_fd()))?;
    let target = std::ffi::CString::new(temp.as_os_str().as_bytes())?;
    // SAFETY: both arguments are valid NUL-terminated paths that outlive the call.
    let status = unsafe {
        libc::linkat(
            libc::AT_FDCWD,
            source.as_ptr(),
            libc::AT_FDCWD,
            target.as_ptr(),
            libc::AT_SYMLINK_FOLLOW,
        )
    };
    if status == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}

#[cfg(not(target_os = "linux"))]
fn link_unnamed(_file: &File, _temp: &Path) -> std::io::Result<()> {
    unreachable!("no unnamed files here")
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
    fn stale_temporary_files_are_removed_by_the_next_write() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.vtu");
        // Above any pid_max: no such process lives.
        let stale = dir.path().join(".out.vtu.4294967295.tmp");
        let alive = dir
            .path()
            .join(format!(".out.vtu.{}.tmp", std::process::id()));
        let other = dir.path().join(".other.vtu.4294967295.tmp");
        for p in [&stale, &alive, &other] {
            std::fs::write(p, b"left by a killed run").unwrap();
        }
        write_atomic(&path, |w| w.write_all(b"new")).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"new");
        assert!(!stale.exists(), "a dead process's file is removed");
        assert!(other.exists(), "another output's file is not touched");
        // A file with our own pid was left by an earlier process that had it: replaced.
        assert!(!alive.exists());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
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
