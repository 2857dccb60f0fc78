//! Swapping stages: for each stage and dimension, a replacement of our own gives a valid mesh,
//! and a system that does nothing gives an `Error::Stage` naming the stage and the missing
//! data (never a panic). The contracts are written at the top of each stage's module.

use bevy_ecs::prelude::*;
use dcmesh::components::keys::neighbor_offsets;
use dcmesh::components::{Cell, CellKey, GridPoint, GridSize, Position, Sign, VertexId};
use dcmesh::geometry::surface::shapes as solids;
use dcmesh::mesher;
use dcmesh::resources::{CellIndex, Domain, InputBoundary, MeshOutput, QualityOutcome};
use dcmesh::systems::{GridView, connect, extra_minimizer, minimize, quality, refine};
use dcmesh::{Error, Options, Pipeline, RegionSelection, Stage, shapes, tet, tri};
use glam::DVec3;

/// The two dimensions.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Dim {
    Two,
    Three,
}

const DIMS: [Dim; 2] = [Dim::Two, Dim::Three];

fn options(dim: Dim) -> Options {
    match dim {
        Dim::Two => Options {
            region: RegionSelection::Both,
            ..Options::tri()
        },
        Dim::Three => Options {
            region: RegionSelection::Both,
            max_level: 4,
            min_level: 2,
            ..Options::tet()
        },
    }
}

/// A flower outline (2D) or a sphere (3D) with the default systems.
fn pipeline(dim: Dim) -> Pipeline {
    let options = options(dim);
    match dim {
        Dim::Two => {
            let curve = tri::curve_from_contours(&[shapes::flower(0.3, 5.0)], &options).unwrap();
            tri::pipeline(curve, &options).unwrap()
        }
        Dim::Three => {
            let surface = solids::icosphere(4, DVec3::ZERO, 1.0);
            let solid = tet::solid_from_surface(&surface).unwrap();
            tet::pipeline(solid, &options).unwrap()
        }
    }
}

/// Runs with repair, checks the mesh (invariants 1-3 and the tiling) and returns the
/// number of extra minimizers.
fn mesh_is_valid(dim: Dim, pipeline: &mut Pipeline, what: &str) -> usize {
    let options = options(dim);
    let (elements, check, extras) = match dim {
        Dim::Two => {
            let r = mesher::run::<3>(pipeline, &options).unwrap_or_else(|e| panic!("{what}: {e}"));
            (r.mesh.len(), r.check(), r.extra_minimizers)
        }
        Dim::Three => {
            let r = mesher::run::<4>(pipeline, &options).unwrap_or_else(|e| panic!("{what}: {e}"));
            (r.mesh.len(), r.check(), r.extra_minimizers)
        }
    };
    assert!(elements > 0, "{what}: no elements");
    assert!(check.is_valid(), "{what}: {:?}", check.problems());
    extras
}

/// Runs and expects the contract error of `stage`, with `missing` in its message.
fn fails_at(dim: Dim, pipeline: &mut Pipeline, stage: Stage, missing: &str) {
    let options = options(dim);
    let result = match dim {
        Dim::Two => mesher::run::<3>(pipeline, &options).map(|_| ()),
        Dim::Three => mesher::run::<4>(pipeline, &options).map(|_| ()),
    };
    match result {
        Err(Error::Stage {
            stage: name,
            message,
        }) => {
            assert_eq!(name, stage.name(), "{dim:?}: {message}");
            assert!(
                message.contains(missing),
                "{dim:?} {name}: `{message}` does not name `{missing}`"
            );
            assert!(!message.contains("panic"), "{dim:?} {name}: {message}");
            assert_eq!(
                pipeline.next_stage(),
                Some(stage),
                "the failed stage stays next"
            );
        }
        Err(other) => panic!("{dim:?} {stage:?}: not a stage error: {other}"),
        Ok(()) => panic!("{dim:?} {stage:?}: the no-op stage passed its contract"),
    }
}

fn nothing() {}

// ---------------------------------------------------------------------------------------------
// Replacements of our own
// ---------------------------------------------------------------------------------------------

/// Refine: every leaf down to level 3 first, then the default rule.
fn refine_uniform_first(dim: Dim) -> impl FnMut(&mut World) -> bevy_ecs::error::Result {
    move |world: &mut World| {
        refine::ensure_root(world);
        loop {
            let coarse: Vec<Entity> = {
                let mut q = world.query::<(Entity, &Cell)>();
                q.iter(world)
                    .filter(|(_, c)| c.key.level < 3)
                    .map(|(e, _)| e)
                    .collect()
            };
            if coarse.is_empty() {
                break;
            }
            refine::split_leaves(world, &coarse);
        }
        match dim {
            Dim::Two => refine::quadtree::refine_quadtree(world),
            Dim::Three => refine::octree::refine_octree(world),
        }
    }
}

