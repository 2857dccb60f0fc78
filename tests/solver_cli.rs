//! What a solver needs of `dcmesh` (issue 11): size control (`--max-size`, `--min-size`,
//! `--box`), nested materials (`--regions nested`) and feedback (warnings, `--strict`,
//! progress lines, wall and stage times). Inputs are written into temporary directories; every
//! mesh is read back from the file the binary wrote.

mod cli_support;
mod shapes3d;

use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use cli_support::{BIN, dcmesh, text};
use glam::DVec3;
use serde_json::Value;

/// Runs and asserts a zero exit with no panic.
fn succeeds(mode: &str, input: &Path, output: &Path, extra: &[&str]) -> Output {
    let out = dcmesh(mode, input, output, extra);
    assert!(
        out.status.success(),
        "{extra:?}: exit {:?}\nstdout: {}\nstderr: {}",
        out.status,
        text(&out.stdout),
        text(&out.stderr)
    );
    assert!(!text(&out.stderr).contains("panicked"));
    out
}

fn read_json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).expect("the report exists"))
        .expect("the report is JSON")
}

/// A polygon with `n` corners on the circle of radius `r` around `c`, as a GeoJSON ring.
fn circle_ring(c: [f64; 2], r: f64, n: usize) -> Vec<[f64; 2]> {
    let mut ring: Vec<[f64; 2]> = (0..n)
        .map(|i| {
            let a = 2.0 * PI * i as f64 / n as f64;
            [c[0] + r * a.cos(), c[1] + r * a.sin()]
        })
        .collect();
    ring.push(ring[0]);
    ring
}

/// Writes GeoJSON polygons (one ring each) to `dir/name`.
fn geojson(dir: &Path, name: &str, rings: &[Vec<[f64; 2]>]) -> PathBuf {
    let polygons: Vec<Value> = rings
        .iter()
        .map(|ring| serde_json::json!({"type": "Polygon", "coordinates": [ring]}))
        .collect();
    let doc = serde_json::json!({
        "type": "GeometryCollection",
        "geometries": polygons,
    });
    let path = dir.join(name);
    std::fs::write(&path, doc.to_string()).unwrap();
    path
}

/// A unit disc as a 64-gon.
fn disc(dir: &Path) -> PathBuf {
    geojson(dir, "disc.geojson", &[circle_ring([0.0, 0.0], 1.0, 64)])
}

/// An OBJ of `surface` in `dir`.
fn obj(dir: &Path, name: &str, surface: &dcmesh::geometry::surface::Surface) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, shapes3d::to_obj(surface)).unwrap();
    path
}

/// Vertices and elements (0-based, with their reference tag) of a Medit `.mesh` file; the
/// boundary facets are skipped.
struct Medit {
    vertices: Vec<DVec3>,
    elements: Vec<(Vec<usize>, u32)>,
}

fn read_medit(path: &Path) -> Medit {
    let text = std::fs::read_to_string(path).expect("the .mesh exists");
    let mut tokens = text.split_whitespace();
    let mut out = Medit {
        vertices: Vec::new(),
        elements: Vec::new(),
    };
    let number = |t: &mut std::str::SplitWhitespace| -> f64 { t.next().unwrap().parse().unwrap() };
    let mut dimension = 3;
    while let Some(word) = tokens.next() {
        let corners = match word {
            "Dimension" => {
                dimension = number(&mut tokens) as usize;
                continue;
            }
            "Vertices" => 0,
            "Triangles" => 3,
            "Tetrahedra" => 4,
            _ => continue,
        };
        let count = number(&mut tokens) as usize;
        for _ in 0..count {
            if corners == 0 {
                let mut p = DVec3::ZERO;
                for a in 0..dimension {
                    p[a] = number(&mut tokens);
                }
                out.vertices.push(p);
                number(&mut tokens);
            } else {
                let element: Vec<usize> = (0..corners)
                    .map(|_| number(&mut tokens) as usize - 1)
                    .collect();
                let tag = number(&mut tokens) as u32;
                // Triangles of a 3D file are its boundary facets, not elements.
                if corners == dimension + 1 {
                    out.elements.push((element, tag));
                }
            }
        }
    }
    out
}

impl Medit {
    /// The longest element edge.
    fn longest_edge(&self) -> f64 {
        let mut longest: f64 = 0.0;
        for (e, _) in &self.elements {
            for i in 0..e.len() {
                for j in i + 1..e.len() {
                    longest = longest.max(self.vertices[e[i]].distance(self.vertices[e[j]]));
                }
            }
        }
        longest
    }

