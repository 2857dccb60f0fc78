//! The 2D boundary: closed polylines sampled from the input contours, with the queries the
//! quadtree mesher needs (closest point, inside test, segment-box overlap, spacing s(i)).

use glam::{DVec2, DVec3};

use super::contour::{Contour, Segment};

/// How finely curved contour pieces are sampled (paper §3.1).
#[derive(Clone, Copy, Debug)]
pub struct Sampling {
    /// Largest turn between neighbouring chords, in degrees (the paper's ε <= 10°).
    pub max_turn_deg: f64,
    /// Largest distance between a chord and the curve it replaces (the paper's δ), absolute.
    pub chord_error: f64,
}

/// Samples each contour into a closed polyline: lines keep their ends; Bézier pieces are split
/// until the tangent turns at most ε over a piece and the chord error is below δ.
pub fn sample_contours(contours: &[Contour], sampling: Sampling) -> Vec<Vec<DVec2>> {
    let max_turn = sampling.max_turn_deg.to_radians();
    contours
        .iter()
        .map(|contour| {
            let mut points = Vec::new();
            for segment in &contour.segments {
                points.push(segment.start());
                if !matches!(segment, Segment::Line(..)) {
                    subdivide(
                        segment,
                        0.0,
                        1.0,
                        max_turn,
                        sampling.chord_error,
                        0,
                        &mut points,
                    );
                }
            }
            points
        })
        .collect()
}

fn tangent(segment: &Segment, t: f64) -> DVec2 {
    let s = 1.0 - t;
    let d = match *segment {
        Segment::Line(a, b) => b - a,
        Segment::Quad(a, b, c) => (b - a) * (2.0 * s) + (c - b) * (2.0 * t),
        Segment::Cubic(a, b, c, d) => {
            (b - a) * (3.0 * s * s) + (c - b) * (6.0 * s * t) + (d - c) * (3.0 * t * t)
        }
    };
    if d.length_squared() > 0.0 {
        d
    } else {
        // A control point coincides with an end: look slightly inside.
        segment.eval((t + 1e-6).min(1.0)) - segment.eval((t - 1e-6).max(0.0))
    }
}

/// Pushes the interior sample points of `segment` on (t0, t1) and the point at t1 unless t1 = 1.
fn subdivide(
    segment: &Segment,
    t0: f64,
    t1: f64,
    max_turn: f64,
    chord_error: f64,
    depth: u32,
    out: &mut Vec<DVec2>,
) {
    let (a, b) = (segment.eval(t0), segment.eval(t1));
    let tm = 0.5 * (t0 + t1);
    let turn = tangent(segment, t0).angle_to(tangent(segment, t1)).abs();
    let error = (0..3)
        .map(|k| {
            let p = segment.eval(t0 + (t1 - t0) * (k as f64 + 1.0) / 4.0);
            distance_to_segment(p, a, b)
        })
        .fold(0.0, f64::max);
    if depth < 18 && (turn > max_turn || error > chord_error) {
        subdivide(segment, t0, tm, max_turn, chord_error, depth + 1, out);
        subdivide(segment, tm, t1, max_turn, chord_error, depth + 1, out);
    } else if t1 < 1.0 {
        out.push(b);
    }
}

/// Distance from `p` to the segment `ab`.
pub fn distance_to_segment(p: DVec2, a: DVec2, b: DVec2) -> f64 {
    (p - closest_on_segment(p, a, b)).length()
}

/// The point of segment `ab` closest to `p`.
pub fn closest_on_segment(p: DVec2, a: DVec2, b: DVec2) -> DVec2 {
    let d = b - a;
    let len2 = d.length_squared();
    if len2 == 0.0 {
        return a;
    }
    let t = ((p - a).dot(d) / len2).clamp(0.0, 1.0);
    a + d * t
}

/// The closest point of the curve to a query, with the side it lies on.
#[derive(Clone, Copy, Debug)]
pub struct CurveHit {
    pub point: DVec2,
    pub distance: f64,
    pub segment: u32,
}

/// Closed polylines with a segment index. Built by [`Curve::new`], which rejects unusable input.
#[derive(Clone, Debug)]
pub struct Curve {
    /// All sample points, loop after loop.
    pub points: Vec<DVec2>,
    /// Segment i joins `points[segments[i][0]]` to `points[segments[i][1]]`.
    pub segments: Vec<[u32; 2]>,
    /// Loop (component) of each segment.
    pub segment_loop: Vec<u32>,
    /// Start of each loop in `points`, plus the total at the end.
    pub loop_starts: Vec<u32>,
    /// s(i) of the paper for the vertices chosen as size samples X (distance to the nearest
    /// other sample); infinite for the other vertices.
    pub spacing: Vec<f64>,
    /// Turn of the polyline at each point (angle between the incoming and the outgoing chord),
    /// in degrees: 0 on a straight run, above [`CORNER_TURN_DEG`] at a sharp corner.
    pub turn_deg: Vec<f64>,
    /// Lower and upper corner of the bounding box.
    pub min: DVec2,
    pub max: DVec2,
    bands: ScanBands,
    grid: SegmentGrid,
    /// Set when loops touch (share edges or points): the curve then separates several
    /// materials, one per loop.
    touching: Option<Box<Touching>>,
}

/// What a curve whose loops touch knows of them: each loop encloses a material of its own,
/// and the edges two loops share are one interface between two materials.
#[derive(Clone, Debug)]
pub struct Touching {
    /// For every segment, the other loop with a coincident segment (`u32::MAX`: none). Of two
    /// coincident segments only the one of the lower loop is in the segment index.
    pub shared_with: Vec<u32>,
    /// Area each loop encloses.
    pub area: Vec<f64>,
    /// Number of other loops enclosing each loop (odd: a hole).
    pub depth: Vec<u32>,
    /// Points where loops meet at an end of a shared run or at a single point: kept as
    /// corners (a minimizer there, no sliding over them).
    pub junction: Vec<bool>,
    /// The loop pairs that share segments, sorted (lower loop first).
    pub pairs: Vec<[u32; 2]>,
}

/// How two loops meet, when they do.
enum Contact {
    /// Segments cross, or a loop touches or folds back on itself: refused.
    Cross(DVec2),
    /// Loops of different rings meet only along shared edges or at points.
    Touch,
}

impl Curve {
    /// Builds the curve from closed polylines, dropping repeated points; fails on empty input,
    /// NaN, degenerate loops and self-intersections (with a message saying where). The size
    /// samples X are chosen among the vertices by `sampling` (see [`decompose`]).
    /// Loops that touch one another (shared edges, single points) but do not overlap are
    /// accepted: each then encloses a material of its own ([`Curve::touching`]).
    pub fn new(loops: Vec<Vec<DVec2>>, sampling: Sampling) -> Result<Curve, String> {
        Curve::build(loops, sampling, false)
    }

