//! Quality stage (2D): triangle scores, the angle ranges of the report, edge flips and the
//! vertex moves of [`super`] scored by triangle angles.

use bevy_ecs::prelude::*;
use glam::{DVec2, DVec3};
use rayon::prelude::*;
use smallvec::SmallVec;

use crate::geometry::curve::Curve;
use crate::mesh::{Region, TriMesh};

use crate::geometry::angles::orient2;

use super::*;

// ---------------------------------------------------------------------------------------------
// Triangles
// ---------------------------------------------------------------------------------------------

/// Smallest and largest corner angle of a triangle in degrees (orientation ignored): the
/// smallest lies opposite the shortest edge, the largest opposite the longest.
#[inline]
pub fn triangle_extreme_angles(a: DVec3, b: DVec3, c: DVec3) -> (f64, f64) {
    let (a, b, c) = (a.truncate(), b.truncate(), c.truncate());
    // Corner k lies between the edges to the two other vertices.
    let corner = |p: DVec2, q: DVec2, r: DVec2| {
        let (u, v) = (q - p, r - p);
        u.perp_dot(v).abs().atan2(u.dot(v)).to_degrees()
    };
    let (la, lb, lc) = (
        (c - b).length_squared(),
        (a - c).length_squared(),
        (b - a).length_squared(),
    );
    // la is opposite a, lb opposite b, lc opposite c.
    let at = |k: usize| match k {
        0 => corner(a, b, c),
        1 => corner(b, c, a),
        _ => corner(c, a, b),
    };
    let lengths = [la, lb, lc];
    let (mut shortest, mut longest) = (0, 0);
    for k in 1..3 {
        if lengths[k] < lengths[shortest] {
            shortest = k;
        }
        if lengths[k] > lengths[longest] {
            longest = k;
        }
    }
    if shortest == longest {
        // Equilateral (or all zero).
        let x = at(0);
        return (x, x);
    }
    (at(shortest), at(longest))
}

/// The angle score of [`crate::geometry::angles::angle_score_2d`]: the margin (degrees) by which the worst
/// angle stays inside [19.47°, 141.06°], negative outside, -180 when not positively oriented
/// (exact predicate). Two arc tangents instead of six arc cosines.
#[inline]
pub fn score_2d(a: DVec3, b: DVec3, c: DVec3) -> f64 {
    if orient2(a, b, c) <= 0.0 {
        return -180.0;
    }
    let (lo, hi) = triangle_extreme_angles(a, b, c);
    (lo - crate::TRI_MIN_ANGLE).min(crate::TRI_MAX_ANGLE - hi)
}

/// atan2(y, x) for y >= 0, in [0, π], to about 1e-5 radians (a minimax polynomial on [0, 1]
/// after reduction). For scores compared against each other, not for reported angles.
#[inline]
fn fast_atan2_upper(y: f64, x: f64) -> f64 {
    let ax = x.abs();
    let (num, den) = if y > ax { (ax, y) } else { (y, ax) };
    if den == 0.0 {
        return 0.0;
    }
    let t = num / den;
    let t2 = t * t;
    let mut a = t
        * (0.999_977_26
            + t2 * (-0.332_623_47
                + t2 * (0.193_543_46
                    + t2 * (-0.116_432_87 + t2 * (0.052_653_32 + t2 * -0.011_721_20)))));
    if y > ax {
        a = std::f64::consts::FRAC_PI_2 - a;
    }
    if x < 0.0 { std::f64::consts::PI - a } else { a }
}

/// [`score_2d`] with a polynomial arc tangent (to about 1e-3 degrees): the score the minimize
/// and extra-minimizer searches compare thousands of times per cell.
#[inline]
pub fn fast_score_2d(a: DVec3, b: DVec3, c: DVec3) -> f64 {
    if orient2(a, b, c) <= 0.0 {
        return -180.0;
    }
    let (a, b, c) = (a.truncate(), b.truncate(), c.truncate());
    let (ab, bc, ca) = (b - a, c - b, a - c);
    let (la, lb, lc) = (
        bc.length_squared(),
        ca.length_squared(),
        ab.length_squared(),
    );
    // The angle at a vertex lies between its two edges; it faces the opposite edge.
    let at_a = || fast_atan2_upper(ab.perp_dot(-ca).abs(), ab.dot(-ca));
    let at_b = || fast_atan2_upper(bc.perp_dot(-ab).abs(), bc.dot(-ab));
    let at_c = || fast_atan2_upper(ca.perp_dot(-bc).abs(), ca.dot(-bc));
    let lo = if la <= lb && la <= lc {
        at_a()
    } else if lb <= lc {
        at_b()
    } else {
        at_c()
    };
    let hi = if la >= lb && la >= lc {
        at_a()
    } else if lb >= lc {
        at_b()
    } else {
        at_c()
    };
    (lo.to_degrees() - crate::TRI_MIN_ANGLE).min(crate::TRI_MAX_ANGLE - hi.to_degrees())
}

/// More than the largest difference between [`fast_score_2d`] and [`score_2d`], in degrees: a
/// search that compares fast scores rejects a candidate by [`ScoreFloor`] only below its best
/// fast score minus this.
pub const SCORE_MARGIN: f64 = 1e-2;

/// A lower bound on [`score_2d`] as a trigonometry-free test: a triangle scores at least
/// `floor` exactly when it is positive (or the floor is at most -180), its smallest angle is at
/// least floor + 19.47° and its largest at most 141.06° - floor. The searches of the minimize
/// and extra-minimizer stages reject most candidates with it before scoring any.
#[derive(Clone, Copy, Debug)]
pub struct ScoreFloor {
    always: bool,
    /// cos of the smallest allowed angle and its square (`None`: no limit).
    lo: Option<(f64, f64)>,
    /// cos of the largest allowed angle and its square (`None`: no limit).
    hi: Option<(f64, f64)>,
}

