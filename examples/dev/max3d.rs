//! The construction's tets outside (15°, 131.75°) on the smooth test shapes, counted by the
//! rule that made them, the kinds of their vertices and the levels of their minimizers' cells.
//!
//! `max3d [level] [sphere|ellipsoid|torus] [subdivisions]`; `SHOW=n` prints the n worst tets
//! in full. Codes: G unmoved grid point, P pushed, S snapped; C centre minimizer, M on the
//! surface, X extra; N new point (face split); a digit after a minimizer is how many levels
//! coarser its cell is than the finest cell of the tet.

use std::collections::{BTreeMap, HashMap};

use bevy_ecs::entity::Entity;
use dcmesh::check::dihedral_angles;
use dcmesh::components::{Cell, GridPoint, Minimizer, Position, Sign, VertexId};
use dcmesh::geometry::surface::shapes;
use dcmesh::resources::{Domain, MeshOutput};
use dcmesh::{Options, RegionSelection};
use glam::DVec3;

/// The lower end of the range outside which tets are listed (`LOW=x`, default 15°).
fn low() -> f64 {
    std::env::var("LOW").map_or(15.0, |s| s.parse().unwrap())
}
const HIGH: f64 = 131.75;

#[derive(Clone, Copy)]
enum Kind {
    Grid(char),
    Minimizer(char, u8),
    New,
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let level: u8 = args.first().map_or(5, |a| a.parse().unwrap());
    let shape = args.get(1).map_or("sphere", String::as_str);
    let sub: u32 = args.get(2).map_or(5, |a| a.parse().unwrap());
    let surface = match shape {
        "sphere" => shapes::icosphere(sub, DVec3::ZERO, 1.0),
        "ellipsoid" => {
            let mut s = shapes::icosphere(sub, DVec3::ZERO, 1.0);
            for v in &mut s.vertices {
                *v *= DVec3::new(2.0, 1.0, 0.6);
            }
            s
        }
        "torus" => shapes::torus(1.0, 0.35, 64 << (sub - 3), 24 << (sub - 3)),
        path => dcmesh::io::read_surface(std::path::Path::new(path)).unwrap(),
    };
    let options = Options {
        region: RegionSelection::Both,
        max_level: level,
        min_level: Options::tet().min_level.min(level),
        quality: false,
        ..Options::tet()
    };
    let solid = dcmesh::tet::solid_from_surface(&surface).unwrap();
    let mut p = dcmesh::tet::pipeline(solid, &options).unwrap();
    p.run().expect("the stages run");
    let world = p.world_mut();
    let domain = *world.resource::<Domain>();
    let mesh = std::mem::take(&mut world.resource_mut::<MeshOutput<4>>().0);
    let levels: HashMap<Entity, u8> = world
        .query::<(Entity, &Cell)>()
        .iter(world)
        .map(|(e, c)| (e, c.key.level))
        .collect();
    let mut kinds = vec![Kind::New; mesh.vertices.len()];
    let mut keys = vec![None; mesh.vertices.len()];
    let mut signs = vec![None; mesh.vertices.len()];
    let mut by_key = HashMap::new();
    for (id, g, s, at) in world
        .query::<(&VertexId, &GridPoint, &Sign, &Position)>()
        .iter(world)
    {
        let code = match (*s == Sign::OnBoundary, at.0 != domain.position(g.key)) {
            (true, _) => 'S',
            (false, true) => 'P',
            _ => 'G',
        };
        kinds[id.0 as usize] = Kind::Grid(code);
        keys[id.0 as usize] = Some(g.key.coords());
        signs[id.0 as usize] = Some(*s);
        by_key.insert(g.key.coords(), (*s, at.0));
    }
    for (id, m) in world.query::<(&VertexId, &Minimizer)>().iter(world) {
        let code = match (m.extra, m.on_boundary) {
            (true, _) => 'X',
            (false, true) => 'M',
            _ => 'C',
        };
        kinds[id.0 as usize] = Kind::Minimizer(code, levels[&m.cell]);
    }
    let mut histogram: BTreeMap<String, (usize, f64, f64)> = BTreeMap::new();
    let mut worst: Vec<(f64, usize, String)> = Vec::new();
    let (mut lo_all, mut hi_all) = (180.0f64, 0.0f64);
    let low = low();
    for (e, t) in mesh.elements.iter().enumerate() {
        let p = t.map(|i| mesh.vertices[i as usize]);
        let a = dihedral_angles(p[0], p[1], p[2], p[3]);
        let lo = a.iter().copied().fold(180.0, f64::min);
        let hi = a.iter().copied().fold(0.0, f64::max);
        lo_all = lo_all.min(lo);
        hi_all = hi_all.max(hi);
        if lo >= low && hi <= HIGH {
            continue;
        }
        let finest = t
            .iter()
            .filter_map(|&v| match kinds[v as usize] {
                Kind::Minimizer(_, l) => Some(l),
                _ => None,
            })
            .max()
            .unwrap_or(0);
        let mut codes: Vec<String> = t
            .iter()
            .map(|&v| match kinds[v as usize] {
                Kind::Grid(c) => c.to_string(),
                Kind::Minimizer(c, l) => format!("{c}{}", finest - l),
                Kind::New => "N".into(),
            })
            .collect();
        codes.sort();
        let grid = codes.iter().filter(|c| c.len() == 1 && c != &"N").count();
        let rule = if codes.iter().any(|c| c == "N") {
            "split"
        } else if codes.iter().any(|c| c.starts_with('X')) {
            "extra"
        } else if grid == 2 {
            "edge"
        } else {
            "pyramid"
        };
        let key = format!(
            "{} {rule} {}",
            if hi > HIGH { "max" } else { "min" },
            codes.concat()
        );
        let entry = histogram.entry(key.clone()).or_insert((0, 180.0, 0.0));
        entry.0 += 1;
        entry.1 = entry.1.min(lo);
        entry.2 = entry.2.max(hi);
        worst.push(((hi - HIGH).max(low - lo), e, key));
    }
    println!(
        "{shape} level {level}: {} tets, range {lo_all:.2}-{hi_all:.2}, outside ({low}, 131.75): {}",
        mesh.elements.len(),
        worst.len()
    );
    let mut rows: Vec<_> = histogram.into_iter().collect();
    rows.sort_by_key(|r| std::cmp::Reverse(r.1.0));
    for (k, (n, lo, hi)) in rows {
        println!("{n:6} {k:40} {lo:6.2}-{hi:6.2}");
    }
    let show: usize = std::env::var("SHOW").map_or(0, |s| s.parse().unwrap());
    worst.sort_by(|a, b| b.0.total_cmp(&a.0));
    for (_, e, key) in worst.iter().take(show) {
        let t = mesh.elements[*e];
        println!("tet {e} {:?} {key}", mesh.regions[*e]);
        let fine = domain.root_size / (1u64 << level) as f64;
        for &v in &t {
            let at = mesh.vertices[v as usize];
            let code = match kinds[v as usize] {
                Kind::Grid(c) => format!(
                    "{c} key {:?} {:?}",
                    keys[v as usize]
                        .unwrap()
                        .map(|k| k as f64 / (1u64 << (20 - level)) as f64),
                    signs[v as usize].unwrap()
                ),
                Kind::Minimizer(c, l) => format!("{c} level {l}"),
                Kind::New => "N".into(),
            };
            println!("   {:.4?} cells {code}", (at - domain.origin) / fine);
        }
        if std::env::var("AROUND").is_ok() {
            let k = keys[t
                .iter()
                .copied()
                .find(|&v| keys[v as usize].is_some())
                .unwrap() as usize]
                .unwrap();
            let step = 1u32 << (20 - level);
            for dx in [0, 1, 2] {
                for dy in [0, 1, 2] {
                    for dz in [0, 1, 2] {
                        let c = [
                            k[0] + dx * step - step,
                            k[1] + dy * step - step,
                            k[2] + dz * step - step,
                        ];
                        if let Some((s, at)) = by_key.get(&c) {
                            println!(
                                "      grid {:?} {s:?} at {:.3?}",
                                c.map(|x| x / step),
                                (*at - domain.origin) / fine
                            );
                        }
                    }
                }
            }
        }
        let p = t.map(|i| mesh.vertices[i as usize]);
        println!(
            "   dihedrals {:.2?}",
            dihedral_angles(p[0], p[1], p[2], p[3])
        );
    }
}