    /// [`Curve::new`]; `noded` when the points of touching loops have been inserted into one
    /// another's segments already.
    fn build(loops: Vec<Vec<DVec2>>, sampling: Sampling, noded: bool) -> Result<Curve, String> {
        let mut all: Vec<DVec2> = loops.iter().flatten().copied().collect();
        if all.is_empty() {
            return Err("the input has no outline".into());
        }
        if let Some(p) = all.iter().find(|p| !p.is_finite()) {
            return Err(format!(
                "a coordinate is not a finite number ({}, {})",
                p.x, p.y
            ));
        }
        let (min, max) = all
            .iter()
            .fold((all[0], all[0]), |(lo, hi), &p| (lo.min(p), hi.max(p)));
        let diagonal = (max - min).length();
        if diagonal <= 0.0 {
            return Err("the outline has zero extent".into());
        }
        let eps = diagonal * 1e-12;
        all.clear();
        let mut segments = Vec::new();
        let mut segment_loop = Vec::new();
        let mut loop_starts = vec![0u32];
        for (index, mut ring) in loops.into_iter().enumerate() {
            ring.dedup_by(|a, b| (*a - *b).length() <= eps);
            while ring.len() > 1 && (ring[0] - ring[ring.len() - 1]).length() <= eps {
                ring.pop();
            }
            if has_no_area(&ring, diagonal) {
                return Err(format!(
                    "outline {} is degenerate (fewer than 3 distinct points or no area)",
                    index + 1
                ));
            }
            let start = all.len() as u32;
            let n = ring.len() as u32;
            for i in 0..n {
                segments.push([start + i, start + (i + 1) % n]);
                segment_loop.push(loop_starts.len() as u32 - 1);
            }
            all.extend(ring);
            loop_starts.push(all.len() as u32);
        }
        let mut grid = SegmentGrid::new(&all, &segments, min, max, |_| true);
        let bands = ScanBands::new(&all, &segments, min, max);
        let touching = match grid.find_intersection(&all, &segments, &segment_loop, eps) {
            Some(Contact::Cross(at)) => {
                return Err(format!(
                    "the outline intersects itself near ({:.6}, {:.6})",
                    at.x, at.y
                ));
            }
            Some(Contact::Touch) if !noded => {
                weld(&mut all, &segment_loop, &grid, eps);
                let grid = SegmentGrid::new(&all, &segments, min, max, |_| true);
                let loops = node(&all, &loop_starts, &segment_loop, &grid);
                return Curve::build(loops, sampling, true);
            }
            Some(Contact::Touch) => {
                let touching =
                    Touching::new(&all, &segments, &segment_loop, &loop_starts, &grid, &bands)?;
                // The segment index keeps one of two coincident segments.
                grid = SegmentGrid::new(&all, &segments, min, max, |s| {
                    touching.shared_with[s] == u32::MAX || touching.shared_with[s] > segment_loop[s]
                });
                Some(Box::new(touching))
            }
            None => None,
        };
        let mut is_sample = vec![false; all.len()];
        for w in loop_starts.windows(2) {
            let range = w[0] as usize..w[1] as usize;
            decompose(&all[range.clone()], sampling, &mut is_sample[range]);
        }
        let spacing = nearest_other_sample(&all, &is_sample, &grid, &segments);
        let mut turn_deg = vec![0.0; all.len()];
        for w in loop_starts.windows(2) {
            let (start, n) = (w[0] as usize, (w[1] - w[0]) as usize);
            for k in 0..n {
                let prev = all[start + (k + n - 1) % n];
                let (here, next) = (all[start + k], all[start + (k + 1) % n]);
                turn_deg[start + k] = (here - prev).angle_to(next - here).abs().to_degrees();
            }
        }
        if let Some(t) = &touching {
            for (turn, _) in turn_deg.iter_mut().zip(&t.junction).filter(|(_, j)| **j) {
                *turn = 180.0;
            }
        }
        Ok(Curve {
            points: all,
            segments,
            segment_loop,
            loop_starts,
            spacing,
            turn_deg,
            min,
            max,
            bands,
            grid,
            touching,
        })
    }

    /// The loops' materials when they touch one another, else `None` (one curve, two sides).
    pub fn touching(&self) -> Option<&Touching> {
        self.touching.as_deref()
    }

    /// The material label of `p`: with touching loops, 0 outside every loop and 1 + k inside
    /// loop k (the innermost, when loops nest); otherwise 1 inside ([`Curve::is_inside`]) and
    /// 0 outside.
    pub fn label(&self, p: DVec2) -> u32 {
        let Some(touching) = &self.touching else {
            return u32::from(self.is_inside(p));
        };
        let mut odd = smallvec::SmallVec::new();
        self.bands.odd_loops(
            p,
            &self.points,
            &self.segments,
            &self.segment_loop,
            &mut odd,
        );
        odd.iter()
            .min_by(|&&a, &&b| touching.area[a as usize].total_cmp(&touching.area[b as usize]))
            .map_or(0, |&k| k + 1)
    }

    /// True when point `i` is where touching loops meet ([`Touching::junction`]).
    pub fn is_junction(&self, i: u32) -> bool {
        self.touching
            .as_ref()
            .is_some_and(|t| t.junction[i as usize])
    }

    /// True when the polyline turns by more than [`CORNER_TURN_DEG`] at point `i`: a feature
    /// the mesh keeps (a minimizer is put on it, boundary vertices do not slide over it).
    pub fn is_corner(&self, i: u32) -> bool {
        self.turn_deg[i as usize] > CORNER_TURN_DEG
    }

    /// How far the mesh boundary may cut off corner `i` when a cell of side `size` holds it
    /// but does not keep it: the chord between boundary points a cell's diagonal away on its
    /// two sides.
    pub fn corner_cut(&self, i: u32, size: f64) -> f64 {
        let half_turn = (self.turn_deg[i as usize].min(180.0) * 0.5).to_radians();
        std::f64::consts::SQRT_2 * size * half_turn.sin()
    }

    /// The segment after `s` along its loop.
    pub fn next_segment(&self, s: u32) -> u32 {
        let l = self.segment_loop[s as usize] as usize;
        if s + 1 == self.loop_starts[l + 1] {
            self.loop_starts[l]
        } else {
            s + 1
        }
    }

    /// The segment before `s` along its loop.
    pub fn previous_segment(&self, s: u32) -> u32 {
        let l = self.segment_loop[s as usize] as usize;
        if s == self.loop_starts[l] {
            self.loop_starts[l + 1] - 1
        } else {
            s - 1
        }
    }

