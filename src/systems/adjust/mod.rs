//! Adjust stage: create the grid points (corners of leaf cells, deduplicated by key) and move
//! those near the boundary (paper §3.2 / §4.2). Both dimensions share this stage.
//!
//! With g = grid(i), the shortest cell edge at the point, and d its distance to the boundary:
//! d <= g/4 snaps the point onto the boundary (sign 0); g/4 < d < g/2 pushes it away along the
//! normal to d = g/2. Every point off the boundary then keeps at least g/2 from it. Points on
//! the root box never move (the box margin keeps them far from the boundary anyway).
//!
//! # Contract
//!
//! - Reads: [`Domain`], [`InputBoundary`], the leaves with their [`BoundaryPiece`].
//! - Writes: one grid-point entity per distinct leaf corner (hanging nodes included), with
//!   [`GridPoint`], [`Position`] (adjusted), [`GridSize`], [`Sign`] and [`VertexId`]; the
//!   [`GridIndex`] (points by key); [`VertexCount`] = the number of grid points. A rerun
//!   despawns the previous grid first.
//! - Numbering: grid points are mesh vertices 0..g, before any minimizer; the later stages
//!   number their vertices after them.
//! - Hidden cache: a [`GridTable`], the same points as flat arrays indexed by vertex number,
//!   which the later 2D stages read in their inner loops instead of looking entities up. A
//!   replacement need not write it: [`GridTable::refresh`] rebuilds it from the entities when
//!   the [`GridIndex`] changed without it.
//! - Checked after the stage ([`contract`]): every leaf corner has a grid point in the
//!   [`GridIndex`], the index lists grid points only, and the numbering rule holds.

use bevy_ecs::change_detection::Tick;
use bevy_ecs::prelude::*;
use rayon::prelude::*;
use rustc_hash::FxHashMap;

use crate::components::{
    BoundaryPiece, Cell, GridKey, GridPoint, GridSize, Position, Sign, VertexId,
};
use crate::resources::{Domain, GridIndex, InputBoundary, VertexCount};

use super::GridSample;
use crate::systems::contract::{leaves, numbering, resource, some};

/// Every grid point as plain data in a flat array, with a key -> slot map. The adjust stage
/// puts point v in slot v; [`GridTable::refresh`] rebuilds the table from the entities when the
/// grid changed without it (another adjust system was swapped in).
#[derive(Resource, Default, Debug)]
pub struct GridTable {
    /// Slot of each grid point key.
    pub index: FxHashMap<GridKey, u32>,
    /// The grid points.
    pub samples: Vec<GridSample>,
    /// Bumped at every (re)build, so that caches built over one grid can tell.
    pub generation: u64,
    /// Change tick of the [`GridIndex`] this table matches.
    source: Option<Tick>,
}

impl GridTable {
    /// The grid point with this key.
    #[inline]
    pub fn get(&self, key: GridKey) -> Option<&GridSample> {
        self.index.get(&key).map(|&v| &self.samples[v as usize])
    }

    /// Slot (index into `samples`) of the grid point with this key.
    #[inline]
    pub fn slot(&self, key: GridKey) -> Option<u32> {
        self.index.get(&key).copied()
    }

    /// True when a grid point with this key exists.
    #[inline]
    pub fn contains(&self, key: GridKey) -> bool {
        self.index.contains_key(&key)
    }

    /// True when this table was built over the world's current [`GridIndex`].
    pub fn matches(&self, world: &World) -> bool {
        let source = world
            .get_resource_change_ticks::<GridIndex>()
            .map(|t| t.changed);
        self.source == source && source.is_some()
    }

    /// Frees the points once no later stage reads them (after connect), keeping the generation
    /// so that caches built over the old grid still see a new one; [`GridTable::refresh`]
    /// rebuilds it if it is needed again.
    pub fn release(&mut self) {
        *self = GridTable {
            generation: self.generation,
            ..GridTable::default()
        };
    }

