//! Extra-minimizer stage (3D, paper §4, docs/method.md §2): where a boundary cell's minimizer m lies
//! farther than a quarter of the cell's side from its centre, a second minimizer m' inside the
//! sphere of that radius around the centre may take over a set F of the cell's sides. The cones
//! over F then start at m', and every boundary segment e of F adds the filler tet (m, m', e).
//!
//! The choice is scored as a whole, as in 2D (docs/method.md §2a: unscored fillers were the
//! inversions of the literal rule): every tet that F and m' change (the cones over the sides
//! that may switch and the fillers) is scored, and a choice is kept only when the sorted
//! scores beat m alone (leximin), which keeps every one of them positive. m' is tried at the
//! centre and at points on two spheres around it.
//!
//! A side may switch only when the cone tets on it stay in one region and their other apex is
//! fixed: every segment of the side has an end off the surface and all those ends have one
//! sign, no sign-change edge lies on it (the pyramids there need m on the surface), and every
//! cell across it keeps its minimizer near its centre (so it never takes an extra minimizer of
//! its own). Cells thus decide independently and in parallel, and the interface between the
//! regions is unchanged.

use bevy_ecs::prelude::*;
use glam::DVec3;
use rayon::prelude::*;
use smallvec::SmallVec;

use crate::components::{Cell, CellKey, CellMinimizers, Minimizer, Position, Sign};
use crate::resources::{CellIndex, Domain};
use crate::systems::extra_minimizer::{
    better, clear_extra_sides, score_floor, spawn_extra_minimizers,
};
use crate::systems::{GridSample, GridView};

use crate::geometry::angles::{dihedral_extremes, range_score};
use crate::systems::connect::octree::{
    Vtx, filler, ghost_point, one_region_face, oriented, sample_vtx,
};
use crate::systems::octree::{Side, across_face, face_centre, face_polygon, side_across_segment};

/// A tet that the choice changes, oriented on the reference grid, with the slot of the
/// vertex that becomes m' (the cell's own apex in a cone tet, m' in a filler).
#[derive(Clone, Copy, Debug)]
struct Changing {
    at: [DVec3; 4],
    slot: usize,
}

impl Changing {
    /// Orients `v` on the reference grid and remembers where vertex `moving` went.
    fn new(v: [Vtx; 4], moving: usize) -> Changing {
        let marked = {
            let mut v = v;
            v[moving].id = u32::MAX;
            oriented(v)
        };
        Changing {
            at: marked.map(|x| x.at),
            slot: marked.iter().position(|x| x.id == u32::MAX).unwrap(),
        }
    }

    /// The smallest and largest dihedral angle with `apex` in the moving slot (`None`:
    /// inverted).
    fn extremes(&self, apex: DVec3) -> Option<(f64, f64)> {
        let mut v = self.at;
        v[self.slot] = apex;
        dihedral_extremes(v[0], v[1], v[2], v[3])
    }
}

/// The smallest and largest dihedral angle of each of some tets (`None`: inverted).
type Extremes = SmallVec<[Option<(f64, f64)>; 16]>;

/// A side of a lopsided cell that m' may take.
#[derive(Debug)]
struct Switchable {
    side: Side,
    sign: Sign,
    /// The polygons coned to the cell's apex over this side, each with its fixed other apex.
    faces: SmallVec<[(SmallVec<[Vtx; 8]>, Vtx); 4]>,
    /// What connect makes over it with m: the baseline that m' must beat.
    with_m: Extremes,
    /// Its boundary segments: the filler each would make, and the other side at the segment.
    fillers: SmallVec<[(Changing, Side); 8]>,
}

/// What the stage needs of a leaf: its key, minimizer, and whether it may take an extra one.
#[derive(Clone, Copy)]
struct Leaf {
    key: CellKey,
    m: DVec3,
    lopsided: bool,
}

/// True when the cell's minimizer lies on the surface farther than a quarter side from the
/// centre: the paper's condition for an extra minimizer.
fn is_lopsided(domain: &Domain, key: CellKey, m: DVec3, on_boundary: bool) -> bool {
    on_boundary && (m - domain.cell_center(key)).length() > domain.cell_size(key) * 0.25
}

