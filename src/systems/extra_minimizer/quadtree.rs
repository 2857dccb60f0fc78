//! Extra-minimizer stage (2D, paper §3.3 and Fig. 5): where a boundary cell's minimizer lies
//! farther than a quarter of the cell's side from its centre, a second minimizer m' near the
//! centre may take over a run of the cell's edges.
//!
//! The rule read literally (m' at the centre, every inner edge picks the better of m, m')
//! inverts triangles (docs/method.md §2b). Here the choice is scored as a whole: m' takes a
//! contiguous run F of edges that lie on one side of the curve (an edge with both ends on the
//! curve may join when its triangle with m' falls on that side), the gaps at both ends of F are
//! closed by the filler triangles (m, m', v), and a choice is kept only when every triangle of
//! the cell stays positive and the cell's sorted angle scores improve (leximin). m' is tried at
//! the centre and at points inside the circle of radius side/4 around it.
//!
//! The same search repairs a boundary cell whose minimizer does not see every edge coned to it
//! (the minimize stage leaves such cells to this stage): there any choice that makes every
//! triangle positive beats m alone; a cell that cannot be repaired is refined on the next run.

use bevy_ecs::prelude::*;
use glam::DVec3;
use rayon::prelude::*;
use smallvec::SmallVec;

use crate::components::{CellMinimizers, Minimizer, Position, Sign};
use crate::resources::{Domain, RefineRequests};

use crate::geometry::angles::orient2;
use crate::systems::GridSample;
use crate::systems::adjust::GridTable;
use crate::systems::connect::quadtree::split_partner;
use crate::systems::minimize::CellClass;
use crate::systems::minimize::quadtree::{QuadCells, in_fan_kernel, is_sign_change};
use crate::systems::quality::quadtree::{ScoreFloor, fast_score_2d};

use super::{better, clear_extra_sides, score_floor, spawn_extra_minimizers};

/// What a polygon edge is to the extra minimizer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum EdgeKind {
    /// Its triangles belong to this side.
    Side(Sign),
    /// Both ends on the curve: its triangle's region is the side its centroid falls on.
    Wild,
    /// A sign-change edge: never coned, ends every run.
    Break,
}

fn edge_kind(a: &GridSample, b: &GridSample) -> EdgeKind {
    match (a.sign, b.sign) {
        (Sign::OnBoundary, Sign::OnBoundary) => EdgeKind::Wild,
        (Sign::OnBoundary, s) | (s, Sign::OnBoundary) => EdgeKind::Side(s),
        (s, t) if s == t => EdgeKind::Side(s),
        _ => EdgeKind::Break,
    }
}

/// Which triangles [`for_cell_triangles`] visits: those with apex m outside the mask (the same
/// for every position of the extra minimizer), the others (fillers and the fan of the masked
/// edges), or all.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Part {
    Fixed,
    Moving,
    All,
}

/// Calls `visit` with the fan and filler triangles of the cell (the `part` of them) when the
/// edges in `mask` use `extra`; stops when `visit` returns false. A cone over an edge with one
/// end snapped is split with the apex across (`across[k]`, the neighbour's minimizer) where
/// connect would split it ([`split_partner`]).
#[inline]
fn for_cell_triangles(
    samples: &[GridSample],
    m: DVec3,
    extra: DVec3,
    mask: u32,
    part: Part,
    across: &[Option<DVec3>],
    mut visit: impl FnMut(DVec3, DVec3, DVec3) -> bool,
) {
    let n = samples.len();
    let moving = part != Part::Fixed;
    let fixed = part != Part::Moving;
    for k in 0..n {
        let (a, b) = (&samples[k], &samples[(k + 1) % n]);
        let prev_in = mask >> ((k + n - 1) % n) & 1 == 1;
        let this_in = mask >> k & 1 == 1;
        // A minimizer on a polygon vertex (a snapped point) has no triangles at that vertex:
        // connect drops them (a repeated vertex).
        if this_in != prev_in && moving && a.position != m {
            // Filler at vertex a between the edge before it and this edge.
            let go_on = if this_in {
                visit(a.position, extra, m)
            } else {
                visit(a.position, m, extra)
            };
            if !go_on {
                return;
            }
        }
        let is_sign_change = !a.sign.is_zero() && !b.sign.is_zero() && a.sign != b.sign;
        let apex = if this_in { extra } else { m };
        if !is_sign_change
            && (if this_in { moving } else { fixed })
            && a.position != apex
            && b.position != apex
        {
            let go_on = match split_partner(a, b, apex, across.get(k).copied().flatten()) {
                Some(o) => visit(a.position, o, apex) && visit(b.position, apex, o),
                None => visit(a.position, b.position, apex),
            };
            if !go_on {
                return;
            }
        }
    }
}

