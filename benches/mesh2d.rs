//! 2D meshing throughput: the China mainland outline (Natural Earth 1:50m, from
//! `../shared/data/2d/`) at about 100k triangles, on one thread and on all threads, against two
//! same-process baselines: sampling the outline alone, and a smooth flower of similar size.
//!
//! `cargo bench --bench mesh2d` prints a summary (triangles per second, per-stage split) and
//! then runs the criterion benchmarks. Without the map it falls back to the flower.

use std::path::Path;
use std::time::{Duration, Instant};

use criterion::{BenchmarkId, Criterion, Throughput};
use dcmesh::{Contour, MeshResult, Options, RegionSelection, Stage, shapes, tri};

const MAP: &str = "../shared/data/2d/china_mainland_50m.geojson";

/// The map at ~100k triangles: both regions, finest level 13. The map is a polyline, so its
/// refinement follows its own vertex spacing (the tolerance only matters for Bézier input);
/// the interior alone stays near 50k triangles beyond level 12.
fn map_options(threads: usize) -> Options {
    Options {
        region: RegionSelection::Both,
        max_level: 13,
        threads,
        ..Options::tri()
    }
}

/// A smooth flower of similar size (~90k triangles): the baseline of a curve without
/// coastline detail.
fn flower_options(threads: usize) -> Options {
    Options {
        region: RegionSelection::Both,
        max_level: 13,
        min_level: 7,
        tolerance: 1e-5,
        threads,
        ..Options::tri()
    }
}

struct Input {
    name: &'static str,
    contours: Vec<Contour>,
    options: fn(usize) -> Options,
}

fn inputs() -> (Input, Input) {
    let flower = || Input {
        name: "flower",
        contours: vec![shapes::flower(0.3, 5.0)],
        options: flower_options,
    };
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(MAP);
    let main = match dcmesh::io::read_contours(&path) {
        Ok(contours) => Input {
            name: "china",
            contours,
            options: map_options,
        },
        Err(e) => {
            println!("note: {e}; benchmarking the flower instead of the China map");
            flower()
        }
    };
    (main, flower())
}

fn mesh(input: &Input, threads: usize) -> MeshResult<3> {
    tri::mesh_contours(&input.contours, &(input.options)(threads)).expect("meshing succeeds")
}

fn threads_label(threads: usize) -> String {
    if threads == 0 {
        format!(
            "all threads ({})",
            std::thread::available_parallelism().map_or(1, |n| n.get())
        )
    } else {
        format!("{threads} thread")
    }
}

/// Times `runs` meshing runs for each thread count outside criterion (interleaved, so that a
/// busy machine slows them alike) and prints triangles/s and the stage split of the median
/// run. Returns the median seconds per thread count.
fn summary(input: &Input, thread_counts: &[usize], runs: usize) -> Vec<f64> {
    let mut timed: Vec<Vec<(f64, MeshResult<3>)>> =
        thread_counts.iter().map(|_| Vec::new()).collect();
    for _ in 0..runs {
        for (slot, &threads) in timed.iter_mut().zip(thread_counts) {
            let start = Instant::now();
            let result = mesh(input, threads);
            slot.push((start.elapsed().as_secs_f64(), result));
        }
    }
    let mut medians = Vec::new();
    for (mut timed, &threads) in timed.into_iter().zip(thread_counts) {
        timed.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (seconds, result) = &timed[runs / 2];
        let triangles = result.mesh.len();
        let stages: f64 = result.stages.iter().map(|s| s.seconds).sum();
        let split: Vec<String> = result
            .stages
            .iter()
            .map(|s| {
                format!(
                    "{} {:.1} ms ({:.0}%)",
                    s.stage.name(),
                    s.seconds * 1e3,
                    100.0 * s.seconds / stages
                )
            })
            .collect();
        println!(
            "{} [{}]: {triangles} triangles in {:.1} ms (median of {runs}) = {:.0} triangles/s; \
             stages {:.1} ms: {}",
            input.name,
            threads_label(threads),
            seconds * 1e3,
            triangles as f64 / seconds,
            stages * 1e3,
            split.join(", ")
        );
        medians.push(*seconds);
    }
    medians
}

