//! Connect stage (3D, docs/method.md §2): tetrahedra around every finest grid edge.
//!
//! Each leaf cell is the union of cones from its minimizer over its faces. The two cones over a
//! face F (from the cells on either side, or from a ghost at the face centre on the root box)
//! form a bipyramid, split around F's boundary segments into tets (p0, p1, m_i, m_j). Around a
//! sign-change edge those tets would straddle the surface, so instead the ring of minimizers
//! around the edge (all on the surface) is the base of a pyramid to each end of the edge, both
//! split on the same diagonal: the interior and exterior meshes share their boundary exactly.
//!
//! Regions: a tet takes the side of its grid points. A segment with both ends snapped takes the
//! side of a uniform cell next to it, else the side of its centroid. A face whose corners are
//! all snapped, between a uniform inside cell and a uniform outside cell, is split at the face
//! instead (cones over F through a new point on the surface), so that no minimizer off the
//! surface ever touches both regions. Orientation is decided on the unadjusted grid (grid
//! points at their keys, minimizers at cell centres), where every tet is positive; the
//! adjusted tet's own sign then tells whether the construction kept it valid. Last, the tets
//! outside the dihedral range lose an edge where the pyramids over its ring are better
//! (`connect/edge_removal.rs`).

use bevy_ecs::prelude::*;
use glam::DVec3;
use rayon::prelude::*;
use smallvec::SmallVec;

use crate::components::{
    Cell, CellKey, CellMinimizers, ExtraSides, GridKey, Position, Sign, VertexId,
};
use crate::mesh::{Region, TetMesh};
use crate::resources::{CellIndex, Domain, InputBoundary, MeshOutput, VertexCount};
use crate::systems::minimize::CellClass;
use crate::systems::{GridSample, GridView};

use super::edge_removal;
use crate::geometry::angles::{dihedral_extremes, dihedral_score, orient3};
use crate::systems::octree::{
    Side, across_face, edge_quadrants, face_centre, face_polygon, side_across_segment,
};

fn region_of(sign: Sign) -> Region {
    match sign {
        Sign::Inside => Region::Interior,
        _ => Region::Exterior,
    }
}

/// Classifies a cell by the signs of its corners and hanging nodes.
pub fn classify_signs(signs: impl Iterator<Item = Sign>) -> CellClass {
    let (mut inside, mut outside) = (false, false);
    for s in signs {
        inside |= s == Sign::Inside;
        outside |= s == Sign::Outside;
    }
    match (inside, outside) {
        (true, false) => CellClass::Uniform(Sign::Inside),
        (false, true) => CellClass::Uniform(Sign::Outside),
        _ => CellClass::Boundary,
    }
}

/// The grid points on a cell's boundary: corners, edge midpoints and face centres that are
/// grid points (the latter where four finer neighbours meet on a face). The cell's class must
/// see all of them, since its cone reaches every one.
pub fn cell_samples(grid: &GridView, key: CellKey) -> SmallVec<[GridSample; 26]> {
    let mut keys: SmallVec<[GridKey; 32]> = SmallVec::new();
    for side in Side::ALL {
        keys.extend(face_polygon(key, side, |k| grid.contains(k)));
        let centre = face_centre(key, side);
        if key.size() > 1 && grid.contains(centre) {
            keys.push(centre);
        }
    }
    keys.sort_unstable();
    keys.dedup();
    keys.iter().filter_map(|&k| grid.get(k)).collect()
}

/// A vertex of an element: its mesh index, position, and reference position on the
/// unadjusted grid (for orientation).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Vtx {
    pub id: u32,
    pub at: DVec3,
    pub reference: DVec3,
}

/// The tet with its vertices ordered so that the reference tet is positive.
pub(crate) fn oriented(mut v: [Vtx; 4]) -> [Vtx; 4] {
    if orient3(
        v[0].reference,
        v[1].reference,
        v[2].reference,
        v[3].reference,
    ) < 0.0
    {
        v.swap(0, 1);
    }
    v
}

/// A grid point as a tet vertex.
pub(crate) fn sample_vtx(domain: &Domain, s: &GridSample) -> Vtx {
    Vtx {
        id: s.vertex,
        at: s.position,
        reference: domain.position(s.key),
    }
}

/// The ghost minimizer across a side on the root box: the side's centre.
pub(crate) fn ghost_point(domain: &Domain, key: CellKey, side: Side) -> DVec3 {
    let (lo, hi) = domain.cell_box(key);
    let mut centre = (lo + hi) * 0.5;
    centre[side.axis] = if side.positive {
        hi[side.axis]
    } else {
        lo[side.axis]
    };
    centre
}

/// The filler tet (m, m', p, q) of the boundary segment (p, q) of `side` (coned to m'), not yet
/// oriented. Seen from m', a filler lies towards its side, so on the reference grid m' stands
/// at that side's centre (at the cell centre the reference tet would be flat).
pub(crate) fn filler(
    domain: &Domain,
    key: CellKey,
    side: Side,
    m: Vtx,
    extra: Vtx,
    p: Vtx,
    q: Vtx,
) -> [Vtx; 4] {
    let toward = Vtx {
        reference: domain.position(face_centre(key, side)),
        ..extra
    };
    [m, toward, p, q]
}

