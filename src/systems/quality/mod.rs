//! Quality stage (after connect): local changes that raise the worst angles the construction
//! left, without ever inverting an element, moving the boundary between the regions off the
//! input, or moving vertices on the root box.
//!
//! The construction alone misses the angle range in a few configurations (a snapped grid point
//! next to a boundary minimizer, sharp corners and features smaller than a cell on real
//! outlines, docs/method.md §2b); this stage repairs them locally. Two kinds of change:
//!
//! - vertex moves (both dimensions, [`improve`]): pattern search around a vertex of a bad
//!   element for the position that raises the worst score of its star; vertices on the input
//!   stay on it (in 2D they slide along the polyline and never over a sharp corner);
//! - edge flips (2D): the diagonal of two triangles of the same region is swapped when their
//!   quad is strictly convex (exact predicate) and the smaller of the two scores rises. An
//!   edge between the regions is the boundary and is never flipped.
//!
//! Only elements below the target and their neighbourhoods are looked at. The report gives the
//! angle range of each region before and after the stage.
//!
//! This module holds what both dimensions share (vertex moves, mobility); [`quadtree`] scores
//! triangles and flips edges, [`octree`] scores tets and [`flips`] repairs them.
//!
//! # Contract
//!
//! - Reads: [`MeshOutput`](crate::resources::MeshOutput), the grid points' signs and the
//!   minimizers' kinds (which vertices may move, [`vertex_mobility`]),
//!   [`InputBoundary`](crate::resources::InputBoundary) and
//!   [`CurveInput`](crate::resources::CurveInput) (2D) to keep boundary vertices on the input.
//! - Writes: [`MeshOutput`](crate::resources::MeshOutput) (same vertices, moved; elements
//!   flipped; only the kept regions, [`Options::kept_regions`](crate::Options::kept_regions)),
//!   [`QualityOutcome`] for the report (the kept regions).
//! - Works in parts ([`improve_by_parts`]): the band around the interface, then each kept
//!   region with the interface fixed, so a single-region run gives exactly that region of
//!   `--region both`.
//! - Optional: with no systems, or a system that does nothing, the mesh is the construction's
//!   and the report has no quality outcome. The pipeline removes [`QualityOutcome`] before the
//!   stage runs, so an outcome always describes the last run.
//! - Checked after the stage ([`contract`]): the connect contract still holds.

pub mod flips;
pub mod octree;
pub mod quadtree;

use bevy_ecs::prelude::*;
use glam::DVec3;
use rayon::prelude::*;
use smallvec::SmallVec;

use crate::mesh::Mesh;
use crate::resources::{AngleRange, QualityOutcome};

/// How a vertex may move.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mobility {
    /// On the root box or otherwise pinned.
    Fixed,
    /// On the input boundary: moves are projected back onto it.
    OnBoundary,
    /// Anywhere, as long as no element inverts.
    Free,
}

/// Vertex-to-element adjacency in compressed rows.
pub(crate) fn stars<const N: usize>(mesh: &Mesh<N>) -> (Vec<u32>, Vec<u32>) {
    let mut offsets = vec![0u32; mesh.vertices.len() + 1];
    for e in &mesh.elements {
        for &v in e {
            offsets[v as usize + 1] += 1;
        }
    }
    for i in 0..mesh.vertices.len() {
        offsets[i + 1] += offsets[i];
    }
    let mut fill = offsets.clone();
    let mut items = vec![0u32; offsets[mesh.vertices.len()] as usize];
    for (i, e) in mesh.elements.iter().enumerate() {
        for &v in e {
            items[fill[v as usize] as usize] = i as u32;
            fill[v as usize] += 1;
        }
    }
    (offsets, items)
}

/// Unit directions of the pattern search: 8 in the plane, 26 in space.
fn directions(dim: usize) -> SmallVec<[DVec3; 26]> {
    let mut directions = SmallVec::new();
    if dim == 2 {
        for i in 0..8 {
            let t = i as f64 * std::f64::consts::FRAC_PI_4;
            directions.push(DVec3::new(t.cos(), t.sin(), 0.0));
        }
    } else {
        for x in -1..=1 {
            for y in -1..=1 {
                for z in -1..=1 {
                    if (x, y, z) != (0, 0, 0) {
                        directions.push(DVec3::new(x as f64, y as f64, z as f64).normalize());
                    }
                }
            }
        }
    }
    directions
}

