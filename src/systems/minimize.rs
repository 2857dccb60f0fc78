//! Minimize stage (2D, paper §3.3): one minimizer per leaf cell.
//!
//! A cell whose grid points are all on one side (snapped points aside) keeps its centre.
//! A boundary cell (points on both sides, or all snapped) takes the projection of its centre
//! onto the curve; if that falls outside the cell's kernel, the projection of the midpoint of
//! the curve's crossings with the cell edges; failing that, the curve point inside the kernel
//! nearest the centre. Then the special case of Fig. 6: when a grid point at the end of a
//! sign-change edge sees the minimizer under less than 19.47° from the curve, the minimizer
//! slides along the curve so that both sides get the same angle (|AD|/|C'D| = |BE|/|C'E|).

use bevy_ecs::prelude::*;
use glam::DVec3;
use rayon::prelude::*;
use smallvec::SmallVec;

use crate::components::{BoundaryPiece, Cell, CellKey, CellMinimizers, Minimizer, Position, Sign, VertexId};
use crate::geometry::curve::Curve;
use crate::resources::{CurveInput, Domain, RefineRequests, VertexCount};

use super::quad::cell_polygon;
use super::{GridSample, GridView, angle_score_2d, orient2};

/// The side a cell's elements belong to when it is not a boundary cell.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CellClass {
    /// All points off the boundary are on this side: centre minimizer, one region.
    Uniform(Sign),
    /// Points on both sides, or all on the boundary: minimizer on the boundary.
    Boundary,
}

/// Classifies a cell by the signs of its polygon.
pub fn classify(samples: &[GridSample]) -> CellClass {
    let inside = samples.iter().any(|s| s.sign == Sign::Inside);
    let outside = samples.iter().any(|s| s.sign == Sign::Outside);
    match (inside, outside) {
        (true, false) => CellClass::Uniform(Sign::Inside),
        (false, true) => CellClass::Uniform(Sign::Outside),
        _ => CellClass::Boundary,
    }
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
pub fn in_kernel(samples: &[GridSample], m: DVec3) -> bool {
    let n = samples.len();
    (0..n).all(|k| orient2(samples[k].position, samples[(k + 1) % n].position, m) > 0.0)
}

/// The boundary point chosen for a boundary cell, and whether it sees the whole cell.
fn boundary_minimizer(
    curve: &Curve,
    center: DVec3,
    size: f64,
    segments: &[u32],
    samples: &[GridSample],
) -> (DVec3, bool) {
    let project = |p: DVec3| {
        curve
            .closest_among(p.truncate(), segments)
            .map(|h| h.point.extend(0.0))
    };
    let Some(first) = project(center) else {
        return (center, false);
    };
    if in_kernel(samples, first) {
        return (first, true);
    }
    // Fallback of Fig. 3d: the midpoint of where the curve crosses the cell's edges.
    let n = samples.len();
    let mut crossings: SmallVec<[DVec3; 4]> = SmallVec::new();
    for k in 0..n {
        let (a, b) = (samples[k], samples[(k + 1) % n]);
        if a.sign.is_zero() {
            crossings.push(a.position);
        } else if !b.sign.is_zero() && a.sign != b.sign {
            if let Some(x) = crossing(curve, segments, a.position, b.position) {
                crossings.push(x);
            }
        }
    }
    if !crossings.is_empty() {
        let mid = crossings.iter().copied().sum::<DVec3>() / crossings.len() as f64;
        if let Some(m) = project(mid)
            && in_kernel(samples, m)
        {
            return (m, true);
        }
    }
    // Last resort: the curve point in the kernel nearest the centre.
    let mut best: Option<(f64, DVec3)> = None;
    for &s in segments {
        let (a, b) = curve.segment(s);
        for i in 0..=32 {
            let p = (a + (b - a) * (i as f64 / 32.0)).extend(0.0);
            let d = (p - center).length();
            if d < size && in_kernel(samples, p) && best.is_none_or(|(bd, _)| d < bd) {
                best = Some((d, p));
            }
        }
    }
    match best {
        Some((_, p)) => (p, true),
        None => (first, false),
    }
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
        if (0.0..=1.0).contains(&t) && (0.0..=1.0).contains(&u) && best.is_none_or(|(bt, _)| t < bt) {
            best = Some((t, (a2 + r * t).extend(0.0)));
        }
    }
    best.map(|(_, p)| p)
}

