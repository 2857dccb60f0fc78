//! The 3D (octree) stages and the octree topology they share: the polygon of a leaf face with
//! its hanging nodes, the neighbour across a face, and the ring of cells around an edge.
//!
//! Refine, balance and adjust of the octree reuse the dimension-independent code in
//! [`crate::systems`]; the files here hold what differs in 3D.

pub mod connect;
pub mod extra_minimizer;
pub mod flips;
pub mod minimize;
pub mod quality;
pub mod refine;

use glam::DVec3;
use smallvec::SmallVec;

use crate::components::keys::ROOT_UNITS;
use crate::components::{CellKey, GridKey};

/// One of the six sides of a cube: the axis of its normal and whether it faces +axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Side {
    pub axis: usize,
    pub positive: bool,
}

impl Side {
    /// All six sides.
    pub const ALL: [Side; 6] = [
        Side {
            axis: 0,
            positive: false,
        },
        Side {
            axis: 0,
            positive: true,
        },
        Side {
            axis: 1,
            positive: false,
        },
        Side {
            axis: 1,
            positive: true,
        },
        Side {
            axis: 2,
            positive: false,
        },
        Side {
            axis: 2,
            positive: true,
        },
    ];

    /// Position in [`Side::ALL`]: the bit of this side in a side mask.
    pub fn index(self) -> usize {
        self.axis * 2 + self.positive as usize
    }

    /// The side facing the other way.
    pub fn opposite(self) -> Side {
        Side {
            axis: self.axis,
            positive: !self.positive,
        }
    }

    /// Unit outward normal.
    pub fn normal(self) -> DVec3 {
        let mut n = DVec3::ZERO;
        n[self.axis] = if self.positive { 1.0 } else { -1.0 };
        n
    }
}

/// The vertices of a cell's side, in cyclic order (counter-clockwise seen from outside the
/// cell): its four corners with the midpoints of its edges inserted where they are grid points.
pub fn face_polygon(
    key: CellKey,
    side: Side,
    is_grid_point: impl Fn(GridKey) -> bool,
) -> SmallVec<[GridKey; 8]> {
    let (a, b, c) = (side.axis, (side.axis + 1) % 3, (side.axis + 2) % 3);
    let s = key.size();
    let h = s / 2;
    let at = |u: u32, v: u32| {
        let mut p = key.origin;
        if side.positive {
            p[a] += s;
        }
        p[b] += u;
        p[c] += v;
        GridKey::new(p)
    };
    // Counter-clockwise in the (b, c) plane faces +a.
    let mut ring: SmallVec<[(u32, u32); 8]> = SmallVec::from_slice(&[
        (0, 0),
        (h, 0),
        (s, 0),
        (s, h),
        (s, s),
        (h, s),
        (0, s),
        (0, h),
    ]);
    if !side.positive {
        ring.reverse();
    }
    ring.iter()
        .enumerate()
        .filter(|&(i, &(u, v))| {
            let is_corner = (u == 0 || u == s) && (v == 0 || v == s);
            let _ = i;
            is_corner || (h > 0 && is_grid_point(at(u, v)))
        })
        .map(|(_, &(u, v))| at(u, v))
        .collect()
}

/// The centre of a cell's side (a grid point only where four finer cells meet on it).
pub fn face_centre(key: CellKey, side: Side) -> GridKey {
    let half = key.size() / 2;
    let mut centre = key.origin;
    centre[(side.axis + 1) % 3] += half;
    centre[(side.axis + 2) % 3] += half;
    if side.positive {
        centre[side.axis] += key.size();
    }
    GridKey::new(centre)
}

