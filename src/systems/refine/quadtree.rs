//! Refine stage (2D, paper §3.1): split a cell while it is larger than the size function of
//! the curve inside it, or while the curve near it forms more than one piece.

use bevy_ecs::prelude::*;
use smallvec::SmallVec;

use crate::resources::{CurveInput, CutCorners, Domain, Settings};

use rustc_hash::FxHashSet;

use crate::components::CellKey;

use super::refine_among;

/// How many levels beyond `max_level` topology refinement (two pieces of curve near one cell)
/// may go: the paper requires it to keep the input's topology, and a cap keeps curves that
/// touch from refining forever (the same rule as the octree's).
pub const TOPOLOGY_EXTRA_LEVELS: u8 = 6;

/// The quadtree rule (paper §3.1): a cell is crowded when it is larger than s(i) of a curve
/// sample i inside it, or holds a corner that an earlier run cut off by more than the
/// tolerance ([`CutCorners`]), or when the curve near it (within half a cell, the reach of the adjust
/// stage's snapping and pushing) forms more than one piece: two curves, or one curve passing
/// twice (a narrow region). Also split below `min_level`; the size rule stops at `max_level`,
/// the topology rule [`TOPOLOGY_EXTRA_LEVELS`] later.
pub fn refine_quadtree(world: &mut World) -> Result {
    let settings = world.resource::<Settings>().0.clone();
    let domain = *world.resource::<Domain>();
    let curve = world.resource::<CurveInput>().0.clone();
    let min_level = settings.min_level.max(2);
    let topology_limit = settings
        .max_level
        .saturating_add(TOPOLOGY_EXTRA_LEVELS)
        .min(crate::options::LEVEL_LIMIT);
    let min_split = super::MinLevel::new(world);
    let cut_corners = world
        .get_resource::<CutCorners>()
        .map(|c| c.0.clone())
        .unwrap_or_default();
    let cut_target = settings.tolerance * curve.diagonal();
    let loop_boxes = loop_boxes(&curve);
    let finest = domain.root_size / (1u64 << topology_limit) as f64;
    let crowded = |key: crate::components::CellKey, segments: &[u32]| {
        if key.level < min_level {
            return min_split.splits(key);
        }
        if segments.is_empty() || key.level >= topology_limit {
            return false;
        }
        let size = domain.cell_size(key);
        let (lo, hi) = domain.cell_box(key);
        let (lo, hi) = (lo.truncate(), hi.truncate());
        // A corner that an earlier run cut off shrinks its cell to the tolerance.
        let crowded_sample = key.level < settings.max_level
            && segments.iter().any(|&s| {
                curve.segments[s as usize].iter().any(|&i| {
                    let p = curve.points[i as usize];
                    p.cmpge(lo).all()
                        && p.cmple(hi).all()
                        && (size > curve.spacing[i as usize]
                            || (cut_corners.binary_search(&i).is_ok()
                                && curve.corner_cut(i, size) > cut_target))
                })
            });
        // Two segments that meet outside the region they are gathered from are two pieces
        // there: the sides of an acute tip whose apex lies beyond it both cross it, and the
        // cell's corners snap onto both (an edge across the tip with both ends snapped left
        // `W` of DejaVu Sans and slim stars with open boundaries). Within the cell itself, an
        // apex less than [`APEX_REACH`] beyond its side still joins them.
        let curve = &curve;
        let within = |lo: glam::DVec2, hi: glam::DVec2| {
            move |i: u32| {
                let p = curve.points[i as usize];
                p.cmpge(lo).all() && p.cmple(hi).all()
            }
        };
        // The sides of a tip narrower than the finest cell wherever they cross this one stay
        // one piece: no refinement separates them. Along a tip of angle θ the cells that see
        // both sides span about 1/θ cells at every level, so a spike of 0.01° (Sudan) was
        // refined along its whole length to the topology limit, never resolved.
        let centre = (lo + hi) * 0.5;
        let reach_of_cell = size * std::f64::consts::FRAC_1_SQRT_2;
        let unresolvable = |i: u32| {
            let half_tip = ((180.0 - curve.turn_deg[i as usize]).max(0.0) * 0.5).to_radians();
            let far = (curve.points[i as usize] - centre).length() + reach_of_cell;
            2.0 * far * half_tip.sin() < finest
        };
        let apex = glam::DVec2::splat(size * APEX_REACH);
        let near_cell = within(lo - apex, hi + apex);
        if crowded_sample
            || curve_pieces(curve, segments, |i| near_cell(i) || unresolvable(i)) > 1
            || hides_a_loop(curve, &loop_boxes, domain.origin.truncate(), size, segments)
        {
            return true;
        }
        // Grid points move by up to half their cell towards the curve: two pieces within
        // half a cell of this one can both pull on its corners.
        let reach = glam::DVec2::splat(size * 0.5);
        let (near_lo, near_hi) = (lo - reach, hi + reach);
        thread_local! {
            static NEAR: std::cell::RefCell<Vec<u32>> = const { std::cell::RefCell::new(Vec::new()) };
        }
        let near_box = within(near_lo, near_hi);
        NEAR.with_borrow_mut(|near| {
            curve.segments_in_box(near_lo, near_hi, near);
            curve_pieces(curve, near, |i| near_box(i) || unresolvable(i)) > 1
        })
    };
    // Balancing splits cells that the rule did not look at, and a quarter of a cell can see
    // two pieces where the whole saw one (the apex of a tip within the parent's reach but
    // beyond the child's: `M` of DejaVu Sans had an open boundary there). So the leaves that
    // balance makes are refined and balanced again until none is crowded.
    // A pass after the first looks only at those leaves: the others were not crowded, and the
    // rule is the same (no requests are left after the first pass).
    let mut made: Option<FxHashSet<CellKey>> = None;
    for _ in 0..BALANCED_PASSES {
        refine_among(world, crowded, made.as_ref());
        if world.contains_resource::<crate::limits::SizeRefused>() {
            break;
        }
        let balanced = crate::systems::balance::balance_leaves(world);
        if balanced.is_empty() {
            break;
        }
        made = Some(balanced.into_iter().collect());
    }
    Ok(())
}