/// Fig. 6: balance the angles under which the ends of sign-change edges see the minimizer.
fn balance_along_curve(curve: &Curve, segments: &[u32], samples: &[GridSample], m: DVec3) -> DVec3 {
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
        if p.sign.is_zero() || q.sign.is_zero() || p.sign == q.sign {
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
        Some(h) if in_kernel(samples, h.point.extend(0.0)) => h.point.extend(0.0),
        _ => m,
    }
}

/// How many times boundary minimizers are re-chosen against their neighbours' choices.
const SLIDE_SWEEPS: usize = 2;

/// Curve points of the cell that may serve as its minimizer: the first choice, and points
/// spread along the curve pieces inside the cell, all inside the cell's kernel.
fn slide_candidates(curve: &Curve, segments: &[u32], samples: &[GridSample], first: DVec3) -> SmallVec<[DVec3; 48]> {
    let mut candidates: SmallVec<[DVec3; 48]> = SmallVec::new();
    candidates.push(first);
    let per_segment = (40 / segments.len().max(1)).clamp(3, 16);
    for &s in segments {
        let (a, b) = curve.segment(s);
        for i in 0..=per_segment {
            let p = (a + (b - a) * (i as f64 / per_segment as f64)).extend(0.0);
            if in_kernel(samples, p) {
                candidates.push(p);
            }
        }
    }
    candidates
}

/// Sorted angle scores of the triangles of a boundary cell that have `m` as a vertex, with the
/// neighbours' minimizers across sign-change edges at `across_edges[k]`.
fn minimizer_scores(samples: &[GridSample], m: DVec3, across_edges: &[Option<DVec3>]) -> SmallVec<[f64; 16]> {
    let n = samples.len();
    let mut scores: SmallVec<[f64; 16]> = SmallVec::new();
    for k in 0..n {
        let (a, b) = (&samples[k], &samples[(k + 1) % n]);
        let sign_change = !a.sign.is_zero() && !b.sign.is_zero() && a.sign != b.sign;
        if sign_change {
            if let Some(other) = across_edges[k] {
                scores.push(angle_score_2d(a.position, other, m));
                scores.push(angle_score_2d(b.position, m, other));
            }
        } else {
            scores.push(angle_score_2d(a.position, b.position, m));
        }
    }
    scores.sort_by(f64::total_cmp);
    scores
}

/// Leximin order on sorted scores: is `a` better than `b`?
fn leximin_better(a: &[f64], b: &[f64]) -> bool {
    for (x, y) in a.iter().zip(b) {
        if (x - y).abs() > 1e-9 {
            return x > y;
        }
    }
    false
}

/// One boundary or uniform cell as the minimize stage sees it.
struct CellWork {
    entity: Entity,
    key: CellKey,
    samples: SmallVec<[GridSample; 8]>,
    /// For each polygon edge that changes sign, the index (in the work list) of the neighbour.
    neighbors: SmallVec<[Option<usize>; 8]>,
    boundary: bool,
}

