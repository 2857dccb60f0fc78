//! Mesh invariant checker and quality statistics.
//!
//! [`check`] verifies the invariants of `DESIGN.md` §3 on a [`TriMesh`] or a [`TetMesh`] and
//! gathers the numbers the quality report prints. Every test and benchmark runs it on the meshes
//! it makes; [`MeshCheck::assert_valid`] turns any broken invariant into a panic that lists them.
//!
//! What is checked:
//!
//! 1. Orientation: every element has a positive signed area / volume, decided with the exact
//!    predicates of the `robust` crate (a zero-volume sliver is non-positive, NaN too).
//! 2. Conformity: a face (sub-simplex of `N - 1` vertices, matched by its sorted vertex indices)
//!    lies in at most two elements, and two elements sharing it induce opposite orientations on
//!    it (otherwise they lie on the same side of it and overlap).
//! 3. Per region, the boundary of the region's sub-mesh is closed and manifold: every
//!    `(N - 2)`-sub-face of a boundary face (a vertex of a boundary edge in 2D, an edge of a
//!    boundary triangle in 3D) lies in exactly two boundary faces, with opposite orientations;
//!    in 3D the boundary triangles around a vertex also form a single fan (no pinched vertex).
//! 4. Tiling: interior and exterior meet exactly (every region-boundary face is an interface face
//!    or lies on the root box) and their measures add up to the measure of the root box.
//! 5. Boundary vertices lie on the input, when a distance function is given.
//!
//! Angles (triangle corners in 2D, tetrahedron dihedrals in 3D) are gathered as statistics
//! ([`AngleStats`]) and never make a mesh invalid.
//!
//! [`hausdorff_2d`] and [`hausdorff_3d`] measure how far a mesh boundary is from the input.

use std::ops::Range;
use std::sync::LazyLock;
use std::sync::atomic::{AtomicU32, AtomicU64, AtomicUsize, Ordering::Relaxed};

use glam::{DVec2, DVec3};
use rayon::prelude::*;
use robust::{Coord, Coord3D, orient2d, orient3d};
use serde::Serialize;

use crate::mesh::{Mesh, Region, TetMesh, TriMesh};

/// Angle range the 2D method aims for (degrees, `DESIGN.md` §3 item 5).
pub const TARGET_ANGLES_2D: (f64, f64) = (19.47, 141.06);
/// Dihedral angle range the 3D method aims for (degrees, `DESIGN.md` §3 item 5).
pub const TARGET_ANGLES_3D: (f64, f64) = (12.04, 129.25);
/// Largest accepted [`MeshCheck::tiling_error`] (relative).
pub const TILING_TOLERANCE: f64 = 1e-9;
/// A vertex lies on a plane of the root box when it is this close to it, relative to the box
/// diagonal.
pub const BOX_TOLERANCE: f64 = 1e-9;

const ANGLE_BINS: usize = 180;
/// Elements per parallel work item of the element pass.
const CHUNK: usize = 1 << 13;
/// Face keys carry the element index in 30 bits.
const MAX_ELEMENTS: usize = 1 << 30;

/// Compile-time guard: the checker knows triangles and tetrahedra only.
macro_rules! supported {
    ($n:ident) => {
        const {
            assert!(
                $n == 3 || $n == 4,
                "dcmesh::check supports triangles (N = 3) and tetrahedra (N = 4) only"
            )
        }
    };
}

// ---------------------------------------------------------------------------------------------
// Options and results
// ---------------------------------------------------------------------------------------------

/// What [`check`] needs to know beyond the mesh.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CheckOptions {
    /// The root box (min, max). In 2D only x and y are used. Without it, the tiling is not
    /// measured and faces on the bounding box of the region boundaries count as box faces.
    pub domain: Option<(DVec3, DVec3)>,
    /// Absolute distance from the input beyond which a boundary vertex is "far".
    pub boundary_tolerance: f64,
}

impl Default for CheckOptions {
    fn default() -> Self {
        CheckOptions {
            domain: None,
            boundary_tolerance: 1e-9,
        }
    }
}

impl CheckOptions {
    /// Options for a mesh of the root box `[min, max]`, with a boundary tolerance of 1e-9 times
    /// the box diagonal (only x and y count for 2D meshes, whose z extent is 0).
    pub fn with_domain(min: DVec3, max: DVec3) -> Self {
        CheckOptions {
            domain: Some((min, max)),
            boundary_tolerance: 1e-9 * (max - min).length(),
        }
    }

    /// The same options with another absolute boundary tolerance.
    pub fn tolerance(self, boundary_tolerance: f64) -> Self {
        CheckOptions {
            boundary_tolerance,
            ..self
        }
    }
}

/// Everything [`check`] found. Counts of zero (and `None` for what was not measured) mean the
/// invariant holds; [`MeshCheck::problems`] lists what does not.
#[derive(Debug, Clone, Serialize)]
pub struct MeshCheck {
    /// Number of vertices (used or not).
    pub vertices: usize,
    /// Number of elements.
    pub elements: usize,
    /// Elements in the interior region.
    pub interior_elements: usize,
    /// Elements in the exterior region.
    pub exterior_elements: usize,
    /// Elements referring to a vertex index that does not exist; they are left out of every
    /// other count.
    pub invalid_elements: usize,
    /// `regions.len() != elements.len()` (missing tags are read as interior).
    pub regions_mismatch: bool,
    /// Elements with signed measure <= 0 or NaN (exact predicate), invariant 1.
    pub non_positive: usize,
    /// Index of the first of them.
    pub first_non_positive: Option<usize>,
    /// Faces shared by more than two elements, invariant 2.
    pub overshared_faces: usize,
    /// Faces shared by two elements that induce the same orientation on it (they overlap).
    pub orientation_conflicts: usize,
    /// Region-boundary faces with a sub-face not shared by exactly two boundary faces of
    /// opposite orientation (summed over both regions): the boundary is not closed or not
    /// manifold.
    pub open_boundary: usize,
    /// 3D: boundary vertices whose boundary triangles form more than one fan (summed over both
    /// regions). Always 0 in 2D, where `open_boundary` already covers it.
    pub pinched_vertices: usize,
    /// Faces with an interior element on one side and an exterior one on the other.
    pub interface_faces: usize,
    /// Boundary faces of the interior sub-mesh (interface faces included).
    pub interior_boundary_faces: usize,
    /// Boundary faces of the exterior sub-mesh (interface and box faces included).
    pub exterior_boundary_faces: usize,
    /// With both regions present: region-boundary faces that are neither interface faces nor on
    /// the root box (the regions do not meet exactly, or there is a hole). 0 with one region.
    pub unmatched_boundary: usize,
    /// Total signed measure (area in 2D, volume in 3D) of the interior elements.
    pub measure_interior: f64,
    /// Total signed measure of the exterior elements.
    pub measure_exterior: f64,
    /// Measure of the root box, when given.
    pub box_measure: Option<f64>,
    /// `|interior + exterior - box| / box`, when the box is given and both regions are present.
    pub tiling_error: Option<f64>,
    /// Largest `distance_to_input` over the interface vertices (with both regions present) or
    /// over the boundary vertices not on the root box (with one region).
    pub max_boundary_distance: Option<f64>,
    /// Those of the vertices above farther than `boundary_tolerance` (or at a NaN distance).
    pub far_boundary_vertices: usize,
    /// Corner angles (2D) or dihedral angles (3D) of all elements.
    pub angles: AngleStats,
    /// The same for the interior elements.
    pub angles_interior: AngleStats,
    /// The same for the exterior elements.
    pub angles_exterior: AngleStats,
}

impl MeshCheck {
    /// One line per broken invariant; empty when the mesh is valid.
    pub fn problems(&self) -> Vec<String> {
        let mut out = Vec::new();
        if self.invalid_elements > 0 {
            out.push(format!(
                "{} elements refer to vertices that do not exist (there are {})",
                self.invalid_elements, self.vertices
            ));
        }
        if self.regions_mismatch {
            out.push(format!(
                "region tags do not match the {} elements",
                self.elements
            ));
        }
        if self.non_positive > 0 {
            out.push(format!(
                "{} elements with non-positive (or NaN) signed measure, first is element {}",
                self.non_positive,
                self.first_non_positive
                    .map_or("?".to_string(), |e| e.to_string())
            ));
        }
        if self.overshared_faces > 0 {
            out.push(format!(
                "{} faces shared by more than two elements",
                self.overshared_faces
            ));
        }
        if self.orientation_conflicts > 0 {
            out.push(format!(
                "{} faces shared by two elements with the same orientation (overlap)",
                self.orientation_conflicts
            ));
        }
        if self.open_boundary > 0 {
            out.push(format!(
                "{} region-boundary faces on an open or non-manifold boundary",
                self.open_boundary
            ));
        }
        if self.pinched_vertices > 0 {
            out.push(format!(
                "{} pinched (non-manifold) region-boundary vertices",
                self.pinched_vertices
            ));
        }
        if self.unmatched_boundary > 0 {
            out.push(format!(
                "{} region-boundary faces are neither interface faces nor on the root box",
                self.unmatched_boundary
            ));
        }
        if let Some(error) = self.tiling_error
            && (error.is_nan() || error > TILING_TOLERANCE)
        {
            out.push(format!(
                "interior {} + exterior {} does not tile the box {} (relative error {error:e})",
                self.measure_interior,
                self.measure_exterior,
                self.box_measure.unwrap_or(f64::NAN)
            ));
        }
        if self.far_boundary_vertices > 0 {
            out.push(format!(
                "{} boundary vertices off the input (max distance {:e})",
                self.far_boundary_vertices,
                self.max_boundary_distance.unwrap_or(f64::NAN)
            ));
        }
        out
    }

    /// True when no invariant is broken.
    pub fn is_valid(&self) -> bool {
        self.problems().is_empty()
    }

    /// Panics with the list of problems when an invariant is broken.
    #[track_caller]
    pub fn assert_valid(&self) {
        let problems = self.problems();
        if !problems.is_empty() {
            panic!(
                "invalid mesh ({} vertices, {} elements):\n  - {}",
                self.vertices,
                self.elements,
                problems.join("\n  - ")
            );
        }
    }
}

/// Distribution of angles in degrees.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AngleStats {
    /// Smallest angle (+inf when there is none).
    pub min_deg: f64,
    /// Largest angle (-inf when there is none).
    pub max_deg: f64,
    /// 180 bins of one degree: bin `i` counts angles in `[i, i + 1)` (180 itself in bin 179).
    pub histogram: Vec<u64>,
    /// Number of angles (NaN angles are skipped).
    pub count: u64,
    /// The target range of the dimension ([`TARGET_ANGLES_2D`] or [`TARGET_ANGLES_3D`]).
    pub target_deg: (f64, f64),
    /// Angles below the target range.
    pub below_target: u64,
    /// Angles above the target range.
    pub above_target: u64,
}

impl AngleStats {
    /// Empty statistics for the given target range.
    pub fn new(target_deg: (f64, f64)) -> Self {
        AngleAcc::new(target_deg).finish()
    }

    /// Adds one angle in degrees (NaN is skipped).
    pub fn add(&mut self, deg: f64) {
        if deg.is_nan() {
            return;
        }
        self.min_deg = self.min_deg.min(deg);
        self.max_deg = self.max_deg.max(deg);
        self.histogram[bin(deg)] += 1;
        self.count += 1;
        self.below_target += u64::from(deg < self.target_deg.0);
        self.above_target += u64::from(deg > self.target_deg.1);
    }

    /// Adds the angles of `other` (same target range assumed).
    pub fn merge(&mut self, other: &AngleStats) {
        self.min_deg = self.min_deg.min(other.min_deg);
        self.max_deg = self.max_deg.max(other.max_deg);
        for (a, b) in self.histogram.iter_mut().zip(&other.histogram) {
            *a += b;
        }
        self.count += other.count;
        self.below_target += other.below_target;
        self.above_target += other.above_target;
    }

    /// True when every angle lies in the target range.
    pub fn within_target(&self) -> bool {
        self.below_target == 0 && self.above_target == 0
    }

    /// Approximate `q`-quantile (0..=1) from the histogram: the centre of the bin holding it
    /// (clamped to the extremes), exact for q = 0 (min) and q = 1 (max).
    pub fn quantile(&self, q: f64) -> Option<f64> {
        if self.count == 0 {
            return None;
        }
        if q <= 0.0 {
            return Some(self.min_deg);
        }
        if q >= 1.0 {
            return Some(self.max_deg);
        }
        let rank = (q.clamp(0.0, 1.0) * (self.count - 1) as f64).round() as u64;
        let mut seen = 0;
        for (i, &n) in self.histogram.iter().enumerate() {
            seen += n;
            if seen > rank {
                return Some((i as f64 + 0.5).clamp(self.min_deg, self.max_deg));
            }
        }
        Some(self.max_deg)
    }
}

