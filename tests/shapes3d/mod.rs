//! Closed, outward-oriented test surfaces for the 3D mesher, built in code, with their
//! analytic volumes. Shared by `tests/mesh3d.rs` and `tests/cli3d.rs` (`mod shapes3d;`).
//!
//! Every shape is faceted finer than the cells it is meshed with (icosphere subdivision 5:
//! 20,480 triangles with edges of about 0.03 radius; the cells at level 5 are about 0.1;
//! `Shape::surface_for_level` subdivides once more for levels 6 and up).

#![allow(dead_code)]

use std::f64::consts::PI;
use std::fmt::Write as _;

use dcmesh::geometry::surface::{Surface, shapes};
use glam::DVec3;

/// Icosphere subdivision used by the test shapes.
pub const SUBDIVISIONS: u32 = 5;

/// The test shapes of `tests/mesh3d.rs`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Shape {
    /// Unit sphere at the origin.
    Sphere,
    /// Torus around z, R = 1, r = 0.35.
    Torus,
    /// Ellipsoid with semi-axes (2, 1, 0.6).
    Ellipsoid,
    /// Ball of radius 1 minus a concentric ball of radius 0.5 (the cavity is outside).
    Shell,
    /// Two unit spheres whose gap is 2% of a radius.
    TwoSpheres,
    /// Superellipsoid |x|^8 + |y|^8 + |z|^8 = 1: a cube with rounded edges and corners.
    RoundedCube,
    /// Axis-aligned box 2 x 1 x 0.6 centred at the origin: sharp edges and corners, flat faces
    /// (a CAD part, outside the smooth theory).
    Box,
    /// The same box turned by Euler angles (0.3, 0.5, 0.7): sharp edges across the grid.
    RotatedBox,
    /// An L-shaped block (2 x 2 with a 1.2 x 1.2 notch, 0.6 thick): a concave sharp edge.
    LBlock,
    /// A 2 x 2 x 0.1 plate tilted by 0.4 rad: two sheets closer than the cells at level 5.
    ThinPlate,
}

impl Shape {
    pub const ALL: [Shape; 10] = [
        Shape::Sphere,
        Shape::Torus,
        Shape::Ellipsoid,
        Shape::Shell,
        Shape::TwoSpheres,
        Shape::RoundedCube,
        Shape::Box,
        Shape::RotatedBox,
        Shape::LBlock,
        Shape::ThinPlate,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Shape::Sphere => "sphere",
            Shape::Torus => "torus",
            Shape::Ellipsoid => "ellipsoid",
            Shape::Shell => "shell",
            Shape::TwoSpheres => "two spheres",
            Shape::RoundedCube => "rounded cube",
            Shape::Box => "box",
            Shape::RotatedBox => "rotated box",
            Shape::LBlock => "L block",
            Shape::ThinPlate => "thin plate",
        }
    }

    pub fn surface(self) -> Surface {
        match self {
            Shape::Sphere => sphere(),
            Shape::Torus => torus(),
            Shape::Ellipsoid => ellipsoid(),
            Shape::Shell => shell(),
            Shape::TwoSpheres => two_spheres(),
            Shape::RoundedCube => rounded_cube(),
            Shape::Box => cuboid(),
            Shape::LBlock => l_block(),
            Shape::ThinPlate => turned(
                shapes::cuboid(DVec3::new(-1.0, -1.0, -0.05), DVec3::new(1.0, 1.0, 0.05)),
                glam::DMat3::from_rotation_y(0.4),
            ),
            Shape::RotatedBox => turned(
                cuboid(),
                glam::DMat3::from_euler(glam::EulerRot::XYZ, 0.3, 0.5, 0.7),
            ),
        }
    }

    /// The surface faceted finer than the cells of `level`: from level 6 on, the sphere,
    /// ellipsoid and torus of `surface` have facets as large as the cells (level 7 cells of
    /// the sphere are 0.016, its edges 0.03), so they get one subdivision more (4× the
    /// triangles) and stay smooth at cell scale.
    pub fn surface_for_level(self, level: u8) -> Surface {
        let subdivisions = if level >= 6 {
            SUBDIVISIONS + 1
        } else {
            SUBDIVISIONS
        };
        match self {
            Shape::Sphere => sphere_with(subdivisions),
            Shape::Ellipsoid => ellipsoid_with(subdivisions),
            Shape::Torus => torus_with(subdivisions),
            _ => self.surface(),
        }
    }

    /// Volume of the exact (smooth) solid.
    pub fn analytic_volume(self) -> f64 {
        let ball = |r: f64| 4.0 / 3.0 * PI * r * r * r;
        match self {
            Shape::Sphere => ball(1.0),
            Shape::Torus => 2.0 * PI * PI * TORUS_R * TORUS_MINOR * TORUS_MINOR,
            Shape::Ellipsoid => 4.0 / 3.0 * PI * 2.0 * 1.0 * 0.6,
            Shape::Shell => ball(1.0) - ball(0.5),
            Shape::TwoSpheres => 2.0 * ball(1.0),
            Shape::RoundedCube => superellipsoid_volume(SUPER_P),
            Shape::Box | Shape::RotatedBox => 2.0 * 1.0 * 0.6,
            Shape::LBlock => (4.0 - 1.2 * 1.2) * 0.6,
            Shape::ThinPlate => 2.0 * 2.0 * 0.1,
        }
    }
}