impl ScoreFloor {
    /// The test for scores >= `floor`.
    pub fn new(floor: f64) -> ScoreFloor {
        let low = floor + crate::TRI_MIN_ANGLE;
        let high = crate::TRI_MAX_ANGLE - floor;
        let limit = |deg: f64| {
            let c = deg.to_radians().cos();
            (c, c * c)
        };
        ScoreFloor {
            always: floor <= -180.0,
            lo: (low > 0.0).then(|| limit(low.min(180.0))),
            hi: (high < 180.0).then(|| limit(high.max(0.0))),
        }
    }

    /// Does the triangle (a, b, c) score at least the floor?
    #[inline]
    pub fn passes(&self, a: DVec3, b: DVec3, c: DVec3) -> bool {
        if self.always {
            return true;
        }
        if orient2(a, b, c) <= 0.0 {
            return false;
        }
        let (a, b, c) = (a.truncate(), b.truncate(), c.truncate());
        let (ab, bc, ca) = (b - a, c - b, a - c);
        let (la, lb, lc) = (
            bc.length_squared(),
            ca.length_squared(),
            ab.length_squared(),
        );
        // (dot, product of squared lengths) at the corner facing each edge.
        let corner = |k: usize| match k {
            0 => (ab.dot(-ca), lc * lb),
            1 => (bc.dot(-ab), la * lc),
            _ => (ca.dot(-bc), lb * la),
        };
        let shortest = if la <= lb && la <= lc {
            0
        } else if lb <= lc {
            1
        } else {
            2
        };
        let longest = if la >= lb && la >= lc {
            0
        } else if lb >= lc {
            1
        } else {
            2
        };
        if let Some((c, c2)) = self.lo {
            // cos(smallest) <= c
            let (d, n) = corner(shortest);
            let ok = if c >= 0.0 {
                d <= 0.0 || d * d <= c2 * n
            } else {
                d < 0.0 && d * d >= c2 * n
            };
            if !ok {
                return false;
            }
        }
        if let Some((c, c2)) = self.hi {
            // cos(largest) >= c
            let (d, n) = corner(longest);
            let ok = if c >= 0.0 {
                d >= 0.0 && d * d >= c2 * n
            } else {
                d >= 0.0 || d * d <= c2 * n
            };
            if !ok {
                return false;
            }
        }
        true
    }
}

/// Cosines of the smallest and the largest corner angle of a triangle: the largest and the
/// smallest of its three corner cosines (no trigonometry; 1 at a degenerate corner).
#[inline]
pub fn extreme_cosines(a: DVec3, b: DVec3, c: DVec3) -> (f64, f64) {
    let (a, b, c) = (a.truncate(), b.truncate(), c.truncate());
    let cosine = |p: DVec2, q: DVec2, r: DVec2| {
        let (u, v) = (q - p, r - p);
        let norms = (u.length_squared() * v.length_squared()).sqrt();
        if norms > 0.0 {
            (u.dot(v) / norms).clamp(-1.0, 1.0)
        } else {
            1.0
        }
    };
    let (x, y, z) = (cosine(a, b, c), cosine(b, c, a), cosine(c, a, b));
    (x.max(y).max(z), x.min(y).min(z))
}

/// Per-region accumulation of extreme cosines.
#[derive(Clone, Copy)]
struct CosineRange {
    lo: f64,
    hi: f64,
    elements: usize,
    outside: usize,
}

impl CosineRange {
    const EMPTY: CosineRange = CosineRange {
        lo: f64::NEG_INFINITY,
        hi: f64::INFINITY,
        elements: 0,
        outside: 0,
    };

    fn add(&mut self, (cos_lo, cos_hi): (f64, f64)) {
        self.lo = self.lo.max(cos_lo);
        self.hi = self.hi.min(cos_hi);
        self.elements += 1;
        self.outside += usize::from(
            cos_lo > cos_deg(crate::TRI_MIN_ANGLE) || cos_hi < cos_deg(crate::TRI_MAX_ANGLE),
        );
    }

    fn merge(self, other: CosineRange) -> CosineRange {
        CosineRange {
            lo: self.lo.max(other.lo),
            hi: self.hi.min(other.hi),
            elements: self.elements + other.elements,
            outside: self.outside + other.outside,
        }
    }

    fn range(self) -> AngleRange {
        if self.elements == 0 {
            return AngleRange::EMPTY;
        }
        AngleRange {
            min_deg: self.lo.acos().to_degrees(),
            max_deg: self.hi.acos().to_degrees(),
            elements: self.elements,
            outside: self.outside,
        }
    }
}

#[inline]
fn cos_deg(deg: f64) -> f64 {
    deg.to_radians().cos()
}

/// Angle ranges of the interior and the exterior triangles, from each triangle's
/// [`extreme_cosines`].
fn ranges_of(regions: &[Region], cosines: &[(f64, f64)]) -> [AngleRange; 2] {
    let [interior, exterior] = regions
        .par_iter()
        .zip(cosines)
        .fold(
            || [CosineRange::EMPTY; 2],
            |mut acc, (&region, &c)| {
                acc[usize::from(region == Region::Exterior)].add(c);
                acc
            },
        )
        .reduce(
            || [CosineRange::EMPTY; 2],
            |x, y| [x[0].merge(y[0]), x[1].merge(y[1])],
        );
    [interior.range(), exterior.range()]
}

/// Angle ranges of the interior and the exterior triangles.
pub fn triangle_ranges(mesh: &TriMesh) -> [AngleRange; 2] {
    let cosines: Vec<(f64, f64)> = mesh
        .elements
        .par_iter()
        .map(|t| {
            let [a, b, c] = t.map(|v| mesh.vertices[v as usize]);
            extreme_cosines(a, b, c)
        })
        .collect();
    ranges_of(&mesh.regions, &cosines)
}

const NONE: u32 = u32::MAX;

/// A triangle mesh with its neighbours: `adjacent[t][i]` is the triangle across the edge
/// opposite corner i of t (`u32::MAX` on the root box), `corner[v]` one triangle at vertex v.
/// Kept up to date by [`Topology::flip`].
pub struct Topology {
    pub adjacent: Vec<[u32; 3]>,
    pub corner: Vec<u32>,
}