#[inline]
fn bin(deg: f64) -> usize {
    (deg as usize).min(ANGLE_BINS - 1)
}

/// `COS_DEG[k] = cos(k degrees)`, k = 0..=180: bin edges of the histogram in cosine.
static COS_DEG: LazyLock<[f64; ANGLE_BINS + 1]> =
    LazyLock::new(|| std::array::from_fn(|k| (k as f64).to_radians().cos()));

/// acos in degrees to within about 0.003 degrees (a classic polynomial fit of
/// `acos(x) / sqrt(1 - x)` on [0, 1]); only used to guess a histogram bin.
#[inline]
fn rough_acos_deg(c: f64) -> f64 {
    let x = c.abs();
    let a =
        (1.0 - x).sqrt() * (1.570_728_8 + x * (-0.212_114_4 + x * (0.074_261 - x * 0.018_729_3)));
    (if c < 0.0 { std::f64::consts::PI - a } else { a }).to_degrees()
}

/// The histogram bin of the angle whose cosine is `c`: bin k holds (cos(k + 1), cos(k)].
#[inline]
fn bin_of_cos(c: f64) -> usize {
    let table = &*COS_DEG;
    let mut k = (rough_acos_deg(c) as usize).min(ANGLE_BINS - 1);
    while k < ANGLE_BINS - 1 && c <= table[k + 1] {
        k += 1;
    }
    while k > 0 && c > table[k] {
        k -= 1;
    }
    k
}

/// Allocation-free angle accumulator used inside the parallel passes. Angles arrive as
/// cosines (no trigonometry per angle); the exact angle (atan2) is computed for new extremes
/// only.
#[derive(Clone)]
struct AngleAcc {
    min: f64,
    max: f64,
    /// Cosines of the smallest and largest angles so far.
    cos_of_min: f64,
    cos_of_max: f64,
    hist: [u64; ANGLE_BINS],
    count: u64,
    below: u64,
    above: u64,
    target: (f64, f64),
    /// Cosines of the target bounds.
    cos_target: (f64, f64),
}

impl AngleAcc {
    fn new(target: (f64, f64)) -> Self {
        AngleAcc {
            min: f64::INFINITY,
            max: f64::NEG_INFINITY,
            cos_of_min: f64::NEG_INFINITY,
            cos_of_max: f64::INFINITY,
            hist: [0; ANGLE_BINS],
            count: 0,
            below: 0,
            above: 0,
            target,
            cos_target: (target.0.to_radians().cos(), target.1.to_radians().cos()),
        }
    }

    /// Adds the angle between `u` and `v` (or its supplement, for a dihedral angle between
    /// two outward normals); `lengths` is `|u| |v|`. A zero vector gives 0 degrees (180 for a
    /// supplement), as `atan2(0, 0)` does in [`triangle_angles`] and [`dihedral_angles`].
    #[inline]
    fn add_between(&mut self, u: DVec3, v: DVec3, lengths: f64, supplement: bool) {
        let dot = if supplement { -u.dot(v) } else { u.dot(v) };
        let c = dot / lengths;
        let c = if c.is_nan() {
            if supplement { -1.0 } else { 1.0 }
        } else {
            c.clamp(-1.0, 1.0)
        };
        let exact = || {
            let a = angle_between(u, v);
            (if supplement {
                std::f64::consts::PI - a
            } else {
                a
            })
            .to_degrees()
        };
        if c > self.cos_of_min {
            self.cos_of_min = c;
            self.min = self.min.min(exact());
        }
        if c < self.cos_of_max {
            self.cos_of_max = c;
            self.max = self.max.max(exact());
        }
        self.hist[bin_of_cos(c)] += 1;
        self.count += 1;
        self.below += u64::from(c > self.cos_target.0);
        self.above += u64::from(c < self.cos_target.1);
    }

    fn merge(&mut self, other: &AngleAcc) {
        self.min = self.min.min(other.min);
        self.max = self.max.max(other.max);
        self.cos_of_min = self.cos_of_min.max(other.cos_of_min);
        self.cos_of_max = self.cos_of_max.min(other.cos_of_max);
        for (a, b) in self.hist.iter_mut().zip(&other.hist) {
            *a += b;
        }
        self.count += other.count;
        self.below += other.below;
        self.above += other.above;
    }

