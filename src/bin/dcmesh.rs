//! The `dcmesh` command line: `dcmesh tri` for closed curves, `dcmesh tet` for closed surfaces,
//! `dcmesh check` for any triangle or tetrahedral mesh.

use std::alloc::{GlobalAlloc, Layout, System};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};
use dcmesh::options::FillRule;
use dcmesh::{Error, InsideTest, MeshResult, Options, RegionMode, RegionSelection};

use dcmesh::progress;

/// The system allocator, except that a failed allocation ends the run with one line naming
/// `--max-elements` instead of Rust's abort and trace. The estimate of `dcmesh::limits` is
/// meant to refuse such runs first; this is what is left where it falls short (or where an
/// explicit `--max-elements` was too high). Nothing here uses fallible allocation
/// (`try_reserve`), which this would turn into the same exit.
struct Allocator;

#[global_allocator]
static ALLOCATOR: Allocator = Allocator;

// SAFETY: every call is forwarded to `System` with the caller's arguments unchanged.
unsafe impl GlobalAlloc for Allocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        succeeded(unsafe { System.alloc(layout) }, layout.size())
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        succeeded(unsafe { System.alloc_zeroed(layout) }, layout.size())
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        succeeded(unsafe { System.realloc(ptr, layout, new_size) }, new_size)
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

/// `ptr`, unless it is null: then the message, and exit 1 without running anything that could
/// allocate (an output being written is an unnamed file, which the kernel drops).
fn succeeded(ptr: *mut u8, bytes: usize) -> *mut u8 {
    if ptr.is_null() {
        use std::io::Write;
        let mut buffer = [0u8; 200];
        let mut rest = &mut buffer[..];
        let _ = writeln!(
            rest,
            "dcmesh: error: out of memory ({bytes} bytes more could not be had); \
             lower --max-elements or --max-level"
        );
        let len = 200 - rest.len();
        let _ = std::io::stderr().write_all(&buffer[..len]);
        // SAFETY: ends the process; no Rust state is used afterwards.
        unsafe { libc::_exit(1) }
    }
    ptr
}

#[derive(Parser)]
#[command(
    name = "dcmesh",
    version,
    about = "Adaptive triangle and tetrahedral meshes with guaranteed angles (octree dual contouring)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Triangulate the inside and/or outside of closed curves (.svg, .geojson, .json, .poly).
    Tri(Common),
    /// Tetrahedralize the inside and/or outside of closed surfaces (.obj, .gltf, .glb, .stl,
    /// .off, .ply, .msh).
    Tet(Common),
    /// Check any triangle or tetrahedral mesh (.vtu, .vtk, .msh, .mesh, .node + .ele) with
    /// the invariants and measures of the meshing report. Exits with 2 when it is invalid.
    Check(CheckArgs),
}

#[derive(Args)]
struct CheckArgs {
    /// The mesh to check.
    mesh: PathBuf,
    /// Write the JSON report here (the keys of the meshing report).
    #[arg(long)]
    report: Option<PathBuf>,
    /// Write the angle (2D) or dihedral (3D) histogram here as SVG.
    #[arg(long)]
    histogram: Option<PathBuf>,
    /// Print nothing but errors.
    #[arg(long, short)]
    quiet: bool,
}

