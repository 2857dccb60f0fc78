//! Property test: random smooth star-shaped curves (`shapes::fourier`), randomly rotated,
//! scaled and moved, meshed with both regions. Every mesh must satisfy invariants 1-4 of
//! docs/method.md §3; the angle range (invariant 5) is checked over all cases at the end, and the
//! worst angles seen are printed (`cargo test --release --test proptest2d -- --nocapture`).

use std::f64::consts::TAU;
use std::sync::Mutex;

use dcmesh::{
    Contour, Options, RegionSelection, Segment, TRI_MAX_ANGLE, TRI_MIN_ANGLE, shapes, tri,
};
use glam::{DMat2, DVec2};
use proptest::prelude::*;
use proptest::test_runner::{Config, FileFailurePersistence, RngAlgorithm, TestRng, TestRunner};

/// Cases per run: each meshes one curve with default options (well under a second).
const CASES: u32 = 24;

fn cases() -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|n| n.parse().ok())
        .unwrap_or(CASES)
}

/// Largest Σ |a_k| (k + 2): bounds r' (and keeps r'' moderate), so the curve is smooth and,
/// with r >= 1 - Σ |a_k| > 0.55, star-shaped hence simple.
const SLOPE_BUDGET: f64 = 0.9;

#[derive(Clone, Debug)]
struct Case {
    /// (amplitude, phase) of the harmonics 2, 3, ... as `shapes::fourier` takes them.
    coefficients: Vec<(f64, f64)>,
    rotation: f64,
    scale: f64,
    translation: DVec2,
}

fn case() -> impl Strategy<Value = Case> {
    (
        prop::collection::vec((-1.0f64..1.0, 0.0f64..TAU), 2..=5),
        0.05f64..1.0,
        0.0f64..TAU,
        -2.0f64..2.0,
        (-1000.0f64..1000.0, -1000.0f64..1000.0),
    )
        .prop_map(|(raw, budget, rotation, log_scale, (tx, ty))| {
            // Scale the raw amplitudes so that Σ |a_k| (k + 2) = budget * SLOPE_BUDGET.
            let weight: f64 = raw
                .iter()
                .enumerate()
                .map(|(k, &(a, _))| a.abs() * (k as f64 + 2.0))
                .sum();
            let factor = if weight > 0.0 {
                budget * SLOPE_BUDGET / weight
            } else {
                0.0
            };
            Case {
                coefficients: raw.iter().map(|&(a, phase)| (a * factor, phase)).collect(),
                rotation,
                scale: 10f64.powf(log_scale),
                translation: DVec2::new(tx, ty),
            }
        })
}

fn contour(case: &Case) -> Contour {
    let rotation = DMat2::from_angle(case.rotation);
    let map = |p: DVec2| rotation * p * case.scale + case.translation;
    let base = shapes::fourier(&case.coefficients);
    Contour {
        segments: base
            .segments
            .iter()
            .map(|s| match *s {
                Segment::Line(a, b) => Segment::Line(map(a), map(b)),
                Segment::Quad(a, b, c) => Segment::Quad(map(a), map(b), map(c)),
                Segment::Cubic(a, b, c, d) => Segment::Cubic(map(a), map(b), map(c), map(d)),
            })
            .collect(),
    }
}

/// Angle extremes of one case, to judge invariant 5 after all cases ran.
struct Seen {
    case: Case,
    elements: usize,
    min_interior: f64,
    max_interior: f64,
    min_exterior: f64,
    max_exterior: f64,
}

impl Seen {
    fn min(&self) -> f64 {
        self.min_interior.min(self.min_exterior)
    }
    fn max(&self) -> f64 {
        self.max_interior.max(self.max_exterior)
    }
    fn within(&self) -> bool {
        self.min() >= TRI_MIN_ANGLE && self.max() <= TRI_MAX_ANGLE
    }
}

