//! Size limits: a run that would make more elements than [`Options::max_elements`] is refused
//! before it allocates them, with a message naming `--max-elements` and the estimate, instead
//! of dying in a failed allocation.
//!
//! The estimate counts leaf cells: before refinement from `min_level` alone (the tree has at
//! least `2^(dim·min_level)` leaves), during refinement before each level is split, and after
//! balancing, before the stages that allocate per grid point and per element.
//!
//! [`Options::max_elements`]: crate::options::Options::max_elements

use std::sync::OnceLock;

use bevy_ecs::prelude::*;

use crate::error::{Error, Result};
use crate::resources::{CellIndex, Domain, Settings};

/// Left by the refine stage when splitting the next level would pass the element limit: the
/// message of the refusal, which the mesher returns.
#[derive(Resource, Debug)]
pub struct SizeRefused(pub String);

/// True (and [`SizeRefused`] inserted) when splitting `count` more leaves would make the tree
/// estimated to pass `Options::max_elements`.
pub fn refuse_split(world: &mut World, count: usize) -> bool {
    let dim = world.resource::<Domain>().dim;
    let leaves = world.resource::<CellIndex>().0.len() as u64;
    let after = leaves.saturating_add((count as u64).saturating_mul((1 << dim) - 1));
    let max = world.resource::<Settings>().0.max_elements;
    match check(elements_for_leaves(dim, after), max, "refining the tree") {
        Ok(()) => false,
        Err(error) => {
            world.insert_resource(SizeRefused(error.to_string()));
            true
        }
    }
}

/// Upper bound of elements per leaf cell in 2D: a leaf side carries at most two grid edges
/// under 2:1 balance, each giving one triangle with the leaf's minimizer, so 8 short of
/// extra minimizers. Measured: 4.4 to 4.5 with both regions
/// (`tests::estimate_bounds_the_element_count`).
pub const ELEMENTS_PER_LEAF_2D: u64 = 8;

/// The same in 3D, measured (the same test): 13.4 with both regions on a sphere at level 5;
/// 24 for margin.
pub const ELEMENTS_PER_LEAF_3D: u64 = 24;

/// Peak memory of a run per element it makes, in bytes, rounded up from peak resident sizes
/// (`/usr/bin/time -v`): a circle at min-level 8, 80 MB for about 200k triangles (400 B); a
/// sphere at level 7, 397 MB for 1.2M tets (330 B); the bunny benchmark, 546 B per tet at
/// level 6. Rounded up to 1 kB; with the per-leaf bounds above the estimate is well above
/// what runs use.
pub const BYTES_PER_ELEMENT: u64 = 1_000;

/// When memory cannot be read (not Linux): assume this much.
const FALLBACK_MEMORY: u64 = 8 << 30;

/// Elements expected from a tree of `leaves` leaf cells in `dim` dimensions (an upper
/// estimate, see [`ELEMENTS_PER_LEAF_2D`]).
pub fn elements_for_leaves(dim: usize, leaves: u64) -> u64 {
    let per_leaf = if dim == 2 {
        ELEMENTS_PER_LEAF_2D
    } else {
        ELEMENTS_PER_LEAF_3D
    };
    leaves.saturating_mul(per_leaf)
}

/// The fewest leaves a tree refined everywhere to `min_level` has.
pub fn leaves_at_level(dim: usize, level: u8) -> u64 {
    1u64.checked_shl(dim as u32 * level as u32)
        .unwrap_or(u64::MAX)
}

/// Refuses `estimate` elements when they are more than `max_elements`.
pub fn check(estimate: u64, max_elements: usize, what: &str) -> Result<()> {
    if estimate <= max_elements as u64 {
        return Ok(());
    }
    Err(Error::TooLarge(format!(
        "{what} would make about {estimate} elements, more than the limit of {max_elements} \
         (--max-elements; the default fits the memory available); lower --max-level or \
         --min-level, or raise --max-elements"
    )))
}

/// The default element limit: the memory a run may use (see [`memory_budget`]) divided by
/// [`BYTES_PER_ELEMENT`]. Read once per process.
pub fn default_max_elements() -> usize {
    static DEFAULT: OnceLock<usize> = OnceLock::new();
    *DEFAULT
        .get_or_init(|| usize::try_from(memory_budget() / BYTES_PER_ELEMENT).unwrap_or(usize::MAX))
}

/// Bytes a run may use: the smaller of the memory available (`MemAvailable` of
/// `/proc/meminfo`) and half the address-space limit (`ulimit -v`; virtual space also holds
/// thread stacks and allocator arenas that never become resident).
pub fn memory_budget() -> u64 {
    let available = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|text| meminfo_available(&text))
        .unwrap_or(FALLBACK_MEMORY);
    let address_space = std::fs::read_to_string("/proc/self/limits")
        .ok()
        .and_then(|text| address_space_limit(&text))
        .map_or(u64::MAX, |limit| limit / 2);
    available.min(address_space)
}

