//! Integration tests of the 2D mesher on smooth analytic curves (docs/method.md §3).
//!
//! Every mesh made here goes through `MeshResult::check()` and `assert_valid()` (invariants
//! 1-4). The angle bounds of invariant 5 are asserted in their own tests (`*_angles`), so that a
//! case that misses the bound is reported by name without hiding the validity results.

use std::sync::Arc;

use bevy_ecs::prelude::*;
use dcmesh::check::MeshCheck;
use dcmesh::components::{Cell, CellMinimizers, GridPoint, Minimizer, Position, Sign};
use dcmesh::resources::QualityOutcome;
use dcmesh::resources::{CellIndex, Domain, GridIndex, InputBoundary, MeshOutput};
use dcmesh::systems::minimize::quadtree::minimize_quadtree;
use dcmesh::{
    Contour, MeshResult, Options, Region, RegionSelection, Stage, TRI_MAX_ANGLE, TRI_MIN_ANGLE,
    shapes, tri,
};
use glam::DVec2;

use std::f64::consts::PI;

// ---------------------------------------------------------------------------------------------
// Shapes and settings
// ---------------------------------------------------------------------------------------------

/// Arc length of y = sin x over [-π, π] (Simpson's rule, far finer than the 1% checked).
fn sine_arc_length() -> f64 {
    let n = 20_000;
    let h = 2.0 * PI / n as f64;
    let f = |x: f64| (1.0 + x.cos().powi(2)).sqrt();
    let mut sum = f(-PI) + f(PI);
    for i in 1..n {
        let x = -PI + i as f64 * h;
        sum += if i % 2 == 1 { 4.0 } else { 2.0 } * f(x);
    }
    sum * h / 3.0
}

/// A test case: its contours and the area of the region they enclose.
fn shape(name: &str) -> (Vec<Contour>, f64) {
    match name {
        "circle" => (vec![shapes::circle(DVec2::ZERO, 1.0)], PI),
        "ellipse" => (vec![shapes::ellipse(2.0, 1.0)], 2.0 * PI),
        // r = 1 + a cos 5t: area = ∫ r²/2 dt = π (1 + a²/2).
        "flower" => (vec![shapes::flower(0.3, 5.0)], PI * (1.0 + 0.09 / 2.0)),
        "annulus" => (shapes::annulus(1.0, 0.5), PI * (1.0 - 0.25)),
        // A band of half-width w around a curve of length L whose curvature radius stays above
        // w has area 2 w L; the two round caps add π w².
        "s_band" => (
            vec![shapes::s_band(0.3)],
            2.0 * 0.3 * sine_arc_length() + PI * 0.09,
        ),
        "two_circles" => (shapes::two_circles(0.02), 2.0 * PI),
        "hole_in_hole" => (
            shapes::hole_in_hole(),
            PI * (1.0 - 0.7f64.powi(2) + 0.45f64.powi(2) - 0.2f64.powi(2)),
        ),
        other => panic!("unknown shape {other}"),
    }
}

/// The two refinement settings every shape is meshed at.
fn settings(fine: bool, region: RegionSelection) -> Options {
    let mut options = Options {
        region,
        ..Options::tri()
    };
    if fine {
        options.max_level = 12;
        options.tolerance = 2e-4;
    }
    options
}

fn setting_name(fine: bool) -> &'static str {
    if fine {
        "max_level 12, tolerance 2e-4"
    } else {
        "default options"
    }
}

/// Meshes and checks invariants 1-4 (and the explicit fields the tests rely on).
fn mesh_and_check(
    name: &str,
    contours: &[Contour],
    options: &Options,
) -> (MeshResult<3>, MeshCheck) {
    let result = tri::mesh_contours(contours, options)
        .unwrap_or_else(|e| panic!("{name} ({:?}): meshing failed: {e}", options.region));
    assert!(
        !result.mesh.is_empty(),
        "{name} ({:?}): empty mesh",
        options.region
    );
    let check = result.check();
    check.assert_valid();
    assert_eq!(check.non_positive, 0, "{name}: non-positive elements");
    assert_eq!(check.overshared_faces, 0, "{name}: overshared edges");
    assert_eq!(
        check.orientation_conflicts, 0,
        "{name}: orientation conflicts"
    );
    assert_eq!(check.open_boundary, 0, "{name}: open boundary");
    assert_eq!(
        check.far_boundary_vertices, 0,
        "{name}: boundary vertices off the curve (max {:?})",
        check.max_boundary_distance
    );
    if options.region == RegionSelection::Both {
        let error = check
            .tiling_error
            .expect("tiling is measured with both regions");
        assert!(error < 1e-9, "{name}: tiling error {error:e}");
        assert_eq!(check.unmatched_boundary, 0, "{name}: unmatched boundary");
        assert!(check.interface_faces > 0, "{name}: no interface");
    }
    (result, check)
}