#[test]
fn random_smooth_curves_give_valid_meshes() {
    let seen: Mutex<Vec<Seen>> = Mutex::new(Vec::new());
    let config = Config {
        cases: cases(),
        max_shrink_iters: 64,
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct(
            "proptest-regressions/proptest2d.txt",
        ))),
        ..Config::default()
    };
    // A fixed seed: CI sees the same curves every run. Set PROPTEST_RANDOM=1 for fresh
    // ones (and PROPTEST_CASES=N for more).
    let mut runner = if std::env::var_os("PROPTEST_RANDOM").is_some() {
        TestRunner::new(config)
    } else {
        TestRunner::new_with_rng(config, TestRng::deterministic_rng(RngAlgorithm::ChaCha))
    };
    let options = Options {
        region: RegionSelection::Both,
        ..Options::tri()
    };
    let outcome = runner.run(&case(), |case| {
        // The curve is simple and its radius stays in [0.4, 1.6] (before scaling).
        let amplitude: f64 = case.coefficients.iter().map(|c| c.0.abs()).sum();
        prop_assert!(amplitude <= 0.6);

        let result = tri::mesh_contours(&[contour(&case)], &options)
            .map_err(|e| TestCaseError::fail(format!("meshing failed: {e}")))?;
        let check = result.check();
        prop_assert!(check.is_valid(), "invalid mesh: {:?}", check.problems());
        prop_assert!(check.interior_elements > 0 && check.exterior_elements > 0);
        prop_assert_eq!(check.far_boundary_vertices, 0);
        let tiling = check.tiling_error.unwrap_or(f64::NAN);
        prop_assert!(tiling < 1e-9, "tiling error {:e}", tiling);

        // Interior area: π (1 + Σ a_k² / 2) for r = 1 + Σ a_k cos(...), times scale².
        let area = std::f64::consts::PI
            * (1.0
                + case
                    .coefficients
                    .iter()
                    .map(|c| c.0 * c.0 / 2.0)
                    .sum::<f64>())
            * case.scale
            * case.scale;
        let relative = (check.measure_interior - area).abs() / area;
        prop_assert!(
            relative < 0.01,
            "interior area {} vs {area} ({relative:e})",
            check.measure_interior
        );

        let hausdorff = result.hausdorff_rel();
        prop_assert!(hausdorff < 5e-3, "hausdorff_rel {hausdorff:e}");

        seen.lock().unwrap().push(Seen {
            case: case.clone(),
            elements: check.elements,
            min_interior: check.angles_interior.min_deg,
            max_interior: check.angles_interior.max_deg,
            min_exterior: check.angles_exterior.min_deg,
            max_exterior: check.angles_exterior.max_deg,
        });
        Ok(())
    });
    if let Err(error) = outcome {
        panic!("{error}\n{runner}");
    }

    let seen = seen.into_inner().unwrap();
    let worst_min = seen.iter().map(Seen::min).fold(f64::INFINITY, f64::min);
    let worst_max = seen.iter().map(Seen::max).fold(f64::NEG_INFINITY, f64::max);
    println!(
        "{} meshes, {} to {} triangles: smallest angle {worst_min:.2}°, largest {worst_max:.2}° \
         (interior [{:.2}°, {:.2}°], exterior [{:.2}°, {:.2}°])",
        seen.len(),
        seen.iter().map(|s| s.elements).min().unwrap_or(0),
        seen.iter().map(|s| s.elements).max().unwrap_or(0),
        seen.iter()
            .map(|s| s.min_interior)
            .fold(f64::INFINITY, f64::min),
        seen.iter()
            .map(|s| s.max_interior)
            .fold(f64::NEG_INFINITY, f64::max),
        seen.iter()
            .map(|s| s.min_exterior)
            .fold(f64::INFINITY, f64::min),
        seen.iter()
            .map(|s| s.max_exterior)
            .fold(f64::NEG_INFINITY, f64::max),
    );
    let misses: Vec<String> = seen
        .iter()
        .filter(|s| !s.within())
        .map(|s| {
            format!(
                "interior [{:.2}°, {:.2}°], exterior [{:.2}°, {:.2}°] for {:?}",
                s.min_interior, s.max_interior, s.min_exterior, s.max_exterior, s.case
            )
        })
        .collect();
    assert!(
        misses.is_empty(),
        "{} of {} random curves have angles outside [{TRI_MIN_ANGLE}°, {TRI_MAX_ANGLE}°]:\n  {}",
        misses.len(),
        seen.len(),
        misses.join("\n  ")
    );
}
