//! Input geometry and the queries the mesher asks of it; knows nothing of the ECS.

pub mod angles;
pub mod contour;
pub mod curve;
pub mod hausdorff;
pub mod plane;
pub mod qef;
pub mod repair;
pub mod solid;
pub mod surface;
pub mod winding;

use glam::DVec3;
use smallvec::SmallVec;

/// The closest boundary point to a query.
#[derive(Clone, Copy, Debug)]
pub struct BoundaryHit {
    pub point: DVec3,
    pub distance: f64,
    pub primitive: u32,
}

/// What the dimension-independent stages ask of the input boundary (a curve in 2D, a surface
/// in 3D). Primitives are segments or triangles, numbered from 0.
pub trait Boundary: Send + Sync + 'static {
    /// Number of primitives.
    fn primitive_count(&self) -> usize;
    /// The closest point among `primitives`, if the list is not empty.
    fn closest_among(&self, p: DVec3, primitives: &[u32]) -> Option<BoundaryHit>;
    /// Distance from `p` to the whole boundary.
    fn distance(&self, p: DVec3) -> f64;
    /// The closest point of the whole boundary.
    fn closest(&self, p: DVec3) -> BoundaryHit;
    /// Unit normal of a primitive, pointing out of the enclosed region.
    fn outward_normal(&self, primitive: u32) -> DVec3;
    /// True when `p` is enclosed by the boundary.
    fn is_inside(&self, p: DVec3) -> bool;
    /// True when the primitive meets the closed box [lo, hi].
    fn primitive_meets_box(&self, primitive: u32, lo: DVec3, hi: DVec3) -> bool;
    /// Lower and upper corner of the bounding box.
    fn bounds(&self) -> (DVec3, DVec3);
    /// The points of a primitive: a segment's two ends, a triangle's three corners.
    fn primitive(&self, primitive: u32) -> SmallVec<[DVec3; 3]>;
    /// The closed component (loop, connected surface) of every primitive, numbered from 0 in
    /// input order, and the number of components.
    fn primitive_components(&self) -> (Vec<u32>, usize) {
        (vec![0; self.primitive_count()], 1)
    }
    /// True when component `k` alone encloses `p`, whatever its orientation. A boundary that
    /// does not know its parts is one component.
    fn component_encloses(&self, _k: usize, p: DVec3) -> bool {
        self.is_inside(p)
    }
    /// Area (2D) or volume (3D) that component `k` alone encloses (unknown: NaN).
    fn component_measure(&self, _k: usize) -> f64 {
        f64::NAN
    }
    /// The material label of `p`: 1 inside and 0 outside, or with touching loops
    /// ([`Boundary::touching`]) 1 + the innermost loop enclosing `p` (0 outside all).
    fn label(&self, p: DVec3) -> u32 {
        u32::from(self.is_inside(p))
    }
    /// The loops' materials when the input is polygons that touch, else `None`.
    fn touching(&self) -> Option<&curve::Touching> {
        None
    }
    /// The nearest point closer than `radius` to `p` where touching loops meet, among the
    /// ends of `primitives` (none without touching loops).
    fn junction_within(&self, _p: DVec3, _radius: f64, _primitives: &[u32]) -> Option<DVec3> {
        None
    }
    /// The nearest sharp corner of the input closer than `radius` to `p`, among the ends of
    /// `primitives` (none in 3D).
    fn corner_within(&self, _p: DVec3, _radius: f64, _primitives: &[u32]) -> Option<DVec3> {
        None
    }
    /// The interface group of every primitive (from 0) and the groups' names: one per
    /// component (`interface`, or `interface_1`, `interface_2`, … with several), and with
    /// touching loops one more per pair sharing edges (`interface_1_2`: loops 1 and 2).
    fn interface_groups(&self) -> (Vec<u32>, Vec<String>) {
        let (of, components) = self.primitive_components();
        (of, crate::mesh::BoundaryFacets::interface_names(components))
    }
}

