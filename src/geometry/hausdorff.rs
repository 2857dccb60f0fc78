//! Hausdorff distances between a mesh boundary and the input.

use std::ops::Range;

use glam::{DVec2, DVec3};
use rayon::prelude::*;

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
pub(crate) fn point_segment_distance2(p: DVec2, a: DVec2, b: DVec2) -> f64 {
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
pub(crate) fn point_triangle_distance2(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> f64 {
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
}
