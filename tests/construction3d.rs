//! The 3D construction alone (issue 8): `--no-quality --region both`, one pipeline run (no
//! repair round) on smooth closed shapes. Every mesh is checked against DESIGN.md §3 items 1-3
//! and its dihedral range against the bound the enumeration states (docs/guarantee-3d.md).

mod shapes3d;

use dcmesh::check::MeshCheck;
use dcmesh::resources::MeshOutput;
use dcmesh::{Options, RegionSelection};
use shapes3d::Shape;

/// One run of every stage, quality off, and the check of its mesh (both regions).
fn construction(shape: Shape, level: u8) -> MeshCheck {
    construction_of(&shape.surface_for_level(level), level)
}

/// [`construction`] of any closed surface.
fn construction_of(surface: &dcmesh::geometry::surface::Surface, level: u8) -> MeshCheck {
    let options = Options {
        region: RegionSelection::Both,
        max_level: level,
        min_level: Options::tet().min_level.min(level),
        quality: false,
        ..Options::tet()
    };
    let solid = dcmesh::tet::solid_from_surface(surface).unwrap();
    let mut pipeline = dcmesh::tet::pipeline(solid, &options).unwrap();
    pipeline.run().expect("the stages run");
    let root = pipeline
        .world()
        .resource::<dcmesh::resources::Domain>()
        .bounds();
    let boundary = pipeline
        .world()
        .resource::<dcmesh::resources::InputBoundary>()
        .0
        .clone();
    let mesh = std::mem::take(&mut pipeline.world_mut().resource_mut::<MeshOutput<4>>().0);
    let diagonal = (root.1 - root.0).length();
    let distance = move |p: glam::DVec3| boundary.distance(p);
    dcmesh::check::check(
        &mesh,
        &dcmesh::check::CheckOptions::with_domain(root.0, root.1).tolerance(1e-9 * diagonal),
        Some(&distance),
    )
}

fn report(shape: Shape, level: u8, c: &MeshCheck) -> String {
    format!(
        "{} level {level}: {} tets, valid {}, dihedral [{:.2}, {:.2}], outside target {}; problems {:?}",
        shape.name(),
        c.elements,
        c.is_valid(),
        c.angles.min_deg,
        c.angles.max_deg,
        c.angles.below_target + c.angles.above_target,
        c.problems()
    )
}

/// Prints the construction's figures at levels 4 to 7 (`DCMESH_TOP_LEVEL` lowers the top):
/// `cargo test --release --test construction3d -- --ignored measure --nocapture`.
#[test]
#[ignore = "prints the measurements"]
fn measure() {
    let top: u8 = std::env::var("DCMESH_TOP_LEVEL")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(7);
    for level in 4..=top {
        for shape in [Shape::Sphere, Shape::Ellipsoid, Shape::Torus] {
            let c = construction(shape, level);
            eprintln!("{}", report(shape, level, &c));
        }
    }
}

/// The bound the construction alone keeps on these shapes at levels 4-7: the paper's minimum
/// widened by 2.5°, and 137° (measured up to 135.85°, torus level 7; the 131.75° holds
/// at level 4 and for the sphere up to level 6, docs/design.md). Before the fan and the
/// mixed-face split: 154.3°.
const CONSTRUCTION_BOUND: (f64, f64) = (9.54, 137.0);

fn assert_construction(shape: Shape, level: u8) {
    let c = construction(shape, level);
    eprintln!("{}", report(shape, level, &c));
    c.assert_valid();
    assert!(c.tiling_error.is_some(), "tiling not measured");
    assert!(
        c.angles.min_deg > CONSTRUCTION_BOUND.0 && c.angles.max_deg < CONSTRUCTION_BOUND.1,
        "{}",
        report(shape, level, &c)
    );
}