impl Boundary for curve::Curve {
    fn primitive_count(&self) -> usize {
        self.segments.len()
    }

    fn closest_among(&self, p: DVec3, primitives: &[u32]) -> Option<BoundaryHit> {
        curve::Curve::closest_among(self, p.truncate(), primitives).map(|h| BoundaryHit {
            point: h.point.extend(0.0),
            distance: h.distance,
            primitive: h.segment,
        })
    }

    fn distance(&self, p: DVec3) -> f64 {
        curve::Curve::closest(self, p.truncate()).distance
    }

    fn closest(&self, p: DVec3) -> BoundaryHit {
        let h = curve::Curve::closest(self, p.truncate());
        BoundaryHit {
            point: h.point.extend(0.0),
            distance: h.distance,
            primitive: h.segment,
        }
    }

    fn outward_normal(&self, primitive: u32) -> DVec3 {
        let (a, b) = self.segment(primitive);
        curve::Curve::outward_normal(self, primitive, (a + b) * 0.5).extend(0.0)
    }

    fn is_inside(&self, p: DVec3) -> bool {
        curve::Curve::is_inside(self, p.truncate())
    }

    fn primitive_meets_box(&self, primitive: u32, lo: DVec3, hi: DVec3) -> bool {
        self.segment_meets_box(primitive, lo.truncate(), hi.truncate())
    }

    fn bounds(&self) -> (DVec3, DVec3) {
        (self.min.extend(0.0), self.max.extend(0.0))
    }

    fn primitive(&self, primitive: u32) -> SmallVec<[DVec3; 3]> {
        let (a, b) = self.segment(primitive);
        smallvec::smallvec![a.extend(0.0), b.extend(0.0)]
    }

    fn primitive_components(&self) -> (Vec<u32>, usize) {
        (self.segment_loop.clone(), self.loop_starts.len() - 1)
    }

    fn component_encloses(&self, k: usize, p: DVec3) -> bool {
        let p = p.truncate();
        let ring = self.loop_points(k);
        // Even-odd ray crossing to +x over the loop's segments, half-open in y.
        let mut inside = false;
        for (i, &a) in ring.iter().enumerate() {
            let b = ring[(i + 1) % ring.len()];
            if (a.y > p.y) != (b.y > p.y) && a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x) > p.x {
                inside = !inside;
            }
        }
        inside
    }

    fn component_measure(&self, k: usize) -> f64 {
        curve::polygon_area(self.loop_points(k)).abs()
    }

    fn label(&self, p: DVec3) -> u32 {
        curve::Curve::label(self, p.truncate())
    }

    fn touching(&self) -> Option<&curve::Touching> {
        curve::Curve::touching(self)
    }

    fn junction_within(&self, p: DVec3, radius: f64, primitives: &[u32]) -> Option<DVec3> {
        self.touching()?;
        self.point_within(p, radius, primitives, |i| self.is_junction(i))
    }

    fn corner_within(&self, p: DVec3, radius: f64, primitives: &[u32]) -> Option<DVec3> {
        self.point_within(p, radius, primitives, |i| self.is_corner(i))
    }

    fn interface_groups(&self) -> (Vec<u32>, Vec<String>) {
        let (mut of, loops) = self.primitive_components();
        let mut names = crate::mesh::BoundaryFacets::interface_names(loops);
        if let Some(t) = curve::Curve::touching(self) {
            for (s, group) in of.iter_mut().enumerate() {
                let other = t.shared_with[s];
                if other != u32::MAX {
                    let pair = [(*group).min(other), (*group).max(other)];
                    *group = loops as u32 + t.pairs.binary_search(&pair).unwrap_or(0) as u32;
                }
            }
            names.extend(
                t.pairs
                    .iter()
                    .map(|[a, b]| format!("interface_{}_{}", a + 1, b + 1)),
            );
        }
        (of, names)
    }
}
