//! The 3D boundary: a validated closed surface with its BVH, behind the [`Boundary`] queries.

use glam::DVec3;

use super::surface::{Surface, SurfaceIndex, closest_point_on_triangle, triangle_meets_box};
use super::{Boundary, BoundaryHit};

/// A closed, outward-oriented triangle surface ready for meshing.
pub struct Solid {
    pub surface: Surface,
    pub index: SurfaceIndex,
    corners: Vec<[DVec3; 3]>,
    normals: Vec<DVec3>,
    min: DVec3,
    max: DVec3,
}

impl Solid {
    /// Cleans, orients and validates the surface (closed 2-manifold, finite, not empty) and
    /// builds its index.
    pub fn new(surface: &Surface) -> Result<Solid, String> {
        let surface = surface.prepared()?;
        let index = SurfaceIndex::new(&surface);
        let corners: Vec<[DVec3; 3]> = surface
            .triangles
            .iter()
            .map(|t| t.map(|v| surface.vertices[v as usize]))
            .collect();
        let normals = corners
            .iter()
            .map(|[a, b, c]| (*b - *a).cross(*c - *a).normalize_or_zero())
            .collect();
        let (min, max) = surface.bounding_box();
        Ok(Solid {
            surface,
            index,
            corners,
            normals,
            min,
            max,
        })
    }

    /// Corners of triangle `t`.
    pub fn triangle(&self, t: u32) -> [DVec3; 3] {
        self.corners[t as usize]
    }

    /// Unit normal of triangle `t` (outward).
    pub fn normal(&self, t: u32) -> DVec3 {
        self.normals[t as usize]
    }

    /// Signed distance (negative inside) with the sign from the pseudo-normal at the closest
    /// point: exact for a closed manifold and much cheaper than a winding number.
    pub fn signed_distance_fast(&self, p: DVec3) -> f64 {
        let hit = self.index.closest_point(p);
        if (p - hit.point).dot(hit.normal) < 0.0 {
            -hit.distance
        } else {
            hit.distance
        }
    }
}

impl Boundary for Solid {
    fn primitive_count(&self) -> usize {
        self.corners.len()
    }

    fn closest_among(&self, p: DVec3, primitives: &[u32]) -> Option<BoundaryHit> {
        let mut best: Option<BoundaryHit> = None;
        for &t in primitives {
            let [a, b, c] = self.corners[t as usize];
            let q = closest_point_on_triangle(p, a, b, c);
            let distance = (p - q).length();
            if best.is_none_or(|h| distance < h.distance) {
                best = Some(BoundaryHit {
                    point: q,
                    distance,
                    primitive: t,
                });
            }
        }
        best
    }

    fn distance(&self, p: DVec3) -> f64 {
        self.index.closest_point(p).distance
    }

    fn closest(&self, p: DVec3) -> BoundaryHit {
        let hit = self.index.closest_point(p);
        BoundaryHit {
            point: hit.point,
            distance: hit.distance,
            primitive: hit.triangle,
        }
    }

    fn outward_normal(&self, primitive: u32) -> DVec3 {
        self.normals[primitive as usize]
    }

    fn is_inside(&self, p: DVec3) -> bool {
        // The pseudo-normal sign is exact for a closed, consistently oriented manifold (nested
        // shells are oriented by depth, see `Surface::oriented`) and costs one closest-point query.
        self.signed_distance_fast(p) < 0.0
    }

    fn primitive_meets_box(&self, primitive: u32, lo: DVec3, hi: DVec3) -> bool {
        triangle_meets_box(lo, hi, &self.corners[primitive as usize])
    }

    fn bounds(&self) -> (DVec3, DVec3) {
        (self.min, self.max)
    }

    fn hausdorff(&self, faces: &[Vec<DVec3>]) -> f64 {
        let mesh: Vec<[DVec3; 3]> = faces.iter().map(|f| [f[0], f[1], f[2]]).collect();
        crate::geometry::hausdorff::hausdorff_3d(&mesh, &self.corners)
    }

    fn primitive_components(&self) -> (Vec<u32>, usize) {
        self.surface.components()
    }
}
