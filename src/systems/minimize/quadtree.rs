//! Minimize stage (2D, paper §3.3): one minimizer per leaf cell.
//!
//! A cell whose grid points are all on one side (snapped points aside) keeps its centre.
//! A boundary cell (points on both sides, or all snapped) takes a sharp corner of the curve
//! inside it when there is one it can use ([`corner_minimizer`]), otherwise the projection of
//! its centre onto the curve; if that falls outside the cell's kernel, the projection of the
//! midpoint of the curve's crossings with the cell edges; failing that, the curve point inside
//! the kernel nearest the centre. Then the special case of Fig. 6: when a grid point at the end
//! of a sign-change edge sees the minimizer under less than 19.47° from the curve, the minimizer
//! slides along the curve so that both sides get the same angle (|AD|/|C'D| = |BE|/|C'E|).
//! Finally every boundary minimizer not on a corner slides along the curve to the point whose
//! triangles (with the neighbours' current choices) have the best angles.
//!
//! A cell the curve crosses twice (its sides change more than twice around its polygon) asks
//! for refinement. A cell that no curve point sees whole (a corner cut off by the curve next to pushed hanging
//! nodes) gets the curve point with the fewest inverted triangles; with extra minimizers on,
//! the next stage repairs it (or asks for its refinement), otherwise it is refined at once.
//!
//! The stage also leaves [`QuadCells`]: each leaf's polygon and neighbours as plain data, which
//! the extra-minimizer and connect stages reuse.

use bevy_ecs::prelude::*;
use glam::{DVec2, DVec3};
use rayon::prelude::*;
use smallvec::SmallVec;

use crate::components::{BoundaryPiece, Cell, CellKey, GridKey, Sign};
use crate::geometry::curve::Curve;
use crate::resources::{CellIndex, CurveInput, CutCorners, Domain, RefineRequests};
use crate::systems::refine::quadtree::APEX_REACH;

use crate::geometry::angles::orient2;
use crate::systems::adjust::GridTable;
use crate::systems::connect::quadtree::split_partner;
use crate::systems::extra_minimizer::quadtree::{one_side_keeps, one_side_scores};
use crate::systems::quadtree::{Side, across, cell_polygon};
use crate::systems::quality::quadtree::{SCORE_MARGIN, ScoreFloor, fast_score_2d};
use crate::systems::{GridSample, GridView};

use super::{CellClass, spawn_minimizers};

/// Classifies a cell by the signs of its polygon.
pub fn classify(samples: &[GridSample]) -> CellClass {
    class_of(samples.iter().map(|s| s.sign))
}

/// Uniform when every sign off the boundary is the same one, else a boundary cell.
fn class_of(mut signs: impl Iterator<Item = Sign>) -> CellClass {
    let mut first = None;
    for sign in signs.by_ref().filter(|s| !s.is_zero()) {
        match first {
            None => first = Some(sign),
            Some(f) if f != sign => return CellClass::Boundary,
            _ => {}
        }
    }
    first.map_or(CellClass::Boundary, CellClass::Uniform)
}

/// The cell's polygon with its grid points, counter-clockwise.
pub fn polygon_samples(grid: &GridView, key: CellKey) -> SmallVec<[GridSample; 8]> {
    cell_polygon(key, |k| grid.contains(k))
        .iter()
        .map(|v| grid.get(v.key).expect("polygon vertices are grid points"))
        .collect()
}

/// True when `m` sees every edge of the polygon from inside: the fan from `m` has only
/// positive triangles.
/// A minimizer on a polygon vertex (a snapped point, [`on_vertex`]) has no triangles over the
/// two edges at it.
pub fn in_kernel(samples: &[GridSample], m: DVec3) -> bool {
    let n = samples.len();
    (0..n).all(|k| {
        let (a, b) = (samples[k].position, samples[(k + 1) % n].position);
        a == m || b == m || orient2(a, b, m) > 0.0
    })
}

/// The polygon vertex at `m`, if the minimizer sits on one: a snapped point taken as the
/// minimizer. Connect then uses that grid point itself and drops the two triangles at it.
pub fn on_vertex(samples: &[GridSample], m: DVec3) -> Option<&GridSample> {
    samples.iter().find(|s| s.position == m)
}

/// True when `p` lies in the closed square of side `size` around `center`: a minimizer stays
/// in its cell (a point beyond it was measured to coincide with the neighbour's minimizer).
pub fn in_cell(center: DVec3, size: f64, p: DVec3) -> bool {
    (p - center).abs().max_element() <= size * (0.5 + 1e-9)
}

/// True when the polygon edge from `a` to `b` has its ends on opposite sides (neither snapped).
#[inline]
pub fn is_sign_change(a: &GridSample, b: &GridSample) -> bool {
    !a.sign.is_zero() && !b.sign.is_zero() && a.sign != b.sign
}

/// How many times the sides change going once around the polygon, snapped points skipped:
/// 2 for a cell the curve crosses once; more when it crosses twice, which one minimizer cannot
/// mesh (its boundary vertex would be pinched), or where touching loops meet in the cell.
pub fn side_changes(samples: &[GridSample]) -> usize {
    let mut signs = samples.iter().map(|s| s.sign).filter(|s| !s.is_zero());
    let Some(first) = signs.next() else { return 0 };
    let (mut changes, mut last) = (0, first);
    for s in signs {
        changes += usize::from(s != last);
        last = s;
    }
    changes + usize::from(last != first)
}

/// [`in_kernel`] for the edges that are coned to the minimizer: a sign-change edge has the
/// triangles (a, m', m) and (b, m, m') with the neighbour's minimizer m' instead, which the
/// caller checks once m' is known.
pub fn in_fan_kernel(samples: &[GridSample], m: DVec3) -> bool {
    let n = samples.len();
    (0..n).all(|k| {
        let (a, b) = (&samples[k], &samples[(k + 1) % n]);
        is_sign_change(a, b)
            || a.position == m
            || b.position == m
            || orient2(a.position, b.position, m) > 0.0
    })
}

const NONE: u32 = u32::MAX;

