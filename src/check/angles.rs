//! Element measures and angle statistics.

use std::sync::LazyLock;

use crate::geometry::angles::angle_between;
use glam::DVec3;
use rayon::prelude::*;
use serde::Serialize;

use crate::mesh::Mesh;

use super::*;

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
pub(super) fn bin(deg: f64) -> usize {
    (deg as usize).min(ANGLE_BINS - 1)
}

/// `COS_DEG[k] = cos(k degrees)`, k = 0..=180: bin edges of the histogram in cosine.
static COS_DEG: LazyLock<[f64; ANGLE_BINS + 1]> =
    LazyLock::new(|| std::array::from_fn(|k| (k as f64).to_radians().cos()));

/// acos in degrees to within about 0.003 degrees (a classic polynomial fit of
/// `acos(x) / sqrt(1 - x)` on [0, 1]); only used to guess a histogram bin.
#[inline]
pub(super) fn rough_acos_deg(c: f64) -> f64 {
    let x = c.abs();
    let a =
        (1.0 - x).sqrt() * (1.570_728_8 + x * (-0.212_114_4 + x * (0.074_261 - x * 0.018_729_3)));
    (if c < 0.0 { std::f64::consts::PI - a } else { a }).to_degrees()
}

/// The histogram bin of the angle whose cosine is `c`: bin k holds (cos(k + 1), cos(k)].
#[inline]
pub(super) fn bin_of_cos(c: f64) -> usize {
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
pub(super) struct AngleAcc {
    pub(super) min: f64,
    pub(super) max: f64,
    /// Cosines of the smallest and largest angles so far.
    pub(super) cos_of_min: f64,
    pub(super) cos_of_max: f64,
    pub(super) hist: [u64; ANGLE_BINS],
    pub(super) count: u64,
    pub(super) below: u64,
    pub(super) above: u64,
    pub(super) target: (f64, f64),
    /// Cosines of the target bounds.
    pub(super) cos_target: (f64, f64),
}

impl AngleAcc {
    pub(super) fn new(target: (f64, f64)) -> Self {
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
    pub(super) fn add_between(&mut self, u: DVec3, v: DVec3, lengths: f64, supplement: bool) {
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

    pub(super) fn merge(&mut self, other: &AngleAcc) {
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

    pub(super) fn finish(&self) -> AngleStats {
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

/// Adds the corner angles (N = 3) or dihedral angles (N = 4) of an element; nothing when a
/// coordinate is not finite.
#[inline]
pub(super) fn add_element_angles<const N: usize>(points: &[DVec3; N], acc: &mut AngleAcc) {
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

pub(super) fn target_for<const N: usize>() -> (f64, f64) {
    if N == 3 {
        TARGET_ANGLES_2D
    } else {
        TARGET_ANGLES_3D
    }
}

/// The points of an element, or `None` when an index is out of range.
#[inline]
pub(super) fn element_points<const N: usize>(
    vertices: &[DVec3],
    element: &[u32; N],
) -> Option<[DVec3; N]> {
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
