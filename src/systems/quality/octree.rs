//! Quality stage (3D): the vertex moves of [`crate::systems::quality`] scored by dihedral
//! angles, with surface vertices projected back onto the surface.

use bevy_ecs::prelude::*;

use crate::mesh::{Region, TetMesh};
use crate::resources::{AngleRange, QualityOutcome};
use crate::resources::{InputBoundary, MeshOutput};
use crate::systems::quality::flips::{flip_listed, tet_score};
use crate::systems::quality::{Mobility, improve, scored_below, vertex_mobility};

use crate::geometry::angles::{dihedral_extremes, dihedral_score, orient3, range_score};

/// Dihedral angle range of each region (interior, exterior) of a tet mesh.
pub fn dihedral_ranges(mesh: &TetMesh) -> [AngleRange; 2] {
    use rayon::prelude::*;
    let target = (crate::TET_MIN_DIHEDRAL, crate::TET_MAX_DIHEDRAL);
    mesh.elements
        .par_iter()
        .zip(&mesh.regions)
        .fold(
            || [AngleRange::EMPTY; 2],
            |mut ranges, (t, region)| {
                let [a, b, c, d] = t.map(|v| mesh.vertices[v as usize]);
                let angles = crate::geometry::angles::dihedral_angles(a, b, c, d);
                let lo = angles.iter().copied().fold(180.0, f64::min);
                let hi = angles.iter().copied().fold(0.0, f64::max);
                ranges[usize::from(*region == Region::Exterior)].add(lo, hi, target);
                ranges
            },
        )
        .reduce(
            || [AngleRange::EMPTY; 2],
            |x, y| [x[0].merge(y[0]), x[1].merge(y[1])],
        )
}

/// Tets whose angles stay this many degrees inside the target range are left alone: the 3D
/// stage is costly (dozens of candidate positions per vertex, each scored over its whole
/// star), so it concentrates on the bad tets.
pub const QUALITY_TARGET: f64 = 0.5;
/// Sweeps over the vertices of bad tets.
pub const QUALITY_SWEEPS: usize = 3;
/// Rounds of flips then moves.
pub const QUALITY_ROUNDS: usize = 3;

/// Lifts tets outside [12.04°, 129.25°] (with a margin) by moving their vertices.
pub fn quality_octree(world: &mut World) -> Result {
    let boundary = world.resource::<InputBoundary>().0.clone();
    let mut mesh = std::mem::take(&mut world.resource_mut::<MeshOutput<4>>().0);
    let mobility = tet_mobility(world, &mesh);
    let keep = world
        .resource::<crate::resources::Settings>()
        .0
        .kept_regions();
    let on_surface = on_surface_test(world);
    let before = super::kept_ranges(dihedral_ranges(&mesh), keep);
    let (moved, flips) = super::improve_by_parts(&mut mesh, &mobility, keep, |part, mobility| {
        // The part's own extremes, not the whole mesh's: a single-region run improves the
        // same parts as `both` (the interface band, then each region) and must move them alike.
        let [inside, outside] = dihedral_ranges(part);
        let extremes = (
            inside.min_deg.min(outside.min_deg),
            inside.max_deg.max(outside.max_deg),
        );
        improve_tets(part, mobility, &*boundary, &on_surface, extremes)
    });
    let after = dihedral_ranges(&mesh);
    world.insert_resource(QualityOutcome::from_ranges(before, after, moved, flips));
    world.resource_mut::<MeshOutput<4>>().0 = mesh;
    Ok(())
}

/// How each vertex of the connect stage's mesh may move: grid points and minimizers by
/// [`vertex_mobility`]; of the vertices connect added, ghosts on the root box stay and points
/// of split faces lie on the surface.
pub fn tet_mobility(world: &mut World, mesh: &TetMesh) -> Vec<Mobility> {
    let mut mobility = vertex_mobility(world, mesh.vertices.len());
    let entity_vertices = world
        .query::<&crate::components::VertexId>()
        .iter(world)
        .count();
    let (lo, hi) = world.resource::<crate::resources::Domain>().bounds();
    let eps = (hi - lo).length() * 1e-12;
    for (m, p) in mobility
        .iter_mut()
        .zip(&mesh.vertices)
        .skip(entity_vertices)
    {
        let on_box = (0..3).any(|a| (p[a] - lo[a]).abs() <= eps || (p[a] - hi[a]).abs() <= eps);
        *m = if on_box {
            Mobility::Fixed
        } else {
            Mobility::OnBoundary
        };
    }
    mobility
}

/// Whether a point lies on the input surface, as the flips need to know.
fn on_surface_test(world: &World) -> impl Fn(glam::DVec3) -> bool + Sync + use<> {
    let boundary = world.resource::<InputBoundary>().0.clone();
    let (lo, hi) = world.resource::<crate::resources::Domain>().bounds();
    let eps_surface = (hi - lo).length() * 1e-10;
    move |p| boundary.distance(p) <= eps_surface
}

/// What the `--no-quality` fallback did to the construction (the report's
/// `construction_untangled`): vertices moved and flips made.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct Untangled {
    pub vertices_moved: usize,
    pub flips: usize,
}