/// The bounding box of each loop of `curve`.
fn loop_boxes(curve: &crate::geometry::curve::Curve) -> Vec<(glam::DVec2, glam::DVec2)> {
    (0..curve.loop_starts.len() - 1)
        .map(|k| {
            curve.loop_points(k).iter().fold(
                (glam::DVec2::INFINITY, glam::DVec2::NEG_INFINITY),
                |(lo, hi), &p| (lo.min(p), hi.max(p)),
            )
        })
        .collect()
}

/// Does a loop among `segments` (a cell's) risk vanishing from the mesh: narrower than two
/// cells of this `size` (and at most [`SMALL_LOOP_CELLS`] long), with no grid point of this
/// level deep inside it (farther than a quarter of a cell from it, so that adjust neither
/// snaps nor pushes it out)? Such a loop makes no sign change at any corner: a small island
/// inside one cell (Fiji's at -180°) was lost whole. Splitting the cells around it until a
/// grid point falls inside keeps it. Grid points lie on the lattice of the finest cells around,
/// so the lattice of this level is what the cell's corners and its neighbours' can be.
fn hides_a_loop(
    curve: &crate::geometry::curve::Curve,
    loop_boxes: &[(glam::DVec2, glam::DVec2)],
    origin: glam::DVec2,
    size: f64,
    segments: &[u32],
) -> bool {
    let mut loops: SmallVec<[u32; 4]> = SmallVec::new();
    for &s in segments {
        let k = curve.segment_loop[s as usize];
        if !loops.contains(&k) {
            loops.push(k);
        }
    }
    loops.into_iter().any(|k| {
        let (lo, hi) = loop_boxes[k as usize];
        let extent = hi - lo;
        if extent.min_element() >= 2.0 * size || extent.max_element() > SMALL_LOOP_CELLS * size {
            return false;
        }
        let first = ((lo - origin) / size).ceil();
        let last = ((hi - origin) / size).floor();
        let mut y = first.y;
        while y <= last.y {
            let mut x = first.x;
            while x <= last.x {
                let p = origin + glam::DVec2::new(x, y) * size;
                if curve.depth_in_loop(k as usize, p) > 0.25 * size {
                    return false;
                }
                x += 1.0;
            }
            y += 1.0;
        }
        true
    })
}

/// A loop longer than this many cells is left to the topology rule (its two sides are two
/// pieces of curve in the cells along it), so [`hides_a_loop`] looks at few grid points.
const SMALL_LOOP_CELLS: f64 = 8.0;

/// Two segments of a cell that meet within this fraction of its side beyond it are one piece
/// ([`refine_quadtree`]): a tip that pokes in by less is cut there, and refining for it would
/// only move the problem to the finer cell beside the apex. Half a cell let a slim star's tip
/// a quarter cell beyond the side cross the cell twice (an open boundary).
pub const APEX_REACH: f64 = 0.125;