    /// Moves from `from` (a point of segment `s`) along the curve by the arc length `distance`
    /// (forwards when positive), segment after segment; stops early at a corner
    /// ([`Curve::is_corner`]) so that a sliding point never cuts one off. Returns the segment
    /// reached and the point.
    pub fn walk(&self, s: u32, from: DVec2, distance: f64) -> (u32, DVec2) {
        let (mut s, mut at, mut left) = (s, from, distance.abs());
        let forward = distance >= 0.0;
        let n = (self.loop_starts[self.segment_loop[s as usize] as usize + 1]
            - self.loop_starts[self.segment_loop[s as usize] as usize]) as usize;
        for _ in 0..n {
            let [a, b] = self.segments[s as usize];
            let end_index = if forward { b } else { a };
            let end = self.points[end_index as usize];
            let room = (end - at).length();
            if left <= room {
                return (
                    s,
                    if room > 0.0 {
                        at + (end - at) * (left / room)
                    } else {
                        at
                    },
                );
            }
            if self.is_corner(end_index) {
                return (s, end);
            }
            left -= room;
            at = end;
            s = if forward {
                self.next_segment(s)
            } else {
                self.previous_segment(s)
            };
        }
        (s, at)
    }

    /// The points of loop `k`, in order (the loop closes from the last back to the first).
    pub fn loop_points(&self, k: usize) -> &[DVec2] {
        &self.points[self.loop_starts[k] as usize..self.loop_starts[k + 1] as usize]
    }

    /// How deep `p` lies inside loop `k` alone (even-odd over its own segments): its distance
    /// to the loop when the loop encloses it, else 0.
    pub fn depth_in_loop(&self, k: usize, p: DVec2) -> f64 {
        let segments =
            &self.segments[self.loop_starts[k] as usize..self.loop_starts[k + 1] as usize];
        let crossings = segments
            .iter()
            .filter(|&&s| ray_crosses(p, &self.points, s))
            .count();
        if crossings % 2 == 0 {
            return 0.0;
        }
        segments
            .iter()
            .map(|&[a, b]| distance_to_segment(p, self.points[a as usize], self.points[b as usize]))
            .fold(f64::INFINITY, f64::min)
    }

    /// The nearest of the ends of `segments` that `keep` accepts closer than `radius` to `p`.
    pub fn point_within(
        &self,
        p: DVec3,
        radius: f64,
        segments: &[u32],
        keep: impl Fn(u32) -> bool,
    ) -> Option<DVec3> {
        segments
            .iter()
            .flat_map(|&s| self.segments[s as usize])
            .filter(|&i| keep(i))
            .map(|i| self.points[i as usize].extend(0.0))
            .map(|j| (j.distance(p), j))
            .filter(|&(d, _)| d <= radius)
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, j)| j)
    }

    /// Length of the bounding-box diagonal.
    pub fn diagonal(&self) -> f64 {
        (self.max - self.min).length()
    }

    /// End points of segment `s`.
    pub fn segment(&self, s: u32) -> (DVec2, DVec2) {
        let [a, b] = self.segments[s as usize];
        (self.points[a as usize], self.points[b as usize])
    }

    /// True when `p` is enclosed by the curve (even-odd rule: holes and islands alternate).
    pub fn is_inside(&self, p: DVec2) -> bool {
        self.bands.crossings(p, &self.points, &self.segments) % 2 == 1
    }

    /// The closest point among `candidates` (segment indices), if any.
    pub fn closest_among(&self, p: DVec2, candidates: &[u32]) -> Option<CurveHit> {
        let mut best: Option<CurveHit> = None;
        for &s in candidates {
            let (a, b) = self.segment(s);
            let q = closest_on_segment(p, a, b);
            let distance = (p - q).length();
            if best.is_none_or(|h| distance < h.distance) {
                best = Some(CurveHit {
                    point: q,
                    distance,
                    segment: s,
                });
            }
        }
        best
    }

    /// The closest point of the whole curve.
    pub fn closest(&self, p: DVec2) -> CurveHit {
        self.grid.closest(p, self)
    }

    /// Distance to the curve, negative inside.
    pub fn signed_distance(&self, p: DVec2) -> f64 {
        let d = self.closest(p).distance;
        if self.is_inside(p) { -d } else { d }
    }

    /// Unit normal of segment `s` pointing to the outside.
    pub fn outward_normal(&self, s: u32, at: DVec2) -> DVec2 {
        let (a, b) = self.segment(s);
        let n = DVec2::new(b.y - a.y, a.x - b.x).normalize_or_zero();
        let probe = (b - a).length().max(self.diagonal() * 1e-9) * 1e-3;
        if self.is_inside(at + n * probe) {
            -n
        } else {
            n
        }
    }

    /// The segments that meet the closed box [lo, hi], sorted, into `out` (cleared first).
    pub fn segments_in_box(&self, lo: DVec2, hi: DVec2, out: &mut Vec<u32>) {
        out.clear();
        let (a, b) = (self.grid.index(lo), self.grid.index(hi));
        for y in a[1]..=b[1] {
            for x in a[0]..=b[0] {
                out.extend_from_slice(&self.grid.cells[y * self.grid.dims[0] + x]);
            }
        }
        out.sort_unstable();
        out.dedup();
        out.retain(|&s| self.segment_meets_box(s, lo, hi));
    }

    /// True when segment `s` meets the closed box [lo, hi].
    pub fn segment_meets_box(&self, s: u32, lo: DVec2, hi: DVec2) -> bool {
        let (a, b) = self.segment(s);
        segment_meets_box(a, b, lo, hi)
    }

    /// The polylines, one per loop.
    pub fn loops(&self) -> Vec<Vec<DVec2>> {
        self.loop_starts
            .windows(2)
            .map(|w| self.points[w[0] as usize..w[1] as usize].to_vec())
            .collect()
    }

    /// Distance from a 3D point (z ignored) to the curve: the boundary check in tests.
    pub fn distance3(&self, p: DVec3) -> f64 {
        self.closest(p.truncate()).distance
    }
}

/// Turn (degrees) above which a polyline point counts as a sharp corner.
pub const CORNER_TURN_DEG: f64 = 30.0;

/// A ring that encloses nothing at the scale of the input (`diagonal`: of its bounding box):
/// fewer than 3 points, or an area within rounding of zero.
pub fn has_no_area(ring: &[DVec2], diagonal: f64) -> bool {
    ring.len() < 3 || polygon_area(ring).abs() <= 1e-12 * diagonal * diagonal
}

/// The signed area of a closed polygon (positive when counter-clockwise).
pub fn polygon_area(points: &[DVec2]) -> f64 {
    let n = points.len();
    (0..n)
        .map(|i| points[i].perp_dot(points[(i + 1) % n]))
        .sum::<f64>()
        * 0.5
}

