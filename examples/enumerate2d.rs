//! The dense 2D enumeration: every quadtree configuration of [`dcmesh::enumerate2d`] cut by
//! lines over `NORMALS` directions and `OFFSETS` positions, meshed by the real stages; prints
//! the table of worst triangles per configuration and rule and writes it into
//! `docs/guarantee-2d.md` (between the table markers) when `--write` is given.
//!
//! `enumerate2d [normals] [offsets] [--write]` (defaults 72 x 12, the table in the docs).

use dcmesh::enumerate2d::{configurations, sweep};

const BEGIN: &str = "<!-- enumerate2d table begin -->";
const END: &str = "<!-- enumerate2d table end -->";

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let write = args.iter().any(|a| a == "--write");
    let numbers: Vec<usize> = args.iter().filter_map(|a| a.parse().ok()).collect();
    let normals = numbers.first().copied().unwrap_or(72);
    let offsets = numbers.get(1).copied().unwrap_or(12);
    if let Ok(what) = std::env::var("EXPLAIN") {
        // EXPLAIN="configuration index,normal,offset": describe that one cut's worst triangles.
        let v: Vec<f64> = what.split(',').map(|x| x.parse().unwrap()).collect();
        let config = configurations()[v[0] as usize];
        let cut = dcmesh::enumerate2d::Cut {
            normal_deg: v[1],
            offset: v[2],
        };
        let mut text = String::new();
        let outcome = dcmesh::enumerate2d::run_cut_with(
            &config,
            cut,
            &dcmesh::enumerate2d::construction_options(),
            Some(&mut text),
        );
        println!("{}: {:?}\n{text}", config.label(), outcome.problems);
        return;
    }
    let start = std::time::Instant::now();
    let table = sweep(&configurations(), normals, offsets);
    let (lo, hi) = table.range();
    let mut text = table.markdown();
    text += &format!(
        "\n{} cuts ({normals} normals x {offsets} offsets per configuration): worst {lo:.2}° / {hi:.2}°, {} invalid or repaired meshes.\n",
        table.cuts,
        table.failures.len()
    );
    for (config, cut, what) in table.failures.iter().take(20) {
        text += &format!("- {config}, cut {cut:?}: {what}\n");
    }
    if std::env::var_os("LIST").is_some() {
        // LIST=1: every cut whose worst triangle of a rule leaves the bound.
        for (config, cut, rule, lo, hi) in &table.outside {
            println!(
                "outside | {config} | {} | {lo:.2} | {hi:.2} | {:.4} | {:+.4}",
                rule.name(),
                cut.normal_deg,
                cut.offset
            );
        }
    }
    text += &format!(
        "{} (configuration, cut, rule) triples outside ({}°, {}°).\n",
        table.outside.len(),
        dcmesh::enumerate2d::BOUND.0,
        dcmesh::enumerate2d::BOUND.1
    );
    println!("{text}");
    eprintln!("{:.1} s", start.elapsed().as_secs_f64());
    if write {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/guarantee-2d.md");
        let doc = std::fs::read_to_string(&path).expect("docs/guarantee-2d.md exists");
        let (Some(a), Some(b)) = (doc.find(BEGIN), doc.find(END)) else {
            panic!("docs/guarantee-2d.md has no table markers");
        };
        let doc = format!("{}{BEGIN}\n{text}{}", &doc[..a], &doc[b..]);
        std::fs::write(&path, doc).expect("docs/guarantee-2d.md is writable");
    }
}