/// Pattern-search steps, as fractions of the shortest edge at the vertex.
const STEPS: [f64; 4] = [0.3, 0.15, 0.075, 0.0375];

/// The elements whose score is below `target`, in ascending order.
pub fn scored_below<const N: usize>(
    mesh: &Mesh<N>,
    score: &(impl Fn([DVec3; N]) -> f64 + Sync),
    target: f64,
) -> Vec<u32> {
    (0..mesh.elements.len() as u32)
        .into_par_iter()
        .filter(|&e| score(mesh.elements[e as usize].map(|w| mesh.vertices[w as usize])) < target)
        .collect()
}

/// Raises the worst element score around vertices whose star has a score below `target`,
/// by trying candidate positions (pattern search, projected for boundary vertices) and keeping
/// the best that improves the star's worst score. `score` is positive when an element is
/// within the angle range, and very negative when it is inverted. `bad` holds the elements
/// below the target, ascending ([`scored_below`]; callers often know them already, and a full
/// rescan per round was a third of the 3D stage). Only they and the stars of moved vertices
/// are rescored. Returns how many vertices moved and the elements still below the target,
/// ascending: the list stays complete, so the next step needs no rescan either.
///
/// Each sweep splits the vertices to move into independent sets (no two share an element) and
/// searches the vertices of one set in parallel: every search then reads positions no other
/// search of the set changes, so the result does not depend on the thread count.
pub fn improve<const N: usize>(
    mesh: &mut Mesh<N>,
    mobility: &[Mobility],
    project: impl Fn(DVec3) -> DVec3 + Sync,
    score: impl Fn([DVec3; N]) -> f64 + Sync,
    target: f64,
    sweeps: usize,
    mut bad: Vec<u32>,
) -> (usize, Vec<u32>) {
    let (offsets, items) = stars(mesh);
    let star = |v: u32| &items[offsets[v as usize] as usize..offsets[v as usize + 1] as usize];
    let directions = directions(Mesh::<N>::DIM);
    let mut moved = vec![false; mesh.vertices.len()];
    // Round stamp of the last independent set that blocked each vertex.
    let mut blocked = vec![u32::MAX; mesh.vertices.len()];
    let mut round = 0u32;
    for _ in 0..sweeps {
        let mut todo: Vec<u32> = bad
            .iter()
            .flat_map(|&e| mesh.elements[e as usize])
            .filter(|&v| mobility[v as usize] != Mobility::Fixed)
            .collect();
        todo.sort_unstable();
        todo.dedup();
        if todo.is_empty() {
            break;
        }
        let mut touched: Vec<u32> = std::mem::take(&mut bad);
        while !todo.is_empty() {
            let mut set = Vec::new();
            let mut rest = Vec::new();
            for v in todo {
                if blocked[v as usize] == round {
                    rest.push(v);
                    continue;
                }
                set.push(v);
                for &e in star(v) {
                    for w in mesh.elements[e as usize] {
                        blocked[w as usize] = round;
                    }
                }
            }
            round += 1;
            let view: &Mesh<N> = mesh;
            let moves: Vec<(u32, DVec3)> = set
                .par_iter()
                .filter_map(|&v| {
                    best_position(
                        view,
                        v,
                        star(v),
                        &directions,
                        mobility,
                        &project,
                        &score,
                        target,
                    )
                    .map(|at| (v, at))
                })
                .collect();
            for (v, at) in moves {
                mesh.vertices[v as usize] = at;
                moved[v as usize] = true;
                touched.extend_from_slice(star(v));
            }
            todo = rest;
        }
        touched.sort_unstable();
        touched.dedup();
        bad = touched
            .into_par_iter()
            .filter(|&e| {
                score(mesh.elements[e as usize].map(|w| mesh.vertices[w as usize])) < target
            })
            .collect();
        if bad.is_empty() {
            break;
        }
    }
    (moved.iter().filter(|&&m| m).count(), bad)
}