/// Liang-Barsky clipping: does segment ab meet the closed box?
pub fn segment_meets_box(a: DVec2, b: DVec2, lo: DVec2, hi: DVec2) -> bool {
    let d = b - a;
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for axis in 0..2 {
        let (p, dp, l, h) = (a[axis], d[axis], lo[axis], hi[axis]);
        if dp == 0.0 {
            if p < l || p > h {
                return false;
            }
        } else {
            let (mut ta, mut tb) = ((l - p) / dp, (h - p) / dp);
            if ta > tb {
                std::mem::swap(&mut ta, &mut tb);
            }
            t0 = t0.max(ta);
            t1 = t1.min(tb);
            if t0 > t1 {
                return false;
            }
        }
    }
    true
}

/// Does the ray from `p` to +x cross the segment? Half-open in y, so that a vertex on the ray
/// counts once.
#[inline]
fn ray_crosses(p: DVec2, points: &[DVec2], [a, b]: [u32; 2]) -> bool {
    let (a, b) = (points[a as usize], points[b as usize]);
    (a.y > p.y) != (b.y > p.y) && a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x) > p.x
}

/// Horizontal bands of segments for even-odd ray casting to +x.
#[derive(Clone, Debug)]
struct ScanBands {
    y0: f64,
    height: f64,
    bands: Vec<Vec<u32>>,
}

impl ScanBands {
    fn new(points: &[DVec2], segments: &[[u32; 2]], min: DVec2, max: DVec2) -> ScanBands {
        let count = (segments.len() / 4).clamp(1, 4096);
        let height = ((max.y - min.y) / count as f64).max(f64::MIN_POSITIVE);
        let mut scan = ScanBands {
            y0: min.y,
            height,
            bands: vec![Vec::new(); count],
        };
        for (s, &[a, b]) in segments.iter().enumerate() {
            let (ya, yb) = (points[a as usize].y, points[b as usize].y);
            let (lo, hi) = (scan.band_of(ya.min(yb)), scan.band_of(ya.max(yb)));
            for band in &mut scan.bands[lo..=hi] {
                band.push(s as u32);
            }
        }
        scan
    }

    /// The band of height y; the same rounding for registering and for querying, so that a
    /// query exactly on a band edge sees the segments ending there.
    fn band_of(&self, y: f64) -> usize {
        (((y - self.y0) / self.height).floor().max(0.0) as usize).min(self.bands.len() - 1)
    }

    fn crossings(&self, p: DVec2, points: &[DVec2], segments: &[[u32; 2]]) -> usize {
        if !(p.y >= self.y0 && p.y <= self.y0 + self.height * self.bands.len() as f64) {
            return 0;
        }
        self.bands[self.band_of(p.y)]
            .iter()
            .filter(|&&s| ray_crosses(p, points, segments[s as usize]))
            .count()
    }

    /// The loops that a ray from `p` to +x crosses an odd number of times (those enclosing
    /// `p`), into `out`.
    fn odd_loops(
        &self,
        p: DVec2,
        points: &[DVec2],
        segments: &[[u32; 2]],
        segment_loop: &[u32],
        out: &mut smallvec::SmallVec<[u32; 8]>,
    ) {
        out.clear();
        if !(p.y >= self.y0 && p.y <= self.y0 + self.height * self.bands.len() as f64) {
            return;
        }
        let mut crossed: smallvec::SmallVec<[u32; 16]> = self.bands[self.band_of(p.y)]
            .iter()
            .filter(|&&s| ray_crosses(p, points, segments[s as usize]))
            .map(|&s| segment_loop[s as usize])
            .collect();
        crossed.sort_unstable();
        for run in crossed.chunk_by(|a, b| a == b) {
            if run.len() % 2 == 1 {
                out.push(run[0]);
            }
        }
    }
}

/// A uniform grid of segments for closest-point and intersection queries.
#[derive(Clone, Debug)]
struct SegmentGrid {
    origin: DVec2,
    cell: f64,
    dims: [usize; 2],
    cells: Vec<Vec<u32>>,
}

impl SegmentGrid {
    /// The grid of the segments that pass `keep`.
    fn new(
        points: &[DVec2],
        segments: &[[u32; 2]],
        min: DVec2,
        max: DVec2,
        keep: impl Fn(usize) -> bool,
    ) -> SegmentGrid {
        let extent = (max - min).max(DVec2::splat((max - min).max_element() * 1e-3));
        let cell = (extent.x * extent.y / segments.len().max(1) as f64).sqrt() * 2.0;
        let dims = [
            ((extent.x / cell).ceil() as usize).clamp(1, 2048),
            ((extent.y / cell).ceil() as usize).clamp(1, 2048),
        ];
        let cell = (extent.x / dims[0] as f64).max(extent.y / dims[1] as f64);
        let mut grid = SegmentGrid {
            origin: min,
            cell,
            dims,
            cells: vec![Vec::new(); dims[0] * dims[1]],
        };
        for (s, &[a, b]) in segments.iter().enumerate().filter(|(s, _)| keep(*s)) {
            let (a, b) = (points[a as usize], points[b as usize]);
            let (lo, hi) = (grid.index(a.min(b)), grid.index(a.max(b)));
            for y in lo[1]..=hi[1] {
                for x in lo[0]..=hi[0] {
                    let (clo, chi) = grid.cell_box(x, y);
                    if segment_meets_box(a, b, clo, chi) {
                        grid.cells[y * dims[0] + x].push(s as u32);
                    }
                }
            }
        }
        grid
    }

    fn index(&self, p: DVec2) -> [usize; 2] {
        let q = (p - self.origin) / self.cell;
        [
            (q.x.floor().max(0.0) as usize).min(self.dims[0] - 1),
            (q.y.floor().max(0.0) as usize).min(self.dims[1] - 1),
        ]
    }

    fn cell_box(&self, x: usize, y: usize) -> (DVec2, DVec2) {
        let lo = self.origin + DVec2::new(x as f64, y as f64) * self.cell;
        let pad = self.cell * 1e-9;
        (lo - pad, lo + DVec2::splat(self.cell) + pad)
    }

