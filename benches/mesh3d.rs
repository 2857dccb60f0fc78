//! 3D meshing throughput: the Stanford bunny (`../shared/data/3d/bunny.obj`) with both regions,
//! on one and on two threads, against a same-process baseline (reading the OBJ and building the
//! surface index, the first thing every run does).
//!
//! `cargo bench --bench mesh3d` prints a summary first: for each size (the default level 6 and
//! level 7, about 1M tets) tets per second end to end (OBJ in, VTU out) and per stage, the
//! 1-thread / 2-thread ratio, and the peak resident memory per tet of a run in a fresh child
//! process. Criterion then times level 6. Without the bunny it falls back to a sphere.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use criterion::{BenchmarkId, Criterion, Throughput};
use dcmesh::{MeshResult, Options, RegionSelection, io, tet};

const BUNNY: &str = "../shared/data/3d/bunny.obj";

fn options(level: u8, threads: usize) -> Options {
    Options {
        region: RegionSelection::Both,
        max_level: level,
        threads,
        ..Options::tet()
    }
}

/// The input file: the bunny, or a sphere written to a temporary OBJ.
fn input() -> (PathBuf, &'static str) {
    let bunny = Path::new(env!("CARGO_MANIFEST_DIR")).join(BUNNY);
    if bunny.exists() {
        return (bunny, "bunny");
    }
    println!("note: {} not found; benchmarking a sphere", bunny.display());
    let sphere = dcmesh::geometry::surface::shapes::icosphere(5, glam::DVec3::ZERO, 1.0);
    let path = std::env::temp_dir().join("dcmesh-bench-sphere.obj");
    let mut text = String::new();
    for v in &sphere.vertices {
        text += &format!("v {} {} {}\n", v.x, v.y, v.z);
    }
    for t in &sphere.triangles {
        text += &format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    std::fs::write(&path, text).unwrap();
    (path, "sphere")
}

/// File in, mesh, file out: what `dcmesh tet` does.
fn end_to_end(path: &Path, options: &Options, out: &Path) -> MeshResult<4> {
    let surface = io::read_surface(path).expect("the input reads");
    let result = tet::mesh_surface(surface, options).expect("meshing succeeds");
    io::write_mesh(out, &result.mesh).expect("the output writes");
    result
}

/// Peak resident memory (VmHWM) of this process, in bytes, where /proc tells it.
fn peak_memory() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Child mode: one end-to-end run at a level, printing tets and peak memory.
fn child(level: u8) {
    let (path, _) = input();
    let out = std::env::temp_dir().join(format!("dcmesh-bench-child-{level}.vtu"));
    let result = end_to_end(&path, &options(level, 2), &out);
    let _ = std::fs::remove_file(out);
    println!(
        "CHILD {} {}",
        result.mesh.len(),
        peak_memory().unwrap_or_default()
    );
}

/// Runs the child mode in a fresh process so that its peak memory is its own.
fn peak_memory_per_tet(level: u8) -> Option<(usize, f64)> {
    let exe = std::env::current_exe().ok()?;
    let output = std::process::Command::new(exe)
        .env("DCMESH_BENCH_CHILD", level.to_string())
        .output()
        .ok()?;
    let text = String::from_utf8_lossy(&output.stdout);
    let line = text.lines().find(|l| l.starts_with("CHILD "))?;
    let mut fields = line.split_whitespace().skip(1);
    let tets: usize = fields.next()?.parse().ok()?;
    let bytes: f64 = fields.next()?.parse().ok()?;
    Some((tets, bytes / tets.max(1) as f64))
}

fn summary(path: &Path, name: &str, level: u8, runs: usize) {
    let out = std::env::temp_dir().join("dcmesh-bench.vtu");
    let result = end_to_end(path, &options(level, 0), &out);
    let check = result.check();
    let tets = result.mesh.len();
    println!(
        "{name} level {level}: {tets} tets ({} interior, {} exterior), valid {}{}; dihedral \
         [{:.2}°, {:.2}°]; hausdorff {:.2e} of the diagonal",
        check.interior_elements,
        check.exterior_elements,
        check.is_valid(),
        if check.is_valid() {
            String::new()
        } else {
            format!(" ({})", check.problems().join("; "))
        },
        check.angles.min_deg,
        check.angles.max_deg,
        result.hausdorff_rel()
    );
    let mut medians = Vec::new();
    for threads in [1, 2] {
        let mut timed: Vec<(f64, MeshResult<4>)> = (0..runs)
            .map(|_| {
                let start = Instant::now();
                let r = end_to_end(path, &options(level, threads), &out);
                (start.elapsed().as_secs_f64(), r)
            })
            .collect();
        timed.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (seconds, r) = &timed[runs / 2];
        let stages: f64 = r.stages.iter().map(|s| s.seconds).sum();
        let split: Vec<String> = r
            .stages
            .iter()
            .map(|s| {
                format!(
                    "{} {:.0} ms ({:.0}%)",
                    s.stage.name(),
                    s.seconds * 1e3,
                    100.0 * s.seconds / stages
                )
            })
            .collect();
        println!(
            "{name} level {level} [{threads} thread(s)]: {:.2} s end to end (median of {runs}) = \
             {:.0} tets/s; stages {:.2} s: {}",
            seconds,
            tets as f64 / seconds,
            stages,
            split.join(", ")
        );
        medians.push(*seconds);
    }
    println!(
        "{name} level {level}: 1-thread / 2-thread time ratio {:.2}",
        medians[0] / medians[1]
    );
    // Baseline in the same process: reading the input and indexing it.
    let start = Instant::now();
    let surface = io::read_surface(path).unwrap();
    let solid = tet::solid_from_surface(&surface).unwrap();
    std::hint::black_box(solid);
    let baseline = start.elapsed().as_secs_f64();
    println!(
        "{name} level {level}: reading and indexing the input alone {:.1} ms; meshing on 2 \
         threads takes {:.0}x that",
        baseline * 1e3,
        medians[1] / baseline
    );
    match peak_memory_per_tet(level) {
        Some((tets, bytes)) => println!(
            "{name} level {level}: peak memory {:.0} bytes per tet ({tets} tets, fresh process)",
            bytes
        ),
        None => println!("{name} level {level}: peak memory not available"),
    }
    let _ = std::fs::remove_file(out);
}

fn main() {
    if let Ok(level) = std::env::var("DCMESH_BENCH_CHILD") {
        child(level.parse().expect("a level"));
        return;
    }
    let (path, name) = input();
    // `cargo bench` passes --bench; `cargo test --benches` does not (criterion's test mode
    // then runs every benchmark once), and the summary is skipped.
    if std::env::args().any(|a| a == "--bench") {
        summary(&path, name, 6, 3);
        summary(&path, name, 7, 1);
    }
    let surface = io::read_surface(&path).unwrap();
    let tets = tet::mesh_surface(surface.clone(), &options(6, 0))
        .unwrap()
        .mesh
        .len();
    let mut c = Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(10))
        .configure_from_args();
    let mut group = c.benchmark_group(format!("mesh3d/{name}_level6"));
    group.throughput(Throughput::Elements(tets as u64));
    for threads in [1, 2] {
        group.bench_with_input(
            BenchmarkId::new("threads", threads),
            &threads,
            |b, &threads| b.iter(|| tet::mesh_surface(surface.clone(), &options(6, threads))),
        );
    }
    group.finish();
    c.final_summary();
}
