//! `dcmesh tet` end to end, on small surface files written into temporary directories: good
//! inputs (OBJ, ASCII STL, binary STL, OFF) give a mesh and a report; bad inputs give a non-zero
//! exit, a message on stderr that names the file, no panic, and no file (nor temporary file)
//! left behind.

mod cli_support;
mod shapes3d;

use std::collections::BTreeSet;
use std::path::Path;
use std::process::Output;

use cli_support::{assert_refused, dcmesh, files_in, text};

use dcmesh::geometry::surface::{Surface, shapes};
use glam::DVec3;
use serde_json::Value;

/// Small enough to mesh in well under a second.
const LEVEL: &str = "4";

/// The good input: an icosphere with 1,280 triangles.
fn ball() -> Surface {
    shapes::icosphere(3, DVec3::ZERO, 1.0)
}

/// `dcmesh tet INPUT -o OUTPUT [extra...]`.
fn tet(input: &Path, output: &Path, extra: &[&str]) -> Output {
    dcmesh("tet", input, output, extra)
}

fn read_json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).expect("the report exists"))
        .expect("the report is JSON")
}

/// Meshes `content` saved as `name` with `--region both --max-level 4 --report`; asserts
/// success, no panic, and that exactly the input, the output and the report are left.
/// Returns the report.
fn meshes(name: &str, content: &[u8], output: &str, extra: &[&str]) -> (Value, Vec<u8>) {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join(name);
    std::fs::write(&input, content).unwrap();
    let output = dir.path().join(output);
    let report = dir.path().join("report.json");
    let mut args = vec![
        "--max-level",
        LEVEL,
        "--report",
        report.to_str().unwrap(),
        "--threads",
        "2",
    ];
    args.extend_from_slice(extra);
    let out = tet(&input, &output, &args);
    let stderr = text(&out.stderr);
    assert!(
        out.status.success(),
        "{name}: exit {:?}\nstdout: {}\nstderr: {stderr}",
        out.status,
        text(&out.stdout)
    );
    assert!(!stderr.contains("panicked"), "{name}: {stderr}");
    let mesh = std::fs::read(&output).expect("the output exists");
    assert!(!mesh.is_empty(), "{name}: empty output");
    let report_value = read_json(&report);
    let expected: BTreeSet<String> = [
        name.to_string(),
        output.file_name().unwrap().to_string_lossy().into_owned(),
        "report.json".to_string(),
    ]
    .into();
    assert_eq!(files_in(dir.path()), expected, "{name}: files left behind");
    (report_value, mesh)
}

