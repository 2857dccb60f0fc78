use glam::{DVec2, DVec3};
use proptest::prelude::*;
use robust::{Coord, orient2d};

use super::*;

use crate::geometry::curve::closest_on_segment;
use crate::geometry::hausdorff::hausdorff;
use crate::mesh::{Region, TetMesh, TriMesh};

fn tri(vertices: Vec<DVec3>, elements: Vec<[u32; 3]>) -> TriMesh {
    let regions = vec![Region::Interior; elements.len()];
    TriMesh {
        vertices,
        elements,
        regions,
        ..Default::default()
    }
}

fn v2(x: f64, y: f64) -> DVec3 {
    DVec3::new(x, y, 0.0)
}

fn unit_square() -> TriMesh {
    tri(
        vec![v2(0.0, 0.0), v2(1.0, 0.0), v2(1.0, 1.0), v2(0.0, 1.0)],
        vec![[0, 1, 2], [0, 2, 3]],
    )
}

fn naive_volume(p: [DVec3; 4]) -> f64 {
    (p[1] - p[0]).cross(p[2] - p[0]).dot(p[3] - p[0]) / 6.0
}

/// Makes every tet positive by swapping two vertices where needed.
fn orient(vertices: &[DVec3], elements: &mut [[u32; 4]]) {
    for t in elements {
        if naive_volume(t.map(|v| vertices[v as usize])) < 0.0 {
            t.swap(2, 3);
        }
    }
}

fn cube_corners(origin: DVec3, size: f64) -> Vec<DVec3> {
    (0..8)
        .map(|b| {
            origin + size * DVec3::new((b & 1) as f64, ((b >> 1) & 1) as f64, ((b >> 2) & 1) as f64)
        })
        .collect()
}

/// The six tets of a cube around its 0-7 diagonal (corner `b` has x, y, z = bits of `b`).
const KUHN: [[usize; 3]; 6] = [
    [0, 1, 2],
    [0, 2, 1],
    [1, 0, 2],
    [1, 2, 0],
    [2, 0, 1],
    [2, 1, 0],
];

fn kuhn_tets(corner: impl Fn(usize) -> u32) -> [[u32; 4]; 6] {
    KUHN.map(|axes| {
        let a = 1 << axes[0];
        let b = a | (1 << axes[1]);
        [corner(0), corner(a), corner(b), corner(7)]
    })
}

/// A `k`^3 grid of unit cubes, 6 tets each; cubes whose centre is within `radius` of the
/// grid centre are interior.
fn cube_grid(k: usize, radius: f64) -> TetMesh {
    let n = k + 1;
    let index = |x: usize, y: usize, z: usize| (x + n * (y + n * z)) as u32;
    let mut vertices = Vec::with_capacity(n * n * n);
    for z in 0..n {
        for y in 0..n {
            for x in 0..n {
                vertices.push(DVec3::new(x as f64, y as f64, z as f64));
            }
        }
    }
    let mut elements = Vec::with_capacity(6 * k * k * k);
    let mut regions = Vec::with_capacity(6 * k * k * k);
    let centre = DVec3::splat(k as f64 / 2.0);
    for z in 0..k {
        for y in 0..k {
            for x in 0..k {
                let corner = |b: usize| index(x + (b & 1), y + ((b >> 1) & 1), z + ((b >> 2) & 1));
                let region =
                    if (DVec3::new(x as f64, y as f64, z as f64) + 0.5).distance(centre) < radius {
                        Region::Interior
                    } else {
                        Region::Exterior
                    };
                elements.extend(kuhn_tets(corner));
                regions.extend([region; 6]);
            }
        }
    }
    orient(&vertices, &mut elements);
    TetMesh {
        vertices,
        elements,
        regions,
        ..Default::default()
    }
}

#[test]
fn unit_square_is_valid() {
    let c = check(&unit_square(), &CheckOptions::default(), None);
    c.assert_valid();
    assert_eq!(
        (c.vertices, c.elements, c.interior_boundary_faces),
        (4, 2, 4)
    );
    assert_eq!(c.measure_interior, 1.0);
    assert_eq!(c.angles.count, 6);
    assert_eq!(c.tiling_error, None);
}