/// The worst dihedral score of the tets, each ordered so that its reference tet is positive.
fn worst_score(tets: impl Iterator<Item = [Vtx; 4]>) -> f64 {
    tets.map(|v| {
        let v = oriented(v);
        dihedral_score(v[0].at, v[1].at, v[2].at, v[3].at)
    })
    .fold(f64::INFINITY, f64::min)
}

/// What connect makes over a face whose segments all have one region: the bipyramid's tets
/// (p, q, apex, other), one per segment; or, when one of them lies outside the range, the face
/// split at the best of three points if that is better (DESIGN.md §2; docs/guarantee-3d.md):
/// the line between the two apexes may miss the face (an apex far off its centre on the
/// surface: inverted tets), and around a finest edge inside a coarser face three cells give
/// 135° (the split makes five tets there). Returns the tets, not yet oriented, and the split
/// point, numbered `id` in the tets. The extra-minimizer stage scores its baseline with this.
pub(crate) fn one_region_face(
    polygon: &[Vtx],
    axis: usize,
    apex: Vtx,
    other: Vtx,
    id: u32,
) -> (SmallVec<[[Vtx; 4]; 16]>, Option<DVec3>) {
    let n = polygon.len();
    let segment = |k: usize| (polygon[k], polygon[(k + 1) % n]);
    let whole = |k: usize| {
        let (p, q) = segment(k);
        [p, q, apex, other]
    };
    let before = worst_score((0..n).map(whole));
    if before < 0.0 {
        let centroid = polygon.iter().map(|s| s.at).sum::<DVec3>() / n as f64;
        let reference = polygon.iter().map(|s| s.reference).sum::<DVec3>() / n as f64;
        // Candidates: the centroid of the adjusted face, its unadjusted centre, and where the
        // line between the apexes crosses the face's plane, kept within the face (a centroid
        // among snapped points can lie on the surface with both apexes, making flat tets).
        let crossing = crossing(polygon, axis, apex, other);
        let split = |at: DVec3| {
            let f = Vtx { id, at, reference };
            (0..n).flat_map(move |k| {
                let (p, q) = segment(k);
                [[p, q, f, apex], [p, q, f, other]]
            })
        };
        let mut best: Option<(f64, DVec3)> = None;
        for at in [centroid, reference, crossing] {
            let score = worst_score(split(at));
            if score > best.map_or(before, |b| b.0) {
                best = Some((score, at));
            }
        }
        // The face triangulated by its own corners, each triangle coned to both apexes: where
        // the apexes' line crosses the face next to a segment, every tet around that line is
        // wide there (136° on the ellipsoid at level 4), and a split point on the face only
        // moves the wide angle to the point's own edge to an apex.
        let fan = (0..n)
            .filter_map(|root| triangulated(polygon, root, apex, other))
            .map(|tets| (worst_score(tets.iter().copied()), tets))
            .max_by(|a, b| a.0.total_cmp(&b.0));
        if let Some((score, tets)) = fan
            && score > best.map_or(before, |b| b.0)
        {
            return (tets, None);
        }
        if let Some((_, at)) = best {
            return (split(at).collect(), Some(at));
        }
    }
    ((0..n).map(whole).collect(), None)
}

/// The unadjusted box of a face polygon.
fn face_box(polygon: &[Vtx]) -> (DVec3, DVec3) {
    polygon
        .iter()
        .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), s| {
            (lo.min(s.reference), hi.max(s.reference))
        })
}

/// Where the line between the apexes crosses the face's plane, kept 15% of the side inside the
/// face; the face's unadjusted centre when the line does not cross it.
fn crossing(polygon: &[Vtx], axis: usize, apex: Vtx, other: Vtx) -> DVec3 {
    let (lo, hi) = face_box(polygon);
    let centre = (lo + hi) * 0.5;
    let (from, to) = (apex.at[axis], other.at[axis]);
    let plane = centre[axis];
    if (from - plane) * (to - plane) < 0.0 {
        let t = (plane - from) / (to - from);
        let margin = (hi - lo) * 0.15;
        let mut x = (apex.at + (other.at - apex.at) * t).clamp(lo + margin, hi - margin);
        x[axis] = plane;
        x
    } else {
        centre
    }
}

