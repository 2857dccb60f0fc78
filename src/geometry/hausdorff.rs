//! Hausdorff distances between a mesh boundary and the input: faces (segments in 2D,
//! triangles in 3D, as point lists) are sampled and measured against the other side: the input
//! through its own index ([`Boundary::distance`]), mesh faces through the triangle hierarchy
//! of [`SurfaceIndex`] (segments are flat triangles there).

use glam::DVec3;
use rayon::prelude::*;

use super::Boundary;
use super::surface::{Surface, SurfaceIndex};

/// Most samples taken on one side from segments.
const MAX_SEGMENT_SAMPLES: f64 = (1 << 22) as f64;
/// Most samples on one segment.
const MAX_SAMPLES_PER_SEGMENT: f64 = 1024.0;

/// Symmetric Hausdorff distance between mesh faces and the input boundary's primitives,
/// absolute, sampled as in [`hausdorff`]. The input side is measured with the boundary's own
/// index.
pub fn to_boundary(boundary: &dyn Boundary, faces: &[Vec<DVec3>]) -> f64 {
    let input: Vec<Vec<DVec3>> = (0..boundary.primitive_count() as u32)
        .map(|i| boundary.primitive(i).to_vec())
        .collect();
    if faces.is_empty() || input.is_empty() {
        return hausdorff(faces, &input);
    }
    let spacing = segment_spacing(faces, &input);
    let mesh = index(faces);
    directed(faces, &|p| boundary.distance(p), spacing).max(directed(
        &input,
        &|p| mesh.closest_point(p).distance,
        spacing,
    ))
}

/// Symmetric Hausdorff distance between two sets of faces, each a segment (two points) or a
/// triangle (three), absolute. Segments are sampled at their ends and about every 1/8 of the
/// mean segment length (at most 1024 per segment and about 4 million per side), triangles at
/// their corners, edge midpoints and centroid; every sample is measured against the exact
/// faces of the other side. 0 when both sides are empty, infinite when one is.
pub fn hausdorff(a: &[Vec<DVec3>], b: &[Vec<DVec3>]) -> f64 {
    match (a.is_empty(), b.is_empty()) {
        (true, true) => return 0.0,
        (true, false) | (false, true) => return f64::INFINITY,
        _ => {}
    }
    let spacing = segment_spacing(a, b);
    let (to_b, to_a) = (index(b), index(a));
    directed(a, &|p| to_b.closest_point(p).distance, spacing).max(directed(
        b,
        &|p| to_a.closest_point(p).distance,
        spacing,
    ))
}

/// Sample spacing on segments: 1/8 of the mean segment length of both sides.
fn segment_spacing(a: &[Vec<DVec3>], b: &[Vec<DVec3>]) -> f64 {
    let (count, total) = a
        .par_iter()
        .chain(b)
        .filter(|f| f.len() == 2)
        .map(|f| (1usize, f[0].distance(f[1])))
        .reduce(|| (0, 0.0), |x, y| (x.0 + y.0, x.1 + y.1));
    total / count.max(1) as f64 / 8.0
}

/// The faces as a surface index (a segment is the flat triangle a, b, b).
fn index(faces: &[Vec<DVec3>]) -> SurfaceIndex {
    let vertices: Vec<DVec3> = faces.iter().flatten().copied().collect();
    let mut triangles = Vec::with_capacity(faces.len());
    let mut first = 0u32;
    for f in faces {
        let last = first + f.len() as u32 - 1;
        triangles.push([first, first + 1, last]);
        first = last + 1;
    }
    SurfaceIndex::new(&Surface::new(vertices, triangles))
}