/// Sorted angle scores of every fan and filler triangle of the cell when edges in `mask` use
/// `extra`.
fn cell_scores(
    samples: &[GridSample],
    m: DVec3,
    extra: DVec3,
    mask: u32,
    across: &[Option<DVec3>],
) -> SmallVec<[f64; 12]> {
    let mut scores = SmallVec::new();
    for_cell_triangles(samples, m, extra, mask, Part::All, across, |a, b, c| {
        scores.push(fast_score_2d(a, b, c));
        true
    });
    scores.sort_unstable_by(f64::total_cmp);
    scores
}

/// The scores of the cell's fan and fillers when an extra minimizer at `extra` would take the
/// edges of one side (for each side whose edges form one contiguous run), without the
/// triangles across sign-change edges. The minimize stage scores its candidates with these:
/// the next stage may take those edges from a lopsided minimizer, so the edges need not pull
/// the minimizer towards them (measured: 3.4° on the ellipse at 1e-5, a minimizer pulled next
/// to a snapped point by the fan of the far side, which the extra minimizer then took anyway).
pub(crate) fn one_side_scores(
    samples: &[GridSample],
    m: DVec3,
    extra: DVec3,
    across: &[Option<DVec3>],
) -> SmallVec<[SmallVec<[f64; 12]>; 2]> {
    one_side_masks(samples)
        .into_iter()
        .map(|mask| cell_scores(samples, m, extra, mask, across))
        .collect()
}

/// Does some choice of [`one_side_scores`] have every fan and filler triangle (the triangles
/// across sign-change edges aside) scoring what `keeps` accepts? Stops at the first triangle a
/// choice fails on.
pub(crate) fn one_side_keeps(
    samples: &[GridSample],
    m: DVec3,
    extra: DVec3,
    across: &[Option<DVec3>],
    keeps: impl Fn(f64) -> bool,
) -> bool {
    one_side_masks(samples).into_iter().any(|mask| {
        let mut kept = true;
        for_cell_triangles(samples, m, extra, mask, Part::All, across, |a, b, c| {
            kept = keeps(fast_score_2d(a, b, c));
            kept
        });
        kept
    })
}

/// The edge masks of [`one_side_scores`]: for each side whose edges form one contiguous run.
fn one_side_masks(samples: &[GridSample]) -> SmallVec<[u32; 2]> {
    let n = samples.len();
    let kinds: SmallVec<[EdgeKind; 8]> = (0..n)
        .map(|k| edge_kind(&samples[k], &samples[(k + 1) % n]))
        .collect();
    // The sides present: inside and outside, or the materials of touching polygons.
    let mut sides: SmallVec<[Sign; 4]> = SmallVec::from_slice(&[Sign::Inside, Sign::Outside]);
    for kind in &kinds {
        if let EdgeKind::Side(s @ Sign::Material(_)) = kind
            && !sides.contains(s)
        {
            sides.push(*s);
        }
    }
    sides
        .into_iter()
        .filter_map(|side| {
            let mask = (0..n)
                .filter(|&k| kinds[k] == EdgeKind::Side(side))
                .fold(0u32, |acc, k| acc | 1 << k);
            let ends = (0..n)
                .filter(|&k| (mask >> k & 1) != (mask >> ((k + n - 1) % n) & 1))
                .count();
            (ends == 2).then_some(mask)
        })
        .collect()
}

/// A maximal run of polygon edges on one side of the curve, with that side.
type Run = (SmallVec<[usize; 8]>, Option<Sign>);

/// The best (extra position, edge mask) for a lopsided boundary cell, if it beats m alone.
/// Edges with both ends on the curve stay with m (see [`choose_extra_with`]).
pub fn choose_extra(
    samples: &[GridSample],
    m: DVec3,
    center: DVec3,
    size: f64,
) -> Option<(DVec3, u32)> {
    choose_extra_with(samples, m, center, size, None, &[])
}