#[test]
fn unit_square_tiles_its_box() {
    let options = CheckOptions::with_domain(DVec3::ZERO, DVec3::new(1.0, 1.0, 0.0));
    let mut mesh = unit_square();
    mesh.regions[1] = Region::Exterior;
    let c = check(&mesh, &options, None);
    c.assert_valid();
    assert_eq!(c.box_measure, Some(1.0));
    assert_eq!(c.tiling_error, Some(0.0));
    assert_eq!(c.interface_faces, 1);
    assert_eq!(c.unmatched_boundary, 0);
}

#[test]
fn flipped_triangle_is_reported() {
    let mut mesh = unit_square();
    mesh.elements[1] = [0, 3, 2];
    let c = check(&mesh, &CheckOptions::default(), None);
    assert_eq!(c.non_positive, 1);
    assert_eq!(c.first_non_positive, Some(1));
    assert_eq!(c.orientation_conflicts, 1);
    assert!(!c.is_valid());
    let problems = c.problems().join("\n");
    assert!(
        problems.contains("non-positive") && problems.contains("same orientation"),
        "{problems}"
    );
}

#[test]
#[should_panic(expected = "overlap")]
fn assert_valid_panics_with_the_problems() {
    let mut mesh = unit_square();
    mesh.elements[1] = [0, 3, 2];
    check(&mesh, &CheckOptions::default(), None).assert_valid();
}

#[test]
fn duplicated_triangle_is_overshared() {
    let mut mesh = unit_square();
    mesh.elements.push([0, 1, 2]);
    mesh.regions.push(Region::Interior);
    let c = check(&mesh, &CheckOptions::default(), None);
    assert_eq!(c.non_positive, 0);
    // Edge (2, 0) is in three triangles, edges (0, 1) and (1, 2) in two of the same
    // orientation.
    assert_eq!(c.overshared_faces, 1);
    assert_eq!(c.orientation_conflicts, 2);
    assert!(!c.is_valid());
}

#[test]
fn bad_indices_nan_and_missing_regions_are_reported() {
    let mut mesh = unit_square();
    mesh.elements.push([0, 1, 9]);
    let c = check(&mesh, &CheckOptions::default(), None);
    assert_eq!(c.invalid_elements, 1);
    assert!(c.regions_mismatch);
    assert_eq!(c.non_positive, 0);
    assert_eq!(c.open_boundary, 0);

    let mut mesh = unit_square();
    mesh.vertices[3].y = f64::NAN;
    let c = check(&mesh, &CheckOptions::default(), None);
    assert_eq!((c.non_positive, c.first_non_positive), (1, Some(1)));
    assert!(c.measure_interior.is_finite());
}

#[test]
fn unused_vertices_are_fine() {
    let mut mesh = unit_square();
    mesh.vertices.push(v2(7.0, 7.0));
    mesh.vertices.insert(0, v2(-3.0, 2.0));
    for t in &mut mesh.elements {
        *t = t.map(|v| v + 1);
    }
    check(&mesh, &CheckOptions::default(), None).assert_valid();
}

#[test]
fn open_and_pinched_2d_boundaries() {
    // Two triangles touching at one vertex: the boundary is two loops through it.
    let mesh = tri(
        vec![
            v2(0.0, 0.0),
            v2(1.0, 0.0),
            v2(0.0, 1.0),
            v2(-1.0, 0.0),
            v2(0.0, -1.0),
        ],
        vec![[0, 1, 2], [0, 3, 4]],
    );
    let c = check(&mesh, &CheckOptions::default(), None);
    assert_eq!(c.open_boundary, 4);
    assert!(!c.is_valid());
}

/// The square annulus [0, 3]^2 minus [1, 2]^2 (exterior) around the square [1, 2]^2
/// (interior).
fn square_annulus() -> TriMesh {
    let vertices = vec![
        v2(0.0, 0.0),
        v2(3.0, 0.0),
        v2(3.0, 3.0),
        v2(0.0, 3.0),
        v2(1.0, 1.0),
        v2(2.0, 1.0),
        v2(2.0, 2.0),
        v2(1.0, 2.0),
    ];
    let mut elements = vec![[4, 5, 6], [4, 6, 7]];
    let mut regions = vec![Region::Interior; 2];
    for i in 0..4u32 {
        let (o0, o1, i0, i1) = (i, (i + 1) % 4, i + 4, (i + 1) % 4 + 4);
        elements.push([o0, o1, i1]);
        elements.push([o0, i1, i0]);
        regions.extend([Region::Exterior; 2]);
    }
    TriMesh {
        vertices,
        elements,
        regions,
        ..Default::default()
    }
}

