//! Quadtree cell topology: the boundary polygon of a leaf cell with its hanging nodes, and the
//! neighbour across each of its edges.

use smallvec::SmallVec;

use crate::components::{CellKey, GridKey};

/// One side of a square cell, counter-clockwise from the bottom.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    Bottom,
    Right,
    Top,
    Left,
}

/// A vertex of a cell's boundary polygon and the side of the edge that starts at it.
#[derive(Clone, Copy, Debug)]
pub struct PolygonVertex {
    pub key: GridKey,
    /// Side of the edge from this vertex to the next one.
    pub side: Side,
}

/// The cell's boundary polygon, counter-clockwise from the lowest corner: its four corners,
/// with the midpoint of a side inserted where a finer neighbour makes it a grid point
/// (`is_grid_point` tells which keys exist).
pub fn cell_polygon(
    key: CellKey,
    is_grid_point: impl Fn(GridKey) -> bool,
) -> SmallVec<[PolygonVertex; 8]> {
    let [x, y, _] = key.origin;
    let s = key.size();
    let h = s / 2;
    let corners = [(x, y), (x + s, y), (x + s, y + s), (x, y + s)];
    let mids = [(x + h, y), (x + s, y + h), (x + h, y + s), (x, y + h)];
    let sides = [Side::Bottom, Side::Right, Side::Top, Side::Left];
    let mut polygon = SmallVec::new();
    for k in 0..4 {
        let corner = GridKey::new([corners[k].0, corners[k].1, 0]);
        polygon.push(PolygonVertex {
            key: corner,
            side: sides[k],
        });
        let mid = GridKey::new([mids[k].0, mids[k].1, 0]);
        if h > 0 && is_grid_point(mid) {
            polygon.push(PolygonVertex {
                key: mid,
                side: sides[k],
            });
        }
    }
    polygon
}

/// A finest-unit point just across `side` of the cell, next to the edge that starts at `from`
/// and ends at `to`: the leaf containing it is the neighbour sharing that edge.
/// `None` on the root box.
pub fn across(key: CellKey, side: Side, from: GridKey, to: GridKey) -> Option<[u32; 3]> {
    let [x, y, _] = key.origin;
    let s = key.size();
    let (a, b) = (from.coords(), to.coords());
    let along_x = a[0].min(b[0]);
    let along_y = a[1].min(b[1]);
    match side {
        Side::Bottom => y.checked_sub(1).map(|yy| [along_x, yy, 0]),
        Side::Right => Some([x + s, along_y, 0]),
        Side::Top => Some([along_x, y + s, 0]),
        Side::Left => x.checked_sub(1).map(|xx| [xx, along_y, 0]),
    }
    .filter(|p| {
        p[0] < crate::components::keys::ROOT_UNITS && p[1] < crate::components::keys::ROOT_UNITS
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn polygon_includes_hanging_nodes_in_order() {
        let cell = CellKey::ROOT.children(2).next().unwrap();
        let s = cell.size();
        let hanging = GridKey::new([s, s / 2, 0]);
        let polygon = cell_polygon(cell, |k| k == hanging);
        let keys: Vec<_> = polygon.iter().map(|v| v.key.coords()).collect();
        assert_eq!(
            keys,
            vec![[0, 0, 0], [s, 0, 0], [s, s / 2, 0], [s, s, 0], [0, s, 0]]
        );
        assert_eq!(polygon[2].side, Side::Right);
    }

    #[test]
    fn across_finds_the_neighbour_side() {
        let cell = CellKey::ROOT.children(2).nth(3).unwrap();
        let s = cell.size();
        let p = across(
            cell,
            Side::Left,
            GridKey::new([s, 2 * s, 0]),
            GridKey::new([s, s, 0]),
        );
        assert_eq!(p, Some([s - 1, s, 0]));
        assert_eq!(
            across(
                cell,
                Side::Right,
                GridKey::new([2 * s, s, 0]),
                GridKey::new([2 * s, 2 * s, 0])
            ),
            None
        );
    }
}