/// Validity of all three region selections, the Both / single-region consistency and the
/// enclosed area.
fn validity(name: &str, fine: bool) {
    let (contours, area) = shape(name);
    let (both, both_check) =
        mesh_and_check(name, &contours, &settings(fine, RegionSelection::Both));
    let (_, interior_check) =
        mesh_and_check(name, &contours, &settings(fine, RegionSelection::Interior));
    let (exterior, exterior_check) =
        mesh_and_check(name, &contours, &settings(fine, RegionSelection::Exterior));

    let setting = setting_name(fine);
    assert!(both_check.interior_elements > 0 && both_check.exterior_elements > 0);
    assert_eq!(
        both_check.interior_elements, interior_check.elements,
        "{name} ({setting}): interior of Both differs from the Interior-only mesh"
    );
    assert_eq!(interior_check.exterior_elements, 0);
    assert_eq!(
        both_check.exterior_elements, exterior_check.elements,
        "{name} ({setting}): exterior of Both differs from the Exterior-only mesh"
    );
    assert_eq!(exterior_check.interior_elements, 0);
    assert!(exterior.mesh.regions.iter().all(|&r| r == Region::Exterior));
    assert!(
        (both_check.measure_interior - interior_check.measure_interior).abs()
            <= 1e-12 * area.max(1.0)
    );

    let relative = (interior_check.measure_interior - area).abs() / area;
    assert!(
        relative < 0.01,
        "{name} ({setting}): interior area {} vs analytic {area} ({:.3}% off)",
        interior_check.measure_interior,
        relative * 100.0
    );
    // The exterior fills the rest of the root box.
    let (lo, hi) = both.root_box;
    let box_area = (hi.x - lo.x) * (hi.y - lo.y);
    let relative = (exterior_check.measure_exterior - (box_area - area)).abs() / box_area;
    assert!(
        relative < 0.01,
        "{name} ({setting}): exterior area off by {relative:e}"
    );
}

/// Invariant 5: every angle of the interior and exterior meshes within the guaranteed range.
/// Collects every case that misses it before failing, with the measured numbers.
fn angles(name: &str, fine: bool) {
    let (contours, _) = shape(name);
    let mut misses = Vec::new();
    let mut record = |what: &str, stats: &dcmesh::check::AngleStats| {
        if stats.min_deg < TRI_MIN_ANGLE || stats.max_deg > TRI_MAX_ANGLE {
            misses.push(format!(
                "{what}: [{:.2}°, {:.2}°], {} below {TRI_MIN_ANGLE}°, {} above {TRI_MAX_ANGLE}° \
                 (of {} angles)",
                stats.min_deg, stats.max_deg, stats.below_target, stats.above_target, stats.count
            ));
        }
    };
    for region in [
        RegionSelection::Both,
        RegionSelection::Interior,
        RegionSelection::Exterior,
    ] {
        let (_, check) = mesh_and_check(name, &contours, &settings(fine, region));
        match region {
            RegionSelection::Both => {
                record("both: interior", &check.angles_interior);
                record("both: exterior", &check.angles_exterior);
            }
            RegionSelection::Interior => {
                assert_eq!(check.angles, check.angles_interior);
                record("interior only", &check.angles_interior);
            }
            RegionSelection::Exterior => {
                assert_eq!(check.angles, check.angles_exterior);
                record("exterior only", &check.angles_exterior);
            }
        }
    }
    assert!(
        misses.is_empty(),
        "{name} ({}): angles outside [{TRI_MIN_ANGLE}°, {TRI_MAX_ANGLE}°]:\n  {}",
        setting_name(fine),
        misses.join("\n  ")
    );
}

macro_rules! shape_tests {
    ($($shape:ident),* $(,)?) => {
        $(
            mod $shape {
                #[test]
                fn valid_default() {
                    super::validity(stringify!($shape), false);
                }
                #[test]
                fn valid_fine() {
                    super::validity(stringify!($shape), true);
                }
                #[test]
                fn angles_default() {
                    super::angles(stringify!($shape), false);
                }
                #[test]
                fn angles_fine() {
                    super::angles(stringify!($shape), true);
                }
            }
        )*
    };
}

shape_tests!(
    circle,
    ellipse,
    flower,
    annulus,
    s_band,
    two_circles,
    hole_in_hole
);