/// The pattern search of [`improve`] for one vertex: the candidate position with the best
/// worst score of the star, if it beats the current one (and the current one is below target).
#[allow(clippy::too_many_arguments)]
fn best_position<const N: usize>(
    mesh: &Mesh<N>,
    v: u32,
    star: &[u32],
    directions: &[DVec3],
    mobility: &[Mobility],
    project: &(impl Fn(DVec3) -> DVec3 + Sync),
    score: &(impl Fn([DVec3; N]) -> f64 + Sync),
    target: f64,
) -> Option<DVec3> {
    let here = mesh.vertices[v as usize];
    let points = |e: u32, at: DVec3| {
        mesh.elements[e as usize].map(|w| {
            if w == v {
                at
            } else {
                mesh.vertices[w as usize]
            }
        })
    };
    // The worst score of the star with v at `at`, giving up once it cannot beat `floor`.
    let star_score = |at: DVec3, floor: f64| {
        let mut worst = f64::INFINITY;
        for &e in star {
            worst = worst.min(score(points(e, at)));
            if worst <= floor {
                break;
            }
        }
        worst
    };
    let current = star_score(here, f64::NEG_INFINITY);
    if current >= target {
        return None;
    }
    let shortest = star
        .iter()
        .flat_map(|&e| mesh.elements[e as usize])
        .filter(|&w| w != v)
        .map(|w| (mesh.vertices[w as usize] - here).length())
        .fold(f64::INFINITY, f64::min);
    let mut best = (current, here);
    for step in STEPS {
        for d in directions {
            let mut at = here + *d * (step * shortest);
            if mobility[v as usize] == Mobility::OnBoundary {
                at = project(at);
            }
            let s = star_score(at, best.0 + 1e-9);
            if s > best.0 + 1e-9 {
                best = (s, at);
            }
        }
        // The largest step that helps wins: smaller ones are only tried when it does not.
        if best.1 != here {
            break;
        }
    }
    (best.1 != here).then_some(best.1)
}

/// How each mesh vertex may move, from the grid points' signs and the minimizers' kinds.
pub fn vertex_mobility(world: &mut World, count: usize) -> Vec<Mobility> {
    use crate::components::{GridPoint, Minimizer, Sign, VertexId};
    let dim = world.resource::<crate::resources::Domain>().dim;
    let mut mobility = vec![Mobility::Free; count];
    let mut grid = world.query::<(&VertexId, &GridPoint, &Sign)>();
    for (id, point, sign) in grid.iter(world) {
        mobility[id.0 as usize] = if point.key.on_root_boundary(dim) {
            Mobility::Fixed
        } else if sign.is_zero() {
            Mobility::OnBoundary
        } else {
            Mobility::Free
        };
    }
    let mut minimizers = world.query::<(&VertexId, &Minimizer)>();
    for (id, m) in minimizers.iter(world) {
        if m.on_boundary {
            mobility[id.0 as usize] = Mobility::OnBoundary;
        }
    }
    mobility
}

/// Vertices where elements of both regions meet (the interface between the regions).
pub fn interface_vertices<const N: usize>(mesh: &Mesh<N>) -> Vec<bool> {
    let mut touches = vec![0u8; mesh.vertices.len()];
    for (e, &r) in mesh.elements.iter().zip(&mesh.regions) {
        for &v in e {
            touches[v as usize] |= r as u8;
        }
    }
    touches.iter().map(|&t| t == 3).collect()
}

/// `ranges` (`[interior, exterior]`) with the regions that are not kept emptied: the report
/// describes the output.
pub fn kept_ranges(mut ranges: [AngleRange; 2], keep: [bool; 2]) -> [AngleRange; 2] {
    for (range, kept) in ranges.iter_mut().zip(keep) {
        if !kept {
            *range = AngleRange::EMPTY;
        }
    }
    ranges
}

/// How many element rings around the interface the shared band of [`improve_by_parts`] has
/// movable vertices in. Fewer constrain the interface's neighbourhood more (its vertices are
/// fixed once the regions are improved alone): with 1 ring the thin plates and the rotated
/// box of `tests/mesh3d.rs` lost up to 2.9° of their smallest dihedral angle; with 2 or 3
/// only the thin plate at level 6 loses 0.41° (its largest angle drops 17°).
pub const BAND_RINGS: usize = 3;

