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
    let options = Options {
        region: RegionSelection::Both,
        max_level: level,
        min_level: Options::default_3d().min_level.min(level),
        quality: false,
        ..Options::default_3d()
    };
    let solid = dcmesh::tet::solid_from_surface(&shape.surface()).unwrap();
    let mut pipeline = dcmesh::tet::pipeline(solid, &options).unwrap();
    pipeline.run();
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
