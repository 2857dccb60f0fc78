//! `--inside winding` (issue 13 item 3): a sphere with a hole, two overlapping spheres and a
//! sphere poked through itself mesh validly with both regions tiling the box, with interior
//! volumes within 2% of the analytic ones; the default (strict) test refuses all three, in
//! the library and on the command line, and its message names the flag.

mod shapes3d;

use std::f64::consts::PI;
use std::process::Command;

use dcmesh::geometry::surface::{Surface, shapes};
use dcmesh::{InsideTest, Options, RegionSelection};
use glam::DVec3;

/// Latitude rings of the holed sphere, pole to pole.
const RINGS: u32 = 48;
/// Meridians of the holed sphere.
const MERIDIANS: u32 = 96;
/// The rings above this one are left out: the hole's rim is the planar ring `HOLE`.
const HOLE: u32 = 8;

/// Unit sphere (latitude-longitude) with a cap cut off above ring `HOLE`: an open surface
/// whose rim is planar, so the 1/2 level set over the hole is the flat disk it bounds.
fn holed_sphere() -> Surface {
    let mut vertices = Vec::new();
    for j in HOLE..RINGS {
        let theta = PI * j as f64 / RINGS as f64;
        for i in 0..MERIDIANS {
            let phi = 2.0 * PI * i as f64 / MERIDIANS as f64;
            vertices.push(DVec3::new(
                theta.sin() * phi.cos(),
                theta.sin() * phi.sin(),
                theta.cos(),
            ));
        }
    }
    let south = vertices.len() as u32;
    vertices.push(DVec3::new(0.0, 0.0, -1.0));
    let at = |j: u32, i: u32| (j - HOLE) * MERIDIANS + i % MERIDIANS;
    let mut triangles = Vec::new();
    for j in HOLE..RINGS - 1 {
        for i in 0..MERIDIANS {
            triangles.push([at(j, i), at(j + 1, i), at(j + 1, i + 1)]);
            triangles.push([at(j, i), at(j + 1, i + 1), at(j, i + 1)]);
        }
    }
    for i in 0..MERIDIANS {
        triangles.push([at(RINGS - 1, i), south, at(RINGS - 1, i + 1)]);
    }
    Surface::new(vertices, triangles)
}

/// The unit ball minus the cap above the rim's plane.
fn holed_sphere_volume() -> f64 {
    let h = 1.0 - (PI * HOLE as f64 / RINGS as f64).cos();
    4.0 / 3.0 * PI - PI * h * h * (3.0 - h) / 3.0
}

/// Two unit spheres whose centres are 1 apart.
fn overlapping_spheres() -> Surface {
    shapes3d::union([
        shapes::icosphere(4, DVec3::new(-0.5, 0.0, 0.0), 1.0),
        shapes::icosphere(4, DVec3::new(0.5, 0.0, 0.0), 1.0),
    ])
}

/// Their union: two balls minus the lens they share (d = 1, r = 1).
fn overlapping_spheres_volume() -> f64 {
    let (r, d) = (1.0, 1.0);
    2.0 * 4.0 / 3.0 * PI * r * r * r - PI * (4.0 * r + d) * (2.0 * r - d).powi(2) / 12.0
}

/// A unit icosphere whose top vertex is pushed down through the ball and out of its bottom:
/// the spike its fan becomes cuts through one triangle at the bottom (a pair per spike
/// side), and leaves a thin conical tunnel out of the ball.
fn poked_sphere() -> Surface {
    let mut s = shapes::icosphere(4, DVec3::ZERO, 1.0);
    let top = (0..s.vertices.len())
        .max_by(|&a, &b| s.vertices[a].z.total_cmp(&s.vertices[b].z))
        .unwrap();
    // Off the antipodal vertex, so that the tip goes through the inside of a triangle.
    s.vertices[top] = -1.05 * s.vertices[top] + DVec3::new(0.011, 0.007, 0.0);
    s
}

/// The ball minus the tunnel: a cone from the top vertex's link to the bottom, of radius
/// about one edge (0.06) and height 2, is below 0.2% of the ball.
fn poked_sphere_volume() -> f64 {
    4.0 / 3.0 * PI
}

fn options(inside: InsideTest) -> Options {
    Options {
        region: RegionSelection::Both,
        max_level: 5,
        inside,
        ..Options::tet()
    }
}

