//! Corners of polygonal 2D input (issue 8, found by an outside check on DejaVu glyphs): the
//! mesh boundary keeps sharp corners to within the tolerance, and acute tips against cell
//! sides close the boundary on the first run, without the shifted-box retry of
//! `tri::mesh_curve_unchecked`. Every mesh is checked for validity (DESIGN.md §3 items 1-3);
//! polygon corners are outside the smooth assumption, so no angle bound is asserted.

use dcmesh::{Contour, Options, RegionSelection, mesher, tri};
use glam::DVec2;

fn options(tolerance: f64, quality: bool) -> Options {
    Options {
        region: RegionSelection::Both,
        tolerance,
        quality,
        ..Options::tri()
    }
}

/// An `x`: two bars of half-width `w` crossing at 60°, their ends cut level.
fn cross(w: f64) -> Vec<DVec2> {
    let (dx, h) = (0.35, 0.6);
    let k = w / 60f64.to_radians().sin();
    [
        (dx + k, h),
        (k * 0.6, 0.0),
        (dx + k, -h),
        (dx - k, -h),
        (0.0, -k * 0.6),
        (-dx + k, -h),
        (-dx - k, -h),
        (-k * 0.6, 0.0),
        (-dx - k, h),
        (-dx + k, h),
        (0.0, k * 0.6),
        (dx - k, h),
    ]
    .iter()
    .map(|&(x, y)| DVec2::new(x, y))
    .collect()
}

/// A star with `n` points on the unit circle, turned by `turn` radians and moved by `shift`
/// along x; its inner corners lie on the circle of radius `inner`.
fn star(n: usize, inner: f64, turn: f64, shift: f64) -> Vec<DVec2> {
    (0..2 * n)
        .map(|i| {
            let r = if i % 2 == 0 { 1.0 } else { inner };
            let t = turn + std::f64::consts::PI * i as f64 / n as f64;
            DVec2::new(shift + r * t.cos(), r * t.sin())
        })
        .collect()
}

/// The unit square turned by `deg`.
fn turned_square(deg: f64) -> Vec<DVec2> {
    [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]
        .iter()
        .map(|&(x, y)| DVec2::from_angle(deg.to_radians()).rotate(DVec2::new(x, y)))
        .collect()
}

/// A unit square with two acute notches of half-width `a` and depth `depth`, from the bottom
/// and the top (the V of a `W`), moved by `shift` along x.
fn notched(a: f64, depth: f64, shift: f64) -> Vec<DVec2> {
    [
        (0.0, 0.0),
        (0.45 - a, 0.0),
        (0.45, depth),
        (0.45 + a, 0.0),
        (1.0, 0.0),
        (1.0, 1.0),
        (0.55 + a, 1.0),
        (0.55, 1.0 - depth),
        (0.55 - a, 1.0),
        (0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y)| DVec2::new(shift + x, y))
    .collect()
}

/// Before the corner rule the Hausdorff error of straight-edged glyphs at tolerance 1e-3 was
/// 1-11% of the diagonal (the `x` of DejaVu Sans 1.1e-1): a corner that a coarse cell could
/// not take was cut by up to the cell. Now a cut corner's cell shrinks to the tolerance.
#[test]
fn polygon_corners_are_kept_within_the_tolerance() {
    let shapes = [
        ("x", cross(0.09)),
        ("star", star(5, 0.4, 0.3, 0.0)),
        ("slim star", star(7, 0.3, 0.1, 0.05)),
        ("square turned 20°", turned_square(20.0)),
        ("square turned 37°", turned_square(37.0)),
    ];
    let tolerance = 1e-3;
    for (name, points) in &shapes {
        for quality in [false, true] {
            let result =
                tri::mesh_contours(&[Contour::polygon(points)], &options(tolerance, quality))
                    .unwrap_or_else(|e| panic!("{name} (quality {quality}): {e}"));
            result.check().assert_valid();
            let hausdorff = result.hausdorff_rel();
            println!(
                "{name} quality {quality}: {} triangles, Hausdorff {hausdorff:.2e}",
                result.mesh.len()
            );
            assert_eq!(result.box_retries, 0, "{name}: the first mesh was invalid");
            assert!(
                hausdorff <= 3.0 * tolerance,
                "{name} (quality {quality}): Hausdorff {hausdorff:.2e} of the diagonal"
            );
        }
    }
}

/// Acute tips whose sides both cross a cell while the apex lies beyond it: before, the cell's
/// corners snapped onto both sides and the mesh boundary stayed open (each of these inputs,
/// `W` of DejaVu Sans alike, failed its check without the shifted-box retry). The pipeline is
/// run here without that retry.
#[test]
fn acute_tips_close_the_boundary_without_the_box_retry() {
    let shapes = [
        notched(0.0442, 0.7805, 0.1417),
        notched(0.0431, 0.8499, 0.1530),
        notched(0.0570, 0.5987, 0.0106),
        notched(0.0757, 0.5083, 0.1266),
        notched(0.1439, 0.4866, 0.2329),
        notched(0.1152, 0.4808, 0.0279),
        notched(0.0328, 0.7762, 0.2050),
        star(7, 0.1863, 0.3327, 0.2164),
        // Its tip lay a quarter cell beyond a cell's side (failed while an apex within half a
        // cell counted as joining the tip's sides).
        star(5, 0.4190, 0.9601, 0.1714),
    ];
    for (k, points) in shapes.iter().enumerate() {
        for tolerance in [1e-3, 1e-4] {
            let options = options(tolerance, false);
            let curve = tri::curve_from_contours(&[Contour::polygon(points)], &options).unwrap();
            let mut pipeline = tri::pipeline(curve, &options).unwrap();
            let result = mesher::run::<3>(&mut pipeline, &options).unwrap();
            let check = result.check();
            assert!(
                check.is_valid(),
                "shape {k} at tolerance {tolerance}: {:?}",
                check.problems()
            );
        }
    }
}