fn distance_to_inner_square(p: DVec3) -> f64 {
    let corners = [v2(1.0, 1.0), v2(2.0, 1.0), v2(2.0, 2.0), v2(1.0, 2.0)].map(|c| c.truncate());
    (0..4)
        .map(|i| {
            let q = p.truncate();
            q.distance(closest_on_segment(q, corners[i], corners[(i + 1) % 4]))
        })
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn square_annulus_tiles_and_meets() {
    let mesh = square_annulus();
    let options = CheckOptions::with_domain(DVec3::ZERO, v2(3.0, 3.0));
    let c = check(&mesh, &options, Some(&distance_to_inner_square));
    c.assert_valid();
    assert_eq!(c.interface_faces, 4);
    assert_eq!(
        (c.interior_boundary_faces, c.exterior_boundary_faces),
        (4, 8)
    );
    assert_eq!((c.measure_interior, c.measure_exterior), (1.0, 8.0));
    assert_eq!(c.tiling_error, Some(0.0));
    assert_eq!(c.max_boundary_distance, Some(0.0));
    assert_eq!(c.far_boundary_vertices, 0);
    assert_eq!(
        c.angles_interior.count + c.angles_exterior.count,
        c.angles.count
    );

    // The same without the domain: box faces are found on the bounding box.
    let c = check(&mesh, &CheckOptions::default(), None);
    c.assert_valid();
    assert_eq!(c.tiling_error, None);

    // The interior boundary, counter-clockwise.
    let mut edges = boundary_edges(&mesh, Region::Interior);
    edges.sort();
    assert_eq!(edges, vec![[4, 5], [5, 6], [6, 7], [7, 4]]);
    let loops = region_boundary(&mesh, Region::Exterior);
    assert_eq!(loops.len(), 8);
    assert!(loops.contains(&vec![0, 1]) && loops.contains(&vec![5, 4]));
}

#[test]
fn square_annulus_with_a_hole_or_a_moved_vertex() {
    let options = CheckOptions::with_domain(DVec3::ZERO, v2(3.0, 3.0));
    // A missing exterior triangle: a hole.
    let mut mesh = square_annulus();
    mesh.elements.pop();
    mesh.regions.pop();
    let c = check(&mesh, &options, Some(&distance_to_inner_square));
    // Two exterior edges and the interior edge facing the hole.
    assert_eq!(c.unmatched_boundary, 3);
    assert!((c.tiling_error.unwrap() - 0.5 / 9.0).abs() < 1e-15);
    // The hole touches the outer square at vertex 3: four exterior boundary edges meet there.
    assert_eq!(c.open_boundary, 4);
    assert!(!c.is_valid());

    // The interior loses its vertex 4 to a copy: the regions no longer share it.
    let mut mesh = square_annulus();
    mesh.vertices.push(mesh.vertices[4]);
    for (t, r) in mesh.elements.iter_mut().zip(&mesh.regions) {
        if *r == Region::Interior {
            *t = t.map(|v| if v == 4 { 8 } else { v });
        }
    }
    let c = check(&mesh, &options, None);
    assert_eq!(c.interface_faces, 2);
    assert_eq!(c.unmatched_boundary, 4);
    assert!(c.tiling_error.unwrap() < 1e-15);

    // A boundary vertex off the input.
    let mut mesh = square_annulus();
    mesh.vertices[6] = v2(2.01, 2.0);
    let c = check(&mesh, &options, Some(&distance_to_inner_square));
    assert_eq!(c.far_boundary_vertices, 1);
    assert!((c.max_boundary_distance.unwrap() - 0.01).abs() < 1e-12);
    assert!(!c.is_valid());
}

#[test]
fn one_region_measures_boundary_vertices_off_the_box() {
    let mesh = square_annulus();
    let exterior = mesh.region(Region::Exterior);
    let options = CheckOptions::with_domain(DVec3::ZERO, v2(3.0, 3.0));
    let c = check(&exterior, &options, Some(&distance_to_inner_square));
    c.assert_valid();
    assert_eq!(c.max_boundary_distance, Some(0.0));
    assert_eq!(c.unmatched_boundary, 0);
    assert_eq!(c.tiling_error, None);
    // Without the box, the outer square counts as boundary too.
    let c = check(
        &exterior,
        &CheckOptions::default(),
        Some(&distance_to_inner_square),
    );
    assert_eq!(c.far_boundary_vertices, 4);
}

#[test]
fn two_tets_sharing_a_face() {
    let vertices = vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z, DVec3::ONE];
    let mut elements = vec![[0, 1, 2, 3], [1, 2, 3, 4]];
    orient(&vertices, &mut elements);
    let mesh = TetMesh {
        vertices,
        elements,
        regions: vec![Region::Interior; 2],
        ..Default::default()
    };
    let c = check(&mesh, &CheckOptions::default(), None);
    c.assert_valid();
    assert_eq!(c.interior_boundary_faces, 6);
    assert!((c.measure_interior - (1.0 / 6.0 + 1.0 / 3.0)).abs() < 1e-15);
    assert_eq!(c.angles.count, 12);
    let triangles = boundary_triangles(&mesh, Region::Interior);
    assert_eq!(triangles.len(), 6);
    // Outward normals: the surface encloses a positive volume.
    let volume: f64 = boundary_surface(&mesh, Region::Interior)
        .iter()
        .map(|&[a, b, c]| a.dot(b.cross(c)) / 6.0)
        .sum();
    assert!((volume - c.measure_interior).abs() < 1e-15);
}