/// Runs `improve` (a whole quality pass over a mesh, given how its vertices may move; returns
/// vertices moved and flips) in parts whose outcome does not depend on which regions are
/// kept, so that `--region interior` gives the interior of `--region both` exactly:
///
/// 1. the band around the interface: every element with a vertex within [`BAND_RINGS`] element
///    rings of an interface vertex, both regions; only those vertices (whose whole star lies
///    in the band) may move, so nothing outside the band changes;
/// 2. each kept region alone, with the interface (after 1) fixed: a region's free vertices and
///    its flips see only its own elements, so the other region cannot change them.
///
/// The elements of a region that is not kept are dropped, except in the band, before any
/// work; the mesh comes back with the kept regions only.
pub fn improve_by_parts<const N: usize>(
    mesh: &mut Mesh<N>,
    mobility: &[Mobility],
    keep: [bool; 2],
    mut improve: impl FnMut(&mut Mesh<N>, &[Mobility]) -> (usize, usize),
) -> (usize, usize) {
    use crate::mesh::Region;
    let side = |r: Region| usize::from(r == Region::Exterior);
    let interface = interface_vertices(mesh);
    // Vertices within BAND_RINGS element rings of the interface.
    let mut near = interface;
    grow_by_rings(&mesh.elements, &mut near, BAND_RINGS);
    let in_band = |e: &[u32; N]| e.iter().any(|&v| near[v as usize]);
    if keep != [true; 2] {
        retain_elements(mesh, |e, r| keep[side(r)] || in_band(e));
    }
    let band_mobility: Vec<Mobility> = mobility
        .iter()
        .zip(&near)
        .map(|(&m, &n)| if n { m } else { Mobility::Fixed })
        .collect();
    let select: Vec<bool> = mesh.elements.iter().map(in_band).collect();
    let (mut moved, mut flipped) = improve_part(mesh, &select, &band_mobility, &mut improve);
    let interface = interface_vertices(mesh);
    let region_mobility: Vec<Mobility> = mobility
        .iter()
        .zip(&interface)
        .map(|(&m, &i)| if i { Mobility::Fixed } else { m })
        .collect();
    for (k, region) in [Region::Interior, Region::Exterior].into_iter().enumerate() {
        if keep[k] {
            let select: Vec<bool> = mesh.regions.iter().map(|&r| r == region).collect();
            let (m, f) = improve_part(mesh, &select, &region_mobility, &mut improve);
            moved += m;
            flipped += f;
        }
    }
    if keep != [true; 2] {
        retain_elements(mesh, |_, r| keep[side(r)]);
    }
    (moved, flipped)
}

/// Keeps the elements (with their regions) for which `keep` holds, in order.
fn retain_elements<const N: usize>(
    mesh: &mut Mesh<N>,
    keep: impl Fn(&[u32; N], crate::mesh::Region) -> bool,
) {
    let mut write = 0;
    for read in 0..mesh.elements.len() {
        if keep(&mesh.elements[read], mesh.regions[read]) {
            mesh.elements[write] = mesh.elements[read];
            mesh.regions[write] = mesh.regions[read];
            write += 1;
        }
    }
    mesh.elements.truncate(write);
    mesh.regions.truncate(write);
}

/// Runs `improve` on the elements `select` picks (all vertices stay, so numbers and positions
/// are shared) and puts its result back after the others.
fn improve_part<const N: usize>(
    mesh: &mut Mesh<N>,
    select: &[bool],
    mobility: &[Mobility],
    improve: &mut impl FnMut(&mut Mesh<N>, &[Mobility]) -> (usize, usize),
) -> (usize, usize) {
    // The part is copied out and the rest compacted in place, so that the mesh is held once
    // (not whole, part and rest) while `improve` builds its tables.
    let selected = select.iter().filter(|&&s| s).count();
    let mut part = Mesh::<N> {
        vertices: std::mem::take(&mut mesh.vertices),
        elements: Vec::with_capacity(selected),
        regions: Vec::with_capacity(selected),
        ..Mesh::default()
    };
    for ((e, r), _) in mesh
        .elements
        .iter()
        .zip(&mesh.regions)
        .zip(select)
        .filter(|(_, s)| **s)
    {
        part.elements.push(*e);
        part.regions.push(*r);
    }
    let mut keep = select.iter();
    mesh.elements
        .retain(|_| !keep.next().expect("one flag per element"));
    let mut keep = select.iter();
    mesh.regions
        .retain(|_| !keep.next().expect("one flag per element"));
    mesh.elements.shrink_to_fit();
    mesh.regions.shrink_to_fit();
    let counts = if part.elements.is_empty() {
        (0, 0)
    } else {
        improve(&mut part, mobility)
    };
    mesh.vertices = part.vertices;
    if part.elements.len() == selected {
        // As many elements as before (2D flips, moves): back in their places, so a pass that
        // changes nothing leaves the mesh as it was. Filled from the back, where the slot
        // written is never before the rest element still to move.
        let rest = mesh.elements.len();
        let total = rest + selected;
        mesh.elements.resize(total, [0; N]);
        mesh.regions.resize(total, crate::mesh::Region::Interior);
        let (mut r, mut p) = (rest, selected);
        for i in (0..total).rev() {
            if select[i] {
                p -= 1;
                mesh.elements[i] = part.elements[p];
                mesh.regions[i] = part.regions[p];
            } else {
                r -= 1;
                mesh.elements[i] = mesh.elements[r];
                mesh.regions[i] = mesh.regions[r];
            }
        }
    } else {
        mesh.elements.append(&mut part.elements);
        mesh.regions.append(&mut part.regions);
    }
    counts
}

