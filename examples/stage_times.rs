//! Time each stage of the 2D and 3D pipelines, one stage at a time, and show what each built.
//!
//! `cargo run --release --example stage_times [max-level-3d]`

use bevy_ecs::prelude::*;
use dcmesh::components::{Cell, GridPoint, Minimizer};
use dcmesh::geometry::surface::shapes as solids;
use dcmesh::{Options, Pipeline, RegionSelection, shapes, tet, tri};

fn count<C: Component>(world: &mut World) -> usize {
    world.query::<&C>().iter(world).count()
}

/// Steps through one run of the pipeline, printing each stage's time and the world's counts.
fn step_through(name: &str, pipeline: &mut Pipeline, elements: impl Fn(&Pipeline) -> usize) {
    println!("{name}:");
    while let Some(stage) = pipeline.step().unwrap_or_else(|e| panic!("{name}: {e}")) {
        let seconds = pipeline.timings().last().map_or(0.0, |t| t.seconds);
        let world = pipeline.world_mut();
        let (cells, points, minimizers) = (
            count::<Cell>(world),
            count::<GridPoint>(world),
            count::<Minimizer>(world),
        );
        println!(
            "  {:>16} {:9.3} ms  cells {cells:>7}  grid points {points:>7}  minimizers \
             {minimizers:>7}  elements {:>8}",
            stage.name(),
            seconds * 1e3,
            elements(pipeline)
        );
    }
}

fn main() -> dcmesh::Result<()> {
    let level: u8 = match std::env::args().nth(1) {
        Some(arg) => arg
            .parse()
            .map_err(|_| dcmesh::Error::Options(format!("max level `{arg}` is not a number")))?,
        None => 5,
    };
    let options = Options {
        region: RegionSelection::Both,
        ..Options::tri()
    };
    let curve = tri::curve_from_contours(&[shapes::flower(0.3, 5.0)], &options)?;
    let mut pipeline = tri::pipeline(curve, &options)?;
    step_through("2D flower", &mut pipeline, |p| {
        p.mesh::<3>().map_or(0, |m| m.len())
    });

    let options = Options {
        region: RegionSelection::Both,
        max_level: level,
        min_level: 3.min(level),
        ..Options::tet()
    };
    let solid = tet::solid_from_surface(&solids::torus(1.0, 0.35, 96, 48))?;
    let mut pipeline = tet::pipeline(solid, &options)?;
    step_through(&format!("3D torus, level {level}"), &mut pipeline, |p| {
        p.mesh::<4>().map_or(0, |m| m.len())
    });
    Ok(())
}