/// The side of `cell` that m' may take, with its tets, or `None`.
fn switchable(
    grid: &GridView,
    domain: &Domain,
    leaf_at: &impl Fn([u32; 3], u8) -> Option<Leaf>,
    cell: Leaf,
    side: Side,
) -> Option<Switchable> {
    let key = cell.key;
    let ring: SmallVec<[GridSample; 8]> = face_polygon(key, side, |k| grid.contains(k))
        .iter()
        .map(|&k| grid.get(k))
        .collect::<Option<_>>()?;
    // One region for every segment: an end off the surface, and one sign off it.
    let mut sign = None;
    for k in 0..ring.len() {
        let (a, b) = (ring[k].sign, ring[(k + 1) % ring.len()].sign);
        for s in [a, b].into_iter().filter(|s| !s.is_zero()) {
            if sign.is_some_and(|t| t != s) {
                return None;
            }
            sign = Some(s);
        }
        if a.is_zero() && b.is_zero() {
            return None;
        }
    }
    let sign = sign?;
    let vtx = |s: &GridSample| sample_vtx(domain, s);
    let me = Vtx {
        id: 0,
        at: cell.m,
        reference: domain.cell_center(key),
    };
    // The polygons coned to m over this side, each with its fixed other apex: the side itself
    // (a ghost on the root box, or an equal or coarser neighbour), or the quarters of four
    // finer cells, which meet at the side's centre.
    let apex = |at: DVec3, reference: DVec3| Vtx {
        id: 1,
        at,
        reference,
    };
    let mut polygons: SmallVec<[(SmallVec<[GridSample; 8]>, Vtx); 4]> = SmallVec::new();
    match across_face(key, side) {
        None => {
            let ghost = ghost_point(domain, key, side);
            polygons.push((ring.clone(), apex(ghost, ghost)));
        }
        Some(point) => {
            let neighbour = leaf_at(point, key.level)?;
            if neighbour.key.level <= key.level {
                if neighbour.lopsided {
                    return None;
                }
                let other = apex(neighbour.m, domain.cell_center(neighbour.key));
                polygons.push((ring.clone(), other));
            } else {
                if grid.get(face_centre(key, side))?.sign != sign {
                    return None;
                }
                let half = key.size() / 2;
                let (u, v) = ((side.axis + 1) % 3, (side.axis + 2) % 3);
                for (du, dv) in [(0, 0), (half, 0), (0, half), (half, half)] {
                    let mut p = point;
                    p[u] += du;
                    p[v] += dv;
                    let fine = leaf_at(p, key.level + 1)?;
                    if fine.lopsided || fine.key.level != key.level + 1 {
                        return None;
                    }
                    let quarter = face_polygon(fine.key, side.opposite(), |k| grid.contains(k))
                        .iter()
                        .map(|&k| grid.get(k))
                        .collect::<Option<_>>()?;
                    polygons.push((quarter, apex(fine.m, domain.cell_center(fine.key))));
                }
            }
        }
    }
    let faces: SmallVec<[(SmallVec<[Vtx; 8]>, Vtx); 4]> = polygons
        .iter()
        .map(|(polygon, other)| (polygon.iter().map(vtx).collect(), *other))
        .collect();
    let with_m = connect_extremes(&faces, side, me);
    let fillers = (0..ring.len())
        .map(|k| {
            let (p, q) = (&ring[k], &ring[(k + 1) % ring.len()]);
            let tet = filler(domain, key, side, me, me, vtx(p), vtx(q));
            (
                Changing::new(tet, 1),
                side_across_segment(key, side, p.key, q.key),
            )
        })
        .collect();
    Some(Switchable {
        side,
        sign,
        faces,
        with_m,
        fillers,
    })
}

/// The extremes of the tets connect makes over `faces` of `side` with the cell's apex at
/// `apex` (bipyramids, or face splits where those are outside the range: the same rule,
/// [`one_region_face`]); `None` for an inverted tet.
fn connect_extremes(faces: &[(SmallVec<[Vtx; 8]>, Vtx)], side: Side, apex: Vtx) -> Extremes {
    faces
        .iter()
        .flat_map(|(polygon, other)| one_region_face(polygon, side.axis, apex, *other, 0).0)
        .map(|t| {
            let v = oriented(t);
            dihedral_extremes(v[0].at, v[1].at, v[2].at, v[3].at)
        })
        .collect()
}