impl Topology {
    /// Neighbours of a conforming mesh (every inner edge in two triangles of opposite
    /// orientation).
    pub fn new(mesh: &TriMesh) -> Topology {
        let (offsets, items) = stars(mesh);
        let star = |v: u32| &items[offsets[v as usize] as usize..offsets[v as usize + 1] as usize];
        let adjacent = mesh
            .elements
            .par_iter()
            .enumerate()
            .map(|(t, tri)| {
                let mut n = [NONE; 3];
                for (i, slot) in n.iter_mut().enumerate() {
                    let (p, q) = (tri[(i + 1) % 3], tri[(i + 2) % 3]);
                    // The neighbour has the edge as q -> p.
                    for &u in star(q) {
                        let other = mesh.elements[u as usize];
                        if u as usize != t
                            && (0..3).any(|k| other[k] == q && other[(k + 1) % 3] == p)
                        {
                            *slot = u;
                            break;
                        }
                    }
                }
                n
            })
            .collect();
        let corner = (0..mesh.vertices.len())
            .map(|v| {
                if offsets[v] < offsets[v + 1] {
                    items[offsets[v] as usize]
                } else {
                    NONE
                }
            })
            .collect();
        Topology { adjacent, corner }
    }

    /// The triangles around vertex v, counter-clockwise (starting anywhere).
    pub fn star(&self, mesh: &TriMesh, v: u32, out: &mut SmallVec<[u32; 24]>) {
        out.clear();
        let start = self.corner[v as usize];
        if start == NONE {
            return;
        }
        let local = |t: u32| {
            mesh.elements[t as usize]
                .iter()
                .position(|&w| w == v)
                .unwrap()
        };
        let mut t = start;
        for _ in 0..256 {
            out.push(t);
            let next = self.adjacent[t as usize][(local(t) + 1) % 3];
            if next == start {
                return;
            }
            if next == NONE {
                break;
            }
            t = next;
        }
        // Open star (on the root box): the rest lies clockwise from the start.
        let mut t = start;
        for _ in 0..256 {
            let previous = self.adjacent[t as usize][(local(t) + 2) % 3];
            if previous == NONE || out.contains(&previous) {
                return;
            }
            out.push(previous);
            t = previous;
        }
    }

    /// The flip of the edge opposite corner i of triangle t, if it is allowed: the neighbour
    /// exists and has the same region, and the quad is strictly convex. Returns the neighbour,
    /// its corner opposite the edge, and the two new triangles.
    pub fn flip_candidate(
        &self,
        mesh: &TriMesh,
        t: u32,
        i: usize,
    ) -> Option<(u32, usize, [u32; 3], [u32; 3])> {
        let u = self.adjacent[t as usize][i];
        if u == NONE || mesh.material_of(t as usize) != mesh.material_of(u as usize) {
            return None;
        }
        self.convex_flip(mesh, t, i)
    }

    /// [`Topology::flip_candidate`] without the region test.
    fn convex_flip(
        &self,
        mesh: &TriMesh,
        t: u32,
        i: usize,
    ) -> Option<(u32, usize, [u32; 3], [u32; 3])> {
        let u = self.adjacent[t as usize][i];
        if u == NONE {
            return None;
        }
        let tri = mesh.elements[t as usize];
        let other = mesh.elements[u as usize];
        let j = (0..3).find(|&j| self.adjacent[u as usize][j] == t)?;
        let (r, p, q, s) = (tri[i], tri[(i + 1) % 3], tri[(i + 2) % 3], other[j]);
        let x = |v: u32| mesh.vertices[v as usize];
        if orient2(x(r), x(p), x(s)) <= 0.0 || orient2(x(s), x(q), x(r)) <= 0.0 {
            return None;
        }
        Some((u, j, [r, p, s], [s, q, r]))
    }

    /// Number of region-boundary edges at vertex v.
    pub fn interface_edges(&self, mesh: &TriMesh, v: u32) -> usize {
        let mut star = SmallVec::new();
        self.star(mesh, v, &mut star);
        star.iter()
            .filter(|&&t| {
                let tri = mesh.elements[t as usize];
                let i = tri.iter().position(|&w| w == v).unwrap();
                // The edge (v, next corner) lies opposite the corner after that.
                let n = self.adjacent[t as usize][(i + 2) % 3];
                n != NONE && mesh.material_of(n as usize) != mesh.material_of(t as usize)
            })
            .count()
    }

    /// Can triangle t, whose corners all lie on the curve (`on_curve`), change to the
    /// material `region` ([`TriMesh::material_of`])?
    /// Its region is then ambiguous (the centroid rule of the connect stage decides it, which
    /// means nothing for a sliver lying along the curve). It may when every corner keeps zero
    /// or two region-boundary edges (the boundary stays closed and manifold) and the new
    /// boundary edges are no farther from the curve (at their midpoints) than the old ones,
    /// or than `tolerance`.
    pub fn region_change_allowed(
        &self,
        mesh: &TriMesh,
        curve: &Curve,
        on_curve: &[bool],
        t: u32,
        region: u32,
        tolerance: f64,
    ) -> bool {
        let tri = mesh.elements[t as usize];
        let old = mesh.material_of(t as usize);
        if old == region || !tri.iter().all(|&v| on_curve[v as usize]) {
            return false;
        }
        let (mut old_far, mut new_far) = (0.0f64, 0.0f64);
        let mut delta = [0i32; 3];
        for i in 0..3 {
            let n = self.adjacent[t as usize][i];
            if n == NONE {
                return false;
            }
            let theirs = mesh.material_of(n as usize);
            let (before, after) = (theirs != old, theirs != region);
            if before == after {
                continue;
            }
            let (p, q) = (tri[(i + 1) % 3], tri[(i + 2) % 3]);
            let mid = (mesh.vertices[p as usize] + mesh.vertices[q as usize]) * 0.5;
            let d = curve.closest(mid.truncate()).distance;
            if before {
                old_far = old_far.max(d);
            } else {
                new_far = new_far.max(d);
            }
            let change = if after { 1 } else { -1 };
            delta[(i + 1) % 3] += change;
            delta[(i + 2) % 3] += change;
        }
        if new_far > old_far.max(tolerance) {
            return false;
        }
        // Where three materials meet (touching polygons), the vertex keeps its interfaces.
        let junctions = curve.touching().is_some();
        (0..3).all(|k| {
            let before = self.interface_edges(mesh, tri[k]) as i32;
            let count = before + delta[k];
            (count == 0 || count == 2) && !(junctions && before > 2 && delta[k] != 0)
        })
    }