#[test]
fn cube_in_six_and_five_tets() {
    let vertices = cube_corners(DVec3::splat(-1.0), 2.0);
    let options = CheckOptions::with_domain(DVec3::splat(-1.0), DVec3::ONE);

    let mut six = kuhn_tets(|b| b as u32).to_vec();
    orient(&vertices, &mut six);
    let mut five = vec![
        [1, 2, 4, 7],
        [0, 1, 2, 4],
        [3, 1, 2, 7],
        [5, 1, 4, 7],
        [6, 2, 4, 7],
    ];
    orient(&vertices, &mut five);
    for elements in [six, five] {
        let mut mesh = TetMesh {
            vertices: vertices.clone(),
            elements,
            regions: Vec::new(),
            ..Default::default()
        };
        // One tet inside: the last one (with five tets, the first is the central one, and
        // the corner tets left around it would only share edges).
        mesh.regions = vec![Region::Exterior; mesh.elements.len()];
        *mesh.regions.last_mut().unwrap() = Region::Interior;
        let c = check(&mesh, &options, None);
        c.assert_valid();
        assert_eq!(c.box_measure, Some(8.0));
        assert!(c.tiling_error.unwrap() < 1e-15);
        assert_eq!(c.unmatched_boundary, 0);
        assert_eq!(c.interior_boundary_faces, 4);
        assert!(c.interface_faces > 0);
    }
}

#[test]
fn cube_grid_is_valid() {
    let mesh = cube_grid(6, 2.0);
    let options = CheckOptions::with_domain(DVec3::ZERO, DVec3::splat(6.0));
    let c = check(&mesh, &options, None);
    c.assert_valid();
    assert_eq!(c.elements, 6 * 216);
    assert!(c.interior_elements > 0 && c.exterior_elements > 0);
    assert!(c.tiling_error.unwrap() < 1e-14);
    assert_eq!(c.angles.count, 6 * c.elements as u64);
    // Kuhn tets have dihedral angles of 45, 60 and 90 degrees.
    assert!((c.angles.min_deg - 45.0).abs() < 1e-9 && (c.angles.max_deg - 90.0).abs() < 1e-9);
}

