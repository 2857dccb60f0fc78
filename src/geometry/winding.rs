//! Inside and outside by the generalized winding number (Barill et al. 2018), for surfaces
//! that are open, overlap or cut through themselves, and the boundary their mesh follows:
//! the input where the winding number jumps across 1/2, and caps on the 1/2 level set where
//! the input is missing (holes).

use std::collections::HashMap;
use std::f64::consts::PI;

use glam::DVec3;
use rayon::prelude::*;

use super::surface::{Surface, SurfaceIndex, triangles_cross};

/// Cap fans with at most this many triangles are summed exactly, larger ones hierarchically
/// with [`FAN_BETA`].
const EXACT_FAN: usize = 256;

/// Far-field distance factor for large fans: an error well below the default's 0.02.
const FAN_BETA: f64 = 4.0;

/// How often at most a triangle cut by another is halved to find the part of it that bounds
/// the union (pieces 1/256 of it across).
const PIECE_DEPTH: u32 = 8;

/// Pieces this small (relative to the bounding-box diagonal, a tenth of a level-6 cell) are
/// not halved further: the crease where shells cross is placed within that.
const PIECE_SIZE: f64 = 1e-3;

/// Most rings of a hole's cap (its triangles are then about as wide as the rim's edges).
const MAX_RINGS: usize = 32;

/// The generalized winding number of an oriented triangle soup.
///
/// The hierarchical sum is off by up to about 0.02 near the surface. Closing every boundary
/// loop with a fan makes a closed chain whose winding number is an integer, so the input's is
/// that integer (the rounded sum of both) minus the fans' share, which is summed exactly:
/// the value is exact near holes, where the 1/2 level set lies, and its gradient there is the
/// Biot-Savart field of the boundary loops.
pub struct WindingField {
    input: SurfaceIndex,
    fan: SurfaceIndex,
    fan_exact: bool,
    /// The boundary chain as segments, directed as the triangles run them.
    chain: Vec<[DVec3; 2]>,
    /// Loops of vertices running against the chain: the rims of the caps.
    loops: Vec<Vec<u32>>,
}

/// Splits a balanced set of directed edges into loops, each edge reversed.
fn loops_of(chain: &[(u32, u32)]) -> Vec<Vec<u32>> {
    let mut out: HashMap<u32, Vec<u32>> = HashMap::new();
    for &(u, v) in chain {
        out.entry(v).or_default().push(u);
    }
    let mut starts: Vec<u32> = out.keys().copied().collect();
    starts.sort_unstable();
    let mut loops = Vec::new();
    for start in starts {
        while out.get(&start).is_some_and(|o| !o.is_empty()) {
            let mut ring = vec![start];
            let mut here = start;
            // The chain is balanced (a boundary has no boundary), so a walk ends where it began.
            while let Some(next) = out.get_mut(&here).and_then(|o| o.pop()) {
                if next == start {
                    break;
                }
                ring.push(next);
                here = next;
            }
            loops.push(ring);
        }
    }
    loops
}

impl WindingField {
    /// The field of `surface`, oriented as it is.
    pub fn new(surface: &Surface) -> WindingField {
        let input = SurfaceIndex::new(surface);
        let edges = surface.boundary_chain();
        let chain = edges
            .iter()
            .map(|&(u, v)| [surface.vertices[u as usize], surface.vertices[v as usize]])
            .collect();
        let loops = loops_of(&edges);
        let mut fan = Surface::new(surface.vertices.clone(), Vec::new());
        for ring in &loops {
            let rim: Vec<DVec3> = ring.iter().map(|&v| surface.vertices[v as usize]).collect();
            let center = rim.iter().sum::<DVec3>() / rim.len() as f64;
            // The apex stands off the rim's mean plane, to the outside, so that the fan
            // (where its own winding number jumps) stays clear of the 1/2 level set.
            let normal = (0..rim.len())
                .map(|i| (rim[i] - center).cross(rim[(i + 1) % rim.len()] - center))
                .sum::<DVec3>()
                .normalize_or_zero();
            let reach = rim
                .iter()
                .map(|p| (*p - center).length())
                .fold(0.0, f64::max);
            let c = fan.vertices.len() as u32;
            fan.vertices.push(center + normal * (0.5 * reach));
            for i in 0..ring.len() {
                fan.triangles.push([c, ring[i], ring[(i + 1) % ring.len()]]);
            }
        }
        let fan_exact = fan.triangles.len() <= EXACT_FAN;
        let mut fan = SurfaceIndex::new(&fan);
        if !fan_exact {
            fan.set_beta(FAN_BETA);
        }
        WindingField {
            input,
            fan_exact,
            fan,
            chain,
            loops,
        }
    }