/// The `--no-quality` fallback for inverted tets the construction and the repair rounds left
/// (thin features and sharp edges smaller than a cell): the quality stage's flips and
/// [`untangle`], restricted to the inverted tets and their vertices, so that the output is
/// valid and every other tet is the construction's. Interface vertices stay on the surface.
pub fn untangle_construction(world: &mut World, mesh: &mut TetMesh) -> Untangled {
    let inverted = scored_below(mesh, &tet_score, INVERTED);
    if inverted.is_empty() {
        return Untangled::default();
    }
    let mobility = tet_mobility(world, mesh);
    let on_surface = on_surface_test(world);
    let boundary = world.resource::<InputBoundary>().0.clone();
    let project = |p| boundary.closest(p).point;
    let before = mesh.vertices.clone();
    let (mut flips, mut left) = (0, inverted);
    // Each round widens the patch by one ring of tets around the inverted ones' vertices
    // (those vertices alone were measured stuck on the rotated box, one ring on the dragon at
    // level 7): the quality stage's flips, moves and untangling on that patch only.
    for rings in 1..=UNTANGLE_ROUNDS {
        let (flipped, after) = flip_listed(mesh, &on_surface, INVERTED, 4, &left, INVERTED);
        flips += flipped;
        if after.is_empty() {
            break;
        }
        let mobility = free_one_sided_vertices(mesh, &mobility);
        let mut patch = vec![false; mesh.vertices.len()];
        for &e in &after {
            for v in mesh.elements[e as usize] {
                patch[v as usize] = true;
            }
        }
        super::grow_by_rings(&mesh.elements, &mut patch, rings.saturating_sub(1));
        let near: Vec<u32> = (0..mesh.elements.len() as u32)
            .filter(|&e| {
                let t = mesh.elements[e as usize];
                t.iter().any(|&v| patch[v as usize])
                    && tet_score(t.map(|v| mesh.vertices[v as usize])) < QUALITY_TARGET
            })
            .collect();
        improve(
            mesh,
            &mobility,
            project,
            tet_score,
            QUALITY_TARGET,
            QUALITY_SWEEPS,
            near,
        );
        let stuck = scored_below(mesh, &tet_score, INVERTED);
        untangle(mesh, &mobility, project, 8, &stuck);
        left = scored_below(mesh, &tet_score, INVERTED);
        if left.is_empty() {
            break;
        }
    }
    let vertices_moved = before
        .iter()
        .zip(&mesh.vertices)
        .filter(|(a, b)| a != b)
        .count();
    Untangled {
        vertices_moved,
        flips,
    }
}

/// Rounds of [`untangle_construction`], the patch one ring wider each round.
const UNTANGLE_ROUNDS: usize = 3;

/// Scores below this are inverted or flat tets ([`dihedral_score`] gives -180 for those).
const INVERTED: f64 = -179.0;

/// The quality pass over one part of the mesh (see [`super::improve_by_parts`]): flips, then
/// moves, in rounds; untangling; a last round of flips. `surface_mobility` says how each
/// vertex may move when it touches both regions. A move never takes a tet beyond `extremes`
/// (the construction's smallest and largest dihedral angle), so moves never leave a worse
/// extreme than the construction had (on the ellipsoid at level 4 they traded a construction
/// minimum of 26.1° for 25.1° to lift a 128.8° tet); flips are not bounded so. Returns
/// (vertices moved, flips).
pub fn improve_tets(
    mesh: &mut TetMesh,
    surface_mobility: &[Mobility],
    boundary: &dyn crate::geometry::Boundary,
    on_surface: &(dyn Fn(glam::DVec3) -> bool + Sync),
    extremes: (f64, f64),
) -> (usize, usize) {
    let within = |[a, b, c, d]: [glam::DVec3; 4]| match dihedral_extremes(a, b, c, d) {
        Some((lo, hi)) if lo >= extremes.0 - 1e-9 && hi <= extremes.1 + 1e-9 => range_score(lo, hi),
        _ => -180.0,
    };
    // Flips first: they remove the flat tets vertex moves cannot lift (four vertices on a
    // planar part) and most tets outside the range, far cheaper than the moves. Then moves,
    // and again, since each unlocks configurations for the other.
    // The tets below the moves' target, handed from step to step instead of rescanning the
    // mesh: flips and moves each return the list they leave.
    let (mut flips, mut moved) = (0, 0);
    let mut mobility = surface_mobility.to_vec();
    let mut listed = scored_below(mesh, &tet_score, QUALITY_TARGET);
    for _ in 0..QUALITY_ROUNDS {
        let (flipped, after) = flip_listed(mesh, on_surface, 0.0, 4, &listed, QUALITY_TARGET);
        flips += flipped;
        mobility = free_one_sided_vertices(mesh, surface_mobility);
        let (shifted, after) = improve(
            mesh,
            &mobility,
            |p| boundary.closest(p).point,
            within,
            QUALITY_TARGET,
            QUALITY_SWEEPS,
            after,
        );
        listed = after;
        moved += shifted;
        if flipped + shifted == 0 {
            break;
        }
    }
    if untangle(mesh, &mobility, |p| boundary.closest(p).point, 8, &listed).is_some() {
        listed = scored_below(mesh, &tet_score, 0.0);
    }
    // Then whatever the moves left outside the target range.
    flips += flip_listed(mesh, on_surface, 0.0, 4, &listed, 0.0).0;
    (moved, flips)
}