/// A leaf cell as the 2D stages after adjust see it.
#[derive(Clone, Debug)]
pub struct QuadCell {
    pub entity: Entity,
    pub key: CellKey,
    pub class: CellClass,
    /// Number of polygon vertices (4 to 8).
    pub len: u8,
    /// [`GridTable`] slots of the polygon's vertices, counter-clockwise from the lowest corner.
    pub polygon: [u32; 8],
    /// Side of the cell each polygon edge (from vertex k to k + 1) lies on.
    pub sides: [Side; 8],
    /// For a sign-change edge, an edge with one end snapped or an inner edge beside a
    /// boundary cell, the index in [`QuadCells::cells`] of the cell across it; `u32::MAX`
    /// otherwise.
    pub across: [u32; 8],
    /// The boundary primitives of the cell.
    pub primitives: SmallVec<[u32; 6]>,
}

impl QuadCell {
    /// The polygon's grid points.
    #[inline]
    pub fn samples(&self, grid: &GridTable) -> SmallVec<[GridSample; 8]> {
        self.polygon[..self.len as usize]
            .iter()
            .map(|&s| grid.samples[s as usize])
            .collect()
    }

    /// The cell across polygon edge k, if that edge changes sign, has one end snapped or is
    /// an inner edge beside a boundary cell.
    #[inline]
    pub fn across(&self, k: usize) -> Option<usize> {
        (self.across[k] != NONE).then_some(self.across[k] as usize)
    }
}

/// Every leaf cell's polygon and sign-change neighbours, for the grid of one adjust run.
/// [`QuadCells::refresh`] (re)builds it when the grid changed.
#[derive(Resource, Default, Debug)]
pub struct QuadCells {
    pub cells: Vec<QuadCell>,
    /// [`GridTable::generation`] this was built for.
    generation: u64,
}

impl QuadCells {
    /// Makes sure the world holds the cells of its current grid.
    pub fn refresh(world: &mut World) {
        GridTable::refresh(world);
        let generation = world.resource::<GridTable>().generation;
        if world
            .get_resource::<QuadCells>()
            .is_some_and(|q| q.generation == generation && !q.cells.is_empty())
        {
            return;
        }
        let cells = {
            let world: &World = world;
            let grid = world.resource::<GridTable>();
            let index = world.resource::<CellIndex>();
            let mut query = world
                .try_query::<(Entity, &Cell, &BoundaryPiece)>()
                .unwrap();
            let leaves: Vec<(Entity, &Cell, &BoundaryPiece)> = query.iter(world).collect();
            let mut slot_of: Vec<u32> = Vec::new();
            for (i, (e, _, _)) in leaves.iter().enumerate() {
                let at = e.index_u32() as usize;
                if slot_of.len() <= at {
                    slot_of.resize(at + 1, NONE);
                }
                slot_of[at] = i as u32;
            }
            // Where touching loops meet inside a cell, its minimizer goes there, whatever the
            // signs of its corners (snapped points can hide the materials around the junction).
            let curve = world.resource::<CurveInput>().0.clone();
            let domain = *world.resource::<Domain>();
            let junction_in = |key: CellKey, piece: &BoundaryPiece| {
                curve.touching().is_some() && {
                    let (lo, hi) = domain.cell_box(key);
                    piece
                        .primitives
                        .iter()
                        .flat_map(|&s| curve.segments[s as usize])
                        .filter(|&i| curve.is_junction(i))
                        .any(|i| {
                            let p = curve.points[i as usize].extend(0.0);
                            p.cmpge(lo).all() && p.cmple(hi).all()
                        })
                }
            };
            leaves
                .par_iter()
                .map(|&(entity, cell, piece)| {
                    let mut built = build_cell(grid, index, &slot_of, entity, cell.key, piece);
                    if built.class != CellClass::Boundary && junction_in(cell.key, piece) {
                        built.class = CellClass::Boundary;
                        built.primitives = piece.primitives.clone();
                    }
                    built
                })
                .collect()
        };
        let mut cells: Vec<QuadCell> = cells;
        mirror_inner_edges(&mut cells, world.resource::<GridTable>());
        world.insert_resource(QuadCells { cells, generation });
    }
}

/// True when the polygon edge from `a` to `b` has both ends on one side (neither snapped).
#[inline]
pub fn is_inner(a: &GridSample, b: &GridSample) -> bool {
    !a.sign.is_zero() && a.sign == b.sign
}

/// A boundary cell knows the cell across each of its inner edges ([`build_cell`]); the cell
/// across learns it too, so that both decide the split on the diagonal
/// ([`split_partner`]) alike.
fn mirror_inner_edges(cells: &mut [QuadCell], grid: &GridTable) {
    let sign = |slot: u32| &grid.samples[slot as usize];
    let mut links: Vec<(usize, u32, u32, u32)> = Vec::new();
    for (i, c) in cells.iter().enumerate() {
        if c.class != CellClass::Boundary {
            continue;
        }
        let n = c.len as usize;
        for k in 0..n {
            let (a, b) = (c.polygon[k], c.polygon[(k + 1) % n]);
            if let Some(j) = c.across(k)
                && is_inner(sign(a), sign(b))
            {
                links.push((j, b, a, i as u32));
            }
        }
    }
    for (j, from, to, i) in links {
        let c = &mut cells[j];
        let n = c.len as usize;
        if let Some(e) = (0..n).find(|&e| c.polygon[e] == from && c.polygon[(e + 1) % n] == to) {
            c.across[e] = i;
        }
    }
}

/// One leaf's polygon (corners and hanging midpoints), class and sign-change neighbours.
fn build_cell(
    grid: &GridTable,
    index: &CellIndex,
    slot_of: &[u32],
    entity: Entity,
    key: CellKey,
    piece: &BoundaryPiece,
) -> QuadCell {
    let [x, y, _] = key.origin;
    let s = key.size();
    let h = s / 2;
    let corners = [(x, y), (x + s, y), (x + s, y + s), (x, y + s)];
    let mids = [(x + h, y), (x + s, y + h), (x + h, y + s), (x, y + h)];
    let side_of = [Side::Bottom, Side::Right, Side::Top, Side::Left];
    let mut polygon = [0u32; 8];
    let mut keys = [GridKey(0); 8];
    let mut sides = [Side::Bottom; 8];
    let mut len = 0;
    for k in 0..4 {
        let corner = GridKey::new([corners[k].0, corners[k].1, 0]);
        polygon[len] = grid.slot(corner).expect("cell corners are grid points");
        keys[len] = corner;
        sides[len] = side_of[k];
        len += 1;
        if h > 0 {
            let mid = GridKey::new([mids[k].0, mids[k].1, 0]);
            if let Some(slot) = grid.slot(mid) {
                polygon[len] = slot;
                keys[len] = mid;
                sides[len] = side_of[k];
                len += 1;
            }
        }
    }
    let sample = |k: usize| &grid.samples[polygon[k] as usize];
    let class = class_of((0..len).map(|k| sample(k).sign));
    let mut neighbours = [NONE; 8];
    for k in 0..len {
        let next = (k + 1) % len;
        let (a, b) = (sample(k), sample(next));
        if is_sign_change(a, b)
            || a.sign.is_zero() != b.sign.is_zero()
            || (class == CellClass::Boundary && is_inner(a, b))
        {
            neighbours[k] = across(key, sides[k], keys[k], keys[next])
                .and_then(|p| index.leaf_at(p, key.level))
                .and_then(|(_, e)| slot_of.get(e.index_u32() as usize).copied())
                .unwrap_or(NONE);
        }
    }
    QuadCell {
        entity,
        key,
        class,
        len: len as u8,
        polygon,
        sides,
        across: neighbours,
        primitives: if class == CellClass::Boundary {
            piece.primitives.clone()
        } else {
            SmallVec::new()
        },
    }
}