/// A face between two boundary cells that carries a sign-change segment may be split at a
/// point f on the surface when a tet (p, q, m_i, m_j) of its other segments leaves the range:
/// those become (p, q, f, m_i) and (p, q, f, m_j) ([`mixed_face_tets`]), and f joins the ring
/// of each sign-change segment between m_i and m_j (the same pyramids from both ends, so the
/// regions still meet on the surface only). Beside a snapped corner the line m_i m_j crosses
/// the face next to the segment from that corner to a pushed one, and every tet around that
/// line is wide there (136°-140° on the ellipsoid and torus at levels 4-6); no point on the
/// line helps, since the pyramids' side (p, m_i, m_j) fixes it. f is the best of the surface
/// points nearest to a few points of the face. Returns f and how much the worst score of the
/// face's tets and the changed pyramids (`rings`, computed only then) rises, when it does.
/// Connect keeps at most one split per sign-change edge, so that score is exact.
fn mixed_face_split(
    polygon: &[Vtx],
    regions: &[Option<Region>],
    (axis, apex, other): (usize, Vtx, Vtx),
    rings: impl FnOnce() -> Option<SmallVec<[Ring; 2]>>,
    boundary: &dyn crate::geometry::Boundary,
) -> Option<(f64, DVec3)> {
    let n = polygon.len();
    let faces = worst_score(
        (0..n)
            .filter(|&k| regions[k].is_some())
            .map(|k| [polygon[k], polygon[(k + 1) % n], apex, other]),
    );
    if faces >= 0.0 {
        return None;
    }
    let rings = rings()?;
    let before = rings.iter().map(|r| r.best_fan().1).fold(faces, f64::min);
    let smallest_before = rings
        .iter()
        .map(|r| smallest_angle(r.tets(&r.best_fan().0)))
        .fold(
            smallest_angle(
                (0..n)
                    .filter(|&k| regions[k].is_some())
                    .map(|k| oriented([polygon[k], polygon[(k + 1) % n], apex, other])),
            ),
            f64::min,
        );
    let (lo, hi) = face_box(polygon);
    let reference = (lo + hi) * 0.5;
    let side = hi - lo;
    let inside = |x: DVec3| {
        (0..3).all(|a| {
            if a == axis {
                (x[a] - reference[a]).abs() < 0.25 * side.max_element()
            } else {
                x[a] > lo[a] + 0.05 * side[a] && x[a] < hi[a] - 0.05 * side[a]
            }
        })
    };
    // Seeds: the crossing, the centre, halfway to each corner, and halfway and three
    // quarters of the way to each side's midpoint.
    let middle = |k: usize| (polygon[k].reference + polygon[(k + 1) % n].reference) * 0.5;
    let seeds = [crossing(polygon, axis, apex, other), reference]
        .into_iter()
        .chain(polygon.iter().map(|c| (c.reference + reference) * 0.5))
        .chain((0..n).flat_map(|k| [0.5, 0.75].map(|t| reference + (middle(k) - reference) * t)));
    let mut best: Option<(f64, DVec3)> = None;
    for seed in seeds {
        let at = boundary.closest(seed).point;
        if !inside(at) {
            continue;
        }
        let tets = mixed_face_tets(polygon, regions, apex, other, 0, at);
        let mut score = worst_score(tets.iter().map(|(t, _)| *t));
        let mut smallest = smallest_angle(tets.iter().map(|(t, _)| oriented(*t)));
        for ring in &rings {
            let mut ring = Ring {
                base: ring.base.clone(),
                ends: ring.ends,
            };
            if !ring.insert(apex.id, other.id, tets[0].0[2]) {
                return None;
            }
            let (triangles, s) = ring.best_fan();
            score = score.min(s);
            smallest = smallest.min(smallest_angle(ring.tets(&triangles)));
        }
        if score > best.map_or(before, |b| b.0) && smallest >= smallest_before.min(SPLIT_FLOOR) {
            best = Some((score, at));
        }
    }
    best.map(|(score, at)| (score - before, at))
}

/// A mixed face's split may make a smaller angle than the tets it replaces, but not below this
/// (degrees): scored by the worst score alone, it traded a 130° tet for a 24.0° one on the
/// sphere at level 5, below the 24.9° minimum the construction had there.
const SPLIT_FLOOR: f64 = 25.0;

/// The smallest dihedral angle of the tets, as ordered; 0 when one is inverted.
fn smallest_angle(tets: impl Iterator<Item = [Vtx; 4]>) -> f64 {
    tets.map(|v| dihedral_extremes(v[0].at, v[1].at, v[2].at, v[3].at).map_or(0.0, |e| e.0))
        .fold(180.0, f64::min)
}

/// The tets of a mixed face split at `at` (numbered `id`), with their regions: the cones over
/// each segment that has a region from f to both apexes, f third.
fn mixed_face_tets(
    polygon: &[Vtx],
    regions: &[Option<Region>],
    apex: Vtx,
    other: Vtx,
    id: u32,
    at: DVec3,
) -> SmallVec<[([Vtx; 4], Region); 16]> {
    let n = polygon.len();
    let (lo, hi) = face_box(polygon);
    let f = Vtx {
        id,
        at,
        reference: (lo + hi) * 0.5,
    };
    (0..n)
        .filter_map(|k| regions[k].map(|r| (k, r)))
        .flat_map(|(k, r)| {
            let (p, q) = (polygon[k], polygon[(k + 1) % n]);
            [([p, q, f, apex], r), ([p, q, f, other], r)]
        })
        .collect()
}