#[test]
fn cube_grid_defects() {
    let options = CheckOptions::with_domain(DVec3::ZERO, DVec3::splat(3.0));
    // A missing tet inside: open boundary of the exterior? It is a cavity: closed, but
    // unmatched and not tiling.
    let mut mesh = cube_grid(3, 0.0);
    let removed = 6 * 13 + 2;
    mesh.elements.remove(removed);
    mesh.regions.remove(removed);
    mesh.regions[0] = Region::Interior;
    let c = check(&mesh, &options, None);
    assert_eq!(c.open_boundary, 0);
    assert_eq!(c.unmatched_boundary, 4);
    assert!(c.tiling_error.unwrap() > 1e-3);

    // Two cubes touching along an edge only: the boundary is not manifold there.
    let mut vertices = cube_corners(DVec3::ZERO, 1.0);
    vertices.extend(cube_corners(DVec3::ONE - DVec3::Z, 1.0));
    let mut elements = kuhn_tets(|b| b as u32).to_vec();
    elements.extend(kuhn_tets(|b| 8 + b as u32));
    // Glue the second cube's edge (0, 4) onto the first cube's edge (3, 7).
    for t in &mut elements {
        *t = t.map(|v| match v {
            8 => 3,
            12 => 7,
            v => v,
        });
    }
    orient(&vertices, &mut elements);
    let mesh = TetMesh {
        vertices: vertices.clone(),
        regions: vec![Region::Interior; 12],
        elements,
        ..Default::default()
    };
    let c = check(&mesh, &CheckOptions::default(), None);
    assert_eq!(
        c.non_positive + c.overshared_faces + c.orientation_conflicts,
        0
    );
    assert!(c.open_boundary > 0);

    // Two cubes touching at one vertex: edge-manifold but pinched.
    let mut elements = kuhn_tets(|b| b as u32).to_vec();
    elements.extend(kuhn_tets(|b| if b == 0 { 7 } else { 7 + b as u32 }));
    let mut vertices = cube_corners(DVec3::ZERO, 1.0);
    vertices.extend(cube_corners(DVec3::ONE, 1.0)[1..].iter().copied());
    orient(&vertices, &mut elements);
    let mesh = TetMesh {
        vertices,
        regions: vec![Region::Interior; 12],
        elements,
        ..Default::default()
    };
    let c = check(&mesh, &CheckOptions::default(), None);
    assert_eq!(c.open_boundary, 0);
    assert_eq!(c.pinched_vertices, 1);
    assert!(!c.is_valid());
}

#[test]
fn zero_volume_sliver_is_non_positive() {
    let vertices = vec![
        DVec3::ZERO,
        DVec3::X,
        DVec3::Y,
        DVec3::new(1.0, 1.0, 0.0),
        DVec3::Z,
    ];
    let mesh = TetMesh {
        vertices,
        elements: vec![[0, 1, 2, 4], [1, 3, 2, 4], [0, 1, 3, 2]],
        regions: vec![Region::Interior; 3],
        ..Default::default()
    };
    let c = check(&mesh, &CheckOptions::default(), None);
    assert_eq!((c.non_positive, c.first_non_positive), (1, Some(2)));
}

#[test]
fn orientation_is_exact() {
    // Parallelograms with large integer coordinates are exactly coplanar; the naive
    // determinant rounds to non-zero values for some of them.
    let mut naive_wrong = 0;
    for k in 0..64u64 {
        let a = DVec3::new(1e15 + k as f64, 3.0, 7.0 * k as f64);
        let u = DVec3::new(
            123_456_789.0 + k as f64,
            987_654_321.0,
            555_555_557.0 + 3.0 * k as f64,
        );
        let w = DVec3::new(-314_159_265.0, 271_828_183.0 + k as f64, 161_803_399.0);
        let points = [a, a + u, a + w, a + u + w];
        assert!(points.iter().all(|p| p.fract() == DVec3::ZERO));
        assert_eq!(signed_measure(points), 0.0);
        naive_wrong += usize::from(naive_volume(points) != 0.0);
    }
    assert!(naive_wrong > 0);
    assert_eq!(
        signed_measure([v2(0.0, 0.0), v2(1.0, 0.0), v2(0.0, 1.0)]),
        0.5
    );
    assert_eq!(
        signed_measure([DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z]),
        1.0 / 6.0
    );
    assert_eq!(
        signed_measure([DVec3::ZERO, DVec3::Y, DVec3::X, DVec3::Z]),
        -1.0 / 6.0
    );
    assert!(signed_measure([DVec3::ZERO, DVec3::X, DVec3::NAN]).is_nan());
}

