//! One case of the 3D enumeration (`src/enumerate3d.rs`): a configuration cut by one plane,
//! with every non-positive tet and the kinds of its vertices.
//!
//! `cargo run --release --example cut3d -- MASK NX NY NZ OFFSET` (MASK in binary, as the
//! tables print it; the plane n·x = OFFSET). `cut3d quick [NORMALS OFFSETS]` prints the
//! per-rule totals of the quick sweep (or of a denser one) without writing the docs table.

use dcmesh::Options;
use dcmesh::check::{dihedral_angles, signed_measure};
use dcmesh::components::{Cell, GridPoint, Minimizer, Position, Sign, VertexId};
use dcmesh::enumerate3d::{Configuration, build};
use dcmesh::geometry::plane::Plane;
use dcmesh::resources::MeshOutput;
use glam::DVec3;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args[0] == "quick" {
        return quick(&args[1..]);
    }
    let mask = u8::from_str_radix(&args[0], 2)?;
    let v: Vec<f64> = args[1..5]
        .iter()
        .map(|a| a.parse())
        .collect::<Result<_, _>>()?;
    let plane = Plane {
        normal: DVec3::new(v[0], v[1], v[2]),
        offset: v[3],
    };
    let patterns = inspect(Configuration(mask), plane, true)?;
    println!("{} non-positive: {patterns:?}", patterns.len());
    Ok(())
}

/// The non-positive tets of one case as patterns of their vertex kinds (S snapped, P pushed,
/// G unmoved grid point, M minimizer on the surface, C centre minimizer, X extra, N new; a
/// level per minimizer), printed in full when `verbose`.
fn inspect(
    configuration: Configuration,
    plane: Plane,
    verbose: bool,
) -> Result<Vec<String>, Box<dyn std::error::Error>> {
    let options = Options {
        threads: 1,
        ..Options::tet()
    };
    let mut pipeline = build(configuration, Some(plane), &options)?;
    pipeline.run()?;
    let world = pipeline.world_mut();
    let mesh = world.resource::<MeshOutput<4>>().0.clone();
    let mut kinds = vec![String::from("new"); mesh.vertices.len()];
    let mut codes = vec![String::from("N"); mesh.vertices.len()];
    for (id, g, s, p) in world
        .query::<(&VertexId, &GridPoint, &Sign, &Position)>()
        .iter(world)
    {
        let moved = p.0 != dcmesh::enumerate3d::domain().position(g.key);
        kinds[id.0 as usize] = format!(
            "grid {:?} {:?}{}",
            g.key.coords(),
            s,
            if moved { " moved" } else { "" }
        );
        codes[id.0 as usize] = String::from(match (s.is_zero(), moved) {
            (true, _) => "S",
            (false, true) => "P",
            _ => "G",
        });
    }
    let cells: Vec<(bevy_ecs::entity::Entity, dcmesh::components::CellKey)> = world
        .query::<(bevy_ecs::entity::Entity, &Cell)>()
        .iter(world)
        .map(|(e, c)| (e, c.key))
        .collect();
    for (id, m) in world.query::<(&VertexId, &Minimizer)>().iter(world) {
        let key = cells.iter().find(|c| c.0 == m.cell).map(|c| c.1);
        codes[id.0 as usize] = format!(
            "{}{}",
            match (m.extra, m.on_boundary) {
                (true, _) => "X",
                (false, true) => "M",
                _ => "C",
            },
            key.map_or(0, |k| k.level)
        );
        kinds[id.0 as usize] = format!(
            "{} of {:?} surface {}",
            if m.extra { "extra" } else { "minimizer" },
            key.map(|k| (k.level, k.origin)),
            m.on_boundary
        );
    }
    let mut bad = 0;
    let mut patterns = Vec::new();
    let (mut lo, mut hi) = (180.0f64, 0.0f64);
    for (e, t) in mesh.elements.iter().enumerate() {
        let p = t.map(|i| mesh.vertices[i as usize]);
        let vol = signed_measure(p);
        let a = dihedral_angles(p[0], p[1], p[2], p[3]);
        let (l, h) = a
            .iter()
            .fold((180.0f64, 0.0f64), |(l, h), &x| (l.min(x), h.max(x)));
        lo = lo.min(l);
        hi = hi.max(h);
        if vol <= 0.0 {
            let mut c: Vec<&str> = t.iter().map(|&i| codes[i as usize].as_str()).collect();
            c.sort_unstable();
            patterns.push(c.concat());
        }
        if verbose && (vol <= 0.0 || std::env::var("ALL").is_ok() && (l < 12.0 || h > 135.0)) {
            bad += 1;
            println!(
                "tet {e} {:?} volume {vol:.3e} angles {l:.2}-{h:.2}",
                mesh.regions[e]
            );
            for (i, q) in t.iter().zip(p) {
                println!(
                    "   {i}: {:.5?} dist {:+.5}  {}",
                    q,
                    plane.normal.normalize().dot(q) - plane.offset / plane.normal.length(),
                    kinds[*i as usize]
                );
            }
        }
    }
    if verbose {
        println!(
            "{} tets, {bad} listed, range {lo:.2}-{hi:.2}",
            mesh.elements.len()
        );
    }
    Ok(patterns)
}

fn quick(args: &[String]) -> Result<(), Box<dyn std::error::Error>> {
    use dcmesh::enumerate3d::{Outcome, cuts, quick_cuts, sweep, table};
    let mut all = quick_cuts();
    if args.len() == 2 {
        let (n, k): (usize, usize) = (args[0].parse()?, args[1].parse()?);
        let offsets: Vec<f64> = (0..k)
            .map(|i| -1.5 + 3.0 * i as f64 / (k.max(2) - 1) as f64 + 0.0123)
            .collect();
        all.extend(cuts(n, &offsets).into_iter().skip(1));
    }
    let options = Options {
        threads: 1,
        ..Options::tet()
    };
    let mut histogram: std::collections::BTreeMap<String, usize> = Default::default();
    for c in Configuration::classes() {
        for plane in all.iter().flatten() {
            let found = inspect(c, *plane, false)?;
            if let Ok(want) = std::env::var("FIND")
                && found.contains(&want)
            {
                println!("{want}: {:08b} {:?}", c.0, plane);
            }
            for p in found {
                *histogram.entry(p).or_default() += 1;
            }
        }
    }
    let mut sorted: Vec<_> = histogram.into_iter().collect();
    sorted.sort_by_key(|(_, n)| std::cmp::Reverse(*n));
    println!("non-positive tets by vertex kinds: {sorted:?}");
    let classes = sweep(&Configuration::classes(), &all, &options)?;
    let mut total = Outcome::default();
    for (_, o) in &classes {
        total.merge(o);
    }
    let text = table(&classes);
    let end = text.find("### Per configuration").unwrap_or(text.len());
    println!("{}", &text[..end]);
    let (lo, hi) = total.range();
    let mismatched = total
        .problems
        .iter()
        .filter(|p| !p.ends_with("is not positive"))
        .count();
    println!(
        "{} cuts, range {lo:.2}-{hi:.2}, problems {} ({mismatched} other than non-positive)",
        all.len(),
        total.problems.len()
    );
    if let Some(p) = total
        .problems
        .iter()
        .find(|p| !p.ends_with("is not positive"))
    {
        println!("first: {p}");
    }
    Ok(())
}
