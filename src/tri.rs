//! The 2D mesher: a closed curve in, a triangle mesh with guaranteed angles out.

use std::sync::Arc;

use bevy_ecs::prelude::*;

use crate::components::Minimizer;
use crate::error::{Error, Result};
use crate::geometry::contour::Contour;
use crate::geometry::curve::{Curve, Sampling, sample_contours};
use crate::mesh::TriMesh;
use crate::options::Options;
use crate::pipeline::{Pipeline, Stage};
use crate::report::MeshResult;
use crate::systems::quality::QualityOutcome;
use crate::resources::{
    CellIndex, CurveInput, Domain, InputBoundary, MeshOutput, RefineRequests, Settings, VertexCount,
};
use crate::systems::{adjust, balance, connect, extra_minimizer, minimize, quality, refine};

/// Samples contours into a [`Curve`] (paper §3.1: turn <= 10° between neighbouring chords,
/// chord error below `options.tolerance` times the bounding-box diagonal) and validates it.
pub fn curve_from_contours(contours: &[Contour], options: &Options) -> Result<Curve> {
    options.validate()?;
    if contours.iter().any(|c| c.segments.iter().any(|s| !s.is_finite())) {
        return Err(Error::Geometry("a coordinate is not a finite number".into()));
    }
    let (lo, hi) = contours
        .iter()
        .flat_map(|c| &c.segments)
        .flat_map(|s| [s.start(), s.end()])
        .fold((glam::DVec2::INFINITY, glam::DVec2::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p), hi.max(p))
        });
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
    Curve::new(sample_contours(contours, flattening), size_samples).map_err(Error::Geometry)
}

/// A pipeline with the default 2D systems in every stage, ready to [`Pipeline::run`].
pub fn pipeline(curve: Curve, options: &Options) -> Result<Pipeline> {
    options.validate()?;
    let curve = Arc::new(curve);
    let (lo, hi) = (curve.min.extend(0.0), curve.max.extend(0.0));
    let mut world = World::new();
    world.insert_resource(Settings(options.clone()));
    world.insert_resource(Domain::around(2, lo, hi));
    world.insert_resource(InputBoundary(curve.clone()));
    world.insert_resource(CurveInput(curve));
    world.init_resource::<CellIndex>();
    world.init_resource::<RefineRequests>();
    world.init_resource::<VertexCount>();
    let mut pipeline = Pipeline::new(world, options.threads)?;
    pipeline.set_stage(Stage::Refine, refine::refine_quadtree);
    pipeline.set_stage(Stage::Balance, balance::balance_tree);
    pipeline.set_stage(Stage::Adjust, adjust::adjust_grid_points);
    pipeline.set_stage(Stage::Minimize, minimize::minimize_quadtree);
    pipeline.set_stage(Stage::ExtraMinimizer, extra_minimizer::extra_minimizers_quadtree);
    pipeline.set_stage(Stage::Connect, connect::connect_quadtree);
    if options.quality {
        pipeline.set_stage(Stage::Quality, quality::quality_quadtree);
    }
    Ok(pipeline)
}

/// How many times the pipeline reruns to refine cells where it could not build valid elements.
pub const REPAIR_ROUNDS: usize = 4;

/// Runs the pipeline; where a cell's minimizer cannot see the whole cell or a triangle comes
/// out inverted, refines those cells and runs again (at most [`REPAIR_ROUNDS`] times).
/// Returns the mesh of both regions.
pub fn run_with_repair(pipeline: &mut Pipeline) -> TriMesh {
    for round in 0..=REPAIR_ROUNDS {
        pipeline.run();
        let bad = inverted_cells(pipeline.world_mut());
        let world = pipeline.world_mut();
        world.resource_mut::<RefineRequests>().0.extend(bad);
        if world.resource::<RefineRequests>().0.is_empty() || round == REPAIR_ROUNDS {
            break;
        }
        pipeline.rewind();
    }
    std::mem::take(&mut pipeline.world_mut().resource_mut::<MeshOutput<3>>().0)
}

/// Cells owning a minimizer of a triangle with non-positive area.
fn inverted_cells(world: &mut World) -> Vec<crate::components::CellKey> {
    let first_minimizer = {
        let mut q = world.query::<(&crate::components::VertexId, &crate::components::GridPoint)>();
        q.iter(world).count() as u32
    };
    let mesh = &world.resource::<MeshOutput<3>>().0;
    let mut bad_vertices: Vec<u32> = mesh
        .elements
        .iter()
        .filter(|t| {
            let [a, b, c] = t.map(|v| mesh.vertices[v as usize]);
            crate::systems::orient2(a, b, c) <= 0.0
        })
        .flat_map(|t| t.iter().copied().filter(|&v| v >= first_minimizer))
        .collect();
    if bad_vertices.is_empty() {
        return Vec::new();
    }
    bad_vertices.sort_unstable();
    bad_vertices.dedup();
    let mut q = world.query::<(&crate::components::VertexId, &Minimizer)>();
    let cells: Vec<Entity> = q
        .iter(world)
        .filter(|(id, _)| bad_vertices.binary_search(&id.0).is_ok())
        .map(|(_, m)| m.cell)
        .collect();
    cells
        .into_iter()
        .filter_map(|e| world.get::<crate::components::Cell>(e).map(|c| c.key))
        .collect()
}

/// Meshes closed contours: samples them, runs the pipeline with repair, keeps the selected
/// region(s).
pub fn mesh_contours(contours: &[Contour], options: &Options) -> Result<MeshResult<3>> {
    let curve = curve_from_contours(contours, options)?;
    mesh_curve(curve, options)
}

/// Meshes an already sampled curve.
pub fn mesh_curve(curve: Curve, options: &Options) -> Result<MeshResult<3>> {
    let mut pipeline = pipeline(curve, options)?;
    let mesh = run_with_repair(&mut pipeline);
    let region = options.region;
    let world = pipeline.world();
    Ok(MeshResult {
        mesh: mesh.filter(|r| region.keeps(r)),
        boundary: world.resource::<InputBoundary>().0.clone(),
        root_box: world.resource::<Domain>().bounds(),
        stages: pipeline.stage_seconds(),
        quality: world.get_resource::<QualityOutcome>().copied(),
    })
}
