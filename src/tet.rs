//! The 3D mesher: a closed triangle surface in, a tetrahedral mesh out.

use std::sync::Arc;

use bevy_ecs::prelude::*;
use bevy_ecs::schedule::IntoScheduleConfigs;
use bevy_ecs::system::ScheduleSystem;

use crate::error::{Error, Result};
use crate::geometry::Boundary;
use crate::geometry::solid::Solid;
use crate::geometry::surface::Surface;
use crate::options::{InsideTest, Options};
use crate::pipeline::{Pipeline, Stage};
use crate::report::MeshResult;
use crate::resources::{
    CellIndex, Domain, InputBoundary, RefineRequests, Settings, SolidInput, VertexCount,
};
use crate::systems::{adjust, balance, connect, extra_minimizer, minimize, quality, refine};

/// A pipeline with the default 3D systems in every stage, ready to [`Pipeline::run`].
/// Refuses runs whose `min_level` alone exceeds `options.max_elements`.
pub fn pipeline(solid: Solid, options: &Options) -> Result<Pipeline> {
    options.validate()?;
    options.check_min_level(3)?;
    let solid = Arc::new(solid);
    let (lo, hi) = solid.surface.bounding_box();
    let mut world = World::new();
    world.insert_resource(SolidInput(solid.clone()));
    let domain = Domain::for_input(3, lo, hi, options.bbox)?;
    pipeline_over(world, domain, solid, options, refine::octree::refine_octree)
}

/// A pipeline over `world` and `boundary` with `refine` as its refine stage and the default 3D
/// systems in the others: the mesher's, or the enumeration's forced trees
/// ([`crate::enumerate3d`]) over the same later stages.
pub fn pipeline_over<M>(
    mut world: World,
    domain: Domain,
    boundary: Arc<dyn Boundary>,
    options: &Options,
    refine: impl IntoScheduleConfigs<ScheduleSystem, M>,
) -> Result<Pipeline> {
    crate::components::register_all(&mut world);
    let options = &options.resolved(domain.root_size)?;
    world.insert_resource(Settings(options.clone()));
    world.insert_resource(domain);
    world.insert_resource(InputBoundary(boundary));
    world.init_resource::<CellIndex>();
    world.init_resource::<RefineRequests>();
    world.init_resource::<VertexCount>();
    let mut pipeline = Pipeline::new(world, options.threads)?;
    pipeline.set_stage(Stage::Refine, refine);
    pipeline.set_stage(Stage::Balance, balance::balance_tree);
    pipeline.set_stage(Stage::Adjust, adjust::adjust_grid_points);
    pipeline.set_stage(Stage::Minimize, minimize::octree::minimize_octree);
    pipeline.set_stage(
        Stage::ExtraMinimizer,
        extra_minimizer::octree::extra_minimizers_octree,
    );
    pipeline.set_stage(Stage::Connect, connect::octree::connect_octree);
    if options.quality {
        pipeline.set_stage(Stage::Quality, quality::octree::quality_octree);
    }
    Ok(pipeline)
}

/// Validates the surface (closed, manifold, finite) and builds its index.
pub fn solid_from_surface(surface: &Surface) -> Result<Solid> {
    Solid::new(surface).map_err(Error::Geometry)
}

/// The solid of `surface` with the inside test `inside`: [`solid_from_surface`], or
/// [`Solid::by_winding`].
pub fn solid_with(surface: &Surface, inside: InsideTest) -> Result<Solid> {
    match inside {
        InsideTest::Strict => solid_from_surface(surface),
        InsideTest::Winding => Solid::by_winding(surface).map_err(Error::Geometry),
    }
}

/// Meshes a closed surface. A mesh that fails its invariant check is [`Error::InvalidMesh`].
pub fn mesh_surface(surface: Surface, options: &Options) -> Result<MeshResult<4>> {
    crate::mesher::checked(mesh_surface_unchecked(surface, options)?)
}

/// [`mesh_surface`] without the final check: the mesh comes back even when it is invalid.
pub fn mesh_surface_unchecked(surface: Surface, options: &Options) -> Result<MeshResult<4>> {
    options.validate()?;
    options.check_min_level(3)?;
    let solid = solid_with(&surface, options.inside)?;
    crate::mesher::run_owned::<4>(pipeline(solid, options)?, options)
}