/// The fan of face triangles from corner `root`, each coned to both apexes; `None` when a
/// triangle is flat on the unadjusted grid (three corners on one side of the face, where
/// finer cells put a corner mid-side), since its tets could not be oriented.
fn triangulated(
    polygon: &[Vtx],
    root: usize,
    apex: Vtx,
    other: Vtx,
) -> Option<SmallVec<[[Vtx; 4]; 16]>> {
    let n = polygon.len();
    let r = polygon[root];
    let mut tets = SmallVec::new();
    for i in 1..n - 1 {
        let (p, q) = (polygon[(root + i) % n], polygon[(root + i + 1) % n]);
        let normal = (p.reference - r.reference).cross(q.reference - r.reference);
        if normal.length_squared() == 0.0 {
            return None;
        }
        tets.push([r, p, q, apex]);
        tets.push([r, p, q, other]);
    }
    Some(tets)
}

/// Appends the tet with its vertices ordered so that the reference tet is positive.
fn push_tet(out: &mut Vec<([u32; 4], Region)>, v: [Vtx; 4], region: Region) {
    out.push((oriented(v).map(|x| x.id), region));
}

/// New vertices (ghosts on the root box, points on the surface for split faces) made by one
/// cell, numbered after all grid points and minimizers once every cell is done.
#[derive(Default)]
struct CellOutput {
    tets: Vec<([u32; 4], Region)>,
    new_vertices: Vec<DVec3>,
    sign_change_edges: Vec<(GridKey, GridKey)>,
    /// Mixed faces split at a point on the surface: the face's two minimizers and the point.
    surface_splits: Vec<((u32, u32), u32)>,
    /// Mixed faces that would gain from a split (the planning pass).
    candidates: Vec<Candidate>,
}

impl CellOutput {
    /// `self` followed by `next` (cells in order): the per-cell lists go into one as they are
    /// made instead of all being kept until a merged copy exists beside them.
    fn append(mut self, next: CellOutput) -> CellOutput {
        if self.tets.is_empty()
            && self.new_vertices.is_empty()
            && self.sign_change_edges.is_empty()
            && self.candidates.is_empty()
        {
            return next;
        }
        let shift = self.new_vertices.len() as u32;
        self.tets.extend(
            next.tets
                .iter()
                .map(|&(t, r)| (t.map(|v| if v & NEW != 0 { v + shift } else { v }), r)),
        );
        self.surface_splits.extend(
            next.surface_splits
                .iter()
                .map(|&(pair, v)| (pair, v + shift)),
        );
        self.new_vertices.extend_from_slice(&next.new_vertices);
        self.sign_change_edges
            .extend_from_slice(&next.sign_change_edges);
        self.candidates.extend(next.candidates);
        self
    }
}

/// A mixed face that gains from a split at `at` ([`mixed_face_split`]), named by its two
/// minimizers, with the sign-change edges whose pyramids the split changes.
struct Candidate {
    gain: f64,
    pair: (u32, u32),
    at: DVec3,
    edges: SmallVec<[(GridKey, GridKey); 2]>,
}

/// The candidates kept: by gain, each only if no kept one changes a pyramid it changes.
fn kept_splits(mut candidates: Vec<Candidate>) -> rustc_hash::FxHashMap<(u32, u32), DVec3> {
    candidates.sort_by(|a, b| b.gain.total_cmp(&a.gain).then(a.pair.cmp(&b.pair)));
    let mut taken = rustc_hash::FxHashSet::default();
    let mut kept = rustc_hash::FxHashMap::default();
    for c in candidates {
        if c.edges.iter().all(|e| !taken.contains(e)) {
            taken.extend(c.edges.iter().copied());
            kept.insert(c.pair, c.at);
        }
    }
    kept
}

/// Planning rounds for the splits of mixed faces: a sign-change edge whose ring has two faces
/// to split gets one per round.
const SPLIT_ROUNDS: usize = 3;

/// Marks ids of new vertices: the high bit, replaced by the global number at the end.
const NEW: u32 = 1 << 31;

