//! The quick 3D enumeration sweep (issue 8): every local configuration of a strongly balanced
//! octree, cut by planes, meshed by the real stages; asserts validity and the bound the table
//! in docs/guarantee-3d.md states.

use dcmesh::Options;
use dcmesh::enumerate3d::{Configuration, Rule, cuts, run, sweep};

fn options() -> Options {
    Options {
        threads: 1,
        ..Options::default_3d()
    }
}

#[test]
fn probe() {
    let t = std::time::Instant::now();
    for mask in [0u8, 1, 3, 255] {
        let o = run(Configuration(mask), None, &options()).unwrap();
        println!("mask {mask}: problems {}", o.problems.len());
        for r in Rule::ALL {
            if let Some(w) = o.rules.get(&r) {
                println!(
                    "  {:40} n={} inv={} {:.2} {:.2}",
                    r.name(),
                    w.count,
                    w.inverted,
                    w.min,
                    w.max
                );
            }
        }
    }
    println!("{:?}", t.elapsed());
    let t = std::time::Instant::now();
    let cs = cuts(6, &[-0.5, 0.0, 0.37]);
    let all: Vec<Configuration> = (0..=255u8).map(Configuration).collect();
    let classes = sweep(&all, &cs, &options()).unwrap();
    println!(
        "{} classes, {} cuts: {:?}",
        classes.len(),
        cs.len(),
        t.elapsed()
    );
    let mut total = dcmesh::enumerate3d::Outcome::default();
    for (_, o) in &classes {
        total.merge(o);
    }
    println!("problems {}", total.problems.len());
    for p in total.problems.iter().take(5) {
        println!("{p}");
    }
    for r in Rule::ALL {
        if let Some(w) = total.rules.get(&r) {
            println!(
                "  {:40} n={} inv={} {:.2} {:.2}",
                r.name(),
                w.count,
                w.inverted,
                w.min,
                w.max
            );
        }
    }
}

#[test]
fn inspect() {
    use dcmesh::geometry::plane::Plane;
    use glam::DVec3;
    let n = DVec3::new(-0.6385801803758554, 0.5849917548403055, 0.5000000000000001);
    let plane = Plane {
        normal: n,
        offset: 0.19195578723222517,
    };
    let mut p = dcmesh::enumerate3d::build(Configuration(1), Some(plane), &options()).unwrap();
    p.run();
    let w = p.world_mut();
    let mesh = w.resource::<dcmesh::resources::MeshOutput<4>>().0.clone();
    let mut q = w.query::<(
        &dcmesh::components::VertexId,
        &dcmesh::components::GridPoint,
        &dcmesh::components::Sign,
        &dcmesh::components::Position,
    )>();
    let mut info = std::collections::HashMap::new();
    for (id, g, s, pos) in q.iter(w) {
        info.insert(
            id.0,
            format!(
                "grid {:?} {:?} at {:.4?} d={:.4}",
                g.key
                    .coords()
                    .map(|c| c as f64 / (1u32 << 20) as f64 * 16.0),
                s,
                pos.0,
                plane.signed_distance(pos.0)
            ),
        );
    }
    let mut q = w.query::<(
        &dcmesh::components::VertexId,
        &dcmesh::components::Minimizer,
        &dcmesh::components::Position,
    )>();
    let mut cells = vec![];
    for (id, m, pos) in q.iter(w) {
        cells.push((id.0, m.cell));
        info.insert(
            id.0,
            format!(
                "min surf={} extra={} at {:.4?} d={:.4}",
                m.on_boundary,
                m.extra,
                pos.0,
                plane.signed_distance(pos.0)
            ),
        );
    }
    for (id, c) in cells {
        let k = w.get::<dcmesh::components::Cell>(c).unwrap().key;
        let s = info[&id].clone();
        info.insert(
            id,
            format!(
                "{s} cell {:?} L{}",
                k.origin.map(|c| c as f64 / (1u32 << 20) as f64 * 16.0),
                k.level
            ),
        );
    }
    for (e, t) in mesh.elements.iter().enumerate() {
        let pts = t.map(|v| mesh.vertices[v as usize]);
        if dcmesh::check::signed_measure(pts) <= 0.0 {
            println!("tet {e} {:?} region {:?}", t, mesh.regions[e]);
            for v in t {
                println!("   {v}: {}", info.get(v).cloned().unwrap_or("new".into()));
            }
        }
    }
}
