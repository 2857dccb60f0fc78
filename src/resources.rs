//! Resources: what is global to a run (options, domain, input geometry, indices, output).

use std::sync::Arc;

use bevy_ecs::prelude::*;
use glam::DVec3;
use rustc_hash::FxHashMap;

use crate::components::keys::{CellKey, GridKey, ROOT_UNITS};
use crate::geometry::Boundary;
use crate::mesh::Mesh;
use crate::options::Options;

/// The options of the run.
#[derive(Resource, Clone, Debug)]
pub struct Settings(pub Options);

/// The root box and the mapping from integer keys to coordinates.
#[derive(Resource, Clone, Copy, Debug)]
pub struct Domain {
    /// 2 (quadtree) or 3 (octree).
    pub dim: usize,
    /// Lowest corner of the root cell.
    pub origin: DVec3,
    /// Side of the root cell.
    pub root_size: f64,
}

impl Domain {
    /// A square (cube) root around the box [lo, hi], with a margin of a quarter of the largest
    /// extent on each side so that cells touching the root box never see the boundary.
    pub fn around(dim: usize, lo: DVec3, hi: DVec3) -> Domain {
        let extent = (hi - lo).max_element();
        let root_size = extent * 1.5;
        let mut origin = (lo + hi) * 0.5 - DVec3::splat(root_size * 0.5);
        if dim == 2 {
            origin.z = 0.0;
        }
        Domain {
            dim,
            origin,
            root_size,
        }
    }