/// Builds all tetrahedra and the vertex array.
pub fn connect_octree(world: &mut World) -> Result {
    let domain = *world.resource::<Domain>();
    let boundary = world.resource::<InputBoundary>().0.clone();
    let first_new = world.resource::<VertexCount>().0;
    let (mut tets, new_vertices) = {
        let world: &World = world;
        let grid = GridView::new(world);
        let index = world.resource::<CellIndex>();
        let mut query = world
            .try_query::<(&Cell, &CellMinimizers, Option<&ExtraSides>)>()
            .unwrap();
        let cells: Vec<_> = query.iter(world).collect();
        let minimizer = |e: Entity| {
            let entity = world.entity(e);
            (
                entity.get::<Position>().unwrap().0,
                entity.get::<VertexId>().unwrap().0,
            )
        };
        // Every cell's class once: faces look at both sides.
        let classes: rustc_hash::FxHashMap<CellKey, CellClass> = cells
            .par_iter()
            .map(|(cell, _, _)| {
                (
                    cell.key,
                    classify_signs(cell_samples(&grid, cell.key).iter().map(|s| s.sign)),
                )
            })
            .collect();
        let class_of = |key: CellKey| classes[&key];
        // Planning passes over boundary cells choose the splits of mixed faces (`planning`),
        // each keeping at most one new split per sign-change edge, scored with the splits
        // kept before; then one pass over every cell builds the tets.
        let per_cell =
            |&(cell, minimizers, extra_sides): &(&Cell, &CellMinimizers, Option<&ExtraSides>),
             planning: bool,
             accepted: &rustc_hash::FxHashMap<(u32, u32), DVec3>| {
                let mut out = CellOutput {
                    tets: Vec::new(),
                    new_vertices: Vec::new(),
                    sign_change_edges: Vec::new(),
                    surface_splits: Vec::new(),
                    candidates: Vec::new(),
                };
                let (m, m_id) = minimizer(minimizers.primary);
                let me = Vtx {
                    id: m_id,
                    at: m,
                    reference: domain.cell_center(cell.key),
                };
                // The extra minimizer and the sides coned to it (docs/method.md §2).
                let (extra, extra_mask) = match (minimizers.extra, extra_sides) {
                    (Some(e), Some(sides)) => {
                        let (at, id) = minimizer(e);
                        (Some(Vtx { id, at, ..me }), sides.0)
                    }
                    _ => (None, 0),
                };
                let apex_for = |side: Side| match extra {
                    Some(x) if extra_mask >> side.index() & 1 == 1 => x,
                    _ => me,
                };
                let my_class = class_of(cell.key);
                for side in Side::ALL {
                    // Who is on the other side, and does this cell emit the face?
                    let (other, other_class) = match across_face(cell.key, side) {
                        None => {
                            let centre = ghost_point(&domain, cell.key, side);
                            let id = NEW | out.new_vertices.len() as u32;
                            out.new_vertices.push(centre);
                            (
                                Vtx {
                                    id,
                                    at: centre,
                                    reference: centre,
                                },
                                CellClass::Uniform(Sign::Outside),
                            )
                        }
                        Some(point) => {
                            let Some((key, entity)) = index.leaf_at(point, cell.key.level) else {
                                continue;
                            };
                            let emit = key.level < cell.key.level
                                || (key.level == cell.key.level && cell.key < key);
                            if !emit {
                                continue;
                            }
                            let their = world.get::<CellMinimizers>(entity).unwrap();
                            let takes_side =
                                |sides: &ExtraSides| sides.0 >> side.opposite().index() & 1 == 1;
                            let apex = match their.extra {
                                Some(x)
                                    if world.get::<ExtraSides>(entity).is_some_and(takes_side) =>
                                {
                                    x
                                }
                                _ => their.primary,
                            };
                            let (at, id) = minimizer(apex);
                            (
                                Vtx {
                                    id,
                                    at,
                                    reference: domain.cell_center(key),
                                },
                                class_of(key),
                            )
                        }
                    };
                    let polygon: SmallVec<[GridSample; 8]> =
                        face_polygon(cell.key, side, |k| grid.contains(k))
                            .iter()
                            .map(|&k| grid.get(k).unwrap())
                            .collect();
                    let n = polygon.len();
                    let vtx = |s: &GridSample| sample_vtx(&domain, s);
                    let all_snapped = polygon.iter().all(|s| s.sign.is_zero());
                    if let (true, CellClass::Uniform(a), CellClass::Uniform(b)) =
                        (all_snapped, my_class, other_class)
                        && a != b
                    {
                        // Split the bipyramid at the face, through a point on the surface.
                        let centroid = polygon.iter().map(|s| s.position).sum::<DVec3>() / n as f64;
                        let on_surface = boundary.closest(centroid).point;
                        let reference = polygon
                            .iter()
                            .map(|s| domain.position(s.key))
                            .sum::<DVec3>()
                            / n as f64;
                        let id = NEW | out.new_vertices.len() as u32;
                        out.new_vertices.push(on_surface);
                        let f = Vtx {
                            id,
                            at: on_surface,
                            reference,
                        };
                        for k in 0..n {
                            let (p, q) = (vtx(&polygon[k]), vtx(&polygon[(k + 1) % n]));
                            push_tet(&mut out.tets, [p, q, f, apex_for(side)], region_of(a));
                            push_tet(&mut out.tets, [p, q, f, other], region_of(b));
                        }
                        continue;
                    }
                    let mut regions: SmallVec<[Option<Region>; 8]> = SmallVec::new();
                    for k in 0..n {
                        let (a, b) = (&polygon[k], &polygon[(k + 1) % n]);
                        regions.push(match (a.sign, b.sign) {
                            (Sign::OnBoundary, Sign::OnBoundary) => match (my_class, other_class) {
                                (CellClass::Uniform(s), _) | (_, CellClass::Uniform(s)) => {
                                    Some(region_of(s))
                                }
                                _ => {
                                    let centroid =
                                        (a.position + b.position + me.at + other.at) * 0.25;
                                    Some(if boundary.is_inside(centroid) {
                                        Region::Interior
                                    } else {
                                        Region::Exterior
                                    })
                                }
                            },
                            (Sign::OnBoundary, s) | (s, Sign::OnBoundary) => Some(region_of(s)),
                            (s, t) if s == t => Some(region_of(s)),
                            _ => {
                                out.sign_change_edges
                                    .push((a.key.min(b.key), a.key.max(b.key)));
                                None
                            }
                        });
                    }
                    // A surface segment (both ends snapped) between two boundary cells gives a
                    // tet with four points on the surface, flat on a plane: on a face whose
                    // other segments have one region it takes that region, so that the split
                    // below can lift it.
                    let snapped =
                        |k: usize| polygon[k].sign.is_zero() && polygon[(k + 1) % n].sign.is_zero();
                    let mut others = (0..n).filter(|&k| !snapped(k)).map(|k| regions[k]);
                    if let Some(Some(region)) = others.next()
                        && others.all(|r| r == Some(region))
                    {
                        for k in (0..n).filter(|&k| snapped(k)) {
                            regions[k] = Some(region);
                        }
                    }
                    let apex = apex_for(side);
                    let segment = |k: usize| (vtx(&polygon[k]), vtx(&polygon[(k + 1) % n]));
                    let whole = |k: usize| {
                        let (p, q) = segment(k);
                        [p, q, apex, other]
                    };
                    if let Some(region) = regions[0]
                        && regions.iter().all(|&r| r == Some(region))
                    {
                        let corners: SmallVec<[Vtx; 8]> = polygon.iter().map(vtx).collect();
                        let id = NEW | out.new_vertices.len() as u32;
                        let (tets, split) = one_region_face(&corners, side.axis, apex, other, id);
                        out.new_vertices.extend(split);
                        for t in tets {
                            push_tet(&mut out.tets, t, region);
                        }
                        continue;
                    }
                    let corners: SmallVec<[Vtx; 8]> = polygon.iter().map(vtx).collect();
                    let pair = (apex.id.min(other.id), apex.id.max(other.id));
                    let split = accepted.get(&pair).copied();
                    // The rings of the face's sign-change segments with the points of the
                    // splits kept so far (numbered apart: only the new one's place matters).
                    let rings = || {
                        (0..n)
                            .filter(|&k| regions[k].is_none())
                            .map(|k| {
                                let (a, b) = (polygon[k].key, polygon[(k + 1) % n].key);
                                let mut ring = sign_change_ring(
                                    &grid,
                                    index,
                                    &domain,
                                    world,
                                    a.min(b),
                                    a.max(b),
                                )?;
                                ring.add_splits(|p| accepted.get(&p).map(|&at| (u32::MAX, at)));
                                Some(ring)
                            })
                            .collect()
                    };
                    match (planning, split) {
                        (true, None) => {
                            if let Some((gain, f)) = mixed_face_split(
                                &corners,
                                &regions,
                                (side.axis, apex, other),
                                rings,
                                &*boundary,
                            ) {
                                let edges = (0..n)
                                    .filter(|&k| regions[k].is_none())
                                    .map(|k| {
                                        let (a, b) = (polygon[k].key, polygon[(k + 1) % n].key);
                                        (a.min(b), a.max(b))
                                    })
                                    .collect();
                                out.candidates.push(Candidate {
                                    gain,
                                    pair,
                                    at: f,
                                    edges,
                                });
                            }
                        }
                        (false, Some(f)) => {
                            let id = NEW | out.new_vertices.len() as u32;
                            out.new_vertices.push(f);
                            out.surface_splits.push((pair, id));
                            for (t, region) in
                                mixed_face_tets(&corners, &regions, apex, other, id, f)
                            {
                                push_tet(&mut out.tets, t, region);
                            }
                            continue;
                        }
                        _ => {}
                    }
                    for (k, region) in regions.iter().enumerate() {
                        if let Some(region) = region {
                            push_tet(&mut out.tets, whole(k), *region);
                        }
                    }
                }
                if let Some(x) = extra {
                    push_fillers(&mut out.tets, &grid, &domain, cell.key, me, x, extra_mask);
                }
                out
            };
        let boundary_cells: Vec<_> = cells
            .iter()
            .filter(|(cell, _, _)| class_of(cell.key) == CellClass::Boundary)
            .collect();
        let mut accepted = rustc_hash::FxHashMap::default();
        for _ in 0..SPLIT_ROUNDS {
            let candidates: Vec<Candidate> = boundary_cells
                .par_iter()
                .flat_map_iter(|c| per_cell(c, true, &accepted).candidates)
                .collect();
            if candidates.is_empty() {
                break;
            }
            accepted.extend(kept_splits(candidates));
        }
        let outputs: CellOutput = cells
            .par_iter()
            .map(|c| per_cell(c, false, &accepted))
            .fold(CellOutput::default, CellOutput::append)
            .reduce(CellOutput::default, CellOutput::append);
        let CellOutput {
            mut tets,
            new_vertices,
            sign_change_edges: mut edges,
            surface_splits,
            ..
        } = outputs;
        // Number the new vertices after the existing ones.
        tets.par_iter_mut().for_each(|(t, _)| {
            for v in t {
                if *v & NEW != 0 {
                    *v = first_new + (*v & !NEW);
                }
            }
        });
        edges.par_sort_unstable();
        edges.dedup();
        let splits: rustc_hash::FxHashMap<(u32, u32), (u32, DVec3)> = surface_splits
            .iter()
            .map(|&(pair, id)| {
                let local = id & !NEW;
                (pair, (first_new + local, new_vertices[local as usize]))
            })
            .collect();
        let pyramids: Vec<([u32; 4], Region)> = edges
            .par_iter()
            .flat_map_iter(|&(a, b)| sign_change_tets(&grid, index, &domain, world, &splits, a, b))
            .collect();
        tets.extend(pyramids);
        (tets, new_vertices)
    };
    let count = world.resource::<VertexCount>().0 as usize;
    let mut vertices = vec![DVec3::ZERO; count];
    let mut query = world.query::<(&VertexId, &Position)>();
    for (id, position) in query.iter(world) {
        vertices[id.0 as usize] = position.0;
    }
    vertices.extend(new_vertices);
    // Tets outside the range, flat ones first of all (four points on a facet), lose an edge
    // where the pyramids over its ring are better.
    for _ in 0..edge_removal::ROUNDS {
        if edge_removal::remove_edges(&mut tets, &vertices, &*boundary, &domain) == 0 {
            break;
        }
    }
    world.resource_mut::<VertexCount>().0 = vertices.len() as u32;
    tets.par_sort_unstable_by_key(|t| t.0);
    // The regions first, then the elements in the tets' own buffer: one copy of the list.
    let regions: Vec<Region> = tets.iter().map(|t| t.1).collect();
    let mut elements: Vec<[u32; 4]> = tets.into_iter().map(|t| t.0).collect();
    elements.shrink_to_fit();
    world.insert_resource(MeshOutput(TetMesh {
        vertices,
        elements,
        regions,
        ..Default::default()
    }));
    Ok(())
}