/// The other side of the cell that holds the boundary segment (p, q) of `side`'s polygon: the
/// side whose plane both ends lie on.
pub fn side_across_segment(key: CellKey, side: Side, p: GridKey, q: GridKey) -> Side {
    let (p, q) = (p.coords(), q.coords());
    for axis in (0..3).filter(|&a| a != side.axis) {
        for positive in [false, true] {
            let plane = key.origin[axis] + if positive { key.size() } else { 0 };
            if p[axis] == plane && q[axis] == plane {
                return Side { axis, positive };
            }
        }
    }
    unreachable!("segment {p:?}-{q:?} is not on the boundary of {side:?} of {key:?}")
}

/// A finest-unit point just across `side`, at the side's lowest corner: the leaf containing it
/// is the neighbour across that side (when it is not finer). `None` on the root box.
pub fn across_face(key: CellKey, side: Side) -> Option<[u32; 3]> {
    let mut p = key.origin;
    if side.positive {
        p[side.axis] += key.size();
        if p[side.axis] >= ROOT_UNITS {
            return None;
        }
    } else {
        p[side.axis] = p[side.axis].checked_sub(1)?;
    }
    Some(p)
}

/// For a finest edge between grid points `a` and `b`, finest-unit points in the four quadrants
/// around it, counter-clockwise seen from the +axis direction, and the axis. `None` for an
/// edge on the root box.
pub fn edge_quadrants(a: GridKey, b: GridKey) -> Option<(usize, [[u32; 3]; 4])> {
    let (pa, pb) = (a.coords(), b.coords());
    let axis = (0..3).find(|&i| pa[i] != pb[i])?;
    let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
    let mut base = pa;
    base[axis] = pa[axis].min(pb[axis]);
    if base[u] == 0 || base[v] == 0 || base[u] >= ROOT_UNITS || base[v] >= ROOT_UNITS {
        return None;
    }
    let point = |du: bool, dv: bool| {
        let mut p = base;
        if !du {
            p[u] -= 1;
        }
        if !dv {
            p[v] -= 1;
        }
        p
    };
    Some((
        axis,
        [
            point(false, false),
            point(true, false),
            point(true, true),
            point(false, true),
        ],
    ))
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
/// [`crate::check::dihedral_angles`] is the reference; a test keeps the two in step).
pub fn dihedral_score(a: DVec3, b: DVec3, c: DVec3, d: DVec3) -> f64 {
    dihedral_extremes(a, b, c, d).map_or(-180.0, |(lo, hi)| range_score(lo, hi))
}

/// Distance (in degrees) by which the dihedral extremes `lo`, `hi` stay inside
/// [12.04°, 129.25°]; negative outside.
pub fn range_score(lo: f64, hi: f64) -> f64 {
    (lo - crate::TET_MIN_DIHEDRAL).min(crate::TET_MAX_DIHEDRAL - hi)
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
            let angles = crate::check::dihedral_angles(p[0], p[1], p[2], p[3]);
            let lo = angles.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = angles.iter().copied().fold(0.0, f64::max);
            let expected = (lo - crate::TET_MIN_DIHEDRAL).min(crate::TET_MAX_DIHEDRAL - hi);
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

    #[test]
    fn face_polygon_faces_outwards() {
        let cell = CellKey::ROOT.children(3).next().unwrap();
        let domain = crate::resources::Domain {
            dim: 3,
            origin: DVec3::ZERO,
            root_size: 1.0,
        };
        for side in Side::ALL {
            let poly = face_polygon(cell, side, |_| false);
            assert_eq!(poly.len(), 4);
            let p: Vec<DVec3> = poly.iter().map(|&k| domain.position(k)).collect();
            let normal = (p[1] - p[0]).cross(p[2] - p[1]);
            assert!(normal.dot(side.normal()) > 0.0, "{side:?}");
        }
    }

    #[test]
    fn quadrants_surround_the_edge() {
        let a = GridKey::new([8, 8, 8]);
        let b = GridKey::new([8, 8, 12]);
        let (axis, q) = edge_quadrants(a, b).unwrap();
        assert_eq!(axis, 2);
        assert_eq!(q[0], [7, 7, 8]);
        assert_eq!(q[2], [8, 8, 8]);
    }
}
