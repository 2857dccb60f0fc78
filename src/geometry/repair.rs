//! Repair of messy 2D outlines (self-touching or crossing rings, zero-width spikes, repeated
//! points): the filled region is recomputed with a polygon boolean library, so that real map
//! data meshes instead of being refused by [`crate::geometry::curve::Curve::new`].
//!
//! One function, [`repair`], serves every 2D path: it takes contours and returns clean
//! contours with a [`RepairSummary`] of what changed.

use glam::DVec2;
use i_overlay::core::overlay_rule::OverlayRule;
use i_overlay::float::simplify::SimplifyShape;
use i_overlay::float::single::SingleFloatOverlay;
use rustc_hash::FxHashMap;

use crate::geometry::contour::Contour;
use crate::geometry::curve::{Sampling, has_no_area, polygon_area, sample_contours};

/// Which points the rings enclose when they overlap or cross themselves.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum FillRule {
    /// Inside where a ray crosses the rings an odd number of times (SVG `evenodd`; holes
    /// need no particular orientation).
    #[default]
    EvenOdd,
    /// Inside where the winding number is not zero (SVG `nonzero`).
    NonZero,
}

impl std::str::FromStr for FillRule {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "evenodd" => Ok(FillRule::EvenOdd),
            "nonzero" => Ok(FillRule::NonZero),
            other => Err(format!(
                "unknown fill rule '{other}' (expected evenodd or nonzero)"
            )),
        }
    }
}

impl FillRule {
    fn overlay_rule(self) -> i_overlay::core::fill_rule::FillRule {
        match self {
            FillRule::EvenOdd => i_overlay::core::fill_rule::FillRule::EvenOdd,
            FillRule::NonZero => i_overlay::core::fill_rule::FillRule::NonZero,
        }
    }
}

/// What [`repair`] changed, for the warning a user sees.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct RepairSummary {
    /// Rings read from the input.
    pub rings_before: usize,
    /// Rings after the repair (outer rings and holes).
    pub rings_after: usize,
    /// Sum of the absolute shoelace areas of the input rings (what a reader of the raw rings
    /// would take as their area; a self-crossing ring's lobes may cancel).
    pub area_before: f64,
    /// Area of the repaired region (holes subtracted).
    pub area_after: f64,
    /// Points where the filled region touched itself, opened by cutting a small square.
    pub pinches_opened: usize,
}

impl std::fmt::Display for RepairSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} rings became {}, area {:.6e} became {:.6e}",
            self.rings_before, self.rings_after, self.area_before, self.area_after
        )?;
        if self.pinches_opened > 0 {
            write!(f, ", {} touching point(s) opened", self.pinches_opened)?;
        }
        Ok(())
    }
}

/// Recomputes the region enclosed by `contours` under `fill`: rings that cross, touch or fold
/// back on themselves, and repeated points, become simple rings that meet nowhere. Curved
/// pieces are flattened with `flattening` first. Where the region touches itself at a point
/// (two lobes, or a hole on its outer ring), a square of half-side `pinch_gap` is cut out of
/// it there, since a mesh cannot pinch to a point; `pinch_gap` should span a few of the
/// finest cells. Returns no contours when nothing has area.
pub fn repair(
    contours: &[Contour],
    fill: FillRule,
    flattening: Sampling,
    pinch_gap: f64,
) -> (Vec<Contour>, RepairSummary) {
    let loops = sample_contours(contours, flattening);
    let area_before = loops.iter().map(|l| polygon_area(l).abs()).sum();
    let subject: Vec<Vec<[f64; 2]>> = loops
        .iter()
        .map(|l| l.iter().map(|p| [p.x, p.y]).collect())
        .collect();
    let mut shapes = subject.simplify_shape(fill.overlay_rule());
    let pinches = pinch_points(&shapes);
    if !pinches.is_empty() {
        let cuts: Vec<Vec<[f64; 2]>> = pinches
            .iter()
            .map(|&[x, y]| {
                let g = pinch_gap;
                vec![
                    [x - g, y - g],
                    [x + g, y - g],
                    [x + g, y + g],
                    [x - g, y + g],
                ]
            })
            .collect();
        shapes = shapes.overlay(
            &cuts,
            OverlayRule::Difference,
            i_overlay::core::fill_rule::FillRule::NonZero,
        );
    }
    // Slivers (a map's island of a few nanometres) would be refused by the curve: dropped.
    let (lo, hi) = loops
        .iter()
        .flatten()
        .fold((DVec2::INFINITY, DVec2::NEG_INFINITY), |(lo, hi), &p| {
            (lo.min(p), hi.max(p))
        });
    let diagonal = (hi - lo).length();
    let rings: Vec<Vec<DVec2>> = shapes
        .into_iter()
        .flatten()
        .map(|ring| ring.into_iter().map(|[x, y]| DVec2::new(x, y)).collect())
        .filter(|ring: &Vec<DVec2>| !has_no_area(ring, diagonal))
        .collect();
    let summary = RepairSummary {
        rings_before: contours.len(),
        rings_after: rings.len(),
        area_before,
        // Holes come out with the opposite orientation, so the signed sum is the area.
        area_after: rings.iter().map(|r| polygon_area(r)).sum::<f64>().abs(),
        pinches_opened: pinches.len(),
    };
    let contours = rings.iter().map(|r| Contour::polygon(r)).collect();
    (contours, summary)
}

