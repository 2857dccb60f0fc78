//! Refine stage (2D, paper §3.1): split a cell while it is larger than the size function of
//! the curve inside it, or while the curve near it forms more than one piece.

use bevy_ecs::prelude::*;
use smallvec::SmallVec;

use crate::resources::{CurveInput, Domain, Settings};

use super::refine_with;

/// How many levels beyond `max_level` topology refinement (two pieces of curve near one cell)
/// may go: the paper requires it to keep the input's topology, and a cap keeps curves that
/// touch from refining forever (the same rule as the octree's).
pub const TOPOLOGY_EXTRA_LEVELS: u8 = 6;

/// The quadtree rule (paper §3.1): a cell is crowded when it is larger than s(i) of a curve
/// sample i inside it, or when the curve near it (within half a cell, the reach of the adjust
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
    refine_with(world, |key, segments| {
        if key.level < min_level {
            return min_split.splits(key);
        }
        if segments.is_empty() || key.level >= topology_limit {
            return false;
        }
        let size = domain.cell_size(key);
        let (lo, hi) = domain.cell_box(key);
        let (lo, hi) = (lo.truncate(), hi.truncate());
        let crowded_sample = key.level < settings.max_level
            && segments.iter().any(|&s| {
                curve.segments[s as usize].iter().any(|&i| {
                    let p = curve.points[i as usize];
                    p.cmpge(lo).all() && p.cmple(hi).all() && size > curve.spacing[i as usize]
                })
            });
        if crowded_sample || curve_pieces(&curve, segments) > 1 {
            return true;
        }
        // Grid points move by up to half their cell towards the curve: two pieces within
        // half a cell of this one can both pull on its corners.
        let reach = glam::DVec2::splat(size * 0.5);
        thread_local! {
            static NEAR: std::cell::RefCell<Vec<u32>> = const { std::cell::RefCell::new(Vec::new()) };
        }
        NEAR.with_borrow_mut(|near| {
            curve.segments_in_box(lo - reach, hi + reach, near);
            curve_pieces(&curve, near) > 1
        })
    });
    Ok(())
}

/// Number of separate pieces of curve among `segments` (sorted or not): runs of consecutive
/// segments of one loop, counting the wrap-around, summed over loops. Where loops touch,
/// pieces that meet at a point are one (the curves' junction is one piece of the input).
pub fn curve_pieces(curve: &crate::geometry::curve::Curve, segments: &[u32]) -> usize {
    if curve.touching().is_some() {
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
            if sorted[j + 1] != sorted[j] + 1 {
                runs += 1;
            }
            j += 1;
        }
        // The run ending at the loop's last segment continues into the one starting at its first.
        if runs > 1 && sorted[i] == start && sorted[j] == end - 1 {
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
            curve.segments[s as usize].map(|p| {
                let p = curve.points[p as usize];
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
        assert_eq!(curve_pieces(&curve, &[0, 1]), 1);
        assert_eq!(curve_pieces(&curve, &[3, 0]), 1, "the wrap-around joins");
        assert_eq!(curve_pieces(&curve, &[0, 2]), 2);
        assert_eq!(curve_pieces(&curve, &[0, 4]), 2, "two loops");
    }
}
