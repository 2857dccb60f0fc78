//! Quality stage (after connect): vertex moves that raise the worst angle around a vertex,
//! never invert an element, keep vertices that lie on the input on it (they slide along it)
//! and leave vertices on the root box where they are.
//!
//! The construction alone misses the angle range in a few configurations (a snapped grid point
//! next to a boundary minimizer, DESIGN.md §2b); this stage repairs them locally. The report
//! gives the angle range before and after it. The same loop serves both dimensions: only the
//! element score and the projection differ.

use bevy_ecs::prelude::*;
use glam::DVec3;

use crate::mesh::Mesh;

/// How a vertex may move.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mobility {
    /// On the root box or otherwise pinned.
    Fixed,
    /// On the input boundary: moves are projected back onto it.
    OnBoundary,
    /// Anywhere, as long as no element inverts.
    Free,
}

/// Angle range before and after the quality stage, and how many vertices it moved.
#[derive(Resource, Clone, Copy, Debug, Default, serde::Serialize)]
pub struct QualityOutcome {
    pub min_before: f64,
    pub max_before: f64,
    pub min_after: f64,
    pub max_after: f64,
    pub moved: usize,
}

/// Vertex-to-element adjacency in compressed rows.
fn stars<const N: usize>(mesh: &Mesh<N>) -> (Vec<u32>, Vec<u32>) {
    let mut offsets = vec![0u32; mesh.vertices.len() + 1];
    for e in &mesh.elements {
        for &v in e {
            offsets[v as usize + 1] += 1;
        }
    }
    for i in 0..mesh.vertices.len() {
        offsets[i + 1] += offsets[i];
    }
    let mut fill = offsets.clone();
    let mut items = vec![0u32; offsets[mesh.vertices.len()] as usize];
    for (i, e) in mesh.elements.iter().enumerate() {
        for &v in e {
            items[fill[v as usize] as usize] = i as u32;
            fill[v as usize] += 1;
        }
    }
    (offsets, items)
}