#[derive(Args)]
struct Common {
    /// Input file.
    input: PathBuf,
    /// Output mesh; the format follows the extension: .vtu, .vtk, .msh (Gmsh 4.1), .mesh
    /// (Medit), .inp (Abaqus), or .obj / .ply (the region boundary triangles; 2D: the
    /// triangles).
    #[arg(short, long)]
    output: PathBuf,
    /// Write .msh and .vtk in their binary form.
    #[arg(long)]
    binary: bool,
    /// Write the angle (2D) or dihedral (3D) histogram here as SVG.
    #[arg(long)]
    histogram: Option<PathBuf>,
    /// 2D: write the mesh here as SVG, regions coloured and boundary drawn.
    #[arg(long)]
    picture: Option<PathBuf>,
    /// Which region to mesh: interior, exterior (out to the root box) or both (tagged 1 and 2).
    #[arg(long, default_value = "interior")]
    region: RegionSelection,
    /// How elements are tagged: parity (1 inside, 2 outside) or nested (one tag per region
    /// between nested boundaries: a shell's cavity, a part inside a part).
    #[arg(long, default_value = "parity")]
    regions: RegionMode,
    /// Longest element edge allowed anywhere, in input units.
    #[arg(long)]
    max_size: Option<f64>,
    /// Smallest cell side the tolerance may refine the boundary to, in input units.
    #[arg(long)]
    min_size: Option<f64>,
    /// Root box: xmin,ymin,xmax,ymax (tet: xmin,ymin,zmin,xmax,ymax,zmax); a square (cube)
    /// containing the input. Default: the input's box with a margin of a quarter of its extent.
    #[arg(long = "box", value_delimiter = ',', allow_hyphen_values = true)]
    bbox: Option<Vec<f64>>,
    /// Deepest tree level the size function may reach.
    #[arg(long)]
    max_level: Option<u8>,
    /// Every cell is refined at least to this level.
    #[arg(long)]
    min_level: Option<u8>,
    /// Geometric tolerance relative to the input's bounding-box diagonal (2D: chord error of
    /// the curve sampling; 3D: feature-sensitive error threshold).
    #[arg(long)]
    tolerance: Option<f64>,
    /// Write a JSON quality report here.
    #[arg(long)]
    report: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Print nothing but warnings and errors (no summary line, no progress bars).
    #[arg(long, short)]
    quiet: bool,
    /// Exit with status 3 when the mesh has angles outside the target (the mesh is written).
    #[arg(long)]
    strict: bool,
    /// Skip the quality stage (vertex moves after connect).
    #[arg(long)]
    no_quality: bool,
    /// Do not insert extra minimizers.
    #[arg(long)]
    no_extra_minimizers: bool,
    /// 3D: how inside is decided: strict (closed, manifold, not self-intersecting surfaces
    /// only) or winding (generalized winding number above 1/2: open, overlapping and
    /// self-intersecting surfaces too).
    #[arg(long, default_value = "strict")]
    inside: InsideTest,
    /// Refuse runs estimated to make more elements than this (default: what fits the memory
    /// available, or half the `ulimit -v` address space, at 1 kB per element).
    #[arg(long)]
    max_elements: Option<usize>,
    /// 2D: refuse outlines that touch or cross themselves instead of repairing them.
    #[arg(long)]
    no_repair: bool,
    /// 2D: fill rule of the repair: evenodd or nonzero.
    #[arg(long, default_value = "evenodd")]
    fill: FillRule,
}

/// Exit status when `--strict` finds angles outside the target.
const STRICT_FAILURE: u8 = 3;

impl Common {
    fn options(&self, dimension: usize) -> Result<Options, String> {
        let mut options = if dimension == 2 {
            Options::tri()
        } else {
            Options::tet()
        };
        options.region = self.region;
        if let Some(level) = self.max_level {
            options.set_max_level(level);
        }
        if let Some(level) = self.min_level {
            options.min_level = level;
        }
        if let Some(t) = self.tolerance {
            options.tolerance = t;
        }
        options.threads = self.threads;
        options.quality = !self.no_quality;
        options.extra_minimizers = !self.no_extra_minimizers;
        options.inside = self.inside;
        options.repair = !self.no_repair;
        options.fill = self.fill;
        if let Some(n) = self.max_elements {
            options.max_elements = n;
        }
        options.regions = self.regions;
        options.max_size = self.max_size;
        options.min_size = self.min_size;
        if let Some(values) = &self.bbox {
            options
                .set_bbox(values, dimension)
                .map_err(|e| format!("--box {e}"))?;
        }
        Ok(options)
    }
}

/// Above this size glibc maps every allocation on its own, so that a freed stage buffer goes
/// back to the system. Its default threshold grows to 32 MiB after the first large free, and
/// the freed buffers then stay resident: measured on the bunny at level 7, 278 MB peak
/// instead of 224 MB, for 0.2 s more system time.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
const MMAP_THRESHOLD: i32 = 256 << 10;

fn main() -> ExitCode {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only sets an allocator parameter; nothing has been allocated yet that
    // the change could affect (it applies to later allocations).
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, MMAP_THRESHOLD);
    }
    let cli = Cli::parse();
    let outcome = match &cli.command {
        Command::Tri(args) => run(args, 2),
        Command::Tet(args) => run(args, 3),
        Command::Check(args) => check(args).map(|valid| {
            if valid {
                Verdict::Good
            } else {
                Verdict::Invalid
            }
        }),
    };
    match outcome {
        Ok(Verdict::Good) => ExitCode::SUCCESS,
        Ok(Verdict::Invalid) => ExitCode::from(2),
        Ok(Verdict::OutsideTarget) => ExitCode::from(STRICT_FAILURE),
        Err(message) => {
            eprintln!("dcmesh: error: {message}");
            ExitCode::FAILURE
        }
    }
}

/// How a run that wrote its mesh (or checked one) ended.
enum Verdict {
    Good,
    /// `dcmesh check` found the mesh invalid.
    Invalid,
    /// Angles outside the target under `--strict`.
    OutsideTarget,
}

