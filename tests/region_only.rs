//! `--region interior` / `exterior` build and improve only that region, and give exactly that
//! region of the `--region both` mesh: the same boundary vertices and boundary facets (and, by
//! the quality stage's design, the same elements). Every mesh is checked for validity.

mod shapes3d;

use dcmesh::report::MeshResult;
use dcmesh::{Options, Region, RegionSelection};
use glam::DVec2;
use shapes3d::Shape;

/// The boundary of `region` as facets of vertex positions, each sorted, all sorted: what must
/// not depend on which regions were meshed.
fn boundary_positions<const N: usize>(
    mesh: &dcmesh::Mesh<N>,
    region: Region,
    facets: impl Fn(&dcmesh::Mesh<N>, Region) -> Vec<Vec<u32>>,
) -> Vec<Vec<[u64; 3]>> {
    let mut out: Vec<Vec<[u64; 3]>> = facets(mesh, region)
        .into_iter()
        .map(|f| {
            let mut f: Vec<[u64; 3]> = f
                .iter()
                .map(|&v| mesh.vertices[v as usize].to_array().map(f64::to_bits))
                .collect();
            f.sort_unstable();
            f
        })
        .collect();
    out.sort_unstable();
    out
}

/// Every element as its vertex positions (bits), in order of the first vertex, all sorted.
fn element_positions<const N: usize>(mesh: &dcmesh::Mesh<N>) -> Vec<Vec<[u64; 3]>> {
    let mut out: Vec<Vec<[u64; 3]>> = mesh
        .elements
        .iter()
        .map(|e| {
            e.iter()
                .map(|&v| mesh.vertices[v as usize].to_array().map(f64::to_bits))
                .collect()
        })
        .collect();
    out.sort_unstable();
    out
}

/// Checks both single-region runs against the `Both` run of the same input.
fn compare<const N: usize>(
    what: &str,
    run: impl Fn(RegionSelection) -> MeshResult<N>,
    facets: impl Fn(&dcmesh::Mesh<N>, Region) -> Vec<Vec<u32>> + Copy,
) {
    let both = run(RegionSelection::Both);
    both.check().assert_valid();
    for (selection, region) in [
        (RegionSelection::Interior, Region::Interior),
        (RegionSelection::Exterior, Region::Exterior),
    ] {
        let single = run(selection);
        single.check().assert_valid();
        let half = both.mesh.filter(|r| r == region);
        assert!(
            single.mesh.regions.iter().all(|&r| r == region),
            "{what} {region:?}: elements of the other region"
        );
        let (a, b) = (
            boundary_positions(&single.mesh, region, facets),
            boundary_positions(&half, region, facets),
        );
        assert!(!a.is_empty(), "{what} {region:?}: no boundary");
        assert_eq!(
            a.len(),
            b.len(),
            "{what} {region:?}: boundary facets differ in number"
        );
        assert!(a == b, "{what} {region:?}: boundary facets differ");
        // The stronger property the quality stage is built for: the same elements (as
        // vertex positions: a smaller tree numbers its vertices differently).
        assert_eq!(
            single.mesh.elements.len(),
            half.elements.len(),
            "{what} {region:?}: element counts differ"
        );
        assert!(
            element_positions(&single.mesh) == element_positions(&half),
            "{what} {region:?}: elements differ"
        );
    }
}

fn edges(mesh: &dcmesh::Mesh<3>, region: Region) -> Vec<Vec<u32>> {
    dcmesh::check::boundary_edges(mesh, region)
        .into_iter()
        .map(|e| e.to_vec())
        .collect()
}

fn triangles(mesh: &dcmesh::Mesh<4>, region: Region) -> Vec<Vec<u32>> {
    dcmesh::check::boundary_triangles(mesh, region)
        .into_iter()
        .map(|t| t.to_vec())
        .collect()
}

fn tri_case(what: &str, contours: Vec<dcmesh::Contour>, level: u8) {
    tri_case_with(what, contours, level, Options::tri().min_level);
}

/// With `min_level` well above the default, the far cells of the other region stay coarse in
/// a single-region run: the part of the tree the region sees must still be the same.
fn tri_case_with(what: &str, contours: Vec<dcmesh::Contour>, level: u8, min_level: u8) {
    compare(
        what,
        |region| {
            let options = Options {
                region,
                max_level: level,
                min_level,
                ..Options::tri()
            };
            dcmesh::tri::mesh_contours(&contours, &options)
                .unwrap_or_else(|e| panic!("{what}: {e}"))
        },
        edges,
    );
}