/// The filler tets (m, m', e) of a cell whose sides in `mask` are coned to its extra minimizer
/// m': one per boundary segment e between a side in the mask and one outside it (see
/// [`filler`]). The stage that chose the mask only takes sides whose segments all have one
/// region.
fn push_fillers(
    out: &mut Vec<([u32; 4], Region)>,
    grid: &GridView,
    domain: &Domain,
    key: CellKey,
    m: Vtx,
    extra: Vtx,
    mask: u32,
) {
    for side in Side::ALL.into_iter().filter(|s| mask >> s.index() & 1 == 1) {
        let polygon = face_polygon(key, side, |k| grid.contains(k));
        for k in 0..polygon.len() {
            let (a, b) = (polygon[k], polygon[(k + 1) % polygon.len()]);
            if mask >> side_across_segment(key, side, a, b).index() & 1 == 1 {
                continue;
            }
            let (a, b) = (grid.get(a).unwrap(), grid.get(b).unwrap());
            let sign = if a.sign.is_zero() { b.sign } else { a.sign };
            let tet = filler(
                domain,
                key,
                side,
                m,
                extra,
                sample_vtx(domain, &a),
                sample_vtx(domain, &b),
            );
            push_tet(out, tet, region_of(sign));
        }
    }
}

/// The tet from an end of a sign-change edge to a base triangle (ring indices in
/// counter-clockwise order around the edge's axis), positively ordered: combinatorially, since
/// on the unadjusted grid a coarse cell's centre can lie level with the end of a half edge and
/// the reference tet is then flat.
fn pyramid_tet(base: &[Vtx], t: [usize; 3], end: Vtx, high: bool) -> [Vtx; 4] {
    if high {
        [base[t[0]], base[t[1]], base[t[2]], end]
    } else {
        [base[t[1]], base[t[0]], base[t[2]], end]
    }
}

