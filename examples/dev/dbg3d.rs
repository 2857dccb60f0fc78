//! Prints the tets of a 3D mesh that are inverted or outside the dihedral range.
//!
//! `dbg3d [max-level] [box|rbox|...]`; switches as in `examples/dev/README.md` (`NOQ`, `NOX`).

use dcmesh::components::*;
use dcmesh::geometry::surface::shapes;
use dcmesh::*;

fn main() {
    let level: u8 = std::env::args()
        .nth(1)
        .map(|s| s.parse().unwrap())
        .unwrap_or(5);
    let options = Options {
        region: RegionSelection::Both,
        max_level: level,
        min_level: 3,
        quality: std::env::var("NOQ").is_err(),
        extra_minimizers: std::env::var("NOX").is_err(),
        ..Options::tet()
    };
    let surface = match std::env::args().nth(2) {
        Some(b) if b == "box" => shapes::cuboid(
            glam::DVec3::new(-1.0, -0.5, -0.3),
            glam::DVec3::new(1.0, 0.5, 0.3),
        ),
        Some(b) if b == "rbox" => {
            let c = shapes::cuboid(
                glam::DVec3::new(-1.0, -0.5, -0.3),
                glam::DVec3::new(1.0, 0.5, 0.3),
            );
            let m = glam::DMat3::from_euler(glam::EulerRot::XYZ, 0.3, 0.5, 0.7);
            geometry::surface::Surface {
                vertices: c.vertices.iter().map(|&v| m * v).collect(),
                triangles: c.triangles.clone(),
            }
        }
        Some(path) => io::read_surface(std::path::Path::new(&path)).unwrap(),
        None => shapes::torus(1.0, 0.35, 128, 64),
    };
    let solid = tet::solid_from_surface(&surface).unwrap();
    let mut p = tet::pipeline(solid, &options).unwrap();
    p.run().expect("meshing failed");
    let world = p.world_mut();
    let mut kinds = std::collections::HashMap::new();
    let mut q = world.query::<(&VertexId, &Sign, &GridSize)>();
    for (id, s, g) in q.iter(world) {
        kinds.insert(
            id.0,
            format!("{:?}{:.3}", s, g.0)
                .replace("OnBoundary", "0")
                .replace("Inside", "+")
                .replace("Outside", "-"),
        );
    }
    let mut q = world.query::<(&VertexId, &Minimizer)>();
    for (id, m) in q.iter(world) {
        kinds.insert(
            id.0,
            if m.extra {
                "X".into()
            } else if m.on_boundary {
                "M".into()
            } else {
                "C".into()
            },
        );
    }
    let mesh = &world.resource::<resources::MeshOutput<4>>().0;
    let mut hist = std::collections::BTreeMap::new();
    let mut shown = 0;
    for t in &mesh.elements {
        let pts = t.map(|v| mesh.vertices[v as usize]);
        if dcmesh::geometry::angles::signed_measure(pts) <= 0.0 {
            let mut k: Vec<String> = t
                .iter()
                .map(|v| kinds.get(v).cloned().unwrap_or("N".into()))
                .collect();
            k.sort();
            if shown < 10 {
                println!("{:?} at {:?}", k, pts);
                shown += 1;
            }
            let mut kk: Vec<String> = k
                .iter()
                .map(|s| s.chars().next().unwrap().to_string())
                .collect();
            kk.sort();
            *hist.entry(kk.join("")).or_insert(0) += 1;
        }
    }
    let mut scored: Vec<(f64, usize)> = mesh
        .elements
        .iter()
        .enumerate()
        .map(|(i, t)| {
            let p = t.map(|v| mesh.vertices[v as usize]);
            (
                dcmesh::geometry::angles::dihedral_score(p[0], p[1], p[2], p[3]),
                i,
            )
        })
        .collect();
    scored.sort_by(|a, b| a.0.total_cmp(&b.0));
    let boundary0 = world.resource::<resources::InputBoundary>().0.clone();
    for &(score, i) in scored.iter().take(8) {
        let t = mesh.elements[i];
        let k: Vec<String> = t
            .iter()
            .map(|v| {
                let d = boundary0.distance(mesh.vertices[*v as usize]);
                format!(
                    "{}{}",
                    kinds.get(v).cloned().unwrap_or("N".into()),
                    if d < 1e-9 { "@S" } else { "" }
                )
            })
            .collect();
        println!("worst {score:.2} {:?} {:?}", mesh.regions[i], k);
    }
    println!(
        "{hist:?} requests {}",
        world.resource::<resources::RefineRequests>().0.len()
    );
    let boundary = world.resource::<resources::InputBoundary>().0.clone();
    let mut regions = vec![0u8; mesh.vertices.len()];
    for (t, r) in mesh.elements.iter().zip(&mesh.regions) {
        for &v in t {
            regions[v as usize] |= *r as u8;
        }
    }
    for (v, &r) in regions.iter().enumerate() {
        if r == 3 {
            let d = boundary.distance(mesh.vertices[v]);
            if d > 1e-9 {
                println!(
                    "interface vertex {v} kind {:?} off by {d} at {:?}",
                    kinds.get(&(v as u32)),
                    mesh.vertices[v]
                );
                for (t, r) in mesh.elements.iter().zip(&mesh.regions) {
                    if t.contains(&(v as u32)) {
                        let k: Vec<String> = t
                            .iter()
                            .map(|w| kinds.get(w).cloned().unwrap_or("N".into()))
                            .collect();
                        println!("   {:?} {:?}", r, k);
                    }
                }
            }
        }
    }
}
#[allow(dead_code)]
fn unused() {}
