//! Development harness for sharp-edged 3D inputs: a box, the same box rotated, and the bunny
//! of `../shared/data` (outside the repository: run from a checkout next to `shared/`).
//!
//! `cad3d [max-level]`; switches as in `examples/dev/README.md` (`NOQ`, `NOX`).

use dcmesh::geometry::surface::{Surface, shapes};
use dcmesh::*;
use glam::{DMat3, DVec3};

fn rotate(s: &Surface, m: DMat3) -> Surface {
    Surface {
        vertices: s.vertices.iter().map(|&v| m * v).collect(),
        triangles: s.triangles.clone(),
    }
}

fn main() {
    let level: u8 = std::env::args()
        .nth(1)
        .map(|s| s.parse().unwrap())
        .unwrap_or(5);
    let cube = shapes::cuboid(DVec3::new(-1.0, -0.5, -0.3), DVec3::new(1.0, 0.5, 0.3));
    let rot = DMat3::from_euler(glam::EulerRot::XYZ, 0.3, 0.5, 0.7);
    let cases = vec![
        ("box", cube.clone()),
        ("rotated box", rotate(&cube, rot)),
        (
            "bunny_npm",
            io::read_surface(std::path::Path::new("../shared/data/3d/bunny_npm.obj")).unwrap(),
        ),
    ];
    for (name, s) in cases {
        let options = Options {
            region: RegionSelection::Both,
            max_level: level,
            quality: std::env::var("NOQ").is_err(),
            extra_minimizers: std::env::var("NOX").is_err(),
            ..Options::tet()
        };
        let t = std::time::Instant::now();
        match tet::mesh_surface(s, &options) {
            Ok(r) => {
                let c = r.check();
                println!(
                    "{name}: {} tets valid {} [{:.2}, {:.2}] haus {:.2e} {:.2}s problems {:?}",
                    r.mesh.len(),
                    c.is_valid(),
                    c.angles.min_deg,
                    c.angles.max_deg,
                    r.hausdorff_rel(),
                    t.elapsed().as_secs_f64(),
                    c.problems()
                );
            }
            Err(e) => println!("{name}: error {e}"),
        }
    }
}