    /// Flips the edge opposite corner i of t (see [`Topology::flip_candidate`]): t becomes
    /// (r, p, s) and its neighbour u becomes (s, q, r).
    pub fn flip(&mut self, mesh: &mut TriMesh, t: u32, i: usize, u: u32, j: usize) {
        let tri = mesh.elements[t as usize];
        let other = mesh.elements[u as usize];
        let (r, p, q, s) = (tri[i], tri[(i + 1) % 3], tri[(i + 2) % 3], other[j]);
        let at = self.adjacent[t as usize];
        let au = self.adjacent[u as usize];
        let t_rp = at[(i + 2) % 3];
        let t_qr = at[(i + 1) % 3];
        let u_sq = au[(j + 2) % 3];
        let u_ps = au[(j + 1) % 3];
        mesh.elements[t as usize] = [r, p, s];
        mesh.elements[u as usize] = [s, q, r];
        self.adjacent[t as usize] = [u_ps, u, t_rp];
        self.adjacent[u as usize] = [t_qr, t, u_sq];
        let mut relink = |n: u32, from: u32, to: u32| {
            if n != NONE {
                for slot in &mut self.adjacent[n as usize] {
                    if *slot == from {
                        *slot = to;
                    }
                }
            }
        };
        relink(u_ps, u, t);
        relink(t_qr, t, u);
        for (v, tri) in [(r, t), (p, t), (s, u), (q, u)] {
            self.corner[v as usize] = tri;
        }
    }
}

/// Is the pair (x0, x1) better than (y0, y1) in leximin order (smaller first)?
fn pair_better(x: (f64, f64), y: (f64, f64)) -> bool {
    let (x0, x1) = (x.0.min(x.1), x.0.max(x.1));
    let (y0, y1) = (y.0.min(y.1), y.0.max(y.1));
    x0 > y0 + 1e-9 || (x0 >= y0 && x1 > y1 + 1e-9)
}

/// Flips region-preserving edges of the triangles in `seeds` while the flip raises the pair's
/// scores in leximin order; returns the number of flips and pushes every changed triangle onto
/// `changed`. `scores` holds each triangle's [`score_2d`] and is kept up to date.
///
/// A bad triangle whose three corners lie on the curve may also take the region of its
/// neighbour across a boundary edge and then flip that edge, when
/// [`Topology::region_change_allowed`]: the region boundary then runs along its two other
/// edges, still on the curve, closed and manifold.
#[allow(clippy::too_many_arguments)]
pub fn flip_triangles(
    mesh: &mut TriMesh,
    topology: &mut Topology,
    scores: &mut [f64],
    curve: &Curve,
    on_curve: &[bool],
    seeds: &[u32],
    target: f64,
    changed: &mut Vec<u32>,
) -> usize {
    let mut stack: Vec<u32> = seeds.to_vec();
    let mut flips = 0;
    let budget = 64 * seeds.len() + 1024;
    let tolerance = curve.diagonal() * 1e-9;
    while let Some(t) = stack.pop() {
        if score_at(mesh, scores, t) >= target || flips >= budget {
            continue;
        }
        // (corner, neighbour, its corner, new scores, region change)
        let mut best: Option<(usize, u32, usize, f64, f64, bool)> = None;
        for i in 0..3 {
            let u = topology.adjacent[t as usize][i];
            if u == NONE {
                continue;
            }
            let recolour = mesh.material_of(t as usize) != mesh.material_of(u as usize);
            if recolour
                && !topology.region_change_allowed(
                    mesh,
                    curve,
                    on_curve,
                    t,
                    mesh.material_of(u as usize),
                    tolerance,
                )
            {
                continue;
            }
            let Some((u, j, a, b)) = topology.convex_flip(mesh, t, i) else {
                continue;
            };
            let x = |v: u32| mesh.vertices[v as usize];
            let (sa, sb) = (
                score_2d(x(a[0]), x(a[1]), x(a[2])),
                score_2d(x(b[0]), x(b[1]), x(b[2])),
            );
            let old = (score_at(mesh, scores, t), score_at(mesh, scores, u));
            let reference = best.map_or(old, |(_, _, _, ba, bb, _)| (ba, bb));
            if pair_better((sa, sb), reference) {
                best = Some((i, u, j, sa, sb, recolour));
            }
        }
        if let Some((i, u, j, sa, sb, recolour)) = best {
            if recolour {
                mesh.copy_material(t as usize, u as usize);
            }
            topology.flip(mesh, t, i, u, j);
            scores[t as usize] = sa;
            scores[u as usize] = sb;
            flips += 1;
            changed.extend([t, u]);
            for w in [t, u] {
                if scores[w as usize] < target {
                    stack.push(w);
                }
            }
        }
    }
    flips
}