fn run(args: &Common, dimension: usize) -> Result<Verdict, String> {
    let start = std::time::Instant::now();
    if !dcmesh::io::is_mesh_format(&args.output) {
        return Err(format!(
            "{}: unknown output format (expected {})",
            args.output.display(),
            dcmesh::io::MESH_OUTPUTS
        ));
    }
    if dimension == 3 && args.picture.is_some() {
        return Err("--picture draws 2D meshes only (dcmesh tri)".into());
    }
    for path in [&args.histogram, &args.picture].into_iter().flatten() {
        if dcmesh::io::extension(path) != "svg" {
            return Err(format!("{}: pictures are written as .svg", path.display()));
        }
    }
    let mut options = args.options(dimension)?;
    let progress = progress::Progress::start(!args.quiet);
    options.progress = progress.hook();
    let show = |e: Error| e.to_string();
    let outcome = if dimension == 2 {
        progress.phase("read");
        let contours = dcmesh::io::read_contours(&args.input).map_err(show)?;
        let (curve, repaired) = dcmesh::tri::prepare_curve(&contours, &options)
            .map_err(|e| show(e.in_file(&args.input)))?;
        if let (Some(summary), false) = (repaired, args.quiet) {
            eprintln!(
                "dcmesh: warning: {}: repaired the outlines by the {} rule: {summary}",
                args.input.display(),
                option_name(options.fill)
            );
        }
        let (result, check) = dcmesh::tri::mesh_curve_with_check(curve, &options, true)
            .map_err(|e| show(e.in_file(&args.input)))?;
        let check = check.unwrap_or_else(|| result.check());
        finish(
            args,
            &options,
            &result,
            Some(&check),
            start,
            &progress,
            "triangles",
        )
    } else {
        progress.phase("read");
        let surface = dcmesh::io::read_surface(&args.input).map_err(show)?;
        let result = dcmesh::tet::mesh_surface_unchecked(surface, &options)
            .map_err(|e| show(e.in_file(&args.input)))?;
        finish(
            args,
            &options,
            &result,
            None,
            start,
            &progress,
            "tetrahedra",
        )
    };
    progress.done();
    outcome
}

/// How an option value is spelled on the command line (its serde name).
fn option_name(value: impl serde::Serialize) -> String {
    serde_json::to_value(value)
        .ok()
        .and_then(|v| v.as_str().map(str::to_owned))
        .unwrap_or_default()
}