/// Refine: cells that meet the boundary down to level 7, the others left at the root's
/// children (an unbalanced tree).
fn boundary_to_level_7(world: &mut World) -> bevy_ecs::error::Result {
    refine::refine_with(world, |key, segments| {
        key.level < 1 || (!segments.is_empty() && key.level < 7)
    });
    Ok(())
}

/// Balance: split any leaf that is coarser by two levels than a leaf it touches, found by
/// point location, until there is none.
fn naive_balance(world: &mut World) -> bevy_ecs::error::Result {
    let dim = world.resource::<Domain>().dim;
    let offsets = neighbor_offsets(dim);
    loop {
        let index = world.resource::<CellIndex>();
        let mut coarse: Vec<Entity> = index
            .0
            .keys()
            .flat_map(|&key| {
                offsets.iter().filter_map(move |&o| {
                    let n = key.neighbor(o)?;
                    let (leaf, e) = index.leaf_at(n.origin, key.level)?;
                    (leaf.level + 1 < key.level).then_some(e)
                })
            })
            .collect();
        if coarse.is_empty() {
            return Ok(());
        }
        coarse.sort_unstable();
        coarse.dedup();
        refine::split_leaves(world, &coarse);
    }
}

/// Adjust: the default, then checked: snapped points lie on the input, and every other point
/// is on the side its sign says.
fn checked_adjust(world: &mut World) -> bevy_ecs::error::Result {
    dcmesh::systems::adjust::adjust_grid_points(world)?;
    let boundary = world.resource::<InputBoundary>().0.clone();
    let mut q = world.query::<(&GridPoint, &Position, &GridSize, &Sign)>();
    let (mut near, mut closest, mut points) = (0, f64::INFINITY, 0);
    for (point, p, g, sign) in q.iter(world) {
        let d = boundary.distance(p.0);
        let ok = if sign.is_zero() {
            d <= 1e-9 * g.0
        } else {
            closest = closest.min(d / g.0);
            near += usize::from(d < 0.25 * g.0);
            *sign == Sign::of_side(boundary.is_inside(p.0))
        };
        points += 1;
        if !ok {
            let what = format!(
                "grid point {:?} ({sign:?}) is {d} from the input",
                point.key
            );
            return Err(format!("{what}, g = {}", g.0).into());
        }
    }
    eprintln!(
        "adjust: {near} of {points} points off the input closer than g/4, closest {closest:.3} g"
    );
    Ok(())
}

/// Minimize: the cell centre, or in a boundary cell the input point nearest it when that lies
/// in the cell (the cell is refined otherwise): none of the default's slides and fallbacks.
fn plain_minimize(dim: Dim) -> impl FnMut(&mut World) -> bevy_ecs::error::Result {
    move |world: &mut World| {
        let domain = *world.resource::<Domain>();
        let boundary = world.resource::<InputBoundary>().0.clone();
        let leaves: Vec<(Entity, CellKey)> = {
            let mut q = world.query::<(Entity, &Cell)>();
            q.iter(world).map(|(e, c)| (e, c.key)).collect()
        };
        let results: Vec<(Entity, CellKey, DVec3, bool, bool)> = {
            let grid = GridView::new(world);
            leaves
                .iter()
                .map(|&(e, key)| {
                    let centre = domain.cell_center(key);
                    let (class, kernel) = match dim {
                        Dim::Two => {
                            let samples = minimize::quadtree::polygon_samples(&grid, key);
                            (minimize::quadtree::classify(&samples), Some(samples))
                        }
                        Dim::Three => {
                            let samples = connect::octree::cell_samples(&grid, key);
                            let signs = samples.iter().map(|s| s.sign);
                            (connect::octree::classify_signs(signs), None)
                        }
                    };
                    if class != minimize::CellClass::Boundary {
                        return (e, key, centre, false, true);
                    }
                    let p = boundary.closest(centre).point;
                    let (lo, hi) = domain.cell_box(key);
                    let inside = match &kernel {
                        Some(samples) => minimize::quadtree::in_fan_kernel(samples, p),
                        None => p.cmpge(lo).all() && p.cmple(hi).all(),
                    };
                    (e, key, if inside { p } else { centre }, inside, inside)
                })
                .collect()
        };
        minimize::spawn_minimizers(world, &results);
        Ok(())
    }
}

/// Extra minimizers: none, after removing the sides of an earlier run.
fn no_extra_minimizers(world: &mut World) -> bevy_ecs::error::Result {
    extra_minimizer::clear_extra_sides(world);
    Ok(())
}