    fn finish(&self) -> AngleStats {
        AngleStats {
            min_deg: self.min,
            max_deg: self.max,
            histogram: self.hist.to_vec(),
            count: self.count,
            target_deg: self.target,
            below_target: self.below,
            above_target: self.above,
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Geometry of one element
// ---------------------------------------------------------------------------------------------

/// Signed area (N = 3, in the xy plane) or volume (N = 4) of a simplex. The sign is exact
/// (adaptive-precision predicates); NaN when a coordinate is not finite.
pub fn signed_measure<const N: usize>(points: [DVec3; N]) -> f64 {
    measure_of(&points)
}

#[inline]
fn measure_of<const N: usize>(points: &[DVec3; N]) -> f64 {
    supported!(N);
    let p: &[DVec3] = points;
    if !p.iter().all(|q| q.is_finite()) {
        return f64::NAN;
    }
    if N == 3 {
        let c = |q: DVec3| Coord { x: q.x, y: q.y };
        0.5 * orient2d(c(p[0]), c(p[1]), c(p[2]))
    } else {
        let c = |q: DVec3| Coord3D {
            x: q.x,
            y: q.y,
            z: q.z,
        };
        // robust::orient3d is positive when d lies below the plane of a, b, c seen
        // counter-clockwise from above: the opposite of the usual right-handed volume.
        -orient3d(c(p[0]), c(p[1]), c(p[2]), c(p[3])) / 6.0
    }
}

#[inline]
fn angle_between(u: DVec3, v: DVec3) -> f64 {
    u.cross(v).length().atan2(u.dot(v))
}

/// Corner angles of a triangle in degrees, at `a`, `b` and `c`.
pub fn triangle_angles(a: DVec3, b: DVec3, c: DVec3) -> [f64; 3] {
    [
        angle_between(b - a, c - a).to_degrees(),
        angle_between(c - b, a - b).to_degrees(),
        angle_between(a - c, b - c).to_degrees(),
    ]
}

/// Dihedral angles of a tetrahedron in degrees, at the edges ab, ac, ad, bc, bd, cd (in this
/// order). Independent of the orientation.
pub fn dihedral_angles(a: DVec3, b: DVec3, c: DVec3, d: DVec3) -> [f64; 6] {
    // Normal of the face opposite each vertex, all outward for a positive tetrahedron (all
    // inward for a negative one, which leaves the angles between them unchanged).
    let na = (c - b).cross(d - b);
    let nb = (d - a).cross(c - a);
    let nc = (b - a).cross(d - a);
    let nd = (c - a).cross(b - a);
    let dihedral = |u: DVec3, v: DVec3| (std::f64::consts::PI - angle_between(u, v)).to_degrees();
    [
        dihedral(nc, nd), // ab
        dihedral(nb, nd), // ac
        dihedral(nb, nc), // ad
        dihedral(na, nd), // bc
        dihedral(na, nc), // bd
        dihedral(na, nb), // cd
    ]
}

/// Adds the corner angles (N = 3) or dihedral angles (N = 4) of an element; nothing when a
/// coordinate is not finite.
#[inline]
fn add_element_angles<const N: usize>(points: &[DVec3; N], acc: &mut AngleAcc) {
    let p: &[DVec3] = points;
    if !p.iter().all(|q| q.is_finite()) {
        return;
    }
    if N == 3 {
        let edges = [p[1] - p[0], p[2] - p[1], p[0] - p[2]];
        let lengths = edges.map(|e| e.length());
        // Corner i lies between edges i (outgoing) and i - 1 (incoming, reversed).
        for (i, j) in [(0, 2), (1, 0), (2, 1)] {
            acc.add_between(edges[i], -edges[j], lengths[i] * lengths[j], false);
        }
    } else {
        let (a, b, c, d) = (p[0], p[1], p[2], p[3]);
        let normals = [
            (c - b).cross(d - b),
            (d - a).cross(c - a),
            (b - a).cross(d - a),
            (c - a).cross(b - a),
        ];
        let lengths = normals.map(|n| n.length());
        for (k, l) in [(2, 3), (1, 3), (1, 2), (0, 3), (0, 2), (0, 1)] {
            acc.add_between(normals[k], normals[l], lengths[k] * lengths[l], true);
        }
    }
}

fn target_for<const N: usize>() -> (f64, f64) {
    if N == 3 {
        TARGET_ANGLES_2D
    } else {
        TARGET_ANGLES_3D
    }
}

/// The points of an element, or `None` when an index is out of range.
#[inline]
fn element_points<const N: usize>(vertices: &[DVec3], element: &[u32; N]) -> Option<[DVec3; N]> {
    let mut points = [DVec3::ZERO; N];
    for (p, &v) in points.iter_mut().zip(element) {
        *p = *vertices.get(v as usize)?;
    }
    Some(points)
}

/// Angle statistics of all elements: triangle corner angles for N = 3, dihedral angles for
/// N = 4. Elements with an out-of-range vertex index are skipped.
pub fn angle_stats<const N: usize>(mesh: &Mesh<N>) -> AngleStats {
    angle_stats_where(mesh, |_| true)
}

/// [`angle_stats`] of the elements whose index passes `keep`.
pub fn angle_stats_where<const N: usize>(
    mesh: &Mesh<N>,
    keep: impl Fn(usize) -> bool + Sync,
) -> AngleStats {
    supported!(N);
    let target = target_for::<N>();
    let parts: Vec<AngleAcc> = mesh
        .elements
        .par_chunks(CHUNK)
        .enumerate()
        .map(|(c, chunk)| {
            let mut acc = AngleAcc::new(target);
            for (k, element) in chunk.iter().enumerate() {
                if !keep(c * CHUNK + k) {
                    continue;
                }
                if let Some(points) = element_points(&mesh.vertices, element) {
                    add_element_angles(&points, &mut acc);
                }
            }
            acc
        })
        .collect();
    let mut total = AngleAcc::new(target);
    for part in &parts {
        total.merge(part);
    }
    total.finish()
}

// ---------------------------------------------------------------------------------------------
// Faces: keys, orientation, sorted-group scans
// ---------------------------------------------------------------------------------------------

/// Parity of the permutation sorting `t` (true = odd). Equal tuples of the same vertex set have
/// the same orientation exactly when their parities agree.
#[inline]
fn parity(t: &[u32]) -> bool {
    let mut odd = false;
    for i in 0..t.len() {
        for j in i + 1..t.len() {
            odd ^= t[i] > t[j];
        }
    }
    odd
}

#[inline]
fn sort_small(t: &mut [u32]) {
    for i in 1..t.len() {
        let mut j = i;
        while j > 0 && t[j - 1] > t[j] {
            t.swap(j - 1, j);
            j -= 1;
        }
    }
}

#[inline]
fn pack(t: &[u32]) -> u128 {
    t.iter().fold(0u128, |key, &v| (key << 32) | u128::from(v))
}

/// `t` without entry `skip`, in order, in the first `t.len() - 1` slots.
#[inline]
fn without(t: &[u32], skip: usize) -> [u32; 3] {
    let mut out = [0u32; 3];
    let mut k = 0;
    for (j, &v) in t.iter().enumerate() {
        if j != skip {
            out[k] = v;
            k += 1;
        }
    }
    out
}

/// Face `i` of an element (the one opposite its vertex `i`), oriented outward for a positively
/// oriented element, in the first `N - 1` slots: the boundary of a simplex is the alternating
/// sum of its faces, so odd faces get their first two vertices swapped.
#[inline]
fn oriented_face<const N: usize>(element: &[u32; N], i: usize) -> [u32; 3] {
    let mut face = without(element, i);
    if i % 2 == 1 {
        face.swap(0, 1);
    }
    face
}

/// Splits sorted `keys` into about `parts` ranges that do not cut a group of equal `key >> shift`.
fn group_ranges(keys: &[u128], shift: u32, parts: usize) -> Vec<Range<usize>> {
    let n = keys.len();
    let mut cuts = vec![0];
    for p in 1..parts {
        let mut i = (n * p / parts).max(*cuts.last().unwrap());
        while i > 0 && i < n && keys[i] >> shift == keys[i - 1] >> shift {
            i += 1;
        }
        cuts.push(i);
    }
    cuts.push(n);
    cuts.dedup();
    cuts.windows(2).map(|w| w[0]..w[1]).collect()
}

/// Calls `visit` on every group of equal `key >> shift` of sorted `keys`, in parallel; one
/// accumulator per range, returned in key order (so results are deterministic).
fn scan_groups<R: Send>(
    keys: &[u128],
    shift: u32,
    init: impl Fn() -> R + Sync,
    visit: impl Fn(&mut R, &[u128]) + Sync,
) -> Vec<R> {
    let parts = (keys.len() / 8192).clamp(1, rayon::current_num_threads() * 8);
    group_ranges(keys, shift, parts)
        .into_par_iter()
        .map(|range| {
            let mut acc = init();
            let keys = &keys[range];
            let mut i = 0;
            while i < keys.len() {
                let group = keys[i] >> shift;
                let mut j = i + 1;
                while j < keys.len() && keys[j] >> shift == group {
                    j += 1;
                }
                visit(&mut acc, &keys[i..j]);
                i = j;
            }
            acc
        })
        .collect()
}

#[inline]
fn region_index(region: Region) -> usize {
    match region {
        Region::Interior => 0,
        Region::Exterior => 1,
    }
}

#[inline]
fn region_of<const N: usize>(mesh: &Mesh<N>, e: usize) -> Region {
    mesh.regions.get(e).copied().unwrap_or(Region::Interior)
}

/// A face on the boundary of one region's sub-mesh.
#[derive(Clone, Copy)]
struct BoundaryFace {
    /// `element << 2 | local face`.
    payload: u32,
    /// The element on the other side is of the other region.
    interface: bool,
}

impl BoundaryFace {
    fn element(self) -> usize {
        (self.payload >> 2) as usize
    }
    fn local(self) -> usize {
        (self.payload & 3) as usize
    }
}

#[derive(Default)]
struct FaceScan {
    overshared: usize,
    conflicts: usize,
    interface: usize,
    /// Boundary faces per region (interior, exterior), in key order.
    boundary: [Vec<BoundaryFace>; 2],
}

/// Matches the faces of all elements whose vertex indices are in range: a counting sort of
/// the faces by their smallest vertex, then a sort of each (small) bucket by the others.
fn scan_faces<const N: usize>(mesh: &Mesh<N>) -> FaceScan {
    supported!(N);
    let elements = &mesh.elements;
    assert!(
        elements.len() < MAX_ELEMENTS,
        "dcmesh::check: too many elements"
    );
    let nv = mesh.vertices.len();
    let valid = |element: &[u32; N]| element.iter().all(|&v| (v as usize) < nv);
    // The smallest vertex of a face is the element's smallest vertex `s0`, except for the face
    // opposite it, whose smallest vertex is the element's second smallest `s1`: two buckets per
    // element, N - 1 faces in the first. Returns s0, s1 and the local index of s0.
    let smallest_two = |element: &[u32; N]| {
        let mut i0 = 0;
        for i in 1..N {
            if element[i] < element[i0] {
                i0 = i;
            }
        }
        let s1 = (0..N)
            .filter(|&i| i != i0)
            .map(|i| element[i])
            .min()
            .unwrap();
        (element[i0] as usize, s1 as usize, i0)
    };
    // The vertices of face i other than its smallest, packed in ascending order.
    let others_of = |element: &[u32; N], i: usize| -> u64 {
        let mut face = without(element, i);
        sort_small(&mut face[..N - 1]);
        pack(&face[1..N - 1]) as u64
    };

    // Bucket sizes, then bucket starts; the scatter below advances each start to the bucket's
    // end.
    let mut ends: Vec<AtomicUsize> = (0..nv)
        .into_par_iter()
        .map(|_| AtomicUsize::new(0))
        .collect();
    elements
        .par_iter()
        .filter(|element| valid(element))
        .for_each(|element| {
            let (s0, s1, _) = smallest_two(element);
            ends[s0].fetch_add(N - 1, Relaxed);
            ends[s1].fetch_add(1, Relaxed);
        });
    let mut total = 0;
    for end in &mut ends {
        let size = *end.get_mut();
        *end.get_mut() = total;
        total += size;
    }
    let others: Vec<AtomicU64> = (0..total)
        .into_par_iter()
        .map(|_| AtomicU64::new(0))
        .collect();
    let payloads: Vec<AtomicU32> = (0..total)
        .into_par_iter()
        .map(|_| AtomicU32::new(0))
        .collect();
    elements
        .par_iter()
        .enumerate()
        .filter(|(_, element)| valid(element))
        .for_each(|(e, element)| {
            let (s0, s1, i0) = smallest_two(element);
            let mut slot = ends[s0].fetch_add(N - 1, Relaxed);
            for i in 0..N {
                let slot = if i == i0 {
                    ends[s1].fetch_add(1, Relaxed)
                } else {
                    slot += 1;
                    slot - 1
                };
                others[slot].store(others_of(element, i), Relaxed);
                payloads[slot].store(((e << 2) | i) as u32, Relaxed);
            }
        });

    let orientation = |payload: u32| {
        let e = (payload >> 2) as usize;
        let face = oriented_face(&elements[e], (payload & 3) as usize);
        parity(&face[..N - 1])
    };
    let visit = |acc: &mut FaceScan, group: &[(u64, u32)]| match group {
        [(_, payload)] => {
            let payload = *payload;
            let region = region_of(mesh, (payload >> 2) as usize);
            acc.boundary[region_index(region)].push(BoundaryFace {
                payload,
                interface: false,
            });
        }
        [(_, p), (_, q)] => {
            let (p, q) = (*p, *q);
            if orientation(p) == orientation(q) {
                acc.conflicts += 1;
            }
            let rp = region_of(mesh, (p >> 2) as usize);
            let rq = region_of(mesh, (q >> 2) as usize);
            if rp != rq {
                acc.interface += 1;
                acc.boundary[region_index(rp)].push(BoundaryFace {
                    payload: p,
                    interface: true,
                });
                acc.boundary[region_index(rq)].push(BoundaryFace {
                    payload: q,
                    interface: true,
                });
            }
        }
        _ => acc.overshared += 1,
    };
    const VERTICES_PER_TASK: usize = 4096;
    let parts: Vec<FaceScan> = (0..nv.div_ceil(VERTICES_PER_TASK))
        .into_par_iter()
        .map(|task| {
            let mut acc = FaceScan::default();
            let mut bucket: Vec<(u64, u32)> = Vec::new();
            let first = task * VERTICES_PER_TASK;
            let mut start = if first == 0 {
                0
            } else {
                ends[first - 1].load(Relaxed)
            };
            for end in &ends[first..(first + VERTICES_PER_TASK).min(nv)] {
                let end = end.load(Relaxed);
                bucket.clear();
                bucket.extend(
                    (start..end).map(|s| (others[s].load(Relaxed), payloads[s].load(Relaxed))),
                );
                start = end;
                bucket.sort_unstable();
                let mut i = 0;
                while i < bucket.len() {
                    let mut j = i + 1;
                    while j < bucket.len() && bucket[j].0 == bucket[i].0 {
                        j += 1;
                    }
                    visit(&mut acc, &bucket[i..j]);
                    i = j;
                }
            }
            acc
        })
        .collect();

    let mut total = FaceScan::default();
    for (r, list) in total.boundary.iter_mut().enumerate() {
        list.reserve(parts.iter().map(|p| p.boundary[r].len()).sum());
    }
    for part in parts {
        total.overshared += part.overshared;
        total.conflicts += part.conflicts;
        total.interface += part.interface;
        for (list, more) in total.boundary.iter_mut().zip(part.boundary) {
            list.extend(more);
        }
    }
    total
}

/// Number of boundary faces (oriented tuples of `m` vertices) that have a sub-face not shared by
/// exactly two faces with opposite orientations.
fn count_open_faces(faces: &[[u32; 3]], m: usize) -> usize {
    assert!(
        faces.len() < 1 << 31,
        "dcmesh::check: too many boundary faces"
    );
    let mut keys: Vec<u128> = faces
        .par_iter()
        .enumerate()
        .flat_map_iter(|(f, face)| {
            let face = &face[..m];
            (0..m).map(move |j| {
                let mut sub = without(face, j);
                let sub = &mut sub[..m - 1];
                let bit = parity(sub) ^ (j % 2 == 1);
                sort_small(sub);
                (pack(sub) << 32) | ((f as u128) << 1) | u128::from(bit)
            })
        })
        .collect();
    keys.par_sort_unstable();
    let bad = scan_groups(&keys, 32, Vec::new, |bad: &mut Vec<u32>, group| {
        let closed = group.len() == 2 && (group[0] ^ group[1]) & 1 == 1;
        if !closed {
            bad.extend(group.iter().map(|&k| (k as u32) >> 1));
        }
    });
    let mut bad = bad.concat();
    bad.par_sort_unstable();
    bad.dedup();
    bad.len()
}

/// 3D: boundary vertices whose triangles form a closed fan that does not use all of them
/// (two or more fans: the surface is pinched there). Broken fans are left to
/// [`count_open_faces`].
fn count_pinched(triangles: &[[u32; 3]]) -> usize {
    pinched(triangles).len()
}

/// The vertices [`count_pinched`] counts.
fn pinched(triangles: &[[u32; 3]]) -> Vec<u32> {
    let mut keys: Vec<u128> = triangles
        .par_iter()
        .flat_map_iter(|&[a, b, c]| {
            [(a, b, c), (b, c, a), (c, a, b)].map(|(v, next, prev)| {
                (u128::from(v) << 64) | (u128::from(next) << 32) | u128::from(prev)
            })
        })
        .collect();
    keys.par_sort_unstable();
    let next = |k: u128| (k >> 32) as u32;
    let prev = |k: u128| k as u32;
    let found = scan_groups(&keys, 64, Vec::new, |pinched: &mut Vec<u32>, fan| {
        let start = next(fan[0]);
        let mut current = prev(fan[0]);
        let mut steps = 1;
        while current != start && steps <= fan.len() {
            match fan.binary_search_by_key(&current, |&k| next(k)) {
                Ok(i) => current = prev(fan[i]),
                Err(_) => return,
            }
            steps += 1;
        }
        if current == start && steps < fan.len() {
            pinched.push((fan[0] >> 64) as u32);
        }
    });
    found.concat()
}

/// Vertices where a region's boundary surface is pinched (two or more closed fans of boundary
/// triangles meet there), over both regions: where the mesher refines to repair topology.
/// Empty for triangle meshes.
pub fn pinched_vertices<const N: usize>(mesh: &Mesh<N>) -> Vec<u32> {
    if N != 4 {
        return Vec::new();
    }
    let faces = scan_faces(mesh);
    let mut all: Vec<u32> = [Region::Interior, Region::Exterior]
        .iter()
        .flat_map(|&r| pinched(&scanned_boundary(mesh, &faces, r)))
        .collect();
    all.sort_unstable();
    all.dedup();
    all
}

/// Which planes of the root box a point lies on.
struct BoxPlanes {
    min: DVec3,
    max: DVec3,
    tolerance: f64,
    axes: usize,
}

impl BoxPlanes {
    fn new(min: DVec3, max: DVec3, axes: usize) -> Self {
        let diagonal = (max - min)
            .truncate()
            .extend(if axes == 3 { max.z - min.z } else { 0.0 });
        BoxPlanes {
            min,
            max,
            tolerance: BOX_TOLERANCE * diagonal.length(),
            axes,
        }
    }

    /// Bit `2 * axis + side` set for every box plane `p` lies on.
    #[inline]
    fn planes(&self, p: DVec3) -> u8 {
        let mut mask = 0;
        for axis in 0..self.axes {
            if (p[axis] - self.min[axis]).abs() <= self.tolerance {
                mask |= 1 << (2 * axis);
            }
            if (p[axis] - self.max[axis]).abs() <= self.tolerance {
                mask |= 1 << (2 * axis + 1);
            }
        }
        mask
    }

    /// True when all the points lie on one common box plane.
    fn on_one_plane(&self, points: impl Iterator<Item = DVec3>) -> bool {
        points.fold(u8::MAX, |mask, p| mask & self.planes(p)) != 0
    }
}

// ---------------------------------------------------------------------------------------------
// The checker
// ---------------------------------------------------------------------------------------------

struct ElementPass {
    non_positive: usize,
    first_non_positive: Option<usize>,
    invalid: usize,
    count: [usize; 2],
    measure: [f64; 2],
    angles: [AngleAcc; 2],
}

/// Checks the invariants of `mesh` (see the module documentation) and gathers its statistics.
///
/// `distance_to_input`, when given, is evaluated on the interface vertices (both regions
/// present) or on the boundary vertices off the root box (one region present).
pub fn check<const N: usize>(
    mesh: &Mesh<N>,
    options: &CheckOptions,
    distance_to_input: Option<&(dyn Fn(DVec3) -> f64 + Sync)>,
) -> MeshCheck {
    supported!(N);
    let target = target_for::<N>();
    let vertices = &mesh.vertices;

    // Pass 1: orientation, measures and angles, per element.
    let parts: Vec<ElementPass> = mesh
        .elements
        .par_chunks(CHUNK)
        .enumerate()
        .map(|(c, chunk)| {
            let mut acc = ElementPass {
                non_positive: 0,
                first_non_positive: None,
                invalid: 0,
                count: [0; 2],
                measure: [0.0; 2],
                angles: [AngleAcc::new(target), AngleAcc::new(target)],
            };
            for (k, element) in chunk.iter().enumerate() {
                let e = c * CHUNK + k;
                let Some(points) = element_points(vertices, element) else {
                    acc.invalid += 1;
                    continue;
                };
                let r = region_index(region_of(mesh, e));
                acc.count[r] += 1;
                let measure = measure_of(&points);
                if measure.is_nan() || measure <= 0.0 {
                    acc.non_positive += 1;
                    acc.first_non_positive.get_or_insert(e);
                }
                if measure.is_finite() {
                    acc.measure[r] += measure;
                }
                add_element_angles(&points, &mut acc.angles[r]);
            }
            acc
        })
        .collect();
    let mut non_positive = 0;
    let mut first_non_positive = None;
    let mut invalid_elements = 0;
    let mut count = [0; 2];
    let mut measure = [0.0; 2];
    let mut angles = [AngleAcc::new(target), AngleAcc::new(target)];
    for part in &parts {
        non_positive += part.non_positive;
        first_non_positive = first_non_positive.or(part.first_non_positive);
        invalid_elements += part.invalid;
        for r in 0..2 {
            count[r] += part.count[r];
            measure[r] += part.measure[r];
            angles[r].merge(&part.angles[r]);
        }
    }
    let mut all_angles = angles[0].clone();
    all_angles.merge(&angles[1]);
    let both_regions = count[0] > 0 && count[1] > 0;

    // Pass 2: face matching.
    let faces = scan_faces(mesh);
    let tuples: [Vec<[u32; 3]>; 2] = faces.boundary.each_ref().map(|list| {
        list.par_iter()
            .map(|f| oriented_face(&mesh.elements[f.element()], f.local()))
            .collect()
    });

    // Pass 3: closure of each region's boundary.
    let mut open_boundary = 0;
    let mut pinched_vertices = 0;
    for list in &tuples {
        open_boundary += count_open_faces(list, N - 1);
        if N == 4 {
            pinched_vertices += count_pinched(list);
        }
    }

    // Pass 4: the two regions meet exactly, or on the root box.
    let axes = N - 1;
    let box_planes = match options.domain {
        Some((min, max)) => Some(BoxPlanes::new(min, max, axes)),
        None if both_regions => {
            let (min, max) = (0..2)
                .into_par_iter()
                .flat_map_iter(|r| {
                    let tuples = &tuples[r];
                    faces.boundary[r]
                        .iter()
                        .zip(tuples)
                        .filter(|(f, _)| !f.interface)
                        .flat_map(|(_, t)| t[..N - 1].iter().map(|&v| vertices[v as usize]))
                })
                .fold(
                    || (DVec3::INFINITY, DVec3::NEG_INFINITY),
                    |(lo, hi), p| (lo.min(p), hi.max(p)),
                )
                .reduce(
                    || (DVec3::INFINITY, DVec3::NEG_INFINITY),
                    |(a, b), (c, d)| (a.min(c), b.max(d)),
                );
            (min.cmple(max).all()).then(|| BoxPlanes::new(min, max, axes))
        }
        None => None,
    };
    let unmatched_boundary = if both_regions {
        (0..2)
            .map(|r| {
                faces.boundary[r]
                    .par_iter()
                    .zip(&tuples[r])
                    .filter(|(f, t)| {
                        !f.interface
                            && !box_planes.as_ref().is_some_and(|planes| {
                                planes
                                    .on_one_plane(t[..N - 1].iter().map(|&v| vertices[v as usize]))
                            })
                    })
                    .count()
            })
            .sum()
    } else {
        0
    };

    // Pass 5: tiling.
    let box_measure: Option<f64> = options
        .domain
        .map(|(min, max)| (max - min).to_array()[..axes].iter().product());
    let tiling_error = match box_measure {
        Some(b) if both_regions => Some((measure[0] + measure[1] - b).abs() / b),
        _ => None,
    };

    // Pass 6: boundary vertices against the input.
    let (max_boundary_distance, far_boundary_vertices) = match distance_to_input {
        Some(distance) if count[0] + count[1] > 0 => {
            let mut measured: Vec<u32> = if both_regions {
                faces.boundary[0]
                    .iter()
                    .zip(&tuples[0])
                    .filter(|(f, _)| f.interface)
                    .flat_map(|(_, t)| t[..N - 1].iter().copied())
                    .collect()
            } else {
                let r = if count[0] > 0 { 0 } else { 1 };
                // With one region, `box_planes` is the domain's (if any).
                let on_box = |v: u32| {
                    box_planes
                        .as_ref()
                        .is_some_and(|b| b.planes(vertices[v as usize]) != 0)
                };
                tuples[r]
                    .iter()
                    .flat_map(|t| t[..N - 1].iter().copied())
                    .filter(|&v| !on_box(v))
                    .collect()
            };
            measured.par_sort_unstable();
            measured.dedup();
            if measured.is_empty() {
                (None, 0)
            } else {
                let tolerance = options.boundary_tolerance;
                let (max, far) = measured
                    .par_iter()
                    .map(|&v| {
                        let d = distance(vertices[v as usize]);
                        if d.is_nan() { f64::INFINITY } else { d }
                    })
                    .fold(
                        || (0.0f64, 0usize),
                        |(max, far), d| (max.max(d), far + usize::from(d > tolerance)),
                    )
                    .reduce(|| (0.0, 0), |(a, b), (c, d)| (a.max(c), b + d));
                (Some(max), far)
            }
        }
        _ => (None, 0),
    };

    MeshCheck {
        vertices: vertices.len(),
        elements: mesh.elements.len(),
        interior_elements: count[0],
        exterior_elements: count[1],
        invalid_elements,
        regions_mismatch: mesh.regions.len() != mesh.elements.len(),
        non_positive,
        first_non_positive,
        overshared_faces: faces.overshared,
        orientation_conflicts: faces.conflicts,
        open_boundary,
        pinched_vertices,
        interface_faces: faces.interface,
        interior_boundary_faces: faces.boundary[0].len(),
        exterior_boundary_faces: faces.boundary[1].len(),
        unmatched_boundary,
        measure_interior: measure[0],
        measure_exterior: measure[1],
        box_measure,
        tiling_error,
        max_boundary_distance,
        far_boundary_vertices,
        angles: all_angles.finish(),
        angles_interior: angles[0].finish(),
        angles_exterior: angles[1].finish(),
    }
}

// ---------------------------------------------------------------------------------------------
// Region boundaries
// ---------------------------------------------------------------------------------------------

fn boundary_tuples<const N: usize>(mesh: &Mesh<N>, region: Region) -> Vec<[u32; 3]> {
    scanned_boundary(mesh, &scan_faces(mesh), region)
}

/// [`boundary_tuples`] from a face scan already made.
fn scanned_boundary<const N: usize>(
    mesh: &Mesh<N>,
    faces: &FaceScan,
    region: Region,
) -> Vec<[u32; 3]> {
    faces.boundary[region_index(region)]
        .par_iter()
        .map(|f| oriented_face(&mesh.elements[f.element()], f.local()))
        .collect()
}

/// Boundary faces of the sub-mesh of `region`, oriented outward (counter-clockwise edges in
/// 2D, triangles with outward normals in 3D), `N - 1` vertex indices each. Faces on the root
/// box and interface faces are included; faces in more than two elements are left out.
pub fn region_boundary<const N: usize>(mesh: &Mesh<N>, region: Region) -> Vec<Vec<u32>> {
    supported!(N);
    boundary_tuples(mesh, region)
        .into_iter()
        .map(|t| t[..N - 1].to_vec())
        .collect()
}

/// Boundary edges of a region of a triangle mesh, oriented so that the region is on their left
/// (outer loops counter-clockwise, holes clockwise).
pub fn boundary_edges(mesh: &TriMesh, region: Region) -> Vec<[u32; 2]> {
    boundary_tuples(mesh, region)
        .into_iter()
        .map(|[a, b, _]| [a, b])
        .collect()
}

/// Boundary triangles of a region of a tetrahedral mesh, with outward normals.
pub fn boundary_triangles(mesh: &TetMesh, region: Region) -> Vec<[u32; 3]> {
    boundary_tuples(mesh, region)
}

/// [`boundary_edges`] as point pairs in the xy plane, e.g. for [`hausdorff_2d`].
pub fn boundary_segments(mesh: &TriMesh, region: Region) -> Vec<[DVec2; 2]> {
    boundary_edges(mesh, region)
        .into_iter()
        .map(|e| e.map(|v| mesh.vertices[v as usize].truncate()))
        .collect()
}

/// [`boundary_triangles`] as points, e.g. for [`hausdorff_3d`].
pub fn boundary_surface(mesh: &TetMesh, region: Region) -> Vec<[DVec3; 3]> {
    boundary_triangles(mesh, region)
        .into_iter()
        .map(|t| t.map(|v| mesh.vertices[v as usize]))
        .collect()
}

// ---------------------------------------------------------------------------------------------
// Hausdorff distances
// ---------------------------------------------------------------------------------------------

/// Most samples taken on one side of [`hausdorff_2d`].
const MAX_SAMPLES_2D: f64 = (1 << 22) as f64;
/// Most samples on one segment.
const MAX_SAMPLES_PER_SEGMENT: f64 = 1024.0;

/// Symmetric Hausdorff distance between mesh boundary segments and closed input polylines
/// (each loop closes from its last point to its first), absolute.
///
/// Both sides are sampled at their vertices and at points spaced about 1/8 of the mean segment
/// length (at most 1024 per segment, about 4 million per side); each sample is measured against
/// the exact segments of the other side through a uniform grid hash. 0 when both sides are
/// empty, infinite when one is.
pub fn hausdorff_2d(mesh_segments: &[[DVec2; 2]], input_polylines: &[Vec<DVec2>]) -> f64 {
    let input: Vec<[DVec2; 2]> = input_polylines
        .iter()
        .flat_map(|l| (0..l.len()).map(move |i| [l[i], l[(i + 1) % l.len()]]))
        .collect();
    match (mesh_segments.is_empty(), input.is_empty()) {
        (true, true) => return 0.0,
        (true, false) | (false, true) => return f64::INFINITY,
        _ => {}
    }
    let length = |s: &[DVec2; 2]| s[0].distance(s[1]);
    let total: f64 = mesh_segments.par_iter().chain(&input).map(length).sum();
    let mean = total / (mesh_segments.len() + input.len()) as f64;
    let spacing = mean / 8.0;
    let mesh_grid = SegmentGrid::new(mesh_segments);
    let input_grid = SegmentGrid::new(&input);
    directed_2d(mesh_segments, &input_grid, spacing).max(directed_2d(&input, &mesh_grid, spacing))
}

fn directed_2d(from: &[[DVec2; 2]], to: &SegmentGrid, spacing: f64) -> f64 {
    let pieces = |s: &[DVec2; 2], spacing: f64| -> usize {
        let n = s[0].distance(s[1]) / spacing;
        if n.is_finite() {
            n.ceil().clamp(1.0, MAX_SAMPLES_PER_SEGMENT) as usize
        } else {
            1
        }
    };
    let mut spacing = spacing;
    let samples: usize = from.par_iter().map(|s| pieces(s, spacing) + 1).sum();
    if samples as f64 > MAX_SAMPLES_2D {
        spacing *= samples as f64 / MAX_SAMPLES_2D;
    }
    from.par_iter()
        .map(|s| {
            let n = pieces(s, spacing);
            (0..=n)
                .map(|k| to.distance(s[0].lerp(s[1], k as f64 / n as f64)))
                .fold(0.0, f64::max)
        })
        .reduce(|| 0.0, f64::max)
}

#[inline]
fn point_segment_distance2(p: DVec2, a: DVec2, b: DVec2) -> f64 {
    let ab = b - a;
    let l2 = ab.length_squared();
    let t = if l2 > 0.0 {
        ((p - a).dot(ab) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a + ab * t).distance_squared(p)
}

/// Segments hashed into a uniform grid of cells about one mean segment length wide; only
/// occupied cells are stored (sorted `(cell key, segment)` pairs).
struct SegmentGrid<'a> {
    segments: &'a [[DVec2; 2]],
    origin: DVec2,
    cell: f64,
    dims: [i64; 2],
    entries: Vec<(u64, u32)>,
    /// Occupied cells: key and range of `entries`.
    occupied: Vec<(u64, Range<usize>)>,
}

impl<'a> SegmentGrid<'a> {
    fn new(segments: &'a [[DVec2; 2]]) -> Self {
        let (lo, hi) = segments
            .iter()
            .flatten()
            .filter(|p| p.is_finite())
            .fold((DVec2::INFINITY, DVec2::NEG_INFINITY), |(lo, hi), &p| {
                (lo.min(p), hi.max(p))
            });
        let (lo, hi) = if lo.cmple(hi).all() {
            (lo, hi)
        } else {
            (DVec2::ZERO, DVec2::ZERO)
        };
        let extent = hi - lo;
        let total: f64 = segments
            .iter()
            .map(|s| s[0].distance(s[1]))
            .filter(|l| l.is_finite())
            .sum();
        let mut cell =
            (total / segments.len().max(1) as f64).max(extent.max_element() / f64::from(1 << 20));
        if !(cell > 0.0 && cell.is_finite()) {
            cell = 1.0;
        }
        let dims = [(extent.x / cell) as i64 + 1, (extent.y / cell) as i64 + 1];
        let mut grid = SegmentGrid {
            segments,
            origin: lo,
            cell,
            dims,
            entries: Vec::new(),
            occupied: Vec::new(),
        };
        let mut entries: Vec<(u64, u32)> = segments
            .par_iter()
            .enumerate()
            .flat_map_iter(|(s, &[a, b])| {
                let mut cells = Vec::new();
                if a.is_finite() && b.is_finite() {
                    // Pieces no longer than a cell touch at most 2 x 2 cells each.
                    let n = (a.distance(b) / cell).ceil().clamp(1.0, 1e7) as usize;
                    for k in 0..n {
                        let p = a.lerp(b, k as f64 / n as f64);
                        let q = a.lerp(b, (k + 1) as f64 / n as f64);
                        let (c0, c1) = (grid.cell_of(p.min(q)), grid.cell_of(p.max(q)));
                        for x in c0[0].max(0)..=c1[0].min(dims[0] - 1) {
                            for y in c0[1].max(0)..=c1[1].min(dims[1] - 1) {
                                cells.push((Self::key(x, y), s as u32));
                            }
                        }
                    }
                    cells.dedup();
                }
                cells
            })
            .collect();
        entries.par_sort_unstable();
        entries.dedup();
        let mut occupied: Vec<(u64, Range<usize>)> = Vec::new();
        for (i, &(key, _)) in entries.iter().enumerate() {
            match occupied.last_mut() {
                Some((last, range)) if *last == key => range.end = i + 1,
                _ => occupied.push((key, i..i + 1)),
            }
        }
        grid.entries = entries;
        grid.occupied = occupied;
        grid
    }

    #[inline]
    fn key(x: i64, y: i64) -> u64 {
        ((x as u64) << 32) | (y as u64 & 0xffff_ffff)
    }

    #[inline]
    fn cell_of(&self, p: DVec2) -> [i64; 2] {
        let c = ((p - self.origin) / self.cell).floor();
        let limit = (1i64 << 40) as f64;
        [
            c.x.clamp(-limit, limit) as i64,
            c.y.clamp(-limit, limit) as i64,
        ]
    }

    #[inline]
    fn visit_cell(&self, x: i64, y: i64, p: DVec2, best: &mut f64) {
        if x < 0 || y < 0 || x >= self.dims[0] || y >= self.dims[1] {
            return;
        }
        let key = Self::key(x, y);
        if let Ok(i) = self.occupied.binary_search_by_key(&key, |(k, _)| *k) {
            self.visit_range(self.occupied[i].1.clone(), p, best);
        }
    }

    #[inline]
    fn visit_range(&self, range: Range<usize>, p: DVec2, best: &mut f64) {
        for &(_, s) in &self.entries[range] {
            let [a, b] = self.segments[s as usize];
            *best = best.min(point_segment_distance2(p, a, b));
        }
    }

    /// Distance from `p` to the nearest segment: rings of cells around `p` until the nearest
    /// segment found is closer than any unvisited cell; a scan of the occupied cells when the
    /// rings get larger than that.
    fn distance(&self, p: DVec2) -> f64 {
        if self.occupied.is_empty() {
            return f64::INFINITY;
        }
        let [cx, cy] = self.cell_of(p);
        let [nx, ny] = self.dims;
        let first = 0.max(-cx).max(cx - (nx - 1)).max(-cy).max(cy - (ny - 1));
        let last = cx.max(nx - 1 - cx).max(cy).max(ny - 1 - cy).max(first);
        let mut best = f64::INFINITY;
        for r in first..=last {
            if 8 * r as usize > self.occupied.len() {
                return self.scan_all(p, best).sqrt();
            }
            if r == 0 {
                self.visit_cell(cx, cy, p, &mut best);
            } else {
                for x in (cx - r).max(0)..=(cx + r).min(nx - 1) {
                    self.visit_cell(x, cy - r, p, &mut best);
                    self.visit_cell(x, cy + r, p, &mut best);
                }
                for y in (cy - r + 1).max(0)..=(cy + r - 1).min(ny - 1) {
                    self.visit_cell(cx - r, y, p, &mut best);
                    self.visit_cell(cx + r, y, p, &mut best);
                }
            }
            // Cells beyond ring r are at least r cells away from the cell holding p.
            let bound = r as f64 * self.cell * (1.0 - 1e-12);
            if best <= bound * bound {
                break;
            }
        }
        best.sqrt()
    }

    fn scan_all(&self, p: DVec2, mut best: f64) -> f64 {
        for (key, range) in &self.occupied {
            let lo = self.origin
                + DVec2::new((key >> 32) as f64, (key & 0xffff_ffff) as f64) * self.cell;
            let gap = (lo - p)
                .max(p - (lo + DVec2::splat(self.cell)))
                .max(DVec2::ZERO);
            if gap.length_squared() < best {
                self.visit_range(range.clone(), p, &mut best);
            }
        }
        best
    }
}

/// Symmetric Hausdorff distance between two triangle sets, absolute: vertices, edge midpoints
/// and centroids of each side are measured against the exact triangles of the other side
/// through a bounding volume hierarchy. 0 when both sides are empty, infinite when one is.
pub fn hausdorff_3d(mesh_triangles: &[[DVec3; 3]], input_triangles: &[[DVec3; 3]]) -> f64 {
    match (mesh_triangles.is_empty(), input_triangles.is_empty()) {
        (true, true) => return 0.0,
        (true, false) | (false, true) => return f64::INFINITY,
        _ => {}
    }
    let mesh_bvh = TriangleBvh::new(mesh_triangles);
    let input_bvh = TriangleBvh::new(input_triangles);
    directed_3d(mesh_triangles, &input_bvh).max(directed_3d(input_triangles, &mesh_bvh))
}

fn directed_3d(from: &[[DVec3; 3]], to: &TriangleBvh) -> f64 {
    from.par_iter()
        .map(|&[a, b, c]| {
            let samples = [
                a,
                b,
                c,
                (a + b) * 0.5,
                (b + c) * 0.5,
                (c + a) * 0.5,
                (a + b + c) / 3.0,
            ];
            samples
                .iter()
                .map(|&p| to.distance2(p))
                .fold(0.0, f64::max)
                .sqrt()
        })
        .reduce(|| 0.0, f64::max)
}

/// Squared distance from `p` to triangle `abc` (closest point by Voronoi region of the
/// triangle's features).
fn point_triangle_distance2(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> f64 {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return ap.length_squared();
    }
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return bp.length_squared();
    }
    let cp = p - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return cp.length_squared();
    }
    let vc = d1 * d4 - d3 * d2;
    let vb = d5 * d2 - d1 * d6;
    let va = d3 * d6 - d5 * d4;
    let closest = if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        a + ab * (d1 / (d1 - d3))
    } else if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        a + ac * (d2 / (d2 - d6))
    } else if va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0 {
        b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)))
    } else {
        let sum = va + vb + vc;
        a + ab * (vb / sum) + ac * (vc / sum)
    };
    let d = closest.distance_squared(p);
    if d.is_finite() {
        d
    } else {
        // Degenerate triangle: the nearest of its edges.
        let edge = |u: DVec3, v: DVec3| {
            let uv = v - u;
            let l2 = uv.length_squared();
            let t = if l2 > 0.0 {
                ((p - u).dot(uv) / l2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            (u + uv * t).distance_squared(p)
        };
        edge(a, b).min(edge(b, c)).min(edge(c, a))
    }
}

struct BvhNode {
    min: DVec3,
    max: DVec3,
    /// Leaf: first triangle in `order`; inner node: index of the left child (right = left + 1).
    start: u32,
    /// Leaf: number of triangles; 0 for an inner node.
    count: u32,
}

/// A median-split bounding volume hierarchy over triangles, for closest-distance queries.
struct TriangleBvh<'a> {
    triangles: &'a [[DVec3; 3]],
    order: Vec<u32>,
    nodes: Vec<BvhNode>,
}

