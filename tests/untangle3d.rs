//! Issue 8 item 4: construction only (`--no-quality`), hostile 3D input (sharp edges across
//! the grid, sheets closer than a cell, a duplicated-face surface read with the winding rule)
//! gives valid meshes of both regions. Where the construction and its repair rounds leave
//! inverted tets, the local untangling repairs them and the result says how much it did.

mod shapes3d;

use dcmesh::geometry::surface::{Surface, shapes};
use dcmesh::{InsideTest, Options, RegionSelection};
use glam::DVec3;
use shapes3d::Shape;

fn options(level: u8, inside: InsideTest) -> Options {
    Options {
        region: RegionSelection::Both,
        max_level: level,
        quality: false,
        inside,
        ..Options::tet()
    }
}

/// Meshes construction only and asserts every invariant on both regions; returns the
/// untangling's vertex moves and flips.
fn valid_without_quality(name: &str, surface: Surface, level: u8, inside: InsideTest) -> usize {
    let result = dcmesh::tet::mesh_surface_unchecked(surface, &options(level, inside))
        .unwrap_or_else(|e| panic!("{name} level {level}: {e}"));
    let check = result.check();
    let untangled = result
        .construction_untangled
        .expect("the fallback reports whenever quality is off");
    eprintln!(
        "MEASURED {name} level {level}: {} tets, dihedral [{:.2}, {:.2}], untangled {untangled:?}",
        check.elements, check.angles.min_deg, check.angles.max_deg
    );
    assert!(
        check.is_valid(),
        "{name} level {level}: {:?}",
        check.problems()
    );
    assert!(check.interior_elements > 0 && check.exterior_elements > 0);
    untangled.vertices_moved + untangled.flips
}

#[test]
fn sharp_and_thin_shapes_are_valid_without_quality() {
    for shape in [
        Shape::ThinPlate,
        Shape::RotatedBox,
        Shape::LBlock,
        Shape::TwoSpheres,
    ] {
        valid_without_quality(shape.name(), shape.surface(), 5, InsideTest::Strict);
    }
}

/// A box with a duplicated face and a thin fin through it, overlapping: non-manifold input
/// that only the winding rule reads.
fn finned_box() -> Surface {
    let mut s = shapes3d::union([
        shapes::cuboid(DVec3::new(-1.0, -0.5, -0.3), DVec3::new(1.0, 0.5, 0.3)),
        shapes3d::turned(
            shapes::cuboid(DVec3::new(-0.4, -0.9, -0.02), DVec3::new(0.4, 0.9, 0.02)),
            glam::DMat3::from_euler(glam::EulerRot::XYZ, 0.2, 0.3, 0.1),
        ),
    ]);
    let first = s.triangles[0];
    s.triangles.push(first);
    s
}

#[test]
fn duplicated_face_surface_with_a_fin_is_valid_with_the_winding_rule() {
    valid_without_quality("finned box", finned_box(), 5, InsideTest::Winding);
}

/// The untangling leaves a valid construction alone: the smooth sphere needs none.
#[test]
fn a_valid_construction_is_not_untangled() {
    let changed = valid_without_quality("sphere", Shape::Sphere.surface(), 4, InsideTest::Strict);
    assert_eq!(changed, 0);
}