/// Moves the mobile vertices of the triangles in `seeds` to raise the worst score of their
/// stars (see [`improve`]); vertices on the curve slide along it and stop at its corners, and
/// a vertex sitting on a corner stays unless `release_corners`. Returns the moved vertices and
/// pushes every triangle whose score changed onto `changed`.
#[allow(clippy::too_many_arguments)]
pub fn smooth_triangles(
    mesh: &mut TriMesh,
    topology: &Topology,
    scores: &mut [f64],
    mobility: &[Mobility],
    curve: &Curve,
    seeds: &[u32],
    target: f64,
    release_corners: bool,
    changed: &mut Vec<u32>,
) -> Vec<u32> {
    let mut todo: Vec<u32> = seeds
        .iter()
        .flat_map(|&t| mesh.elements[t as usize])
        .filter(|&v| mobility[v as usize] != Mobility::Fixed)
        .collect();
    todo.sort_unstable();
    todo.dedup();
    let directions = directions(2);
    let mut star: SmallVec<[u32; 24]> = SmallVec::new();
    let mut moved = Vec::new();
    for v in todo {
        topology.star(mesh, v, &mut star);
        let current = star
            .iter()
            .map(|&t| score_at(mesh, scores, t))
            .fold(f64::INFINITY, f64::min);
        if current >= target {
            continue;
        }
        let here = mesh.vertices[v as usize];
        let star_score = |mesh: &TriMesh, at: DVec3, floor: f64| {
            let mut worst = f64::INFINITY;
            for &t in &star {
                let p = mesh.elements[t as usize].map(|w| {
                    if w == v {
                        at
                    } else {
                        mesh.vertices[w as usize]
                    }
                });
                worst = worst.min(score_2d(p[0], p[1], p[2]));
                if worst <= floor {
                    break;
                }
            }
            worst
        };
        let shortest = star
            .iter()
            .flat_map(|&t| mesh.elements[t as usize])
            .filter(|&w| w != v)
            .map(|w| (mesh.vertices[w as usize] - here).length())
            .fold(f64::INFINITY, f64::min);
        let mut best = (current, here);
        if mobility[v as usize] == Mobility::OnBoundary {
            let hit = curve.closest(here.truncate());
            let [a, b] = curve.segments[hit.segment as usize];
            let at_point =
                |k: u32| (curve.points[k as usize] - hit.point).length() <= shortest * 1e-9;
            let on_corner = [a, b]
                .into_iter()
                .any(|k| curve.is_corner(k) && at_point(k));
            // Where touching loops meet, all their interfaces end: that vertex never slides.
            let on_junction = [a, b]
                .into_iter()
                .any(|k| curve.is_junction(k) && at_point(k));
            if on_corner && (!release_corners || on_junction) {
                continue;
            }
            // Along the segment both ways; from a corner, also into the segment beyond it.
            let mut starts: SmallVec<[(u32, f64); 3]> =
                SmallVec::from_slice(&[(hit.segment, 1.0), (hit.segment, -1.0)]);
            if on_corner {
                if at_point(b) {
                    starts.push((curve.next_segment(hit.segment), 1.0));
                } else {
                    starts.push((curve.previous_segment(hit.segment), -1.0));
                }
            }
            for step in STEPS {
                for &(segment, sign) in &starts {
                    let (_, p) = curve.walk(segment, hit.point, sign * step * shortest);
                    let at = p.extend(0.0);
                    let s = star_score(mesh, at, best.0 + 1e-9);
                    if s > best.0 + 1e-9 {
                        best = (s, at);
                    }
                }
            }
        } else {
            for step in STEPS {
                for d in &directions {
                    let at = here + *d * (step * shortest);
                    let s = star_score(mesh, at, best.0 + 1e-9);
                    if s > best.0 + 1e-9 {
                        best = (s, at);
                    }
                }
            }
        }
        if best.1 != here {
            mesh.vertices[v as usize] = best.1;
            for &t in &star {
                let [a, b, c] = mesh.elements[t as usize].map(|w| mesh.vertices[w as usize]);
                scores[t as usize] = score_2d(a, b, c);
            }
            changed.extend_from_slice(&star);
            moved.push(v);
        }
    }
    moved
}

/// Score below which a triangle is worked on: within a degree of the range's ends.
const TARGET: f64 = 1.0;
/// Rounds of (flips, vertex moves).
const ROUNDS: usize = 6;

/// The score of triangle t, computed on first use (`scores` holds NaN for "not yet").
#[inline]
fn score_at(mesh: &TriMesh, scores: &mut [f64], t: u32) -> f64 {
    let s = scores[t as usize];
    if !s.is_nan() {
        return s;
    }
    let [a, b, c] = mesh.elements[t as usize].map(|v| mesh.vertices[v as usize]);
    let s = score_2d(a, b, c);
    scores[t as usize] = s;
    s
}

/// Flips and vertex moves, alternated, on the triangles scoring below `target`. Returns
/// (vertices moved, edges flipped).
pub fn improve_triangles(
    mesh: &mut TriMesh,
    mobility: &[Mobility],
    curve: &Curve,
    target: f64,
    rounds: usize,
) -> (usize, usize) {
    let (_, _, moved, flipped) =
        improve_triangles_with_ranges(mesh, mobility, curve, target, rounds);
    (moved, flipped)
}

