//! The `dcmesh` binary end to end, on small files written into temporary directories:
//! good inputs give a mesh and a report; bad inputs give a non-zero exit, a message on stderr
//! that names the file, no panic, and no file left behind.

mod cli_support;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Output;

use cli_support::{assert_refused, dcmesh, files_in, text};

use serde_json::Value;

/// A disc of radius 40 with a hole of radius 15, as elliptical arcs (the reader turns them into
/// cubic Béziers). The y axis is flipped on reading; the shape does not care.
const DISC_WITH_HOLE: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<svg xmlns="http://www.w3.org/2000/svg" width="100" height="100" viewBox="0 0 100 100">
  <path id="disc" fill-rule="evenodd"
        d="M 90 50 A 40 40 0 1 0 10 50 A 40 40 0 1 0 90 50 Z
           M 65 50 A 15 15 0 1 1 35 50 A 15 15 0 1 1 65 50 Z"/>
</svg>
"#;

/// `dcmesh tri INPUT -o OUTPUT [extra...]`.
fn tri(input: &Path, output: &Path, extra: &[&str]) -> Output {
    dcmesh("tri", input, output, extra)
}

#[test]
fn meshes_an_svg_and_writes_the_report() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("disc.svg");
    std::fs::write(&input, DISC_WITH_HOLE).unwrap();
    let output = dir.path().join("disc.vtu");
    let report_path = dir.path().join("report.json");
    let report_arg = report_path.to_str().unwrap();
    let out = tri(
        &input,
        &output,
        &["--region", "both", "--report", report_arg, "--threads", "2"],
    );
    assert!(
        out.status.success(),
        "exit {:?}\nstdout: {}\nstderr: {}",
        out.status,
        text(&out.stdout),
        text(&out.stderr)
    );
    assert!(!text(&out.stderr).contains("panicked"));
    let vtu = std::fs::read_to_string(&output).expect("the .vtu exists");
    assert!(vtu.contains("<VTKFile") && vtu.contains("UnstructuredGrid"));
    assert!(vtu.trim_end().ends_with("</VTKFile>"));

    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(&report_path).unwrap()).unwrap();
    for key in [
        "vertices",
        "elements",
        "angle_min_deg",
        "angle_max_deg",
        "histogram",
        "hausdorff_rel",
        "stages",
    ] {
        assert!(
            report.get(key).is_some(),
            "report has no \"{key}\": {report:#}"
        );
    }
    let vertices = report["vertices"].as_u64().unwrap();
    let elements = report["elements"].as_u64().unwrap();
    assert!(vertices > 3 && elements > vertices);
    assert_eq!(report["dimension"], 2);
    assert_eq!(report["valid"], true);
    assert!(report["interior_elements"].as_u64().unwrap() > 0);
    assert!(report["exterior_elements"].as_u64().unwrap() > 0);
    let (min, max) = (
        report["angle_min_deg"].as_f64().unwrap(),
        report["angle_max_deg"].as_f64().unwrap(),
    );
    assert!(min > 0.0 && min <= 60.0, "{min}");
    assert!((60.0..180.0).contains(&max), "{max}");
    let histogram = report["histogram"].as_array().unwrap();
    assert_eq!(histogram.len(), 180);
    let angles: u64 = histogram.iter().map(|n| n.as_u64().unwrap()).sum();
    assert_eq!(angles, 3 * elements);
    let hausdorff = report["hausdorff_rel"].as_f64().unwrap();
    assert!(
        (0.0..5e-3).contains(&hausdorff),
        "hausdorff_rel {hausdorff}"
    );
    // Stage entries are {"name": stage name, "seconds": s}, in pipeline order.
    let stages = report["stages"].as_array().unwrap();
    let names: Vec<&str> = stages
        .iter()
        .map(|s| s["name"].as_str().expect("stage name"))
        .collect();
    assert_eq!(names, dcmesh::Stage::ALL.map(dcmesh::Stage::name));
    for stage in stages {
        assert!(stage["seconds"].as_f64().unwrap() >= 0.0);
    }
    assert!(report["total_seconds"].as_f64().unwrap() >= 0.0);
    assert_eq!(report["options"]["region"], "both");
    // Nothing but the input, the mesh and the report.
    assert_eq!(
        files_in(dir.path()),
        ["disc.svg", "disc.vtu", "report.json"]
            .map(String::from)
            .into()
    );
}