    /// True when the surface has no boundary edge.
    pub fn is_closed(&self) -> bool {
        self.chain.is_empty()
    }

    /// The winding number at `p`.
    pub fn value(&self, p: DVec3) -> f64 {
        let fan = if self.chain.is_empty() {
            0.0
        } else if self.fan_exact {
            self.fan.winding_number_exact(p)
        } else {
            self.fan.winding_number(p)
        };
        (self.input.winding_number(p) + fan).round() - fan
    }

    /// True when the winding number at `p` exceeds 1/2.
    pub fn is_inside(&self, p: DVec3) -> bool {
        self.value(p) > 0.5
    }

    /// Gradient of the winding number at `p` (off the surface): the field of the boundary
    /// loops, each straight segment in closed form.
    pub fn gradient(&self, p: DVec3) -> DVec3 {
        self.chain
            .iter()
            .map(|[a, b]| {
                let (a, b) = (*a - p, *b - p);
                let (la, lb) = (a.length(), b.length());
                let den = la * lb * (la * lb + a.dot(b));
                if den > 0.0 {
                    a.cross(b) * ((la + lb) / den)
                } else {
                    DVec3::ZERO
                }
            })
            .sum::<DVec3>()
            / (4.0 * PI)
    }

    /// Newton's method from `p` onto the 1/2 level set; `None` when it does not converge.
    /// No step goes beyond half the distance to the input, so none crosses it.
    pub fn onto_half(&self, p: DVec3) -> Option<DVec3> {
        let mut x = p;
        for _ in 0..40 {
            let f = self.value(x) - 0.5;
            if f.abs() < 1e-12 {
                return Some(x);
            }
            let g = self.gradient(x);
            let g2 = g.length_squared();
            if g2.is_nan() || g2 <= 0.0 {
                return None;
            }
            let mut step = -g * (f / g2);
            let limit = 0.5 * self.input.closest_point(x).distance;
            if step.length() > limit {
                step *= limit / step.length();
            }
            x += step;
        }
        (f64::abs(self.value(x) - 0.5) < 1e-9).then_some(x)
    }

    /// True when the triangle lies where the winding number jumps across 1/2: below it in
    /// front (the normal side), above it behind. The number is one more behind a triangle
    /// than in front, so the front alone tells. `delta` is the probing distance.
    fn bounds_region(&self, t: &[DVec3; 3], delta: f64) -> bool {
        let n = (t[1] - t[0]).cross(t[2] - t[0]).normalize_or_zero();
        if n == DVec3::ZERO {
            return false;
        }
        let front = self.value((t[0] + t[1] + t[2]) / 3.0 + n * delta);
        front > -0.5 && front < 0.5
    }

    /// The index of the input the field was made from.
    pub fn index(&self) -> &SurfaceIndex {
        &self.input
    }

    /// The parts of `t` that bound the region, as pieces: `t` is halved while one of
    /// `others` cuts through it, down to [`PIECE_SIZE`] times `diagonal`, at most
    /// [`PIECE_DEPTH`] times.
    fn bounding_pieces(
        &self,
        t: [DVec3; 3],
        others: &[[DVec3; 3]],
        depth: u32,
        (delta, diagonal): (f64, f64),
        out: &mut Vec<[DVec3; 3]>,
    ) {
        let cutting: Vec<[DVec3; 3]> = others
            .iter()
            .filter(|o| triangles_cross([0, 1, 2], &t, [3, 4, 5], o))
            .copied()
            .collect();
        let size = (t[1] - t[0])
            .length()
            .max((t[2] - t[1]).length())
            .max((t[0] - t[2]).length());
        if cutting.is_empty() || depth == PIECE_DEPTH || size <= PIECE_SIZE * diagonal {
            if self.bounds_region(&t, delta) {
                out.push(t);
            }
            return;
        }
        let m = [
            (t[0] + t[1]) * 0.5,
            (t[1] + t[2]) * 0.5,
            (t[2] + t[0]) * 0.5,
        ];
        for piece in [
            [t[0], m[0], m[2]],
            [m[0], t[1], m[1]],
            [m[2], m[1], t[2]],
            [m[0], m[1], m[2]],
        ] {
            self.bounding_pieces(piece, &cutting, depth + 1, (delta, diagonal), out);
        }
    }