/// The boundary point chosen for a boundary cell, and whether it sees the whole cell (`Strict`),
/// only the edges coned to it (`Fan`: the triangles across its sign-change edges are checked
/// once the neighbours are chosen) or neither.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Sight {
    Strict,
    Fan,
    Blind,
}

fn boundary_minimizer(
    curve: &Curve,
    center: DVec3,
    size: f64,
    segments: &[u32],
    samples: &[GridSample],
) -> (DVec3, Sight) {
    let project = |p: DVec3| {
        curve
            .closest_among(p.truncate(), segments)
            .map(|h| h.point.extend(0.0))
    };
    let Some(first) = project(center) else {
        return (center, Sight::Blind);
    };
    let in_cell = |p: DVec3| in_cell(center, size, p);
    if in_kernel(samples, first) && in_cell(first) {
        return (first, Sight::Strict);
    }
    // Fallback of Fig. 3d: the midpoint of where the curve crosses the cell's edges.
    let n = samples.len();
    let mut crossings: SmallVec<[DVec3; 4]> = SmallVec::new();
    for k in 0..n {
        let (a, b) = (samples[k], samples[(k + 1) % n]);
        if a.sign.is_zero() {
            crossings.push(a.position);
        } else if !b.sign.is_zero()
            && a.sign != b.sign
            && let Some(x) = crossing(curve, segments, a.position, b.position)
        {
            crossings.push(x);
        }
    }
    if !crossings.is_empty() {
        let mid = crossings.iter().copied().sum::<DVec3>() / crossings.len() as f64;
        if let Some(m) = project(mid)
            && in_kernel(samples, m)
            && in_cell(m)
        {
            return (m, Sight::Strict);
        }
    }
    // Last resort: the curve point in the kernel nearest the centre; failing that, in the
    // kernel of the coned edges; in the cell if possible.
    for (test, sight, box_only) in [
        (
            in_kernel as fn(&[GridSample], DVec3) -> bool,
            Sight::Strict,
            true,
        ),
        (in_fan_kernel, Sight::Fan, true),
        (in_kernel, Sight::Strict, false),
        (in_fan_kernel, Sight::Fan, false),
    ] {
        let mut best: Option<(f64, DVec3)> = None;
        let reach = if box_only { 0.5 } else { 1.0 } * size;
        for &s in segments {
            let Some((a, b)) = segment_near(curve, s, center, reach) else {
                continue;
            };
            for i in 0..=32 {
                let p = (a + (b - a) * (i as f64 / 32.0)).extend(0.0);
                let d = (p - center).length();
                if (if box_only { in_cell(p) } else { d < size })
                    && best.is_none_or(|(bd, _)| d < bd)
                    && test(samples, p)
                {
                    best = Some((d, p));
                }
            }
        }
        if let Some((_, p)) = best {
            return (p, sight);
        }
    }
    (first, Sight::Blind)
}

/// Where touching loops meet inside the cell (box `lo`-`hi`), if one point there sees the
/// whole cell: the minimizer of a cell where three materials meet, so that every interface
/// ends there.
pub fn junction_minimizer(
    curve: &Curve,
    (lo, hi): (DVec3, DVec3),
    segments: &[u32],
    samples: &[GridSample],
) -> Option<DVec3> {
    segments
        .iter()
        .flat_map(|&s| curve.segments[s as usize])
        .filter(|&i| curve.is_junction(i))
        .map(|i| curve.points[i as usize].extend(0.0))
        .find(|p| p.cmpge(lo).all() && p.cmple(hi).all() && in_kernel(samples, *p))
}

/// A corner closer than this fraction of the cell's side to a vertex of the cell's polygon is
/// not taken as the minimizer: the boundary edge between them would be a sliver's side.
pub const CORNER_CLEARANCE: f64 = 0.1;

/// A sharp corner of the curve (turn above [`crate::geometry::curve::CORNER_TURN_DEG`]) inside
/// the cell (box `lo`-`hi`) that sees the whole cell and keeps [`CORNER_CLEARANCE`] from the
/// polygon's vertices: the sharpest, if there are several. A minimizer there keeps the feature
/// in the mesh boundary (the Hausdorff error stays small) and does not slide.
pub fn corner_minimizer(
    curve: &Curve,
    lo: DVec3,
    hi: DVec3,
    segments: &[u32],
    samples: &[GridSample],
) -> Option<DVec3> {
    let mut best: Option<(f64, DVec3)> = None;
    for &s in segments {
        for i in curve.segments[s as usize] {
            if !curve.is_corner(i) {
                continue;
            }
            let p = curve.points[i as usize].extend(0.0);
            let turn = curve.turn_deg[i as usize];
            let clear = samples
                .iter()
                .all(|v| (v.position - p).length() >= CORNER_CLEARANCE * (hi.x - lo.x));
            if p.cmpge(lo).all()
                && p.cmple(hi).all()
                && best.is_none_or(|(t, _)| turn > t)
                && clear
                && in_kernel(samples, p)
            {
                best = Some((turn, p));
            }
        }
    }
    best.map(|(_, p)| p)
}

