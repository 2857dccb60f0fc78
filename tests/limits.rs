//! Size limits end to end (issue 13 item 1): runs too large for the memory are refused with
//! the `--max-elements` message and the estimate, under an address-space limit
//! (`ulimit -v`), with no abort, no backtrace and no output file.

use std::path::Path;
use std::process::{Command, Output};

use glam::DVec3;

const BIN: &str = env!("CARGO_BIN_EXE_dcmesh");

const CIRCLE: &str =
    r#"<svg xmlns="http://www.w3.org/2000/svg"><circle cx="50" cy="50" r="40"/></svg>"#;

fn sphere_obj(path: &Path) {
    let s = dcmesh::geometry::surface::shapes::icosphere(3, DVec3::ZERO, 1.0);
    let mut text = String::new();
    for v in &s.vertices {
        text += &format!("v {} {} {}\n", v.x, v.y, v.z);
    }
    for t in &s.triangles {
        text += &format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    std::fs::write(path, text).unwrap();
}

/// Runs the binary with `args` under `ulimit -v` of 4 GiB.
fn run_limited(args: &[&str]) -> Output {
    Command::new("sh")
        .arg("-c")
        .arg(r#"ulimit -v 4194304 && exec "$@""#)
        .arg("sh")
        .arg(BIN)
        .args(args)
        .output()
        .expect("sh runs")
}

/// Asserts a clean refusal naming `--max-elements` and an estimate, and no output.
fn assert_refused(out: &Output, input: &str, output: &Path) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(
        out.status.code(),
        Some(1),
        "exit {:?}: {stderr}",
        out.status
    );
    assert!(stderr.contains("--max-elements"), "{stderr}");
    assert!(
        stderr.contains(input),
        "the message names the input: {stderr}"
    );
    assert!(stderr.contains("would make about"), "{stderr}");
    for bad in ["panicked", "memory allocation", "backtrace", "abort"] {
        assert!(!stderr.contains(bad), "{bad}: {stderr}");
    }
    assert_eq!(stderr.lines().count(), 1, "one line: {stderr}");
    assert!(!output.exists());
}

#[test]
fn deep_min_level_in_2d_is_refused_under_ulimit() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("circle.svg");
    std::fs::write(&input, CIRCLE).unwrap();
    let output = dir.path().join("out.vtu");
    let args = [
        "tri",
        input.to_str().unwrap(),
        "-o",
        output.to_str().unwrap(),
        "--min-level",
        "14",
        "--max-level",
        "18",
    ];
    assert_refused(&run_limited(&args), "circle.svg", &output);
}

#[test]
fn deep_levels_in_3d_are_refused_under_ulimit() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("sphere.obj");
    sphere_obj(&input);
    let output = dir.path().join("out.vtu");
    let (i, o) = (input.to_str().unwrap(), output.to_str().unwrap());
    let min_level = ["tet", i, "-o", o, "--min-level", "9", "--max-level", "10"];
    assert_refused(&run_limited(&min_level), "sphere.obj", &output);
    // A deep max-level is stopped inside refinement, before the level that passes the limit.
    let max_level = [
        "tet",
        i,
        "-o",
        o,
        "--max-level",
        "11",
        "--tolerance",
        "1e-6",
    ];
    let out = run_limited(&max_level);
    assert_refused(&out, "sphere.obj", &output);
    assert!(String::from_utf8_lossy(&out.stderr).contains("refining the tree"));
}

#[test]
fn an_explicit_limit_refuses_an_ordinary_run() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("circle.svg");
    std::fs::write(&input, CIRCLE).unwrap();
    let output = dir.path().join("out.vtu");
    let (i, o) = (input.to_str().unwrap(), output.to_str().unwrap());
    // min-level 5 alone is 1024 leaves, about 4096 triangles.
    let out = run_limited(&[
        "tri",
        i,
        "-o",
        o,
        "--min-level",
        "5",
        "--max-elements",
        "1000",
    ]);
    assert_refused(&out, "circle.svg", &output);
    let out = run_limited(&["tri", i, "-o", o, "--max-elements", "0"]);
    assert_eq!(out.status.code(), Some(1));
    // The same run with room meshes.
    let out = run_limited(&["tri", i, "-o", o, "--min-level", "5"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(output.exists());
}

#[test]
fn a_failed_allocation_is_a_clean_message() {
    // An explicit limit far above what 300 MB of address space holds: the allocator's
    // fallback message, not Rust's abort.
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("circle.svg");
    std::fs::write(&input, CIRCLE).unwrap();
    let output = dir.path().join("out.vtu");
    let out = Command::new("sh")
        .arg("-c")
        .arg(r#"ulimit -v 300000 && exec "$@""#)
        .arg("sh")
        .arg(BIN)
        .args([
            "tri",
            input.to_str().unwrap(),
            "-o",
            output.to_str().unwrap(),
        ])
        .args([
            "--min-level",
            "10",
            "--max-elements",
            "100000000",
            "--threads",
            "1",
        ])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{:?}: {stderr}", out.status);
    assert!(
        stderr.contains("out of memory") && stderr.contains("--max-elements"),
        "{stderr}"
    );
    assert!(
        !stderr.contains("memory allocation of") && !stderr.contains("panicked"),
        "{stderr}"
    );
    assert!(!output.exists());
}
