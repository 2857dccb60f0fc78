//! Failure classes found by an outside check on real maps (Natural Earth countries), each
//! reproduced on a made-up polygon: a spike far narrower than any cell, an island smaller than
//! a cell, and acute corners whose first mesh needed the shifted-box retry. Every mesh is
//! checked for validity; polygon corners are outside the smooth assumption, so no angle bound
//! is asserted.

use dcmesh::{Contour, Options, RegionSelection, mesher, tri};
use glam::DVec2;

fn options(max_level: u8, quality: bool) -> Options {
    Options {
        region: RegionSelection::Both,
        max_level,
        quality,
        ..Options::tri()
    }
}

fn polygon(points: &[(f64, f64)]) -> Contour {
    let points: Vec<DVec2> = points.iter().map(|&(x, y)| DVec2::new(x, y)).collect();
    Contour::polygon(&points)
}

/// The unit square, with a spike of about 0.01° and length 0.58 on its right side when
/// `spiked` (Sudan's outline has two such spikes).
fn square(spiked: bool) -> Contour {
    if spiked {
        polygon(&[
            (0.0, 0.0),
            (1.0, 0.0),
            (1.0, 0.45),
            (1.5, 0.75),
            (1.0, 0.4501),
            (1.0, 1.0),
            (0.0, 1.0),
        ])
    } else {
        polygon(&[(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)])
    }
}

/// Along a tip of angle θ the cells that see both its sides span about 1/θ cells at every
/// level. Before, a spike of 0.01° was refined along its whole length to the topology limit
/// (`max_level` + 6) without ever being resolved (it is narrower than the finest cell): at
/// level 7, 67,059 triangles for the square's 256 (Sudan: 3.5k -> 119k). Sides of a tip that
/// the finest cell cannot separate now count as one piece; what is left is the size rule at
/// the spike's base (its two corners 1e-4 apart) and the cut corners (1,110 triangles).
#[test]
fn a_spike_narrower_than_the_finest_cell_is_not_refined_along_its_length() {
    for quality in [false, true] {
        let options = options(7, quality);
        let plain = tri::mesh_contours(&[square(false)], &options).unwrap();
        let spiked = tri::mesh_contours(&[square(true)], &options).unwrap();
        spiked.check().assert_valid();
        println!(
            "quality {quality}: square {} triangles, with the spike {}",
            plain.mesh.len(),
            spiked.mesh.len()
        );
        assert!(
            spiked.mesh.len() < 8 * plain.mesh.len(),
            "{} triangles with the spike, {} without",
            spiked.mesh.len(),
            plain.mesh.len()
        );
    }
}

/// An island of side 0.02 beside a square of side 10: at level 7 the cells there are 0.14
/// wide, no grid point fell inside the island and it vanished (Hausdorff 17% of the diagonal;
/// Fiji's island at -180° alike, 99%). The cells around a loop without a grid point inside it
/// are now split until one is.
#[test]
fn an_island_smaller_than_a_cell_is_kept() {
    let big = polygon(&[(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)]);
    let island = polygon(&[(12.0, 12.0), (12.02, 12.0), (12.02, 12.02), (12.0, 12.02)]);
    for quality in [false, true] {
        let result = tri::mesh_contours(&[big.clone(), island.clone()], &options(7, quality))
            .unwrap_or_else(|e| panic!("quality {quality}: {e}"));
        result.check().assert_valid();
        let hausdorff = result.hausdorff_rel();
        println!(
            "quality {quality}: {} triangles, Hausdorff {hausdorff:.2e}",
            result.mesh.len()
        );
        assert!(
            hausdorff < 1e-3,
            "Hausdorff {hausdorff:.2e}: the island was lost"
        );
    }
}

/// A star with `n` points on the unit circle, turned by `turn` radians and moved by `shift`
/// along x; its inner corners lie on the circle of radius `inner`.
fn star(n: usize, inner: f64, turn: f64, shift: f64) -> Contour {
    let points: Vec<(f64, f64)> = (0..2 * n)
        .map(|i| {
            let r = if i % 2 == 0 { 1.0 } else { inner };
            let t = turn + std::f64::consts::PI * i as f64 / n as f64;
            (shift + r * t.cos(), r * t.sin())
        })
        .collect();
    polygon(&points)
}

