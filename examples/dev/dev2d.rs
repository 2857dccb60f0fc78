//! Development harness for the 2D mesher: meshes the analytic test shapes (or the files given
//! after the level and tolerance) with both regions and prints validity, angle ranges per
//! region, the quality stage's before/after, the Hausdorff error and per-stage timings.
//!
//! `dev2d [max-level] [tolerance] [files...]`; `NOQ=1` disables the quality stage, `NOX=1` the
//! extra minimizers, `THREADS=n` sets the worker count, `REPEAT=n` reruns each case and keeps
//! the fastest timings.

use dcmesh::*;
use glam::DVec2;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let level: u8 = args.get(1).map(|s| s.parse().unwrap()).unwrap_or(10);
    let mut options = Options {
        region: RegionSelection::Both,
        max_level: level,
        quality: std::env::var("NOQ").is_err(),
        extra_minimizers: std::env::var("NOX").is_err(),
        threads: std::env::var("THREADS")
            .map(|t| t.parse().unwrap())
            .unwrap_or(0),
        ..Options::tri()
    };
    if let Some(t) = args.get(2) {
        options.tolerance = t.parse().unwrap();
    }
    let repeat: usize = std::env::var("REPEAT")
        .map(|t| t.parse().unwrap())
        .unwrap_or(1);
    let cases: Vec<(String, Vec<Contour>)> = if args.len() > 3 {
        args[3..]
            .iter()
            .map(|p| {
                let name = std::path::Path::new(p)
                    .file_name()
                    .unwrap()
                    .to_string_lossy()
                    .into_owned();
                (name, io::read_contours(std::path::Path::new(p)).unwrap())
            })
            .collect()
    } else {
        vec![
            ("circle".into(), vec![shapes::circle(DVec2::ZERO, 1.0)]),
            ("ellipse".into(), vec![shapes::ellipse(2.0, 1.0)]),
            ("flower".into(), vec![shapes::flower(0.3, 5.0)]),
            ("annulus".into(), shapes::annulus(1.0, 0.5)),
            ("s_band".into(), vec![shapes::s_band(0.3)]),
            ("two_circles".into(), shapes::two_circles(0.02)),
            ("hole_in_hole".into(), shapes::hole_in_hole()),
        ]
    };
    for (name, contours) in cases {
        let mut best: Option<(f64, Vec<StageTiming>, f64)> = None;
        let mut last = None;
        let mut rounds = 0;
        for _ in 0..repeat {
            let start = std::time::Instant::now();
            let curve = match tri::curve_from_contours(&contours, &options) {
                Ok(c) => c,
                Err(e) => {
                    println!("{name}: error {e}");
                    break;
                }
            };
            let curve_seconds = start.elapsed().as_secs_f64();
            let mut pipeline = tri::pipeline(curve, &options).unwrap();
            let r = mesher::run::<3>(&mut pipeline, &options).expect("meshing failed");
            rounds = pipeline.timings().len() / Stage::ALL.len();
            let total = start.elapsed().as_secs_f64();
            if best.as_ref().is_none_or(|b| total < b.0) {
                best = Some((total, r.stages.clone(), curve_seconds));
            }
            last = Some(r);
        }
        let (Some(r), Some((total, stages, curve_seconds))) = (last, best) else {
            continue;
        };
        let c = r.check();
        let outside = c.angles.below_target + c.angles.above_target;
        println!(
            "{name}: {} tris valid {} all [{:.2}, {:.2}] in [{:.2}, {:.2}] out [{:.2}, {:.2}] outside {} haus {:.2e} {:?}",
            r.mesh.len(),
            c.is_valid(),
            c.angles.min_deg,
            c.angles.max_deg,
            c.angles_interior.min_deg,
            c.angles_interior.max_deg,
            c.angles_exterior.min_deg,
            c.angles_exterior.max_deg,
            outside,
            r.hausdorff_rel(),
            c.problems()
        );
        if let Some(q) = r.quality {
            let range = |a: &dcmesh::resources::AngleRange| {
                format!("[{:.2}, {:.2}] ({} bad)", a.min_deg, a.max_deg, a.outside)
            };
            println!(
                "    quality stage: interior {} -> {}, exterior {} -> {}; {} moved, {} flipped",
                range(&q.interior_before),
                range(&q.interior_after),
                range(&q.exterior_before),
                range(&q.exterior_after),
                q.moved,
                q.flipped
            );
        }
        let stage_ms: Vec<String> = stages
            .iter()
            .map(|s| format!("{} {:.1}", s.stage.name(), s.seconds * 1e3))
            .collect();
        let pipeline: f64 = stages.iter().map(|s| s.seconds).sum();
        println!(
            "    ms: curve {:.1} | {} | stages {:.1} total {:.1} ({:.2} M tris/s over stages, {rounds} rounds)",
            curve_seconds * 1e3,
            stage_ms.join(", "),
            pipeline * 1e3,
            total * 1e3,
            r.mesh.len() as f64 / pipeline / 1e6
        );
    }
}