/// Where the segment ab (with ends on opposite sides) crosses the curve.
fn crossing(curve: &Curve, segments: &[u32], a: DVec3, b: DVec3) -> Option<DVec3> {
    let (a2, b2) = (a.truncate(), b.truncate());
    let mut best: Option<(f64, DVec3)> = None;
    for &s in segments {
        let (c, d) = curve.segment(s);
        let r = b2 - a2;
        let q = d - c;
        let denom = r.perp_dot(q);
        if denom == 0.0 {
            continue;
        }
        let t = (c - a2).perp_dot(q) / denom;
        let u = (c - a2).perp_dot(r) / denom;
        if (0.0..=1.0).contains(&t) && (0.0..=1.0).contains(&u) && best.is_none_or(|(bt, _)| t < bt)
        {
            best = Some((t, (a2 + r * t).extend(0.0)));
        }
    }
    best.map(|(_, p)| p)
}

/// Fig. 6: balance the angles under which the ends of sign-change edges see the minimizer.
fn balance_along_curve(
    curve: &Curve,
    segments: &[u32],
    samples: &[GridSample],
    m: DVec3,
    in_cell: impl Fn(DVec3) -> bool,
) -> DVec3 {
    let Some(hit) = curve.closest_among(m.truncate(), segments) else {
        return m;
    };
    let (a, b) = curve.segment(hit.segment);
    let tangent = (b - a).normalize_or_zero().extend(0.0);
    let n = samples.len();
    // (angle, foot, distance) of the worst end on each side of m along the curve.
    let mut worst: [Option<(f64, DVec3, f64)>; 2] = [None, None];
    for k in 0..n {
        let (p, q) = (samples[k], samples[(k + 1) % n]);
        if !is_sign_change(&p, &q) {
            continue;
        }
        for end in [p, q] {
            let Some(foot) = curve.closest_among(end.position.truncate(), segments) else {
                continue;
            };
            let foot3 = foot.point.extend(0.0);
            let along = (foot3 - m).dot(tangent);
            let angle = foot.distance.atan2(along.abs()).to_degrees();
            let slot = usize::from(along < 0.0);
            if worst[slot].is_none_or(|(w, _, _)| angle < w) {
                worst[slot] = Some((angle, foot3, foot.distance));
            }
        }
    }
    let [Some((angle_a, d, ad)), Some((angle_b, e, be))] = worst else {
        return m;
    };
    if angle_a.min(angle_b) >= crate::TRI_MIN_ANGLE {
        return m;
    }
    // |AD| / |C'D| = |BE| / |C'E| with C' between D and E.
    let target = d + (e - d) * (ad / (ad + be));
    match curve.closest_among(target.truncate(), segments) {
        Some(h) if in_kernel(samples, h.point.extend(0.0)) && in_cell(h.point.extend(0.0)) => {
            h.point.extend(0.0)
        }
        _ => m,
    }
}

/// How many times boundary minimizers are re-chosen against their neighbours' choices.
const SLIDE_SWEEPS: usize = 2;

/// Colours of the slide passes: no two cells that touch (sides or corners, 2:1 levels) share
/// one.
const SLIDE_COLOURS: usize = 8;

/// The slide colour of a cell: parity of its column, its row and its level.
fn slide_colour(key: CellKey) -> usize {
    let size = key.size();
    let [x, y, _] = key.origin;
    ((x / size) & 1) as usize | (((y / size) & 1) as usize) << 1 | ((key.level & 1) as usize) << 2
}

/// The part of curve segment `s` inside the square of half-side `reach` around `center`, if
/// any. Candidates are spread over this part only: spread over a segment much longer than the
/// cell (a straight edge of a polygon, the enumeration's cuts), none fell in a small cell, whose
/// minimizer then left it (1.77° in the dense enumeration).
fn segment_near(curve: &Curve, s: u32, center: DVec3, reach: f64) -> Option<(DVec2, DVec2)> {
    let (a, b) = curve.segment(s);
    let (lo, hi) = (
        center.truncate() - DVec2::splat(reach),
        center.truncate() + DVec2::splat(reach),
    );
    // Liang-Barsky: the parameter range of a + t (b - a) inside the box.
    let d = b - a;
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for axis in 0..2 {
        if d[axis] == 0.0 {
            if a[axis] < lo[axis] || a[axis] > hi[axis] {
                return None;
            }
            continue;
        }
        let (u, v) = (
            (lo[axis] - a[axis]) / d[axis],
            (hi[axis] - a[axis]) / d[axis],
        );
        t0 = t0.max(u.min(v));
        t1 = t1.min(u.max(v));
    }
    (t0 <= t1).then(|| (a + d * t0, a + d * t1))
}

/// Calls `visit` with the curve points of the cell that may serve as its minimizer: points
/// spread along the curve pieces inside the cell (the caller tests which the cell sees).
#[inline]
fn for_slide_candidates(
    curve: &Curve,
    segments: &[u32],
    center: DVec3,
    size: f64,
    mut visit: impl FnMut(DVec3),
) {
    let per_segment = (40 / segments.len().max(1)).clamp(3, 16);
    for &s in segments {
        let Some((a, b)) = segment_near(curve, s, center, size * 0.5) else {
            continue;
        };
        for i in 0..=per_segment {
            visit((a + (b - a) * (i as f64 / per_segment as f64)).extend(0.0));
        }
    }
}

/// Calls `visit` with the triangles of a boundary cell that have `m` as a vertex, with the
/// neighbours' minimizers across sign-change edges and edges with one end snapped at
/// `across_edges[k]`; stops when `visit` returns false.
#[inline]
fn for_minimizer_triangles(
    samples: &[GridSample],
    m: DVec3,
    across_edges: &[Option<DVec3>],
    mut visit: impl FnMut(DVec3, DVec3, DVec3) -> bool,
) {
    let n = samples.len();
    for k in 0..n {
        let (a, b) = (&samples[k], &samples[(k + 1) % n]);
        if is_sign_change(a, b) {
            if let Some(other) = across_edges[k]
                && (!visit(a.position, other, m) || !visit(b.position, m, other))
            {
                return;
            }
        } else if a.position != m && b.position != m {
            // An edge with one end snapped may be split on the diagonal to the neighbour's
            // minimizer, as connect decides.
            let go_on = match split_partner(a, b, m, across_edges[k]) {
                Some(o) => visit(a.position, o, m) && visit(b.position, m, o),
                None => visit(a.position, b.position, m),
            };
            if !go_on {
                return;
            }
        }
    }
}

/// Sorted angle scores of the triangles of a boundary cell that have `m` as a vertex.
fn minimizer_scores(
    samples: &[GridSample],
    m: DVec3,
    across_edges: &[Option<DVec3>],
) -> SmallVec<[f64; 16]> {
    let mut scores: SmallVec<[f64; 16]> = SmallVec::new();
    for_minimizer_triangles(samples, m, across_edges, |a, b, c| {
        scores.push(fast_score_2d(a, b, c));
        true
    });
    scores.sort_unstable_by(f64::total_cmp);
    scores
}

