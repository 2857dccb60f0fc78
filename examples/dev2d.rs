use dcmesh::*;
use glam::DVec2;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let level: u8 = args.get(1).map(|s| s.parse().unwrap()).unwrap_or(10);
    let mut options = Options { region: RegionSelection::Both, max_level: level, quality: std::env::var("NOQ").is_err(), ..Default::default() };
    if let Some(t) = args.get(2) { options.tolerance = t.parse().unwrap(); }
    let cases: Vec<(&str, Vec<Contour>)> = vec![
        ("circle", vec![shapes::circle(DVec2::ZERO, 1.0)]),
        ("ellipse", vec![shapes::ellipse(2.0, 1.0)]),
        ("flower", vec![shapes::flower(0.3, 5.0)]),
        ("annulus", shapes::annulus(1.0, 0.5)),
        ("s_band", vec![shapes::s_band(0.3)]),
        ("two_circles", shapes::two_circles(0.02)),
        ("hole_in_hole", shapes::hole_in_hole()),
    ];
    for (name, contours) in cases {
        match dcmesh::tri::mesh_contours(&contours, &options) {
            Ok(r) => {
                let c = r.check();
                println!("{name}: {} tris valid {} [{:.2}, {:.2}] in [{:.2},{:.2}] out [{:.2},{:.2}] haus {:.2e} q {:?} problems {:?}", r.mesh.len(), c.is_valid(), c.angles.min_deg, c.angles.max_deg, c.angles_interior.min_deg, c.angles_interior.max_deg, c.angles_exterior.min_deg, c.angles_exterior.max_deg, r.hausdorff_rel(), r.quality.map(|q| (q.min_before, q.max_before, q.moved)), c.problems());
            }
            Err(e) => println!("{name}: error {e}"),
        }
    }
}