// ---------------------------------------------------------------------------------------------
// Geometric accuracy
// ---------------------------------------------------------------------------------------------

#[test]
fn circle_hausdorff_is_small() {
    let contours = [shapes::circle(DVec2::ZERO, 1.0)];
    for fine in [false, true] {
        for region in [RegionSelection::Both, RegionSelection::Interior] {
            let (result, _) = mesh_and_check("circle", &contours, &settings(fine, region));
            let h = result.hausdorff_rel();
            assert!(
                h < 2e-3,
                "circle ({}, {region:?}): hausdorff_rel {h:e}",
                setting_name(fine)
            );
        }
    }
}

#[test]
fn finer_settings_approximate_the_circle_better() {
    let contours = [shapes::circle(DVec2::ZERO, 1.0)];
    let (coarse, coarse_check) = mesh_and_check(
        "circle",
        &contours,
        &settings(false, RegionSelection::Interior),
    );
    let (fine, fine_check) = mesh_and_check(
        "circle",
        &contours,
        &settings(true, RegionSelection::Interior),
    );
    assert!(fine.hausdorff_rel() < coarse.hausdorff_rel());
    assert!((fine_check.measure_interior - PI).abs() < (coarse_check.measure_interior - PI).abs());
    assert!(fine_check.elements > coarse_check.elements);
}

#[test]
fn report_matches_check() {
    let contours = [shapes::circle(DVec2::ZERO, 1.0)];
    let (result, check) =
        mesh_and_check("circle", &contours, &settings(false, RegionSelection::Both));
    let report = result.report();
    assert!(report.valid && report.problems.is_empty());
    assert_eq!(report.dimension, 2);
    assert_eq!(report.elements, check.elements);
    assert_eq!(report.vertices, result.mesh.vertices.len());
    assert_eq!(report.interior_elements, check.interior_elements);
    assert_eq!(report.exterior_elements, check.exterior_elements);
    assert_eq!(report.angle_min_deg, Some(check.angles.min_deg));
    assert_eq!(report.angle_max_deg, Some(check.angles.max_deg));
    assert_eq!(report.histogram.len(), 180);
    assert_eq!(
        report.histogram.iter().sum::<u64>(),
        3 * check.elements as u64
    );
    assert_eq!(report.target_deg, (TRI_MIN_ANGLE, TRI_MAX_ANGLE));
    assert!(report.dihedral_min_deg.is_none());
    let quality = report
        .quality_stage
        .expect("the quality stage runs by default");
    assert!(quality.min_after >= quality.min_before - 1e-9);
    let names: Vec<&str> = report.stages.iter().map(|s| s.stage.name()).collect();
    assert_eq!(names, Stage::ALL.map(Stage::name));
}

#[test]
fn options_are_validated() {
    let contours = [shapes::circle(DVec2::ZERO, 1.0)];
    for options in [
        Options {
            max_level: 200,
            ..Options::tri()
        },
        Options {
            min_level: 9,
            max_level: 5,
            ..Options::tri()
        },
        Options {
            tolerance: 0.0,
            ..Options::tri()
        },
        Options {
            tolerance: f64::NAN,
            ..Options::tri()
        },
    ] {
        assert!(matches!(
            tri::mesh_contours(&contours, &options),
            Err(dcmesh::Error::Options(_))
        ));
    }
    assert!(tri::mesh_contours(&[], &Options::tri()).is_err());
}

// ---------------------------------------------------------------------------------------------
// The pipeline API
// ---------------------------------------------------------------------------------------------

fn count<C: Component>(world: &mut World) -> usize {
    world.query::<&C>().iter(world).count()
}

fn circle_pipeline(options: &Options) -> dcmesh::Pipeline {
    let contours = [shapes::circle(DVec2::ZERO, 1.0)];
    let curve = tri::curve_from_contours(&contours, options).unwrap();
    tri::pipeline(curve, options).unwrap()
}

/// A `MeshResult` from a pipeline the caller ran.
fn result_of(pipeline: &dcmesh::Pipeline, mesh: dcmesh::TriMesh) -> MeshResult<3> {
    let world = pipeline.world();
    MeshResult {
        mesh,
        boundary: Arc::clone(&world.resource::<InputBoundary>().0),
        root_box: world.resource::<Domain>().bounds(),
        stages: pipeline.stage_seconds(),
        quality: world.get_resource::<QualityOutcome>().copied(),
        extra_minimizers: dcmesh::mesher::extra_minimizer_count(world),
        box_retries: 0,
        construction_untangled: None,
    }
}