/// [`choose_extra`] where the extra minimizer may also take an edge with both ends on the curve
/// when `label` (the curve's material label, [`Sign::label`]) puts its triangle on the side
/// of the run it joins.
pub fn choose_extra_with(
    samples: &[GridSample],
    m: DVec3,
    center: DVec3,
    size: f64,
    label: Option<&(dyn Fn(DVec3) -> u32 + Sync)>,
    across: &[Option<DVec3>],
) -> Option<(DVec3, u32)> {
    let n = samples.len();
    let kinds: SmallVec<[EdgeKind; 8]> = (0..n)
        .map(|k| edge_kind(&samples[k], &samples[(k + 1) % n]))
        .collect();
    let start = (0..n).find(|&k| kinds[k] != kinds[(k + n - 1) % n])?;
    // Maximal runs of edges on one side, in cyclic order starting at a run boundary; an edge
    // with both ends on the curve joins the runs on both sides of it, and the extra minimizer
    // may take it only where its triangle falls on the run's side.
    let mut runs: SmallVec<[Run; 4]> = SmallVec::new();
    let mut open = false;
    for step in 0..n {
        let k = (start + step) % n;
        match kinds[k] {
            EdgeKind::Break => open = false,
            EdgeKind::Wild if open => runs.last_mut().unwrap().0.push(k),
            EdgeKind::Wild => {
                runs.push((SmallVec::from_slice(&[k]), None));
                open = true;
            }
            EdgeKind::Side(s) if open && runs.last().unwrap().1.is_none_or(|t| t == s) => {
                let run = runs.last_mut().unwrap();
                run.0.push(k);
                run.1 = Some(s);
            }
            EdgeKind::Side(s) => {
                // Edges on the curve just before may belong to this run as well.
                let mut run: SmallVec<[usize; 8]> = SmallVec::new();
                if open {
                    let last = &runs.last().unwrap().0;
                    let wild = last
                        .iter()
                        .rev()
                        .take_while(|&&j| kinds[j] == EdgeKind::Wild)
                        .count();
                    run.extend_from_slice(&last[last.len() - wild..]);
                }
                run.push(k);
                runs.push((run, Some(s)));
                open = true;
            }
        }
    }
    // The centre and two rings of eight points around it.
    const H: f64 = std::f64::consts::FRAC_1_SQRT_2;
    const DIRECTIONS: [(f64, f64); 8] = [
        (1.0, 0.0),
        (H, H),
        (0.0, 1.0),
        (-H, H),
        (-1.0, 0.0),
        (-H, -H),
        (0.0, -1.0),
        (H, -H),
    ];
    let mut candidates: SmallVec<[DVec3; 17]> = SmallVec::from_slice(&[center]);
    for ring in [0.125, 0.22] {
        for (x, y) in DIRECTIONS {
            candidates.push(center + DVec3::new(x, y, 0.0) * (ring * size));
        }
    }
    let baseline = cell_scores(samples, m, m, 0, across);
    let mut test = (f64::NAN, ScoreFloor::new(-180.0));
    let mut best: Option<(SmallVec<[f64; 12]>, DVec3, u32)> = None;
    for (run, side) in &runs {
        let Some(side) = *side else { continue };
        for first in 0..run.len() {
            for last in first..run.len() {
                let mask = run[first..=last].iter().fold(0u32, |acc, &k| acc | 1 << k);
                let wild: SmallVec<[usize; 8]> = run[first..=last]
                    .iter()
                    .copied()
                    .filter(|&k| kinds[k] == EdgeKind::Wild)
                    .collect();
                // The triangles the extra minimizer's position does not change, scored once.
                let mut fixed: SmallVec<[f64; 12]> = SmallVec::new();
                for_cell_triangles(samples, m, m, mask, Part::Fixed, across, |a, b, c| {
                    fixed.push(fast_score_2d(a, b, c));
                    true
                });
                let fixed_worst = fixed.iter().copied().fold(f64::INFINITY, f64::min);
                for &extra in &candidates {
                    let reference = best.as_ref().map_or(&baseline, |b| &b.0);
                    let floor = score_floor(reference);
                    if fixed_worst < floor {
                        break;
                    }
                    if test.0 != floor {
                        test = (floor, ScoreFloor::new(floor));
                    }
                    let test = &test.1;
                    let mut passes = true;
                    for_cell_triangles(samples, m, extra, mask, Part::Moving, across, |a, b, c| {
                        passes = test.passes(a, b, c);
                        passes
                    });
                    if !passes {
                        continue;
                    }
                    let on_side = |k: usize| {
                        let (a, b) = (samples[k].position, samples[(k + 1) % n].position);
                        label.is_some_and(|label| label((a + b + extra) / 3.0) == side.label())
                    };
                    if !wild.iter().all(|&k| on_side(k)) {
                        continue;
                    }
                    let mut scores = fixed.clone();
                    for_cell_triangles(samples, m, extra, mask, Part::Moving, across, |a, b, c| {
                        scores.push(fast_score_2d(a, b, c));
                        true
                    });
                    scores.sort_unstable_by(f64::total_cmp);
                    if better(&scores, reference) {
                        best = Some((scores, extra, mask));
                    }
                }
            }
        }
    }
    best.map(|(_, extra, mask)| (extra, mask))
}

