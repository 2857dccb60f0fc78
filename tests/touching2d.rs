//! Polygons that touch (issue 11 item 3): meshed as one region each, the edges they share a
//! conforming interface with its own boundary tag, the outside `exterior`. Every mesh is
//! checked for validity (DESIGN.md §3 items 1-3) and its angles are printed: the touching
//! corners are outside the smooth assumption, so no angle bound is asserted.

use dcmesh::mesh::TriMesh;
use dcmesh::{Contour, Options, RegionSelection, tri};
use glam::DVec2;

fn square(x: f64, y: f64, side: f64) -> Contour {
    Contour::polygon(&[
        DVec2::new(x, y),
        DVec2::new(x + side, y),
        DVec2::new(x + side, y + side),
        DVec2::new(x, y + side),
    ])
}

fn options(quality: bool) -> Options {
    Options {
        region: RegionSelection::Both,
        max_level: 6,
        quality,
        ..Options::tri()
    }
}

/// (tag, name, area) of every cell group.
fn groups(mesh: &TriMesh) -> Vec<(u32, String, f64)> {
    dcmesh::regions::summary_of(mesh)
        .into_iter()
        .map(|r| (r.tag, r.name.clone(), r.measure()))
        .collect()
}

/// The mesh edges on segment ab, with the material tags of the triangles using each.
fn edges_on(mesh: &TriMesh, a: DVec2, b: DVec2) -> Vec<([u32; 2], Vec<u32>)> {
    let tags: Vec<u32> = mesh.cell_tags().collect();
    let on = |v: u32| {
        let p = mesh.vertices[v as usize].truncate();
        let d = (b - a).normalize();
        (p - a).perp_dot(d).abs() < 1e-9 && (p - a).dot(d) >= -1e-9 && (p - b).dot(d) <= 1e-9
    };
    let mut edges: Vec<([u32; 2], Vec<u32>)> = Vec::new();
    for (t, tri) in mesh.elements.iter().enumerate() {
        for k in 0..3 {
            let (p, q) = (tri[k], tri[(k + 1) % 3]);
            if on(p) && on(q) {
                let key = [p.min(q), p.max(q)];
                match edges.iter_mut().find(|(e, _)| *e == key) {
                    Some((_, t2)) => t2.push(tags[t]),
                    None => edges.push((key, vec![tags[t]])),
                }
            }
        }
    }
    edges
}

/// Prints the angle range: the construction alone (no quality stage), or before and after it.
fn angles(name: &str, result: &dcmesh::report::MeshResult<3>) {
    let report = result.report();
    let (lo, hi) = (
        report.angle_min_deg.unwrap_or(f64::NAN),
        report.angle_max_deg.unwrap_or(f64::NAN),
    );
    match result.quality {
        None => println!(
            "{name}: {} triangles, construction only {lo:.2}-{hi:.2} deg",
            result.mesh.len()
        ),
        Some(q) => println!(
            "{name}: {} triangles, before the quality stage {:.2}-{:.2}, final {lo:.2}-{hi:.2} deg",
            result.mesh.len(),
            q.min_before,
            q.max_before
        ),
    }
}

/// Meshes `input` with and without the quality stage; checks validity, one region per
/// polygon (name, area, perimeter) with its area within 1e-9, or with `cut_corners` within the
/// band of the Hausdorff distance along its perimeter (the mesher may cut a polygon's corner
/// where a coarse cell cannot take it as minimizer, touching or not), and that every mesh edge
/// on each shared segment has one triangle of each of the two regions (given as material tags)
/// beside it.
fn mesh_touching(
    name: &str,
    input: &[Contour],
    areas: &[(&str, f64, f64)],
    cut_corners: bool,
    shared: &[(DVec2, DVec2, [u32; 2])],
) -> Vec<dcmesh::report::MeshResult<3>> {
    [false, true]
        .into_iter()
        .map(|quality| {
            let result = tri::mesh_contours(input, &options(quality)).unwrap();
            result.check().assert_valid();
            angles(name, &result);
            let groups = groups(&result.mesh);
            assert_eq!(groups.len(), areas.len() + 1, "{name}: {groups:?}");
            assert!(
                groups.iter().any(|g| g.1 == "exterior"),
                "{name}: {groups:?}"
            );
            let (lo, hi) = result.boundary.bounds();
            let h = result.hausdorff_rel() * hi.distance(lo);
            for &(region, area, perimeter) in areas {
                let found = groups.iter().find(|g| g.1 == region).unwrap().2;
                let within = if cut_corners {
                    2.0 * h * perimeter
                } else {
                    1e-9
                };
                assert!(
                    (found - area).abs() <= within,
                    "{name}: {region} {found} vs {area}, hausdorff {h}"
                );
            }
            for &(a, b, pair) in shared {
                let edges = edges_on(&result.mesh, a, b);
                assert!(edges.len() >= 2, "{name}: {edges:?}");
                let length: f64 = edges
                    .iter()
                    .map(|(e, _)| {
                        result.mesh.vertices[e[0] as usize]
                            .distance(result.mesh.vertices[e[1] as usize])
                    })
                    .sum();
                assert!(
                    (length - a.distance(b)).abs() < 1e-9,
                    "{name}: the shared edge {a} {b} is covered: {length}"
                );
                for (edge, tags) in &edges {
                    let mut tags = tags.clone();
                    tags.sort_unstable();
                    assert_eq!(tags, pair.to_vec(), "{name}: edge {edge:?}");
                }
            }
            result
        })
        .collect()
}