    /// Ring search outwards until the best hit is closer than the unexplored rings.
    fn closest(&self, p: DVec2, curve: &Curve) -> CurveHit {
        let [cx, cy] = self.index(p);
        let outside = ((p - self.origin) / self.cell).abs().max_element().max(0.0);
        let mut best: Option<CurveHit> = None;
        let max_ring = self.dims[0].max(self.dims[1]) + outside as usize + 1;
        for ring in 0..=max_ring {
            let x0 = cx.saturating_sub(ring);
            let y0 = cy.saturating_sub(ring);
            let x1 = (cx + ring).min(self.dims[0] - 1);
            let y1 = (cy + ring).min(self.dims[1] - 1);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    let on_ring = x == cx.saturating_sub(ring)
                        || y == cy.saturating_sub(ring)
                        || x == cx + ring
                        || y == cy + ring;
                    if ring > 0 && !on_ring {
                        continue;
                    }
                    if let Some(hit) = curve.closest_among(p, &self.cells[y * self.dims[0] + x])
                        && best.is_none_or(|b| hit.distance < b.distance)
                    {
                        best = Some(hit);
                    }
                }
            }
            if let Some(b) = best {
                // Everything beyond this ring is at least `ring * cell` away from p's cell.
                if b.distance <= ring as f64 * self.cell {
                    break;
                }
            }
        }
        best.unwrap_or_else(|| {
            curve
                .closest_among(p, &(0..curve.segments.len() as u32).collect::<Vec<_>>())
                .expect("a curve has segments")
        })
    }

    /// How the loops meet: a crossing (or a loop touching or folding back on itself) wins
    /// over a touch between different loops; `None` when no two segments meet but neighbours.
    fn find_intersection(
        &self,
        points: &[DVec2],
        segments: &[[u32; 2]],
        segment_loop: &[u32],
        weld: f64,
    ) -> Option<Contact> {
        use rayon::prelude::*;
        use std::sync::atomic::{AtomicBool, Ordering};
        let touch = AtomicBool::new(false);
        let cross = self.cells.par_iter().find_map_any(|cell| {
            for (i, &s) in cell.iter().enumerate() {
                for &t in &cell[i + 1..] {
                    let ([a, b], [c, d]) = (segments[s as usize], segments[t as usize]);
                    let shared = [a == c, a == d, b == c, b == d];
                    let (pa, pb, pc, pd) = (
                        points[a as usize],
                        points[b as usize],
                        points[c as usize],
                        points[d as usize],
                    );
                    if shared.iter().any(|&x| x) {
                        // Neighbours: only a fold-back (collinear overlap) is an intersection.
                        let (common, other1, other2) = if a == c {
                            (pa, pb, pd)
                        } else if a == d {
                            (pa, pb, pc)
                        } else if b == c {
                            (pb, pa, pd)
                        } else {
                            (pb, pa, pc)
                        };
                        let u = other1 - common;
                        let v = other2 - common;
                        if orient(common, other1, other2) == 0.0 && u.dot(v) > 0.0 {
                            return Some(common);
                        }
                        continue;
                    }
                    let other_loop = segment_loop[s as usize] != segment_loop[t as usize];
                    if !segments_intersect(pa, pb, pc, pd) {
                        // Ends of different loops a rounding error apart touch too (welded).
                        if other_loop
                            && [(pa, pc), (pa, pd), (pb, pc), (pb, pd)]
                                .iter()
                                .any(|(p, q)| p.distance(*q) <= weld)
                        {
                            touch.store(true, Ordering::Relaxed);
                        }
                        continue;
                    }
                    if !other_loop {
                        return Some((pa + pb) * 0.5);
                    }
                    if let Some(at) = proper_crossing(pa, pb, pc, pd) {
                        return Some(at);
                    }
                    touch.store(true, Ordering::Relaxed);
                }
            }
            None
        });
        match cross {
            Some(at) => Some(Contact::Cross(at)),
            None if touch.into_inner() => Some(Contact::Touch),
            None => None,
        }
    }

    /// Every pair of segments of different loops that meet, as (segment, segment).
    fn contacts(
        &self,
        points: &[DVec2],
        segments: &[[u32; 2]],
        segment_loop: &[u32],
    ) -> Vec<[u32; 2]> {
        let mut out = Vec::new();
        for cell in &self.cells {
            for (i, &s) in cell.iter().enumerate() {
                for &t in &cell[i + 1..] {
                    let ([a, b], [c, d]) = (segments[s as usize], segments[t as usize]);
                    if segment_loop[s as usize] != segment_loop[t as usize]
                        && segments_intersect(
                            points[a as usize],
                            points[b as usize],
                            points[c as usize],
                            points[d as usize],
                        )
                    {
                        out.push([s.min(t), s.max(t)]);
                    }
                }
            }
        }
        out.sort_unstable();
        out.dedup();
        out
    }
}

/// Where the segments ab and cd cross at a point inside both (exact test), if they do.
fn proper_crossing(a: DVec2, b: DVec2, c: DVec2, d: DVec2) -> Option<DVec2> {
    let (o1, o2) = (orient(a, b, c), orient(a, b, d));
    let (o3, o4) = (orient(c, d, a), orient(c, d, b));
    (o1 * o2 < 0.0 && o3 * o4 < 0.0).then(|| {
        let t = o3 / (o3 - o4);
        a + (b - a) * t
    })
}

/// Moves every point onto the first point of another loop within `eps` of it (a rounding
/// error apart: the same vertex written twice), so that touching loops share it exactly.
fn weld(points: &mut [DVec2], segment_loop: &[u32], grid: &SegmentGrid, eps: f64) {
    for cell in &grid.cells {
        for &s in cell {
            for &t in cell {
                let (p, q) = (points[s as usize], points[t as usize]);
                if t < s
                    && segment_loop[t as usize] != segment_loop[s as usize]
                    && p != q
                    && p.distance(q) <= eps
                {
                    points[s as usize] = q;
                }
            }
        }
    }
}

/// The loops again, with every point of another loop that lies inside one of their segments
/// inserted there: loops that share part of an edge then share whole segments.
fn node(
    points: &[DVec2],
    loop_starts: &[u32],
    segment_loop: &[u32],
    grid: &SegmentGrid,
) -> Vec<Vec<DVec2>> {
    // (segment, position along it, point) of every insertion.
    let mut inserts: Vec<(u32, f64, DVec2)> = Vec::new();
    for cell in &grid.cells {
        for &s in cell {
            let (a, b) = (
                points[s as usize],
                points[next_point(loop_starts, segment_loop, s)],
            );
            for &t in cell {
                if segment_loop[t as usize] == segment_loop[s as usize] {
                    continue;
                }
                let c = points[t as usize];
                let along = (c - a).dot(b - a);
                if orient(a, b, c) == 0.0 && along > 0.0 && along < (b - a).length_squared() {
                    inserts.push((s, along / (b - a).length_squared(), c));
                }
            }
        }
    }
    inserts.sort_by(|x, y| x.0.cmp(&y.0).then(x.1.total_cmp(&y.1)));
    inserts.dedup_by(|x, y| x.0 == y.0 && x.2 == y.2);
    let mut next = 0;
    loop_starts
        .windows(2)
        .map(|w| {
            let mut ring = Vec::with_capacity((w[1] - w[0]) as usize);
            for s in w[0]..w[1] {
                ring.push(points[s as usize]);
                while next < inserts.len() && inserts[next].0 == s {
                    ring.push(inserts[next].2);
                    next += 1;
                }
            }
            ring
        })
        .collect()
}

/// The index of the point after point (= segment) `s` along its loop.
fn next_point(loop_starts: &[u32], segment_loop: &[u32], s: u32) -> usize {
    let l = segment_loop[s as usize] as usize;
    if s + 1 == loop_starts[l + 1] {
        loop_starts[l] as usize
    } else {
        s as usize + 1
    }
}