fn print_summary(main: &Input, flower: &Input) {
    // Check the benchmarked mesh once, outside every timed loop.
    let result = mesh(main, 0);
    let check = result.check();
    check.assert_valid();
    println!(
        "{}: options {:?}\n{}: {} triangles ({} interior, {} exterior), {} vertices, valid; \
         angles [{:.2}°, {:.2}°] (interior [{:.2}°, {:.2}°], exterior [{:.2}°, {:.2}°]), \
         hausdorff {:.2e} of the diagonal",
        main.name,
        (main.options)(0),
        main.name,
        check.elements,
        check.interior_elements,
        check.exterior_elements,
        check.vertices,
        check.angles.min_deg,
        check.angles.max_deg,
        check.angles_interior.min_deg,
        check.angles_interior.max_deg,
        check.angles_exterior.min_deg,
        check.angles_exterior.max_deg,
        result.hausdorff_rel()
    );
    if let Some(q) = result.quality {
        println!(
            "{}: quality stage: [{:.2}°, {:.2}°] before, [{:.2}°, {:.2}°] after, {} vertices moved",
            main.name, q.min_before, q.max_before, q.min_after, q.max_after, q.moved
        );
    }
    mesh(flower, 0).check().assert_valid();

    let medians = summary(main, &[1, 0], 5);
    let (one, all) = (medians[0], medians[1]);
    println!("{}: speed-up on all threads {:.2}x", main.name, one / all);
    // Baseline 1: sampling the outline alone (the first thing every run does).
    let runs = 10;
    let mut sampling: Vec<f64> = (0..runs)
        .map(|_| {
            let start = Instant::now();
            let curve = tri::curve_from_contours(&main.contours, &(main.options)(0)).unwrap();
            std::hint::black_box(curve);
            start.elapsed().as_secs_f64()
        })
        .collect();
    sampling.sort_by(f64::total_cmp);
    let sampling = sampling[runs / 2];
    println!(
        "{}: sampling the outline alone {:.2} ms; meshing takes {:.0}x that (all threads)",
        main.name,
        sampling * 1e3,
        all / sampling
    );
    // Baseline 2: a smooth curve of similar size.
    let flower_all = summary(flower, &[0], 5)[0];
    let flower_triangles = mesh(flower, 0).mesh.len() as f64;
    let main_triangles = result.mesh.len() as f64;
    println!(
        "{}: {:.2}x the time per triangle of the flower",
        main.name,
        (all / main_triangles) / (flower_all / flower_triangles)
    );
    let names: Vec<&str> = Stage::ALL.iter().map(|s| s.name()).collect();
    println!("stages: {}", names.join(" -> "));
}

fn benches(c: &mut Criterion, main: &Input, flower: &Input) {
    let triangles = mesh(main, 0).mesh.len() as u64;
    let mut group = c.benchmark_group(format!("mesh2d/{}", main.name));
    group.throughput(Throughput::Elements(triangles));
    for threads in [1, 0] {
        group.bench_with_input(
            BenchmarkId::new(
                "threads",
                if threads == 0 {
                    "all".to_string()
                } else {
                    threads.to_string()
                },
            ),
            &threads,
            |b, &threads| b.iter(|| mesh(main, threads)),
        );
    }
    group.finish();

    let mut group = c.benchmark_group("mesh2d/baseline");
    group.bench_function(format!("{}_sampling", main.name), |b| {
        b.iter(|| tri::curve_from_contours(&main.contours, &(main.options)(0)).unwrap())
    });
    group.throughput(Throughput::Elements(mesh(flower, 0).mesh.len() as u64));
    group.bench_function("flower_all_threads", |b| b.iter(|| mesh(flower, 0)));
    group.finish();
}

fn main() {
    let (main, flower) = inputs();
    // `cargo bench` passes --bench; `cargo test --benches` does not (criterion's test mode
    // then runs every benchmark once), and the summary is skipped.
    let benchmarking = std::env::args().any(|a| a == "--bench");
    if benchmarking {
        print_summary(&main, &flower);
    }
    let mut c = Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(4))
        .configure_from_args();
    benches(&mut c, &main, &flower);
    c.final_summary();
}