#[test]
fn two_squares_sharing_an_edge_are_two_regions() {
    let input = [square(0.0, 0.0, 1.0), square(1.0, 0.0, 1.0)];
    let results = mesh_touching(
        "two squares",
        &input,
        &[("region_1", 1.0, 4.0), ("region_2", 1.0, 4.0)],
        false,
        &[(DVec2::new(1.0, 0.0), DVec2::new(1.0, 1.0), [1, 3])],
    );
    // The shared edge has its own boundary tag, after one per outline.
    let mesh = &results[1].mesh;
    let groups = mesh.boundary_groups();
    let names: Vec<&str> = groups.iter().map(|(_, n)| n.as_str()).collect();
    assert_eq!(
        names,
        ["interface_1", "interface_2", "interface_1_2", "box"]
    );
    let shared_tag = groups[2].0;
    for (facet, tag) in mesh.facets() {
        let [p, q] = [facet[0], facet[1]].map(|v| mesh.vertices[v as usize]);
        let on_shared = p.x == 1.0 && q.x == 1.0 && p.y.min(q.y) >= 0.0 && p.y.max(q.y) <= 1.0;
        assert_eq!(tag == shared_tag, on_shared, "facet {p} {q} tagged {tag}");
    }
}

#[test]
fn squares_touching_at_a_corner_are_two_regions() {
    let input = [square(0.0, 0.0, 1.0), square(1.0, 1.0, 1.0)];
    let results = mesh_touching(
        "corner touch",
        &input,
        &[("region_1", 1.0, 4.0), ("region_2", 1.0, 4.0)],
        true,
        &[],
    );
    let mesh = &results[0].mesh;
    let at = mesh
        .vertices
        .iter()
        .position(|v| v.truncate() == DVec2::ONE)
        .expect("the touching point is a vertex");
    let tags: Vec<u32> = mesh.cell_tags().collect();
    let mut around: Vec<u32> = mesh
        .elements
        .iter()
        .zip(&tags)
        .filter(|(e, _)| e.contains(&(at as u32)))
        .map(|(_, &t)| t)
        .collect();
    around.sort_unstable();
    around.dedup();
    assert_eq!(around, [1, 2, 3], "both squares and the outside meet there");
}

#[test]
fn three_squares_in_an_l() {
    let input = [
        square(0.0, 0.0, 1.0),
        square(1.0, 0.0, 1.0),
        square(0.0, 1.0, 1.0),
    ];
    mesh_touching(
        "L of three",
        &input,
        &[
            ("region_1", 1.0, 4.0),
            ("region_2", 1.0, 4.0),
            ("region_3", 1.0, 4.0),
        ],
        true,
        &[
            (DVec2::new(1.0, 0.0), DVec2::new(1.0, 1.0), [1, 3]),
            (DVec2::new(0.0, 1.0), DVec2::new(1.0, 1.0), [1, 4]),
        ],
    );
}

#[test]
fn a_square_on_part_of_a_longer_edge() {
    // The square shares the middle of the rectangle's right side: its corners are inserted
    // into that side.
    let rectangle = Contour::polygon(&[
        DVec2::new(0.0, 0.0),
        DVec2::new(1.0, 0.0),
        DVec2::new(1.0, 3.0),
        DVec2::new(0.0, 3.0),
    ]);
    let input = [rectangle, square(1.0, 1.0, 1.0)];
    mesh_touching(
        "T junction",
        &input,
        &[("region_1", 3.0, 8.0), ("region_2", 1.0, 4.0)],
        true,
        &[(DVec2::new(1.0, 1.0), DVec2::new(1.0, 2.0), [1, 3])],
    );
}