/// True when the next stage may give the cell an extra minimizer beside `m` (it lies farther
/// than side/4 from the centre and not on a polygon vertex).
fn lopsided(samples: &[GridSample], m: DVec3, center: DVec3, size: f64) -> bool {
    (m - center).length() > size * 0.25 && on_vertex(samples, m).is_none()
}

/// Sorted scores of a slide candidate: [`minimizer_scores`], or for a lopsided candidate
/// (with extra minimizers on) the better of those and of an extra minimizer at the centre
/// taking the edges of one side ([`one_side_scores`]), as the next stage may choose.
fn candidate_scores(
    samples: &[GridSample],
    m: DVec3,
    across_edges: &[Option<DVec3>],
    extra: Option<(DVec3, f64)>,
) -> SmallVec<[f64; 16]> {
    let mut best = minimizer_scores(samples, m, across_edges);
    let Some((center, _)) = extra.filter(|&(c, s)| lopsided(samples, m, c, s)) else {
        return best;
    };
    let across: SmallVec<[f64; 4]> = across_triangles(samples, m, across_edges)
        .map(|(a, b, c)| fast_score_2d(a, b, c))
        .collect();
    for fan in one_side_scores(samples, m, center, across_edges) {
        let mut scores: SmallVec<[f64; 16]> =
            fan.into_iter().chain(across.iter().copied()).collect();
        scores.sort_unstable_by(f64::total_cmp);
        if leximin_better(&scores, &best) {
            best = scores;
        }
    }
    best
}

/// The triangles across the sign-change edges of a boundary cell with its minimizer at `m`
/// (those [`for_minimizer_triangles`] visits there), which an extra minimizer does not change.
fn across_triangles<'a>(
    samples: &'a [GridSample],
    m: DVec3,
    across_edges: &'a [Option<DVec3>],
) -> impl Iterator<Item = (DVec3, DVec3, DVec3)> + 'a {
    let n = samples.len();
    (0..n).flat_map(move |k| {
        let (a, b) = (&samples[k], &samples[(k + 1) % n]);
        across_edges[k]
            .filter(|_| is_sign_change(a, b))
            .into_iter()
            .flat_map(move |other| [(a.position, other, m), (b.position, m, other)])
    })
}

/// Does every triangle of [`minimizer_scores`] score what `keeps` accepts? Stops at the first
/// that does not.
fn minimizer_keeps(
    samples: &[GridSample],
    m: DVec3,
    across_edges: &[Option<DVec3>],
    keeps: impl Fn(f64) -> bool,
) -> bool {
    let mut kept = true;
    for_minimizer_triangles(samples, m, across_edges, |a, b, c| {
        kept = keeps(fast_score_2d(a, b, c));
        kept
    });
    kept
}

/// The worst of those scores, or anything below `floor` as soon as one is.
fn minimizer_worst(
    samples: &[GridSample],
    m: DVec3,
    across_edges: &[Option<DVec3>],
    floor: f64,
) -> f64 {
    let mut worst = f64::INFINITY;
    for_minimizer_triangles(samples, m, across_edges, |a, b, c| {
        worst = worst.min(fast_score_2d(a, b, c));
        worst >= floor
    });
    worst
}

/// Scores closer than this are equal in [`leximin_better`].
const LEXIMIN_TOLERANCE: f64 = 1e-9;

/// Leximin order on sorted scores: is `a` better than `b`?
fn leximin_better(a: &[f64], b: &[f64]) -> bool {
    for (x, y) in a.iter().zip(b) {
        if (x - y).abs() > LEXIMIN_TOLERANCE {
            return x > y;
        }
    }
    false
}

/// The candidate (the current point first) whose triangles are best in leximin order.
/// Candidates are curve points in the cell and, next to an edge on the curve, the cell's
/// snapped points ([`on_vertex`]).
#[allow(clippy::too_many_arguments)]
fn slide(
    curve: &Curve,
    segments: &[u32],
    samples: &[GridSample],
    m: DVec3,
    across_edges: &[Option<DVec3>],
    sees: fn(&[GridSample], DVec3) -> bool,
    center: DVec3,
    size: f64,
    extra: bool,
) -> DVec3 {
    let extra = extra.then_some((center, size));
    let mut best = (candidate_scores(samples, m, across_edges, extra), m);
    if !in_cell(center, size, m) && on_vertex(samples, m).is_none() {
        // A start outside the cell (a fallback) loses against any candidate in it.
        best.0 = SmallVec::from_slice(&[-1000.0]);
    }
    // A candidate whose worst triangle is clearly below the best's worst loses at once.
    // (The margin covers the error of the polynomial scores against the exact test.)
    let floor_of = |scores: &[f64]| {
        scores
            .first()
            .map_or(f64::NEG_INFINITY, |w| w - SCORE_MARGIN)
    };
    let mut floor = ScoreFloor::new(floor_of(&best.0));
    let mut consider = |c: DVec3| {
        let mut passes = true;
        if extra.is_none() || !lopsided(samples, c, center, size) {
            for_minimizer_triangles(samples, c, across_edges, |a, b, c| {
                passes = floor.passes(a, b, c);
                passes
            });
        } else if let Some(&worst) = best.0.first() {
            // A lopsided candidate may be saved by an extra minimizer: it loses when every
            // choice [`candidate_scores`] weighs has a triangle scoring lower than the best's
            // worst by more than [`leximin_better`]'s tolerance, whichever it would take. The
            // triangles across the sign-change edges are in every choice; then the minimizer
            // alone, then each extra-minimizer fan, each up to its first such triangle.
            // (A NaN difference decides nothing in leximin order: it keeps the candidate.)
            let keeps = |score: f64| {
                let difference = score - worst;
                difference >= -LEXIMIN_TOLERANCE || difference.is_nan()
            };
            passes = across_triangles(samples, c, across_edges)
                .all(|(a, b, m)| keeps(fast_score_2d(a, b, m)))
                && (minimizer_keeps(samples, c, across_edges, keeps)
                    || one_side_keeps(samples, c, center, across_edges, keeps));
        }
        if !passes || !sees(samples, c) {
            return;
        }
        let scores = candidate_scores(samples, c, across_edges, extra);
        if leximin_better(&scores, &best.0) {
            floor = ScoreFloor::new(floor_of(&scores));
            best = (scores, c);
        }
    };
    for_slide_candidates(curve, segments, center, size, |c| {
        if in_cell(center, size, c) {
            consider(c);
        }
    });
    // A snapped point is a candidate only where an edge has both ends snapped: any curve
    // point is then in line with that edge (a flat triangle on a straight cut, 0.2° slivers
    // on curves). Elsewhere it was measured to widen the range (up to 164° at 1e-4).
    let n = samples.len();
    if (0..n).any(|k| samples[k].sign.is_zero() && samples[(k + 1) % n].sign.is_zero()) {
        for s in samples.iter().filter(|s| s.sign.is_zero()) {
            if on_cell_piece(curve, segments, s.position.truncate(), center, size) {
                consider(s.position);
            }
        }
    }
    best.1
}

