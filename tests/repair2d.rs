//! 2D repair of messy outlines (issue 13 item 2): a self-touching ring and a ring with a
//! zero-width spike and a repeated point are repaired, meshed validly (DESIGN.md §3 items 1-4)
//! and warned about; `--no-repair` refuses them. (Two rings touching along an edge are no
//! longer repaired: they are two regions, `tests/touching2d.rs`.)

use std::path::Path;
use std::process::{Command, Output};

use dcmesh::{Options, RegionSelection, tri};

const BIN: &str = env!("CARGO_BIN_EXE_dcmesh");

/// (file name, SVG path data, area of the even-odd fill before any pinch is opened).
const CASES: [(&str, &str, f64); 2] = [
    // The outer square's top side passes twice through (5, 10): a triangular hole hangs
    // from it, touching the outer ring at that one point. 100 - 8.
    (
        "self_touching.svg",
        "M 0 0 L 10 0 L 10 10 L 5 10 L 7 6 L 3 6 L 5 10 L 0 10 Z",
        92.0,
    ),
    // A spike out to x = 16 and straight back, and (10, 0) given twice.
    (
        "spike.svg",
        "M 0 0 L 10 0 L 10 0 L 10 5 L 16 5 L 10 5 L 10 10 L 0 10 Z",
        100.0,
    ),
];

fn svg(d: &str) -> String {
    format!(r#"<svg xmlns="http://www.w3.org/2000/svg"><path fill-rule="evenodd" d="{d}"/></svg>"#)
}

fn contours(d: &str) -> Vec<dcmesh::Contour> {
    dcmesh::io::svg::read(Path::new("case.svg"), &svg(d)).expect("the SVG parses")
}

#[test]
fn the_strict_reading_refuses_every_case() {
    let strict = Options {
        repair: false,
        ..Options::tri()
    };
    for (name, d, _) in CASES {
        let error = tri::mesh_contours(&contours(d), &strict)
            .err()
            .unwrap_or_else(|| panic!("{name}: accepted without repair"));
        assert!(
            error.to_string().contains("intersects itself"),
            "{name}: {error}"
        );
    }
}

#[test]
fn repaired_cases_mesh_validly_with_the_repaired_area() {
    for (name, d, area) in CASES {
        let options = Options {
            region: RegionSelection::Both,
            ..Options::tri()
        };
        let (curve, summary) = tri::prepare_curve(&contours(d), &options).unwrap();
        let summary = summary.unwrap_or_else(|| panic!("{name}: no repair reported"));
        // A touching point is opened by a cut of a few finest cells: a tiny area.
        let cut = summary.pinches_opened as f64 * 1e-2;
        assert!(
            summary.area_after <= area + 1e-9 && summary.area_after >= area - cut,
            "{name}: {summary}, expected {area}"
        );
        let perimeter: f64 = (0..curve.segments.len() as u32)
            .map(|s| {
                let (a, b) = curve.segment(s);
                (b - a).length()
            })
            .sum();
        let diagonal = curve.diagonal();
        let result = tri::mesh_curve(curve, &options).unwrap();
        let check = result.check();
        check.assert_valid();
        // The mesh boundary stays within the Hausdorff distance h of the repaired outline, so
        // the areas differ by at most the band of width h on both sides of it. (The mesher
        // cuts sharp corners: h is not tiny on polygons, see the report.)
        let h = result.report().hausdorff_rel * diagonal;
        assert!(
            (check.measure_interior - summary.area_after).abs() <= 2.0 * h * perimeter,
            "{name}: mesh area {} vs repaired {}, hausdorff {h}",
            check.measure_interior,
            summary.area_after
        );
    }
}

fn tri_cli(dir: &Path, name: &str, d: &str, extra: &[&str]) -> Output {
    let input = dir.join(name);
    std::fs::write(&input, svg(d)).unwrap();
    Command::new(BIN)
        .arg("tri")
        .arg(&input)
        .arg("-o")
        .arg(dir.join("out.vtu"))
        .args(extra)
        .output()
        .unwrap()
}

#[test]
fn cli_warns_about_the_repair_and_no_repair_refuses() {
    for (name, d, _) in CASES {
        let dir = tempfile::tempdir().unwrap();
        let out = tri_cli(dir.path(), name, d, &[]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{name}: {stderr}");
        assert!(
            stderr.contains("warning") && stderr.contains(name) && stderr.contains("rings became"),
            "{name}: {stderr}"
        );
        assert!(stderr.contains("area"), "{name}: {stderr}");
        assert!(dir.path().join("out.vtu").exists());

        let dir = tempfile::tempdir().unwrap();
        let out = tri_cli(dir.path(), name, d, &["--no-repair"]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{name}: {stderr}");
        assert!(
            stderr.contains(name) && stderr.contains("intersects itself"),
            "{name}: {stderr}"
        );
        assert!(!dir.path().join("out.vtu").exists());
    }
}

#[test]
fn nonzero_fill_keeps_a_doubly_wound_ring() {
    // The same square traced twice: even-odd cancels it, non-zero keeps it.
    let d = "M 0 0 L 4 0 L 4 4 L 0 4 L 0 0 L 4 0 L 4 4 L 0 4 Z";
    let dir = tempfile::tempdir().unwrap();
    let out = tri_cli(dir.path(), "twice.svg", d, &[]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("twice.svg") && stderr.contains("area"),
        "{stderr}"
    );
    let out = tri_cli(dir.path(), "twice.svg", d, &["--fill", "nonzero"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("nonzero"), "{stderr}");
}
