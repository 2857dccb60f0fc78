//! What both meshers do around the pipeline: run it, refine where it could not build valid
//! elements and run again, then keep the selected region(s).

use bevy_ecs::prelude::*;
use glam::DVec3;

use crate::components::{Cell, CellKey, GridPoint, Minimizer, VertexId};
use crate::error::{Error, Result};
use crate::geometry::angles::signed_measure;
use crate::mesh::{Mesh, Region};
use crate::options::{Options, RegionMode, RegionSelection};
use crate::pipeline::{Pipeline, Stage};
use crate::regions::{EXTERIOR_TAG, Materials};
use crate::report::MeshResult;
use crate::resources::QualityOutcome;
use crate::resources::{CellIndex, Domain, InputBoundary, MeshOutput, RefineRequests, Settings};
use crate::systems::quality::octree::{Untangled, untangle_construction};

/// How many times the 2D pipeline reruns to refine cells where it could not build valid
/// elements.
pub const REPAIR_ROUNDS_2D: usize = 4;

/// The same for 3D, where the quality stage's flips and moves do most of the repair. Before the
/// flips, refining was measured to create bad tets faster than it removed them (bunny: 1
/// became 88); with them, one to three rounds fix the rotated boxes and thin plates we tried,
/// and the rotated box of `tests/mesh3d.rs` at level 6 needs more than three. A rerun costs a
/// whole pipeline run, and is only paid when the mesh is invalid.
pub const REPAIR_ROUNDS_3D: usize = 6;

/// How far below `--max-level` the 3D repair may refine.
pub const REPAIR_EXTRA_LEVELS_3D: u8 = 3;

/// Runs the pipeline; where a cell's minimizer could not be placed inside it, or an element
/// comes out inverted, refines those cells and runs again (at most `rounds` times).
/// Returns the elements of both regions, the refusal of a run too large for
/// `Options::max_elements` (see [`crate::limits`]), or the first stage error.
///
/// In 3D the repair stops early when a round leaves more than twice the fewest cells to refine
/// so far, and
/// never refines a cell more than [`REPAIR_EXTRA_LEVELS_3D`] below `--max-level`: input that
/// intersects itself (overlapping components) has bad tets all along the intersection, and
/// refining them without these limits was measured to take minutes and gigabytes.
pub fn run_with_repair<const N: usize>(pipeline: &mut Pipeline, rounds: usize) -> Result<Mesh<N>> {
    let mut fewest = usize::MAX / 2;
    let progress = pipeline
        .world()
        .resource::<crate::resources::Settings>()
        .0
        .progress
        .clone();
    for round in 0..=rounds {
        run_within_limits(pipeline, progress.as_ref(), round)?;
        let mut bad = cells_of_inverted_elements::<N>(pipeline.world_mut());
        bad.extend(cells_of_long_elements::<N>(pipeline.world_mut()));
        let world = pipeline.world_mut();
        // In 3D a valid mesh is kept as it is: the minimize stage's requests (a minimizer that
        // had to leave its cell) are worth a whole rerun only in 2D, where they are cheap.
        if N == 4 {
            let deepest =
                world.resource::<crate::resources::Settings>().0.max_level + REPAIR_EXTRA_LEVELS_3D;
            bad.retain(|k| k.level < deepest);
            // A round may leave a few more bad cells than the last (the new cells have new
            // neighbours); twice the fewest so far means the repair is not converging.
            if bad.is_empty() || bad.len() > 2 * fewest {
                break;
            }
            fewest = fewest.min(bad.len());
        }
        world.resource_mut::<RefineRequests>().0.extend(bad);
        if world.resource::<RefineRequests>().0.is_empty() || round == rounds {
            break;
        }
        pipeline.rewind();
    }
    Ok(std::mem::take(
        &mut pipeline.world_mut().resource_mut::<MeshOutput<N>>().0,
    ))
}

/// Runs the remaining stages, but stops with the refusal when refine found the next level
/// too large, or when the balanced tree is estimated to make more elements than allowed
/// (before adjust, minimize and connect allocate per grid point, minimizer and element).
fn run_within_limits(
    pipeline: &mut Pipeline,
    progress: Option<&crate::options::ProgressHook>,
    round: usize,
) -> Result<()> {
    while let Some(next) = pipeline.next_stage() {
        if let Some(hook) = progress {
            (hook.0)(next, round);
        }
        let Some(stage) = pipeline.step()? else {
            break;
        };
        let world = pipeline.world_mut();
        if let Some(refused) = world.remove_resource::<crate::limits::SizeRefused>() {
            return Err(crate::Error::TooLarge(refused.0));
        }
        if stage == Stage::Connect
            && let Some(mut table) = world.get_resource_mut::<crate::systems::adjust::GridTable>()
        {
            table.release();
        }
        if stage == Stage::Balance {
            let leaves = world.resource::<CellIndex>().0.len() as u64;
            let dim = world.resource::<Domain>().dim;
            crate::limits::check(
                crate::limits::elements_for_leaves(dim, leaves),
                world.resource::<Settings>().0.max_elements,
                "the refined tree",
            )?;
        }
    }
    Ok(())
}