/// Only vertices where the two regions meet must stay on the surface; a surface vertex whose
/// elements are all on one side may move freely, which frees slivers whose four vertices all
/// lie on the surface. Recomputed after flips, which can change who meets whom.
fn free_one_sided_vertices(mesh: &TetMesh, mobility: &[Mobility]) -> Vec<Mobility> {
    let interface = super::interface_vertices(mesh);
    mobility
        .iter()
        .zip(&interface)
        .map(|(&m, &both)| {
            if m == Mobility::OnBoundary && !both {
                Mobility::Free
            } else {
                m
            }
        })
        .collect()
}

/// Last resort against inverted tets left by the vertex moves: for each vertex of an inverted
/// tet, try positions (the centroid of its star, pattern steps) that lower the number of
/// non-positive tets around it, then raise the worst score. `listed` holds every tet with a
/// negative score (inverted ones among them), so the first look needs no full scan. Returns
/// how many remain inverted, or `None` when none was and the mesh is untouched.
pub fn untangle(
    mesh: &mut TetMesh,
    mobility: &[Mobility],
    project: impl Fn(glam::DVec3) -> glam::DVec3,
    sweeps: usize,
    listed: &[u32],
) -> Option<usize> {
    use glam::DVec3;
    use rayon::prelude::*;
    let inverted = |mesh: &TetMesh| -> Vec<u32> {
        (0..mesh.elements.len() as u32)
            .into_par_iter()
            .filter(|&e| {
                let [a, b, c, d] = mesh.elements[e as usize].map(|v| mesh.vertices[v as usize]);
                orient3(a, b, c, d) <= 0.0
            })
            .collect()
    };
    let mut bad: Vec<u32> = listed
        .iter()
        .copied()
        .filter(|&e| {
            let [a, b, c, d] = mesh.elements[e as usize].map(|v| mesh.vertices[v as usize]);
            orient3(a, b, c, d) <= 0.0
        })
        .collect();
    if bad.is_empty() {
        return None;
    }
    // Built only when something is inverted: most meshes leave here.
    let (offsets, items) = crate::systems::quality::stars(mesh);
    let star = |v: u32| &items[offsets[v as usize] as usize..offsets[v as usize + 1] as usize];
    let evaluate = |mesh: &TetMesh, v: u32, at: DVec3| {
        let mut bad = 0usize;
        let mut worst = f64::INFINITY;
        for &e in star(v) {
            let p = mesh.elements[e as usize].map(|w| {
                if w == v {
                    at
                } else {
                    mesh.vertices[w as usize]
                }
            });
            let s = dihedral_score(p[0], p[1], p[2], p[3]);
            if s <= -180.0 {
                bad += 1;
            }
            worst = worst.min(s);
        }
        (bad, worst)
    };
    let mut directions: Vec<DVec3> = Vec::new();
    for axis in 0..3 {
        for sign in [-1.0, 1.0] {
            let mut d = DVec3::ZERO;
            d[axis] = sign;
            directions.push(d);
        }
    }
    for x in [-1.0, 1.0] {
        for y in [-1.0, 1.0] {
            for z in [-1.0, 1.0] {
                directions.push(DVec3::new(x, y, z).normalize());
            }
        }
    }
    for _ in 0..sweeps {
        let mut vertices: Vec<u32> = bad
            .iter()
            .flat_map(|&e| mesh.elements[e as usize])
            .filter(|&v| mobility[v as usize] != Mobility::Fixed)
            .collect();
        vertices.sort_unstable();
        vertices.dedup();
        for v in vertices {
            let here = mesh.vertices[v as usize];
            let others: Vec<DVec3> = star(v)
                .iter()
                .flat_map(|&e| mesh.elements[e as usize])
                .filter(|&w| w != v)
                .map(|w| mesh.vertices[w as usize])
                .collect();
            let centroid = others.iter().copied().sum::<DVec3>() / others.len().max(1) as f64;
            let shortest = others
                .iter()
                .map(|&p| (p - here).length())
                .fold(f64::INFINITY, f64::min);
            let mut candidates = vec![centroid, (centroid + here) * 0.5];
            for step in [0.5, 0.25, 0.1] {
                candidates.extend(directions.iter().map(|d| here + *d * (step * shortest)));
            }
            let mut best = (evaluate(mesh, v, here), here);
            for mut at in candidates {
                if mobility[v as usize] == Mobility::OnBoundary {
                    at = project(at);
                }
                let (bad, worst) = evaluate(mesh, v, at);
                if bad < best.0.0 || (bad == best.0.0 && worst > best.0.1 + 1e-9) {
                    best = ((bad, worst), at);
                }
            }
            mesh.vertices[v as usize] = best.1;
        }
        bad = inverted(mesh);
        if bad.is_empty() {
            break;
        }
    }
    Some(bad.len())
}