/// Meshes with `--inside winding`; asserts validity (docs/method.md §3 items 1-4), both regions
/// present and tiling the box, and the interior volume within 2% of `volume`.
fn meshes_validly(name: &str, surface: Surface, volume: f64) {
    let result = dcmesh::tet::mesh_surface(surface, &options(InsideTest::Winding))
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    let check = result.check();
    eprintln!(
        "MEASURED {name}: {} tets ({} in, {} out), volume {:.5} (analytic {volume:.5}, {:+.3}%), \
         tiling {:?}, dihedral in [{:.2}, {:.2}] out [{:.2}, {:.2}], hausdorff {:.2e}",
        check.elements,
        check.interior_elements,
        check.exterior_elements,
        check.measure_interior,
        100.0 * (check.measure_interior / volume - 1.0),
        check.tiling_error,
        check.angles_interior.min_deg,
        check.angles_interior.max_deg,
        check.angles_exterior.min_deg,
        check.angles_exterior.max_deg,
        result.hausdorff_rel(),
    );
    check.assert_valid();
    assert!(
        check.interior_elements > 0 && check.exterior_elements > 0,
        "{name}"
    );
    let tiling = check.tiling_error.expect("both regions and the box");
    assert!(tiling < 1e-9, "{name}: tiling error {tiling:e}");
    let error = (check.measure_interior / volume - 1.0).abs();
    assert!(
        error < 0.02,
        "{name}: interior volume {} vs analytic {volume} ({:.2}%)",
        check.measure_interior,
        100.0 * error
    );
}

/// The strict test's refusal of `surface`.
fn strict_refusal(surface: Surface) -> String {
    match dcmesh::tet::mesh_surface(surface, &options(InsideTest::Strict)) {
        Ok(_) => panic!("the strict inside test accepted it"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn sphere_with_a_hole() {
    meshes_validly("holed sphere", holed_sphere(), holed_sphere_volume());
}

#[test]
fn overlapping_spheres_mesh_as_their_union() {
    meshes_validly(
        "overlapping spheres",
        overlapping_spheres(),
        overlapping_spheres_volume(),
    );
}

#[test]
fn poked_sphere_cutting_through_itself() {
    meshes_validly("poked sphere", poked_sphere(), poked_sphere_volume());
}

#[test]
fn strict_refuses_them_and_names_the_flag() {
    let open = strict_refusal(holed_sphere());
    assert!(open.contains("open boundary"), "{open}");
    for (name, surface) in [
        ("overlapping", overlapping_spheres()),
        ("poked", poked_sphere()),
    ] {
        // The mirror-symmetric spheres share four vertices on their crossing circle, which
        // makes them non-manifold before they are found to cut through each other.
        let message = strict_refusal(surface);
        assert!(
            (message.contains("intersects itself") || message.contains("non-manifold"))
                && message.contains("--inside winding"),
            "{name}: {message}"
        );
    }
    let poked = strict_refusal(poked_sphere());
    assert!(poked.contains("intersects itself"), "{poked}");
}

#[test]
fn the_command_line_refuses_by_default_and_meshes_with_the_flag() {
    let dir = tempfile::tempdir().unwrap();
    for (name, surface) in [
        ("holed.obj", holed_sphere()),
        ("overlapping.obj", overlapping_spheres()),
        ("poked.obj", poked_sphere()),
    ] {
        let input = dir.path().join(name);
        std::fs::write(&input, shapes3d::to_obj(&surface)).unwrap();
        let output = dir.path().join("out.vtu");
        let run = |extra: &[&str]| {
            Command::new(env!("CARGO_BIN_EXE_dcmesh"))
                .arg("tet")
                .arg(&input)
                .arg("-o")
                .arg(&output)
                .args(["--max-level", "4", "--quiet"])
                .args(extra)
                .output()
                .unwrap()
        };
        let strict = run(&[]);
        let stderr = String::from_utf8_lossy(&strict.stderr);
        assert!(!strict.status.success(), "{name}: accepted");
        assert!(
            stderr.contains(name) && stderr.contains("--inside winding"),
            "{name}: {stderr}"
        );
        assert!(!stderr.contains("panicked"), "{name}: {stderr}");
        assert!(!output.exists(), "{name}: output written");
        let winding = run(&["--inside", "winding"]);
        assert!(
            winding.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&winding.stderr)
        );
        assert!(output.exists(), "{name}: no output");
        std::fs::remove_file(&output).unwrap();
    }
}