fn tet_case(shape: Shape, level: u8) {
    tet_case_with(shape, level, Options::tet().min_level.min(level));
}

fn tet_case_with(shape: Shape, level: u8, min_level: u8) {
    compare(
        &format!("{} level {level} min level {min_level}", shape.name()),
        |region| {
            let options = Options {
                region,
                max_level: level,
                min_level,
                ..Options::tet()
            };
            dcmesh::tet::mesh_surface(shape.surface(), &options)
                .unwrap_or_else(|e| panic!("{}: {e}", shape.name()))
        },
        triangles,
    );
}

#[test]
fn flower_single_regions_are_halves_of_both() {
    tri_case("flower", vec![dcmesh::shapes::flower(0.3, 5.0)], 8);
}

#[test]
fn annulus_single_regions_are_halves_of_both() {
    tri_case("annulus", dcmesh::shapes::annulus(1.0, 0.5), 9);
}

#[test]
fn two_circles_single_regions_are_halves_of_both() {
    tri_case("two circles", dcmesh::shapes::two_circles(0.02), 8);
}

#[test]
fn circle_single_regions_are_halves_of_both() {
    tri_case(
        "circle",
        vec![dcmesh::shapes::circle(DVec2::new(0.1, -0.2), 1.0)],
        7,
    );
}

#[test]
fn sphere_single_regions_are_halves_of_both() {
    tet_case(Shape::Sphere, 5);
}

#[test]
fn torus_single_regions_are_halves_of_both() {
    tet_case(Shape::Torus, 5);
}

#[test]
fn rotated_box_single_regions_are_halves_of_both() {
    tet_case(Shape::RotatedBox, 5);
}

#[test]
fn shell_single_regions_are_halves_of_both() {
    tet_case(Shape::Shell, 4);
}

#[test]
fn s_band_single_regions_are_halves_of_both() {
    tri_case("S band", vec![dcmesh::shapes::s_band(0.3)], 9);
}

#[test]
fn ellipse_single_regions_are_halves_of_both() {
    tri_case("ellipse", vec![dcmesh::shapes::ellipse(2.0, 1.0)], 9);
}

#[test]
fn hole_in_hole_single_regions_are_halves_of_both() {
    tri_case("hole in hole", dcmesh::shapes::hole_in_hole(), 8);
}

/// A five-pointed star turned off the grid: sharp corners, where the 2D quality stage moves
/// and recolours triangles at the boundary.
fn star() -> dcmesh::Contour {
    let points: Vec<DVec2> = (0..10)
        .map(|k| {
            let t = 0.3 + k as f64 * std::f64::consts::PI / 5.0;
            let r = if k % 2 == 0 { 1.0 } else { 0.38 };
            DVec2::new(r * t.cos(), r * t.sin())
        })
        .collect();
    dcmesh::Contour::polygon(&points)
}

#[test]
fn star_single_regions_are_halves_of_both() {
    for level in [7, 9] {
        tri_case(&format!("star level {level}"), vec![star()], level);
    }
}

#[test]
fn star_at_a_high_min_level_single_regions_are_halves_of_both() {
    tri_case_with("star, min level 7", vec![star()], 9, 7);
}

#[test]
fn flower_at_a_high_min_level_single_regions_are_halves_of_both() {
    tri_case_with(
        "flower, min level 7",
        vec![dcmesh::shapes::flower(0.3, 5.0)],
        9,
        7,
    );
}

#[test]
fn torus_at_a_high_min_level_single_regions_are_halves_of_both() {
    tet_case_with(Shape::Torus, 5, 5);
}

/// The far cells of the region that is not kept are left as coarse as balance allows.
#[test]
fn single_region_runs_leave_the_far_other_side_coarse() {
    let leaves = |region| {
        let options = Options {
            region,
            max_level: 9,
            min_level: 7,
            ..Options::tri()
        };
        let curve = dcmesh::tri::curve_from_contours(&[star()], &options).unwrap();
        let mut pipeline = dcmesh::tri::pipeline(curve, &options).unwrap();
        pipeline.run().unwrap();
        pipeline
            .world()
            .resource::<dcmesh::resources::CellIndex>()
            .0
            .len()
    };
    let both = leaves(RegionSelection::Both);
    let interior = leaves(RegionSelection::Interior);
    // The star covers a small part of its root square: most of the 4^7 cells are far outside
    // (measured: 6,187 leaves against 16,384).
    assert!(
        interior * 2 < both,
        "interior run has {interior} leaves, both {both}"
    );
}