pub const TORUS_R: f64 = 1.0;
pub const TORUS_MINOR: f64 = 0.35;
/// Gap between the two spheres, in radii.
pub const TWO_SPHERES_GAP: f64 = 0.02;
/// Exponent of the rounded cube.
pub const SUPER_P: f64 = 8.0;

/// The L-shaped polygon (0,0) (2,0) (2,0.8) (0.8,0.8) (0.8,2) (0,2) extruded to z in [0, 0.6];
/// caps are fans from (0.4, 0.4), which sees every edge.
pub fn l_block() -> Surface {
    let polygon = [
        (0.0, 0.0),
        (2.0, 0.0),
        (2.0, 0.8),
        (0.8, 0.8),
        (0.8, 2.0),
        (0.0, 2.0),
    ];
    let n = polygon.len() as u32;
    let mut vertices: Vec<DVec3> = Vec::new();
    for z in [0.0, 0.6] {
        vertices.extend(polygon.iter().map(|&(x, y)| DVec3::new(x, y, z)));
    }
    vertices.push(DVec3::new(0.4, 0.4, 0.0));
    vertices.push(DVec3::new(0.4, 0.4, 0.6));
    let (bottom, top) = (2 * n, 2 * n + 1);
    let mut triangles = Vec::new();
    for i in 0..n {
        let j = (i + 1) % n;
        triangles.push([i, j, n + j]);
        triangles.push([i, n + j, n + i]);
        triangles.push([bottom, j, i]);
        triangles.push([top, n + i, n + j]);
    }
    Surface::new(vertices, triangles)
}

/// The surface with every vertex turned by `turn`.
pub fn turned(mut s: Surface, turn: glam::DMat3) -> Surface {
    for v in &mut s.vertices {
        *v = turn * *v;
    }
    s
}

/// The 2 x 1 x 0.6 box, 12 triangles.
pub fn cuboid() -> Surface {
    shapes::cuboid(DVec3::new(-1.0, -0.5, -0.3), DVec3::new(1.0, 0.5, 0.3))
}

/// Unit sphere, 20,480 triangles.
pub fn sphere() -> Surface {
    sphere_with(SUBDIVISIONS)
}

fn sphere_with(subdivisions: u32) -> Surface {
    shapes::icosphere(subdivisions, DVec3::ZERO, 1.0)
}

/// Torus R = 1, r = 0.35: 256 × 96 quads (chords 0.033 around the axis, 0.023 around the
/// tube), each split in two.
pub fn torus() -> Surface {
    torus_with(SUBDIVISIONS)
}

/// The torus with as many quads as an icosphere of `subdivisions` has triangles, about.
fn torus_with(subdivisions: u32) -> Surface {
    let k = 1 << (subdivisions - SUBDIVISIONS);
    shapes::torus(TORUS_R, TORUS_MINOR, 256 * k, 96 * k)
}

/// An icosphere scaled to semi-axes (2, 1, 0.6).
pub fn ellipsoid() -> Surface {
    ellipsoid_with(SUBDIVISIONS)
}

fn ellipsoid_with(subdivisions: u32) -> Surface {
    let mut s = shapes::icosphere(subdivisions, DVec3::ZERO, 1.0);
    for v in &mut s.vertices {
        *v *= DVec3::new(2.0, 1.0, 0.6);
    }
    s
}

/// The triangles of `s` reversed (normals flipped).
pub fn reversed(mut s: Surface) -> Surface {
    for t in &mut s.triangles {
        t.swap(1, 2);
    }
    s
}

/// The disjoint union of surfaces.
pub fn union(parts: impl IntoIterator<Item = Surface>) -> Surface {
    let mut out = Surface::default();
    for part in parts {
        let base = out.vertices.len() as u32;
        out.vertices.extend(part.vertices);
        out.triangles
            .extend(part.triangles.iter().map(|t| t.map(|v| v + base)));
    }
    out
}

/// Outer sphere r = 1 (outward) and inner sphere r = 0.5 with its triangles reversed, so
/// that its normals point into the cavity: the solid is the shell between them.
pub fn shell() -> Surface {
    union([
        shapes::icosphere(SUBDIVISIONS, DVec3::ZERO, 1.0),
        reversed(shapes::icosphere(SUBDIVISIONS, DVec3::ZERO, 0.5)),
    ])
}

