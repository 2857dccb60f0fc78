//! Swap a stage for one of your own and add a system after another. Here the minimize stage
//! puts every boundary cell's minimizer at the input point nearest the cell centre (none of
//! the default's slides and fallbacks), and a system added to connect counts the triangles.
//! A replacement must keep the stage's contract (the top of `src/systems/minimize/mod.rs`);
//! one that does not gets an `Error::Stage` naming the stage and what is missing.
//!
//! `cargo run --release --example swap_stage`

use bevy_ecs::prelude::*;
use dcmesh::components::{Cell, CellKey};
use dcmesh::resources::{Domain, InputBoundary, MeshOutput};
use dcmesh::systems::GridView;
use dcmesh::systems::minimize::{self, CellClass, quadtree};
use dcmesh::{Error, Options, RegionSelection, Stage, shapes, tri};

fn nearest_point_minimize(world: &mut World) -> bevy_ecs::error::Result {
    let domain = *world.resource::<Domain>();
    let boundary = world.resource::<InputBoundary>().0.clone();
    let mut leaves = world.query::<(Entity, &Cell)>();
    let leaves: Vec<(Entity, CellKey)> = leaves.iter(world).map(|(e, c)| (e, c.key)).collect();
    let grid = GridView::new(world);
    let placed: Vec<_> = leaves
        .iter()
        .map(|&(cell, key)| {
            let centre = domain.cell_center(key);
            let polygon = quadtree::polygon_samples(&grid, key);
            if quadtree::classify(&polygon) != CellClass::Boundary {
                return (cell, key, centre, false, true);
            }
            let p = boundary.closest(centre).point;
            // A cell whose polygon the point does not see whole is refined on the next run.
            let sees = quadtree::in_fan_kernel(&polygon, p);
            (cell, key, if sees { p } else { centre }, sees, sees)
        })
        .collect();
    minimize::spawn_minimizers(world, &placed);
    Ok(())
}

#[derive(Resource, Default)]
struct Triangles(usize);

fn main() -> dcmesh::Result<()> {
    let options = Options {
        region: RegionSelection::Both,
        ..Options::tri()
    };
    let curve = tri::curve_from_contours(&[shapes::flower(0.3, 5.0)], &options)?;
    let mut pipeline = tri::pipeline(curve, &options)?;
    pipeline.set_stage(Stage::Minimize, nearest_point_minimize);
    pipeline.world_mut().init_resource::<Triangles>();
    pipeline.add_to_stage(
        Stage::Connect,
        |mesh: Res<MeshOutput<3>>, mut count: ResMut<Triangles>| count.0 = mesh.0.len(),
    );
    let result = dcmesh::mesher::run::<3>(&mut pipeline, &options)?;
    let check = result.check();
    check.assert_valid();
    println!(
        "our minimize: {} triangles (connect last built {}), angles {:.2}-{:.2} deg",
        result.mesh.len(),
        pipeline.world().resource::<Triangles>().0,
        check.angles.min_deg,
        check.angles.max_deg
    );

    // A stage that does nothing breaks the contract: the run stops there with an error.
    let curve = tri::curve_from_contours(&[shapes::flower(0.3, 5.0)], &options)?;
    let mut pipeline = tri::pipeline(curve, &options)?;
    pipeline.set_stage(Stage::Minimize, || {});
    match pipeline.run() {
        Err(Error::Stage { stage, message }) => println!("no-op minimize: {stage}: {message}"),
        other => panic!("expected a stage error, got {other:?}"),
    }
    Ok(())
}