/// Cells owning a minimizer of an element with an edge longer than `--max-size`: near the
/// boundary, minimizers and pushed grid points make edges longer than the cell side.
fn cells_of_long_elements<const N: usize>(world: &mut World) -> Vec<CellKey> {
    let Some(limit) = world.resource::<crate::resources::Settings>().0.max_size else {
        return Vec::new();
    };
    let mesh = &world.resource::<MeshOutput<N>>().0;
    let vertices: Vec<u32> = mesh
        .elements
        .iter()
        .filter(|e| longest_edge(e.map(|v| mesh.vertices[v as usize])) > limit)
        .flat_map(|e| e.iter().copied())
        .collect();
    cells_of_minimizers(world, vertices)
}

/// Length of the longest edge of a simplex.
pub fn longest_edge<const N: usize>(points: [DVec3; N]) -> f64 {
    let mut longest: f64 = 0.0;
    for i in 0..N {
        for j in i + 1..N {
            longest = longest.max(points[i].distance(points[j]));
        }
    }
    longest
}

/// Cells owning a minimizer of an element with non-positive measure, or of an element around
/// a vertex where a region's boundary is pinched (3D: two sheets of the surface too close for
/// the cells, e.g. a plate thinner than a cell).
fn cells_of_inverted_elements<const N: usize>(world: &mut World) -> Vec<CellKey> {
    let grid_points = world.query::<(&VertexId, &GridPoint)>().iter(world).count() as u32;
    let mesh = &world.resource::<MeshOutput<N>>().0;
    let pinched = crate::check::pinched_vertices(mesh);
    let bad: Vec<u32> = mesh
        .elements
        .iter()
        .filter(|e| {
            signed_measure(e.map(|v| mesh.vertices[v as usize])) <= 0.0
                || (!pinched.is_empty() && e.iter().any(|v| pinched.binary_search(v).is_ok()))
        })
        .flat_map(|e| e.iter().copied().filter(|&v| v >= grid_points))
        .collect();
    cells_of_minimizers(world, bad)
}

/// The cells of the minimizers among mesh vertices `bad` (other vertices are ignored).
fn cells_of_minimizers(world: &mut World, mut bad: Vec<u32>) -> Vec<CellKey> {
    if bad.is_empty() {
        return Vec::new();
    }
    bad.sort_unstable();
    bad.dedup();
    let mut minimizers = world.query::<(&VertexId, &Minimizer)>();
    let cells: Vec<Entity> = minimizers
        .iter(world)
        .filter(|(id, _)| bad.binary_search(&id.0).is_ok())
        .map(|(_, m)| m.cell)
        .collect();
    cells
        .into_iter()
        .filter_map(|e| world.get::<Cell>(e).map(|c| c.key))
        .collect()
}

/// Runs with repair and packs the selected region(s) with timings and the quality outcome.
pub fn run<const N: usize>(pipeline: &mut Pipeline, options: &Options) -> Result<MeshResult<N>> {
    let mut result = selected::<N>(pipeline, options)?;
    find_boundary(&mut result);
    Ok(result)
}

/// [`run`] on a pipeline no one looks at afterwards: its world (cells, grid points,
/// minimizers: a third of the heap at the bunny's level 7) goes before the boundary search
/// allocates its face table, which was the peak of the run.
pub fn run_owned<const N: usize>(
    mut pipeline: Pipeline,
    options: &Options,
) -> Result<MeshResult<N>> {
    let mut result = selected::<N>(&mut pipeline, options)?;
    drop(pipeline);
    find_boundary(&mut result);
    Ok(result)
}

/// The interface and box facets of the result's mesh.
fn find_boundary<const N: usize>(result: &mut MeshResult<N>) {
    let (lo, hi) = result.root_box;
    let eps = 1e-9 * (hi - lo).length();
    result
        .mesh
        .find_boundary(result.root_box, eps, result.boundary.as_ref());
}