#[test]
fn writes_every_output_format() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("disc.svg");
    std::fs::write(&input, DISC_WITH_HOLE).unwrap();
    let mut expected = BTreeSet::from(["disc.svg".to_string()]);
    for ext in ["vtu", "msh", "mesh", "obj", "ply"] {
        let output = dir.path().join(format!("disc.{ext}"));
        let out = tri(&input, &output, &["--quiet", "--region", "both"]);
        assert!(out.status.success(), "{ext}: {}", text(&out.stderr));
        assert!(
            out.stdout.is_empty(),
            "--quiet printed {}",
            text(&out.stdout)
        );
        let bytes = std::fs::read(&output).unwrap();
        assert!(!bytes.is_empty(), "{ext} is empty");
        expected.insert(format!("disc.{ext}"));
    }
    let msh = std::fs::read_to_string(dir.path().join("disc.msh")).unwrap();
    let mut lines = msh.lines();
    assert_eq!(lines.next(), Some("$MeshFormat"));
    assert!(lines.next().unwrap().starts_with("4.1 "));
    assert!(msh.contains("$Nodes") && msh.contains("$Elements"));
    let medit = std::fs::read_to_string(dir.path().join("disc.mesh")).unwrap();
    assert!(medit.starts_with("MeshVersionFormatted"));
    assert!(medit.contains("Triangles"));
    let ply = std::fs::read(dir.path().join("disc.ply")).unwrap();
    assert!(ply.starts_with(b"ply"));
    assert_eq!(files_in(dir.path()), expected);
}

#[test]
fn options_change_the_mesh() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("disc.svg");
    std::fs::write(&input, DISC_WITH_HOLE).unwrap();
    let elements = |name: &str, extra: &[&str]| {
        let output = dir.path().join(format!("{name}.msh"));
        let report = dir.path().join(format!("{name}.json"));
        let mut args = vec!["--report", report.to_str().unwrap(), "--quiet"];
        args.extend_from_slice(extra);
        let out = tri(&input, &output, &args);
        assert!(out.status.success(), "{name}: {}", text(&out.stderr));
        let report: Value =
            serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
        assert_eq!(report["valid"], true, "{name}");
        report
    };
    let interior = elements("interior", &[]);
    let exterior = elements("exterior", &["--region", "exterior"]);
    let both = elements("both", &["--region", "both"]);
    let n = |r: &Value, key: &str| r[key].as_u64().unwrap();
    assert_eq!(n(&interior, "exterior_elements"), 0);
    assert_eq!(n(&exterior, "interior_elements"), 0);
    assert_eq!(
        n(&both, "elements"),
        n(&interior, "elements") + n(&exterior, "elements")
    );
    let fine = elements("fine", &["--tolerance", "2e-4", "--max-level", "12"]);
    assert!(n(&fine, "elements") > n(&interior, "elements"));
    assert!(fine["hausdorff_rel"].as_f64() < interior["hausdorff_rel"].as_f64());
    let raw = elements("raw", &["--no-quality", "--threads", "1"]);
    assert!(raw["quality_stage"].is_null());
    assert_eq!(raw["options"]["threads"], 1);
    assert_eq!(raw["options"]["quality"], false);
}

#[test]
fn no_extra_minimizers_flag() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("disc.svg");
    std::fs::write(&input, DISC_WITH_HOLE).unwrap();
    let output = dir.path().join("disc.vtu");
    let report = dir.path().join("report.json");
    let out = tri(
        &input,
        &output,
        &[
            "--no-extra-minimizers",
            "--region",
            "both",
            "--report",
            report.to_str().unwrap(),
        ],
    );
    let stderr = text(&out.stderr);
    assert!(!stderr.contains("panicked"), "panicked: {stderr}");
    assert!(out.status.success(), "{stderr}");
    let report: Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(report["valid"], true);
    assert_eq!(report["options"]["extra_minimizers"], false);
}

/// Runs `dcmesh tri` on `name` holding `content` (or on a missing file when `None`) in a fresh
/// directory; asserts a non-zero exit, a message naming the input's file name, no panic, and
/// that nothing but the input is left in the directory. Returns stderr.
fn rejects(name: &str, content: Option<&[u8]>, output: &str) -> String {
    rejects_with(name, content, output, &["--region", "both"], name)
}

/// [`rejects`] with extra arguments and the text the message must contain.
fn rejects_with(
    name: &str,
    content: Option<&[u8]>,
    output: &str,
    extra: &[&str],
    named: &str,
) -> String {
    let dir = tempfile::tempdir().unwrap();
    let input: PathBuf = dir.path().join(name);
    if let Some(content) = content {
        std::fs::write(&input, content).unwrap();
    }
    let before = files_in(dir.path());
    let output = dir.path().join(output);
    let report = dir.path().join("report.json");
    let mut args = vec!["--report", report.to_str().unwrap()];
    args.extend_from_slice(extra);
    let out = tri(&input, &output, &args);
    assert_refused(name, named, &out, dir.path(), &before)
}