/// Two unit spheres centred at x = ±(1 + gap/2), so that they are `TWO_SPHERES_GAP` apart.
/// (The faceting lies inside the exact spheres, so the faceted gap is a little larger.)
pub fn two_spheres() -> Surface {
    let c = 1.0 + TWO_SPHERES_GAP / 2.0;
    union([
        shapes::icosphere(SUBDIVISIONS, DVec3::new(-c, 0.0, 0.0), 1.0),
        shapes::icosphere(SUBDIVISIONS, DVec3::new(c, 0.0, 0.0), 1.0),
    ])
}

/// The superellipsoid |x|^p + |y|^p + |z|^p = 1 (p = 8): the vertices of an icosphere (6
/// subdivisions, 81,920 triangles, because radial projection stretches the triangles near
/// the rounded edges) projected radially onto it.
pub fn rounded_cube() -> Surface {
    let mut s = shapes::icosphere(6, DVec3::ZERO, 1.0);
    for v in &mut s.vertices {
        let d = *v;
        let norm = (d.x.abs().powf(SUPER_P) + d.y.abs().powf(SUPER_P) + d.z.abs().powf(SUPER_P))
            .powf(1.0 / SUPER_P);
        *v = d / norm;
    }
    s
}

/// Volume of |x|^p + |y|^p + |z|^p <= 1: 8 Γ(1 + 1/p)^3 / Γ(1 + 3/p).
pub fn superellipsoid_volume(p: f64) -> f64 {
    8.0 * gamma(1.0 + 1.0 / p).powi(3) / gamma(1.0 + 3.0 / p)
}

/// Γ(x) for x in [1, 2] by the Lanczos approximation (g = 7, n = 9), ~1e-15 relative.
fn gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + G + 0.5;
    for (i, &c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    (2.0 * PI).sqrt() * t.powf(x + 0.5) * (-t).exp() * a
}

/// Signed volume enclosed by a (closed) surface, positive for outward orientation.
pub fn enclosed_volume(s: &Surface) -> f64 {
    s.triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|v| s.vertices[v as usize]);
            a.dot(b.cross(c)) / 6.0
        })
        .sum()
}

// ---------------------------------------------------------------------------------------
// Writers for the CLI tests
// ---------------------------------------------------------------------------------------

/// Wavefront OBJ text.
pub fn to_obj(s: &Surface) -> String {
    let mut out = String::from("# dcmesh test surface\n");
    for v in &s.vertices {
        writeln!(out, "v {} {} {}", v.x, v.y, v.z).unwrap();
    }
    for t in &s.triangles {
        writeln!(out, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1).unwrap();
    }
    out
}

/// OFF text.
pub fn to_off(s: &Surface) -> String {
    let mut out = format!("OFF\n{} {} 0\n", s.vertices.len(), s.triangles.len());
    for v in &s.vertices {
        writeln!(out, "{} {} {}", v.x, v.y, v.z).unwrap();
    }
    for t in &s.triangles {
        writeln!(out, "3 {} {} {}", t[0], t[1], t[2]).unwrap();
    }
    out
}

/// ASCII STL text.
pub fn to_ascii_stl(s: &Surface) -> String {
    let mut out = String::from("solid test\n");
    for t in &s.triangles {
        let [a, b, c] = t.map(|v| s.vertices[v as usize]);
        let n = (b - a).cross(c - a).normalize_or_zero();
        writeln!(out, "  facet normal {} {} {}", n.x, n.y, n.z).unwrap();
        out.push_str("    outer loop\n");
        for p in [a, b, c] {
            writeln!(out, "      vertex {} {} {}", p.x, p.y, p.z).unwrap();
        }
        out.push_str("    endloop\n  endfacet\n");
    }
    out.push_str("endsolid test\n");
    out
}

/// Binary STL bytes; `announced` overrides the triangle count in the header.
pub fn to_binary_stl(s: &Surface, announced: Option<u32>) -> Vec<u8> {
    let mut out = vec![0u8; 80];
    out[..11].copy_from_slice(b"binary test");
    let count = announced.unwrap_or(s.triangles.len() as u32);
    out.extend_from_slice(&count.to_le_bytes());
    for t in &s.triangles {
        let [a, b, c] = t.map(|v| s.vertices[v as usize]);
        let n = (b - a).cross(c - a).normalize_or_zero();
        for p in [n, a, b, c] {
            for x in [p.x, p.y, p.z] {
                out.extend_from_slice(&(x as f32).to_le_bytes());
            }
        }
        out.extend_from_slice(&[0, 0]);
    }
    out
}