/// The report of a valid 3D mesh of the unit ball, with the keys and the numbers that fit it.
fn assert_ball_report(name: &str, report: &Value) {
    for key in [
        "dihedral_min_deg",
        "dihedral_max_deg",
        "dihedral_histogram",
        "angle_min_deg",
        "angle_max_deg",
        "elements",
        "hausdorff_rel",
        "stages",
        "valid",
    ] {
        assert!(
            report.get(key).is_some_and(|v| !v.is_null()),
            "{name}: report has no \"{key}\": {report:#}"
        );
    }
    assert_eq!(report["dimension"], 3, "{name}");
    assert_eq!(report["valid"], true, "{name}: {:#}", report["problems"]);
    let elements = report["elements"].as_u64().unwrap();
    let vertices = report["vertices"].as_u64().unwrap();
    assert!(
        vertices > 4 && elements > vertices,
        "{name}: {elements} tets, {vertices} vertices"
    );
    let (min, max) = (
        report["dihedral_min_deg"].as_f64().unwrap(),
        report["dihedral_max_deg"].as_f64().unwrap(),
    );
    assert_eq!(Some(min), report["angle_min_deg"].as_f64(), "{name}");
    assert_eq!(Some(max), report["angle_max_deg"].as_f64(), "{name}");
    // Any tetrahedron has a dihedral angle <= 70.53° and one >= 70.53°.
    assert!(min > 0.0 && min <= 70.6, "{name}: min {min}");
    assert!((70.5..180.0).contains(&max), "{name}: max {max}");
    let histogram = report["dihedral_histogram"].as_array().unwrap();
    assert_eq!(histogram.len(), 180, "{name}");
    let angles: u64 = histogram.iter().map(|n| n.as_u64().unwrap()).sum();
    assert_eq!(angles, 6 * elements, "{name}: six dihedral angles per tet");
    let hausdorff = report["hausdorff_rel"].as_f64().unwrap();
    assert!(
        (0.0..0.05).contains(&hausdorff),
        "{name}: hausdorff_rel {hausdorff}"
    );
    let stages = report["stages"].as_array().unwrap();
    let names: Vec<&str> = stages
        .iter()
        .map(|s| {
            s["name"]
                .as_str()
                .expect("stage entries are {\"name\", \"seconds\"}")
        })
        .collect();
    assert_eq!(names, dcmesh::Stage::ALL.map(dcmesh::Stage::name), "{name}");
    assert!(stages.iter().all(|s| s["seconds"].as_f64().unwrap() >= 0.0));
    // Each entry also has the runs, the process CPU time and the peak memory so far, which
    // only grows from stage to stage.
    for s in stages {
        assert!(s["runs"].as_u64().unwrap() >= 1, "{name}: {s}");
        assert!(s["cpu_seconds"].as_f64().unwrap() >= 0.0, "{name}: {s}");
    }
    if cfg!(target_os = "linux") {
        let peaks: Vec<u64> = stages
            .iter()
            .map(|s| s["peak_bytes"].as_u64().unwrap())
            .collect();
        assert!(peaks[0] > 0, "{name}: {peaks:?}");
        assert!(peaks.windows(2).all(|w| w[0] <= w[1]), "{name}: {peaks:?}");
    }
}

#[test]
fn meshes_an_obj_into_a_vtu() {
    let obj = shapes3d::to_obj(&ball());
    let (report, vtu) = meshes("ball.obj", obj.as_bytes(), "ball.vtu", &[]);
    assert_ball_report("ball.obj", &report);
    let vtu = text(&vtu);
    assert!(vtu.contains("<VTKFile") && vtu.contains("UnstructuredGrid"));
    assert!(vtu.trim_end().ends_with("</VTKFile>"));
    // The default region is the interior.
    assert_eq!(report["exterior_elements"], 0);
    assert_eq!(report["interior_elements"], report["elements"]);
    assert_eq!(report["options"]["region"], "interior");
}

#[test]
fn the_same_solid_as_stl_and_off_gives_the_same_mesh() {
    let surface = ball();
    let elements = |name: &str, content: &[u8]| {
        let (report, _) = meshes(name, content, "out.msh", &["--quiet"]);
        assert_ball_report(name, &report);
        report["elements"].as_u64().unwrap()
    };
    let obj = elements("ball.obj", shapes3d::to_obj(&surface).as_bytes());
    let stl = elements("ball.stl", shapes3d::to_ascii_stl(&surface).as_bytes());
    let off = elements("ball.off", shapes3d::to_off(&surface).as_bytes());
    let binary = elements("binary.stl", &shapes3d::to_binary_stl(&surface, None));
    // The text formats carry the same f64 coordinates; binary STL rounds them to f32, which
    // may change the mesh a little but not its size much.
    assert_eq!(obj, stl, "OBJ and ASCII STL");
    assert_eq!(obj, off, "OBJ and OFF");
    assert!(
        binary.abs_diff(obj) * 20 <= obj,
        "binary STL {binary} vs OBJ {obj}"
    );
}

