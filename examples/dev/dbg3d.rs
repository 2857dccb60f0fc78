//! Prints the tets of a 3D mesh that are inverted or outside the dihedral range.
//!
//! `dbg3d [max-level] [box|rbox|...]`; switches as in `examples/dev/README.md` (`NOQ`, `NOX`,
//! `WINDING`: the winding-number inside test, `REPAIR`: the mesher's repair rounds).

use dcmesh::bevy_ecs::prelude::{Entity, World};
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
    let inside = if std::env::var("WINDING").is_ok() {
        InsideTest::Winding
    } else {
        InsideTest::Strict
    };
    let solid = tet::solid_with(&surface, inside).unwrap();
    let mut p = tet::pipeline(solid, &options).unwrap();
    if std::env::var("REPAIR").is_ok() {
        let mesh =
            mesher::run_with_repair::<4>(&mut p, mesher::REPAIR_ROUNDS_3D).expect("meshing failed");
        // run_with_repair takes the mesh out of the world: put it back.
        p.world_mut().insert_resource(resources::MeshOutput(mesh));
    } else {
        p.run().expect("meshing failed");
    }
    classify(p.world_mut());
    if std::env::var("ONLY").is_ok() {
        return;
    }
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
/// Classifies the inverted tets: vertex kinds (0 snapped, P pushed grid point, g grid point at
/// its key, M projected minimizer, C centre minimizer, X extra, N new point), how many of the
/// minimizers' cells are not planar, and the level of those cells.
fn classify(world: &mut World) {
    let domain = *world.resource::<resources::Domain>();
    let solid = world.resource::<resources::SolidInput>().0.clone();
    let mut kinds = std::collections::HashMap::new();
    let mut q = world.query::<(&VertexId, &Sign, &GridPoint, &Position)>();
    for (id, s, g, p) in q.iter(world) {
        let moved = p.0.distance(domain.position(g.key)) > 1e-12;
        let k = match (s, moved) {
            (Sign::OnBoundary, _) => '0',
            (_, true) => 'P',
            _ => 'g',
        };
        kinds.insert(id.0, (k, None));
    }
    let mut q = world.query::<(&VertexId, &Minimizer)>();
    let cells: Vec<(u32, char, Entity)> = q
        .iter(world)
        .map(|(id, m)| {
            let k = if m.extra {
                'X'
            } else if m.on_boundary {
                'M'
            } else {
                'C'
            };
            (id.0, k, m.cell)
        })
        .collect();
    for (id, k, cell) in cells {
        let key = world.get::<Cell>(cell).unwrap().key;
        kinds.insert(id, (k, Some(key)));
    }
    let mesh = &world.resource::<resources::MeshOutput<4>>().0;
    let boundary = world.resource::<resources::InputBoundary>().0.clone();
    let mut hist = std::collections::BTreeMap::<String, usize>::new();
    let mut count = 0;
    let mut planar_cache = std::collections::HashMap::new();
    let verbose = std::env::var("VERBOSE").is_ok();
    for t in &mesh.elements {
        let pts = t.map(|v| mesh.vertices[v as usize]);
        // The class: inverted, below 5°, above 160°; the rest is not listed.
        let class = if geometry::angles::signed_measure(pts) <= 0.0 {
            "inv"
        } else {
            match geometry::angles::dihedral_extremes(pts[0], pts[1], pts[2], pts[3]) {
                Some((lo, _)) if lo < 5.0 => "lo5",
                Some((_, hi)) if hi > 160.0 => "hi160",
                Some(_) => continue,
                None => "inv",
            }
        };
        count += 1;
        let mut name: Vec<char> = t
            .iter()
            .map(|v| kinds.get(v).map_or('N', |k| k.0))
            .collect();
        name.sort();
        let grid = name.iter().filter(|c| "0Pg".contains(**c)).count();
        let news = name.iter().filter(|c| **c == 'N').count();
        // The connect rule, read off the vertex kinds: two grid points and two apexes are a
        // bipyramid's tet (a filler when one is an extra minimizer), one grid point is a
        // sign-change pyramid, a new point with two grid points a face split, three grid
        // points the fan of a face.
        let rule = match (grid, news) {
            (2, 0) if name.contains(&'X') => "filler",
            (2, 0) => "bipyramid",
            (1, _) => "pyramid",
            (2, 1) => "split",
            (3, 0) => "fan",
            _ => "other",
        };
        let on_surface = pts.iter().filter(|p| boundary.distance(**p) < 1e-9).count();
        let mut nonplanar = 0;
        let mut levels = Vec::new();
        for v in t {
            if let Some((_, Some(key))) = kinds.get(v) {
                let np = *planar_cache.entry(*key).or_insert_with(|| {
                    let (lo, hi) = domain.cell_box(*key);
                    let inside: Vec<u32> = (0..solid.surface.triangles.len() as u32)
                        .filter(|&i| {
                            let tri = solid.triangle(i);
                            let tl = tri[0].min(tri[1]).min(tri[2]);
                            let th = tri[0].max(tri[1]).max(tri[2]);
                            tl.cmple(hi).all() && th.cmpge(lo).all()
                        })
                        .collect();
                    systems::refine::octree::not_planar(&solid, &inside)
                        || systems::refine::octree::disconnected(&solid, &inside)
                });
                if np {
                    nonplanar += 1;
                }
                levels.push(key.level);
            }
        }
        levels.sort();
        let change = if levels.first() != levels.last() {
            "lc"
        } else {
            "same"
        };
        let name: String = name.into_iter().collect();
        if verbose {
            println!(
                "{class} {rule} {name} S{on_surface} nonplanar {nonplanar} levels {levels:?} at {pts:?}"
            );
        }
        *hist
            .entry(format!(
                "{class} {rule} {name} S{on_surface} np{nonplanar} {change}"
            ))
            .or_default() += 1;
    }
    let mut classes = std::collections::BTreeMap::<&str, usize>::new();
    for (k, n) in &hist {
        *classes.entry(k.split(' ').next().unwrap()).or_default() += n;
    }
    println!("bad tets {count}: {classes:?}");
    let mut by_count: Vec<_> = hist.into_iter().collect();
    by_count.sort_by_key(|e| std::cmp::Reverse(e.1));
    for (k, n) in by_count.iter().take(60) {
        println!("  {n:6} {k}");
    }
}