/// The ring of minimizers around a sign-change edge, counter-clockwise around the edge's axis,
/// and its two ends: the vertex, its region, and whether a base triangle faces it.
pub(crate) struct Ring {
    pub(super) base: SmallVec<[Vtx; 8]>,
    pub(super) ends: [(Vtx, Region, bool); 2],
}

/// The ring of the sign-change edge (a, b); `None` on the root box or for a ring that is not
/// of 3 or 4 cells.
fn sign_change_ring(
    grid: &GridView,
    index: &CellIndex,
    domain: &Domain,
    world: &World,
    a: GridKey,
    b: GridKey,
) -> Option<Ring> {
    let (axis, quadrants) = edge_quadrants(a, b)?;
    let (sa, sb) = (grid.get(a)?, grid.get(b)?);
    // The edge is a finest edge: its length gives the level of the smallest cells around it.
    let length = a
        .coords()
        .iter()
        .zip(b.coords())
        .map(|(x, y)| x.abs_diff(y))
        .max()
        .unwrap_or(1);
    let level_hint = crate::components::keys::MAX_DEPTH - length.trailing_zeros() as u8;
    let mut ring: SmallVec<[(CellKey, Entity); 4]> = SmallVec::new();
    for q in quadrants {
        let leaf = index.leaf_at(q, level_hint)?;
        if ring.last().map(|l| l.0) != Some(leaf.0) {
            ring.push(leaf);
        }
    }
    if ring.len() > 1 && ring[0].0 == ring[ring.len() - 1].0 {
        ring.pop();
    }
    if !(3..=4).contains(&ring.len()) {
        return None;
    }
    let base = ring
        .iter()
        .map(|&(key, e)| {
            let m = world.get::<CellMinimizers>(e).unwrap().primary;
            let entity = world.entity(m);
            Vtx {
                id: entity.get::<VertexId>().unwrap().0,
                at: entity.get::<Position>().unwrap().0,
                reference: domain.cell_center(key),
            }
        })
        .collect();
    // The ring runs counter-clockwise around +axis, so a base triangle (i < j < k) faces the
    // end with the larger coordinate.
    let b_is_high = b.coords()[axis] > a.coords()[axis];
    Some(Ring {
        base,
        ends: [
            (sample_vtx(domain, &sa), region_of(sa.sign), !b_is_high),
            (sample_vtx(domain, &sb), region_of(sb.sign), b_is_high),
        ],
    })
}