#[test]
fn region_both_tags_interior_and_exterior_in_the_msh() {
    let obj = shapes3d::to_obj(&ball());
    let (report, msh) = meshes(
        "ball.obj",
        obj.as_bytes(),
        "ball.msh",
        &["--region", "both"],
    );
    assert_ball_report("ball.obj", &report);
    assert!(report["interior_elements"].as_u64().unwrap() > 0);
    assert!(report["exterior_elements"].as_u64().unwrap() > 0);
    assert_eq!(report["options"]["region"], "both");
    let msh = text(&msh);
    let mut lines = msh.lines();
    assert_eq!(lines.next(), Some("$MeshFormat"));
    assert!(lines.next().unwrap().starts_with("4.1 "));
    let names: Vec<&str> = msh
        .lines()
        .skip_while(|l| *l != "$PhysicalNames")
        .skip(1)
        .take_while(|l| *l != "$EndPhysicalNames")
        .collect();
    assert_eq!(
        names,
        [
            "4",
            "2 1 \"interface\"",
            "2 2 \"box\"",
            "3 1 \"interior\"",
            "3 2 \"exterior\""
        ],
        "$PhysicalNames of\n{}",
        &msh[..msh.len().min(600)]
    );
    // Element type 4 (4-node tetrahedron) in the element blocks.
    assert!(msh.contains("$Elements") && msh.contains("$Nodes"));
    let elements_section: Vec<&str> = msh
        .lines()
        .skip_while(|l| *l != "$Elements")
        .skip(2)
        .take_while(|l| *l != "$EndElements")
        .filter(|l| l.split_whitespace().count() == 4 && l.split_whitespace().nth(2) == Some("4"))
        .collect();
    // Block headers "3 tag 4 count": one per region, tags 1 and 2.
    let tags: BTreeSet<&str> = elements_section
        .iter()
        .filter(|l| l.starts_with("3 "))
        .map(|l| l.split_whitespace().nth(1).unwrap())
        .collect();
    assert_eq!(
        tags,
        ["1", "2"].into(),
        "element blocks {elements_section:?}"
    );
}

// ---------------------------------------------------------------------------------------
// Bad inputs
// ---------------------------------------------------------------------------------------

/// Runs `dcmesh tet` on `name` holding `content` (a missing file when `None`) in a fresh
/// directory, with an output and a report path; asserts a non-zero exit code (not a signal,
/// not a panic's 101), a message on stderr naming the file, no "panicked", and that nothing but
/// the input is left (no output, no report, no temporary file). Returns stderr.
fn rejects(name: &str, content: Option<&[u8]>) -> String {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join(name);
    if let Some(content) = content {
        std::fs::write(&input, content).unwrap();
    }
    let before = files_in(dir.path());
    let output = dir.path().join("out.vtu");
    let report = dir.path().join("report.json");
    let out = tet(
        &input,
        &output,
        &[
            "--max-level",
            LEVEL,
            "--region",
            "both",
            "--report",
            report.to_str().unwrap(),
        ],
    );
    assert_refused(name, name, &out, dir.path(), &before)
}

/// A unit cube with its top face (two triangles) missing.
fn open_cube() -> Surface {
    let mut cube = shapes::cuboid(DVec3::ZERO, DVec3::ONE);
    cube.triangles.drain(2..4);
    cube
}

/// Two tetrahedra sharing one edge (0-1): the edge is in four triangles.
fn two_tets_on_an_edge() -> Surface {
    let vertices = vec![
        DVec3::new(0.0, 0.0, 0.0),
        DVec3::new(0.0, 0.0, 1.0),
        DVec3::new(1.0, 0.0, 0.5),
        DVec3::new(0.0, 1.0, 0.5),
        DVec3::new(-1.0, 0.0, 0.5),
        DVec3::new(0.0, -1.0, 0.5),
    ];
    // Outward faces of tetrahedron (a, b, c, d) with positive orientation.
    let tet = |[a, b, c, d]: [u32; 4]| [[a, c, b], [a, b, d], [a, d, c], [b, c, d]];
    let mut triangles: Vec<[u32; 3]> = Vec::new();
    for t in [[0, 1, 2, 3], [0, 1, 4, 5]] {
        let [a, b, c, d] = t.map(|v: u32| vertices[v as usize]);
        let positive = (b - a).dot((c - a).cross(d - a)) > 0.0;
        triangles.extend(tet(if positive {
            t
        } else {
            [t[0], t[1], t[3], t[2]]
        }));
    }
    Surface::new(vertices, triangles)
}