/// Connect: the default, then a rule of the construction checked on its output: an element
/// with a grid point off the input belongs to that point's side.
fn checked_connect(dim: Dim) -> impl FnMut(&mut World) -> bevy_ecs::error::Result {
    move |world: &mut World| {
        let mut side = Vec::new();
        let mut q = world.query_filtered::<(&VertexId, &Sign), With<GridPoint>>();
        for (v, sign) in q.iter(world) {
            let at = v.0 as usize;
            side.resize(side.len().max(at + 1), Sign::OnBoundary);
            side[at] = *sign;
        }
        let wrong = match dim {
            Dim::Two => {
                connect::quadtree::connect_quadtree(world)?;
                let mesh = &world.resource::<MeshOutput<3>>().0;
                wrong_sides(&side, &mesh.elements, &mesh.regions)
            }
            Dim::Three => {
                connect::octree::connect_octree(world)?;
                let mesh = &world.resource::<MeshOutput<4>>().0;
                wrong_sides(&side, &mesh.elements, &mesh.regions)
            }
        };
        if wrong > 0 {
            return Err(
                format!("{wrong} elements are not on the side of their grid points").into(),
            );
        }
        Ok(())
    }
}

fn wrong_sides<const N: usize>(
    side: &[Sign],
    elements: &[[u32; N]],
    regions: &[dcmesh::Region],
) -> usize {
    elements
        .iter()
        .zip(regions)
        .filter(|(e, r)| {
            e.iter().any(|&v| match side.get(v as usize) {
                Some(Sign::Inside) => **r != dcmesh::Region::Interior,
                Some(Sign::Outside) => **r != dcmesh::Region::Exterior,
                _ => false,
            })
        })
        .count()
}