    /// The cap of one rim loop: rings shrinking from the rim to its centre, every vertex off
    /// the rim moved onto the 1/2 level set; triangles with a vertex that did not get there
    /// are left out.
    fn cap(&self, rim: &[DVec3], out: &mut Surface) {
        let n = rim.len();
        let center = rim.iter().sum::<DVec3>() / n as f64;
        let edge = (0..n)
            .map(|i| (rim[(i + 1) % n] - rim[i]).length())
            .sum::<f64>()
            / n as f64;
        let reach = rim
            .iter()
            .map(|p| (*p - center).length())
            .fold(0.0, f64::max);
        let rings = ((reach / edge.max(f64::MIN_POSITIVE)).ceil() as usize).clamp(1, MAX_RINGS);
        // Ring k holds n points (k < rings), ring `rings` the centre alone.
        let mut start: Vec<DVec3> = Vec::with_capacity(n * rings + 1);
        for k in 1..rings {
            let s = k as f64 / rings as f64;
            start.extend(rim.iter().map(|p| *p + (center - *p) * s));
        }
        start.push(center);
        let moved: Vec<Option<DVec3>> = start.par_iter().map(|&p| self.onto_half(p)).collect();
        let base = out.vertices.len() as u32;
        out.vertices.extend_from_slice(rim);
        let mut ids: Vec<Option<u32>> = (0..n as u32).map(|i| Some(base + i)).collect();
        for p in moved {
            ids.push(p.map(|p| {
                out.vertices.push(p);
                out.vertices.len() as u32 - 1
            }));
        }
        // Rim, rings 1..rings, then the centre.
        let at = |k: usize, i: usize| ids[k * n + if k == rings { 0 } else { i % n }];
        let mut push = |t: [Option<u32>; 3]| {
            if let [Some(a), Some(b), Some(c)] = t {
                out.triangles.push([a, b, c]);
            }
        };
        for k in 0..rings {
            for i in 0..n {
                if k + 1 == rings {
                    push([at(k, i), at(k, i + 1), at(rings, 0)]);
                } else {
                    push([at(k, i), at(k, i + 1), at(k + 1, i + 1)]);
                    push([at(k, i), at(k + 1, i + 1), at(k + 1, i)]);
                }
            }
        }
    }