#[test]
fn rejects_an_open_surface() {
    let cube = open_cube();
    for (name, content) in [
        ("open.obj", shapes3d::to_obj(&cube)),
        ("open.stl", shapes3d::to_ascii_stl(&cube)),
        ("open.off", shapes3d::to_off(&cube)),
    ] {
        let message = rejects(name, Some(content.as_bytes()));
        assert!(message.contains("open"), "{name}: {message}");
    }
}

#[test]
fn rejects_a_non_manifold_surface() {
    let tets = two_tets_on_an_edge();
    for (name, content) in [
        ("bowtie.obj", shapes3d::to_obj(&tets)),
        ("bowtie.off", shapes3d::to_off(&tets)),
    ] {
        let message = rejects(name, Some(content.as_bytes()));
        assert!(message.contains("non-manifold"), "{name}: {message}");
    }
}

#[test]
fn rejects_an_empty_file() {
    for name in ["empty.obj", "empty.stl", "empty.off"] {
        rejects(name, Some(b""));
    }
    // Text without a single triangle.
    rejects(
        "vertices.obj",
        Some(b"# only vertices\nv 0 0 0\nv 1 0 0\nv 0 1 0\n"),
    );
}

#[test]
fn rejects_a_nan_vertex() {
    // The first vertex of the closed ball replaced by `v nan 0 0`.
    let obj = shapes3d::to_obj(&ball());
    let first = obj.find("\nv ").unwrap() + 1;
    let end = first + obj[first..].find('\n').unwrap();
    let obj = format!("{}v nan 0 0{}", &obj[..first], &obj[end..]);
    assert_eq!(
        obj.lines().count(),
        shapes3d::to_obj(&ball()).lines().count()
    );
    let message = rejects("nan.obj", Some(obj.as_bytes()));
    assert!(
        message.contains("non-finite") || message.contains("NaN"),
        "{message}"
    );
    let tetrahedron = "v nan 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";
    rejects("nan4.obj", Some(tetrahedron.as_bytes()));
    let off = "OFF\n4 4 0\nnan 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";
    rejects("nan.off", Some(off.as_bytes()));
    // In STL the NaN corner is a vertex of its own: the message may be about either.
    let stl = shapes3d::to_ascii_stl(&ball());
    let first = stl.find("vertex ").unwrap();
    let end = first + stl[first..].find('\n').unwrap();
    let stl = format!("{}vertex nan 0 0{}", &stl[..first], &stl[end..]);
    rejects("nan.stl", Some(stl.as_bytes()));
}

#[test]
fn rejects_a_missing_file() {
    rejects("missing.obj", None);
    rejects("missing.stl", None);
}

#[test]
fn rejects_a_binary_stl_with_a_wrong_triangle_count() {
    let surface = ball();
    let n = surface.triangles.len() as u32;
    for announced in [n + 1, n - 1, 0, u32::MAX] {
        let bytes = shapes3d::to_binary_stl(&surface, Some(announced));
        let message = rejects("count.stl", Some(&bytes));
        assert!(
            message.contains("triangle"),
            "announced {announced}: {message}"
        );
    }
    // Shorter than a header.
    rejects("short.stl", Some(&[0u8; 40]));
}

/// Two closed spheres that overlap (input that intersects itself, as CAD exports often are):
/// refused before meshing with a clear message naming `--inside winding`, and no output.
#[test]
fn rejects_overlapping_spheres_without_output() {
    let both = shapes3d::union([
        shapes::icosphere(3, DVec3::ZERO, 1.0),
        shapes::icosphere(3, DVec3::new(1.2, 0.0, 0.0), 1.0),
    ]);
    let message = rejects("overlap.obj", Some(shapes3d::to_obj(&both).as_bytes()));
    assert!(
        message.contains("intersects itself") && message.contains("--inside winding"),
        "{message}"
    );
}