/// Points that occur more than once among the vertices of all rings: where the region
/// touches itself (the boolean library shares the exact point there).
fn pinch_points(shapes: &[Vec<Vec<[f64; 2]>>]) -> Vec<[f64; 2]> {
    let mut seen: FxHashMap<[u64; 2], usize> = FxHashMap::default();
    for p in shapes.iter().flatten().flatten() {
        *seen.entry([p[0].to_bits(), p[1].to_bits()]).or_default() += 1;
    }
    let mut pinches: Vec<[f64; 2]> = seen
        .into_iter()
        .filter(|&(_, n)| n > 1)
        .map(|([x, y], _)| [f64::from_bits(x), f64::from_bits(y)])
        .collect();
    pinches.sort_by(|a, b| a.partial_cmp(b).unwrap());
    pinches
}

#[cfg(test)]
mod tests {
    use super::*;

    const FINE: Sampling = Sampling {
        max_turn_deg: 2.0,
        chord_error: 1e-4,
    };

    fn square(x: f64, y: f64, side: f64) -> Vec<DVec2> {
        vec![
            DVec2::new(x, y),
            DVec2::new(x + side, y),
            DVec2::new(x + side, y + side),
            DVec2::new(x, y + side),
        ]
    }

    #[test]
    fn squares_sharing_an_edge_become_one_rectangle() {
        let input = [
            Contour::polygon(&square(0.0, 0.0, 1.0)),
            Contour::polygon(&square(1.0, 0.0, 1.0)),
        ];
        let (out, summary) = repair(&input, FillRule::EvenOdd, FINE, 0.01);
        assert_eq!((summary.rings_before, summary.rings_after), (2, 1));
        assert!((summary.area_after - 2.0).abs() < 1e-9, "{summary}");
        assert_eq!(out[0].segments.len(), 4, "collinear points are merged");
    }

    #[test]
    fn crossing_ring_fills_by_the_chosen_rule() {
        // A square traced twice in the same direction: even-odd cancels it, non-zero keeps it.
        let mut twice = square(0.0, 0.0, 1.0);
        twice.extend(square(0.0, 0.0, 1.0));
        let input = [Contour::polygon(&twice)];
        let (even, _) = repair(&input, FillRule::EvenOdd, FINE, 0.01);
        assert!(even.is_empty());
        let (nonzero, summary) = repair(&input, FillRule::NonZero, FINE, 0.01);
        assert_eq!(nonzero.len(), 1);
        assert!((summary.area_after - 1.0).abs() < 1e-9, "{summary}");
    }

    #[test]
    fn a_ring_without_area_is_dropped() {
        let sliver = vec![
            DVec2::new(0.5, 2.0),
            DVec2::new(0.5 + 1e-6, 2.0 + 2e-6),
            DVec2::new(0.5 + 2e-6, 2.0 - 1e-6),
        ];
        assert!(
            has_no_area(&sliver, 2.0),
            "no area at the scale of the square"
        );
        let input = [
            Contour::polygon(&square(0.0, 0.0, 1.0)),
            Contour::polygon(&sliver),
        ];
        let (out, summary) = repair(&input, FillRule::EvenOdd, FINE, 0.01);
        assert_eq!((summary.rings_before, summary.rings_after), (2, 1));
        assert_eq!(out.len(), 1);
        assert!((summary.area_after - 1.0).abs() < 1e-9, "{summary}");
    }

    #[test]
    fn corner_touch_is_opened() {
        let input = [
            Contour::polygon(&square(0.0, 0.0, 1.0)),
            Contour::polygon(&square(1.0, 1.0, 1.0)),
        ];
        let (out, summary) = repair(&input, FillRule::EvenOdd, FINE, 0.01);
        assert_eq!(summary.pinches_opened, 1);
        assert_eq!(out.len(), 2);
        assert!(
            pinch_points(&[out
                .iter()
                .map(|c| c.segments.iter().map(|s| s.start().to_array()).collect())
                .collect()])
            .is_empty()
        );
        // Two corners of 0.01 x 0.01 are cut.
        assert!(
            (summary.area_after - (2.0 - 2e-4)).abs() < 1e-9,
            "{summary}"
        );
    }
}