/// Valid without a repair round, within the bound (levels 4 and 5; 6 and 7 below).
#[test]
fn smooth_shapes_are_valid_without_repair_at_levels_4_and_5() {
    for shape in [Shape::Sphere, Shape::Ellipsoid, Shape::Torus] {
        for level in [4, 5] {
            assert_construction(shape, level);
        }
    }
}

/// Level 6 (about 6 s of CPU): the shapes one subdivision finer than at levels 4-5.
#[test]
fn smooth_shapes_are_valid_without_repair_at_level_6() {
    for shape in [Shape::Sphere, Shape::Ellipsoid, Shape::Torus] {
        assert_construction(shape, 6);
    }
}

#[test]
#[ignore = "level 7: 3.4M tets, 13 s of CPU; valid, (22.69°, 135.85°)"]
fn smooth_shapes_are_valid_without_repair_at_level_7() {
    for shape in [Shape::Sphere, Shape::Ellipsoid, Shape::Torus] {
        assert_construction(shape, 7);
    }
}

/// The quality stage is polish: on smooth shapes it never leaves a worse extreme than the
/// construction had, and the mesh needs no repair round (one run of each stage).
#[test]
fn quality_never_worsens_the_construction() {
    for shape in [Shape::Sphere, Shape::Ellipsoid, Shape::Torus] {
        let options = Options {
            region: RegionSelection::Both,
            max_level: 4,
            ..Options::tet()
        };
        let solid = dcmesh::tet::solid_from_surface(&shape.surface()).unwrap();
        let mut pipeline = dcmesh::tet::pipeline(solid, &options).unwrap();
        let result = dcmesh::mesher::run::<4>(&mut pipeline, &options).expect("meshed");
        let connects = pipeline
            .timings()
            .iter()
            .filter(|t| t.stage == dcmesh::Stage::Connect)
            .count();
        assert_eq!(connects, 1, "{}: a repair round ran", shape.name());
        result.check().assert_valid();
        let q = result.quality.expect("quality stage ran");
        eprintln!(
            "{}: before ({:.2}, {:.2}) after ({:.2}, {:.2})",
            shape.name(),
            q.min_before,
            q.max_before,
            q.min_after,
            q.max_after
        );
        assert!(
            q.min_after >= q.min_before && q.max_after <= q.max_before,
            "{}: before ({}, {}) after ({}, {})",
            shape.name(),
            q.min_before,
            q.max_before,
            q.min_after,
            q.max_after
        );
    }
}

/// Faceted input whose facets are larger than the cells (scanned and CAD models: planar
/// patches at an angle to the grid): tets around a surface edge with four points on one facet
/// are flat or inverted unless connect removes that edge (`systems/connect/edge_removal.rs`).
/// Before the edge removal the icosphere at level 6 had 376 inverted tets, the rotated box 8 at
/// level 4 and 9 at level 5; the icosphere at level 5 reached (8.02°, 161.84°), now
/// (16.51°, 139.54°).
#[test]
fn faceted_shapes_are_valid_without_repair() {
    use dcmesh::geometry::surface::shapes;
    let sphere = |subdivisions| shapes::icosphere(subdivisions, glam::DVec3::ZERO, 1.0);
    let cases = [
        ("icosphere 1", sphere(1), 5),
        ("icosphere 1", sphere(1), 6),
        ("rotated box", Shape::RotatedBox.surface(), 4),
        ("rotated box", Shape::RotatedBox.surface(), 5),
    ];
    let mut failed = Vec::new();
    for (name, surface, level) in cases {
        let c = construction_of(&surface, level);
        eprintln!(
            "{name} level {level}: {} tets, valid {}, dihedral [{:.2}, {:.2}]; problems {:?}",
            c.elements,
            c.is_valid(),
            c.angles.min_deg,
            c.angles.max_deg,
            c.problems()
        );
        if !c.is_valid() {
            failed.push(format!("{name} level {level}"));
        }
    }
    assert!(failed.is_empty(), "not valid: {failed:?}");
}
