//! A plane as a boundary: the exact planar cut the paper's angle proofs assume inside a cell.
//! The enumeration harness ([`crate::enumerate3d`]) runs the real stages over it.

use glam::DVec3;

use super::{Boundary, BoundaryHit};

/// The plane `normal · x = offset`; the enclosed region is `normal · x < offset`.
#[derive(Clone, Copy, Debug)]
pub struct Plane {
    /// Unit normal, pointing out of the enclosed region.
    pub normal: DVec3,
    pub offset: f64,
}

impl Plane {
    /// The plane through `point` with outward normal `normal` (normalised here).
    pub fn through(point: DVec3, normal: DVec3) -> Plane {
        let normal = normal.normalize();
        Plane {
            normal,
            offset: normal.dot(point),
        }
    }

    /// Signed distance, negative inside.
    pub fn signed_distance(&self, p: DVec3) -> f64 {
        self.normal.dot(p) - self.offset
    }
}

impl Boundary for Plane {
    fn primitive_count(&self) -> usize {
        1
    }

    fn closest_among(&self, p: DVec3, primitives: &[u32]) -> Option<BoundaryHit> {
        (!primitives.is_empty()).then(|| self.closest(p))
    }

    fn distance(&self, p: DVec3) -> f64 {
        self.signed_distance(p).abs()
    }

    fn closest(&self, p: DVec3) -> BoundaryHit {
        let d = self.signed_distance(p);
        BoundaryHit {
            point: p - self.normal * d,
            distance: d.abs(),
            primitive: 0,
        }
    }

    fn outward_normal(&self, _: u32) -> DVec3 {
        self.normal
    }

    fn is_inside(&self, p: DVec3) -> bool {
        self.signed_distance(p) < 0.0
    }

    fn primitive_meets_box(&self, _: u32, lo: DVec3, hi: DVec3) -> bool {
        // The plane meets the box when the box's corners are not all strictly on one side.
        let centre = (lo + hi) * 0.5;
        let reach = ((hi - lo) * 0.5).dot(self.normal.abs());
        self.signed_distance(centre).abs() <= reach
    }

    fn bounds(&self) -> (DVec3, DVec3) {
        (DVec3::splat(f64::NEG_INFINITY), DVec3::splat(f64::INFINITY))
    }

    fn primitive(&self, _: u32) -> smallvec::SmallVec<[DVec3; 3]> {
        // Unbounded: no corner points (the enumeration measures angles, not distances).
        smallvec::SmallVec::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_plane_meets_the_boxes_it_cuts() {
        let plane = Plane::through(DVec3::splat(0.5), DVec3::new(1.0, 1.0, 0.0));
        assert!(plane.primitive_meets_box(0, DVec3::ZERO, DVec3::ONE));
        assert!(!plane.primitive_meets_box(0, DVec3::splat(0.8), DVec3::ONE));
        assert!(plane.is_inside(DVec3::ZERO));
        let hit = plane.closest(DVec3::ZERO);
        assert!(plane.distance(hit.point) < 1e-12);
        assert!((hit.distance - 0.5f64.sqrt()).abs() < 1e-12);
    }
}