/// [`improve_triangles`], also returning the angle ranges of both regions before and after.
/// Scores are only computed where needed: a trigonometry-free pass finds the triangles that
/// may be below the target, and gives the ranges.
pub fn improve_triangles_with_ranges(
    mesh: &mut TriMesh,
    mobility: &[Mobility],
    curve: &Curve,
    target: f64,
    rounds: usize,
) -> ([AngleRange; 2], [AngleRange; 2], usize, usize) {
    let mut cosines: Vec<(f64, f64)> = mesh
        .elements
        .par_iter()
        .map(|t| {
            let [a, b, c] = t.map(|v| mesh.vertices[v as usize]);
            extreme_cosines(a, b, c)
        })
        .collect();
    let before = ranges_of(&mesh.regions, &cosines);
    // Candidates: an angle within `target` (plus a margin) of the range's ends, or not
    // positively oriented; their exact scores decide.
    let (lo_limit, hi_limit) = (
        cos_deg(crate::TRI_MIN_ANGLE + target + 0.01),
        cos_deg(crate::TRI_MAX_ANGLE - target - 0.01),
    );
    let mut scores = vec![f64::NAN; mesh.elements.len()];
    let mut bad: Vec<u32> = (0..mesh.elements.len() as u32)
        .into_par_iter()
        .filter(|&t| {
            let (lo, hi) = cosines[t as usize];
            let [a, b, c] = mesh.elements[t as usize].map(|v| mesh.vertices[v as usize]);
            lo > lo_limit || hi < hi_limit || orient2(a, b, c) <= 0.0
        })
        .collect();
    for &t in &bad {
        score_at(mesh, &mut scores, t);
    }
    bad.retain(|&t| scores[t as usize] < target);
    if bad.is_empty() {
        return (before, before, 0, 0);
    }
    // Polish, not a crutch: a result that is worse than the construction's at an end where it
    // leaves the target (both regions together) is dropped for the construction's mesh.
    let construction = mesh.clone();
    let mut topology = Topology::new(mesh);
    let on_curve: Vec<bool> = mobility
        .iter()
        .map(|&m| m == Mobility::OnBoundary)
        .collect();
    let (mut moved, mut flipped) = (Vec::new(), 0);
    let mut changed = Vec::new();
    let mut touched: Vec<u32> = Vec::new();
    for _ in 0..rounds {
        changed.clear();
        let flips = flip_triangles(
            mesh,
            &mut topology,
            &mut scores,
            curve,
            &on_curve,
            &bad,
            target,
            &mut changed,
        );
        flipped += flips;
        absorb_changed(&mut bad, &mut touched, &changed, &scores, target);
        changed.clear();
        let m = smooth_triangles(
            mesh,
            &topology,
            &mut scores,
            mobility,
            curve,
            &bad,
            target,
            false,
            &mut changed,
        );
        let moves = m.len();
        moved.extend(m);
        absorb_changed(&mut bad, &mut touched, &changed, &scores, target);
        if bad.is_empty() || flips + moves == 0 {
            break;
        }
    }
    // Angles come before features: where a triangle is still outside the range, the vertices
    // on sharp corners around it may slide off them.
    for _ in 0..rounds {
        let outside: Vec<u32> = bad
            .iter()
            .copied()
            .filter(|&t| scores[t as usize] < 0.0)
            .collect();
        if outside.is_empty() {
            break;
        }
        changed.clear();
        let m = smooth_triangles(
            mesh,
            &topology,
            &mut scores,
            mobility,
            curve,
            &outside,
            target,
            true,
            &mut changed,
        );
        if m.is_empty() {
            break;
        }
        moved.extend(m);
        changed.clear();
        flipped += flip_triangles(
            mesh,
            &mut topology,
            &mut scores,
            curve,
            &on_curve,
            &bad,
            target,
            &mut changed,
        );
        absorb_changed(&mut bad, &mut touched, &changed, &scores, target);
    }
    moved.sort_unstable();
    moved.dedup();
    touched.sort_unstable();
    touched.dedup();
    for &t in &touched {
        let [a, b, c] = mesh.elements[t as usize].map(|v| mesh.vertices[v as usize]);
        cosines[t as usize] = extreme_cosines(a, b, c);
    }
    let after = if touched.is_empty() {
        before
    } else {
        ranges_of(&mesh.regions, &cosines)
    };
    let (b, a) = (before[0].merge(before[1]), after[0].merge(after[1]));
    if a.worse_outside(&b, (crate::TRI_MIN_ANGLE, crate::TRI_MAX_ANGLE)) {
        *mesh = construction;
        return (before, before, 0, 0);
    }
    (before, after, moved.len(), flipped)
}

/// The 2D quality system: improves triangles outside [19.47°, 141.06°] (with a margin) by
/// region-preserving flips and vertex moves, and records the ranges before and after.
pub fn quality_quadtree(world: &mut World) -> Result {
    let curve = world.resource::<crate::resources::CurveInput>().0.clone();
    let mut mesh = std::mem::take(&mut world.resource_mut::<crate::resources::MeshOutput<3>>().0);
    let mobility = vertex_mobility(world, mesh.vertices.len());
    let keep = world
        .resource::<crate::resources::Settings>()
        .0
        .kept_regions();
    let before = kept_ranges(triangle_ranges(&mesh), keep);
    let (moved, flipped) = improve_by_parts(&mut mesh, &mobility, keep, |part, mobility| {
        improve_triangles(part, mobility, &curve, TARGET, ROUNDS)
    });
    let after = triangle_ranges(&mesh);
    world.insert_resource(QualityOutcome::from_ranges(before, after, moved, flipped));
    world.resource_mut::<crate::resources::MeshOutput<3>>().0 = mesh;
    Ok(())
}