/// Largest distance from the samples of `from` to the other side.
fn directed(from: &[Vec<DVec3>], distance: &(dyn Fn(DVec3) -> f64 + Sync), spacing: f64) -> f64 {
    let pieces = |f: &Vec<DVec3>, spacing: f64| -> usize {
        let n = f[0].distance(f[1]) / spacing;
        if n.is_finite() {
            n.ceil().clamp(1.0, MAX_SAMPLES_PER_SEGMENT) as usize
        } else {
            1
        }
    };
    let mut spacing = spacing;
    let samples: usize = from
        .par_iter()
        .filter(|f| f.len() == 2)
        .map(|f| pieces(f, spacing) + 1)
        .sum();
    if samples as f64 > MAX_SEGMENT_SAMPLES {
        spacing *= samples as f64 / MAX_SEGMENT_SAMPLES;
    }
    let farthest =
        |points: &mut dyn Iterator<Item = DVec3>| points.map(distance).fold(0.0, f64::max);
    from.par_iter()
        .map(|f| match f[..] {
            [a, b] => {
                let n = pieces(f, spacing);
                farthest(&mut (0..=n).map(|k| a.lerp(b, k as f64 / n as f64)))
            }
            [a, b, c] => farthest(
                &mut [
                    a,
                    b,
                    c,
                    (a + b) * 0.5,
                    (b + c) * 0.5,
                    (c + a) * 0.5,
                    (a + b + c) / 3.0,
                ]
                .into_iter(),
            ),
            _ => farthest(&mut f.iter().copied()),
        })
        .reduce(|| 0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use glam::DVec2;

    use super::*;

    fn circle(radius: f64, n: usize) -> Vec<DVec2> {
        (0..n)
            .map(|i| {
                let t = i as f64 / n as f64 * std::f64::consts::TAU;
                radius * DVec2::new(t.cos(), t.sin())
            })
            .collect()
    }

    /// The closed polyline through `points`, as segment faces.
    fn segments(points: &[DVec2]) -> Vec<Vec<DVec3>> {
        (0..points.len())
            .map(|i| {
                vec![
                    points[i].extend(0.0),
                    points[(i + 1) % points.len()].extend(0.0),
                ]
            })
            .collect()
    }

    #[test]
    fn hausdorff_of_circles() {
        let input = segments(&circle(1.0, 1000));
        assert!(hausdorff(&input, &input) < 1e-12);
        let d = hausdorff(&segments(&circle(1.1, 1000)), &input);
        assert!((d - 0.1).abs() < 1e-4, "{d}");
        // A coarse polygon inscribed in a fine circle: the sagitta of its edges.
        let d = hausdorff(&segments(&circle(1.0, 16)), &segments(&circle(1.0, 4096)));
        let sagitta = 1.0 - (std::f64::consts::PI / 16.0).cos();
        assert!((d - sagitta).abs() < 1e-3 * sagitta, "{d} {sagitta}");
        // Missing part of the loop is seen from the input's side.
        let partial = segments(&circle(1.0, 1000))[..500].to_vec();
        let d = hausdorff(&partial, &input);
        assert!((d - 2f64.sqrt()).abs() < 1e-3, "{d}");
        // Far apart sets.
        let far: Vec<DVec2> = circle(1.0, 1000)
            .iter()
            .map(|p| *p + DVec2::new(1000.0, 0.0))
            .collect();
        let d = hausdorff(&segments(&far), &input);
        assert!((d - 1000.0).abs() < 1e-6, "{d}");
        assert_eq!(hausdorff(&[], &[]), 0.0);
        assert_eq!(hausdorff(&[], &input), f64::INFINITY);
    }

    fn sphere(radius: f64, n: usize) -> Vec<Vec<DVec3>> {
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
                out.push(vec![a, b, c]);
                out.push(vec![a, c, d]);
            }
        }
        out
    }

    #[test]
    fn hausdorff_of_spheres() {
        let s = sphere(1.0, 40);
        assert!(hausdorff(&s, &s) < 1e-12);
        let d = hausdorff(&sphere(1.1, 40), &s);
        assert!((d - 0.1).abs() < 0.01, "{d}");
        let d = hausdorff(&sphere(1.1, 40), &sphere(1.0, 80));
        assert!((d - 0.1).abs() < 0.005, "{d}");
        assert_eq!(hausdorff(&[], &s), f64::INFINITY);
    }
}