fn finish<const N: usize>(
    args: &Common,
    options: &Options,
    result: &MeshResult<N>,
    check: Option<&dcmesh::check::MeshCheck>,
    start: std::time::Instant,
    progress: &progress::Progress,
    noun: &str,
) -> Result<Verdict, String> {
    if result.mesh.is_empty() {
        return Err(format!(
            "{}: the {} region has no elements",
            args.input.display(),
            option_name(options.region)
        ));
    }
    // Meshed unchecked: the report's check is the one check of the run (in 2D, the one the
    // mesher made to decide on its retries).
    progress.phase("check");
    let report = match check {
        Some(check) => result.report_with(check),
        None => result.report(),
    };
    if !report.valid {
        let error = Error::InvalidMesh(report.problems.clone()).in_file(&args.input);
        return Err(format!("{error} (nothing written)"));
    }
    progress.phase("write");
    dcmesh::io::write_mesh_as(&args.output, &result.mesh, args.binary)
        .map_err(|e| e.to_string())?;
    if let Some(path) = &args.histogram {
        write_histogram(path, &report).map_err(|e| e.to_string())?;
    }
    if let Some(path) = &args.picture {
        write_picture(path, &result.mesh).map_err(|e| e.to_string())?;
    }
    let wall_seconds = start.elapsed().as_secs_f64();
    if let Some(path) = &args.report {
        let extra = serde_json::json!({ "wall_seconds": wall_seconds });
        write_report(path, args, options, &report, extra).map_err(|e| e.to_string())?;
    }
    progress.done();
    let warning = (report.outside_target > 0)
        .then(|| dcmesh::feedback::worst_angle(&result.mesh))
        .flatten();
    if let Some(w) = &warning {
        eprintln!(
            "dcmesh: warning: {}: {} {} outside the target [{}°, {}°]; the worst, {:.2}°, is in \
             the element centred at ({})",
            args.output.display(),
            report.outside_target,
            if N == 4 { "dihedral angles" } else { "angles" },
            w.target_deg.0,
            w.target_deg.1,
            w.deg,
            (0..N - 1)
                .map(|a| format!("{:.4}", w.at[a]))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    if !args.quiet {
        let range = |lo: Option<f64>, hi: Option<f64>| {
            format!(
                "[{:.2}°, {:.2}°]",
                lo.unwrap_or(f64::NAN),
                hi.unwrap_or(f64::NAN)
            )
        };
        println!(
            "{}: {} {} ({} inside, {} outside), {} vertices, angles {} (target [{}°, {}°]), hausdorff {:.2e} of the diagonal, {:.3} s wall ({:.3} s in the stages)",
            args.output.display(),
            report.elements,
            noun,
            report.interior_elements,
            report.exterior_elements,
            report.vertices,
            range(report.angle_min_deg, report.angle_max_deg),
            report.target_deg.0,
            report.target_deg.1,
            report.hausdorff_rel,
            wall_seconds,
            report.total_seconds
        );
    }
    Ok(if warning.is_some() && args.strict {
        Verdict::OutsideTarget
    } else {
        Verdict::Good
    })
}

fn write_report(
    path: &Path,
    args: &Common,
    options: &Options,
    report: &dcmesh::Report,
    extra: serde_json::Value,
) -> dcmesh::Result<()> {
    let mut value = serde_json::to_value(report).expect("reports serialize");
    if let (Some(map), serde_json::Value::Object(extra)) = (value.as_object_mut(), extra) {
        map.extend(extra);
        map.insert("input".into(), args.input.display().to_string().into());
        map.insert("output".into(), args.output.display().to_string().into());
        map.insert(
            "options".into(),
            serde_json::to_value(options).expect("options serialize"),
        );
    }
    dcmesh::io::write_atomic(path, |w| {
        serde_json::to_writer_pretty(&mut *w, &value)?;
        writeln!(w)
    })
}

/// The histogram of `report` as SVG.
fn write_histogram(path: &Path, report: &dcmesh::Report) -> dcmesh::Result<()> {
    let kind = if report.dimension == 2 {
        "triangle angles"
    } else {
        "dihedral angles"
    };
    let label = format!(
        "{kind} of {} elements, [{:.2}°, {:.2}°]",
        report.elements,
        report.angle_min_deg.unwrap_or(f64::NAN),
        report.angle_max_deg.unwrap_or(f64::NAN)
    );
    dcmesh::io::write_atomic(path, |w| {
        dcmesh::picture::histogram_svg(w, &report.histogram, report.target_deg, &label)
    })
}

/// A 2D mesh as SVG (3D meshes have no picture).
fn write_picture<const N: usize>(path: &Path, mesh: &dcmesh::Mesh<N>) -> dcmesh::Result<()> {
    let triangles = dcmesh::TriMesh {
        vertices: mesh.vertices.clone(),
        elements: mesh.elements.iter().map(|e| [e[0], e[1], e[2]]).collect(),
        regions: mesh.regions.clone(),
        boundary: mesh.boundary.clone(),
        materials: mesh.materials.clone(),
    };
    let label = format!("{} triangles", triangles.elements.len());
    dcmesh::io::write_atomic(path, |w| dcmesh::picture::mesh_svg(w, &triangles, &label))
}

/// `dcmesh check`: Ok(valid) once the report and histogram are written.
fn check(args: &CheckArgs) -> Result<bool, String> {
    let start = std::time::Instant::now();
    if let Some(path) = &args.histogram
        && dcmesh::io::extension(path) != "svg"
    {
        return Err(format!("{}: pictures are written as .svg", path.display()));
    }
    let mesh = dcmesh::io::read_mesh(&args.mesh).map_err(|e| e.to_string())?;
    let report = match &mesh {
        dcmesh::io::AnyMesh::Tri(m) => dcmesh::Report::of_mesh(m),
        dcmesh::io::AnyMesh::Tet(m) => dcmesh::Report::of_mesh(m),
    };
    if let Some(path) = &args.report {
        let mut value = serde_json::to_value(&report).expect("reports serialize");
        if let Some(map) = value.as_object_mut() {
            map.insert("input".into(), args.mesh.display().to_string().into());
            map.insert("wall_seconds".into(), start.elapsed().as_secs_f64().into());
        }
        dcmesh::io::write_atomic(path, |w| {
            serde_json::to_writer_pretty(&mut *w, &value)?;
            writeln!(w)
        })
        .map_err(|e| e.to_string())?;
    }
    if let Some(path) = &args.histogram {
        write_histogram(path, &report).map_err(|e| e.to_string())?;
    }
    if !args.quiet {
        println!(
            "{}: {} {}, {} vertices, {} [{:.2}°, {:.2}°] (target [{}°, {}°], {} outside), {}",
            args.mesh.display(),
            report.elements,
            if report.dimension == 2 {
                "triangles"
            } else {
                "tetrahedra"
            },
            report.vertices,
            if report.dimension == 2 {
                "angles"
            } else {
                "dihedral angles"
            },
            report.angle_min_deg.unwrap_or(f64::NAN),
            report.angle_max_deg.unwrap_or(f64::NAN),
            report.target_deg.0,
            report.target_deg.1,
            report.outside_target,
            if report.valid {
                "valid".to_owned()
            } else {
                format!("INVALID: {}", report.problems.join("; "))
            }
        );
    }
    Ok(report.valid)
}
