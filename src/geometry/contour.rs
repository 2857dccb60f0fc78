//! Input outlines for 2D meshing, as the readers hand them over: closed contours made of
//! lines and Bézier curves, before they are sampled by [`crate::geometry::curve`].

use glam::DVec2;

/// One piece of a contour.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Segment {
    /// A straight segment from the first point to the second.
    Line(DVec2, DVec2),
    /// A quadratic Bézier curve: start, control, end.
    Quad(DVec2, DVec2, DVec2),
    /// A cubic Bézier curve: start, two controls, end.
    Cubic(DVec2, DVec2, DVec2, DVec2),
}

impl Segment {
    /// First point of the segment.
    pub fn start(&self) -> DVec2 {
        match *self {
            Segment::Line(a, _) | Segment::Quad(a, _, _) | Segment::Cubic(a, _, _, _) => a,
        }
    }

    /// Last point of the segment.
    pub fn end(&self) -> DVec2 {
        match *self {
            Segment::Line(_, b) | Segment::Quad(_, _, b) | Segment::Cubic(_, _, _, b) => b,
        }
    }

    /// Point at parameter `t` in [0, 1].
    pub fn eval(&self, t: f64) -> DVec2 {
        let s = 1.0 - t;
        match *self {
            Segment::Line(a, b) => a * s + b * t,
            Segment::Quad(a, b, c) => a * (s * s) + b * (2.0 * s * t) + c * (t * t),
            Segment::Cubic(a, b, c, d) => {
                a * (s * s * s) + b * (3.0 * s * s * t) + c * (3.0 * s * t * t) + d * (t * t * t)
            }
        }
    }

    /// True when every coordinate is finite.
    pub fn is_finite(&self) -> bool {
        match *self {
            Segment::Line(a, b) => a.is_finite() && b.is_finite(),
            Segment::Quad(a, b, c) => a.is_finite() && b.is_finite() && c.is_finite(),
            Segment::Cubic(a, b, c, d) => {
                a.is_finite() && b.is_finite() && c.is_finite() && d.is_finite()
            }
        }
    }
}

/// A closed outline: the end of each segment is the start of the next, and the last ends
/// where the first starts (readers close open subpaths with a line).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Contour {
    pub segments: Vec<Segment>,
}

impl Contour {
    /// A closed polygon through `points` (the closing edge is implied).
    pub fn polygon(points: &[DVec2]) -> Contour {
        let n = points.len();
        Contour {
            segments: (0..n)
                .map(|i| Segment::Line(points[i], points[(i + 1) % n]))
                .collect(),
        }
    }
}
