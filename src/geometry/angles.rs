//! The one home of the angle bounds and the element formulas: the guaranteed ranges, the
//! exact orientation predicates and measures, the exact angles the checker reports, and the
//! fast scores the stages optimise (tested against the exact angles).

use glam::DVec3;

/// Smallest triangle angle the 2D method guarantees on smooth curves, in degrees.
pub const TRI_MIN_ANGLE: f64 = 19.47;
/// Largest triangle angle the 2D method guarantees on smooth curves, in degrees.
pub const TRI_MAX_ANGLE: f64 = 141.06;
/// Smallest dihedral angle the 3D method aims for on smooth surfaces, in degrees.
pub const TET_MIN_DIHEDRAL: f64 = 12.04;
/// Largest dihedral angle the 3D method aims for on smooth surfaces, in degrees.
pub const TET_MAX_DIHEDRAL: f64 = 129.25;

/// Signed area (N = 3, in the xy plane) or volume (N = 4) of a simplex. The sign is exact
/// (adaptive-precision predicates); NaN when a coordinate is not finite.
#[inline]
pub fn signed_measure<const N: usize>(points: [DVec3; N]) -> f64 {
    const {
        assert!(
            N == 3 || N == 4,
            "signed_measure supports triangles (N = 3) and tetrahedra (N = 4) only"
        )
    }
    if !points.iter().all(|q| q.is_finite()) {
        return f64::NAN;
    }
    let p: &[DVec3] = &points;
    if N == 3 {
        0.5 * orient2(p[0], p[1], p[2])
    } else {
        orient3(p[0], p[1], p[2], p[3]) / 6.0
    }
}

/// Angle between two vectors in radians, accurate near 0 and pi (atan2 of |u x v| and u . v).
#[inline]
pub fn angle_between(u: DVec3, v: DVec3) -> f64 {
    u.cross(v).length().atan2(u.dot(v))
}

/// Corner angles of a triangle in degrees, at `a`, `b` and `c`.
pub fn triangle_angles(a: DVec3, b: DVec3, c: DVec3) -> [f64; 3] {
    [
        angle_between(b - a, c - a).to_degrees(),
        angle_between(c - b, a - b).to_degrees(),
        angle_between(a - c, b - c).to_degrees(),
    ]
}

/// Dihedral angles of a tetrahedron in degrees, at the edges ab, ac, ad, bc, bd, cd (in this
/// order). Independent of the orientation.
pub fn dihedral_angles(a: DVec3, b: DVec3, c: DVec3, d: DVec3) -> [f64; 6] {
    // Normal of the face opposite each vertex, all outward for a positive tetrahedron (all
    // inward for a negative one, which leaves the angles between them unchanged).
    let na = (c - b).cross(d - b);
    let nb = (d - a).cross(c - a);
    let nc = (b - a).cross(d - a);
    let nd = (c - a).cross(b - a);
    let dihedral = |u: DVec3, v: DVec3| (std::f64::consts::PI - angle_between(u, v)).to_degrees();
    [
        dihedral(nc, nd), // ab
        dihedral(nb, nd), // ac
        dihedral(nb, nc), // ad
        dihedral(na, nd), // bc
        dihedral(na, nc), // bd
        dihedral(na, nb), // cd
    ]
}

/// Exact orientation of the triangle (a, b, c) in the xy plane: positive when counter-clockwise.
pub fn orient2(a: DVec3, b: DVec3, c: DVec3) -> f64 {
    robust::orient2d(
        robust::Coord { x: a.x, y: a.y },
        robust::Coord { x: b.x, y: b.y },
        robust::Coord { x: c.x, y: c.y },
    )
}

/// A quality score of a triangle that prefers angles inside the guaranteed range: the distance
/// (in degrees) by which its worst angle stays inside [19.47, 141.06], negative when outside,
/// -180 when not positively oriented. The reference the stages' fast scores are tested
/// against.
pub fn angle_score_2d(a: DVec3, b: DVec3, c: DVec3) -> f64 {
    if orient2(a, b, c) <= 0.0 {
        return -180.0;
    }
    let angles = triangle_angles(a, b, c);
    let lo = angles.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = angles.iter().copied().fold(0.0, f64::max);
    (lo - TRI_MIN_ANGLE).min(TRI_MAX_ANGLE - hi)
}