#[test]
fn triangle_and_dihedral_angles() {
    let h = 3f64.sqrt() / 2.0;
    for a in triangle_angles(v2(0.0, 0.0), v2(1.0, 0.0), v2(0.5, h)) {
        assert!((a - 60.0).abs() < 1e-12);
    }
    let [a, b, c] = triangle_angles(v2(0.0, 0.0), v2(1.0, 0.0), v2(0.0, 1.0));
    assert!((a - 90.0).abs() < 1e-12 && (b - 45.0).abs() < 1e-12 && (c - 45.0).abs() < 1e-12);

    let regular = [
        DVec3::new(1.0, 1.0, 1.0),
        DVec3::new(1.0, -1.0, -1.0),
        DVec3::new(-1.0, 1.0, -1.0),
        DVec3::new(-1.0, -1.0, 1.0),
    ];
    let expected = (1.0f64 / 3.0).acos().to_degrees();
    assert!((expected - 70.528_779).abs() < 1e-6);
    for a in dihedral_angles(regular[0], regular[1], regular[2], regular[3]) {
        assert!((a - expected).abs() < 1e-12);
    }
    // Corner tet: 90 degrees at the three edges at the origin, acos(1/sqrt 3) at the others.
    let d = dihedral_angles(DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z);
    let other = (1.0 / 3f64.sqrt()).acos().to_degrees();
    for (angle, want) in d.iter().zip([90.0, 90.0, 90.0, 60.0, 60.0, 60.0]) {
        let want = if want == 60.0 { other } else { want };
        assert!((angle - want).abs() < 1e-12, "{d:?}");
    }
    // Orientation does not matter.
    assert_eq!(
        dihedral_angles(DVec3::ZERO, DVec3::Y, DVec3::X, DVec3::Z)[5],
        d[4]
    );

    let stats = angle_stats(&unit_square());
    assert_eq!(stats.count, 6);
    assert_eq!((stats.histogram[45], stats.histogram[90]), (4, 2));
    assert_eq!(stats.target_deg, TARGET_ANGLES_2D);
    assert_eq!(stats.above_target, 0);
    assert_eq!(stats.min_deg, 45.0);
    let first = angle_stats_where(&unit_square(), |e| e == 0);
    assert_eq!(first.count, 3);
    assert_eq!(angle_stats_where(&unit_square(), |_| false).count, 0);
    assert_eq!(stats.quantile(0.0), Some(45.0));
    assert_eq!(stats.quantile(1.0), Some(90.0));
}

/// Random points in [-1, 1]^3 (xorshift).
fn random_points(seed: u64, n: usize) -> Vec<DVec3> {
    let mut state = seed | 1;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    };
    (0..n).map(|_| DVec3::new(next(), next(), next())).collect()
}

#[test]
fn binned_angles_match_exact_angles() {
    fn compare(stats: &AngleStats, exact: &[f64]) {
        let mut histogram = vec![0u64; 180];
        for &a in exact {
            histogram[bin(a)] += 1;
        }
        assert_eq!(stats.count as usize, exact.len());
        assert_eq!(stats.histogram, histogram);
        let min = exact.iter().copied().fold(f64::INFINITY, f64::min);
        let max = exact.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        assert!((stats.min_deg - min).abs() < 1e-12 && (stats.max_deg - max).abs() < 1e-12);
        let (lo, hi) = stats.target_deg;
        assert_eq!(
            stats.below_target as usize,
            exact.iter().filter(|&&a| a < lo).count()
        );
        assert_eq!(
            stats.above_target as usize,
            exact.iter().filter(|&&a| a > hi).count()
        );
    }
    let points = random_points(7, 40_000);
    let tets = TetMesh {
        elements: (0..10_000)
            .map(|t| [0, 1, 2, 3].map(|k| 4 * t + k))
            .collect(),
        regions: vec![Region::Interior; 10_000],
        vertices: points.clone(),
        ..Default::default()
    };
    let exact: Vec<f64> = points
        .chunks(4)
        .flat_map(|p| dihedral_angles(p[0], p[1], p[2], p[3]))
        .collect();
    compare(&angle_stats(&tets), &exact);

    let flat: Vec<DVec3> = points.iter().map(|p| p.truncate().extend(0.0)).collect();
    let triangles = TriMesh {
        elements: (0..13_333).map(|t| [0, 1, 2].map(|k| 3 * t + k)).collect(),
        regions: vec![Region::Interior; 13_333],
        vertices: flat.clone(),
        ..Default::default()
    };
    let exact: Vec<f64> = flat
        .chunks_exact(3)
        .flat_map(|p| triangle_angles(p[0], p[1], p[2]))
        .collect();
    compare(&angle_stats(&triangles), &exact);
    assert!(rough_acos_deg(1.0).abs() < 1e-3 && (rough_acos_deg(-1.0) - 180.0).abs() < 1e-3);
    for k in 0..=1000 {
        let c = k as f64 / 500.0 - 1.0;
        assert!((rough_acos_deg(c) - c.acos().to_degrees()).abs() < 0.01);
    }
}