/// Does `p` (a snapped point) lie on the cell's own piece of curve: on one of its `segments`,
/// or on the segment before or after one where the two join near the cell (as the refine
/// rule joins them, [`APEX_REACH`])? Corners snapped onto the other side of a tip whose apex
/// lies beyond the cell are not: a minimizer there joined the sign-change triangles of the
/// cell's own piece to the far side, and the regions met at that point (Bolivia at level 10
/// needed the shifted-box retry for it). With no segment in the cell every snapped point
/// stays a candidate.
fn on_cell_piece(curve: &Curve, segments: &[u32], p: DVec2, center: DVec3, size: f64) -> bool {
    if segments.is_empty() {
        return true;
    }
    let eps = size * 1e-9;
    let on = |s: u32| {
        let (a, b) = curve.segment(s);
        crate::geometry::curve::distance_to_segment(p, a, b) <= eps
    };
    let reach = size * (0.5 + APEX_REACH);
    let near = |i: u32| {
        let q = curve.points[i as usize] - center.truncate();
        q.x.abs() <= reach && q.y.abs() <= reach
    };
    segments.iter().any(|&s| {
        on(s)
            || {
                let next = curve.next_segment(s);
                on(next) && near(curve.segments[s as usize][1])
            }
            || {
                let previous = curve.previous_segment(s);
                on(previous) && near(curve.segments[s as usize][0])
            }
    })
}

/// For a cell that sees no curve point: every point is a candidate, and leximin order prefers
/// the fewest inverted triangles, then the best angles.
fn sees_anything(_: &[GridSample], _: DVec3) -> bool {
    true
}

/// For each cell, the cells that read its minimizer across one of their polygon edges
/// ([`QuadCell::across`]), in compressed rows.
struct Readers {
    starts: Vec<u32>,
    cells: Vec<u32>,
}

impl Readers {
    fn of(cells: &[QuadCell]) -> Readers {
        let mut starts = vec![0u32; cells.len() + 1];
        for c in cells {
            for k in 0..c.len as usize {
                if let Some(j) = c.across(k) {
                    starts[j + 1] += 1;
                }
            }
        }
        for i in 0..cells.len() {
            starts[i + 1] += starts[i];
        }
        let mut fill = starts.clone();
        let mut readers = vec![0u32; starts[cells.len()] as usize];
        for (i, c) in cells.iter().enumerate() {
            for k in 0..c.len as usize {
                if let Some(j) = c.across(k) {
                    readers[fill[j] as usize] = i as u32;
                    fill[j] += 1;
                }
            }
        }
        Readers {
            starts,
            cells: readers,
        }
    }

    fn of_cell(&self, i: usize) -> &[u32] {
        &self.cells[self.starts[i] as usize..self.starts[i + 1] as usize]
    }
}

/// The first choice of a cell and what it may do next.
#[derive(Clone, Copy, Debug)]
struct Choice {
    m: DVec3,
    sight: Sight,
    /// On a sharp corner of the curve: stays unless a triangle inverts.
    corner: bool,
    /// On a point where touching loops meet (a corner too).
    junction: bool,
}

