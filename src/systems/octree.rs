//! Octree cell topology, shared by the 3D stages: the polygon of a leaf face with its hanging
//! nodes, the neighbour across a face, and the ring of cells around an edge.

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

#[cfg(test)]
mod tests {
    use super::*;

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