    fn bounds(&self) -> (DVec3, DVec3) {
        self.vertices
            .iter()
            .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), &p| {
                (lo.min(p), hi.max(p))
            })
    }
}

/// Runs with `--region both --report` into a `.mesh`; returns the mesh and the report, after
/// checking that the report calls the mesh valid.
fn mesh_both(mode: &str, input: &Path, extra: &[&str]) -> (Medit, Value) {
    let dir = input.parent().unwrap();
    let output = dir.join(format!(
        "out{}.mesh",
        extra.join("_").replace(['/', ','], "")
    ));
    let report = dir.join("report.json");
    let mut args = vec!["--region", "both", "--report", report.to_str().unwrap()];
    args.extend_from_slice(extra);
    succeeds(mode, input, &output, &args);
    let report = read_json(&report);
    assert_eq!(report["valid"], true, "{extra:?}: {:#}", report["problems"]);
    (read_medit(&output), report)
}

#[test]
fn max_size_bounds_every_edge_in_2d() {
    let dir = tempfile::tempdir().unwrap();
    let input = disc(dir.path());
    let (free, _) = mesh_both("tri", &input, &[]);
    for h in [0.25, 0.1] {
        assert!(
            free.longest_edge() > h,
            "without --max-size the longest edge {} is already below {h}",
            free.longest_edge()
        );
        let (mesh, report) = mesh_both("tri", &input, &["--max-size", &h.to_string()]);
        let longest = mesh.longest_edge();
        assert!(longest <= h, "--max-size {h}: longest edge {longest}");
        assert_eq!(
            report["elements"].as_u64().unwrap() as usize,
            mesh.elements.len()
        );
        assert!(mesh.elements.len() > free.elements.len());
    }
}

#[test]
fn max_size_bounds_every_edge_in_3d() {
    let dir = tempfile::tempdir().unwrap();
    let input = obj(
        dir.path(),
        "ball.obj",
        &dcmesh::geometry::surface::shapes::icosphere(3, DVec3::ZERO, 1.0),
    );
    let h = 0.3;
    let (free, _) = mesh_both("tet", &input, &["--max-level", "4"]);
    assert!(free.longest_edge() > h, "{}", free.longest_edge());
    let (mesh, _) = mesh_both("tet", &input, &["--max-level", "4", "--max-size", "0.3"]);
    let longest = mesh.longest_edge();
    assert!(longest <= h, "--max-size {h}: longest edge {longest}");
}

/// The interior grades from the boundary's cells up to max-size: a finely sampled disc has
/// edges of nearly max-size at its centre and much shorter ones at its boundary.
#[test]
fn max_size_grades_from_the_boundary() {
    let dir = tempfile::tempdir().unwrap();
    let input = geojson(
        dir.path(),
        "fine.geojson",
        &[circle_ring([0.0, 0.0], 1.0, 720)],
    );
    let h = 0.2;
    let (mesh, _) = mesh_both("tri", &input, &["--max-size", "0.2"]);
    assert!(mesh.longest_edge() <= h, "{}", mesh.longest_edge());
    // Mean edge of the triangles whose centroid lies within `band` of radius r.
    let mean_edge = |r: f64, band: f64| {
        let (sum, n) = mesh
            .elements
            .iter()
            .filter(|(e, _)| {
                let c = e.iter().map(|&v| mesh.vertices[v]).sum::<DVec3>() / 3.0;
                (c.length() - r).abs() < band
            })
            .map(|(e, _)| mesh.vertices[e[0]].distance(mesh.vertices[e[1]]))
            .fold((0.0, 0), |(s, n), l| (s + l, n + 1));
        sum / n as f64
    };
    let (centre, boundary) = (mean_edge(0.0, 0.4), mean_edge(1.0, 0.01));
    assert!(centre > 0.5 * h, "centre: {centre}");
    // Measured: 0.040 at the boundary, 0.1875 (the max-size level's cell side) at the centre.
    assert!(
        boundary < 0.5 * centre,
        "boundary {boundary}, centre {centre}"
    );
}