#[test]
fn relabelling_a_tet_mesh_does_not_change_the_check() {
    let mesh = cube_grid(5, 1.5);
    let options = CheckOptions::with_domain(DVec3::ZERO, DVec3::splat(5.0));
    let n = mesh.vertices.len() as u32;
    let permutation: Vec<u32> = (0..n).map(|v| (v * 97 + 13) % n).collect();
    assert_ne!(n % 97, 0);
    let mut relabelled = mesh.clone();
    for (old, &new) in permutation.iter().enumerate() {
        relabelled.vertices[new as usize] = mesh.vertices[old];
    }
    for t in &mut relabelled.elements {
        *t = t.map(|v| permutation[v as usize]);
    }
    let distance = |p: DVec3| p.x.min(p.y);
    let a = check(&mesh, &options.tolerance(10.0), Some(&distance));
    let b = check(&relabelled, &options.tolerance(10.0), Some(&distance));
    a.assert_valid();
    assert_eq!(
        serde_json::to_string(&a).unwrap(),
        serde_json::to_string(&b).unwrap()
    );
}

#[test]
fn report_serializes() {
    let c = check(&square_annulus(), &CheckOptions::default(), None);
    let json = serde_json::to_value(&c).unwrap();
    assert_eq!(json["interface_faces"], 4);
    assert_eq!(json["angles"]["histogram"].as_array().unwrap().len(), 180);
}

/// Convex hull (counter-clockwise, no collinear points) by the monotone chain.
fn convex_hull(points: &[DVec2]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..points.len()).collect();
    order.sort_by(|&i, &j| {
        points[i]
            .x
            .total_cmp(&points[j].x)
            .then(points[i].y.total_cmp(&points[j].y))
    });
    order.dedup_by(|i, j| points[*i] == points[*j]);
    if order.len() < 3 {
        return order;
    }
    let left = |o: usize, a: usize, b: usize| {
        let c = |i: usize| Coord {
            x: points[i].x,
            y: points[i].y,
        };
        orient2d(c(o), c(a), c(b)) > 0.0
    };
    let mut hull: Vec<usize> = Vec::new();
    for pass in 0..2 {
        let start = hull.len();
        let items: Vec<usize> = if pass == 0 {
            order.clone()
        } else {
            order.iter().rev().copied().collect()
        };
        for i in items {
            while hull.len() >= start + 2 && !left(hull[hull.len() - 2], hull[hull.len() - 1], i) {
                hull.pop();
            }
            hull.push(i);
        }
        hull.pop();
    }
    hull
}

