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
//! adjusted tet's own sign then tells whether the construction kept it valid.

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

use crate::geometry::angles::{dihedral_score, orient3};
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
        let lo = polygon
            .iter()
            .map(|s| s.reference)
            .fold(DVec3::INFINITY, DVec3::min);
        let hi = polygon
            .iter()
            .map(|s| s.reference)
            .fold(DVec3::NEG_INFINITY, DVec3::max);
        let (from, to) = (apex.at[axis], other.at[axis]);
        let plane = reference[axis];
        let crossing = if (from - plane) * (to - plane) < 0.0 {
            let t = (plane - from) / (to - from);
            let margin = (hi - lo) * 0.15;
            let mut x = (apex.at + (other.at - apex.at) * t).clamp(lo + margin, hi - margin);
            x[axis] = plane;
            x
        } else {
            reference
        };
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
        if let Some((_, at)) = best {
            return (split(at).collect(), Some(at));
        }
    }
    ((0..n).map(whole).collect(), None)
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
}

impl CellOutput {
    /// `self` followed by `next` (cells in order): the per-cell lists go into one as they are
    /// made instead of all being kept until a merged copy exists beside them.
    fn append(mut self, next: CellOutput) -> CellOutput {
        if self.tets.is_empty() && self.new_vertices.is_empty() && self.sign_change_edges.is_empty()
        {
            return next;
        }
        let shift = self.new_vertices.len() as u32;
        self.tets.extend(
            next.tets
                .iter()
                .map(|&(t, r)| (t.map(|v| if v & NEW != 0 { v + shift } else { v }), r)),
        );
        self.new_vertices.extend_from_slice(&next.new_vertices);
        self.sign_change_edges
            .extend_from_slice(&next.sign_change_edges);
        self
    }
}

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
        let outputs: CellOutput = cells
            .par_iter()
            .map(|&(cell, minimizers, extra_sides)| {
                let mut out = CellOutput {
                    tets: Vec::new(),
                    new_vertices: Vec::new(),
                    sign_change_edges: Vec::new(),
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
            })
            .fold(CellOutput::default, CellOutput::append)
            .reduce(CellOutput::default, CellOutput::append);
        let CellOutput {
            mut tets,
            new_vertices,
            sign_change_edges: mut edges,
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
        let pyramids: Vec<([u32; 4], Region)> = edges
            .par_iter()
            .flat_map_iter(|&(a, b)| sign_change_tets(&grid, index, &domain, world, a, b))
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

/// The pyramids (or single tets) from both ends of a sign-change edge to the ring of
/// minimizers around it, split on the diagonal with the best dihedral angles.
fn sign_change_tets(
    grid: &GridView,
    index: &CellIndex,
    domain: &Domain,
    world: &World,
    a: GridKey,
    b: GridKey,
) -> SmallVec<[([u32; 4], Region); 4]> {
    let mut out = SmallVec::new();
    let Some((axis, quadrants)) = edge_quadrants(a, b) else {
        return out;
    };
    let (sa, sb) = (grid.get(a).unwrap(), grid.get(b).unwrap());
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
        let Some(leaf) = index.leaf_at(q, level_hint) else {
            return out;
        };
        if ring.last().map(|l| l.0) != Some(leaf.0) {
            ring.push(leaf);
        }
    }
    if ring.len() > 1 && ring[0].0 == ring[ring.len() - 1].0 {
        ring.pop();
    }
    let base: SmallVec<[Vtx; 4]> = ring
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
    let apex = |s: &GridSample| sample_vtx(domain, s);
    // The ring runs counter-clockwise around +axis, so a base triangle (i < j < k) faces the
    // end with the larger coordinate.
    let b_is_high = b.coords()[axis] > a.coords()[axis];
    let ends = [
        (apex(&sa), region_of(sa.sign), !b_is_high),
        (apex(&sb), region_of(sb.sign), b_is_high),
    ];
    let triangles: SmallVec<[[usize; 3]; 2]> = match base.len() {
        3 => SmallVec::from_slice(&[[0, 1, 2]]),
        4 => {
            let options = [[[0, 1, 2], [0, 2, 3]], [[1, 2, 3], [1, 3, 0]]];
            let score = |option: &[[usize; 3]; 2]| {
                option
                    .iter()
                    .flat_map(|t| ends.iter().map(move |(p, _, hi)| (t, p, hi)))
                    .map(|(t, p, &hi)| {
                        let v = pyramid_tet(&base, *t, *p, hi);
                        dihedral_score(v[0].at, v[1].at, v[2].at, v[3].at)
                    })
                    .fold(f64::INFINITY, f64::min)
            };
            let best = if score(&options[0]) >= score(&options[1]) {
                options[0]
            } else {
                options[1]
            };
            SmallVec::from_slice(&best)
        }
        _ => return out,
    };
    for (p, region, high) in ends {
        for t in &triangles {
            out.push((pyramid_tet(&base, *t, p, high).map(|x| x.id), region));
        }
    }
    out
}