    /// Makes sure the world's table matches its [`GridIndex`], rebuilding it from the grid-point
    /// entities if not (or if it is missing).
    pub fn refresh(world: &mut World) {
        let fresh = world
            .get_resource::<GridTable>()
            .is_some_and(|t| t.matches(world));
        if fresh {
            return;
        }
        let source = world
            .get_resource_change_ticks::<GridIndex>()
            .map(|t| t.changed);
        let generation = world
            .get_resource::<GridTable>()
            .map_or(0, |t| t.generation)
            + 1;
        let mut query = world.query::<(&GridPoint, &Position, &Sign, &VertexId)>();
        let mut samples: Vec<GridSample> = query
            .iter(world)
            .map(|(g, p, s, v)| GridSample {
                key: g.key,
                position: p.0,
                sign: *s,
                vertex: v.0,
            })
            .collect();
        samples.sort_unstable_by_key(|s| s.vertex);
        let index = samples
            .iter()
            .enumerate()
            .map(|(i, s)| (s.key, i as u32))
            .collect();
        world.insert_resource(GridTable {
            index,
            samples,
            generation,
            source,
        });
    }
}

/// One grid point to create: its key, grid size g, and the range of its candidate boundary
/// primitives in the shared list.
struct NewPoint {
    key: GridKey,
    grid: f64,
    primitives: std::ops::Range<usize>,
}

/// The grid points of the current leaves with their grid size g, and for those on a boundary
/// cell, the primitives of the boundary cells around them (as ranges into the returned list).
fn collect_grid_points(world: &mut World) -> (Vec<NewPoint>, Vec<u32>) {
    let domain = *world.resource::<Domain>();
    let mut query = world.query::<(&Cell, &BoundaryPiece)>();
    let cells: Vec<(&Cell, &BoundaryPiece)> = query.iter(world).collect();
    let per_cell = 1usize << domain.dim;
    // Corners of every cell, with the cell's size.
    let mut corners: Vec<(GridKey, f64)> = vec![(GridKey(0), 0.0); cells.len() * per_cell];
    corners
        .par_chunks_mut(per_cell)
        .zip(&cells)
        .for_each(|(out, (cell, _))| {
            let size = domain.cell_size(cell.key);
            for (slot, k) in out.iter_mut().zip(cell.key.corners(domain.dim)) {
                *slot = (k, size);
            }
        });
    corners.par_sort_unstable_by_key(|c| c.0);
    let mut points: Vec<NewPoint> = corners
        .chunk_by(|a, b| a.0 == b.0)
        .map(|group| NewPoint {
            key: group[0].0,
            grid: group.iter().map(|c| c.1).fold(f64::INFINITY, f64::min),
            primitives: 0..0,
        })
        .collect();
    drop(corners);
    // (grid point, boundary cell) for the points on a boundary cell's boundary: its corners and
    // the other points of its half grid there (side midpoints in 2D; edge midpoints and face
    // centres in 3D): a finer neighbour's corner there (a hanging node) must see the surface
    // through the coarse cell, or it stays unmoved next to it (measured in 2D: 0.04 cells
    // from a line, a 4.6° triangle). Pairs of cells, not of primitives: a coarse cell holds
    // many primitives, and (point, primitive) pairs were the peak of the whole run.
    let slot = |k: GridKey| points.binary_search_by_key(&k, |p| p.key).ok();
    let mut touching: Vec<(u32, u32)> = cells
        .par_iter()
        .enumerate()
        .filter(|(_, (_, piece))| !piece.primitives.is_empty())
        .flat_map_iter(|(c, (cell, _))| {
            half_grid_points(cell.key, domain.dim)
                .filter_map(move |k| slot(k).map(|p| (p as u32, c as u32)))
        })
        .collect();
    touching.par_sort_unstable();
    let mut primitives: Vec<u32> = Vec::new();
    let mut scratch: Vec<u32> = Vec::new();
    for group in touching.chunk_by(|a, b| a.0 == b.0) {
        scratch.clear();
        for &(_, c) in group {
            scratch.extend_from_slice(&cells[c as usize].1.primitives);
        }
        scratch.sort_unstable();
        scratch.dedup();
        let start = primitives.len();
        primitives.extend_from_slice(&scratch);
        points[group[0].0 as usize].primitives = start..primitives.len();
    }
    (points, primitives)
}