#[test]
fn pipeline_step_by_step() {
    let options = Options {
        region: RegionSelection::Both,
        ..Options::tri()
    };
    let mut pipeline = circle_pipeline(&options);
    assert_eq!(pipeline.next_stage(), Some(Stage::Refine));

    assert_eq!(pipeline.step().unwrap(), Some(Stage::Refine));
    let refined = count::<Cell>(pipeline.world_mut());
    // min_level 3 alone gives 64 leaves; the curve adds more.
    assert!(refined > 64, "{refined} leaves after refine");
    assert_eq!(pipeline.world().resource::<CellIndex>().0.len(), refined);
    assert_eq!(count::<GridPoint>(pipeline.world_mut()), 0);

    assert_eq!(pipeline.step().unwrap(), Some(Stage::Balance));
    let balanced = count::<Cell>(pipeline.world_mut());
    assert!(
        balanced >= refined,
        "balance removed cells: {refined} -> {balanced}"
    );
    assert_eq!(pipeline.world().resource::<CellIndex>().0.len(), balanced);
    // Leaves tile the root box: their areas add up to it.
    {
        let world = pipeline.world_mut();
        let domain = *world.resource::<Domain>();
        let area: f64 = world
            .query::<&Cell>()
            .iter(world)
            .map(|c| domain.cell_size(c.key).powi(2))
            .sum();
        assert!((area - domain.root_size.powi(2)).abs() <= 1e-12 * area);
    }

    assert_eq!(pipeline.step().unwrap(), Some(Stage::Adjust));
    {
        let world = pipeline.world_mut();
        let points = count::<GridPoint>(world);
        assert!(
            points > balanced,
            "{points} grid points for {balanced} leaves"
        );
        assert_eq!(world.resource::<GridIndex>().0.len(), points);
        let mut signs = world.query::<(&GridPoint, &Position, &Sign)>();
        assert_eq!(signs.iter(world).count(), points);
        let snapped = signs.iter(world).filter(|(_, _, s)| s.is_zero()).count();
        let inside = signs
            .iter(world)
            .filter(|(_, _, s)| **s == Sign::Inside)
            .count();
        assert!(snapped > 0 && inside > 0 && inside + snapped < points);
        // Every leaf corner is a grid point.
        let mut cells = world.query::<&Cell>();
        let cells: Vec<Cell> = cells.iter(world).copied().collect();
        let index = &world.resource::<GridIndex>().0;
        for cell in &cells {
            for corner in cell.key.corners(2) {
                assert!(
                    index.contains_key(&corner),
                    "corner {corner:?} of {cell:?} missing"
                );
            }
        }
        assert_eq!(count::<Minimizer>(world), 0);
    }

    assert_eq!(pipeline.step().unwrap(), Some(Stage::Minimize));
    {
        let world = pipeline.world_mut();
        let leaves: Vec<(Entity, Option<CellMinimizers>)> = world
            .query::<(Entity, &Cell, Option<&CellMinimizers>)>()
            .iter(world)
            .map(|(e, _, m)| (e, m.copied()))
            .collect();
        assert_eq!(leaves.len(), balanced);
        let mut on_boundary = 0;
        for (cell, minimizers) in leaves {
            let minimizers = minimizers.expect("a leaf without CellMinimizers after minimize");
            let primary = world
                .get::<Minimizer>(minimizers.primary)
                .expect("primary minimizer entity");
            assert_eq!(primary.cell, cell);
            assert!(!primary.extra);
            assert!(world.get::<Position>(minimizers.primary).is_some());
            on_boundary += usize::from(primary.on_boundary);
        }
        assert!(on_boundary > 0);
    }

    assert_eq!(pipeline.step().unwrap(), Some(Stage::ExtraMinimizer));
    assert_eq!(pipeline.step().unwrap(), Some(Stage::Connect));
    let connected = pipeline.world().resource::<MeshOutput<3>>().0.clone();
    assert!(!connected.is_empty());
    assert_eq!(pipeline.step().unwrap(), Some(Stage::Quality));
    assert_eq!(pipeline.step().unwrap(), None);
    assert_eq!(pipeline.next_stage(), None);

    let timings = pipeline.timings();
    assert_eq!(timings.len(), Stage::ALL.len());
    for (timing, stage) in timings.iter().zip(Stage::ALL) {
        assert_eq!(timing.stage, stage);
        assert!(timing.seconds >= 0.0);
    }
    let json = serde_json::to_value(timings).unwrap();
    let names: Vec<&str> = json
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, Stage::ALL.map(Stage::name));

    // The quality stage moves vertices only: same elements as connect built.
    let mesh = pipeline.world().resource::<MeshOutput<3>>().0.clone();
    assert_eq!(mesh.elements, connected.elements);
    assert_eq!(mesh.regions, connected.regions);
    let result = result_of(&pipeline, mesh);
    result.check().assert_valid();
}

