//! Mesh a shape in memory and hand the mesh to a solver as flat slices, with no file in
//! between. The "solver" here assembles the lumped mass (area per vertex) of the interior
//! triangles and checks that it adds up to the area of the disc.
//!
//! `cargo run --release --example in_memory`

use dcmesh::{Options, Region, RegionSelection, shapes, tri};
use glam::DVec2;

/// A solver's entry point as it would be in another crate: plain arrays, no dcmesh types.
fn lumped_mass(xy: &[[f64; 2]], triangles: &[[u32; 3]]) -> Vec<f64> {
    let mut mass = vec![0.0; xy.len()];
    for t in triangles {
        let [a, b, c] = t.map(|v| xy[v as usize]);
        let area = 0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]));
        for &v in t {
            mass[v as usize] += area / 3.0;
        }
    }
    mass
}

fn main() -> dcmesh::Result<()> {
    let options = Options {
        region: RegionSelection::Interior,
        ..Options::tri()
    };
    let result = tri::mesh_contours(&[shapes::circle(DVec2::ZERO, 1.0)], &options)?;
    result.check().assert_valid();
    let mesh = &result.mesh;
    assert!(mesh.regions.iter().all(|&r| r == Region::Interior));

    // The slices a solver wants: coordinates and connectivity, borrowed or copied once.
    let xy: Vec<[f64; 2]> = mesh.vertices.iter().map(|p| [p.x, p.y]).collect();
    let triangles: &[[u32; 3]] = &mesh.elements;
    let mass = lumped_mass(&xy, triangles);
    let total: f64 = mass.iter().sum();
    println!(
        "{} triangles, {} vertices; lumped mass {total:.6} (disc area {:.6})",
        triangles.len(),
        xy.len(),
        std::f64::consts::PI
    );
    assert!((total - std::f64::consts::PI).abs() < 0.01);
    Ok(())
}