/// Computes every leaf's minimizer and spawns it.
pub fn minimize_quadtree(world: &mut World) -> Result {
    QuadCells::refresh(world);
    let repair = world
        .resource::<crate::resources::Settings>()
        .0
        .extra_minimizers;
    let domain = *world.resource::<Domain>();
    let curve = world.resource::<CurveInput>().0.clone();
    let results: Vec<(Entity, CellKey, DVec3, bool, bool)> = {
        let grid = world.resource::<GridTable>();
        let cells = &world.resource::<QuadCells>().cells;
        // First choice: a sharp corner of the curve in the cell, or the projection with its
        // fallbacks, then Fig. 6.
        let first: Vec<Choice> = cells
            .par_iter()
            .map(|c| {
                let center = domain.cell_center(c.key);
                if c.class != CellClass::Boundary {
                    return Choice {
                        m: center,
                        sight: Sight::Strict,
                        corner: false,
                        junction: false,
                    };
                }
                let samples = c.samples(grid);
                let (lo, hi) = domain.cell_box(c.key);
                if curve.touching().is_some()
                    && let Some(m) = junction_minimizer(&curve, (lo, hi), &c.primitives, &samples)
                {
                    return Choice {
                        m,
                        sight: Sight::Strict,
                        corner: true,
                        junction: true,
                    };
                }
                if let Some(m) = corner_minimizer(&curve, lo, hi, &c.primitives, &samples) {
                    return Choice {
                        m,
                        sight: Sight::Strict,
                        corner: true,
                        junction: false,
                    };
                }
                let (m, sight) = boundary_minimizer(
                    &curve,
                    center,
                    domain.cell_size(c.key),
                    &c.primitives,
                    &samples,
                );
                let m = if sight == Sight::Strict {
                    balance_along_curve(&curve, &c.primitives, &samples, m, |p| {
                        in_cell(center, domain.cell_size(c.key), p)
                    })
                } else {
                    m
                };
                Choice {
                    m,
                    sight,
                    corner: false,
                    junction: false,
                }
            })
            .collect();
        let corner_of = |i: usize| first[i].corner.then_some(first[i].m);
        let mut chosen: Vec<DVec3> = first.iter().map(|c| c.m).collect();
        // Then slide each boundary minimizer along the curve to the candidate whose triangles
        // have the best angles, given the neighbours' current choices. A cell whose inputs (its
        // point and its neighbours') did not change in the last sweep keeps its choice.
        // Cells move one colour at a time (Gauss-Seidel): two cells that share a triangle never
        // move at once against each other's stale choice. Measured against simultaneous moves,
        // construction only: two circles 2% apart at 1e-4 12.87° -> 15.58°, S band at 1e-3
        // 18.23° -> 15.99°, the rest unchanged.
        // Each pass visits only the cells of its colour that may slide (a pass over every
        // leaf was a seventh of the stage on the China map), and marks dirty the cells that read
        // a moved choice across an edge.
        let mut sliding: [Vec<u32>; SLIDE_COLOURS] = Default::default();
        for (i, c) in cells.iter().enumerate() {
            if c.class == CellClass::Boundary && (repair || first[i].sight != Sight::Blind) {
                sliding[slide_colour(c.key)].push(i as u32);
            }
        }
        let readers = Readers::of(cells);
        let mut dirty = vec![true; cells.len()];
        for pass in 0..SLIDE_SWEEPS * SLIDE_COLOURS {
            let colour = pass % SLIDE_COLOURS;
            let current = &chosen;
            let dirty_now = &dirty;
            let next: Vec<(u32, DVec3)> = sliding[colour]
                .par_iter()
                .filter(|&&i| dirty_now[i as usize])
                .map(|&i| {
                    let (c, m, choice) =
                        (&cells[i as usize], current[i as usize], first[i as usize]);
                    let n = c.len as usize;
                    let samples = c.samples(grid);
                    let across: SmallVec<[Option<DVec3>; 8]> =
                        (0..n).map(|k| c.across(k).map(|j| current[j])).collect();
                    // A corner stays unless the neighbours' choices invert a triangle of it.
                    if let Some(corner) = corner_of(i as usize)
                        && minimizer_worst(&samples, corner, &across, -179.0) > -180.0
                    {
                        return (i, corner);
                    }
                    let sees = match choice.sight {
                        Sight::Strict => in_kernel,
                        Sight::Fan => in_fan_kernel,
                        Sight::Blind => sees_anything,
                    };
                    let m = slide(
                        &curve,
                        &c.primitives,
                        &samples,
                        m,
                        &across,
                        sees,
                        domain.cell_center(c.key),
                        domain.cell_size(c.key),
                        repair,
                    );
                    (i, m)
                })
                .collect();
            for &i in &sliding[colour] {
                dirty[i as usize] = false;
            }
            for (i, m) in next {
                let i = i as usize;
                if m != chosen[i] {
                    dirty[i] = true;
                    for &r in readers.of_cell(i) {
                        dirty[r as usize] = true;
                    }
                    chosen[i] = m;
                }
            }
        }
        // A cell that could only see its coned edges is kept when its other triangles came
        // out positive too. With extra minimizers, the extra-minimizer stage repairs (or has
        // refined) every cell whose triangles are not all positive.
        cells
            .par_iter()
            .enumerate()
            .map(|(i, c)| {
                // Where touching loops meet, every interface ends at the minimizer.
                let crossed_twice = c.class == CellClass::Boundary
                    && !(first[i].junction && chosen[i] == first[i].m)
                    && side_changes(&c.samples(grid)) > 2;
                let ok = !crossed_twice
                    && match first[i].sight {
                        Sight::Strict => true,
                        _ if repair => true,
                        Sight::Blind => false,
                        Sight::Fan => {
                            let samples = c.samples(grid);
                            let n = c.len as usize;
                            let across: SmallVec<[Option<DVec3>; 8]> =
                                (0..n).map(|k| c.across(k).map(|j| chosen[j])).collect();
                            minimizer_worst(&samples, chosen[i], &across, -179.0) > -180.0
                        }
                    };
                (
                    c.entity,
                    c.key,
                    chosen[i],
                    c.class == CellClass::Boundary,
                    ok,
                )
            })
            .collect()
    };
    let cut = cut_corners(world, &results);
    if !cut.is_empty() {
        let mut flagged = std::mem::take(&mut world.resource_mut::<CutCorners>().0);
        flagged.extend(cut.iter().map(|&(i, _)| i));
        flagged.sort_unstable();
        flagged.dedup();
        world.resource_mut::<CutCorners>().0 = flagged;
        let keys = cut.iter().map(|&(_, key)| key);
        world.resource_mut::<RefineRequests>().0.extend(keys);
    }
    spawn_minimizers(world, &results);
    Ok(())
}