/// Exact orientation of a tetrahedron: positive when (b - a, c - a, d - a) is right-handed.
pub fn orient3(a: DVec3, b: DVec3, c: DVec3, d: DVec3) -> f64 {
    let coord = |p: DVec3| robust::Coord3D {
        x: p.x,
        y: p.y,
        z: p.z,
    };
    // robust's orient3d is positive when d lies below the plane of a, b, c (counter-clockwise
    // seen from above), i.e. the opposite of the right-handed volume.
    -robust::orient3d(coord(a), coord(b), coord(c), coord(d))
}

/// Distance (in degrees) by which a tetrahedron's dihedral angles stay inside
/// [12.04°, 129.25°]; negative outside, -180 when inverted or flat.
///
/// The quality stage calls this millions of times, so it takes the six cosines from unit face
/// normals and only converts the two extremes to angles (the checker's
/// [`dihedral_angles`] is the reference; a test keeps the two in step).
pub fn dihedral_score(a: DVec3, b: DVec3, c: DVec3, d: DVec3) -> f64 {
    dihedral_extremes(a, b, c, d).map_or(-180.0, |(lo, hi)| range_score(lo, hi))
}

/// Distance (in degrees) by which the dihedral extremes `lo`, `hi` stay inside
/// [12.04°, 129.25°]; negative outside.
pub fn range_score(lo: f64, hi: f64) -> f64 {
    (lo - TET_MIN_DIHEDRAL).min(TET_MAX_DIHEDRAL - hi)
}

/// The smallest and largest dihedral angle of a positive tetrahedron, in degrees; `None` when
/// it is inverted or flat. Fast: see [`dihedral_score`].
pub fn dihedral_extremes(a: DVec3, b: DVec3, c: DVec3, d: DVec3) -> Option<(f64, f64)> {
    if orient3(a, b, c, d) <= 0.0 {
        return None;
    }
    let na = (c - b).cross(d - b).normalize_or_zero();
    let nb = (d - a).cross(c - a).normalize_or_zero();
    let nc = (b - a).cross(d - a).normalize_or_zero();
    let nd = (c - a).cross(b - a).normalize_or_zero();
    // cos(dihedral) = -n_i . n_j for outward normals.
    let cosines = [
        -nc.dot(nd),
        -nb.dot(nd),
        -nb.dot(nc),
        -na.dot(nd),
        -na.dot(nc),
        -na.dot(nb),
    ];
    let largest = cosines.iter().copied().fold(-1.0, f64::max).min(1.0);
    let smallest = cosines.iter().copied().fold(1.0, f64::min).max(-1.0);
    Some((largest.acos().to_degrees(), smallest.acos().to_degrees()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The fast score agrees with the checker's angles on random tets.
    #[test]
    fn dihedral_score_matches_the_checker() {
        let mut seed = 12345u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..2000 {
            let mut p = [DVec3::ZERO; 4];
            for q in &mut p {
                *q = DVec3::new(next(), next(), next());
            }
            if orient3(p[0], p[1], p[2], p[3]) <= 0.0 {
                p.swap(0, 1);
            }
            let angles = dihedral_angles(p[0], p[1], p[2], p[3]);
            let lo = angles.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = angles.iter().copied().fold(0.0, f64::max);
            let expected = (lo - TET_MIN_DIHEDRAL).min(TET_MAX_DIHEDRAL - hi);
            let got = dihedral_score(p[0], p[1], p[2], p[3]);
            assert!(
                (got - expected).abs() < 1e-5,
                "{got} vs {expected} for {p:?}"
            );
        }
    }

    #[test]
    fn orientation_is_right_handed() {
        assert!(orient3(DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z) > 0.0);
        assert!(orient3(DVec3::ZERO, DVec3::Y, DVec3::X, DVec3::Z) < 0.0);
    }
}
