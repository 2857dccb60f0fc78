//! The 2D mesher: a closed curve in, a triangle mesh with guaranteed angles out.

use std::sync::Arc;

use bevy_ecs::prelude::*;

use crate::check::MeshCheck;
use crate::error::{Error, Result};
use crate::geometry::contour::Contour;
use crate::geometry::curve::{Curve, Sampling, sample_contours};
use crate::geometry::repair::{FillRule, RepairSummary, repair};
use crate::options::Options;
use crate::pipeline::{Pipeline, Stage};
use crate::report::MeshResult;
use crate::resources::{
    CellIndex, CurveInput, CutCorners, Domain, InputBoundary, RefineRequests, Settings, VertexCount,
};
use crate::systems::{adjust, balance, connect, extra_minimizer, minimize, quality, refine};

/// Samples contours into a [`Curve`] (paper §3.1: turn <= 10° between neighbouring chords,
/// chord error below `options.tolerance` times the bounding-box diagonal) and validates it.
/// Strict: refuses outlines that touch or cross themselves; see [`prepare_curve`].
pub fn curve_from_contours(contours: &[Contour], options: &Options) -> Result<Curve> {
    let (flattening, size_samples, _) = samplings(contours, options)?;
    Curve::new(sample_contours(contours, flattening), size_samples).map_err(Error::Geometry)
}

/// The curve to mesh: the strict [`curve_from_contours`] when it accepts the input, else (with
/// `options.repair`) the curve of the [repaired](crate::geometry::repair::repair) outlines,
/// with what the repair changed.
pub fn prepare_curve(
    contours: &[Contour],
    options: &Options,
) -> Result<(Curve, Option<RepairSummary>)> {
    let (flattening, size_samples, extent) = samplings(contours, options)?;
    if options.fill == FillRule::EvenOdd || !options.repair {
        match Curve::new(sample_contours(contours, flattening), size_samples) {
            Ok(curve) => return Ok((curve, None)),
            Err(message) if !options.repair => return Err(Error::Geometry(message)),
            Err(_) => {}
        }
    }
    // Touching points are opened by a few finest cells (the root is 1.5 extents wide).
    let gap = 4.0 * 1.5 * extent * 0.5f64.powi(options.max_level as i32);
    let (repaired, summary) = repair(contours, options.fill, flattening, gap);
    if repaired.is_empty() {
        return Err(Error::Geometry(format!(
            "nothing encloses any area after the repair ({summary})"
        )));
    }
    let curve = Curve::new(sample_contours(&repaired, flattening), size_samples)
        .map_err(|e| Error::Geometry(format!("{e}, even after the repair ({summary})")))?;
    Ok((curve, Some(summary)))
}

/// The flattening and size samplings for `contours`, and their largest extent; refuses bad
/// options, non-finite coordinates and empty input.
fn samplings(contours: &[Contour], options: &Options) -> Result<(Sampling, Sampling, f64)> {
    options.validate()?;
    if contours
        .iter()
        .any(|c| c.segments.iter().any(|s| !s.is_finite()))
    {
        return Err(Error::Geometry(
            "a coordinate is not a finite number".into(),
        ));
    }
    let (lo, hi) = contours
        .iter()
        .flat_map(|c| &c.segments)
        .flat_map(|s| [s.start(), s.end()])
        .fold(
            (glam::DVec2::INFINITY, glam::DVec2::NEG_INFINITY),
            |(lo, hi), p| (lo.min(p), hi.max(p)),
        );
    if !lo.is_finite() {
        return Err(Error::Geometry("the input has no outline".into()));
    }
    let diagonal = (hi - lo).length();
    // Bézier pieces are flattened much finer than the size samples: the polyline is the
    // geometry the mesh conforms to.
    let flattening = Sampling {
        max_turn_deg: 2.0,
        chord_error: options.tolerance * diagonal * 0.1,
    };
    let size_samples = Sampling {
        max_turn_deg: 10.0,
        chord_error: options.tolerance * diagonal,
    };
    Ok((flattening, size_samples, (hi - lo).max_element()))
}