impl Ring {
    /// Inserts `f` between the consecutive minimizers `m` and `n` (a point on the face they
    /// share, split by [`mixed_face_split`]); false, and unchanged, when they are not
    /// consecutive.
    fn insert(&mut self, m: u32, n: u32, f: Vtx) -> bool {
        let len = self.base.len();
        let at = (0..len).find(|&i| {
            let (p, q) = (self.base[i].id, self.base[(i + 1) % len].id);
            (p, q) == (m, n) || (p, q) == (n, m)
        });
        if let Some(i) = at {
            self.base.insert(i + 1, f);
        }
        at.is_some()
    }

    /// The pyramid tets from both ends over the base triangles.
    pub(super) fn tets<'a>(
        &'a self,
        triangles: &'a [[usize; 3]],
    ) -> impl Iterator<Item = [Vtx; 4]> + 'a {
        triangles.iter().flat_map(move |t| {
            self.ends
                .iter()
                .map(move |(p, _, hi)| pyramid_tet(&self.base, *t, *p, *hi))
        })
    }

    /// Inserts the points of split faces between the minimizers of those faces; `split` gives
    /// the point (id, position) of a pair of minimizers (smaller id first).
    fn add_splits(&mut self, split: impl Fn((u32, u32)) -> Option<(u32, DVec3)>) {
        let n = self.base.len();
        let pairs: SmallVec<[(u32, u32); 4]> = (0..n)
            .map(|i| (self.base[i].id, self.base[(i + 1) % n].id))
            .collect();
        for (m, k) in pairs {
            if let Some((id, at)) = split((m.min(k), m.max(k))) {
                let reference = at;
                self.insert(m, k, Vtx { id, at, reference });
            }
        }
    }

    /// The base triangulated as the fan from one of its corners, the one whose tets from both
    /// ends have the best worst score (for four minimizers: the better diagonal), with that
    /// score.
    pub(super) fn best_fan(&self) -> (SmallVec<[[usize; 3]; 6]>, f64) {
        let n = self.base.len();
        let fan = |root: usize| -> SmallVec<[[usize; 3]; 6]> {
            (1..n - 1)
                .map(|i| [root, (root + i) % n, (root + i + 1) % n])
                .collect()
        };
        let score = |triangles: &[[usize; 3]]| {
            triangles
                .iter()
                .flat_map(|t| self.ends.iter().map(move |(p, _, hi)| (t, p, hi)))
                .map(|(t, p, &hi)| {
                    let v = pyramid_tet(&self.base, *t, *p, hi);
                    dihedral_score(v[0].at, v[1].at, v[2].at, v[3].at)
                })
                .fold(f64::INFINITY, f64::min)
        };
        let roots = if n == 3 { 1 } else { n };
        (0..roots)
            .map(|r| {
                let t = fan(r);
                let s = score(&t);
                (t, s)
            })
            .reduce(|best, next| if next.1 > best.1 { next } else { best })
            .unwrap()
    }
}

/// The pyramids (or single tets) from both ends of a sign-change edge to the ring of
/// minimizers around it (with the points of split faces around the edge inserted, keyed by
/// the pair of minimizers whose face they split), the base triangulated as [`Ring::best_fan`].
fn sign_change_tets(
    grid: &GridView,
    index: &CellIndex,
    domain: &Domain,
    world: &World,
    splits: &rustc_hash::FxHashMap<(u32, u32), (u32, DVec3)>,
    a: GridKey,
    b: GridKey,
) -> SmallVec<[([u32; 4], Region); 4]> {
    let mut out = SmallVec::new();
    let Some(mut ring) = sign_change_ring(grid, index, domain, world, a, b) else {
        return out;
    };
    ring.add_splits(|pair| splits.get(&pair).copied());
    let (triangles, _) = ring.best_fan();
    for (p, region, high) in ring.ends {
        for t in &triangles {
            out.push((pyramid_tet(&ring.base, *t, p, high).map(|x| x.id), region));
        }
    }
    out
}