impl Touching {
    /// Finds the shared segments and junctions of touching loops, and refuses loops whose
    /// insides overlap (one inside the other while touching, or lying over each other).
    fn new(
        points: &[DVec2],
        segments: &[[u32; 2]],
        segment_loop: &[u32],
        loop_starts: &[u32],
        grid: &SegmentGrid,
        bands: &ScanBands,
    ) -> Result<Touching, String> {
        use i_overlay::core::fill_rule::FillRule;
        use i_overlay::core::overlay_rule::OverlayRule;
        use i_overlay::float::single::SingleFloatOverlay;
        let loops = loop_starts.len() - 1;
        let ring = |k: usize| &points[loop_starts[k] as usize..loop_starts[k + 1] as usize];
        let area: Vec<f64> = (0..loops).map(|k| polygon_area(ring(k)).abs()).collect();
        let contacts = grid.contacts(points, segments, segment_loop);
        let mut pairs: Vec<[u32; 2]> = contacts
            .iter()
            .map(|&[s, t]| {
                let (a, b) = (segment_loop[s as usize], segment_loop[t as usize]);
                [a.min(b), a.max(b)]
            })
            .collect();
        pairs.sort_unstable();
        pairs.dedup();
        for &[a, b] in &pairs {
            let as_xy =
                |k: u32| -> Vec<[f64; 2]> { ring(k as usize).iter().map(|p| [p.x, p.y]).collect() };
            let common: f64 = as_xy(a)
                .overlay(&as_xy(b), OverlayRule::Intersect, FillRule::NonZero)
                .iter()
                .flatten()
                .map(|r| {
                    let r: Vec<DVec2> = r.iter().map(|&[x, y]| DVec2::new(x, y)).collect();
                    polygon_area(&r)
                })
                .sum::<f64>()
                .abs();
            if common > 1e-9 * area[a as usize].min(area[b as usize]) {
                let at = contacts
                    .iter()
                    .find(|&&[s, t]| {
                        let l = [segment_loop[s as usize], segment_loop[t as usize]];
                        l == [a, b] || l == [b, a]
                    })
                    .map_or(points[loop_starts[a as usize] as usize], |&[s, _]| {
                        points[segments[s as usize][0] as usize]
                    });
                return Err(format!(
                    "outlines {} and {} overlap (they may only touch) near ({:.6}, {:.6})",
                    a + 1,
                    b + 1,
                    at.x,
                    at.y
                ));
            }
        }
        // Coincident segments: the same two end points.
        let key = |s: usize| {
            let [a, b] = segments[s].map(|i| {
                let p = points[i as usize];
                [p.x.to_bits(), p.y.to_bits()]
            });
            [a.min(b), a.max(b)]
        };
        let mut shared_with = vec![u32::MAX; segments.len()];
        for &[s, t] in &contacts {
            if key(s as usize) == key(t as usize) {
                shared_with[s as usize] = segment_loop[t as usize];
                shared_with[t as usize] = segment_loop[s as usize];
            }
        }
        let mut pairs: Vec<[u32; 2]> = (0..segments.len())
            .filter(|&s| shared_with[s] != u32::MAX)
            .map(|s| {
                let (a, b) = (segment_loop[s], shared_with[s]);
                [a.min(b), a.max(b)]
            })
            .collect();
        pairs.sort_unstable();
        pairs.dedup();
        // A point met by another loop is a junction unless the loop runs along the same
        // neighbour on both sides of it.
        let mut met = vec![false; points.len()];
        for &[s, t] in &contacts {
            for (u, v) in [(s, t), (t, s)] {
                for i in segments[u as usize] {
                    let p = points[i as usize];
                    let [c, d] = segments[v as usize];
                    if p == points[c as usize] || p == points[d as usize] {
                        met[i as usize] = true;
                    }
                }
            }
        }
        let junction: Vec<bool> = (0..points.len())
            .map(|i| {
                let l = segment_loop[i] as usize;
                let n = (loop_starts[l + 1] - loop_starts[l]) as usize;
                let before = loop_starts[l] as usize + (i - loop_starts[l] as usize + n - 1) % n;
                met[i] && !(shared_with[i] != u32::MAX && shared_with[i] == shared_with[before])
            })
            .collect();
        // Depth: the loops other than k around a point just inside k.
        let depth = (0..loops)
            .map(|k| {
                let (a, b) = (
                    points[loop_starts[k] as usize],
                    points[next_point(loop_starts, segment_loop, loop_starts[k])],
                );
                let left = DVec2::new(a.y - b.y, b.x - a.x) * 1e-6;
                let inward = if polygon_area(ring(k)) > 0.0 {
                    left
                } else {
                    -left
                };
                let mut odd = smallvec::SmallVec::new();
                bands.odd_loops(
                    (a + b) * 0.5 + inward,
                    points,
                    segments,
                    segment_loop,
                    &mut odd,
                );
                odd.iter().filter(|&&j| j as usize != k).count() as u32
            })
            .collect();
        Ok(Touching {
            shared_with,
            area,
            depth,
            junction,
            pairs,
        })
    }
}

fn orient(a: DVec2, b: DVec2, c: DVec2) -> f64 {
    robust::orient2d(
        robust::Coord { x: a.x, y: a.y },
        robust::Coord { x: b.x, y: b.y },
        robust::Coord { x: c.x, y: c.y },
    )
}

/// Exact test: do the closed segments ab and cd share a point?
pub fn segments_intersect(a: DVec2, b: DVec2, c: DVec2, d: DVec2) -> bool {
    let (o1, o2) = (orient(a, b, c), orient(a, b, d));
    let (o3, o4) = (orient(c, d, a), orient(c, d, b));
    if o1 * o2 < 0.0 && o3 * o4 < 0.0 {
        return true;
    }
    let on = |p: DVec2, q: DVec2, r: DVec2, o: f64| {
        o == 0.0
            && r.x >= p.x.min(q.x)
            && r.x <= p.x.max(q.x)
            && r.y >= p.y.min(q.y)
            && r.y <= p.y.max(q.y)
    };
    on(a, b, c, o1) || on(a, b, d, o2) || on(c, d, a, o3) || on(c, d, b, o4)
}