/// A pipeline with the default 2D systems in every stage, ready to [`Pipeline::run`].
/// Refuses runs whose `min_level` alone exceeds `options.max_elements`.
pub fn pipeline(curve: Curve, options: &Options) -> Result<Pipeline> {
    options.validate()?;
    options.check_min_level(2)?;
    let curve = Arc::new(curve);
    let (lo, hi) = (curve.min.extend(0.0), curve.max.extend(0.0));
    let mut world = World::new();
    crate::components::register_all(&mut world);
    let domain = Domain::for_input(2, lo, hi, options.bbox)?;
    let options = &options.resolved(domain.root_size)?;
    world.insert_resource(Settings(options.clone()));
    world.insert_resource(domain);
    world.insert_resource(InputBoundary(curve.clone()));
    world.insert_resource(CurveInput(curve));
    world.init_resource::<CellIndex>();
    world.init_resource::<RefineRequests>();
    world.init_resource::<CutCorners>();
    world.init_resource::<VertexCount>();
    let mut pipeline = Pipeline::new(world, options.threads)?;
    pipeline.set_stage(Stage::Refine, refine::quadtree::refine_quadtree);
    pipeline.set_stage(Stage::Balance, balance::balance_tree);
    pipeline.set_stage(Stage::Adjust, adjust::adjust_grid_points);
    pipeline.set_stage(Stage::Minimize, minimize::quadtree::minimize_quadtree);
    pipeline.set_stage(
        Stage::ExtraMinimizer,
        extra_minimizer::quadtree::extra_minimizers_quadtree,
    );
    pipeline.set_stage(Stage::Connect, connect::quadtree::connect_quadtree);
    if options.quality {
        pipeline.set_stage(Stage::Quality, quality::quadtree::quality_quadtree);
    }
    Ok(pipeline)
}

/// Meshes closed contours: samples them (repairing them if `options.repair` and they need
/// it), runs the pipeline with repair, keeps the selected region(s). A mesh that fails its invariant check is [`Error::InvalidMesh`].
pub fn mesh_contours(contours: &[Contour], options: &Options) -> Result<MeshResult<3>> {
    crate::mesher::checked(mesh_contours_unchecked(contours, options)?)
}

/// [`mesh_contours`] without the final check: the mesh comes back even when it is invalid.
pub fn mesh_contours_unchecked(contours: &[Contour], options: &Options) -> Result<MeshResult<3>> {
    let (curve, _) = prepare_curve(contours, options)?;
    mesh_curve_unchecked(curve, options)
}

/// Meshes an already sampled curve; an invalid mesh is [`Error::InvalidMesh`].
pub fn mesh_curve(curve: Curve, options: &Options) -> Result<MeshResult<3>> {
    crate::mesher::checked(mesh_curve_unchecked(curve, options)?)
}

/// Growths of the automatic root box (fractions of its side) tried in turn when its mesh fails
/// the invariant check. The construction's rare failures (seen at acute corners of glyphs)
/// depend on where the grid lines fall, so a box that moves them by a fraction of a cell
/// usually passes. A box the caller set is kept as it is.
const RETRY_GROWTHS: [f64; 2] = [0.0371, 0.0713];

/// [`mesh_curve`] without the final check: the mesh comes back even when it is invalid, after
/// the retries with a shifted root box (two growths of a few percent) also failed.
pub fn mesh_curve_unchecked(curve: Curve, options: &Options) -> Result<MeshResult<3>> {
    mesh_curve_with_check(curve, options, false).map(|(result, _)| result)
}

/// [`mesh_curve_unchecked`] with the invariant check of the mesh it returns, which deciding on
/// the retries computes anyway: the command line reports it instead of checking the mesh a
/// second time. With a root box set there is no retry, and the check is made only if
/// `check_set_box`.
pub fn mesh_curve_with_check(
    curve: Curve,
    options: &Options,
    check_set_box: bool,
) -> Result<(MeshResult<3>, Option<MeshCheck>)> {
    let once = |options: &Options| {
        crate::mesher::run_owned::<3>(pipeline(curve.clone(), options)?, options)
    };
    let first = once(options)?;
    if options.bbox.is_some() {
        let check = check_set_box.then(|| first.check());
        return Ok((first, check));
    }
    let first_check = first.check();
    if first_check.is_valid() {
        return Ok((first, Some(first_check)));
    }
    let (lo, hi) = first.root_box;
    let side = (hi - lo).x;
    for (tried, growth) in RETRY_GROWTHS.into_iter().enumerate() {
        // Grown more on the low side, so that the grid also shifts against the input.
        let (below, above) = (side * growth * 0.6, side * growth * 0.4);
        let shifted = Options {
            bbox: Some(((lo - below).to_array(), (hi + above).to_array())),
            ..options.clone()
        };
        let mut retry = once(&shifted)?;
        retry.box_retries = tried + 1;
        let check = retry.check();
        if check.is_valid() {
            return Ok((retry, Some(check)));
        }
    }
    let first = MeshResult {
        box_retries: RETRY_GROWTHS.len(),
        ..first
    };
    Ok((first, Some(first_check)))
}
