use dcmesh::*;
use dcmesh::components::*;
use glam::DVec2;
fn main() {
    let which = std::env::args().nth(1).unwrap_or("ellipse".into());
    let extra = std::env::args().nth(2).map(|s| s == "1").unwrap_or(true);
    let options = Options { region: RegionSelection::Both, extra_minimizers: extra, quality: std::env::var("NOQ").is_err(), ..Default::default() };
    let contours = match which.as_str() {
        "ellipse" => vec![shapes::ellipse(2.0, 1.0)],
        "flower" => vec![shapes::flower(0.3, 5.0)],
        "annulus" => shapes::annulus(1.0, 0.5),
        "two" => shapes::two_circles(0.02),
        "hh" => shapes::hole_in_hole(),
        "s" => vec![shapes::s_band(0.3)],
        "circle" => vec![shapes::circle(DVec2::ZERO, 1.0)],
        path => io::read_contours(std::path::Path::new(path)).unwrap(),
    };
    let curve = tri::curve_from_contours(&contours, &options).unwrap();
    let mut p = tri::pipeline(curve, &options).unwrap();
    let mesh = mesher::run_with_repair::<3>(&mut p);
    let world = p.world_mut();
    let mut kinds = std::collections::HashMap::new();
    let mut q = world.query::<(&VertexId, &Sign, &GridSize)>();
    for (id, s, g) in q.iter(world) { kinds.insert(id.0, format!("{:?}{:.3}", s, g.0).replace("OnBoundary","0").replace("Inside","+").replace("Outside","-")); }
    let mut q = world.query::<(&VertexId, &Minimizer)>();
    for (id, m) in q.iter(world) { kinds.insert(id.0, if m.extra {"X".into()} else if m.on_boundary {"M".into()} else {"C".into()}); }
    let mut hist = std::collections::BTreeMap::new();
    for (t, _r) in mesh.elements.iter().zip(&mesh.regions) {
        let [a, b, c] = t.map(|v| mesh.vertices[v as usize]);
        let mn = systems::min_angle_2d(a, b, c);
        let mx = systems::max_angle_2d(a, b, c);
        if mn < TRI_MIN_ANGLE || mx > TRI_MAX_ANGLE {
            let mut k: Vec<String> = t.iter().map(|v| kinds[v].clone()).collect();
            k.sort();
            println!("{:6.2} {:6.2} {:?} at {:?}", mn, mx, k, a);
            let mut kk: Vec<String> = t.iter().map(|v| kinds[v].chars().next().unwrap().to_string()).collect(); kk.sort();
            *hist.entry(kk.join("")).or_insert(0) += 1;
        }
    }
    println!("{hist:?}");
}