/// The corners of a cell and the points of its half grid on its boundary that are neither a
/// corner nor its centre.
fn half_grid_points(key: crate::components::CellKey, dim: usize) -> impl Iterator<Item = GridKey> {
    let h = key.size() / 2;
    let origin = key.origin;
    let halves = (h > 0)
        .then(|| 0..3u32.pow(dim as u32))
        .into_iter()
        .flatten()
        .filter_map(move |i| {
            let steps = [i % 3, i / 3 % 3, i / 9];
            let middle = steps.iter().take(dim).filter(|&&s| s == 1).count();
            (middle > 0 && middle < dim)
                .then(|| GridKey::new([0, 1, 2].map(|a| origin[a] + h * steps[a])))
        });
    key.corners(dim).chain(halves)
}

/// Where a grid point goes and which side it is on. Where touching loops meet closer than
/// g/2, the point snaps onto that junction (instead of being pushed off it, which left the
/// junction inside a cell side, where no minimizer can take it).
pub fn adjusted(
    boundary: &dyn crate::geometry::Boundary,
    original: glam::DVec3,
    grid: f64,
    on_root_box: bool,
    candidates: &[u32],
) -> (glam::DVec3, Sign) {
    if !on_root_box && let Some(j) = boundary.junction_within(original, grid * 0.5, candidates) {
        return (j, Sign::OnBoundary);
    }
    adjusted_to_boundary(boundary, original, grid, on_root_box, candidates, true)
}

/// How close to a sharp corner of the input (in grid sizes) a snapped point goes onto the
/// corner itself. The corner is its cell's minimizer, so a snapped point beside it made an
/// edge of a fraction of a cell and slivers around it (Mali without the quality stage: a
/// point snapped 0.12 cells from a corner, 3.08°).
pub const CORNER_SNAP: f64 = 0.25;

/// [`adjusted`] by the distance rule alone; a snapped point within [`CORNER_SNAP`] of a sharp
/// corner goes onto it when `corners` is set.
fn adjusted_to_boundary(
    boundary: &dyn crate::geometry::Boundary,
    original: glam::DVec3,
    grid: f64,
    on_root_box: bool,
    candidates: &[u32],
    corners: bool,
) -> (glam::DVec3, Sign) {
    if !on_root_box && let Some(hit) = boundary.closest_among(original, candidates) {
        if hit.distance <= grid * 0.25 {
            let corner = corners
                .then(|| boundary.corner_within(hit.point, grid * CORNER_SNAP, candidates))
                .flatten();
            return (corner.unwrap_or(hit.point), Sign::OnBoundary);
        }
        let side = Sign::of_label(boundary.label(original));
        if hit.distance < grid * 0.5 {
            let away = (original - hit.point) / hit.distance;
            return (hit.point + away * (grid * 0.5), side);
        }
        return (original, side);
    }
    (original, Sign::of_label(boundary.label(original)))
}

/// Where several grid points snapped onto one junction or sharp corner, the one that was
/// nearest keeps it and the others follow the distance rule (two vertices in one place would
/// make flat triangles).
fn one_point_per_junction(
    samples: &mut [GridSample],
    points: &[NewPoint],
    primitives: &[u32],
    boundary: &dyn crate::geometry::Boundary,
    domain: Domain,
) {
    let mut at_junction: Vec<([u64; 3], f64, usize)> = samples
        .iter()
        .enumerate()
        .filter(|(i, s)| {
            // Exactly on a junction: nearer than any positive distance.
            let near = &primitives[points[*i].primitives.clone()];
            s.sign.is_zero()
                && (boundary
                    .junction_within(s.position, f64::MIN_POSITIVE, near)
                    .is_some()
                    || boundary
                        .corner_within(s.position, f64::MIN_POSITIVE, near)
                        .is_some())
        })
        .map(|(i, s)| {
            let original = domain.position(points[i].key);
            (
                s.position.to_array().map(f64::to_bits),
                original.distance(s.position),
                i,
            )
        })
        .collect();
    at_junction.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
    for group in at_junction.chunk_by(|a, b| a.0 == b.0) {
        for &(_, _, i) in &group[1..] {
            let point = &points[i];
            let (position, sign) = adjusted_to_boundary(
                boundary,
                domain.position(point.key),
                point.grid,
                point.key.on_root_boundary(domain.dim),
                &primitives[point.primitives.clone()],
                false,
            );
            samples[i].position = position;
            samples[i].sign = sign;
        }
    }
}