/// The sharp corners of the curve that no boundary minimizer or snapped grid point on the
/// mesh boundary keeps,
/// held by a cell below `max_level` whose [`Curve::corner_cut`] exceeds the tolerance, with
/// that cell; none when the world keeps no [`CutCorners`]. The cut of a corner that a coarse
/// cell cannot take is up to its side (`x` of DejaVu Sans: 6% of the diagonal at tolerance
/// 1e-3), while refining every corner to the tolerance costs cells where the coarse one keeps it.
fn cut_corners(
    world: &World,
    results: &[(Entity, CellKey, DVec3, bool, bool)],
) -> Vec<(u32, CellKey)> {
    if world.get_resource::<CutCorners>().is_none() {
        return Vec::new();
    }
    let settings = &world.resource::<crate::resources::Settings>().0;
    let curve = &world.resource::<CurveInput>().0;
    let domain = *world.resource::<Domain>();
    let index = world.resource::<CellIndex>();
    let grid = world.resource::<GridTable>();
    let eps = curve.diagonal() * 1e-12;
    let target = settings.tolerance * curve.diagonal();
    // A snapped point is surely on the mesh boundary only where its polygon neighbours off the
    // curve are on both sides (an edge with one end snapped takes the side of the other end).
    let mut around: Vec<(Option<Sign>, bool)> = vec![(None, false); grid.samples.len()];
    for c in &world.resource::<QuadCells>().cells {
        let n = c.len as usize;
        for k in 0..n {
            let here = c.polygon[k] as usize;
            if !grid.samples[here].sign.is_zero() {
                continue;
            }
            for next in [c.polygon[(k + 1) % n], c.polygon[(k + n - 1) % n]] {
                let sign = grid.samples[next as usize].sign;
                let (first, boundary) = &mut around[here];
                if !sign.is_zero() {
                    *boundary |= first.is_some_and(|f| f != sign);
                    first.get_or_insert(sign);
                }
            }
        }
    }
    // Mesh vertices on the curve, by x.
    let mut kept: Vec<DVec2> = results
        .iter()
        .filter(|r| r.3)
        .map(|r| r.2.truncate())
        .chain(
            grid.samples
                .iter()
                .zip(&around)
                .filter(|(s, a)| s.sign.is_zero() && a.1)
                .map(|(s, _)| s.position.truncate()),
        )
        .collect();
    kept.par_sort_unstable_by(|a, b| a.x.total_cmp(&b.x));
    let is_kept = |p: DVec2| {
        let from = kept.partition_point(|k| k.x < p.x - eps);
        kept[from..]
            .iter()
            .take_while(|k| k.x <= p.x + eps)
            .any(|k| (k.y - p.y).abs() <= eps)
    };
    let unit = domain.unit();
    (0..curve.points.len() as u32)
        .into_par_iter()
        .filter(|&i| curve.is_corner(i))
        .filter_map(|i| {
            let p = curve.points[i as usize];
            if is_kept(p) {
                return None;
            }
            let at = (p.extend(0.0) - domain.origin) / unit;
            let units = [at.x as u32, at.y as u32, 0];
            let (key, _) = index.leaf_at(units, settings.max_level)?;
            (key.level < settings.max_level && curve.corner_cut(i, domain.cell_size(key)) > target)
                .then_some((i, key))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::components::GridKey;
    use crate::geometry::curve::Sampling;
    use glam::DVec2;

    const SAMPLING: Sampling = Sampling {
        max_turn_deg: 10.0,
        chord_error: 1e-3,
    };

    fn sample(x: f64, y: f64, sign: Sign) -> GridSample {
        GridSample {
            key: GridKey(0),
            position: DVec3::new(x, y, 0.0),
            sign,
            vertex: 0,
        }
    }

    /// The unit square's corner (1, 1) in the cell [0.9, 1.1]².
    fn corner_cell() -> (Curve, Vec<u32>, Vec<GridSample>) {
        let square = vec![DVec2::ZERO, DVec2::X, DVec2::ONE, DVec2::Y];
        let curve = Curve::new(vec![square], SAMPLING).unwrap();
        let samples = vec![
            sample(0.9, 0.9, Sign::Inside),
            sample(1.1, 0.9, Sign::Outside),
            sample(1.1, 1.1, Sign::Outside),
            sample(0.9, 1.1, Sign::Outside),
        ];
        (curve, vec![1, 2], samples)
    }

    #[test]
    fn a_sharp_corner_in_the_cell_becomes_the_minimizer() {
        let (curve, segments, samples) = corner_cell();
        let (lo, hi) = (DVec3::new(0.9, 0.9, 0.0), DVec3::new(1.1, 1.1, 0.0));
        let m = corner_minimizer(&curve, lo, hi, &segments, &samples);
        assert_eq!(m, Some(DVec3::new(1.0, 1.0, 0.0)));
        // The projection of the centre would have been the same point here; off-centre, the
        // corner still wins over the projection.
        let (lo, hi) = (
            DVec3::new(0.92, 0.85, 0.0),
            DVec3::new(1.12, 1.05 + 0.02, 0.0),
        );
        let shifted: Vec<GridSample> = [(0.92, 0.85), (1.12, 0.85), (1.12, 1.07), (0.92, 1.07)]
            .iter()
            .zip([Sign::Inside, Sign::Outside, Sign::Outside, Sign::Outside])
            .map(|(&(x, y), s)| sample(x, y, s))
            .collect();
        assert_eq!(
            corner_minimizer(&curve, lo, hi, &segments, &shifted),
            Some(DVec3::new(1.0, 1.0, 0.0))
        );
    }

    #[test]
    fn no_corner_minimizer_too_close_to_the_polygon_outside_the_cell_or_on_a_smooth_curve() {
        let (curve, segments, mut samples) = corner_cell();
        let (lo, hi) = (DVec3::new(0.9, 0.9, 0.0), DVec3::new(1.1, 1.1, 0.0));
        // A grid point snapped 0.015 from the corner (less than a tenth of the side, 0.02).
        samples[2] = sample(1.0, 1.015, Sign::OnBoundary);
        assert!(in_kernel(&samples, DVec3::new(1.0, 1.0, 0.0)));
        assert_eq!(corner_minimizer(&curve, lo, hi, &segments, &samples), None);
        // The corner outside the cell's box.
        let (_, _, samples) = corner_cell();
        let (lo, hi) = (DVec3::new(0.8, 0.8, 0.0), DVec3::new(0.99, 0.99, 0.0));
        assert_eq!(corner_minimizer(&curve, lo, hi, &segments, &samples), None);
        // A 64-gon turns 5.6° at each vertex: no corner.
        let ring: Vec<DVec2> = (0..64)
            .map(|i| {
                let t = i as f64 / 64.0 * std::f64::consts::TAU;
                DVec2::new(t.cos(), t.sin())
            })
            .collect();
        let circle = Curve::new(vec![ring], SAMPLING).unwrap();
        let p = circle.points[0];
        let samples: Vec<GridSample> = [(-0.1, -0.1), (0.1, -0.1), (0.1, 0.1), (-0.1, 0.1)]
            .iter()
            .zip([Sign::Inside, Sign::Outside, Sign::Outside, Sign::Inside])
            .map(|(&(x, y), s)| sample(p.x + x, p.y + y, s))
            .collect();
        let (lo, hi) = (
            (p - DVec2::splat(0.1)).extend(0.0),
            (p + DVec2::splat(0.1)).extend(0.0),
        );
        assert_eq!(corner_minimizer(&circle, lo, hi, &[63, 0], &samples), None);
    }

    #[test]
    fn the_mesh_boundary_keeps_the_corners_of_a_polygon() {
        // A square turned by 20°, so that no corner falls on a grid line.
        let turn = 20f64.to_radians();
        let corners: Vec<DVec2> = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]
            .iter()
            .map(|&(x, y)| DVec2::from_angle(turn).rotate(DVec2::new(x, y)))
            .collect();
        let contour = crate::Contour::polygon(&corners);
        let options = crate::Options {
            region: crate::RegionSelection::Both,
            max_level: 6,
            ..crate::Options::tri()
        };
        let result = crate::tri::mesh_contours(&[contour], &options).unwrap();
        result.check().assert_valid();
        let kept = corners
            .iter()
            .filter(|c| {
                result
                    .mesh
                    .vertices
                    .iter()
                    .any(|v| (v.truncate() - **c).length() < 1e-12)
            })
            .count();
        assert_eq!(kept, 4, "every corner is a mesh vertex");
        assert!(result.hausdorff_rel() < 1e-9, "{}", result.hausdorff_rel());
    }
}
