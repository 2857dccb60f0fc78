//! Analytic test shapes: smooth closed curves as contours, for tests, benchmarks and demos.

use std::f64::consts::TAU;

use glam::DVec2;

use crate::geometry::contour::Contour;

/// A closed curve through `samples` points of a parametric function on [0, 2π), counter-clockwise.
pub fn parametric(samples: usize, f: impl Fn(f64) -> DVec2) -> Contour {
    let points: Vec<DVec2> = (0..samples)
        .map(|i| f(i as f64 / samples as f64 * TAU))
        .collect();
    Contour::polygon(&points)
}

/// How many polygon vertices the analytic shapes use: fine enough that the polygon is smooth
/// at every cell size the tests reach.
pub const SMOOTH_SAMPLES: usize = 2048;

/// Circle of radius `r` around `c`.
pub fn circle(c: DVec2, r: f64) -> Contour {
    parametric(SMOOTH_SAMPLES, |t| c + DVec2::new(t.cos(), t.sin()) * r)
}

/// Ellipse with half-axes `a` and `b`.
pub fn ellipse(a: f64, b: f64) -> Contour {
    parametric(SMOOTH_SAMPLES, |t| DVec2::new(a * t.cos(), b * t.sin()))
}

/// Flower r = 1 + amplitude cos(petals t).
pub fn flower(amplitude: f64, petals: f64) -> Contour {
    parametric(SMOOTH_SAMPLES, |t| {
        DVec2::new(t.cos(), t.sin()) * (1.0 + amplitude * (petals * t).cos())
    })
}

/// Annulus: outer and inner circle.
pub fn annulus(outer: f64, inner: f64) -> Vec<Contour> {
    vec![circle(DVec2::ZERO, outer), circle(DVec2::ZERO, inner)]
}

/// A smooth S-shaped band of half-width `w` around the curve y = sin(x) on [-π, π], with round caps.
pub fn s_band(w: f64) -> Contour {
    let n = SMOOTH_SAMPLES / 2;
    let center = |x: f64| DVec2::new(x, x.sin());
    let normal = |x: f64| DVec2::new(-x.cos(), 1.0).normalize();
    let mut points = Vec::new();
    let x0 = -std::f64::consts::PI;
    for i in 0..=n {
        let x = x0 + TAU * i as f64 / n as f64;
        points.push(center(x) - normal(x) * w);
    }
    // Cap at the right end: half circle from -normal to +normal.
    let caps = 64;
    let end = -x0;
    let (c, nr) = (center(end), normal(end));
    let tangent = DVec2::new(nr.y, -nr.x);
    for i in 1..caps {
        let a = std::f64::consts::PI * i as f64 / caps as f64;
        points.push(c + (-nr * a.cos() + tangent * a.sin()) * w);
    }
    for i in (0..=n).rev() {
        let x = x0 + TAU * i as f64 / n as f64;
        points.push(center(x) + normal(x) * w);
    }
    let (c, nr) = (center(x0), normal(x0));
    let tangent = DVec2::new(-nr.y, nr.x);
    for i in 1..caps {
        let a = std::f64::consts::PI * i as f64 / caps as f64;
        points.push(c + (nr * a.cos() + tangent * a.sin()) * w);
    }
    Contour::polygon(&points)
}

/// Two unit circles whose gap is `gap` (relative to the radius).
pub fn two_circles(gap: f64) -> Vec<Contour> {
    let d = 1.0 + gap * 0.5;
    vec![
        circle(DVec2::new(-d, 0.0), 1.0),
        circle(DVec2::new(d, 0.0), 1.0),
    ]
}

/// A disc with a hole that holds an island with its own hole: four nested circles.
pub fn hole_in_hole() -> Vec<Contour> {
    [1.0, 0.7, 0.45, 0.2]
        .iter()
        .map(|&r| circle(DVec2::ZERO, r))
        .collect()
}

/// A random smooth star-shaped curve r(t) = 1 + Σ a_k cos(k t + φ_k) from Fourier coefficients.
pub fn fourier(coefficients: &[(f64, f64)]) -> Contour {
    parametric(SMOOTH_SAMPLES, |t| {
        let r = 1.0
            + coefficients
                .iter()
                .enumerate()
                .map(|(k, &(a, phase))| a * ((k as f64 + 2.0) * t + phase).cos())
                .sum::<f64>();
        DVec2::new(t.cos(), t.sin()) * r
    })
}
