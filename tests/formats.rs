//! Formats end to end: every output format read back by `dcmesh check` gives the meshing
//! report's numbers; the new inputs (`.poly`, `.ply`, `.msh` surfaces, TetGen files) mesh or
//! check; boundary groups follow the input's components; bad mesh files are clear errors.

use std::path::Path;
use std::process::{Command, Output};

use dcmesh::geometry::surface::{Surface, shapes};
use dcmesh::io::AnyMesh;
use glam::DVec3;
use serde_json::Value;

const BIN: &str = env!("CARGO_BIN_EXE_dcmesh");

fn run(args: &[&str]) -> Output {
    Command::new(BIN)
        .args(args)
        .output()
        .expect("the dcmesh binary runs")
}

fn ok(args: &[&str]) -> Output {
    let out = run(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn s(path: &Path) -> &str {
    path.to_str().unwrap()
}

/// Two unit squares far apart, as Triangle's `.poly`.
const TWO_SQUARES: &str = "# two squares\n8 2 0 0\n1 0 0\n2 1 0\n3 1 1\n4 0 1\n\
                           5 3 0\n6 4 0\n7 4 1\n8 3 1\n8 0\n1 1 2\n2 2 3\n3 3 4\n4 4 1\n\
                           5 5 6\n6 6 7\n7 7 8\n8 8 5\n0\n";

/// The output formats `dcmesh check` reads, with `--binary` or not.
const READABLE_OUTPUTS: [(&str, bool); 6] = [
    ("vtu", false),
    ("vtk", false),
    ("vtk", true),
    ("msh", false),
    ("msh", true),
    ("mesh", false),
];

#[test]
fn check_reads_back_every_format_with_the_report_numbers() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("squares.poly");
    std::fs::write(&input, TWO_SQUARES).unwrap();
    let mut meshed_keys = None;
    for (ext, binary) in READABLE_OUTPUTS {
        let output = dir.path().join(format!("squares{binary}.{ext}"));
        let report = dir.path().join("meshed.json");
        let mut args = vec![
            "tri",
            s(&input),
            "-o",
            s(&output),
            "--region",
            "both",
            "--max-level",
            "6",
            "--report",
            s(&report),
            "--quiet",
        ];
        if binary {
            args.push("--binary");
        }
        ok(&args);
        let meshed = json(&report);
        assert_eq!(meshed["valid"], true, "{}", meshed["problems"]);
        let groups: Vec<&str> = meshed["boundary_facets"]
            .as_array()
            .unwrap()
            .iter()
            .map(|g| g["name"].as_str().unwrap())
            .collect();
        assert_eq!(groups, ["interface_1", "interface_2", "box"]);

        let checked_path = dir.path().join("checked.json");
        ok(&["check", s(&output), "--report", s(&checked_path), "--quiet"]);
        let checked = json(&checked_path);
        for key in [
            "dimension",
            "vertices",
            "elements",
            "interior_elements",
            "exterior_elements",
            "angle_min_deg",
            "angle_max_deg",
            "histogram",
            "target_deg",
            "outside_target",
            "valid",
            "problems",
        ] {
            assert_eq!(checked[key], meshed[key], "{ext} {binary}: {key}");
        }
        let counts = |r: &Value| -> Vec<u64> {
            r["boundary_facets"]
                .as_array()
                .unwrap()
                .iter()
                .map(|g| g["count"].as_u64().unwrap())
                .collect()
        };
        assert_eq!(counts(&checked), counts(&meshed), "{ext}");
        let keys = |v: &Value| -> Vec<String> {
            let mut k: Vec<String> = v.as_object().unwrap().keys().cloned().collect();
            k.retain(|k| !matches!(k.as_str(), "input" | "output" | "options"));
            k.sort();
            k
        };
        assert_eq!(keys(&checked), keys(&meshed));
        meshed_keys.get_or_insert_with(|| keys(&meshed));
    }
}

#[test]
fn interfaces_follow_the_input_components() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("squares.poly");
    std::fs::write(&input, TWO_SQUARES).unwrap();
    let output = dir.path().join("squares.msh");
    ok(&[
        "tri",
        s(&input),
        "-o",
        s(&output),
        "--region",
        "both",
        "--quiet",
    ]);
    let AnyMesh::Tri(mesh) = dcmesh::io::read_mesh(&output).unwrap() else {
        panic!("expected triangles")
    };
    let (lo, hi) = mesh
        .vertices
        .iter()
        .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), &p| {
            (lo.min(p), hi.max(p))
        });
    for (facet, tag) in mesh.facets() {
        let [a, b] = [facet[0], facet[1]].map(|v| mesh.vertices[v as usize]);
        let on_box = [a, b].iter().all(|p| p.x == lo.x)
            || [a, b].iter().all(|p| p.x == hi.x)
            || [a, b].iter().all(|p| p.y == lo.y)
            || [a, b].iter().all(|p| p.y == hi.y);
        match tag {
            1 => assert!(a.x <= 1.0 + 1e-9 && b.x <= 1.0 + 1e-9, "{a} {b}"),
            2 => assert!(a.x >= 3.0 - 1e-9 && b.x >= 3.0 - 1e-9, "{a} {b}"),
            3 => assert!(on_box, "{a} {b}"),
            other => panic!("tag {other}"),
        }
    }
    // Each square's outline: the interface edges add up to its perimeter (within 1%: the
    // mesh may cut the corners by its Hausdorff distance).
    for tag in [1, 2] {
        let length: f64 = mesh
            .facets()
            .filter(|(_, t)| *t == tag)
            .map(|(f, _)| mesh.vertices[f[0] as usize].distance(mesh.vertices[f[1] as usize]))
            .sum();
        assert!((length - 4.0).abs() < 0.04, "tag {tag}: {length}");
    }
}

