//! Extra-minimizer stage (2D, paper §3.3 and Fig. 5): where a boundary cell's minimizer lies
//! farther than a quarter of the cell's side from its centre, a second minimizer m' near the
//! centre may take over a run of the cell's edges.
//!
//! The rule read literally (m' at the centre, every inner edge picks the better of m, m')
//! inverts triangles (DESIGN.md §2b). Here the choice is scored as a whole: m' takes a
//! contiguous run F of edges that lie on one side of the curve, the gaps at both ends of F are
//! closed by the filler triangles (m, m', v), and a choice is kept only when every triangle of
//! the cell stays positive and the cell's sorted angle scores improve (leximin). m' is tried at
//! the centre and at points inside the circle of radius side/4 around it.

use bevy_ecs::prelude::*;
use glam::DVec3;
use rayon::prelude::*;
use smallvec::SmallVec;

use crate::components::{Cell, CellMinimizers, ExtraSides, Minimizer, Position, Sign, VertexId};
use crate::resources::{Domain, VertexCount};

use super::minimize::{CellClass, classify, polygon_samples};
use super::{GridSample, GridView, angle_score_2d};

/// The region side of a polygon edge, or `None` for a sign-change edge or an edge with both
/// ends on the curve.
fn edge_side(a: &GridSample, b: &GridSample) -> Option<Sign> {
    match (a.sign, b.sign) {
        (Sign::OnBoundary, Sign::OnBoundary) => None,
        (Sign::OnBoundary, s) | (s, Sign::OnBoundary) => Some(s),
        (s, t) if s == t => Some(s),
        _ => None,
    }
}

/// Angle scores of every fan and filler triangle of the cell when edges in `mask` use `extra`.
fn cell_scores(samples: &[GridSample], m: DVec3, extra: DVec3, mask: u32) -> SmallVec<[f64; 12]> {
    let n = samples.len();
    let mut scores = SmallVec::new();
    for k in 0..n {
        let (a, b) = (&samples[k], &samples[(k + 1) % n]);
        let prev_in = mask >> ((k + n - 1) % n) & 1 == 1;
        let this_in = mask >> k & 1 == 1;
        if this_in != prev_in {
            // Filler at vertex a between the edge before it and this edge.
            let filler = if this_in {
                angle_score_2d(a.position, extra, m)
            } else {
                angle_score_2d(a.position, m, extra)
            };
            scores.push(filler);
        }
        let is_sign_change = !a.sign.is_zero() && !b.sign.is_zero() && a.sign != b.sign;
        if !is_sign_change {
            let apex = if this_in { extra } else { m };
            scores.push(angle_score_2d(a.position, b.position, apex));
        }
    }
    scores.sort_by(f64::total_cmp);
    scores
}

/// Leximin comparison: is `a` strictly better than `b`?
fn better(a: &[f64], b: &[f64]) -> bool {
    for (x, y) in a.iter().zip(b) {
        if (x - y).abs() > 1e-9 {
            return x > y;
        }
    }
    a.len() < b.len()
}

/// The best (extra position, edge mask) for a lopsided boundary cell, if it beats m alone.
pub fn choose_extra(samples: &[GridSample], m: DVec3, center: DVec3, size: f64) -> Option<(DVec3, u32)> {
    let n = samples.len();
    let sides: SmallVec<[Option<Sign>; 8]> =
        (0..n).map(|k| edge_side(&samples[k], &samples[(k + 1) % n])).collect();
    let start = (0..n).find(|&k| sides[k] != sides[(k + n - 1) % n])?;
    // Maximal runs of edges on one side, in cyclic order starting at a run boundary.
    let mut runs: SmallVec<[SmallVec<[usize; 8]>; 4]> = SmallVec::new();
    for step in 0..n {
        let k = (start + step) % n;
        match sides[k] {
            Some(_) if step > 0 && sides[(k + n - 1) % n] == sides[k] => {
                runs.last_mut().unwrap().push(k);
            }
            Some(_) => runs.push(SmallVec::from_slice(&[k])),
            None => {}
        }
    }
    let mut candidates: SmallVec<[DVec3; 17]> = SmallVec::from_slice(&[center]);
    for ring in [0.125, 0.22] {
        for i in 0..8 {
            let t = i as f64 * std::f64::consts::FRAC_PI_4;
            candidates.push(center + DVec3::new(t.cos(), t.sin(), 0.0) * (ring * size));
        }
    }
    let baseline = cell_scores(samples, m, m, 0);
    let mut best: Option<(SmallVec<[f64; 12]>, DVec3, u32)> = None;
    for run in &runs {
        for first in 0..run.len() {
            for last in first..run.len() {
                let mask = run[first..=last].iter().fold(0u32, |acc, &k| acc | 1 << k);
                for &extra in &candidates {
                    let scores = cell_scores(samples, m, extra, mask);
                    if scores[0] <= -180.0 {
                        continue;
                    }
                    let reference = best.as_ref().map_or(&baseline, |b| &b.0);
                    if better(&scores, reference) {
                        best = Some((scores, extra, mask));
                    }
                }
            }
        }
    }
    best.map(|(_, extra, mask)| (extra, mask))
}

/// Adds extra minimizers to the lopsided boundary cells where they improve the angles.
pub fn extra_minimizers_quadtree(world: &mut World) {
    if !world.resource::<crate::resources::Settings>().0.extra_minimizers {
        return;
    }
    let domain = *world.resource::<Domain>();
    let chosen: Vec<(Entity, Entity, DVec3, u32)> = {
        let world: &World = world;
        let grid = GridView::new(world);
        let mut query = world.try_query::<(Entity, &Cell, &CellMinimizers)>().unwrap();
        let cells: Vec<_> = query.iter(world).collect();
        cells
            .par_iter()
            .filter_map(|&(entity, cell, minimizers)| {
                let minimizer = world.get::<Minimizer>(minimizers.primary)?;
                if !minimizer.on_boundary {
                    return None;
                }
                let m = world.get::<Position>(minimizers.primary)?.0;
                let center = domain.cell_center(cell.key);
                let size = domain.cell_size(cell.key);
                if (m - center).length() <= size * 0.25 {
                    return None;
                }
                let samples = polygon_samples(&grid, cell.key);
                if classify(&samples) != CellClass::Boundary {
                    return None;
                }
                let (extra, mask) = choose_extra(&samples, m, center, size)?;
                Some((entity, minimizers.primary, extra, mask))
            })
            .collect()
    };
    let first = world.resource::<VertexCount>().0;
    for (i, &(cell, primary, position, mask)) in chosen.iter().enumerate() {
        let extra = world
            .spawn((
                Minimizer {
                    cell,
                    on_boundary: false,
                    extra: true,
                },
                Position(position),
                VertexId(first + i as u32),
            ))
            .id();
        world.entity_mut(cell).insert((
            CellMinimizers {
                primary,
                extra: Some(extra),
            },
            ExtraSides(mask),
        ));
    }
    world.resource_mut::<VertexCount>().0 = first + chosen.len() as u32;
}