/// Computes every leaf's minimizer and spawns it.
pub fn minimize_quadtree(world: &mut World) {
    let domain = *world.resource::<Domain>();
    let curve = world.resource::<CurveInput>().0.clone();
    let results: Vec<(Entity, CellKey, DVec3, bool, bool)> = {
        let world: &World = world;
        let grid = GridView::new(world);
        let index = world.resource::<crate::resources::CellIndex>();
        let mut query = world.try_query::<(Entity, &Cell, &BoundaryPiece)>().unwrap();
        let cells: Vec<_> = query.iter(world).collect();
        let position_of: rustc_hash::FxHashMap<Entity, usize> =
            cells.iter().enumerate().map(|(i, c)| (c.0, i)).collect();
        let work: Vec<CellWork> = cells
            .par_iter()
            .map(|&(entity, cell, _)| {
                let polygon = cell_polygon(cell.key, |k| grid.contains(k));
                let samples: SmallVec<[GridSample; 8]> =
                    polygon.iter().map(|v| grid.get(v.key).unwrap()).collect();
                let n = samples.len();
                let neighbors = (0..n)
                    .map(|k| {
                        let (a, b) = (&samples[k], &samples[(k + 1) % n]);
                        if a.sign.is_zero() || b.sign.is_zero() || a.sign == b.sign {
                            return None;
                        }
                        let point = super::quad::across(cell.key, polygon[k].side, a.key, b.key)?;
                        let (_, e) = index.leaf_at(point, cell.key.level)?;
                        position_of.get(&e).copied()
                    })
                    .collect();
                let boundary = classify(&samples) == CellClass::Boundary;
                CellWork {
                    entity,
                    key: cell.key,
                    samples,
                    neighbors,
                    boundary,
                }
            })
            .collect();
        // First choice: projection with its fallbacks, then Fig. 6.
        let mut chosen: Vec<(DVec3, bool)> = work
            .par_iter()
            .zip(&cells)
            .map(|(w, &(_, _, piece))| {
                let center = domain.cell_center(w.key);
                if !w.boundary {
                    return (center, true);
                }
                let (m, ok) = boundary_minimizer(&curve, center, domain.cell_size(w.key), &piece.primitives, &w.samples);
                if ok {
                    (balance_along_curve(&curve, &piece.primitives, &w.samples, m), true)
                } else {
                    (m, false)
                }
            })
            .collect();
        // Then slide each boundary minimizer along the curve to the candidate whose triangles
        // have the best angles, given the neighbours' current choices.
        for _ in 0..SLIDE_SWEEPS {
            let current = &chosen;
            let next: Vec<(DVec3, bool)> = work
                .par_iter()
                .zip(&cells)
                .enumerate()
                .map(|(i, (w, &(_, _, piece)))| {
                    let (m, ok) = current[i];
                    if !w.boundary || !ok {
                        return (m, ok);
                    }
                    let across: SmallVec<[Option<DVec3>; 8]> =
                        w.neighbors.iter().map(|n| n.map(|j| current[j].0)).collect();
                    let mut best = (minimizer_scores(&w.samples, m, &across), m);
                    for c in slide_candidates(&curve, &piece.primitives, &w.samples, m) {
                        let scores = minimizer_scores(&w.samples, c, &across);
                        if leximin_better(&scores, &best.0) {
                            best = (scores, c);
                        }
                    }
                    (best.1, true)
                })
                .collect();
            chosen = next;
        }
        work.iter()
            .zip(chosen)
            .map(|(w, (m, ok))| (w.entity, w.key, m, w.boundary, ok))
            .collect()
    };
    spawn_minimizers(world, &results);
}

/// Spawns one primary minimizer per cell (replacing any earlier one) and records the cells
/// whose minimizer could not see the whole cell as refinement requests.
pub fn spawn_minimizers(world: &mut World, results: &[(Entity, CellKey, DVec3, bool, bool)]) {
    let old: Vec<Entity> = world.query_filtered::<Entity, With<Minimizer>>().iter(world).collect();
    for e in old {
        world.despawn(e);
    }
    let first = world.resource::<VertexCount>().0;
    let batch: Vec<(Minimizer, Position, VertexId)> = results
        .iter()
        .enumerate()
        .map(|(i, &(cell, _, position, on_boundary, _))| {
            (
                Minimizer {
                    cell,
                    on_boundary,
                    extra: false,
                },
                Position(position),
                VertexId(first + i as u32),
            )
        })
        .collect();
    let entities: Vec<Entity> = world.spawn_batch(batch).collect();
    for (&(cell, _, _, _, _), minimizer) in results.iter().zip(entities) {
        world.entity_mut(cell).insert(CellMinimizers {
            primary: minimizer,
            extra: None,
        });
    }
    world.resource_mut::<VertexCount>().0 = first + results.len() as u32;
    let failed: Vec<CellKey> = results.iter().filter(|r| !r.4).map(|r| r.1).collect();
    world.resource_mut::<RefineRequests>().0.extend(failed);
}
