//! Prints the triangles outside the angle range with the kinds of their vertices:
//! `+`/`-` grid point inside/outside (with its grid size), `0` grid point snapped onto the
//! curve, `M` boundary minimizer, `C` centre minimizer, `X` extra minimizer; `*` marks a vertex
//! on a sharp corner of the input. Then a histogram of the kinds, and for each bad triangle its
//! neighbours' regions (`=` same region, `|` other region, `#` root box).
//!
//! `dbg3 [shape|file] [max-level]`; switches as in `examples/dev/README.md` (`NOQ`, `NOX`,
//! and the dumps `POINT=x,y`, `CELLS`, `PINCH`, `HAUS`).

use dcmesh::components::*;
use dcmesh::*;
use glam::DVec2;

fn main() {
    let which = std::env::args().nth(1).unwrap_or("ellipse".into());
    let level: u8 = std::env::args()
        .nth(2)
        .map(|s| s.parse().unwrap())
        .unwrap_or(10);
    let options = Options {
        region: RegionSelection::Both,
        max_level: level,
        tolerance: std::env::var("TOL").map_or(Options::tri().tolerance, |t| t.parse().unwrap()),
        extra_minimizers: std::env::var("NOX").is_err(),
        quality: std::env::var("NOQ").is_err(),
        ..Options::tri()
    };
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
    let corners: std::collections::HashSet<(u64, u64)> = (0..curve.points.len() as u32)
        .filter(|&i| curve.is_corner(i))
        .map(|i| {
            (
                curve.points[i as usize].x.to_bits(),
                curve.points[i as usize].y.to_bits(),
            )
        })
        .collect();
    let mut p = tri::pipeline(curve, &options).unwrap();
    let mesh =
        mesher::run_with_repair::<3>(&mut p, mesher::REPAIR_ROUNDS_2D).expect("meshing failed");
    let world = p.world_mut();
    let mut kinds = std::collections::HashMap::new();
    let mut q = world.query::<(&VertexId, &Sign, &GridSize)>();
    for (id, s, g) in q.iter(world) {
        let sign = match s {
            Sign::OnBoundary => "0",
            Sign::Inside | Sign::Material(_) => "+",
            Sign::Outside => "-",
        };
        kinds.insert(id.0, format!("{sign}{:.3}", g.0));
    }
    let mut q = world.query::<(&VertexId, &Minimizer)>();
    for (id, m) in q.iter(world) {
        let kind = if m.extra {
            "X"
        } else if m.on_boundary {
            "M"
        } else {
            "C"
        };
        kinds.insert(id.0, kind.into());
    }
    let kind = |v: u32| {
        let p = mesh.vertices[v as usize];
        let corner = if corners.contains(&(p.x.to_bits(), p.y.to_bits())) {
            "*"
        } else {
            ""
        };
        format!("{}{corner}", kinds.get(&v).map_or("?", |s| s.as_str()))
    };
    let mesh = &mesh;
    if let Ok(at) = std::env::var("POINT") {
        let xy: Vec<f64> = at.split(',').map(|v| v.parse().unwrap()).collect();
        let p = glam::DVec3::new(xy[0], xy[1], 0.0);
        let domain = *world.resource::<resources::Domain>();
        let units = ((p - domain.origin) / domain.unit()).as_uvec3();
        let index = world.resource::<resources::CellIndex>();
        let (key, cell) = index.leaf_at([units.x, units.y, 0], 10).unwrap();
        let m = world.get::<CellMinimizers>(cell).unwrap().primary;
        let v = world.get::<VertexId>(m).unwrap().0;
        println!(
            "cell at {p:?}: level {} size {:.3} minimizer {:?}",
            key.level,
            domain.cell_size(key),
            mesh.vertices[v as usize].truncate()
        );
        describe_cell(world, v);
        for (t, r) in mesh.elements.iter().zip(&mesh.regions) {
            if t.contains(&v) {
                println!(
                    "     tri {:?} {:?}",
                    r,
                    t.map(|w| (
                        kinds.get(&w).cloned().unwrap_or_default(),
                        mesh.vertices[w as usize].truncate()
                    ))
                );
            }
        }
    }
    let topology = systems::quality::quadtree::Topology::new(mesh);
    let mut hist = std::collections::BTreeMap::new();
    for (t, (tri, region)) in mesh.elements.iter().zip(&mesh.regions).enumerate() {
        let [a, b, c] = tri.map(|v| mesh.vertices[v as usize]);
        let angles = dcmesh::geometry::angles::triangle_angles(a, b, c);
        let mn = angles.iter().copied().fold(f64::INFINITY, f64::min);
        let mx = angles.iter().copied().fold(0.0, f64::max);
        if mn < TRI_MIN_ANGLE || mx > TRI_MAX_ANGLE {
            let mut k: Vec<String> = tri.iter().map(|&v| kind(v)).collect();
            k.sort();
            let neighbours: String = topology.adjacent[t]
                .iter()
                .map(|&u| match u {
                    u32::MAX => '#',
                    u if mesh.regions[u as usize] == *region => '=',
                    _ => '|',
                })
                .collect();
            println!("{mn:6.2} {mx:6.2} {region:?} {k:?} neighbours {neighbours} at {a:?}");
            if std::env::var("CELLS").is_ok() {
                for &v in tri {
                    describe_cell(world, v);
                }
                println!(
                    "     triangle {:?}",
                    tri.map(|v| (v, mesh.vertices[v as usize].truncate()))
                );
            }
            let mut kk: Vec<String> = tri
                .iter()
                .map(|&v| kind(v).chars().next().unwrap().to_string())
                .collect();
            kk.sort();
            *hist.entry(kk.join("")).or_insert(0) += 1;
        }
    }
    println!("{hist:?}");
    if std::env::var("PINCH").is_ok() {
        // Vertices with a number of region-boundary edges other than 0 or 2.
        let mut count = std::collections::HashMap::new();
        for region in [Region::Interior, Region::Exterior] {
            for e in check::boundary_edges(mesh, region) {
                for v in e {
                    *count.entry((v, region)).or_insert(0) += 1;
                }
            }
        }
        for ((v, region), c) in count {
            if c != 2 {
                println!(
                    "pinch: vertex {v} {} has {c} {region:?} boundary edges at {:?}",
                    kind(v),
                    mesh.vertices[v as usize]
                );
                for (t, r) in mesh.elements.iter().zip(&mesh.regions) {
                    if t.contains(&v) {
                        println!(
                            "     tri {r:?} {:?}",
                            t.map(|w| (kind(w), mesh.vertices[w as usize].truncate()))
                        );
                    }
                }
            }
        }
    }
    if std::env::var("HAUS").is_ok() {
        // Curve points farthest from the mesh boundary (the one-sided Hausdorff from the input).
        let edges: Vec<[DVec2; 2]> = check::boundary_segments(mesh, Region::Interior);
        let curve = world.resource::<resources::CurveInput>().0.clone();
        let mut far: Vec<(f64, u32)> = (0..curve.points.len() as u32)
            .map(|i| {
                let p = curve.points[i as usize];
                let d = edges
                    .iter()
                    .map(|e| geometry::curve::distance_to_segment(p, e[0], e[1]))
                    .fold(f64::INFINITY, f64::min);
                (d, i)
            })
            .collect();
        far.sort_by(|a, b| b.0.total_cmp(&a.0));
        for &(d, i) in far.iter().take(8) {
            println!(
                "haus {:.3e} ({:.2e} rel) at point {i} {:?} turn {:.1}",
                d,
                d / curve.diagonal(),
                curve.points[i as usize],
                curve.turn_deg[i as usize]
            );
        }
    }
}

/// Prints the cell polygon (signs, positions) and the curve inside the cell of minimizer `v`.
#[allow(dead_code)]
pub fn describe_cell(world: &mut bevy_ecs::world::World, v: u32) {
    let mut q = world.query::<(&VertexId, &Minimizer)>();
    let Some(cell) = q.iter(world).find(|(id, _)| id.0 == v).map(|(_, m)| m.cell) else {
        return;
    };
    let key = world.get::<Cell>(cell).unwrap().key;
    let piece = world.get::<BoundaryPiece>(cell).unwrap().primitives.clone();
    let grid = systems::GridView::new(world);
    let samples = systems::minimize::quadtree::polygon_samples(&grid, key);
    println!("   cell level {} polygon:", key.level);
    for s in &samples {
        println!(
            "     {:?} {:?} -> vertex {}",
            s.sign,
            s.position.truncate(),
            s.vertex
        );
    }
    let curve = world.resource::<resources::CurveInput>().0.clone();
    for s in piece {
        let (a, b) = curve.segment(s);
        println!("     segment {s}: {a:?} -> {b:?}");
    }
}