proptest! {
    #[test]
    fn fans_of_convex_polygons_are_valid(
        points in prop::collection::vec((-100.0f64..100.0, -100.0f64..100.0), 3..60),
        seed in any::<u64>(),
    ) {
        let points: Vec<DVec2> = points.into_iter().map(|(x, y)| DVec2::new(x, y)).collect();
        let hull = convex_hull(&points);
        prop_assume!(hull.len() >= 3);
        let elements: Vec<[u32; 3]> =
            (1..hull.len() - 1).map(|i| [hull[0] as u32, hull[i] as u32, hull[i + 1] as u32]).collect();
        let vertices: Vec<DVec3> = points.iter().map(|p| p.extend(0.0)).collect();
        let mut mesh = tri(vertices, elements);
        let options = CheckOptions::default();
        let single = check(&mesh, &options, None);
        single.assert_valid();
        prop_assert_eq!(single.interior_boundary_faces, hull.len());

        // Split into two regions along the fan: both region boundaries are closed loops
        // (the union does not tile a box, so the outer faces are unmatched).
        let split = mesh.elements.len() / 2;
        for r in &mut mesh.regions[split..] {
            *r = Region::Exterior;
        }
        let reference = check(&mesh, &options, None);
        prop_assert_eq!(reference.non_positive + reference.overshared_faces, 0);
        prop_assert_eq!(reference.orientation_conflicts + reference.open_boundary, 0);
        prop_assert_eq!(reference.interface_faces, usize::from(split > 0));
        let lo = points.iter().fold(DVec2::INFINITY, |a, &p| a.min(p));
        let total = reference.measure_interior + reference.measure_exterior;
        let hull_points: Vec<DVec2> = hull.iter().map(|&i| points[i] - lo).collect();
        let shoelace: f64 = (0..hull_points.len())
            .map(|i| hull_points[i].perp_dot(hull_points[(i + 1) % hull_points.len()]) / 2.0)
            .sum();
        prop_assert!((total - shoelace).abs() <= 1e-9 * shoelace.abs().max(1.0));

        // Relabel the vertices with a pseudo-random permutation.
        let n = mesh.vertices.len();
        let mut permutation: Vec<u32> = (0..n as u32).collect();
        let mut state = seed | 1;
        for i in (1..n).rev() {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            permutation.swap(i, (state % (i as u64 + 1)) as usize);
        }
        let mut relabelled = mesh.clone();
        for (old, &new) in permutation.iter().enumerate() {
            relabelled.vertices[new as usize] = mesh.vertices[old];
        }
        for t in &mut relabelled.elements {
            *t = t.map(|v| permutation[v as usize]);
        }
        let permuted = check(&relabelled, &options, None);
        prop_assert_eq!(
            serde_json::to_string(&reference).unwrap(),
            serde_json::to_string(&permuted).unwrap()
        );
    }
}

/// `cargo test --release --lib check:: -- --ignored --nocapture`
#[test]
#[ignore]
fn speed_on_a_million_tets() {
    let k = 56;
    let started = std::time::Instant::now();
    let mesh = cube_grid(k, k as f64 / 3.0);
    let built = started.elapsed();
    let options = CheckOptions::with_domain(DVec3::ZERO, DVec3::splat(k as f64));
    let _ = check(&mesh, &options, None); // warm up
    let mut best = f64::INFINITY;
    let mut result = None;
    for _ in 0..3 {
        let started = std::time::Instant::now();
        let c = check(&mesh, &options, None);
        best = best.min(started.elapsed().as_secs_f64());
        result = Some(c);
    }
    let c = result.unwrap();
    c.assert_valid();
    let centre = DVec3::splat(k as f64 / 2.0);
    let distance = |p: DVec3| (p.distance(centre) - k as f64 / 3.0).abs();
    let started = std::time::Instant::now();
    let with_distance = check(&mesh, &options.tolerance(f64::INFINITY), Some(&distance));
    let distance_time = started.elapsed().as_secs_f64();
    let started = std::time::Instant::now();
    let surface = boundary_surface(&mesh, Region::Interior);
    let boundary_time = started.elapsed().as_secs_f64();
    let started = std::time::Instant::now();
    let faces: Vec<Vec<DVec3>> = surface.iter().map(|t| t.to_vec()).collect();
    let h = hausdorff(&faces, &faces);
    let hausdorff_time = started.elapsed().as_secs_f64();
    println!(
        "{} tets ({} vertices, built in {:.2?}, {} threads): check {:.3} s ({:.0} ns/tet), \
         with distance {:.3} s ({} interface vertices measured, max {:.3}); \
         interior boundary {} triangles in {:.3} s, self-Hausdorff {h:e} in {:.3} s",
        c.elements,
        c.vertices,
        built,
        rayon::current_num_threads(),
        best,
        best * 1e9 / c.elements as f64,
        distance_time,
        c.interface_faces,
        with_distance.max_boundary_distance.unwrap(),
        surface.len(),
        boundary_time,
        hausdorff_time,
    );
}