/// Candidate positions of m': the centre and two spheres of 14 points (axes and diagonals)
/// inside the sphere of radius side/4.
fn candidates(center: DVec3, size: f64) -> SmallVec<[DVec3; 29]> {
    let mut out = SmallVec::new();
    out.push(center);
    let d = 1.0 / 3f64.sqrt();
    let mut directions: SmallVec<[DVec3; 14]> = SmallVec::new();
    for axis in [DVec3::X, DVec3::Y, DVec3::Z] {
        directions.extend([axis, -axis]);
    }
    for x in [-d, d] {
        for y in [-d, d] {
            for z in [-d, d] {
                directions.push(DVec3::new(x, y, z));
            }
        }
    }
    for radius in [0.12, 0.22] {
        out.extend(directions.iter().map(|&u| center + u * (radius * size)));
    }
    out
}

/// The extremes of the tets that m' at `extra` changes when it takes the sides in `mask`:
/// what connect makes over those sides from m', and the fillers towards the sides that stay
/// with m. `None` for an inverted tet.
fn moving_extremes(
    sides: &[Switchable],
    mask: u32,
    extra: Vtx,
) -> SmallVec<[Option<(f64, f64)>; 32]> {
    sides
        .iter()
        .filter(|s| mask >> s.side.index() & 1 == 1)
        .flat_map(|s| {
            connect_extremes(&s.faces, s.side, extra).into_iter().chain(
                s.fillers
                    .iter()
                    .filter(|(_, other)| mask >> other.index() & 1 == 0)
                    .map(move |(f, _)| f.extremes(extra.at)),
            )
        })
        .collect()
}

/// The best (m', side mask) for a lopsided cell given its switchable sides, if it beats m.
fn choose(sides: &[Switchable], center: DVec3, size: f64) -> Option<(DVec3, u32)> {
    // Each side's tets as connect makes them with m: extremes, and scores.
    let extremes: SmallVec<[Extremes; 6]> = sides.iter().map(|s| s.with_m.clone()).collect();
    let score = |e: &Option<(f64, f64)>| e.map_or(-180.0, |(lo, hi)| range_score(lo, hi));
    let sorted = |mut v: SmallVec<[f64; 64]>| {
        v.sort_unstable_by(f64::total_cmp);
        v
    };
    let baseline = sorted(extremes.iter().flatten().map(score).collect());
    if baseline.first().is_none_or(|&w| w >= 0.0) {
        return None;
    }
    // The changed tets' extreme angles may not get worse at either end.
    let (lowest, highest) =
        extremes
            .iter()
            .flatten()
            .fold((180.0f64, 0.0f64), |(lo, hi), e| match e {
                Some((a, b)) => (lo.min(*a), hi.max(*b)),
                None => (0.0, 180.0),
            });
    // The worst tet stays unless its side switches: every choice must take that side.
    let worst_side = extremes
        .iter()
        .map(|side| side.iter().map(score).fold(f64::INFINITY, f64::min))
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map_or(0, |(i, _)| i);
    let positions = candidates(center, size);
    let mut best: Option<(SmallVec<[f64; 64]>, DVec3, u32)> = None;
    for subset in (1u32..(1 << sides.len())).filter(|s| s >> worst_side & 1 == 1) {
        let taken = |i: usize| subset >> i & 1 == 1;
        let mut signs = (0..sides.len())
            .filter(|&i| taken(i))
            .map(|i| sides[i].sign);
        let first = signs.next().unwrap();
        if signs.any(|s| s != first) {
            continue;
        }
        let mask = (0..sides.len())
            .filter(|&i| taken(i))
            .fold(0u32, |acc, i| acc | 1 << sides[i].side.index());
        // Scores that m' does not change: the cones of the sides that stay with m.
        let fixed: SmallVec<[f64; 64]> = (0..sides.len())
            .filter(|&i| !taken(i))
            .flat_map(|i| extremes[i].iter().map(score))
            .collect();

        let fixed_worst = fixed.iter().copied().fold(f64::INFINITY, f64::min);
        for &extra in &positions {
            let reference = best.as_ref().map_or(&baseline, |b| &b.0);
            let floor = score_floor(reference);
            if fixed_worst < floor {
                break;
            }
            let mut scores = fixed.clone();
            let mut passes = true;
            let apex = Vtx {
                id: 0,
                at: extra,
                reference: center,
            };
            for e in moving_extremes(sides, mask, apex) {
                let Some((lo, hi)) = e else {
                    passes = false;
                    break;
                };
                let score = range_score(lo, hi);
                if score < floor || lo < lowest || hi > highest {
                    passes = false;
                    break;
                }
                scores.push(score);
            }
            if !passes {
                continue;
            }
            let scores = sorted(scores);
            if better(&scores, reference) {
                best = Some((scores, extra, mask));
            }
        }
    }
    best.map(|(_, extra, mask)| (extra, mask))
}