/// [`run`] up to the boundary search.
fn selected<const N: usize>(pipeline: &mut Pipeline, options: &Options) -> Result<MeshResult<N>> {
    let rounds = if N == 3 {
        REPAIR_ROUNDS_2D
    } else {
        REPAIR_ROUNDS_3D
    };
    let mut whole = run_with_repair::<N>(pipeline, rounds)?;
    let untangled = untangle_fallback(pipeline, options, &mut whole);
    let region = options.region;
    let world = pipeline.world();
    let boundary = world.resource::<InputBoundary>().0.clone();
    let root_box = world.resource::<Domain>().bounds();
    // Touching polygons carry their loops' labels from connect; under `--regions nested`
    // every region between nested boundaries gets a tag.
    let materials = match (boundary.touching(), options.regions) {
        (Some(touching), mode) => {
            let labels = whole.materials.take().map(|m| m.tags).unwrap_or_default();
            Some(Materials::touching(
                &labels,
                touching,
                mode == RegionMode::Nested,
            ))
        }
        (None, RegionMode::Nested) => Some(Materials::nested(&whole, boundary.as_ref())),
        (None, RegionMode::Parity) => None,
    };
    let mesh = match materials {
        None => whole.filter(|r| region.keeps(r)),
        Some(materials) => {
            // The selection goes by material: the interior is every region some input
            // component encloses (a cavity, a part in a part), the exterior the rest.
            let outside = |e: usize| materials.tags[e] == EXTERIOR_TAG;
            let keep = |e: usize| match region {
                RegionSelection::Interior => !outside(e),
                RegionSelection::Exterior => outside(e),
                RegionSelection::Both => true,
            };
            let keep: Vec<bool> = (0..whole.len()).map(keep).collect();
            // The sides become "enclosed by some component" and "outside all": the two
            // regions the invariants hold for (a cavity kept with its shell is no hole).
            for (region, &tag) in whole.regions.iter_mut().zip(&materials.tags) {
                *region = if tag == EXTERIOR_TAG {
                    Region::Exterior
                } else {
                    Region::Interior
                };
            }
            whole.materials = Some(materials);
            whole.filter_elements(|e| keep[e])
        }
    };
    // The selection is a copy: the whole mesh goes before the boundary search allocates.
    drop(whole);
    Ok(MeshResult {
        mesh,
        boundary,
        root_box,
        stages: pipeline.stage_seconds(),
        quality: world.get_resource::<QualityOutcome>().copied(),
        extra_minimizers: extra_minimizer_count(world),
        box_retries: 0,
        construction_untangled: untangled,
    })
}

/// In 3D without the quality stage, the local untangling of inverted tets the construction
/// left after its repair rounds ([`untangle_construction`]); `None` in 2D or with quality.
fn untangle_fallback<const N: usize>(
    pipeline: &mut Pipeline,
    options: &Options,
    whole: &mut Mesh<N>,
) -> Option<Untangled> {
    if options.quality {
        return None;
    }
    let tets = (whole as &mut dyn std::any::Any).downcast_mut::<crate::mesh::TetMesh>()?;
    Some(untangle_construction(pipeline.world_mut(), tets))
}

/// `result` when it passes its invariant check, else [`Error::InvalidMesh`] with the problems:
/// what the checked meshing calls return.
pub fn checked<const N: usize>(result: MeshResult<N>) -> Result<MeshResult<N>> {
    let check = result.check();
    if check.is_valid() {
        Ok(result)
    } else {
        Err(Error::InvalidMesh(check.problems()))
    }
}

/// The number of extra minimizers in the world.
pub fn extra_minimizer_count(world: &World) -> usize {
    world
        .try_query::<&Minimizer>()
        .map_or(0, |mut q| q.iter(world).filter(|m| m.extra).count())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checked_refuses_an_inverted_element() {
        let options = Options {
            max_level: 5,
            ..Options::tri()
        };
        let circle = crate::shapes::circle(glam::DVec2::ZERO, 1.0);
        let mut result = crate::tri::mesh_contours_unchecked(&[circle], &options).unwrap();
        result.check().assert_valid();
        result.mesh.elements[0].swap(0, 1);
        let Err(Error::InvalidMesh(problems)) = checked(result) else {
            panic!("an inverted triangle passed the check");
        };
        assert!(!problems.is_empty());
        let message = Error::InvalidMesh(problems).in_file("disc.svg").to_string();
        assert!(message.starts_with("disc.svg: the mesh failed its invariant check: "));
    }
}