fn write_obj(path: &Path, surface: &Surface) {
    let mut text = String::new();
    for v in &surface.vertices {
        text += &format!("v {} {} {}\n", v.x, v.y, v.z);
    }
    for t in &surface.triangles {
        text += &format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    std::fs::write(path, text).unwrap();
}

#[test]
fn two_cubes_get_two_interfaces_and_surfaces_read_back() {
    let mut surface = shapes::cuboid(DVec3::ZERO, DVec3::ONE);
    let other = shapes::cuboid(DVec3::new(2.0, 0.0, 0.0), DVec3::new(3.0, 1.0, 1.0));
    let offset = surface.vertices.len() as u32;
    surface.vertices.extend(&other.vertices);
    surface
        .triangles
        .extend(other.triangles.iter().map(|t| t.map(|v| v + offset)));
    let mut options = dcmesh::Options::tet();
    options.region = dcmesh::RegionSelection::Both;
    options.max_level = 5;
    let result = dcmesh::tet::mesh_surface(surface.clone(), &options).unwrap();
    assert!(result.report().valid, "{:?}", result.report().problems);
    let mesh = &result.mesh;
    assert_eq!(
        mesh.boundary_groups(),
        [
            (1, "interface_1".to_owned()),
            (2, "interface_2".to_owned()),
            (3, "box".to_owned())
        ]
    );
    for (facet, tag) in mesh.facets() {
        let centre = facet
            .iter()
            .map(|&v| mesh.vertices[v as usize])
            .sum::<DVec3>()
            / 3.0;
        match tag {
            1 => assert!(centre.x < 1.5),
            2 => assert!(centre.x > 1.5),
            _ => {}
        }
    }
    // The interfaces are closed surfaces around each cube, oriented outward: area 6 and
    // volume 1 within 1% (edges and corners are approximated).
    for tag in [1, 2] {
        let (mut area, mut volume) = (0.0, 0.0);
        for (f, _) in mesh.facets().filter(|(_, t)| *t == tag) {
            let [a, b, c] = [f[0], f[1], f[2]].map(|v| mesh.vertices[v as usize]);
            area += (b - a).cross(c - a).length() / 2.0;
            volume += a.dot(b.cross(c)) / 6.0;
        }
        assert!((area - 6.0).abs() < 0.06, "{tag}: {area}");
        assert!((volume - 1.0).abs() < 0.01, "{tag}: {volume}");
    }

    // `.ply` and `.msh` surfaces as inputs: dcmesh reads its own outputs back.
    let dir = tempfile::tempdir().unwrap();
    let obj = dir.path().join("cube.obj");
    write_obj(&obj, &shapes::cuboid(DVec3::ZERO, DVec3::ONE));
    for ext in ["ply", "msh"] {
        let surface_file = dir.path().join(format!("cube.{ext}"));
        ok(&[
            "tet",
            s(&obj),
            "-o",
            s(&surface_file),
            "--max-level",
            "4",
            "--quiet",
        ]);
        let again = dir.path().join(format!("again_{ext}.vtu"));
        let report = dir.path().join("again.json");
        ok(&[
            "tet",
            s(&surface_file),
            "-o",
            s(&again),
            "--max-level",
            "4",
            "--report",
            s(&report),
            "--quiet",
        ]);
        assert_eq!(json(&report)["valid"], true);
    }
}

#[test]
fn checks_tetgen_files_and_rejects_bad_meshes() {
    let dir = tempfile::tempdir().unwrap();
    let node = dir.path().join("t.1.node");
    std::fs::write(
        &node,
        "5 3 0 0\n1 0 0 0\n2 1 0 0\n3 0 1 0\n4 0 0 1\n5 1 1 1\n",
    )
    .unwrap();
    std::fs::write(dir.path().join("t.1.ele"), "2 4 0\n1 1 2 3 4\n2 2 3 5 4\n").unwrap();
    let report = dir.path().join("r.json");
    let out = run(&["check", s(&node), "--report", s(&report)]);
    let r = json(&report);
    assert_eq!(r["elements"], 2);
    assert_eq!(r["dimension"], 3);
    // Tet 2 is negatively oriented: the check says so and exits with 2.
    assert_eq!(r["valid"], false);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stdout).contains("INVALID"));

    for (name, content, expected) in [
        (
            "bad.msh",
            "$MeshFormat\n9.9 0 8\n$EndMeshFormat\n",
            "version 9.9",
        ),
        (
            "cut.msh",
            "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Nodes\n1 2",
            "ends",
        ),
        ("bad.vtu", "<VTKFile", "not valid XML"),
        (
            "bad.vtk",
            "# vtk DataFile Version 4.2\nx\nASCII\nPOINTS 2 double\n0 0",
            "ends",
        ),
        (
            "bad.mesh",
            "MeshVersionFormatted 2\nDimension 3\nVertices\n1\n0 0 0",
            "ends",
        ),
        ("lonely.node", "1 3 0 0\n1 0 0 0\n", "lonely.ele"),
        ("mesh.xyz", "1 2 3", "unknown mesh format"),
        ("empty.msh", "", "empty"),
    ] {
        let path = dir.path().join(name);
        std::fs::write(&path, content).unwrap();
        let hist = dir.path().join("h.svg");
        let out = run(&["check", s(&path), "--histogram", s(&hist)]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{name}: {stderr}");
        assert!(stderr.contains(name.split('.').next().unwrap()), "{stderr}");
        assert!(stderr.contains(expected), "{name}: {stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
        assert!(!hist.exists());
    }
}

/// Reads `path` and, when it reads, checks the mesh.
fn read_and_check(path: &Path) {
    let options = dcmesh::check::CheckOptions::default();
    match dcmesh::io::read_mesh(path) {
        Ok(AnyMesh::Tri(m)) => drop(dcmesh::check::check(&m, &options, None)),
        Ok(AnyMesh::Tet(m)) => drop(dcmesh::check::check(&m, &options, None)),
        Err(_) => {}
    }
}

#[test]
fn cut_or_corrupted_mesh_files_are_errors_not_panics() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("squares.poly");
    std::fs::write(&input, TWO_SQUARES).unwrap();
    for (ext, binary) in READABLE_OUTPUTS {
        let output = dir.path().join(format!("good{binary}.{ext}"));
        let mut args = vec![
            "tri",
            s(&input),
            "-o",
            s(&output),
            "--max-level",
            "4",
            "--quiet",
        ];
        if binary {
            args.push("--binary");
        }
        ok(&args);
        let bytes = std::fs::read(&output).unwrap();
        let broken = dir.path().join(format!("broken.{ext}"));
        let step = (bytes.len() / 40).max(1);
        for at in (0..bytes.len()).step_by(step) {
            // Cut at `at`, then (same length) with the byte at `at` changed.
            std::fs::write(&broken, &bytes[..at]).unwrap();
            let cut = std::panic::catch_unwind(|| dcmesh::io::read_mesh(&broken));
            assert!(cut.is_ok(), "{ext} cut at {at} panicked");
            let mut flipped = bytes.clone();
            flipped[at] = if flipped[at] == b'9' { b'x' } else { b'9' };
            std::fs::write(&broken, &flipped).unwrap();
            let read = std::panic::catch_unwind(|| read_and_check(&broken));
            assert!(read.is_ok(), "{ext} with byte {at} changed panicked");
        }
    }
}
