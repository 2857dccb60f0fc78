//! Refine stage (3D, paper §4.1): split a boundary cell while the feature-sensitive ERROR of
//! its 27 nodes exceeds the tolerance, or while the surface inside it is not one planar piece.

use bevy_ecs::prelude::*;
use glam::DVec3;

use crate::components::CellKey;
use crate::geometry::solid::Solid;
use crate::geometry::surface::DisjointSets;
use crate::resources::{Domain, Settings, SolidInput};
use crate::systems::refine::refine_with;

/// Largest angle between a triangle's normal in a cell and their mean before the surface in
/// the cell no longer counts as one (near-)planar piece.
pub const PLANARITY_DEG: f64 = 30.0;

/// ERROR = Σ over the 27 nodes of |f(P) - f̃(P)| / |∇f̃(P)|, with f the signed distance and f̃
/// its trilinear interpolation from the 8 corners.
/// Stops summing once the error passes `stop` (the caller only asks whether it does).
pub fn feature_error(solid: &Solid, lo: DVec3, size: f64, stop: f64) -> f64 {
    let mut corner = [0.0f64; 8];
    for (k, value) in corner.iter_mut().enumerate() {
        let offset = DVec3::new((k & 1) as f64, (k >> 1 & 1) as f64, (k >> 2 & 1) as f64);
        *value = solid.signed_distance_fast(lo + offset * size);
    }
    let mut error = 0.0;
    for i in 0..3 {
        for j in 0..3 {
            for k in 0..3 {
                let t = DVec3::new(i as f64, j as f64, k as f64) * 0.5;
                if (i | j | k) & 1 == 0 {
                    continue; // corners are exact
                }
                let (mut value, mut gradient) = (0.0, DVec3::ZERO);
                for (c, &d) in corner.iter().enumerate() {
                    let bit = |axis: usize| (c >> axis & 1) as f64;
                    let w = |axis: usize| {
                        if bit(axis) == 1.0 {
                            t[axis]
                        } else {
                            1.0 - t[axis]
                        }
                    };
                    let dw = |axis: usize| if bit(axis) == 1.0 { 1.0 } else { -1.0 };
                    value += d * w(0) * w(1) * w(2);
                    gradient += DVec3::new(
                        dw(0) * w(1) * w(2),
                        w(0) * dw(1) * w(2),
                        w(0) * w(1) * dw(2),
                    ) * d;
                }
                let gradient = gradient.length() / size;
                let truth = solid.signed_distance_fast(lo + t * size);
                error += (truth - value).abs() / gradient.max(0.25);
                if error > stop {
                    return error;
                }
            }
        }
    }
    error
}

/// True when the triangles in the cell bend more than [`PLANARITY_DEG`] from their mean normal.
pub fn not_planar(solid: &Solid, triangles: &[u32]) -> bool {
    if triangles.len() <= 1 {
        return false;
    }
    let mean = triangles
        .iter()
        .map(|&t| {
            let [a, b, c] = solid.triangle(t);
            (b - a).cross(c - a)
        })
        .sum::<DVec3>()
        .normalize_or_zero();
    let limit = PLANARITY_DEG.to_radians().cos();
    triangles.iter().any(|&t| solid.normal(t).dot(mean) < limit)
}

/// True when the triangles in the cell are not connected through shared vertices: two
/// pieces of surface (two shells, or two sides of a thin part) pass through the cell.
/// Union-find over the triangles, joined through their sorted (vertex, triangle) pairs:
/// O(n log n), since a coarse cell can hold thousands of triangles.
pub fn disconnected(solid: &Solid, triangles: &[u32]) -> bool {
    if triangles.len() <= 1 {
        return false;
    }
    let mut pairs: Vec<(u32, u32)> = Vec::with_capacity(triangles.len() * 3);
    for (i, &t) in triangles.iter().enumerate() {
        for v in solid.surface.triangles[t as usize] {
            pairs.push((v, i as u32));
        }
    }
    pairs.sort_unstable();
    let mut sets = DisjointSets::new(triangles.len());
    let mut pieces = triangles.len();
    for w in pairs.windows(2) {
        if w[0].0 == w[1].0 && sets.union(w[0].1, w[1].1) {
            pieces -= 1;
        }
    }
    pieces > 1
}

/// How many levels beyond `max_level` topology refinement (two surface pieces in one cell)
/// may go. The paper wants topology preserved at any depth, but 6 extra levels were measured
/// to leave 17 inverted tets on the bunny's ears (default level 6), so for now it stops at
/// `max_level` like the other rules (docs/design.md).
pub const TOPOLOGY_EXTRA_LEVELS: u8 = 0;

/// The octree rule: split below `min_level`; between `min_level` and `max_level`, split a
/// boundary cell when its ERROR exceeds the tolerance (relative to the bounding-box diagonal)
/// or its surface is not planar; up to [`TOPOLOGY_EXTRA_LEVELS`] beyond `max_level`, split a
/// cell that two separate surface pieces pass through.
pub fn refine_octree(world: &mut World) -> Result {
    let settings = world.resource::<Settings>().0.clone();
    let domain = *world.resource::<Domain>();
    let solid = world.resource::<SolidInput>().0.clone();
    let min_level = settings.min_level.max(2);
    let (lo, hi) = solid.surface.bounding_box();
    let threshold = settings.tolerance * (hi - lo).length();
    let min_split = super::MinLevel::new(world);
    refine_with(world, |key: CellKey, triangles| {
        if key.level < min_level {
            return min_split.splits(key);
        }
        if triangles.is_empty() {
            return false;
        }
        let topology_limit =
            (settings.max_level + TOPOLOGY_EXTRA_LEVELS).min(crate::options::LEVEL_LIMIT);
        // (Looking a quarter or half cell beyond the cell, where grid points can be pulled
        // from, separated two spheres 2% apart but made the ellipsoid invalid at level 4 or 5:
        // measured, and left out until the tets in refined gaps are valid.)
        // Cheapest test first: any of them splits the cell.
        if key.level < settings.max_level && not_planar(&solid, triangles) {
            return true;
        }
        if key.level < topology_limit && disconnected(&solid, triangles) {
            return true;
        }
        if key.level >= settings.max_level {
            return false;
        }
        let (lo, _) = domain.cell_box(key);
        feature_error(&solid, lo, domain.cell_size(key), threshold) > threshold
    });
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::surface::{Surface, shapes};

    #[test]
    fn two_shells_are_disconnected_one_is_not() {
        let a = shapes::icosphere(1, DVec3::ZERO, 1.0);
        let b = shapes::icosphere(1, DVec3::new(3.0, 0.0, 0.0), 1.0);
        let offset = a.vertices.len() as u32;
        let mut vertices = a.vertices.clone();
        vertices.extend(&b.vertices);
        let mut triangles = a.triangles.clone();
        triangles.extend(b.triangles.iter().map(|t| t.map(|v| v + offset)));
        let solid = Solid::new(&Surface::new(vertices, triangles)).unwrap();
        let all: Vec<u32> = (0..solid.surface.triangles.len() as u32).collect();
        assert!(disconnected(&solid, &all));
        let first: Vec<u32> = all
            .iter()
            .copied()
            .filter(|&t| solid.triangle(t)[0].x < 1.5)
            .collect();
        assert!(!first.is_empty() && first.len() < all.len());
        assert!(!disconnected(&solid, &first));
    }
}