/// What the stage does with a boundary cell.
enum Outcome {
    /// (cell, its primary minimizer, the extra minimizer's position, the sides it takes).
    Extra(Entity, Entity, DVec3, u32),
    /// The cell's triangles cannot all be made positive: refine it.
    Refine(crate::components::CellKey),
}

/// Adds extra minimizers to the lopsided boundary cells where they improve the angles, and to
/// the boundary cells whose minimizer does not see every edge coned to it (the minimize stage
/// leaves those when extra minimizers are on), where they make every triangle positive; such a
/// cell that cannot be repaired is refined on the next run.
pub fn extra_minimizers_quadtree(world: &mut World) -> Result {
    if !clear_extra_sides(world) {
        return Ok(());
    }
    QuadCells::refresh(world);
    let domain = *world.resource::<Domain>();
    let curve = world.resource::<crate::resources::CurveInput>().0.clone();
    let label = |p: DVec3| curve.label(p.truncate());
    let outcomes: Vec<Outcome> = {
        let world: &World = world;
        let grid = world.resource::<GridTable>();
        let cells = &world.resource::<QuadCells>().cells;
        let primary_of = |e: Entity| {
            let minimizers = world.get::<CellMinimizers>(e)?;
            let primary = world.entity(minimizers.primary);
            Some((
                minimizers.primary,
                primary.get::<Minimizer>()?.on_boundary,
                primary.get::<Position>()?.0,
            ))
        };
        cells
            .par_iter()
            .filter(|c| c.class == CellClass::Boundary)
            .filter_map(|c| {
                let (primary, on_boundary, m) = primary_of(c.entity)?;
                if !on_boundary {
                    return None;
                }
                let samples = c.samples(grid);
                let n = samples.len();
                let fan_positive = in_fan_kernel(&samples, m);
                let center = domain.cell_center(c.key);
                let size = domain.cell_size(c.key);
                if fan_positive && (m - center).length() <= size * 0.25 {
                    return None;
                }
                if !fan_positive {
                    // Repair: the triangles across sign-change edges must be positive already
                    // (an extra minimizer does not change them), the rest must all become so.
                    let across_positive = (0..n).all(|k| {
                        let (a, b) = (&samples[k], &samples[(k + 1) % n]);
                        if !is_sign_change(a, b) {
                            return true;
                        }
                        let Some(other) = c.across(k).and_then(|j| primary_of(cells[j].entity))
                        else {
                            return false;
                        };
                        orient2(a.position, other.2, m) > 0.0
                            && orient2(b.position, m, other.2) > 0.0
                    });
                    if !across_positive {
                        return Some(Outcome::Refine(c.key));
                    }
                }
                let across: SmallVec<[Option<DVec3>; 8]> = (0..n)
                    .map(|k| {
                        c.across(k)
                            .and_then(|j| primary_of(cells[j].entity))
                            .map(|p| p.2)
                    })
                    .collect();
                match choose_extra_with(&samples, m, center, size, Some(&label), &across) {
                    Some((extra, mask)) => Some(Outcome::Extra(c.entity, primary, extra, mask)),
                    None if !fan_positive => Some(Outcome::Refine(c.key)),
                    None => None,
                }
            })
            .collect()
    };
    let mut chosen: Vec<(Entity, Entity, DVec3, u32)> = Vec::new();
    let mut refine = Vec::new();
    for outcome in outcomes {
        match outcome {
            Outcome::Extra(cell, primary, extra, mask) => chosen.push((cell, primary, extra, mask)),
            Outcome::Refine(key) => refine.push(key),
        }
    }
    world.resource_mut::<RefineRequests>().0.extend(refine);
    spawn_extra_minimizers(world, &chosen);
    Ok(())
}