/// Stars whose first mesh was invalid (found among 800 random stars and notched squares at
/// level 10; Bolivia and Uzbekistan alike), run here without the shifted-box retry. Two causes:
/// a minimizer taken on a corner snapped onto the far side of a tip whose apex lies half a
/// cell beyond the cell joined both sides' triangles (now only snapped points on the cell's
/// own piece of curve are candidates), and a tip whose apex lies just beyond the cell snapped
/// the corners of that side onto its two sides, whose triangle the centroid rule gave to the
/// tip, pinching the minimizer (now the triangle takes its neighbours' region there).
#[test]
fn acute_tips_mesh_on_the_first_run() {
    let shapes = [
        (star(7, 0.2485, 0.3438, 0.1734), 1e-3, false),
        (star(7, 0.1570, 0.4576, 0.1728), 1e-4, false),
        (star(5, 0.4188, 0.9547, 0.1837), 1e-4, false),
        (star(7, 0.4316, 0.3742, 0.0139), 1e-4, true),
    ];
    for (k, (shape, tolerance, quality)) in shapes.iter().enumerate() {
        let options = Options {
            tolerance: *tolerance,
            ..options(10, *quality)
        };
        let curve = tri::curve_from_contours(std::slice::from_ref(shape), &options).unwrap();
        let mut pipeline = tri::pipeline(curve, &options).unwrap();
        let result = mesher::run::<3>(&mut pipeline, &options).unwrap();
        let check = result.check();
        assert!(check.is_valid(), "shape {k}: {:?}", check.problems());
    }
}

/// A sharp corner is the minimizer of its cell wherever it falls; one close to a side of its
/// cell whose ends are on one side made the fan triangle over that side flat (Russia without
/// the quality stage: 0.48° / 179.01°). Such an inner edge may now be split on the diagonal of
/// the two cells' minimizers, as an edge with one end snapped. Construction alone at level 7:
/// these stars were 4.62° / 161.89° and 1.27° / 177.18° before, 21.94° / 121.99° and
/// 14.21° / 123.25° after (150 random stars: worst 1.32° / 177.07° -> 2.88° / 154.92°, angles
/// outside the target 636 -> 429).
#[test]
fn a_corner_near_a_cell_side_makes_no_flat_fan_triangle() {
    let shapes = [
        (star(4, 0.1624, 0.5908, 0.1163), 1e-3),
        (star(6, 0.4481, 0.8150, 0.1292), 1e-3),
    ];
    for (k, (shape, tolerance)) in shapes.iter().enumerate() {
        let options = Options {
            tolerance: *tolerance,
            ..options(7, false)
        };
        let result = tri::mesh_contours(std::slice::from_ref(shape), &options).unwrap();
        result.check().assert_valid();
        let report = result.report();
        let (min, max) = (report.angle_min_deg.unwrap(), report.angle_max_deg.unwrap());
        println!("star {k}: {min:.2}° / {max:.2}°");
        assert!(min > 10.0 && max < 150.0, "star {k}: {min:.2}° / {max:.2}°");
    }
}

/// A grid point snapped beside a sharp corner (the corner is its cell's minimizer) made an
/// edge of a fraction of a cell and slivers around it; within a quarter of its grid size of
/// the corner it now snaps onto the corner. Construction alone at level 7: these stars were
/// 11.49° and 3.46° at their worst before, 25.31° and 15.53° after (150 random stars: angles
/// outside the target 429 -> 376).
#[test]
fn a_point_snapped_beside_a_corner_goes_onto_it() {
    let shapes = [
        star(4, 0.2679, 0.1811, 0.2331),
        star(5, 0.5902, 0.9363, 0.0044),
    ];
    for (k, shape) in shapes.iter().enumerate() {
        let options = Options {
            tolerance: 1e-4,
            ..options(7, false)
        };
        let result = tri::mesh_contours(std::slice::from_ref(shape), &options).unwrap();
        result.check().assert_valid();
        let min = result.report().angle_min_deg.unwrap();
        println!("star {k}: {min:.2}°");
        assert!(min > 14.0, "star {k}: {min:.2}°");
    }
}