/// Chooses the size samples X of one closed polyline (paper §3.1): walking along it, the next
/// sample is the farthest vertex such that the polyline turns at most ε and stays within δ of
/// the chord in between. Vertices where the polyline itself turns more than ε (corners) are
/// always samples.
pub fn decompose(points: &[DVec2], sampling: Sampling, is_sample: &mut [bool]) {
    let n = points.len();
    let max_turn = sampling.max_turn_deg.to_radians();
    let dir = |i: usize| points[(i + 1) % n] - points[i % n];
    let turn_at = |i: usize| dir((i + n - 1) % n).angle_to(dir(i)).abs();
    let corners: Vec<usize> = (0..n).filter(|&i| turn_at(i) > max_turn).collect();
    let start = corners.first().copied().unwrap_or(0);
    let mut i = start;
    loop {
        is_sample[i % n] = true;
        let mut j = i + 1;
        while j < start + n {
            let next = j + 1;
            if turn_at(j % n) > max_turn || dir(i % n).angle_to(dir(j % n)).abs() > max_turn {
                break;
            }
            let (a, b) = (points[i % n], points[next % n]);
            let within = (i + 1..next)
                .all(|k| distance_to_segment(points[k % n], a, b) <= sampling.chord_error);
            if !within {
                break;
            }
            j = next;
        }
        if j >= start + n {
            break;
        }
        i = j;
    }
}