    /// The boundary of the region where the winding number of `surface` (the surface this
    /// field was made from) exceeds 1/2: its triangles, or their pieces, across which the
    /// number jumps over 1/2, then a cap on the 1/2 level set over every hole. `pairs` are
    /// the triangles that cut through each other ([`Surface::crossing_pairs`]).
    pub fn boundary(&self, surface: &Surface, pairs: &[(u32, u32)]) -> Surface {
        let (lo, hi) = surface.bounding_box();
        let diagonal = (hi - lo).length();
        let delta = 1e-7 * diagonal;
        let corners = |t: u32| surface.triangles[t as usize].map(|v| surface.vertices[v as usize]);
        let mut cutting: Vec<Vec<u32>> = vec![Vec::new(); surface.triangles.len()];
        for &(s, t) in pairs {
            cutting[s as usize].push(t);
            cutting[t as usize].push(s);
        }
        // Without boundary loops the number is an integer, the same in front of a patch of
        // triangles that none cuts: one probe per patch.
        let patches = self.is_closed().then(|| {
            let uncut: Vec<u32> = (0..surface.triangles.len() as u32)
                .filter(|&t| cutting[t as usize].is_empty())
                .collect();
            let sub = Surface::new(
                surface.vertices.clone(),
                uncut
                    .iter()
                    .map(|&t| surface.triangles[t as usize])
                    .collect(),
            );
            let (labels, count) = sub.components();
            let mut first = vec![u32::MAX; count];
            let mut patch = vec![u32::MAX; surface.triangles.len()];
            for (&t, &label) in uncut.iter().zip(&labels) {
                if first[label as usize] == u32::MAX {
                    first[label as usize] = t;
                }
                patch[t as usize] = label;
            }
            let verdict: Vec<bool> = first
                .par_iter()
                .map(|&t| self.bounds_region(&corners(t), delta))
                .collect();
            (patch, verdict)
        });
        let kept: Vec<Result<[u32; 3], Vec<[DVec3; 3]>>> = (0..surface.triangles.len() as u32)
            .into_par_iter()
            .filter_map(|t| {
                let c = corners(t);
                if cutting[t as usize].is_empty() {
                    let bounds = match &patches {
                        Some((patch, verdict)) => verdict[patch[t as usize] as usize],
                        None => self.bounds_region(&c, delta),
                    };
                    return bounds.then_some(Ok(surface.triangles[t as usize]));
                }
                let others: Vec<[DVec3; 3]> =
                    cutting[t as usize].iter().map(|&o| corners(o)).collect();
                let mut pieces = Vec::new();
                self.bounding_pieces(c, &others, 0, (delta, diagonal), &mut pieces);
                Some(Err(pieces))
            })
            .collect();
        let mut out = Surface::new(surface.vertices.clone(), Vec::new());
        for k in kept {
            match k {
                Ok(t) => out.triangles.push(t),
                Err(pieces) => {
                    for p in pieces {
                        let v = out.vertices.len() as u32;
                        out.vertices.extend_from_slice(&p);
                        out.triangles.push([v, v + 1, v + 2]);
                    }
                }
            }
        }
        for ring in &self.loops {
            let rim: Vec<DVec3> = ring.iter().map(|&v| surface.vertices[v as usize]).collect();
            self.cap(&rim, &mut out);
        }
        out.cleaned()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::surface::shapes;

    /// The unit icosphere without the triangles above `z`: a sphere with a hole.
    fn holed(z: f64) -> Surface {
        let mut s = shapes::icosphere(3, DVec3::ZERO, 1.0);
        let vertices = s.vertices.clone();
        s.triangles
            .retain(|t| t.iter().any(|&v| vertices[v as usize].z < z));
        s
    }

    #[test]
    fn value_is_exact_and_gradient_matches_differences() {
        let s = holed(0.7);
        let field = WindingField::new(&s);
        assert!(!field.is_closed());
        let index = SurfaceIndex::new(&s);
        let h = 1e-5;
        for p in [
            DVec3::new(0.1, 0.2, 0.9),
            DVec3::new(0.0, 0.0, 1.3),
            DVec3::new(0.3, -0.2, 0.5),
            DVec3::new(0.05, 0.0, 0.75),
        ] {
            let exact = index.winding_number_exact(p);
            assert!((field.value(p) - exact).abs() < 1e-9, "{p}");
            let g = field.gradient(p);
            let fd = DVec3::new(
                field.value(p + DVec3::X * h) - field.value(p - DVec3::X * h),
                field.value(p + DVec3::Y * h) - field.value(p - DVec3::Y * h),
                field.value(p + DVec3::Z * h) - field.value(p - DVec3::Z * h),
            ) / (2.0 * h);
            assert!(
                (g - fd).length() < 1e-5 * (1.0 + g.length()),
                "{p}: {g} vs {fd}"
            );
            assert!(g.length() > 1e-3, "{p}: the hole is felt");
        }
    }

    #[test]
    fn caps_lie_on_the_half_level_set() {
        let s = holed(0.7);
        let field = WindingField::new(&s);
        let boundary = field.boundary(&s, &[]);
        // Every input triangle bounds the region, and the cap closes the hole.
        assert!(boundary.triangles.len() > s.triangles.len());
        assert!(boundary.validate().is_ok(), "{:?}", boundary.validate());
        let index = SurfaceIndex::new(&s);
        let caps = boundary
            .vertices
            .iter()
            .filter(|p| index.closest_point(**p).distance > 1e-9);
        let mut n = 0;
        for p in caps {
            assert!((field.value(*p) - 0.5).abs() < 1e-9, "{p}");
            n += 1;
        }
        assert!(n > 10);
        // Closed and consistent surfaces: integer numbers, no cap.
        let ball = shapes::icosphere(2, DVec3::ZERO, 1.0);
        let field = WindingField::new(&ball);
        assert!(field.is_closed());
        assert_eq!(field.value(DVec3::new(0.1, 0.2, 0.3)), 1.0);
        assert_eq!(field.value(DVec3::new(1.1, 0.2, 0.3)), 0.0);
    }
}
