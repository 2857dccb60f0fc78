//! The 3D boundary: a validated closed surface with its BVH, behind the [`Boundary`] queries.

use glam::DVec3;

use super::surface::{Surface, SurfaceIndex, closest_point_on_triangle, triangle_meets_box};
use super::winding::WindingField;
use super::{Boundary, BoundaryHit};

/// How the refusals of [`Solid::new`] that [`Solid::by_winding`] would mesh end.
pub const WINDING_HINT: &str = "to mesh it anyway, use --inside winding (inside where the generalized winding number \
     exceeds 1/2)";

/// The boundary a mesh follows, ready for meshing: a closed, outward-oriented surface
/// ([`Solid::new`]), or the boundary of the region where a triangle soup's winding number
/// exceeds 1/2 ([`Solid::by_winding`]).
pub struct Solid {
    /// The boundary the mesh follows.
    pub surface: Surface,
    pub index: SurfaceIndex,
    corners: Vec<[DVec3; 3]>,
    normals: Vec<DVec3>,
    min: DVec3,
    max: DVec3,
    /// The winding number of the input, when it decides inside and outside.
    winding: Option<WindingField>,
    /// Triangles of each connected component, computed on first use (nested regions).
    components: std::sync::OnceLock<Vec<Vec<u32>>>,
}

impl Solid {
    /// Cleans, orients and validates the surface (closed 2-manifold that does not cut
    /// through itself, finite, not empty) and builds its index.
    pub fn new(surface: &Surface) -> Result<Solid, String> {
        let surface = surface.cleaned().oriented();
        surface.check_usable()?;
        let hint = |e: String| format!("{e}; {WINDING_HINT}");
        surface.validate().map_err(hint)?;
        let index = SurfaceIndex::new(&surface);
        let pairs = surface.crossing_pairs(&index);
        if let Some(&(s, t)) = pairs.first() {
            let c = surface.triangles[s as usize]
                .iter()
                .map(|&v| surface.vertices[v as usize])
                .sum::<DVec3>()
                / 3.0;
            return Err(hint(format!(
                "the surface intersects itself: {} pairs of triangles cut through each \
                 other, e.g. triangles {s} and {t} near ({}, {}, {})",
                pairs.len(),
                c.x,
                c.y,
                c.z
            )));
        }
        Ok(Solid::from_boundary(surface, index, None))
    }

    /// Inside and outside by the generalized winding number of the surface, which may be
    /// open, non-manifold, overlap itself or cut through itself: the region is where it
    /// exceeds 1/2 (overlapping shells give their union). The mesh follows the input where
    /// the number jumps across 1/2 there, and caps on the 1/2 level set over the holes.
    pub fn by_winding(surface: &Surface) -> Result<Solid, String> {
        let cleaned = surface.cleaned();
        cleaned.check_usable()?;
        let index = SurfaceIndex::new(&cleaned);
        let pairs = cleaned.crossing_pairs(&index);
        let mut crossed = vec![false; cleaned.triangles.len()];
        for &(s, t) in &pairs {
            crossed[s as usize] = true;
            crossed[t as usize] = true;
        }
        let oriented = cleaned.oriented_by(|t| crossed[t as usize]);
        let field = WindingField::new(&oriented);
        if field.is_closed() && pairs.is_empty() && oriented.validate().is_ok() {
            let index = field.index().clone();
            return Ok(Solid::from_boundary(oriented, index, Some(field)));
        }
        let boundary = field.boundary(&oriented, &pairs);
        if boundary.triangles.is_empty() {
            return Err("the winding number of the surface exceeds 1/2 nowhere: it \
                        encloses no volume"
                .into());
        }
        let index = SurfaceIndex::new(&boundary);
        Ok(Solid::from_boundary(boundary, index, Some(field)))
    }

    fn from_boundary(
        surface: Surface,
        index: SurfaceIndex,
        winding: Option<WindingField>,
    ) -> Solid {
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
        Solid {
            surface,
            index,
            corners,
            normals,
            min,
            max,
            winding,
            components: std::sync::OnceLock::new(),
        }
    }

    /// The winding number of the input, when it decides inside and outside.
    pub fn winding(&self) -> Option<&WindingField> {
        self.winding.as_ref()
    }

    /// Triangles of each connected component, components in input order.
    fn component_triangles(&self) -> &[Vec<u32>] {
        self.components.get_or_init(|| {
            let (label, count) = self.surface.components();
            let mut out = vec![Vec::new(); count];
            for (t, &c) in label.iter().enumerate() {
                out[c as usize].push(t as u32);
            }
            out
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
    /// With a winding number, its side gives the sign.
    pub fn signed_distance_fast(&self, p: DVec3) -> f64 {
        let hit = self.index.closest_point(p);
        let inside = match &self.winding {
            Some(field) => field.is_inside(p),
            None => (p - hit.point).dot(hit.normal) < 0.0,
        };
        if inside { -hit.distance } else { hit.distance }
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
        match &self.winding {
            Some(field) => field.is_inside(p),
            None => self.signed_distance_fast(p) < 0.0,
        }
    }

    fn primitive_meets_box(&self, primitive: u32, lo: DVec3, hi: DVec3) -> bool {
        triangle_meets_box(lo, hi, &self.corners[primitive as usize])
    }

    fn bounds(&self) -> (DVec3, DVec3) {
        (self.min, self.max)
    }

    fn primitive(&self, primitive: u32) -> smallvec::SmallVec<[DVec3; 3]> {
        smallvec::SmallVec::from_slice(&self.corners[primitive as usize])
    }

    fn primitive_components(&self) -> (Vec<u32>, usize) {
        self.surface.components()
    }

    fn component_encloses(&self, k: usize, p: DVec3) -> bool {
        let winding: f64 = self.component_triangles()[k]
            .iter()
            .map(|&t| {
                let [a, b, c] = self.corners[t as usize];
                super::surface::solid_angle(a - p, b - p, c - p)
            })
            .sum::<f64>()
            / (4.0 * std::f64::consts::PI);
        winding.abs() > 0.5
    }

    fn component_measure(&self, k: usize) -> f64 {
        let volume: f64 = self.component_triangles()[k]
            .iter()
            .map(|&t| {
                let [a, b, c] = self.corners[t as usize];
                a.dot(b.cross(c)) / 6.0
            })
            .sum();
        volume.abs()
    }
}