/// s(i): the distance from each size sample to its nearest other sample, found through the
/// segment grid (samples are segment ends); infinite for vertices that are not samples.
fn nearest_other_sample(
    points: &[DVec2],
    is_sample: &[bool],
    grid: &SegmentGrid,
    segments: &[[u32; 2]],
) -> Vec<f64> {
    use rayon::prelude::*;
    (0..points.len())
        .into_par_iter()
        .map(|i| {
            if !is_sample[i] {
                return f64::INFINITY;
            }
            let p = points[i];
            let [cx, cy] = grid.index(p);
            let mut best = f64::INFINITY;
            for ring in 0..=grid.dims[0].max(grid.dims[1]) {
                for y in cy.saturating_sub(ring)..=(cy + ring).min(grid.dims[1] - 1) {
                    for x in cx.saturating_sub(ring)..=(cx + ring).min(grid.dims[0] - 1) {
                        if ring > 0
                            && x != cx.saturating_sub(ring)
                            && x != cx + ring
                            && y != cy.saturating_sub(ring)
                            && y != cy + ring
                        {
                            continue;
                        }
                        for &s in &grid.cells[y * grid.dims[0] + x] {
                            for &j in &segments[s as usize] {
                                if j as usize != i && is_sample[j as usize] {
                                    best = best.min((points[j as usize] - p).length());
                                }
                            }
                        }
                    }
                }
                if best <= ring as f64 * grid.cell {
                    break;
                }
            }
            best
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const FINE: Sampling = Sampling {
        max_turn_deg: 10.0,
        chord_error: 1e-3,
    };

    fn square(size: f64, at: DVec2) -> Vec<DVec2> {
        vec![
            at,
            at + DVec2::new(size, 0.0),
            at + DVec2::new(size, size),
            at + DVec2::new(0.0, size),
        ]
    }

    #[test]
    fn inside_follows_even_odd() {
        let curve = Curve::new(
            vec![square(4.0, DVec2::ZERO), square(2.0, DVec2::ONE)],
            FINE,
        )
        .unwrap();
        assert!(curve.is_inside(DVec2::new(0.5, 0.5)));
        assert!(!curve.is_inside(DVec2::new(2.0, 2.0)));
        assert!(!curve.is_inside(DVec2::new(5.0, 2.0)));
    }

    #[test]
    fn closest_matches_brute_force() {
        let ring: Vec<DVec2> = (0..97)
            .map(|i| {
                let t = i as f64 / 97.0 * std::f64::consts::TAU;
                DVec2::new(t.cos(), 0.5 * t.sin()) * (1.0 + 0.2 * (5.0 * t).cos())
            })
            .collect();
        let curve = Curve::new(vec![ring], FINE).unwrap();
        let all: Vec<u32> = (0..curve.segments.len() as u32).collect();
        for k in 0..200 {
            let p = DVec2::new((k as f64 * 0.37).sin() * 2.0, (k as f64 * 0.91).cos() * 1.5);
            let fast = curve.closest(p).distance;
            let slow = curve.closest_among(p, &all).unwrap().distance;
            assert!((fast - slow).abs() < 1e-12, "{p}: {fast} vs {slow}");
        }
    }

    #[test]
    fn rejects_self_intersection_and_nan() {
        let bow = vec![
            DVec2::ZERO,
            DVec2::new(3.0, 0.0),
            DVec2::new(3.0, 2.0),
            DVec2::new(1.0, -1.0),
            DVec2::new(0.0, 2.0),
        ];
        assert!(
            Curve::new(vec![bow], FINE)
                .unwrap_err()
                .contains("intersects itself")
        );
        let nan = vec![DVec2::ZERO, DVec2::X, DVec2::new(f64::NAN, 1.0)];
        assert!(Curve::new(vec![nan], FINE).unwrap_err().contains("finite"));
        let overlapping = vec![square(2.0, DVec2::ZERO), square(2.0, DVec2::ONE)];
        assert!(Curve::new(overlapping, FINE).is_err());
        assert!(Curve::new(vec![], FINE).is_err());
    }

    #[test]
    fn beziers_are_sampled_within_tolerance() {
        let c = Segment::Cubic(
            DVec2::ZERO,
            DVec2::new(0.0, 1.0),
            DVec2::new(1.0, 1.0),
            DVec2::new(1.0, 0.0),
        );
        let contour = Contour {
            segments: vec![c, Segment::Line(DVec2::new(1.0, 0.0), DVec2::ZERO)],
        };
        let sampling = Sampling {
            max_turn_deg: 10.0,
            chord_error: 1e-3,
        };
        let loops = sample_contours(&[contour], sampling);
        let pts = &loops[0];
        assert!(
            pts.len() > 18,
            "a half-turn at 10 degrees needs >= 18 chords"
        );
        for w in pts.windows(3).take(pts.len() - 3) {
            let turn = (w[1] - w[0]).angle_to(w[2] - w[1]).abs().to_degrees();
            assert!(turn <= 10.5, "turn {turn}");
        }
    }

    #[test]
    fn decomposition_keeps_corners_and_thins_smooth_runs() {
        let circle: Vec<DVec2> = (0..720)
            .map(|i| {
                let t = i as f64 / 720.0 * std::f64::consts::TAU;
                DVec2::new(t.cos(), t.sin())
            })
            .collect();
        let curve = Curve::new(vec![circle], FINE).unwrap();
        let samples = curve.spacing.iter().filter(|s| s.is_finite()).count();
        // 10 degrees of turn per chord at most, and the chord error of 1e-3 allows ~10 degrees too.
        assert!((36..=80).contains(&samples), "{samples} samples");
    }

    #[test]
    fn segments_in_a_box() {
        let curve = Curve::new(
            vec![square(4.0, DVec2::ZERO), square(1.0, DVec2::splat(1.5))],
            FINE,
        )
        .unwrap();
        let mut out = Vec::new();
        curve.segments_in_box(DVec2::new(-1.0, -1.0), DVec2::new(0.5, 0.5), &mut out);
        assert_eq!(out, vec![0, 3]);
        curve.segments_in_box(DVec2::new(1.0, 1.0), DVec2::new(3.0, 3.0), &mut out);
        assert_eq!(out, vec![4, 5, 6, 7]);
        curve.segments_in_box(DVec2::new(10.0, 10.0), DVec2::new(11.0, 11.0), &mut out);
        assert!(out.is_empty());
        let all: Vec<u32> = (0..8).collect();
        curve.segments_in_box(DVec2::splat(-5.0), DVec2::splat(9.0), &mut out);
        assert_eq!(out, all);
    }

    #[test]
    fn corners_and_walks_along_the_loop() {
        let curve = Curve::new(vec![square(2.0, DVec2::ZERO)], FINE).unwrap();
        assert!((0..4).all(|i| curve.is_corner(i)));
        assert!((curve.turn_deg[1] - 90.0).abs() < 1e-9);
        assert_eq!(curve.next_segment(3), 0);
        assert_eq!(curve.previous_segment(0), 3);
        // Along the bottom side, then stopped by the corner at (2, 0).
        let (s, p) = curve.walk(0, DVec2::new(0.5, 0.0), 1.0);
        assert_eq!((s, p), (0, DVec2::new(1.5, 0.0)));
        let (_, p) = curve.walk(0, DVec2::new(0.5, 0.0), 5.0);
        assert_eq!(p, DVec2::new(2.0, 0.0));
        let (_, p) = curve.walk(0, DVec2::new(0.5, 0.0), -0.25);
        assert_eq!(p, DVec2::new(0.25, 0.0));
        // A smooth polygon has no corner: the walk goes round.
        let ring: Vec<DVec2> = (0..64)
            .map(|i| {
                let t = i as f64 / 64.0 * std::f64::consts::TAU;
                DVec2::new(t.cos(), t.sin())
            })
            .collect();
        let curve = Curve::new(vec![ring], FINE).unwrap();
        assert!((0..64).all(|i| !curve.is_corner(i)));
        let chord = (curve.points[1] - curve.points[0]).length();
        let (s, p) = curve.walk(0, curve.points[0], chord * 2.5);
        assert_eq!(s, 2);
        assert!(
            (p - (curve.points[2] + (curve.points[3] - curve.points[2]) * 0.5)).length() < 1e-12
        );
        let (s, _) = curve.walk(0, curve.points[0], -chord * 0.5);
        assert_eq!(s, 63);
    }

    #[test]
    fn touching_loops_share_their_edge_once_and_meet_at_junctions() {
        let curve =
            Curve::new(vec![square(1.0, DVec2::ZERO), square(1.0, DVec2::X)], FINE).unwrap();
        let touching = curve.touching().expect("the squares touch");
        // The shared side: segment 1 of the first square, 3 of the second.
        let shared: Vec<usize> = (0..8)
            .filter(|&s| touching.shared_with[s] != u32::MAX)
            .collect();
        assert_eq!(shared, [1, 7]);
        assert_eq!(touching.pairs, [[0, 1]]);
        assert_eq!(touching.depth, [0, 0]);
        let mut found = Vec::new();
        curve.segments_in_box(DVec2::new(0.9, 0.4), DVec2::new(1.1, 0.6), &mut found);
        assert_eq!(found, [1], "the segment index holds the shared side once");
        let junctions: Vec<DVec2> = (0..8)
            .filter(|&i| curve.is_junction(i))
            .map(|i| curve.points[i as usize])
            .collect();
        assert_eq!(
            junctions,
            [DVec2::X, DVec2::ONE, DVec2::X, DVec2::ONE],
            "the ends of the shared side, in both loops"
        );
        assert!(curve.is_corner(1) && curve.is_corner(4));
        assert_eq!(curve.label(DVec2::new(0.5, 0.5)), 1);
        assert_eq!(curve.label(DVec2::new(1.5, 0.5)), 2);
        assert_eq!(curve.label(DVec2::new(2.5, 0.5)), 0);
        // One curve alone: 1 inside, 0 outside, no materials.
        let alone = Curve::new(vec![square(1.0, DVec2::ZERO)], FINE).unwrap();
        assert!(alone.touching().is_none());
        assert_eq!(alone.label(DVec2::new(0.5, 0.5)), 1);
        assert_eq!(alone.label(DVec2::new(1.5, 0.5)), 0);
    }

    #[test]
    fn a_corner_on_another_loops_side_is_inserted_there() {
        // The small square's left corners lie inside the big one's right side.
        let curve = Curve::new(
            vec![square(3.0, DVec2::ZERO), square(1.0, DVec2::new(3.0, 1.0))],
            FINE,
        )
        .unwrap();
        assert_eq!(curve.loop_points(0).len(), 6, "two points inserted");
        let touching = curve.touching().unwrap();
        assert_eq!(
            touching
                .shared_with
                .iter()
                .filter(|&&l| l != u32::MAX)
                .count(),
            2
        );
        let inserted = [DVec2::new(3.0, 1.0), DVec2::new(3.0, 2.0)];
        for (i, p) in curve.points.iter().enumerate() {
            assert_eq!(curve.is_junction(i as u32), inserted.contains(p), "{p}");
        }
    }

    #[test]
    fn touching_loops_whose_insides_overlap_are_refused() {
        let nested = vec![square(2.0, DVec2::ZERO), square(1.0, DVec2::new(0.0, 0.5))];
        let error = Curve::new(nested, FINE).unwrap_err();
        assert!(error.contains("outlines 1 and 2 overlap"), "{error}");
        let twice = vec![square(1.0, DVec2::ZERO), square(1.0, DVec2::ZERO)];
        assert!(Curve::new(twice, FINE).unwrap_err().contains("overlap"));
        // A hole touching nothing and two touching squares beside it: depth 1 for the hole.
        let curve = Curve::new(
            vec![
                square(4.0, DVec2::ZERO),
                square(1.0, DVec2::ONE),
                square(1.0, DVec2::new(4.0, 0.0)),
            ],
            FINE,
        )
        .unwrap();
        assert_eq!(curve.touching().unwrap().depth, [0, 1, 0]);
        assert_eq!(curve.label(DVec2::splat(1.5)), 2, "the innermost loop");
    }

    #[test]
    fn spacing_sees_other_parts_of_the_curve() {
        // A thin rectangle: the corners are 0.1 apart across the gap.
        let thin = vec![
            DVec2::ZERO,
            DVec2::new(10.0, 0.0),
            DVec2::new(10.0, 0.1),
            DVec2::new(0.0, 0.1),
        ];
        let curve = Curve::new(vec![thin], FINE).unwrap();
        assert!(curve.spacing.iter().all(|&s| (s - 0.1).abs() < 1e-12));
    }
}