    /// The root box of a run: `bbox` when given (it must be a square, or cube, that contains
    /// the input [lo, hi] strictly), otherwise [`Domain::around`] the input.
    pub fn for_input(
        dim: usize,
        lo: DVec3,
        hi: DVec3,
        bbox: Option<([f64; 3], [f64; 3])>,
    ) -> crate::Result<Domain> {
        let Some((box_lo, box_hi)) = bbox else {
            return Ok(Domain::around(dim, lo, hi));
        };
        let (box_lo, box_hi) = (DVec3::from(box_lo), DVec3::from(box_hi));
        let bad = |why: String| Err(crate::Error::Options(format!("box: {why}")));
        let extent = (box_hi - box_lo).truncate().extend(if dim == 3 {
            box_hi.z - box_lo.z
        } else {
            box_hi.x - box_lo.x
        });
        if !(box_lo.is_finite() && box_hi.is_finite()) || extent.min_element() <= 0.0 {
            return bad("every upper coordinate must exceed the lower one".into());
        }
        let side = extent.max_element();
        if extent.min_element() < side * (1.0 - 1e-9) {
            return bad(format!(
                "the tree's root cell is a {}: all sides must be equal (they are {})",
                if dim == 3 { "cube" } else { "square" },
                (0..dim)
                    .map(|a| extent[a].to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
        if (0..dim).any(|a| lo[a] <= box_lo[a] || hi[a] >= box_hi[a]) {
            let fmt = |p: DVec3| {
                (0..dim)
                    .map(|a| format!("{}", p[a]))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            return bad(format!(
                "it does not contain the input, whose bounds are ({}) to ({})",
                fmt(lo),
                fmt(hi)
            ));
        }
        let mut origin = box_lo;
        if dim == 2 {
            origin.z = 0.0;
        }
        Ok(Domain {
            dim,
            origin,
            root_size: side,
        })
    }

    /// Length of one finest unit.
    pub fn unit(&self) -> f64 {
        self.root_size / ROOT_UNITS as f64
    }

    /// Coordinates of a grid point before it is adjusted.
    pub fn position(&self, key: GridKey) -> DVec3 {
        let c = key.coords();
        let p = self.origin + DVec3::new(c[0] as f64, c[1] as f64, c[2] as f64) * self.unit();
        if self.dim == 2 { p.with_z(0.0) } else { p }
    }

    /// Side length of a cell.
    pub fn cell_size(&self, key: CellKey) -> f64 {
        self.root_size / (1u64 << key.level) as f64
    }

    /// Lowest and highest corner of a cell.
    pub fn cell_box(&self, key: CellKey) -> (DVec3, DVec3) {
        let lo = self.position(GridKey::new(key.origin));
        let mut hi = lo + DVec3::splat(self.cell_size(key));
        if self.dim == 2 {
            hi.z = 0.0;
        }
        (lo, hi)
    }

    /// Centre of a cell.
    pub fn cell_center(&self, key: CellKey) -> DVec3 {
        let (lo, hi) = self.cell_box(key);
        (lo + hi) * 0.5
    }

    /// Lower and upper corner of the root box.
    pub fn bounds(&self) -> (DVec3, DVec3) {
        self.cell_box(CellKey::ROOT)
    }
}

/// The input boundary, behind the queries both dimensions share.
#[derive(Resource, Clone)]
pub struct InputBoundary(pub Arc<dyn Boundary>);

/// Leaf cells by key.
#[derive(Resource, Default, Debug)]
pub struct CellIndex(pub FxHashMap<CellKey, Entity>);

impl CellIndex {
    /// The leaf containing the finest-unit point `p` (half-open cells), searching levels
    /// outwards from `hint`.
    pub fn leaf_at(&self, p: [u32; 3], hint: u8) -> Option<(CellKey, Entity)> {
        if p.iter().any(|&c| c >= ROOT_UNITS) {
            return None;
        }
        let deepest = crate::options::LEVEL_LIMIT + 2;
        let order = std::iter::once(hint)
            .chain((1..=deepest).flat_map(|d| {
                [hint.checked_add(d), hint.checked_sub(d)]
                    .into_iter()
                    .flatten()
            }))
            .filter(|&l| l <= deepest);
        for level in order {
            let key = CellKey::containing(p, level);
            if let Some(&e) = self.0.get(&key) {
                return Some((key, e));
            }
        }
        None
    }
}

/// Grid points by key.
#[derive(Resource, Default, Debug)]
pub struct GridIndex(pub FxHashMap<GridKey, Entity>);

/// The elements built by the connect stage, before the region filter.
#[derive(Resource, Default, Debug)]
pub struct MeshOutput<const N: usize>(pub Mesh<N>);

/// Cells that a later stage found too coarse to build valid elements in; the refine stage
/// splits them when the pipeline is run again.
#[derive(Resource, Default, Debug)]
pub struct RefineRequests(pub Vec<CellKey>);

/// Sharp corners of the 2D curve (point indices, sorted) that a minimize run found cut off by
/// a cell too coarse for the tolerance: from then on, refine splits the cells holding them
/// until the cut is within it ([`crate::geometry::curve::Curve::corner_cut`]).
#[derive(Resource, Default, Debug)]
pub struct CutCorners(pub Vec<u32>);

/// The 2D input curve, for the quadtree-specific stages.
#[derive(Resource, Clone)]
pub struct CurveInput(pub Arc<crate::geometry::curve::Curve>);

/// How many mesh vertices have been numbered so far (grid points first, then minimizers).
#[derive(Resource, Default, Debug, Clone, Copy)]
pub struct VertexCount(pub u32);

/// The 3D input surface, for the octree-specific stages.
#[derive(Resource, Clone)]
pub struct SolidInput(pub Arc<crate::geometry::solid::Solid>);

// ---------------------------------------------------------------------------------------------
// Stage outputs read by the report
// ---------------------------------------------------------------------------------------------

/// Smallest and largest angle over a set of elements, and how many of them have an angle
/// outside the guaranteed range.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct AngleRange {
    /// Smallest angle in degrees (+inf, written as null, without elements).
    pub min_deg: f64,
    /// Largest angle in degrees (-inf, written as null, without elements).
    pub max_deg: f64,
    /// Number of elements.
    pub elements: usize,
    /// Elements with an angle outside the guaranteed range.
    pub outside: usize,
}

impl AngleRange {
    /// The range of no element.
    pub const EMPTY: AngleRange = AngleRange {
        min_deg: f64::INFINITY,
        max_deg: f64::NEG_INFINITY,
        elements: 0,
        outside: 0,
    };

    /// Adds an element with these extreme angles, judged against `target`.
    pub fn add(&mut self, lo: f64, hi: f64, target: (f64, f64)) {
        self.min_deg = self.min_deg.min(lo);
        self.max_deg = self.max_deg.max(hi);
        self.elements += 1;
        self.outside += usize::from(lo < target.0 || hi > target.1);
    }

    /// Whether this range is worse than `other` at an end where it leaves `target`: a larger
    /// maximum inside the target is no loss when the minimum rose out of a sliver.
    pub fn worse_outside(&self, other: &AngleRange, target: (f64, f64)) -> bool {
        (self.min_deg < other.min_deg && self.min_deg < target.0)
            || (self.max_deg > other.max_deg && self.max_deg > target.1)
    }

    /// The range of both sets.
    pub fn merge(self, other: AngleRange) -> AngleRange {
        AngleRange {
            min_deg: self.min_deg.min(other.min_deg),
            max_deg: self.max_deg.max(other.max_deg),
            elements: self.elements + other.elements,
            outside: self.outside + other.outside,
        }
    }
}

impl Default for AngleRange {
    fn default() -> Self {
        AngleRange::EMPTY
    }
}

/// Angle ranges before and after the quality stage, per region, and what the stage changed.
/// The stage runs before the region filter, so each range is over a whole region, which is
/// what the output has when it keeps that region.
#[derive(Resource, Clone, Copy, Debug, Default, serde::Serialize)]
pub struct QualityOutcome {
    /// Smallest and largest angle over both regions, before and after.
    pub min_before: f64,
    pub max_before: f64,
    pub min_after: f64,
    pub max_after: f64,
    /// The interior region before and after.
    pub interior_before: AngleRange,
    pub interior_after: AngleRange,
    /// The exterior region before and after.
    pub exterior_before: AngleRange,
    pub exterior_after: AngleRange,
    /// Vertices moved.
    pub moved: usize,
    /// Edges flipped (2D), or 3-2 / 2-3 flips (3D).
    pub flipped: usize,
}

impl QualityOutcome {
    /// An outcome from the ranges `[interior, exterior]` before and after (the overall fields
    /// follow from them).
    pub fn from_ranges(
        before: [AngleRange; 2],
        after: [AngleRange; 2],
        moved: usize,
        flipped: usize,
    ) -> Self {
        let (b, a) = (before[0].merge(before[1]), after[0].merge(after[1]));
        QualityOutcome {
            min_before: b.min_deg,
            max_before: b.max_deg,
            min_after: a.min_deg,
            max_after: a.max_deg,
            interior_before: before[0],
            interior_after: after[0],
            exterior_before: before[1],
            exterior_after: after[1],
            moved,
            flipped,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::AngleRange;

    fn range(min_deg: f64, max_deg: f64) -> AngleRange {
        AngleRange {
            min_deg,
            max_deg,
            ..AngleRange::EMPTY
        }
    }

    #[test]
    fn worse_only_counts_outside_the_target() {
        let target = (19.47, 141.06);
        let construction = range(8.9, 134.5);
        // The minimum rose into the target, the maximum grew but stays inside: better.
        assert!(!range(20.5, 136.8).worse_outside(&construction, target));
        // Worse below the target, or above it.
        assert!(range(7.0, 130.0).worse_outside(&construction, target));
        assert!(range(20.5, 142.0).worse_outside(&construction, target));
        // Already outside above and no worse there: not worse.
        assert!(!range(20.5, 150.0).worse_outside(&range(8.9, 150.0), target));
    }
}