/// Spawns every grid point, already adjusted, and indexes it by key.
pub fn adjust_grid_points(world: &mut World) -> Result {
    let domain = *world.resource::<Domain>();
    let boundary = world.resource::<InputBoundary>().0.clone();
    // A rerun (after refinement) starts the grid afresh.
    world.despawn_all::<With<GridPoint>>();
    let (points, primitives) = collect_grid_points(world);
    let mut samples: Vec<GridSample> = points
        .par_iter()
        .enumerate()
        .map(|(i, point)| {
            let original = domain.position(point.key);
            let (position, sign) = adjusted(
                boundary.as_ref(),
                original,
                point.grid,
                point.key.on_root_boundary(domain.dim),
                &primitives[point.primitives.clone()],
            );
            GridSample {
                key: point.key,
                position,
                sign,
                vertex: i as u32,
            }
        })
        .collect();
    if domain.dim == 2 {
        one_point_per_junction(
            &mut samples,
            &points,
            &primitives,
            boundary.as_ref(),
            domain,
        );
    }
    let count = samples.len() as u32;
    let entities: Vec<Entity> = world
        .spawn_batch(samples.iter().zip(&points).map(|(s, p)| {
            (
                GridPoint { key: s.key },
                Position(s.position),
                GridSize(p.grid),
                s.sign,
                VertexId(s.vertex),
            )
        }))
        .collect();
    let mut index = GridIndex::default();
    index.0.reserve(points.len());
    let mut table = FxHashMap::default();
    table.reserve(points.len());
    for (s, entity) in samples.iter().zip(entities) {
        index.0.insert(s.key, entity);
        table.insert(s.key, s.vertex);
    }
    world.insert_resource(index);
    world.insert_resource(VertexCount(count));
    let generation = world
        .get_resource::<GridTable>()
        .map_or(0, |t| t.generation)
        + 1;
    let source = world
        .get_resource_change_ticks::<GridIndex>()
        .map(|t| t.changed);
    world.insert_resource(GridTable {
        index: table,
        samples,
        generation,
        source,
    });
    Ok(())
}

/// The contract after adjust: a grid point at every leaf corner, numbered first.
pub fn contract(world: &mut World) -> Result<(), String> {
    let dim = resource::<Domain>(world)?.dim;
    let leaves = leaves(world);
    let index = resource::<GridIndex>(world)?;
    let missing: Vec<GridKey> = leaves
        .iter()
        .flat_map(|(_, key)| key.corners(dim))
        .filter(|corner| !index.0.contains_key(corner))
        .collect();
    if !missing.is_empty() {
        return Err(some(
            missing.len(),
            "leaf corners have no grid point in `GridIndex`",
            missing.first(),
        ));
    }
    let strays = index
        .0
        .values()
        .filter(|&&e| world.get::<GridPoint>(e).is_none())
        .count();
    if strays > 0 {
        return Err(format!(
            "`GridIndex` lists {strays} entities that are not grid points"
        ));
    }
    numbering(world, false)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::components::CellKey;

    /// Corners, edge midpoints and face centres (3D), side midpoints (2D): distinct points on
    /// the cell's boundary, never its centre.
    #[test]
    fn half_grid_points_lie_on_the_boundary() {
        let cell = CellKey::ROOT.children(3).nth(3).unwrap();
        for (dim, count) in [(2, 8), (3, 26)] {
            let mut points: Vec<GridKey> = half_grid_points(cell, dim).collect();
            assert_eq!(points.len(), count);
            points.sort_unstable();
            points.dedup();
            assert_eq!(points.len(), count);
            let (o, s) = (cell.origin, cell.size());
            for p in points {
                let c = p.coords();
                assert!(cell.contains_point(c, dim));
                assert!(
                    (0..dim).any(|a| c[a] == o[a] || c[a] == o[a] + s),
                    "{c:?} is inside the cell"
                );
            }
        }
    }
}