/// `MemAvailable` of `/proc/meminfo`, in bytes.
fn meminfo_available(text: &str) -> Option<u64> {
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// The soft "Max address space" of `/proc/self/limits`, in bytes; `None` when unlimited.
fn address_space_limit(text: &str) -> Option<u64> {
    let line = text.lines().find(|l| l.starts_with("Max address space"))?;
    line.split_whitespace().nth(3)?.parse().ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_the_proc_files() {
        let meminfo = "MemTotal:       24000000 kB\nMemAvailable:   20000000 kB\n";
        assert_eq!(meminfo_available(meminfo), Some(20_000_000 * 1024));
        let limits = "Limit                     Soft Limit           Hard Limit           Units     \n\
                      Max address space         4294967296           unlimited            bytes     \n";
        assert_eq!(address_space_limit(limits), Some(4294967296));
        let unlimited =
            "Max address space         unlimited            unlimited            bytes\n";
        assert_eq!(address_space_limit(unlimited), None);
        assert!(default_max_elements() > 0);
    }

    #[test]
    fn min_level_alone_is_refused_before_any_work() {
        let leaves = leaves_at_level(2, 14);
        assert_eq!(leaves, 1 << 28);
        let error = check(elements_for_leaves(2, leaves), 1_000_000, "min-level 14").unwrap_err();
        let message = error.to_string();
        let estimate = elements_for_leaves(2, leaves).to_string();
        assert!(message.contains("--max-elements") && message.contains(&estimate));
        assert!(check(100, 100, "x").is_ok());
        assert_eq!(leaves_at_level(3, 30), u64::MAX);
    }

    /// A deep max-level with a small limit is stopped inside refine, before the level that
    /// would pass it, with the estimate in the message.
    #[test]
    fn refinement_stops_at_the_limit() {
        let options = crate::Options {
            max_level: 14,
            tolerance: 1e-6,
            max_elements: 20_000,
            ..crate::Options::tri()
        };
        let contours = [crate::shapes::circle(glam::DVec2::ZERO, 1.0)];
        let message = crate::tri::mesh_contours(&contours, &options)
            .err()
            .expect("refused")
            .to_string();
        assert!(
            message.contains("refining the tree") && message.contains("20000"),
            "{message}"
        );
    }

    /// Leaves of the final tree times the per-leaf bound is at least the elements made (both
    /// regions), on curves and surfaces of different kinds; prints the measured ratios.
    #[test]
    fn estimate_bounds_the_element_count() {
        use crate::components::Cell;
        use crate::{Options, RegionSelection, shapes};
        use glam::{DVec2, DVec3};
        let leaves = |p: &mut crate::Pipeline| {
            let world = p.world_mut();
            world.query::<&Cell>().iter(world).count() as u64
        };
        let cases_2d = [
            (vec![shapes::circle(DVec2::ZERO, 1.0)], 10),
            (vec![shapes::circle(DVec2::ZERO, 1.0)], 13),
            (shapes::annulus(1.0, 0.5), 10),
            (vec![shapes::flower(0.3, 5.0)], 12),
            (shapes::two_circles(0.02), 10),
        ];
        for (contours, max_level) in cases_2d {
            let options = Options {
                region: RegionSelection::Both,
                max_level,
                ..Options::tri()
            };
            let curve = crate::tri::curve_from_contours(&contours, &options).unwrap();
            let mut pipeline = crate::tri::pipeline(curve, &options).unwrap();
            let result = crate::mesher::run::<3>(&mut pipeline, &options).unwrap();
            result.check().assert_valid();
            let (elements, leaves) = (result.mesh.elements.len() as u64, leaves(&mut pipeline));
            eprintln!(
                "2D level {max_level}: {:.2} elements per leaf",
                elements as f64 / leaves as f64
            );
            assert!(elements_for_leaves(2, leaves) >= elements);
        }
        let surface = crate::geometry::surface::shapes::icosphere(3, DVec3::ZERO, 1.0);
        for max_level in [5, 6] {
            let options = Options {
                region: RegionSelection::Both,
                max_level,
                ..Options::tet()
            };
            let solid = crate::tet::solid_from_surface(&surface).unwrap();
            let mut pipeline = crate::tet::pipeline(solid, &options).unwrap();
            let result = crate::mesher::run::<4>(&mut pipeline, &options).unwrap();
            result.check().assert_valid();
            let (elements, leaves) = (result.mesh.elements.len() as u64, leaves(&mut pipeline));
            eprintln!(
                "3D level {max_level}: {:.2} elements per leaf",
                elements as f64 / leaves as f64
            );
            assert!(elements_for_leaves(3, leaves) >= elements);
        }
    }
}