#[test]
fn rejects_an_empty_file() {
    rejects("empty.svg", Some(b""), "out.vtu");
    rejects("empty.geojson", Some(b""), "out.vtu");
}

#[test]
fn rejects_broken_xml() {
    let message = rejects(
        "broken.svg",
        Some(br#"<svg xmlns="http://www.w3.org/2000/svg"><path d="M 0 0 L 10 0 L 10 10 Z"</svg"#),
        "out.vtu",
    );
    assert!(message.contains("XML"), "{message}");
}

#[test]
fn rejects_an_svg_without_outline() {
    let message = rejects(
        "nothing.svg",
        Some(
            br#"<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 10 10"><g><text x="1" y="1">no path</text></g></svg>"#,
        ),
        "out.vtu",
    );
    assert!(message.contains("no closed outline"), "{message}");
}

#[test]
fn rejects_a_geojson_ring_that_is_not_closed() {
    let message = rejects(
        "open.geojson",
        Some(br#"{"type": "Polygon", "coordinates": [[[0, 0], [4, 0], [4, 3], [0, 3]]]}"#),
        "out.vtu",
    );
    assert!(message.contains("not closed"), "{message}");
}

#[test]
fn rejects_a_self_intersecting_ring_without_repair() {
    let strict = |name: &str, content: &[u8], output: &str| {
        rejects_with(name, Some(content), output, &["--no-repair"], name)
    };
    // Lobes of different sizes, so that the signed area is not zero.
    let bow_tie = br#"{"type": "Feature", "properties": {}, "geometry":
        {"type": "Polygon", "coordinates": [[[0, 0], [6, 6], [6, 0], [0, 4], [0, 0]]]}}"#;
    let message = strict("bowtie.geojson", bow_tie, "out.vtu");
    assert!(message.contains("intersects itself"), "{message}");
    // A symmetric bow tie encloses no signed area: rejected as well (as degenerate).
    let symmetric =
        br#"{"type": "Polygon", "coordinates": [[[0, 0], [4, 4], [4, 0], [0, 4], [0, 0]]]}"#;
    strict("symmetric.geojson", symmetric, "out.vtu");
    let svg =
        br#"<svg xmlns="http://www.w3.org/2000/svg"><path d="M 0 0 L 4 4 L 4 0 L 0 4 Z"/></svg>"#;
    strict("bowtie.svg", svg, "out.msh");
}

#[test]
fn rejects_non_finite_coordinates() {
    let svg =
        br#"<svg xmlns="http://www.w3.org/2000/svg"><path d="M 0 0 L NaN 0 L 10 10 Z"/></svg>"#;
    rejects("nan.svg", Some(svg), "out.vtu");
    let svg = br#"<svg xmlns="http://www.w3.org/2000/svg"><circle cx="5" cy="5" r="1e999"/></svg>"#;
    rejects("huge.svg", Some(svg), "out.vtu");
    let geojson = br#"{"type": "Polygon", "coordinates": [[[0, 0], [1e999, 0], [1, 1], [0, 0]]]}"#;
    rejects("huge.geojson", Some(geojson), "out.vtu");
}

#[test]
fn rejects_a_missing_file() {
    rejects("missing.svg", None, "out.vtu");
}

#[test]
fn rejects_unknown_extensions() {
    let message = rejects("disc.txt", Some(DISC_WITH_HOLE.as_bytes()), "out.vtu");
    assert!(message.contains(".txt"), "{message}");
    // An output format it cannot write, named in the message.
    let message = rejects_with(
        "disc.svg",
        Some(DISC_WITH_HOLE.as_bytes()),
        "out.xyz",
        &[],
        "out.xyz",
    );
    assert!(message.contains("unknown output format"), "{message}");
}

#[test]
fn rejects_bad_options() {
    let disc = Some(DISC_WITH_HOLE.as_bytes());
    rejects_with(
        "disc.svg",
        disc,
        "out.vtu",
        &["--tolerance", "2"],
        "tolerance",
    );
    rejects_with(
        "disc.svg",
        disc,
        "out.vtu",
        &["--tolerance", "NaN"],
        "tolerance",
    );
    rejects_with(
        "disc.svg",
        disc,
        "out.vtu",
        &["--max-level", "200"],
        "max-level",
    );
    rejects_with(
        "disc.svg",
        disc,
        "out.vtu",
        &["--min-level", "9", "--max-level", "5"],
        "min-level",
    );
    rejects_with(
        "disc.svg",
        disc,
        "out.vtu",
        &["--region", "sideways"],
        "sideways",
    );
}