impl<'a> TriangleBvh<'a> {
    const LEAF: usize = 4;

    fn new(triangles: &'a [[DVec3; 3]]) -> Self {
        let centroids: Vec<DVec3> = triangles
            .par_iter()
            .map(|&[a, b, c]| (a + b + c) / 3.0)
            .collect();
        let mut order: Vec<u32> = (0..triangles.len() as u32).collect();
        let mut nodes = vec![BvhNode {
            min: DVec3::ZERO,
            max: DVec3::ZERO,
            start: 0,
            count: 0,
        }];
        let mut stack = vec![(0usize, 0usize, triangles.len())];
        while let Some((node, start, end)) = stack.pop() {
            let items = &mut order[start..end];
            let (min, max) = items
                .iter()
                .flat_map(|&t| triangles[t as usize])
                .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), p| {
                    (lo.min(p), hi.max(p))
                });
            nodes[node].min = min;
            nodes[node].max = max;
            if items.len() <= Self::LEAF {
                nodes[node].start = start as u32;
                nodes[node].count = items.len() as u32;
                continue;
            }
            let (clo, chi) = items
                .iter()
                .map(|&t| centroids[t as usize])
                .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), p| {
                    (lo.min(p), hi.max(p))
                });
            let extent = chi - clo;
            let axis = if extent.x >= extent.y && extent.x >= extent.z {
                0
            } else if extent.y >= extent.z {
                1
            } else {
                2
            };
            let mid = items.len() / 2;
            items.select_nth_unstable_by(mid, |&s, &t| {
                centroids[s as usize][axis].total_cmp(&centroids[t as usize][axis])
            });
            let left = nodes.len();
            nodes[node].start = left as u32;
            nodes[node].count = 0;
            for _ in 0..2 {
                nodes.push(BvhNode {
                    min: DVec3::ZERO,
                    max: DVec3::ZERO,
                    start: 0,
                    count: 0,
                });
            }
            stack.push((left, start, start + mid));
            stack.push((left + 1, start + mid, end));
        }
        TriangleBvh {
            triangles,
            order,
            nodes,
        }
    }

    #[inline]
    fn box_distance2(node: &BvhNode, p: DVec3) -> f64 {
        (node.min - p)
            .max(p - node.max)
            .max(DVec3::ZERO)
            .length_squared()
    }

    /// Squared distance from `p` to the nearest triangle.
    fn distance2(&self, p: DVec3) -> f64 {
        let mut best = f64::INFINITY;
        let mut stack = vec![0usize];
        while let Some(n) = stack.pop() {
            let node = &self.nodes[n];
            let gap = Self::box_distance2(node, p);
            if gap.is_nan() || gap >= best {
                continue;
            }
            if node.count > 0 {
                let range = node.start as usize..(node.start + node.count) as usize;
                for &t in &self.order[range] {
                    let [a, b, c] = self.triangles[t as usize];
                    best = best.min(point_triangle_distance2(p, a, b, c));
                }
            } else {
                let left = node.start as usize;
                let dl = Self::box_distance2(&self.nodes[left], p);
                let dr = Self::box_distance2(&self.nodes[left + 1], p);
                // Nearer child last, so that it is visited first.
                if dl < dr {
                    stack.push(left + 1);
                    stack.push(left);
                } else {
                    stack.push(left);
                    stack.push(left + 1);
                }
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn tri(vertices: Vec<DVec3>, elements: Vec<[u32; 3]>) -> TriMesh {
        let regions = vec![Region::Interior; elements.len()];
        TriMesh {
            vertices,
            elements,
            regions,
        }
    }

    fn v2(x: f64, y: f64) -> DVec3 {
        DVec3::new(x, y, 0.0)
    }

    fn unit_square() -> TriMesh {
        tri(
            vec![v2(0.0, 0.0), v2(1.0, 0.0), v2(1.0, 1.0), v2(0.0, 1.0)],
            vec![[0, 1, 2], [0, 2, 3]],
        )
    }

    fn naive_volume(p: [DVec3; 4]) -> f64 {
        (p[1] - p[0]).cross(p[2] - p[0]).dot(p[3] - p[0]) / 6.0
    }

    /// Makes every tet positive by swapping two vertices where needed.
    fn orient(vertices: &[DVec3], elements: &mut [[u32; 4]]) {
        for t in elements {
            if naive_volume(t.map(|v| vertices[v as usize])) < 0.0 {
                t.swap(2, 3);
            }
        }
    }

    fn cube_corners(origin: DVec3, size: f64) -> Vec<DVec3> {
        (0..8)
            .map(|b| {
                origin
                    + size
                        * DVec3::new((b & 1) as f64, ((b >> 1) & 1) as f64, ((b >> 2) & 1) as f64)
            })
            .collect()
    }

    /// The six tets of a cube around its 0-7 diagonal (corner `b` has x, y, z = bits of `b`).
    const KUHN: [[usize; 3]; 6] = [
        [0, 1, 2],
        [0, 2, 1],
        [1, 0, 2],
        [1, 2, 0],
        [2, 0, 1],
        [2, 1, 0],
    ];

    fn kuhn_tets(corner: impl Fn(usize) -> u32) -> [[u32; 4]; 6] {
        KUHN.map(|axes| {
            let a = 1 << axes[0];
            let b = a | (1 << axes[1]);
            [corner(0), corner(a), corner(b), corner(7)]
        })
    }

    /// A `k`^3 grid of unit cubes, 6 tets each; cubes whose centre is within `radius` of the
    /// grid centre are interior.
    fn cube_grid(k: usize, radius: f64) -> TetMesh {
        let n = k + 1;
        let index = |x: usize, y: usize, z: usize| (x + n * (y + n * z)) as u32;
        let mut vertices = Vec::with_capacity(n * n * n);
        for z in 0..n {
            for y in 0..n {
                for x in 0..n {
                    vertices.push(DVec3::new(x as f64, y as f64, z as f64));
                }
            }
        }
        let mut elements = Vec::with_capacity(6 * k * k * k);
        let mut regions = Vec::with_capacity(6 * k * k * k);
        let centre = DVec3::splat(k as f64 / 2.0);
        for z in 0..k {
            for y in 0..k {
                for x in 0..k {
                    let corner =
                        |b: usize| index(x + (b & 1), y + ((b >> 1) & 1), z + ((b >> 2) & 1));
                    let region = if (DVec3::new(x as f64, y as f64, z as f64) + 0.5)
                        .distance(centre)
                        < radius
                    {
                        Region::Interior
                    } else {
                        Region::Exterior
                    };
                    elements.extend(kuhn_tets(corner));
                    regions.extend([region; 6]);
                }
            }
        }
        orient(&vertices, &mut elements);
        TetMesh {
            vertices,
            elements,
            regions,
        }
    }

    #[test]
    fn unit_square_is_valid() {
        let c = check(&unit_square(), &CheckOptions::default(), None);
        c.assert_valid();
        assert_eq!(
            (c.vertices, c.elements, c.interior_boundary_faces),
            (4, 2, 4)
        );
        assert_eq!(c.measure_interior, 1.0);
        assert_eq!(c.angles.count, 6);
        assert_eq!(c.tiling_error, None);
    }

    #[test]
    fn unit_square_tiles_its_box() {
        let options = CheckOptions::with_domain(DVec3::ZERO, DVec3::new(1.0, 1.0, 0.0));
        let mut mesh = unit_square();
        mesh.regions[1] = Region::Exterior;
        let c = check(&mesh, &options, None);
        c.assert_valid();
        assert_eq!(c.box_measure, Some(1.0));
        assert_eq!(c.tiling_error, Some(0.0));
        assert_eq!(c.interface_faces, 1);
        assert_eq!(c.unmatched_boundary, 0);
    }

    #[test]
    fn flipped_triangle_is_reported() {
        let mut mesh = unit_square();
        mesh.elements[1] = [0, 3, 2];
        let c = check(&mesh, &CheckOptions::default(), None);
        assert_eq!(c.non_positive, 1);
        assert_eq!(c.first_non_positive, Some(1));
        assert_eq!(c.orientation_conflicts, 1);
        assert!(!c.is_valid());
        let problems = c.problems().join("\n");
        assert!(
            problems.contains("non-positive") && problems.contains("same orientation"),
            "{problems}"
        );
    }

    #[test]
    #[should_panic(expected = "overlap")]
    fn assert_valid_panics_with_the_problems() {
        let mut mesh = unit_square();
        mesh.elements[1] = [0, 3, 2];
        check(&mesh, &CheckOptions::default(), None).assert_valid();
    }

    #[test]
    fn duplicated_triangle_is_overshared() {
        let mut mesh = unit_square();
        mesh.elements.push([0, 1, 2]);
        mesh.regions.push(Region::Interior);
        let c = check(&mesh, &CheckOptions::default(), None);
        assert_eq!(c.non_positive, 0);
        // Edge (2, 0) is in three triangles, edges (0, 1) and (1, 2) in two of the same
        // orientation.
        assert_eq!(c.overshared_faces, 1);
        assert_eq!(c.orientation_conflicts, 2);
        assert!(!c.is_valid());
    }

    #[test]
    fn bad_indices_nan_and_missing_regions_are_reported() {
        let mut mesh = unit_square();
        mesh.elements.push([0, 1, 9]);
        let c = check(&mesh, &CheckOptions::default(), None);
        assert_eq!(c.invalid_elements, 1);
        assert!(c.regions_mismatch);
        assert_eq!(c.non_positive, 0);
        assert_eq!(c.open_boundary, 0);

        let mut mesh = unit_square();
        mesh.vertices[3].y = f64::NAN;
        let c = check(&mesh, &CheckOptions::default(), None);
        assert_eq!((c.non_positive, c.first_non_positive), (1, Some(1)));
        assert!(c.measure_interior.is_finite());
    }

    #[test]
    fn unused_vertices_are_fine() {
        let mut mesh = unit_square();
        mesh.vertices.push(v2(7.0, 7.0));
        mesh.vertices.insert(0, v2(-3.0, 2.0));
        for t in &mut mesh.elements {
            *t = t.map(|v| v + 1);
        }
        check(&mesh, &CheckOptions::default(), None).assert_valid();
    }

    #[test]
    fn open_and_pinched_2d_boundaries() {
        // Two triangles touching at one vertex: the boundary is two loops through it.
        let mesh = tri(
            vec![
                v2(0.0, 0.0),
                v2(1.0, 0.0),
                v2(0.0, 1.0),
                v2(-1.0, 0.0),
                v2(0.0, -1.0),
            ],
            vec![[0, 1, 2], [0, 3, 4]],
        );
        let c = check(&mesh, &CheckOptions::default(), None);
        assert_eq!(c.open_boundary, 4);
        assert!(!c.is_valid());
    }

    /// The square annulus [0, 3]^2 minus [1, 2]^2 (exterior) around the square [1, 2]^2
    /// (interior).
    fn square_annulus() -> TriMesh {
        let vertices = vec![
            v2(0.0, 0.0),
            v2(3.0, 0.0),
            v2(3.0, 3.0),
            v2(0.0, 3.0),
            v2(1.0, 1.0),
            v2(2.0, 1.0),
            v2(2.0, 2.0),
            v2(1.0, 2.0),
        ];
        let mut elements = vec![[4, 5, 6], [4, 6, 7]];
        let mut regions = vec![Region::Interior; 2];
        for i in 0..4u32 {
            let (o0, o1, i0, i1) = (i, (i + 1) % 4, i + 4, (i + 1) % 4 + 4);
            elements.push([o0, o1, i1]);
            elements.push([o0, i1, i0]);
            regions.extend([Region::Exterior; 2]);
        }
        TriMesh {
            vertices,
            elements,
            regions,
        }
    }

    fn distance_to_inner_square(p: DVec3) -> f64 {
        let corners =
            [v2(1.0, 1.0), v2(2.0, 1.0), v2(2.0, 2.0), v2(1.0, 2.0)].map(|c| c.truncate());
        (0..4)
            .map(|i| point_segment_distance2(p.truncate(), corners[i], corners[(i + 1) % 4]).sqrt())
            .fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn square_annulus_tiles_and_meets() {
        let mesh = square_annulus();
        let options = CheckOptions::with_domain(DVec3::ZERO, v2(3.0, 3.0));
        let c = check(&mesh, &options, Some(&distance_to_inner_square));
        c.assert_valid();
        assert_eq!(c.interface_faces, 4);
        assert_eq!(
            (c.interior_boundary_faces, c.exterior_boundary_faces),
            (4, 8)
        );
        assert_eq!((c.measure_interior, c.measure_exterior), (1.0, 8.0));
        assert_eq!(c.tiling_error, Some(0.0));
        assert_eq!(c.max_boundary_distance, Some(0.0));
        assert_eq!(c.far_boundary_vertices, 0);
        assert_eq!(
            c.angles_interior.count + c.angles_exterior.count,
            c.angles.count
        );

        // The same without the domain: box faces are found on the bounding box.
        let c = check(&mesh, &CheckOptions::default(), None);
        c.assert_valid();
        assert_eq!(c.tiling_error, None);

        // The interior boundary, counter-clockwise.
        let mut edges = boundary_edges(&mesh, Region::Interior);
        edges.sort();
        assert_eq!(edges, vec![[4, 5], [5, 6], [6, 7], [7, 4]]);
        let loops = region_boundary(&mesh, Region::Exterior);
        assert_eq!(loops.len(), 8);
        assert!(loops.contains(&vec![0, 1]) && loops.contains(&vec![5, 4]));
    }

    #[test]
    fn square_annulus_with_a_hole_or_a_moved_vertex() {
        let options = CheckOptions::with_domain(DVec3::ZERO, v2(3.0, 3.0));
        // A missing exterior triangle: a hole.
        let mut mesh = square_annulus();
        mesh.elements.pop();
        mesh.regions.pop();
        let c = check(&mesh, &options, Some(&distance_to_inner_square));
        // Two exterior edges and the interior edge facing the hole.
        assert_eq!(c.unmatched_boundary, 3);
        assert!((c.tiling_error.unwrap() - 0.5 / 9.0).abs() < 1e-15);
        // The hole touches the outer square at vertex 3: four exterior boundary edges meet there.
        assert_eq!(c.open_boundary, 4);
        assert!(!c.is_valid());

        // The interior loses its vertex 4 to a copy: the regions no longer share it.
        let mut mesh = square_annulus();
        mesh.vertices.push(mesh.vertices[4]);
        for (t, r) in mesh.elements.iter_mut().zip(&mesh.regions) {
            if *r == Region::Interior {
                *t = t.map(|v| if v == 4 { 8 } else { v });
            }
        }
        let c = check(&mesh, &options, None);
        assert_eq!(c.interface_faces, 2);
        assert_eq!(c.unmatched_boundary, 4);
        assert!(c.tiling_error.unwrap() < 1e-15);

        // A boundary vertex off the input.
        let mut mesh = square_annulus();
        mesh.vertices[6] = v2(2.01, 2.0);
        let c = check(&mesh, &options, Some(&distance_to_inner_square));
        assert_eq!(c.far_boundary_vertices, 1);
        assert!((c.max_boundary_distance.unwrap() - 0.01).abs() < 1e-12);
        assert!(!c.is_valid());
    }

    #[test]
    fn one_region_measures_boundary_vertices_off_the_box() {
        let mesh = square_annulus();
        let exterior = mesh.region(Region::Exterior);
        let options = CheckOptions::with_domain(DVec3::ZERO, v2(3.0, 3.0));
        let c = check(&exterior, &options, Some(&distance_to_inner_square));
        c.assert_valid();
        assert_eq!(c.max_boundary_distance, Some(0.0));
        assert_eq!(c.unmatched_boundary, 0);
        assert_eq!(c.tiling_error, None);
        // Without the box, the outer square counts as boundary too.
        let c = check(
            &exterior,
            &CheckOptions::default(),
            Some(&distance_to_inner_square),
        );
        assert_eq!(c.far_boundary_vertices, 4);
    }

    #[test]
    fn two_tets_sharing_a_face() {
        let vertices = vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z, DVec3::ONE];
        let mut elements = vec![[0, 1, 2, 3], [1, 2, 3, 4]];
        orient(&vertices, &mut elements);
        let mesh = TetMesh {
            vertices,
            elements,
            regions: vec![Region::Interior; 2],
        };
        let c = check(&mesh, &CheckOptions::default(), None);
        c.assert_valid();
        assert_eq!(c.interior_boundary_faces, 6);
        assert!((c.measure_interior - (1.0 / 6.0 + 1.0 / 3.0)).abs() < 1e-15);
        assert_eq!(c.angles.count, 12);
        let triangles = boundary_triangles(&mesh, Region::Interior);
        assert_eq!(triangles.len(), 6);
        // Outward normals: the surface encloses a positive volume.
        let volume: f64 = boundary_surface(&mesh, Region::Interior)
            .iter()
            .map(|&[a, b, c]| a.dot(b.cross(c)) / 6.0)
            .sum();
        assert!((volume - c.measure_interior).abs() < 1e-15);
    }

    #[test]
    fn cube_in_six_and_five_tets() {
        let vertices = cube_corners(DVec3::splat(-1.0), 2.0);
        let options = CheckOptions::with_domain(DVec3::splat(-1.0), DVec3::ONE);

        let mut six = kuhn_tets(|b| b as u32).to_vec();
        orient(&vertices, &mut six);
        let mut five = vec![
            [1, 2, 4, 7],
            [0, 1, 2, 4],
            [3, 1, 2, 7],
            [5, 1, 4, 7],
            [6, 2, 4, 7],
        ];
        orient(&vertices, &mut five);
        for elements in [six, five] {
            let mut mesh = TetMesh {
                vertices: vertices.clone(),
                elements,
                regions: Vec::new(),
            };
            // One tet inside: the last one (with five tets, the first is the central one, and
            // the corner tets left around it would only share edges).
            mesh.regions = vec![Region::Exterior; mesh.elements.len()];
            *mesh.regions.last_mut().unwrap() = Region::Interior;
            let c = check(&mesh, &options, None);
            c.assert_valid();
            assert_eq!(c.box_measure, Some(8.0));
            assert!(c.tiling_error.unwrap() < 1e-15);
            assert_eq!(c.unmatched_boundary, 0);
            assert_eq!(c.interior_boundary_faces, 4);
            assert!(c.interface_faces > 0);
        }
    }

    #[test]
    fn cube_grid_is_valid() {
        let mesh = cube_grid(6, 2.0);
        let options = CheckOptions::with_domain(DVec3::ZERO, DVec3::splat(6.0));
        let c = check(&mesh, &options, None);
        c.assert_valid();
        assert_eq!(c.elements, 6 * 216);
        assert!(c.interior_elements > 0 && c.exterior_elements > 0);
        assert!(c.tiling_error.unwrap() < 1e-14);
        assert_eq!(c.angles.count, 6 * c.elements as u64);
        // Kuhn tets have dihedral angles of 45, 60 and 90 degrees.
        assert!((c.angles.min_deg - 45.0).abs() < 1e-9 && (c.angles.max_deg - 90.0).abs() < 1e-9);
    }

    #[test]
    fn cube_grid_defects() {
        let options = CheckOptions::with_domain(DVec3::ZERO, DVec3::splat(3.0));
        // A missing tet inside: open boundary of the exterior? It is a cavity: closed, but
        // unmatched and not tiling.
        let mut mesh = cube_grid(3, 0.0);
        let removed = 6 * 13 + 2;
        mesh.elements.remove(removed);
        mesh.regions.remove(removed);
        mesh.regions[0] = Region::Interior;
        let c = check(&mesh, &options, None);
        assert_eq!(c.open_boundary, 0);
        assert_eq!(c.unmatched_boundary, 4);
        assert!(c.tiling_error.unwrap() > 1e-3);

        // Two cubes touching along an edge only: the boundary is not manifold there.
        let mut vertices = cube_corners(DVec3::ZERO, 1.0);
        vertices.extend(cube_corners(DVec3::ONE - DVec3::Z, 1.0));
        let mut elements = kuhn_tets(|b| b as u32).to_vec();
        elements.extend(kuhn_tets(|b| 8 + b as u32));
        // Glue the second cube's edge (0, 4) onto the first cube's edge (3, 7).
        for t in &mut elements {
            *t = t.map(|v| match v {
                8 => 3,
                12 => 7,
                v => v,
            });
        }
        orient(&vertices, &mut elements);
        let mesh = TetMesh {
            vertices: vertices.clone(),
            regions: vec![Region::Interior; 12],
            elements,
        };
        let c = check(&mesh, &CheckOptions::default(), None);
        assert_eq!(
            c.non_positive + c.overshared_faces + c.orientation_conflicts,
            0
        );
        assert!(c.open_boundary > 0);

        // Two cubes touching at one vertex: edge-manifold but pinched.
        let mut elements = kuhn_tets(|b| b as u32).to_vec();
        elements.extend(kuhn_tets(|b| if b == 0 { 7 } else { 7 + b as u32 }));
        let mut vertices = cube_corners(DVec3::ZERO, 1.0);
        vertices.extend(cube_corners(DVec3::ONE, 1.0)[1..].iter().copied());
        orient(&vertices, &mut elements);
        let mesh = TetMesh {
            vertices,
            regions: vec![Region::Interior; 12],
            elements,
        };
        let c = check(&mesh, &CheckOptions::default(), None);
        assert_eq!(c.open_boundary, 0);
        assert_eq!(c.pinched_vertices, 1);
        assert!(!c.is_valid());
    }

    #[test]
    fn zero_volume_sliver_is_non_positive() {
        let vertices = vec![
            DVec3::ZERO,
            DVec3::X,
            DVec3::Y,
            DVec3::new(1.0, 1.0, 0.0),
            DVec3::Z,
        ];
        let mesh = TetMesh {
            vertices,
            elements: vec![[0, 1, 2, 4], [1, 3, 2, 4], [0, 1, 3, 2]],
            regions: vec![Region::Interior; 3],
        };
        let c = check(&mesh, &CheckOptions::default(), None);
        assert_eq!((c.non_positive, c.first_non_positive), (1, Some(2)));
    }

    #[test]
    fn orientation_is_exact() {
        // Parallelograms with large integer coordinates are exactly coplanar; the naive
        // determinant rounds to non-zero values for some of them.
        let mut naive_wrong = 0;
        for k in 0..64u64 {
            let a = DVec3::new(1e15 + k as f64, 3.0, 7.0 * k as f64);
            let u = DVec3::new(
                123_456_789.0 + k as f64,
                987_654_321.0,
                555_555_557.0 + 3.0 * k as f64,
            );
            let w = DVec3::new(-314_159_265.0, 271_828_183.0 + k as f64, 161_803_399.0);
            let points = [a, a + u, a + w, a + u + w];
            assert!(points.iter().all(|p| p.fract() == DVec3::ZERO));
            assert_eq!(signed_measure(points), 0.0);
            naive_wrong += usize::from(naive_volume(points) != 0.0);
        }
        assert!(naive_wrong > 0);
        assert_eq!(
            signed_measure([v2(0.0, 0.0), v2(1.0, 0.0), v2(0.0, 1.0)]),
            0.5
        );
        assert_eq!(
            signed_measure([DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z]),
            1.0 / 6.0
        );
        assert_eq!(
            signed_measure([DVec3::ZERO, DVec3::Y, DVec3::X, DVec3::Z]),
            -1.0 / 6.0
        );
        assert!(signed_measure([DVec3::ZERO, DVec3::X, DVec3::NAN]).is_nan());
    }

    #[test]
    fn triangle_and_dihedral_angles() {
        let h = 3f64.sqrt() / 2.0;
        for a in triangle_angles(v2(0.0, 0.0), v2(1.0, 0.0), v2(0.5, h)) {
            assert!((a - 60.0).abs() < 1e-12);
        }
        let [a, b, c] = triangle_angles(v2(0.0, 0.0), v2(1.0, 0.0), v2(0.0, 1.0));
        assert!((a - 90.0).abs() < 1e-12 && (b - 45.0).abs() < 1e-12 && (c - 45.0).abs() < 1e-12);

        let regular = [
            DVec3::new(1.0, 1.0, 1.0),
            DVec3::new(1.0, -1.0, -1.0),
            DVec3::new(-1.0, 1.0, -1.0),
            DVec3::new(-1.0, -1.0, 1.0),
        ];
        let expected = (1.0f64 / 3.0).acos().to_degrees();
        assert!((expected - 70.528_779).abs() < 1e-6);
        for a in dihedral_angles(regular[0], regular[1], regular[2], regular[3]) {
            assert!((a - expected).abs() < 1e-12);
        }
        // Corner tet: 90 degrees at the three edges at the origin, acos(1/sqrt 3) at the others.
        let d = dihedral_angles(DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z);
        let other = (1.0 / 3f64.sqrt()).acos().to_degrees();
        for (angle, want) in d.iter().zip([90.0, 90.0, 90.0, 60.0, 60.0, 60.0]) {
            let want = if want == 60.0 { other } else { want };
            assert!((angle - want).abs() < 1e-12, "{d:?}");
        }
        // Orientation does not matter.
        assert_eq!(
            dihedral_angles(DVec3::ZERO, DVec3::Y, DVec3::X, DVec3::Z)[5],
            d[4]
        );

        let stats = angle_stats(&unit_square());
        assert_eq!(stats.count, 6);
        assert_eq!((stats.histogram[45], stats.histogram[90]), (4, 2));
        assert_eq!(stats.target_deg, TARGET_ANGLES_2D);
        assert_eq!(stats.above_target, 0);
        assert_eq!(stats.min_deg, 45.0);
        let first = angle_stats_where(&unit_square(), |e| e == 0);
        assert_eq!(first.count, 3);
        assert_eq!(angle_stats_where(&unit_square(), |_| false).count, 0);
        assert_eq!(stats.quantile(0.0), Some(45.0));
        assert_eq!(stats.quantile(1.0), Some(90.0));
    }

    /// Random points in [-1, 1]^3 (xorshift).
    fn random_points(seed: u64, n: usize) -> Vec<DVec3> {
        let mut state = seed | 1;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        };
        (0..n).map(|_| DVec3::new(next(), next(), next())).collect()
    }

    #[test]
    fn binned_angles_match_exact_angles() {
        fn compare(stats: &AngleStats, exact: &[f64]) {
            let mut histogram = vec![0u64; 180];
            for &a in exact {
                histogram[bin(a)] += 1;
            }
            assert_eq!(stats.count as usize, exact.len());
            assert_eq!(stats.histogram, histogram);
            let min = exact.iter().copied().fold(f64::INFINITY, f64::min);
            let max = exact.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            assert!((stats.min_deg - min).abs() < 1e-12 && (stats.max_deg - max).abs() < 1e-12);
            let (lo, hi) = stats.target_deg;
            assert_eq!(
                stats.below_target as usize,
                exact.iter().filter(|&&a| a < lo).count()
            );
            assert_eq!(
                stats.above_target as usize,
                exact.iter().filter(|&&a| a > hi).count()
            );
        }
        let points = random_points(7, 40_000);
        let tets = TetMesh {
            elements: (0..10_000)
                .map(|t| [0, 1, 2, 3].map(|k| 4 * t + k))
                .collect(),
            regions: vec![Region::Interior; 10_000],
            vertices: points.clone(),
        };
        let exact: Vec<f64> = points
            .chunks(4)
            .flat_map(|p| dihedral_angles(p[0], p[1], p[2], p[3]))
            .collect();
        compare(&angle_stats(&tets), &exact);

        let flat: Vec<DVec3> = points.iter().map(|p| p.truncate().extend(0.0)).collect();
        let triangles = TriMesh {
            elements: (0..13_333).map(|t| [0, 1, 2].map(|k| 3 * t + k)).collect(),
            regions: vec![Region::Interior; 13_333],
            vertices: flat.clone(),
        };
        let exact: Vec<f64> = flat
            .chunks_exact(3)
            .flat_map(|p| triangle_angles(p[0], p[1], p[2]))
            .collect();
        compare(&angle_stats(&triangles), &exact);
        assert!(rough_acos_deg(1.0).abs() < 1e-3 && (rough_acos_deg(-1.0) - 180.0).abs() < 1e-3);
        for k in 0..=1000 {
            let c = k as f64 / 500.0 - 1.0;
            assert!((rough_acos_deg(c) - c.acos().to_degrees()).abs() < 0.01);
        }
    }

    #[test]
    fn relabelling_a_tet_mesh_does_not_change_the_check() {
        let mesh = cube_grid(5, 1.5);
        let options = CheckOptions::with_domain(DVec3::ZERO, DVec3::splat(5.0));
        let n = mesh.vertices.len() as u32;
        let permutation: Vec<u32> = (0..n).map(|v| (v * 97 + 13) % n).collect();
        assert_ne!(n % 97, 0);
        let mut relabelled = mesh.clone();
        for (old, &new) in permutation.iter().enumerate() {
            relabelled.vertices[new as usize] = mesh.vertices[old];
        }
        for t in &mut relabelled.elements {
            *t = t.map(|v| permutation[v as usize]);
        }
        let distance = |p: DVec3| p.x.min(p.y);
        let a = check(&mesh, &options.tolerance(10.0), Some(&distance));
        let b = check(&relabelled, &options.tolerance(10.0), Some(&distance));
        a.assert_valid();
        assert_eq!(
            serde_json::to_string(&a).unwrap(),
            serde_json::to_string(&b).unwrap()
        );
    }

    #[test]
    fn report_serializes() {
        let c = check(&square_annulus(), &CheckOptions::default(), None);
        let json = serde_json::to_value(&c).unwrap();
        assert_eq!(json["interface_faces"], 4);
        assert_eq!(json["angles"]["histogram"].as_array().unwrap().len(), 180);
    }

    fn circle(radius: f64, n: usize) -> Vec<DVec2> {
        (0..n)
            .map(|i| {
                let t = i as f64 / n as f64 * std::f64::consts::TAU;
                radius * DVec2::new(t.cos(), t.sin())
            })
            .collect()
    }

    fn segments(points: &[DVec2]) -> Vec<[DVec2; 2]> {
        (0..points.len())
            .map(|i| [points[i], points[(i + 1) % points.len()]])
            .collect()
    }

    #[test]
    fn hausdorff_2d_of_circles() {
        let input = vec![circle(1.0, 1000)];
        assert!(hausdorff_2d(&segments(&input[0]), &input) < 1e-12);
        let d = hausdorff_2d(&segments(&circle(1.1, 1000)), &input);
        assert!((d - 0.1).abs() < 1e-4, "{d}");
        // A coarse polygon inscribed in a fine circle: the sagitta of its edges.
        let d = hausdorff_2d(&segments(&circle(1.0, 16)), &[circle(1.0, 4096)]);
        let sagitta = 1.0 - (std::f64::consts::PI / 16.0).cos();
        assert!((d - sagitta).abs() < 1e-3 * sagitta, "{d} {sagitta}");
        // Missing part of the loop is seen from the input's side.
        let partial = segments(&circle(1.0, 1000))[..500].to_vec();
        let d = hausdorff_2d(&partial, &input);
        assert!((d - 2f64.sqrt()).abs() < 1e-3, "{d}");
        // Far apart sets (the rings hand over to the occupied-cell scan).
        let far: Vec<DVec2> = circle(1.0, 1000)
            .iter()
            .map(|p| *p + DVec2::new(1000.0, 0.0))
            .collect();
        let d = hausdorff_2d(&segments(&far), &input);
        assert!((d - 1000.0).abs() < 1e-6, "{d}");
        assert_eq!(hausdorff_2d(&[], &[]), 0.0);
        assert_eq!(hausdorff_2d(&[], &input), f64::INFINITY);
    }

    fn sphere(radius: f64, n: usize) -> Vec<[DVec3; 3]> {
        let point = |i: usize, j: usize| {
            let theta = std::f64::consts::PI * i as f64 / n as f64;
            let phi = std::f64::consts::TAU * j as f64 / (2 * n) as f64;
            radius
                * DVec3::new(
                    theta.sin() * phi.cos(),
                    theta.sin() * phi.sin(),
                    theta.cos(),
                )
        };
        let mut out = Vec::new();
        for i in 0..n {
            for j in 0..2 * n {
                let (a, b, c, d) = (
                    point(i, j),
                    point(i + 1, j),
                    point(i + 1, j + 1),
                    point(i, j + 1),
                );
                out.push([a, b, c]);
                out.push([a, c, d]);
            }
        }
        out
    }

    #[test]
    fn hausdorff_3d_of_spheres() {
        let s = sphere(1.0, 40);
        assert!(hausdorff_3d(&s, &s) < 1e-12);
        let d = hausdorff_3d(&sphere(1.1, 40), &s);
        assert!((d - 0.1).abs() < 0.01, "{d}");
        let d = hausdorff_3d(&sphere(1.1, 40), &sphere(1.0, 80));
        assert!((d - 0.1).abs() < 0.005, "{d}");
        assert_eq!(hausdorff_3d(&[], &s), f64::INFINITY);
        // Point-triangle distance against brute force along a few directions.
        let (a, b, c) = (DVec3::ZERO, DVec3::X, DVec3::Y);
        assert!((point_triangle_distance2(DVec3::new(0.2, 0.2, 1.0), a, b, c) - 1.0).abs() < 1e-15);
        assert!((point_triangle_distance2(DVec3::new(2.0, 0.0, 0.0), a, b, c) - 1.0).abs() < 1e-15);
        assert!((point_triangle_distance2(DVec3::new(1.0, 1.0, 0.0), a, b, c) - 0.5).abs() < 1e-15);
        assert!(
            (point_triangle_distance2(DVec3::new(0.5, -1.0, 0.0), a, b, c) - 1.0).abs() < 1e-15
        );
        assert_eq!(
            point_triangle_distance2(DVec3::new(3.0, 0.0, 4.0), a, a, a),
            25.0
        );
    }

    /// Convex hull (counter-clockwise, no collinear points) by the monotone chain.
    fn convex_hull(points: &[DVec2]) -> Vec<usize> {
        let mut order: Vec<usize> = (0..points.len()).collect();
        order.sort_by(|&i, &j| {
            points[i]
                .x
                .total_cmp(&points[j].x)
                .then(points[i].y.total_cmp(&points[j].y))
        });
        order.dedup_by(|i, j| points[*i] == points[*j]);
        if order.len() < 3 {
            return order;
        }
        let left = |o: usize, a: usize, b: usize| {
            let c = |i: usize| Coord {
                x: points[i].x,
                y: points[i].y,
            };
            orient2d(c(o), c(a), c(b)) > 0.0
        };
        let mut hull: Vec<usize> = Vec::new();
        for pass in 0..2 {
            let start = hull.len();
            let items: Vec<usize> = if pass == 0 {
                order.clone()
            } else {
                order.iter().rev().copied().collect()
            };
            for i in items {
                while hull.len() >= start + 2
                    && !left(hull[hull.len() - 2], hull[hull.len() - 1], i)
                {
                    hull.pop();
                }
                hull.push(i);
            }
            hull.pop();
        }
        hull
    }

    proptest! {
        #[test]
        fn fans_of_convex_polygons_are_valid(
            points in prop::collection::vec((-100.0f64..100.0, -100.0f64..100.0), 3..60),
            seed in any::<u64>(),
        ) {
            let points: Vec<DVec2> = points.into_iter().map(|(x, y)| DVec2::new(x, y)).collect();
            let hull = convex_hull(&points);
            prop_assume!(hull.len() >= 3);
            let elements: Vec<[u32; 3]> =
                (1..hull.len() - 1).map(|i| [hull[0] as u32, hull[i] as u32, hull[i + 1] as u32]).collect();
            let vertices: Vec<DVec3> = points.iter().map(|p| p.extend(0.0)).collect();
            let mut mesh = tri(vertices, elements);
            let options = CheckOptions::default();
            let single = check(&mesh, &options, None);
            single.assert_valid();
            prop_assert_eq!(single.interior_boundary_faces, hull.len());

            // Split into two regions along the fan: both region boundaries are closed loops
            // (the union does not tile a box, so the outer faces are unmatched).
            let split = mesh.elements.len() / 2;
            for r in &mut mesh.regions[split..] {
                *r = Region::Exterior;
            }
            let reference = check(&mesh, &options, None);
            prop_assert_eq!(reference.non_positive + reference.overshared_faces, 0);
            prop_assert_eq!(reference.orientation_conflicts + reference.open_boundary, 0);
            prop_assert_eq!(reference.interface_faces, usize::from(split > 0));
            let lo = points.iter().fold(DVec2::INFINITY, |a, &p| a.min(p));
            let total = reference.measure_interior + reference.measure_exterior;
            let hull_points: Vec<DVec2> = hull.iter().map(|&i| points[i] - lo).collect();
            let shoelace: f64 = (0..hull_points.len())
                .map(|i| hull_points[i].perp_dot(hull_points[(i + 1) % hull_points.len()]) / 2.0)
                .sum();
            prop_assert!((total - shoelace).abs() <= 1e-9 * shoelace.abs().max(1.0));

            // Relabel the vertices with a pseudo-random permutation.
            let n = mesh.vertices.len();
            let mut permutation: Vec<u32> = (0..n as u32).collect();
            let mut state = seed | 1;
            for i in (1..n).rev() {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                permutation.swap(i, (state % (i as u64 + 1)) as usize);
            }
            let mut relabelled = mesh.clone();
            for (old, &new) in permutation.iter().enumerate() {
                relabelled.vertices[new as usize] = mesh.vertices[old];
            }
            for t in &mut relabelled.elements {
                *t = t.map(|v| permutation[v as usize]);
            }
            let permuted = check(&relabelled, &options, None);
            prop_assert_eq!(
                serde_json::to_string(&reference).unwrap(),
                serde_json::to_string(&permuted).unwrap()
            );
        }
    }

    /// `cargo test --release --lib check:: -- --ignored --nocapture`
    #[test]
    #[ignore]
    fn speed_on_a_million_tets() {
        let k = 56;
        let started = std::time::Instant::now();
        let mesh = cube_grid(k, k as f64 / 3.0);
        let built = started.elapsed();
        let options = CheckOptions::with_domain(DVec3::ZERO, DVec3::splat(k as f64));
        let _ = check(&mesh, &options, None); // warm up
        let mut best = f64::INFINITY;
        let mut result = None;
        for _ in 0..3 {
            let started = std::time::Instant::now();
            let c = check(&mesh, &options, None);
            best = best.min(started.elapsed().as_secs_f64());
            result = Some(c);
        }
        let c = result.unwrap();
        c.assert_valid();
        let centre = DVec3::splat(k as f64 / 2.0);
        let distance = |p: DVec3| (p.distance(centre) - k as f64 / 3.0).abs();
        let started = std::time::Instant::now();
        let with_distance = check(&mesh, &options.tolerance(f64::INFINITY), Some(&distance));
        let distance_time = started.elapsed().as_secs_f64();
        let started = std::time::Instant::now();
        let surface = boundary_surface(&mesh, Region::Interior);
        let boundary_time = started.elapsed().as_secs_f64();
        let started = std::time::Instant::now();
        let h = hausdorff_3d(&surface, &surface);
        let hausdorff_time = started.elapsed().as_secs_f64();
        println!(
            "{} tets ({} vertices, built in {:.2?}, {} threads): check {:.3} s ({:.0} ns/tet), \
             with distance {:.3} s ({} interface vertices measured, max {:.3}); \
             interior boundary {} triangles in {:.3} s, self-Hausdorff {h:e} in {:.3} s",
            c.elements,
            c.vertices,
            built,
            rayon::current_num_threads(),
            best,
            best * 1e9 / c.elements as f64,
            distance_time,
            c.interface_faces,
            with_distance.max_boundary_distance.unwrap(),
            surface.len(),
            boundary_time,
            hausdorff_time,
        );
    }
}