#[test]
fn overlapping_or_nested_touching_polygons_are_refused_without_repair() {
    let strict = Options {
        repair: false,
        ..options(false)
    };
    // A crossing is still a crossing.
    let crossing = [square(0.0, 0.0, 1.0), square(0.5, 0.5, 1.0)];
    let error = tri::mesh_contours(&crossing, &strict).err().unwrap();
    assert!(error.to_string().contains("intersects itself"), "{error}");
    // A square inside another, touching its side from within: the insides overlap.
    let nested = [square(0.0, 0.0, 2.0), square(0.0, 0.5, 1.0)];
    let error = tri::mesh_contours(&nested, &strict).err().unwrap();
    assert!(error.to_string().contains("overlap"), "{error}");
    // The same square twice.
    let twice = [square(0.0, 0.0, 1.0), square(0.0, 0.0, 1.0)];
    let error = tri::mesh_contours(&twice, &strict).err().unwrap();
    assert!(error.to_string().contains("overlap"), "{error}");
    // Touching squares are no longer refused.
    let touching = [square(0.0, 0.0, 1.0), square(1.0, 0.0, 1.0)];
    tri::mesh_contours(&touching, &strict)
        .unwrap()
        .check()
        .assert_valid();
}

#[test]
fn cli_meshes_touching_squares_without_repair_and_writes_their_groups() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("squares.svg");
    std::fs::write(
        &input,
        r#"<svg xmlns="http://www.w3.org/2000/svg"><path d="M 0 0 L 1 0 L 1 1 L 0 1 Z"/><path d="M 1 0 L 2 0 L 2 1 L 1 1 Z"/></svg>"#,
    )
    .unwrap();
    let out = dir.path().join("squares.msh");
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_dcmesh"))
        .args(["tri", input.to_str().unwrap(), "-o", out.to_str().unwrap()])
        .args([
            "--region",
            "both",
            "--max-level",
            "6",
            "--no-repair",
            "--quiet",
        ])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stderr}");
    let text = std::fs::read_to_string(&out).unwrap();
    let names = text
        .split("$PhysicalNames")
        .nth(1)
        .and_then(|s| s.split("$EndPhysicalNames").next())
        .expect("the file names its physical groups");
    let mut groups: Vec<&str> = names.lines().skip(2).filter(|l| !l.is_empty()).collect();
    groups.sort_unstable();
    assert_eq!(
        groups,
        [
            "1 1 \"interface_1\"",
            "1 2 \"interface_2\"",
            "1 3 \"interface_1_2\"",
            "1 4 \"box\"",
            "2 1 \"region_1\"",
            "2 2 \"exterior\"",
            "2 3 \"region_2\"",
        ]
    );
}

/// A disc cut into `n` sectors turned by `turn` radians, `per_arc` chords on each arc.
fn sectors(n: usize, per_arc: usize, turn: f64) -> Vec<Contour> {
    (0..n)
        .map(|k| {
            let mut ring = vec![DVec2::ZERO];
            for i in 0..=per_arc {
                let t = turn
                    + std::f64::consts::TAU * (k as f64 + i as f64 / per_arc as f64) / n as f64;
                ring.push(DVec2::new(t.cos(), t.sin()));
            }
            Contour::polygon(&ring)
        })
        .collect()
}

#[test]
fn a_disc_in_three_sectors_meets_at_its_centre() {
    // Turned so that no radius runs along a grid line.
    let turn = 0.3;
    let input = sectors(3, 60, turn);
    let area = 0.5 * 60.0 * (std::f64::consts::TAU / 180.0).sin();
    let perimeter = 2.0 + 120.0 * (std::f64::consts::TAU / 360.0).sin();
    let end = |k: f64| {
        let t = turn + std::f64::consts::TAU * k / 3.0;
        DVec2::new(t.cos(), t.sin())
    };
    let results = mesh_touching(
        "three sectors",
        &input,
        &[
            ("region_1", area, perimeter),
            ("region_2", area, perimeter),
            ("region_3", area, perimeter),
        ],
        true,
        &[
            (DVec2::ZERO, end(1.0), [1, 3]),
            (DVec2::ZERO, end(2.0), [3, 4]),
            (DVec2::ZERO, end(0.0), [1, 4]),
        ],
    );
    for result in &results {
        assert!(
            result
                .mesh
                .vertices
                .iter()
                .any(|v| v.truncate() == DVec2::ZERO),
            "the three sectors meet at a vertex"
        );
    }
}