/// The contract after quality: the connect stage's, on the improved mesh.
pub fn contract(world: &mut World) -> Result<(), String> {
    super::connect::contract(world)
}

/// Marks the vertices of every element that has a marked vertex, `rings` times: the marked
/// set grows by one ring of elements per round.
pub(crate) fn grow_by_rings<const N: usize>(
    elements: &[[u32; N]],
    marked: &mut [bool],
    rings: usize,
) {
    for _ in 0..rings {
        let mut wider = marked.to_vec();
        for e in elements {
            if e.iter().any(|&v| marked[v as usize]) {
                for &v in e {
                    wider[v as usize] = true;
                }
            }
        }
        marked.copy_from_slice(&wider);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{Region, TriMesh};

    /// Six triangles (as index triples; improve_part never looks at positions), alternately
    /// interior and exterior.
    fn strip() -> TriMesh {
        TriMesh {
            vertices: vec![DVec3::ZERO; 8],
            elements: (0..6).map(|k| [k, k + 1, k + 2]).collect(),
            regions: (0..6)
                .map(|k| {
                    if k % 2 == 0 {
                        Region::Interior
                    } else {
                        Region::Exterior
                    }
                })
                .collect(),
            ..Default::default()
        }
    }

    #[test]
    fn a_part_of_as_many_elements_goes_back_in_place() {
        let mut mesh = strip();
        let select: Vec<bool> = mesh
            .regions
            .iter()
            .map(|&r| r == Region::Exterior)
            .collect();
        let seen = improve_part(
            &mut mesh,
            &select,
            &[],
            &mut |part: &mut TriMesh, _: &[Mobility]| {
                assert_eq!(part.elements, [[1, 2, 3], [3, 4, 5], [5, 6, 7]]);
                for e in &mut part.elements {
                    e.swap(0, 1);
                }
                (part.elements.len(), 0)
            },
        );
        assert_eq!(seen, (3, 0));
        let expected: Vec<[u32; 3]> = (0..6)
            .map(|k| {
                if k % 2 == 1 {
                    [k + 1, k, k + 2]
                } else {
                    [k, k + 1, k + 2]
                }
            })
            .collect();
        assert_eq!(mesh.elements, expected);
        assert_eq!(mesh.regions, strip().regions);
        assert_eq!(mesh.vertices.len(), 8);
    }

    #[test]
    fn a_part_that_changed_its_count_follows_the_rest() {
        let mut mesh = strip();
        let select: Vec<bool> = mesh
            .regions
            .iter()
            .map(|&r| r == Region::Interior)
            .collect();
        improve_part(
            &mut mesh,
            &select,
            &[],
            &mut |part: &mut TriMesh, _: &[Mobility]| {
                part.elements.pop();
                part.regions.pop();
                (0, 1)
            },
        );
        assert_eq!(
            mesh.elements,
            [[1, 2, 3], [3, 4, 5], [5, 6, 7], [0, 1, 2], [2, 3, 4]]
        );
        let tags: Vec<u32> = mesh.regions.iter().map(|r| r.tag()).collect();
        assert_eq!(tags, [2, 2, 2, 1, 1]);
    }
}