/// Takes the triangles a flip or move pass changed into the worklist `bad` (kept sorted,
/// unique and only below `target`) and into `touched`.
fn absorb_changed(
    bad: &mut Vec<u32>,
    touched: &mut Vec<u32>,
    changed: &[u32],
    scores: &[f64],
    target: f64,
) {
    bad.extend_from_slice(changed);
    touched.extend_from_slice(changed);
    bad.sort_unstable();
    bad.dedup();
    bad.retain(|&t| scores[t as usize] < target);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn score_of(mesh: &TriMesh, t: usize) -> f64 {
        let [a, b, c] = mesh.elements[t].map(|v| mesh.vertices[v as usize]);
        score_2d(a, b, c)
    }

    #[test]
    fn the_floor_test_agrees_with_the_score() {
        let mut checked = 0;
        for floor in [-200.0, -180.0, -30.0, -5.0, 0.0, 3.0, 12.5, 25.0] {
            let test = ScoreFloor::new(floor);
            for i in 0..30 {
                for j in 0..30 {
                    let a = DVec3::ZERO;
                    let b = DVec3::new(1.0, 0.0, 0.0);
                    let c = DVec3::new(-1.5 + i as f64 * 0.13, -0.3 + j as f64 * 0.09, 0.0);
                    let s = score_2d(a, b, c);
                    if (s - floor).abs() > 1e-6 {
                        assert_eq!(
                            test.passes(a, b, c),
                            s >= floor,
                            "floor {floor} score {s} at {c}"
                        );
                        checked += 1;
                    }
                }
            }
        }
        assert!(checked > 6000);
    }

    #[test]
    fn polynomial_score_is_close_to_the_exact_one() {
        let mut worst = 0.0f64;
        for i in 0..40 {
            for j in 0..40 {
                let a = DVec3::ZERO;
                let b = DVec3::new(1.0, 0.0, 0.0);
                let c = DVec3::new(-1.5 + i as f64 * 0.1, 0.01 + j as f64 * 0.07, 0.0);
                worst = worst.max((fast_score_2d(a, b, c) - score_2d(a, b, c)).abs());
            }
        }
        assert!(worst < SCORE_MARGIN / 4.0, "{worst}");
        assert_eq!(fast_score_2d(DVec3::ZERO, DVec3::Y, DVec3::X), -180.0);
    }

    #[test]
    fn fast_score_matches_the_reference() {
        let pts = [
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(1.0, 0.1, 0.0),
            DVec3::new(0.3, 0.9, 0.0),
            DVec3::new(2.0, 0.05, 0.0),
            DVec3::new(-0.5, 0.01, 0.0),
            DVec3::new(0.5, 0.0001, 0.0),
        ];
        for &a in &pts {
            for &b in &pts {
                for &c in &pts {
                    let (x, y) = (
                        score_2d(a, b, c),
                        crate::geometry::angles::angle_score_2d(a, b, c),
                    );
                    assert!((x - y).abs() < 1e-6, "{a} {b} {c}: {x} vs {y}");
                }
            }
        }
    }

    /// Two slivers (0, 1, 2) and (0, 2, 3) on the long diagonal of a thin rhombus, both
    /// interior, and an exterior triangle (0, 4, 1) below: the edge 0-1 is region boundary.
    fn kite() -> TriMesh {
        TriMesh {
            vertices: vec![
                DVec3::new(0.0, 0.0, 0.0),
                DVec3::new(2.0, -0.3, 0.0),
                DVec3::new(4.0, 0.0, 0.0),
                DVec3::new(2.0, 0.3, 0.0),
                DVec3::new(0.0, -2.0, 0.0),
            ],
            elements: vec![[0, 1, 2], [0, 2, 3], [0, 4, 1]],
            regions: vec![Region::Interior, Region::Interior, Region::Exterior],
            ..Default::default()
        }
    }

    const SAMPLING: crate::geometry::curve::Sampling = crate::geometry::curve::Sampling {
        max_turn_deg: 10.0,
        chord_error: 1e-3,
    };

    /// A curve that plays no part.
    fn far_curve() -> Curve {
        let ring = vec![
            DVec2::new(-10.0, -10.0),
            DVec2::new(10.0, -10.0),
            DVec2::new(0.0, 10.0),
        ];
        Curve::new(vec![ring], SAMPLING).unwrap()
    }

    /// A hexagon cut by the curve y = 0 (the bottom side of the curve's rectangle). The sliver
    /// (a, b, m) lies along the curve, with m 1e-12 above it; it is interior, so the region
    /// boundary runs L - a - b - R and no plain flip can remove it.
    fn sliver_on_curve() -> (TriMesh, Curve) {
        let (l, a, m, b, r) = (0, 1, 2, 3, 4);
        let (top, bottom) = (5, 6);
        let mesh = TriMesh {
            vertices: vec![
                DVec3::new(-2.0, 0.0, 0.0),
                DVec3::new(0.0, 0.0, 0.0),
                DVec3::new(1.0, 1e-12, 0.0),
                DVec3::new(2.0, 0.0, 0.0),
                DVec3::new(4.0, 0.0, 0.0),
                DVec3::new(1.0, 2.0, 0.0),
                DVec3::new(1.0, -2.0, 0.0),
            ],
            elements: vec![
                [a, b, m],
                [a, m, top],
                [m, b, top],
                [l, a, top],
                [b, r, top],
                [b, a, bottom],
                [a, l, bottom],
                [r, b, bottom],
            ],
            regions: [[Region::Interior; 5].as_slice(), &[Region::Exterior; 3]].concat(),
            ..Default::default()
        };
        let ring = vec![
            DVec2::new(-3.0, 0.0),
            DVec2::new(5.0, 0.0),
            DVec2::new(5.0, 5.0),
            DVec2::new(-3.0, 5.0),
        ];
        (mesh, Curve::new(vec![ring], SAMPLING).unwrap())
    }

    #[test]
    fn a_sliver_along_the_curve_changes_region_and_flips() {
        let (mut mesh, curve) = sliver_on_curve();
        assert!(valid(&mesh));
        let mut topology = Topology::new(&mesh);
        let mut on_curve = vec![true, true, true, true, true, false, false];
        assert_eq!(topology.interface_edges(&mesh, 1), 2);
        assert_eq!(topology.interface_edges(&mesh, 2), 0);
        // Not when a corner is off the curve.
        on_curve[2] = false;
        assert!(!topology.region_change_allowed(
            &mesh,
            &curve,
            &on_curve,
            0,
            Region::Exterior.tag(),
            1e-9
        ));
        on_curve[2] = true;
        assert!(topology.region_change_allowed(
            &mesh,
            &curve,
            &on_curve,
            0,
            Region::Exterior.tag(),
            1e-9
        ));
        let mut scores: Vec<f64> = (0..mesh.len()).map(|t| score_of(&mesh, t)).collect();
        assert!(scores[0] < -19.0);
        let mut changed = Vec::new();
        let seeds: Vec<u32> = (0..mesh.len() as u32).collect();
        let flips = flip_triangles(
            &mut mesh,
            &mut topology,
            &mut scores,
            &curve,
            &on_curve,
            &seeds,
            TARGET,
            &mut changed,
        );
        assert_eq!(flips, 1);
        assert!(valid(&mesh));
        let worst = (0..mesh.len())
            .map(|t| score_of(&mesh, t))
            .fold(f64::INFINITY, f64::min);
        assert!(worst > 5.0, "{worst}");
        // The boundary now runs L - a - m - b - R: every interface vertex on the curve.
        for v in 1..4 {
            assert_eq!(topology.interface_edges(&mesh, v), 2, "vertex {v}");
        }
        assert_eq!(topology.interface_edges(&mesh, 5), 0);
    }

    #[test]
    fn no_region_change_that_would_pinch_the_boundary_or_leave_the_curve() {
        // Far from the curve: m at height 0.5 makes the new boundary edges leave it.
        let (mut mesh, curve) = sliver_on_curve();
        mesh.vertices[2].y = 0.5;
        let topology = Topology::new(&mesh);
        let on_curve = vec![true, true, true, true, true, false, false];
        assert!(!topology.region_change_allowed(
            &mesh,
            &curve,
            &on_curve,
            0,
            Region::Exterior.tag(),
            1e-9
        ));
        // m already on the boundary through an exterior triangle (m, t2, t1) above it: the
        // change would give it four boundary edges.
        let (mut mesh, curve) = sliver_on_curve();
        let (l, a, m, b, r) = (0, 1, 2, 3, 4);
        let (t1, t2) = (7, 8);
        mesh.vertices
            .extend([DVec3::new(0.5, 2.0, 0.0), DVec3::new(1.5, 2.0, 0.0)]);
        mesh.elements[1..5].copy_from_slice(&[[a, m, t1], [m, t2, t1], [m, b, t2], [l, a, t1]]);
        mesh.elements.push([b, r, t2]);
        mesh.regions = vec![
            Region::Interior,
            Region::Interior,
            Region::Exterior,
            Region::Interior,
            Region::Interior,
        ];
        mesh.regions.extend([Region::Exterior; 3]);
        mesh.regions.push(Region::Interior);
        let topology = Topology::new(&mesh);
        assert_eq!(topology.interface_edges(&mesh, m), 2);
        let on_curve = vec![true; mesh.vertices.len()];
        assert!(!topology.region_change_allowed(
            &mesh,
            &curve,
            &on_curve,
            0,
            Region::Exterior.tag(),
            1e-9
        ));
    }

    fn valid(mesh: &TriMesh) -> bool {
        let options = crate::check::CheckOptions::default();
        let check = crate::check::check(mesh, &options, None);
        check.non_positive == 0
            && check.overshared_faces == 0
            && check.orientation_conflicts == 0
            && check.open_boundary == 0
    }

    #[test]
    fn a_flip_keeps_the_mesh_valid_and_raises_the_worst_angle() {
        let mut mesh = kite();
        assert!(valid(&mesh));
        let mut topology = Topology::new(&mesh);
        assert_eq!(topology.adjacent[0], [NONE, 1, 2]);
        let mut scores: Vec<f64> = (0..mesh.len()).map(|t| score_of(&mesh, t)).collect();
        let worst_before = scores.iter().copied().fold(f64::INFINITY, f64::min);
        let mut changed = Vec::new();
        let curve = far_curve();
        let on_curve = vec![false; mesh.vertices.len()];
        let flips = flip_triangles(
            &mut mesh,
            &mut topology,
            &mut scores,
            &curve,
            &on_curve,
            &[0, 1, 2],
            TARGET,
            &mut changed,
        );
        assert_eq!(flips, 1);
        assert!(valid(&mesh));
        let worst_after = (0..2)
            .map(|t| score_of(&mesh, t))
            .fold(f64::INFINITY, f64::min);
        assert!(worst_after > worst_before);
        // The region boundary (edge 0-1 between the interior and the exterior) is untouched.
        let has_edge =
            |t: [u32; 3], a: u32, b: u32| (0..3).any(|k| t[k] == a && t[(k + 1) % 3] == b);
        assert!(mesh.elements[..2].iter().any(|&t| has_edge(t, 0, 1)));
        assert!(has_edge(mesh.elements[2], 4, 1));
        // The topology follows the flip: every neighbour link is mutual.
        for (t, n) in topology.adjacent.iter().enumerate() {
            for &u in n {
                if u != NONE {
                    assert!(topology.adjacent[u as usize].contains(&(t as u32)));
                }
            }
        }
        let mut star = SmallVec::new();
        topology.star(&mesh, 0, &mut star);
        star.sort_unstable();
        assert_eq!(star.as_slice(), &[1, 2]);
        let fresh = Topology::new(&mesh);
        assert_eq!(fresh.adjacent, topology.adjacent);
    }

    #[test]
    fn no_flip_between_regions_or_across_a_quad_that_is_not_strictly_convex() {
        let mut mesh = kite();
        assert!(Topology::new(&mesh).flip_candidate(&mesh, 0, 1).is_some());
        // The same pair in two regions: the diagonal is boundary.
        mesh.regions[1] = Region::Exterior;
        assert!(Topology::new(&mesh).flip_candidate(&mesh, 0, 1).is_none());
        // Reflex at vertex 2.
        let mut mesh = kite();
        mesh.vertices[3] = DVec3::new(6.0, 0.2, 0.0);
        assert!(valid(&mesh));
        assert!(Topology::new(&mesh).flip_candidate(&mesh, 0, 1).is_none());
        // 1, 2 and 3 exactly collinear: the flip would make a zero-area triangle.
        mesh.vertices[3] = DVec3::new(6.0, 0.3, 0.0);
        assert!(valid(&mesh));
        assert!(Topology::new(&mesh).flip_candidate(&mesh, 0, 1).is_none());
        // The root box side (no neighbour).
        assert!(Topology::new(&mesh).flip_candidate(&mesh, 0, 0).is_none());
    }

    #[test]
    fn the_quality_loop_lifts_a_sliver_and_stays_valid() {
        let mut mesh = kite();
        let mobility = vec![Mobility::Fixed; mesh.vertices.len()];
        let curve = far_curve();
        let before = triangle_ranges(&mesh);
        let (_, flipped) = improve_triangles(&mut mesh, &mobility, &curve, TARGET, ROUNDS);
        assert!(flipped >= 1);
        assert!(valid(&mesh));
        let after = triangle_ranges(&mesh);
        assert!(after[0].min_deg > before[0].min_deg);
        assert_eq!(after[1], before[1]);
    }
}