/// Adds extra minimizers to the lopsided boundary cells where they improve the angles.
pub fn extra_minimizers_octree(world: &mut World) -> Result {
    if !clear_extra_sides(world) {
        return Ok(());
    }
    let domain = *world.resource::<Domain>();
    let chosen: Vec<(Entity, Entity, DVec3, u32)> = {
        let world: &World = world;
        let grid = GridView::new(world);
        let index = world.resource::<CellIndex>();
        let leaf_of = |key: CellKey, e: Entity| {
            let minimizers = world.get::<CellMinimizers>(e)?;
            let primary = world.entity(minimizers.primary);
            let m = primary.get::<Position>()?.0;
            let on_boundary = primary.get::<Minimizer>()?.on_boundary;
            Some((
                minimizers.primary,
                Leaf {
                    key,
                    m,
                    lopsided: is_lopsided(&domain, key, m, on_boundary),
                },
            ))
        };
        let leaf_at = |p: [u32; 3], hint: u8| {
            let (key, e) = index.leaf_at(p, hint)?;
            leaf_of(key, e).map(|(_, leaf)| leaf)
        };
        let mut query = world.try_query::<(Entity, &Cell)>().unwrap();
        let cells: Vec<(Entity, CellKey)> = query.iter(world).map(|(e, c)| (e, c.key)).collect();
        cells
            .par_iter()
            .filter_map(|&(entity, key)| {
                let (primary, leaf) = leaf_of(key, entity)?;
                if !leaf.lopsided {
                    return None;
                }
                let sides: SmallVec<[Switchable; 6]> = Side::ALL
                    .into_iter()
                    .filter_map(|side| switchable(&grid, &domain, &leaf_at, leaf, side))
                    .collect();
                if sides.is_empty() {
                    return None;
                }
                let (extra, mask) = choose(&sides, domain.cell_center(key), domain.cell_size(key))?;
                Some((entity, primary, extra, mask))
            })
            .collect()
    };
    spawn_extra_minimizers(world, &chosen);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::components::GridKey;
    use crate::geometry::angles::orient3;

    fn signed_volume(v: [DVec3; 4]) -> f64 {
        (v[1] - v[0]).dot((v[2] - v[0]).cross(v[3] - v[0])) / 6.0
    }

    /// The unit cube's top side (+z) as a switchable side with its four cone tets to the
    /// centre of the cell above, m low in the cell and the fillers towards the four sides.
    fn top_side(m: DVec3) -> Switchable {
        cube_side(
            Side {
                axis: 2,
                positive: true,
            },
            m,
        )
    }

    /// A side of the unit cube as a switchable side, coned to m and to the centre of the
    /// same-size cell across it, with its fillers.
    fn cube_side(side: Side, m: DVec3) -> Switchable {
        let key = CellKey::ROOT.children(3).next().unwrap();
        let domain = Domain {
            dim: 3,
            origin: DVec3::ZERO,
            root_size: 2.0,
        };
        let ring: Vec<(GridKey, Vtx)> = face_polygon(key, side, |_| false)
            .iter()
            .map(|&k| {
                let p = domain.position(k);
                (
                    k,
                    Vtx {
                        id: 10,
                        at: p,
                        reference: p,
                    },
                )
            })
            .collect();
        let me = Vtx {
            id: 0,
            at: m,
            reference: domain.cell_center(key),
        };
        let above = DVec3::splat(0.5) + side.normal();
        let other = Vtx {
            id: 1,
            at: above,
            reference: above,
        };
        let n = ring.len();
        let faces: SmallVec<[(SmallVec<[Vtx; 8]>, Vtx); 4]> =
            SmallVec::from_vec(vec![(ring.iter().map(|r| r.1).collect(), other)]);
        Switchable {
            side,
            sign: Sign::Inside,
            with_m: connect_extremes(&faces, side, me),
            faces,
            fillers: (0..n)
                .map(|k| {
                    let (p, q) = (ring[k], ring[(k + 1) % n]);
                    (
                        Changing::new(filler(&domain, key, side, me, me, p.1, q.1), 1),
                        side_across_segment(key, side, p.0, q.0),
                    )
                })
                .collect(),
        }
    }

    /// The fillers close the gap exactly: the cones from m hold the same signed volume as the
    /// cones from m' plus the fillers, wherever m' is (the orientation is combinatorial).
    #[test]
    fn fillers_close_the_gap_between_the_cones() {
        let m = DVec3::new(0.45, 0.55, 0.08);
        let side = top_side(m);
        let at = |t: &Changing, apex: DVec3| {
            let mut v = t.at;
            v[t.slot] = apex;
            v
        };
        // The bipyramid tets of the side, apex in the moving slot.
        let (ring, other) = &side.faces[0];
        let cones: Vec<Changing> = (0..ring.len())
            .map(|k| {
                let me = Vtx {
                    id: 0,
                    at: m,
                    reference: DVec3::splat(0.5),
                };
                Changing::new([ring[k], ring[(k + 1) % ring.len()], me, *other], 2)
            })
            .collect();
        for extra in candidates(DVec3::splat(0.5), 1.0) {
            let before: f64 = cones.iter().map(|t| signed_volume(t.at)).sum();
            let after: f64 = cones
                .iter()
                .map(|t| signed_volume(at(t, extra)))
                .chain(
                    side.fillers
                        .iter()
                        .map(|(f, _)| signed_volume(at(f, extra))),
                )
                .sum();
            assert!(
                (before - after).abs() < 1e-12,
                "{before} vs {after} at {extra}"
            );
        }
        // And every filler is positive for m' at the centre.
        for (f, _) in &side.fillers {
            let v = at(f, DVec3::splat(0.5));
            assert!(orient3(v[0], v[1], v[2], v[3]) > 0.0);
        }
    }

    #[test]
    fn candidates_stay_inside_the_quarter_sphere() {
        let centre = DVec3::new(1.0, -2.0, 3.0);
        let points = candidates(centre, 0.5);
        assert_eq!(points[0], centre);
        assert!(points.iter().all(|p| (*p - centre).length() < 0.5 * 0.25));
    }

    /// With m in a corner of the cell (the surface cuts that corner off), the bipyramids over
    /// the three far sides are slivers. Connect splits those faces, and the stage scores m
    /// with the split (what connect makes), so it keeps m unless m' beats the split.
    #[test]
    fn lopsided_cell_is_scored_with_the_face_split() {
        let m = DVec3::splat(0.05);
        let sides: Vec<Switchable> = Side::ALL
            .into_iter()
            .filter(|s| s.positive)
            .map(|s| cube_side(s, m))
            .collect();
        let score = |e: &Option<(f64, f64)>| e.map_or(-180.0, |(lo, hi)| range_score(lo, hi));
        let me = Vtx {
            id: 0,
            at: m,
            reference: DVec3::splat(0.5),
        };
        let bipyramids = sides
            .iter()
            .flat_map(|s| {
                let (ring, other) = &s.faces[0];
                (0..ring.len()).map(move |k| {
                    let v = oriented([ring[k], ring[(k + 1) % ring.len()], me, *other]);
                    score(&dihedral_extremes(v[0].at, v[1].at, v[2].at, v[3].at))
                })
            })
            .fold(f64::INFINITY, f64::min);
        let split = sides
            .iter()
            .flat_map(|s| s.with_m.iter().map(score))
            .fold(f64::INFINITY, f64::min);
        assert!(bipyramids < 0.0, "{bipyramids}");
        assert!(
            split > bipyramids && split > -180.0,
            "{split} vs {bipyramids}"
        );
        if let Some((extra, mask)) = choose(&sides, DVec3::splat(0.5), 1.0) {
            let apex = Vtx {
                id: 0,
                at: extra,
                reference: DVec3::splat(0.5),
            };
            let after = moving_extremes(&sides, mask, apex)
                .iter()
                .map(score)
                .fold(f64::INFINITY, f64::min);
            assert!(after > split, "{after} vs {split}");
        }
    }

    /// A cell whose cones are all inside the range keeps its single minimizer.
    #[test]
    fn good_cell_keeps_its_minimizer() {
        let m = DVec3::new(0.5, 0.5, 0.2);
        assert_eq!(choose(&[top_side(m)], DVec3::splat(0.5), 1.0), None);
    }
}
