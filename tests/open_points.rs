//! Tests for the points the paper leaves open (docs/method.md §2b; the rules chosen are in
//! docs/design.md). Each builds the configuration that broke the literal reading.

use dcmesh::components::{GridKey, Sign};
use dcmesh::systems::GridSample;
use dcmesh::{Contour, Options, Region, RegionSelection};
use glam::{DVec2, DVec3};

fn square(lo: DVec2, hi: DVec2) -> Contour {
    Contour::polygon(&[lo, DVec2::new(hi.x, lo.y), hi, DVec2::new(lo.x, hi.y)])
}

/// A hole whose sides lie exactly on grid lines: every grid point on them snaps (distance 0),
/// so whole cell edges have both ends on the curve. The "sign of the midpoint" rule puts such
/// triangles on the wrong side; the rule "a uniform cell's side, else the centroid's side"
/// must reproduce the hole exactly.
#[test]
fn edges_with_both_ends_snapped_follow_the_curve() {
    // Root box: centre 0, side 3 (1.5 x extent 2), so x = 0 and x = 0.375 are grid lines.
    let outer = square(DVec2::splat(-1.0), DVec2::splat(1.0));
    let hole = square(DVec2::ZERO, DVec2::splat(0.375));
    let options = Options {
        region: RegionSelection::Both,
        ..Options::tri()
    };
    let result = dcmesh::tri::mesh_contours(&[outer, hole], &options).unwrap();
    let check = result.check();
    check.assert_valid();
    let hole_area = 0.375 * 0.375;
    assert!(
        (check.measure_interior - (4.0 - hole_area)).abs() < 1e-9,
        "{}",
        check.measure_interior
    );
    assert!((check.measure_exterior - (9.0 - 4.0 + hole_area)).abs() < 1e-9);
    // And the boundary is the polygon itself: Hausdorff error zero up to rounding.
    assert!(result.hausdorff_rel() < 1e-9, "{}", result.hausdorff_rel());
}

fn sample(key: u64, x: f64, y: f64, sign: Sign) -> GridSample {
    GridSample {
        key: GridKey(key),
        position: DVec3::new(x, y, 0.0),
        sign,
        vertex: key as u32,
    }
}

/// The extra minimizer read literally (at the centre, every inner edge picks it) inverts
/// triangles in a cell with corners (-, 0, +, -) whose centre lies outside the curve. The
/// scored choice must keep every triangle of the cell positive, or add nothing.
#[test]
fn extra_minimizer_never_inverts() {
    use dcmesh::geometry::angles::orient2;
    use dcmesh::systems::extra_minimizer::quadtree::choose_extra;
    // Unit cell, counter-clockwise: (0,0) outside, (1,0) on the curve, (1,1) inside, (0,1) outside.
    let cell = [
        sample(0, 0.0, 0.0, Sign::Outside),
        sample(1, 1.0, 0.0, Sign::OnBoundary),
        sample(2, 1.0, 1.0, Sign::Inside),
        sample(3, 0.0, 1.0, Sign::Outside),
    ];
    // The curve passes through (1,0) and crosses the top edge near (0.8, 1): the minimizer lies
    // on it, far from the centre.
    let m = DVec3::new(0.92, 0.45, 0.0);
    let center = DVec3::new(0.5, 0.5, 0.0);
    // Literal rule: centre for every inner edge (here all but the sign-change edge 2-3).
    let literal_inverted = [(0usize, 1usize), (1, 2), (3, 0)]
        .iter()
        .any(|&(a, b)| orient2(cell[a].position, cell[b].position, center) <= 0.0)
        || orient2(cell[1].position, center, m) <= 0.0
        || orient2(cell[2].position, m, center) <= 0.0;
    assert!(
        literal_inverted,
        "the literal rule should invert a gap triangle here"
    );
    if let Some((extra, mask)) = choose_extra(&cell, m, center, 1.0) {
        let n = cell.len();
        for k in 0..n {
            let (a, b) = (&cell[k], &cell[(k + 1) % n]);
            let sign_change = !a.sign.is_zero() && !b.sign.is_zero() && a.sign != b.sign;
            let apex = if mask >> k & 1 == 1 { extra } else { m };
            if !sign_change {
                assert!(
                    orient2(a.position, b.position, apex) > 0.0,
                    "fan triangle {k}"
                );
            }
            let prev = mask >> ((k + n - 1) % n) & 1 == 1;
            let this = mask >> k & 1 == 1;
            if prev != this {
                let (p, q) = if this { (extra, m) } else { (m, extra) };
                assert!(orient2(a.position, p, q) > 0.0, "filler at vertex {k}");
            }
        }
    }
}

/// Meshes of both regions share their boundary exactly: the interior of the Both mesh is the
/// Interior mesh, vertex for vertex.
#[test]
fn regions_meet_exactly_on_the_curve() {
    let contours = dcmesh::shapes::annulus(1.0, 0.45);
    let both = dcmesh::tri::mesh_contours(
        &contours,
        &Options {
            region: RegionSelection::Both,
            ..Options::tri()
        },
    )
    .unwrap();
    let inner = dcmesh::tri::mesh_contours(&contours, &Options::tri()).unwrap();
    both.check().assert_valid();
    inner.check().assert_valid();
    assert_eq!(
        both.mesh.region(Region::Interior).elements.len(),
        inner.mesh.elements.len()
    );
    let check = both.check();
    assert!(check.interface_faces > 0);
    assert_eq!(check.unmatched_boundary, 0);
}