/// Side of the smallest leaf cell after a 2D run of `options` on a 720-gon of radius 1 (its
/// short sides make the size function ask for small cells everywhere along it).
fn smallest_cell(options: &dcmesh::Options) -> f64 {
    let ring = circle_ring([0.0, 0.0], 1.0, 720);
    let points: Vec<glam::DVec2> = ring[..720].iter().map(|p| glam::DVec2::from(*p)).collect();
    let contour = dcmesh::Contour::polygon(&points);
    let curve = dcmesh::tri::curve_from_contours(&[contour], options).unwrap();
    let mut pipeline = dcmesh::tri::pipeline(curve, options).unwrap();
    let mesh = dcmesh::mesher::run::<3>(&mut pipeline, options).unwrap();
    mesh.check().assert_valid();
    let world = pipeline.world();
    let domain = world.resource::<dcmesh::resources::Domain>();
    world
        .resource::<dcmesh::resources::CellIndex>()
        .0
        .keys()
        .map(|&k| domain.cell_size(k))
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn min_size_stops_the_tolerance_refining() {
    let fine = dcmesh::Options {
        tolerance: 1e-5,
        ..dcmesh::Options::tri()
    };
    let h = 0.05;
    assert!(smallest_cell(&fine) < h, "{}", smallest_cell(&fine));
    let capped = dcmesh::Options {
        min_size: Some(h),
        ..fine
    };
    let smallest = smallest_cell(&capped);
    assert!(smallest >= h, "--min-size {h}: a cell of side {smallest}");
    // Not coarser than needed: the next level down would be below min-size.
    assert!(smallest / 2.0 < h, "{smallest}");
}

#[test]
fn box_sets_the_root_box() {
    let dir = tempfile::tempdir().unwrap();
    let input = disc(dir.path());
    let (mesh, report) = mesh_both("tri", &input, &["--box", "-2,-2,2,2"]);
    let (lo, hi) = mesh.bounds();
    assert!(
        (lo.truncate() - glam::DVec2::splat(-2.0)).length() < 1e-12,
        "{lo}"
    );
    assert!(
        (hi.truncate() - glam::DVec2::splat(2.0)).length() < 1e-12,
        "{hi}"
    );
    let area: f64 = report["regions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["area"].as_f64().unwrap())
        .sum();
    assert!((area - 16.0).abs() < 1e-9, "{area}");

    let input3 = obj(
        dir.path(),
        "ball.obj",
        &dcmesh::geometry::surface::shapes::icosphere(3, DVec3::ZERO, 1.0),
    );
    let (mesh, _) = mesh_both(
        "tet",
        &input3,
        &["--max-level", "4", "--box", "-1.5,-1.5,-1.2,2.5,2.5,2.8"],
    );
    let (lo, hi) = mesh.bounds();
    assert!((lo - DVec3::new(-1.5, -1.5, -1.2)).length() < 1e-12, "{lo}");
    assert!((hi - DVec3::new(2.5, 2.5, 2.8)).length() < 1e-12, "{hi}");
}

/// A refused run: non-zero exit, no panic, no output; returns stderr.
fn refused(mode: &str, input: &Path, extra: &[&str]) -> String {
    let output = input.with_extension("refused.vtu");
    let out = dcmesh(mode, input, &output, extra);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{extra:?}: {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(!output.exists(), "{extra:?}: an output was written");
    stderr
}

#[test]
fn bad_boxes_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let input = disc(dir.path());
    let missing = refused("tri", &input, &["--box", "0,0,4,4"]);
    assert!(missing.contains("does not contain the input"), "{missing}");
    let not_square = refused("tri", &input, &["--box", "-2,-2,2,3"]);
    assert!(not_square.contains("square"), "{not_square}");
    let count = refused("tri", &input, &["--box", "-2,-2,2"]);
    assert!(count.contains("4 numbers"), "{count}");
    let sizes = refused("tri", &input, &["--max-size", "0.1", "--min-size", "0.2"]);
    assert!(sizes.contains("min-size"), "{sizes}");
    let input3 = obj(
        dir.path(),
        "ball.obj",
        &dcmesh::geometry::surface::shapes::icosphere(2, DVec3::ZERO, 1.0),
    );
    let missing3 = refused("tet", &input3, &["--box", "-1,-1,-1,0.9,0.9,0.9"]);
    assert!(
        missing3.contains("does not contain the input"),
        "{missing3}"
    );
}

#[test]
fn angles_outside_the_target_warn_and_strict_fails() {
    let dir = tempfile::tempdir().unwrap();
    // The 3D construction alone leaves the target on a coarsely faceted ball at level 5 (its
    // facet edges are sharp features finer than the cells; a finer ball at level 4 now stays
    // inside); the 2D construction stays inside on the shapes tried (stars included).
    let input = obj(
        dir.path(),
        "ball.obj",
        &dcmesh::geometry::surface::shapes::icosphere(1, DVec3::ZERO, 1.0),
    );
    let output = dir.path().join("ball.vtu");
    let report_path = dir.path().join("ball.json");
    let report_arg = report_path.to_str().unwrap();
    let args = ["--no-quality", "--max-level", "5", "--report", report_arg];
    let mode = "tet";
    let out = succeeds(mode, &input, &output, &args);
    let stderr = text(&out.stderr);
    let report = read_json(&report_path);
    let outside = report["outside_target"].as_u64().unwrap();
    assert!(
        outside > 0,
        "the ball's construction should leave the target: {report:#}"
    );
    assert!(
        stderr.contains("warning")
            && stderr.contains(&format!("{outside} dihedral angles outside")),
        "{stderr}"
    );
    assert!(stderr.contains("the worst"), "{stderr}");

    std::fs::remove_file(&output).unwrap();
    let strict = dcmesh(mode, &input, &output, &[&args[..], &["--strict"]].concat());
    assert_eq!(strict.status.code(), Some(3), "{}", text(&strict.stderr));
    assert!(text(&strict.stderr).contains("warning"));
    assert!(output.exists(), "--strict still writes the mesh");

    // A disc is inside the target: no warning, and --strict succeeds.
    let disc = disc(dir.path());
    let out = succeeds("tri", &disc, &output, &["--strict"]);
    assert!(
        !text(&out.stderr).contains("warning"),
        "{}",
        text(&out.stderr)
    );
}

#[test]
fn report_gives_stage_and_wall_seconds() {
    let dir = tempfile::tempdir().unwrap();
    let input = disc(dir.path());
    let output = dir.path().join("disc.msh");
    let report_path = dir.path().join("disc.json");
    let out = succeeds(
        "tri",
        &input,
        &output,
        &["--report", report_path.to_str().unwrap()],
    );
    let report = read_json(&report_path);
    let total = report["total_seconds"].as_f64().unwrap();
    let wall = report["wall_seconds"].as_f64().unwrap();
    let stages: f64 = report["stages"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["seconds"].as_f64().unwrap())
        .sum();
    assert!((total - stages).abs() < 1e-9, "{total} vs {stages}");
    assert!(wall >= total, "wall {wall} < stages {total}");
    let summary = text(&out.stdout);
    assert!(
        summary.contains("s wall") && summary.contains("s in the stages"),
        "{summary}"
    );
    let regions = report["regions"].as_array().unwrap();
    assert_eq!(regions.len(), 1, "{regions:?}");
    assert_eq!(regions[0]["name"], "interior");
    assert_eq!(regions[0]["elements"], report["elements"]);
}

/// The text a pseudo-terminal shows while `dcmesh` runs in it (through `script`), or `None`
/// when `script` is missing.
fn in_pty(args: &[&str]) -> Option<String> {
    let line = std::iter::once(BIN)
        .chain(args.iter().copied())
        .map(|a| format!("'{a}'"))
        .collect::<Vec<_>>()
        .join(" ");
    // `script` without a terminal of its own makes a 0 x 0 one: give it a real size.
    let line = format!("stty cols 120 rows 40; {line}");
    let out = Command::new("script")
        .args(["-qec", &line, "/dev/null"])
        .output()
        .ok()?;
    assert!(out.status.success(), "{}", text(&out.stderr));
    Some(text(&out.stdout))
}

#[test]
fn a_long_run_in_a_terminal_shows_progress_and_quiet_shows_nothing() {
    if Command::new("script").arg("--version").output().is_err() {
        eprintln!("skipped: no `script` (util-linux) to make a pseudo-terminal");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let flower = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/data/flower.svg");
    let output = dir.path().join("flower.vtu");
    let out = output.to_str().unwrap();
    let flower = flower.to_str().unwrap();
    // Halve the size until the run lasts well over the delay of the progress display.
    let mut tried = Vec::new();
    for h in ["1", "0.5", "0.25"] {
        let base = ["tri", flower, "-o", out, "--threads", "1", "--max-size", h];
        let screen = in_pty(&base).unwrap();
        let wall: f64 = screen
            .split(" s wall")
            .next()
            .and_then(|s| s.rsplit(' ').next())
            .and_then(|s| s.parse().ok())
            .unwrap_or_else(|| panic!("no wall time in {screen}"));
        tried.push(wall);
        if wall < 1.5 {
            continue;
        }
        for stage in ["refine", "connect", "write"] {
            assert!(screen.contains(stage), "no '{stage}' line in {screen:?}");
        }
        assert!(screen.contains('✓'), "no finished stage in {screen:?}");
        let quiet = in_pty(&[&base[..], &["--quiet"]].concat()).unwrap();
        assert_eq!(quiet.trim(), "", "--quiet printed {quiet:?}");
        // Not a terminal: no progress either.
        let piped = Command::new(BIN).args(base).output().unwrap();
        assert!(
            !text(&piped.stderr).contains("refine"),
            "{}",
            text(&piped.stderr)
        );
        return;
    }
    panic!("no run lasted 1.5 s (wall times {tried:?}): make the case bigger");
}

/// The `regions` list of a report as (tag, name, elements, measure), in tag order.
fn regions_of(report: &Value) -> Vec<(u64, String, u64, f64)> {
    report["regions"]
        .as_array()
        .expect("the report lists its regions")
        .iter()
        .map(|r| {
            let measure = r.get("volume").or(r.get("area")).unwrap();
            (
                r["tag"].as_u64().unwrap(),
                r["name"].as_str().unwrap().to_string(),
                r["elements"].as_u64().unwrap(),
                measure.as_f64().unwrap(),
            )
        })
        .collect()
}

/// Asserts that the regions have the expected (tag, name, measure) within `tolerance`
/// (relative), that their element counts add up to the report's and match the written mesh.
fn assert_regions(report: &Value, mesh: &Medit, expected: &[(u64, &str, f64)], tolerance: f64) {
    let regions = regions_of(report);
    assert_eq!(regions.len(), expected.len(), "{regions:?}");
    for ((tag, name, elements, measure), (want_tag, want_name, want)) in
        regions.iter().zip(expected)
    {
        assert_eq!((tag, name.as_str()), (want_tag, *want_name), "{regions:?}");
        let error = (measure - want) / want;
        assert!(
            error.abs() < tolerance,
            "{name}: {measure} against {want} ({:+.3}%)",
            100.0 * error
        );
        let written = mesh
            .elements
            .iter()
            .filter(|(_, t)| u64::from(*t) == *tag)
            .count();
        assert_eq!(written as u64, *elements, "{name}: elements in the file");
    }
    let total: u64 = regions.iter().map(|r| r.2).sum();
    assert_eq!(Some(total), report["elements"].as_u64());
}

#[test]
fn nested_rings_are_regions_of_their_own_in_2d() {
    let dir = tempfile::tempdir().unwrap();
    let radii = [1.0, 0.6, 0.3];
    let rings: Vec<Vec<[f64; 2]>> = radii
        .iter()
        .map(|&r| circle_ring([0.0, 0.0], r, 720))
        .collect();
    let input = geojson(dir.path(), "rings.geojson", &rings);
    let (mesh, report) = mesh_both("tri", &input, &["--regions", "nested"]);
    // Exact areas of the 720-gons; the root box is 3 x 3 around the unit disc.
    let polygon = |r: f64| 360.0 * r * r * (2.0 * PI / 720.0).sin();
    let expected = [
        (1, "region_1", polygon(1.0) - polygon(0.6)),
        (2, "exterior", 9.0 - polygon(1.0)),
        (3, "region_2", polygon(0.6) - polygon(0.3)),
        (4, "region_3", polygon(0.3)),
    ];
    // Measured: -0.26% and -0.28% on the two inner regions, less on the others.
    assert_regions(&report, &mesh, &expected, 0.01);

    // Parity: the middle ring is outside, with the exterior.
    let (_, parity) = mesh_both("tri", &input, &[]);
    let names: Vec<String> = regions_of(&parity).into_iter().map(|r| r.1).collect();
    assert_eq!(names, ["interior", "exterior"]);

    // --region interior keeps every enclosed region, the middle ring too.
    let output = dir.path().join("inside.mesh");
    let report_path = dir.path().join("inside.json");
    let args = [
        "--regions",
        "nested",
        "--report",
        report_path.to_str().unwrap(),
    ];
    succeeds("tri", &input, &output, &args);
    let inside = read_json(&report_path);
    let tags: Vec<u64> = regions_of(&inside).into_iter().map(|r| r.0).collect();
    assert_eq!(tags, [1, 3, 4]);
}

/// A hollow ball (radius 1 with a cavity of radius 0.5): the shell, the cavity and the outside
/// are three materials with the analytic volumes. At level 5 the cavity came out 1.1% small;
/// at level 6 it is -0.33%, the shell -0.09%, the outside +0.02%.
#[test]
fn a_hollow_sphere_has_three_materials() {
    let dir = tempfile::tempdir().unwrap();
    let input = obj(dir.path(), "shell.obj", &shapes3d::shell());
    let (mesh, report) = mesh_both("tet", &input, &["--regions", "nested", "--max-level", "6"]);
    let ball = |r: f64| 4.0 / 3.0 * PI * r * r * r;
    let expected = [
        (1, "region_1", ball(1.0) - ball(0.5)),
        (2, "exterior", 27.0 - ball(1.0)),
        (3, "region_2", ball(0.5)),
    ];
    assert_regions(&report, &mesh, &expected, 0.01);
}