/// Raises the worst element score around vertices whose star has a score below `target`,
/// by trying candidate positions (pattern search, projected for boundary vertices) and keeping
/// the best that improves the star's worst score. `score` is positive when an element is
/// within the angle range, and very negative when it is inverted.
pub fn improve<const N: usize>(
    mesh: &mut Mesh<N>,
    mobility: &[Mobility],
    project: impl Fn(DVec3) -> DVec3,
    score: impl Fn([DVec3; N]) -> f64,
    target: f64,
    sweeps: usize,
) -> usize {
    let (offsets, items) = stars(mesh);
    let dim = Mesh::<N>::DIM;
    let element_score = |mesh: &Mesh<N>, e: u32, v: u32, at: DVec3| {
        let element = mesh.elements[e as usize];
        score(element.map(|w| if w == v { at } else { mesh.vertices[w as usize] }))
    };
    let star_score = |mesh: &Mesh<N>, v: u32, at: DVec3| {
        items[offsets[v as usize] as usize..offsets[v as usize + 1] as usize]
            .iter()
            .map(|&e| element_score(mesh, e, v, at))
            .fold(f64::INFINITY, f64::min)
    };
    let mut directions: Vec<DVec3> = Vec::new();
    if dim == 2 {
        for i in 0..8 {
            let t = i as f64 * std::f64::consts::FRAC_PI_4;
            directions.push(DVec3::new(t.cos(), t.sin(), 0.0));
        }
    } else {
        for x in -1..=1 {
            for y in -1..=1 {
                for z in -1..=1 {
                    if (x, y, z) != (0, 0, 0) {
                        directions.push(DVec3::new(x as f64, y as f64, z as f64).normalize());
                    }
                }
            }
        }
    }
    let mut moved = vec![false; mesh.vertices.len()];
    for _ in 0..sweeps {
        // Vertices of elements below the target.
        let mut todo: Vec<u32> = mesh
            .elements
            .iter()
            .filter(|e| score(e.map(|w| mesh.vertices[w as usize])) < target)
            .flat_map(|e| e.iter().copied())
            .filter(|&v| mobility[v as usize] != Mobility::Fixed)
            .collect();
        todo.sort_unstable();
        todo.dedup();
        if todo.is_empty() {
            break;
        }
        let mut changed = false;
        for v in todo {
            let here = mesh.vertices[v as usize];
            let current = star_score(mesh, v, here);
            let star = &items[offsets[v as usize] as usize..offsets[v as usize + 1] as usize];
            let shortest = star
                .iter()
                .flat_map(|&e| mesh.elements[e as usize])
                .filter(|&w| w != v)
                .map(|w| (mesh.vertices[w as usize] - here).length())
                .fold(f64::INFINITY, f64::min);
            let mut best = (current, here);
            let mut step = shortest * 0.3;
            for _ in 0..4 {
                for d in &directions {
                    let mut at = here + *d * step;
                    if mobility[v as usize] == Mobility::OnBoundary {
                        at = project(at);
                    }
                    let s = star_score(mesh, v, at);
                    if s > best.0 + 1e-9 {
                        best = (s, at);
                    }
                }
                step *= 0.5;
            }
            if best.1 != here {
                mesh.vertices[v as usize] = best.1;
                moved[v as usize] = true;
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    moved.iter().filter(|&&m| m).count()
}

/// How each mesh vertex may move, from the grid points' signs and the minimizers' kinds.
pub fn vertex_mobility(world: &mut World, count: usize) -> Vec<Mobility> {
    use crate::components::{GridPoint, Minimizer, Sign, VertexId};
    let dim = world.resource::<crate::resources::Domain>().dim;
    let mut mobility = vec![Mobility::Free; count];
    let mut grid = world.query::<(&VertexId, &GridPoint, &Sign)>();
    for (id, point, sign) in grid.iter(world) {
        mobility[id.0 as usize] = if point.key.on_root_boundary(dim) {
            Mobility::Fixed
        } else if sign.is_zero() {
            Mobility::OnBoundary
        } else {
            Mobility::Free
        };
    }
    let mut minimizers = world.query::<(&VertexId, &Minimizer)>();
    for (id, m) in minimizers.iter(world) {
        if m.on_boundary {
            mobility[id.0 as usize] = Mobility::OnBoundary;
        }
    }
    mobility
}

/// Range of the worst angles of a triangle mesh.
fn triangle_range(mesh: &Mesh<3>) -> (f64, f64) {
    mesh.elements.iter().fold((180.0f64, 0.0f64), |(lo, hi), t| {
        let [a, b, c] = t.map(|v| mesh.vertices[v as usize]);
        (
            lo.min(super::min_angle_2d(a, b, c)),
            hi.max(super::max_angle_2d(a, b, c)),
        )
    })
}

/// The 2D quality system: improves triangles outside [19.47°, 141.06°] (with a margin).
pub fn quality_quadtree(world: &mut World) {
    let curve = world.resource::<crate::resources::CurveInput>().0.clone();
    let mut mesh = std::mem::take(&mut world.resource_mut::<crate::resources::MeshOutput<3>>().0);
    let mobility = vertex_mobility(world, mesh.vertices.len());
    let (min_before, max_before) = triangle_range(&mesh);
    let moved = improve(
        &mut mesh,
        &mobility,
        |p| curve.closest(p.truncate()).point.extend(0.0),
        |[a, b, c]| super::angle_score_2d(a, b, c),
        1.0,
        8,
    );
    let (min_after, max_after) = triangle_range(&mesh);
    world.insert_resource(QualityOutcome {
        min_before,
        max_before,
        min_after,
        max_after,
        moved,
    });
    world.resource_mut::<crate::resources::MeshOutput<3>>().0 = mesh;
}