/// Quality: measures the construction's angles and changes nothing.
fn measuring_quality(dim: Dim) -> impl FnMut(&mut World) -> bevy_ecs::error::Result {
    move |world: &mut World| {
        let ranges = match dim {
            Dim::Two => quality::quadtree::triangle_ranges(&world.resource::<MeshOutput<3>>().0),
            Dim::Three => quality::octree::dihedral_ranges(&world.resource::<MeshOutput<4>>().0),
        };
        world.insert_resource(QualityOutcome::from_ranges(ranges, ranges, 0, 0));
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------
// One test per stage
// ---------------------------------------------------------------------------------------------

#[test]
fn refine() {
    for dim in DIMS {
        let mut p = pipeline(dim);
        p.set_stage(Stage::Refine, refine_uniform_first(dim));
        mesh_is_valid(dim, &mut p, "uniform-first refine");

        let mut p = pipeline(dim);
        p.set_stage(Stage::Refine, nothing);
        fails_at(dim, &mut p, Stage::Refine, "no leaf cells");
    }
}

#[test]
fn balance() {
    for dim in DIMS {
        let mut p = pipeline(dim);
        p.set_stage(Stage::Balance, naive_balance);
        mesh_is_valid(dim, &mut p, "naive balance");

        let mut p = pipeline(dim);
        p.set_stage(Stage::Balance, nothing);
        if let Dim::Two = dim {
            // The quadtree's refine balances its own leaves (to refine the cells balancing
            // makes), so the tree is left unbalanced by a refine of our own.
            p.set_stage(Stage::Refine, boundary_to_level_7);
        }
        fails_at(dim, &mut p, Stage::Balance, "more than one level coarser");
    }
}

#[test]
fn adjust() {
    for dim in DIMS {
        let mut p = pipeline(dim);
        p.set_stage(Stage::Adjust, checked_adjust);
        mesh_is_valid(dim, &mut p, "checked adjust");

        let mut p = pipeline(dim);
        p.set_stage(Stage::Adjust, nothing);
        fails_at(dim, &mut p, Stage::Adjust, "`GridIndex` is missing");
    }
}

#[test]
fn minimize() {
    for dim in DIMS {
        let mut p = pipeline(dim);
        p.set_stage(Stage::Minimize, plain_minimize(dim));
        mesh_is_valid(dim, &mut p, "plain minimize");

        let mut p = pipeline(dim);
        p.set_stage(Stage::Minimize, nothing);
        fails_at(dim, &mut p, Stage::Minimize, "no primary minimizer");
    }
}

/// The stage is optional: doing nothing on a fresh pipeline is what `extra_minimizers: false`
/// does. Doing nothing after a run that placed extra minimizers leaves their sides behind.
#[test]
fn extra_minimizer() {
    for dim in DIMS {
        let mut p = pipeline(dim);
        p.set_stage(Stage::ExtraMinimizer, no_extra_minimizers);
        assert_eq!(mesh_is_valid(dim, &mut p, "no extra minimizers"), 0);

        let mut p = pipeline(dim);
        p.set_stage(Stage::ExtraMinimizer, nothing);
        assert_eq!(mesh_is_valid(dim, &mut p, "no-op extra minimizers"), 0);

        // The stale-sides contract needs a run that placed extra minimizers. Since their 3D
        // score sees connect's face split, the octree rarely wants one (none on the sphere and
        // the torus at levels 4-5, one on a coarse bunny at level 5), so this half is 2D only.
        if dim == Dim::Three {
            continue;
        }
        let mut p = pipeline(dim);
        let extras = mesh_is_valid(dim, &mut p, "default");
        assert!(
            extras > 0,
            "{dim:?}: the default run placed no extra minimizer"
        );
        p.set_stage(Stage::ExtraMinimizer, nothing);
        p.rewind();
        fails_at(
            dim,
            &mut p,
            Stage::ExtraMinimizer,
            "`ExtraSides` but no extra minimizer",
        );
    }
}

#[test]
fn connect() {
    for dim in DIMS {
        let mut p = pipeline(dim);
        p.set_stage(Stage::Connect, checked_connect(dim));
        mesh_is_valid(dim, &mut p, "checked connect");

        let mut p = pipeline(dim);
        p.set_stage(Stage::Connect, nothing);
        let missing = match dim {
            Dim::Two => "`MeshOutput<3>` is missing",
            Dim::Three => "`MeshOutput<4>` is missing",
        };
        fails_at(dim, &mut p, Stage::Connect, missing);
    }
}

/// The stage is optional: doing nothing leaves the construction's mesh and no outcome. A
/// stage that breaks the mesh fails the contract.
#[test]
fn quality() {
    for dim in DIMS {
        let mut p = pipeline(dim);
        p.set_stage(Stage::Quality, measuring_quality(dim));
        mesh_is_valid(dim, &mut p, "measuring quality");
        let outcome = p.world().get_resource::<QualityOutcome>().copied().unwrap();
        assert_eq!(outcome.moved, 0);
        assert!(outcome.min_before > 0.0 && outcome.min_before == outcome.min_after);

        let mut p = pipeline(dim);
        p.set_stage(Stage::Quality, nothing);
        mesh_is_valid(dim, &mut p, "no-op quality");
        assert!(p.world().get_resource::<QualityOutcome>().is_none());

        let mut p = pipeline(dim);
        p.set_stage(Stage::Quality, |world: &mut World| {
            world.remove_resource::<MeshOutput<3>>();
            world.remove_resource::<MeshOutput<4>>();
        });
        fails_at(dim, &mut p, Stage::Quality, "is missing (the elements)");
    }
}

// ---------------------------------------------------------------------------------------------
// Adding to a stage, errors and panics in systems
// ---------------------------------------------------------------------------------------------

#[derive(Resource, Default)]
struct Seen(usize);

#[test]
fn added_systems_run_after_the_stage_and_report_errors() {
    let mut p = pipeline(Dim::Two);
    p.world_mut().init_resource::<Seen>();
    p.add_to_stage(
        Stage::Connect,
        |mesh: Res<MeshOutput<3>>, mut seen: ResMut<Seen>| seen.0 = mesh.0.len(),
    );
    while p.next_stage() != Some(Stage::Quality) {
        p.step().unwrap();
    }
    let elements = p.mesh::<3>().unwrap().len();
    assert!(elements > 0);
    assert_eq!(p.world().resource::<Seen>().0, elements);

    let mut p = pipeline(Dim::Two);
    p.add_to_stage(Stage::Adjust, || -> bevy_ecs::error::Result {
        Err("the grid is not to my taste".into())
    });
    fails_with(&mut p, Stage::Adjust, "the grid is not to my taste");

    // bevy catches a panicking system; the pipeline reports it as the stage's error.
    let mut p = pipeline(Dim::Three);
    p.set_stage(Stage::Minimize, || panic!("a bug in my minimizer"));
    fails_with(&mut p, Stage::Minimize, "panicked");
}

fn fails_with(p: &mut Pipeline, stage: Stage, text: &str) {
    match p.run() {
        Err(Error::Stage {
            stage: name,
            message,
        }) => {
            assert_eq!(name, stage.name());
            assert!(message.contains(text), "{message}");
        }
        other => panic!("expected an error of {stage:?}, got {other:?}"),
    }
}

/// Two replacements together, on an input with two curves.
#[test]
fn a_replaced_stage_works_on_other_inputs() {
    let options = options(Dim::Two);
    let curve = tri::curve_from_contours(&shapes::annulus(1.0, 0.4), &options).unwrap();
    let mut p = tri::pipeline(curve, &options).unwrap();
    p.set_stage(Stage::Minimize, plain_minimize(Dim::Two));
    p.set_stage(Stage::Balance, naive_balance);
    let r = mesher::run::<3>(&mut p, &options).unwrap();
    r.check().assert_valid();
}
