//! Integer keys for cells and grid points, shared by the quadtree (2D) and the octree (3D).
//!
//! Coordinates are counted in units of the finest possible cell, so a grid point has one key
//! whichever cells it is a corner of: grid points are deduplicated by key, never by comparing
//! floats. In 2D the z coordinate is always 0.

/// Deepest level a cell can reach. Coordinates need `MAX_DEPTH + 1` bits per axis.
pub const MAX_DEPTH: u8 = 20;

/// Number of finest units along the side of the root cell.
pub const ROOT_UNITS: u32 = 1 << MAX_DEPTH;

const AXIS_BITS: u32 = 21;
const AXIS_MASK: u64 = (1 << AXIS_BITS) - 1;

/// A cell of the tree: its level (0 = root) and the finest-unit coordinates of its lowest corner.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct CellKey {
    pub level: u8,
    pub origin: [u32; 3],
}

impl CellKey {
    /// The root cell.
    pub const ROOT: CellKey = CellKey {
        level: 0,
        origin: [0; 3],
    };

    /// Side length in finest units.
    pub fn size(self) -> u32 {
        ROOT_UNITS >> self.level
    }

    /// The `2^dim` children, in Morton order (bit 0 = x, bit 1 = y, bit 2 = z).
    pub fn children(self, dim: usize) -> impl Iterator<Item = CellKey> {
        let half = self.size() / 2;
        (0..1u32 << dim).map(move |child| {
            let mut origin = self.origin;
            for (axis, coordinate) in origin.iter_mut().enumerate().take(dim) {
                *coordinate += half * ((child >> axis) & 1);
            }
            CellKey {
                level: self.level + 1,
                origin,
            }
        })
    }

    /// The ancestor at `level` (which must not be deeper than this cell).
    pub fn ancestor(self, level: u8) -> CellKey {
        debug_assert!(level <= self.level);
        let size = ROOT_UNITS >> level;
        CellKey {
            level,
            origin: self.origin.map(|c| c - c % size),
        }
    }

    /// The `2^dim` corner grid points, in Morton order.
    pub fn corners(self, dim: usize) -> impl Iterator<Item = GridKey> {
        let size = self.size();
        (0..1u32 << dim).map(move |corner| {
            let mut p = self.origin;
            for (axis, coordinate) in p.iter_mut().enumerate().take(dim) {
                *coordinate += size * ((corner >> axis) & 1);
            }
            GridKey::new(p)
        })
    }

    /// The cell of the same level displaced by `offset` cells, if it stays inside the root.
    pub fn neighbor(self, offset: [i32; 3]) -> Option<CellKey> {
        let size = self.size() as i64;
        let mut origin = [0u32; 3];
        for axis in 0..3 {
            let c = self.origin[axis] as i64 + offset[axis] as i64 * size;
            if c < 0 || c >= ROOT_UNITS as i64 {
                return None;
            }
            origin[axis] = c as u32;
        }
        Some(CellKey {
            level: self.level,
            origin,
        })
    }

    /// The cell of `level` that contains the finest-unit point `p`.
    pub fn containing(p: [u32; 3], level: u8) -> CellKey {
        let size = ROOT_UNITS >> level;
        CellKey {
            level,
            origin: p.map(|c| c - c % size),
        }
    }

    /// True when the grid point `p` lies in the closed cell.
    pub fn contains_point(self, p: [u32; 3], dim: usize) -> bool {
        let size = self.size();
        (0..dim).all(|a| p[a] >= self.origin[a] && p[a] <= self.origin[a] + size)
    }
}

/// A grid point: finest-unit coordinates packed into one integer.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct GridKey(pub u64);

impl GridKey {
    /// Packs finest-unit coordinates (each at most [`ROOT_UNITS`]).
    pub fn new(p: [u32; 3]) -> GridKey {
        debug_assert!(p.iter().all(|&c| c <= ROOT_UNITS));
        GridKey(p[0] as u64 | (p[1] as u64) << AXIS_BITS | (p[2] as u64) << (2 * AXIS_BITS))
    }

    /// The finest-unit coordinates.
    pub fn coords(self) -> [u32; 3] {
        [
            (self.0 & AXIS_MASK) as u32,
            (self.0 >> AXIS_BITS & AXIS_MASK) as u32,
            (self.0 >> (2 * AXIS_BITS) & AXIS_MASK) as u32,
        ]
    }

    /// True when the point lies on the boundary of the root box.
    pub fn on_root_boundary(self, dim: usize) -> bool {
        self.coords()
            .iter()
            .take(dim)
            .any(|&c| c == 0 || c == ROOT_UNITS)
    }
}

/// All offsets to the `3^dim - 1` face, edge and vertex neighbours.
pub fn neighbor_offsets(dim: usize) -> Vec<[i32; 3]> {
    let range = |axis: usize| if axis < dim { -1..=1 } else { 0..=0 };
    let mut offsets = Vec::new();
    for z in range(2) {
        for y in range(1) {
            for x in range(0) {
                if (x, y, z) != (0, 0, 0) {
                    offsets.push([x, y, z]);
                }
            }
        }
    }
    offsets
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_key_round_trips() {
        let p = [ROOT_UNITS, 12345, 0];
        assert_eq!(GridKey::new(p).coords(), p);
    }

    #[test]
    fn children_tile_the_parent() {
        let parent = CellKey::ROOT.children(3).nth(5).unwrap();
        let kids: Vec<_> = parent.children(3).collect();
        assert_eq!(kids.len(), 8);
        for kid in &kids {
            assert_eq!(kid.ancestor(parent.level), parent);
            assert_eq!(kid.size() * 2, parent.size());
        }
        assert_eq!(parent.children(2).count(), 4);
    }

    #[test]
    fn corners_are_shared_between_neighbours() {
        let a = CellKey::ROOT.children(2).next().unwrap();
        let b = a.neighbor([1, 0, 0]).unwrap();
        let shared = a
            .corners(2)
            .filter(|k| b.corners(2).any(|j| j == *k))
            .count();
        assert_eq!(shared, 2);
        assert!(a.neighbor([-1, 0, 0]).is_none());
    }

    #[test]
    fn offsets_count() {
        assert_eq!(neighbor_offsets(2).len(), 8);
        assert_eq!(neighbor_offsets(3).len(), 26);
    }
}