/// At most this many refine passes over balanced leaves (two settle every input measured).
const BALANCED_PASSES: usize = 8;

/// Number of separate pieces of curve among `segments` (sorted or not): runs of consecutive
/// segments of one loop, counting the wrap-around, summed over loops; two consecutive
/// segments are one run only when `joins` accepts the point they share. Where loops touch,
/// pieces that meet at a point are one (the curves' junction is one piece of the input).
pub fn curve_pieces(
    curve: &crate::geometry::curve::Curve,
    segments: &[u32],
    joins: impl Fn(u32) -> bool,
) -> usize {
    if curve.touching().is_some() {
        // (Not where loops touch: segments meeting at a junction outside the cell refined
        // the cells around it to the topology limit and cut the squares' corners.)
        return touching_pieces(curve, segments);
    }
    let mut sorted: SmallVec<[u32; 16]> = segments.iter().copied().collect();
    sorted.sort_unstable();
    let mut pieces = 0;
    let mut i = 0;
    while i < sorted.len() {
        let loop_id = curve.segment_loop[sorted[i] as usize] as usize;
        let (start, end) = (curve.loop_starts[loop_id], curve.loop_starts[loop_id + 1]);
        let mut j = i;
        let mut runs = 1;
        while j + 1 < sorted.len() && sorted[j + 1] < end {
            let shared = curve.segments[sorted[j] as usize][1];
            if sorted[j + 1] != sorted[j] + 1 || !joins(shared) {
                runs += 1;
            }
            j += 1;
        }
        // The run ending at the loop's last segment continues into the one starting at its first.
        if runs > 1
            && sorted[i] == start
            && sorted[j] == end - 1
            && joins(curve.segments[end as usize - 1][1])
        {
            runs -= 1;
        }
        pieces += runs;
        i = j + 1;
    }
    pieces
}

/// Pieces of a curve whose loops touch: segments that share an end point are connected.
fn touching_pieces(curve: &crate::geometry::curve::Curve, segments: &[u32]) -> usize {
    let mut ends: SmallVec<[([u64; 2], u32); 32]> = segments
        .iter()
        .enumerate()
        .flat_map(|(i, &s)| {
            curve.segments[s as usize].map(|v| {
                let p = curve.points[v as usize];
                ([p.x.to_bits(), p.y.to_bits()], i as u32)
            })
        })
        .collect();
    ends.sort_unstable();
    let mut sets = crate::geometry::surface::DisjointSets::new(segments.len());
    let mut pieces = segments.len();
    for pair in ends.windows(2) {
        if pair[0].0 == pair[1].0 && sets.union(pair[0].1, pair[1].1) {
            pieces -= 1;
        }
    }
    pieces
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two circles 0.02 apart meshed with cells of 0.047: without the half-cell reach of the
    /// topology rule a grid point between them snapped onto one circle and pinched both
    /// interiors together.
    #[test]
    fn close_curves_are_separated_beyond_the_size_limit() {
        let options = crate::Options {
            region: crate::RegionSelection::Both,
            max_level: 7,
            ..crate::Options::tri()
        };
        for gap in [0.02, 0.01] {
            let result =
                crate::tri::mesh_contours(&crate::shapes::two_circles(gap), &options).unwrap();
            result.check().assert_valid();
        }
    }

    #[test]
    fn pieces_count_runs_of_consecutive_segments() {
        let square = |at: glam::DVec2| {
            vec![
                at,
                at + glam::DVec2::X,
                at + glam::DVec2::ONE,
                at + glam::DVec2::Y,
            ]
        };
        let sampling = crate::geometry::curve::Sampling {
            max_turn_deg: 10.0,
            chord_error: 1e-3,
        };
        let curve = crate::Curve::new(
            vec![square(glam::DVec2::ZERO), square(glam::DVec2::splat(3.0))],
            sampling,
        )
        .unwrap();
        let all = |_| true;
        assert_eq!(curve_pieces(&curve, &[0, 1], all), 1);
        assert_eq!(
            curve_pieces(&curve, &[3, 0], all),
            1,
            "the wrap-around joins"
        );
        assert_eq!(curve_pieces(&curve, &[0, 2], all), 2);
        assert_eq!(curve_pieces(&curve, &[0, 4], all), 2, "two loops");
        // Segments 0 and 1 share point 1, (1, 0): beyond the reach, they are two pieces.
        assert_eq!(curve_pieces(&curve, &[0, 1], |i| i != 1), 2);
        assert_eq!(curve_pieces(&curve, &[3, 0], |i| i != 0), 2);
    }
}
