//! Development harness for the 3D mesher: meshes a sphere and a torus with both regions and
//! prints validity, dihedral ranges per region, the quality stage's before/after and timings.
//!
//! `dev3d [max-level]`; switches as in `examples/dev/README.md` (`NOQ`, `NOX`).

use dcmesh::geometry::surface::shapes;
use dcmesh::*;
use glam::DVec3;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let level: u8 = args.get(1).map(|s| s.parse().unwrap()).unwrap_or(5);
    let options = Options {
        region: RegionSelection::Both,
        max_level: level,
        min_level: 3.min(level),
        quality: std::env::var("NOQ").is_err(),
        extra_minimizers: std::env::var("NOX").is_err(),
        ..Options::tet()
    };
    let cases = vec![
        ("sphere", shapes::icosphere(5, DVec3::ZERO, 1.0)),
        ("torus", shapes::torus(1.0, 0.35, 128, 64)),
    ];
    for (name, surface) in cases {
        let t = std::time::Instant::now();
        match dcmesh::tet::mesh_surface(surface, &options) {
            Ok(r) => {
                let c = r.check();
                println!(
                    "{name}: {} tets valid {} [{:.2}, {:.2}] in [{:.2},{:.2}] out [{:.2},{:.2}] haus {:.2e} q {:?} {:.2}s problems {:?}",
                    r.mesh.len(),
                    c.is_valid(),
                    c.angles.min_deg,
                    c.angles.max_deg,
                    c.angles_interior.min_deg,
                    c.angles_interior.max_deg,
                    c.angles_exterior.min_deg,
                    c.angles_exterior.max_deg,
                    r.hausdorff_rel(),
                    r.quality.map(|q| (q.min_before, q.max_before, q.moved)),
                    t.elapsed().as_secs_f64(),
                    c.problems()
                );
            }
            Err(e) => println!("{name}: error {e}"),
        }
    }
}