#[derive(Resource, Default)]
struct MinimizeCalls(usize);

fn counting_minimize(world: &mut World) -> bevy_ecs::error::Result {
    world.resource_mut::<MinimizeCalls>().0 += 1;
    minimize_quadtree(world)
}

#[test]
fn replaced_minimize_stage_runs_in_its_place() {
    let options = Options {
        region: RegionSelection::Both,
        ..Options::tri()
    };
    let (reference, _) = mesh_and_check("circle", &[shapes::circle(DVec2::ZERO, 1.0)], &options);

    let mut pipeline = circle_pipeline(&options);
    pipeline.world_mut().init_resource::<MinimizeCalls>();
    pipeline.set_stage(Stage::Minimize, counting_minimize);
    for _ in 0..3 {
        pipeline.step().unwrap();
    }
    assert_eq!(pipeline.world().resource::<MinimizeCalls>().0, 0);
    assert_eq!(pipeline.step().unwrap(), Some(Stage::Minimize));
    assert_eq!(pipeline.world().resource::<MinimizeCalls>().0, 1);
    pipeline.rewind();
    // The repair loop of `mesh_contours`: runs the rest, reruns where elements came out
    // inverted.
    let result = dcmesh::mesher::run::<3>(&mut pipeline, &options).unwrap();
    let calls = pipeline.world().resource::<MinimizeCalls>().0;
    let minimize_runs = pipeline
        .timings()
        .iter()
        .filter(|t| t.stage == Stage::Minimize)
        .count();
    assert_eq!(calls, minimize_runs);
    assert!(calls >= 2);
    result.check().assert_valid();
    // The wrapped system builds the same mesh as the default one.
    assert_eq!(result.mesh.len(), reference.mesh.len());
}

#[test]
fn noop_quality_stage_leaves_a_valid_mesh() {
    let contours = [shapes::flower(0.3, 5.0)];
    let options = Options {
        region: RegionSelection::Both,
        ..Options::tri()
    };
    let curve = tri::curve_from_contours(&contours, &options).unwrap();
    let mut pipeline = tri::pipeline(curve, &options).unwrap();
    pipeline.set_stage(Stage::Quality, || {});
    let result = dcmesh::mesher::run::<3>(&mut pipeline, &options).unwrap();
    assert!(
        result.quality.is_none(),
        "the no-op quality stage wrote an outcome"
    );
    let check = result.check();
    check.assert_valid();
    assert!(check.tiling_error.unwrap() < 1e-9);
    let names: Vec<&str> = pipeline.timings().iter().map(|t| t.stage.name()).collect();
    assert_eq!(&names[..7], &Stage::ALL.map(Stage::name));

    // Same as switching the quality stage off through the options.
    let (without, _) = mesh_and_check(
        "flower without quality",
        &contours,
        &Options {
            quality: false,
            ..options.clone()
        },
    );
    assert!(without.quality.is_none());
    assert_eq!(without.mesh.len(), result.mesh.len());
    assert_eq!(without.mesh.vertices.len(), result.mesh.vertices.len());
}

#[test]
fn thread_counts_give_the_same_mesh() {
    let contours = shapes::annulus(1.0, 0.5);
    let mesh = |threads| {
        let options = Options {
            region: RegionSelection::Both,
            threads,
            ..Options::tri()
        };
        let result = tri::mesh_contours(&contours, &options).unwrap();
        result.check().assert_valid();
        result.mesh
    };
    let one = mesh(1);
    let all = mesh(0);
    assert_eq!(one.len(), all.len());
    assert_eq!(one.vertices.len(), all.vertices.len());
}

#[test]
fn switching_stages_off_keeps_meshes_valid() {
    for (name, contours) in [
        ("flower", vec![shapes::flower(0.3, 5.0)]),
        ("annulus", shapes::annulus(1.0, 0.5)),
    ] {
        for (extra_minimizers, quality) in [(true, false), (false, true), (false, false)] {
            let options = Options {
                region: RegionSelection::Both,
                extra_minimizers,
                quality,
                ..Options::tri()
            };
            let what = format!("{name} (extra_minimizers {extra_minimizers}, quality {quality})");
            let (result, _) = mesh_and_check(&what, &contours, &options);
            assert_eq!(result.quality.is_some(), quality, "{what}");
        }
    }
}
