//! Connect stage (2D, paper §3.3 and Fig. 4): triangles around every grid edge.
//!
//! Each leaf cell is a fan from its minimizer over the edges of its polygon. For an inner edge
//! (ends on one side, or one end snapped) the fan triangle (a, b, m) stays. For a sign-change
//! edge the two fan triangles of the cells on either side form a quad (a, m, b, m'), which is
//! split on the diagonal m m' instead: (a, m', m) goes to a's side, (b, m, m') to b's. The
//! interface between the regions is then the chain of minimizers on the curve.
//!
//! Regions: a triangle takes the side of its grid points. An edge with both ends snapped takes
//! its cell's side when the cell is not a boundary cell, and otherwise the side of the curve
//! its triangle's centroid falls on (docs/method.md §2b), so that a minimizer off the curve is only
//! ever surrounded by triangles of one region. With touching polygons a side is a material
//! label ([`Sign::label`]): the same rules then separate every pair of materials, and the
//! labels go out as the mesh's materials for the mesher to name.

use bevy_ecs::prelude::*;
use glam::DVec3;
use rayon::prelude::*;
use smallvec::SmallVec;

use crate::components::{CellMinimizers, ExtraSides, Position, Sign, VertexId};
use crate::mesh::{Region, TriMesh};
use crate::regions::Materials;
use crate::resources::{CurveInput, MeshOutput, VertexCount};

use crate::geometry::angles::orient2;
use crate::systems::GridSample;
use crate::systems::adjust::GridTable;
use crate::systems::minimize::CellClass;
use crate::systems::minimize::quadtree::{QuadCells, is_inner, is_sign_change, on_vertex};
use crate::systems::quality::quadtree::fast_score_2d;

/// What connect needs of a cell's minimizers: (position, vertex) of the primary one and of the
/// extra one, and the extra sides.
type CellApexes = ((DVec3, u32), Option<(DVec3, u32)>, u32);

/// The apex (position, vertex) of polygon edge k of a cell: its extra minimizer when the edge is
/// one of the extra sides, else its minimizer.
fn edge_apex(&(primary, extra, mask): &CellApexes, k: usize) -> (DVec3, u32) {
    match extra {
        Some(e) if mask >> k & 1 == 1 => e,
        _ => primary,
    }
}

/// Where an edge (a, b) has one end snapped, its two cones (a, b, m) and (b, a, m') (m in the
/// cell on the left of a -> b) may be split on the diagonal m m' instead, as the paper's rule
/// for an edge whose ends have different signs does: (a, m', m) and (b, m, m'). Taken when both
/// are positive and the worse is better than the worse cone. The cone's angle at the snapped
/// end is set by the other end's distance to the curve, which at a 2:1 level change is a
/// quarter of the edge (measured: 14.2° on the flower at 1e-5; split, 39°).
/// Called with `a` the end of smaller key, so both cells decide alike.
pub fn split_on_diagonal(a: DVec3, b: DVec3, m: DVec3, other: DVec3) -> bool {
    if orient2(a, other, m) <= 0.0 || orient2(b, m, other) <= 0.0 {
        return false;
    }
    let cones = fast_score_2d(a, b, m).min(fast_score_2d(b, a, other));
    let split = fast_score_2d(a, other, m).min(fast_score_2d(b, m, other));
    split > cones
}

/// The far apex to split the cone (a, b, apex) with, if the edge has one end snapped, `other`
/// (the cell across's apex) is given and [`split_on_diagonal`] takes the split. The minimize
/// and extra-minimizer stages score their choices with the same decision.
pub fn split_partner(
    a: &GridSample,
    b: &GridSample,
    apex: DVec3,
    other: Option<DVec3>,
) -> Option<DVec3> {
    let other = other?;
    let (p, q) = (a.position, b.position);
    let one_side = a.sign.is_zero() != b.sign.is_zero() || is_inner(a, b);
    if !one_side || [p, q].contains(&other) || [p, q].contains(&apex) {
        return None;
    }
    let split = if a.key < b.key {
        split_on_diagonal(p, q, apex, other)
    } else {
        split_on_diagonal(q, p, other, apex)
    };
    split.then_some(other)
}

/// The region of each polygon edge's fan triangle when the centroid rule for edges with both
/// ends snapped would pinch the minimizer `m` of a boundary cell (its triangles change region
/// more than twice around it), with those edges taking the region of the triangles on both
/// sides of them instead; `None` when nothing is pinched or that does not help. A tip whose
/// apex lies just beyond the cell (within [`APEX_REACH`](crate::systems::refine::quadtree::APEX_REACH),
/// so one piece) snaps the corners of that side onto its two sides; the triangle over them
/// then lies in the tip, while the minimizer on one side also joins the sign-change triangles
/// of both sides (Uzbekistan at level 10 needed the shifted-box retry for it). Only meshes that
/// would be invalid change.
fn unpinched_regions(
    samples: &[GridSample],
    m: DVec3,
    class: CellClass,
    region: impl Fn(usize) -> u32,
) -> Option<SmallVec<[u32; 8]>> {
    let n = samples.len();
    if class != CellClass::Boundary || samples.iter().any(|s| s.position == m) {
        return None;
    }
    let both_snapped = |k: usize| samples[k].sign.is_zero() && samples[(k + 1) % n].sign.is_zero();
    let mut regions: SmallVec<[u32; 8]> = (0..n).map(&region).collect();
    // The regions met going around m: a sign-change edge gives its two ends' regions.
    let changes = |regions: &[u32]| {
        let ring: SmallVec<[u32; 16]> = (0..n)
            .flat_map(|k| {
                let (a, b) = (&samples[k], &samples[(k + 1) % n]);
                if is_sign_change(a, b) {
                    [a.sign.label(), b.sign.label()].into_iter().take(2)
                } else {
                    [regions[k], regions[k]].into_iter().take(1)
                }
            })
            .collect();
        (0..ring.len())
            .filter(|&i| ring[i] != ring[(i + 1) % ring.len()])
            .count()
    };
    if changes(&regions) <= 2 {
        return None;
    }
    let before = regions.clone();
    let side_of = |k: usize, first: bool| {
        let (a, b) = (&samples[k], &samples[(k + 1) % n]);
        if is_sign_change(a, b) {
            if first {
                a.sign.label()
            } else {
                b.sign.label()
            }
        } else {
            before[k]
        }
    };
    let mut changed = false;
    for k in (0..n).filter(|&k| both_snapped(k)) {
        let (previous, next) = (side_of((k + n - 1) % n, false), side_of((k + 1) % n, true));
        if previous == next && regions[k] != previous {
            regions[k] = previous;
            changed = true;
        }
    }
    (changed && changes(&regions) <= 2).then_some(regions)
}

/// Builds all triangles and the vertex array.
pub fn connect_quadtree(world: &mut World) -> Result {
    QuadCells::refresh(world);
    let curve = world.resource::<CurveInput>().0.clone();
    let count = world.resource::<VertexCount>().0 as usize;
    // Every vertex position, by vertex number.
    let mut vertices = vec![DVec3::ZERO; count];
    let mut query = world.query::<(&VertexId, &Position)>();
    for (id, position) in query.iter(world) {
        vertices[id.0 as usize] = position.0;
    }
    let triangles: Vec<([u32; 3], u32)> = {
        let world: &World = world;
        let grid = world.resource::<GridTable>();
        let cells = &world.resource::<QuadCells>().cells;
        let vertex_of = |e: Entity| {
            let id = world
                .get::<VertexId>(e)
                .expect("minimizers have vertex numbers")
                .0;
            (vertices[id as usize], id)
        };
        let apexes: Vec<CellApexes> = cells
            .par_iter()
            .map(|c| {
                let entity = world.entity(c.entity);
                let minimizers = entity
                    .get::<CellMinimizers>()
                    .expect("the minimize stage ran");
                let mask = entity.get::<ExtraSides>().map_or(0, |s| s.0);
                let (m, m_id) = vertex_of(minimizers.primary);
                // A minimizer on a snapped point of the polygon is that grid point.
                let samples = c.samples(grid);
                let primary = on_vertex(&samples, m).map_or((m, m_id), |s| (m, s.vertex));
                (primary, minimizers.extra.map(vertex_of), mask)
            })
            .collect();
        cells
            .par_iter()
            .zip(&apexes)
            .flat_map_iter(|(cell, apexes_of_cell)| {
                let &((_, m_id), extra, mask) = apexes_of_cell;
                let mut out: SmallVec<[([u32; 3], u32); 12]> = SmallVec::new();
                let samples = cell.samples(grid);
                let n = samples.len();
                let mask = if extra.is_some() { mask } else { 0 };
                let centroid_region = |k: usize, apex: DVec3| {
                    let (a, b) = (&samples[k], &samples[(k + 1) % n]);
                    match (a.sign, b.sign, cell.class) {
                        (Sign::OnBoundary, Sign::OnBoundary, CellClass::Uniform(s)) => s.label(),
                        (Sign::OnBoundary, Sign::OnBoundary, CellClass::Boundary) => {
                            curve.label(((a.position + b.position + apex) / 3.0).truncate())
                        }
                        (Sign::OnBoundary, s, _) | (s, _, _) => s.label(),
                    }
                };
                let unpinched = (mask == 0 && curve.touching().is_none())
                    .then(|| {
                        unpinched_regions(&samples, apexes_of_cell.0.0, cell.class, |k| {
                            centroid_region(k, apexes_of_cell.0.0)
                        })
                    })
                    .flatten();
                let edge_region = |k: usize, apex: DVec3| {
                    unpinched
                        .as_ref()
                        .map_or_else(|| centroid_region(k, apex), |r| r[k])
                };
                for k in 0..n {
                    let (a, b) = (samples[k], samples[(k + 1) % n]);
                    let this_in = mask >> k & 1 == 1;
                    let prev_in = mask >> ((k + n - 1) % n) & 1 == 1;
                    if let Some((e, e_id)) = extra
                        && this_in != prev_in
                    {
                        // Filler between the edge before a and the edge after it.
                        let masked_edge = if this_in { k } else { (k + n - 1) % n };
                        let region = edge_region(masked_edge, e);
                        out.push(if this_in {
                            ([a.vertex, e_id, m_id], region)
                        } else {
                            ([a.vertex, m_id, e_id], region)
                        });
                    }
                    let sign_change = !a.sign.is_zero() && !b.sign.is_zero() && a.sign != b.sign;
                    if sign_change {
                        if a.key < b.key {
                            let other = cell
                                .across(k)
                                .expect("a sign-change edge has a cell across it");
                            let (_, n_id) = apexes[other].0;
                            out.push(([a.vertex, n_id, m_id], a.sign.label()));
                            out.push(([b.vertex, m_id, n_id], b.sign.label()));
                        }
                        continue;
                    }
                    let (apex, apex_id) = edge_apex(apexes_of_cell, k);
                    if !(a.sign.is_zero() && b.sign.is_zero())
                        && let Some(other) = cell.across(k)
                        && let Some(j) = (0..cells[other].len as usize).find(|&j| {
                            let p = &cells[other].polygon;
                            let len = cells[other].len as usize;
                            p[j] == cell.polygon[(k + 1) % n] && p[(j + 1) % len] == cell.polygon[k]
                        })
                    {
                        let (far, far_id) = edge_apex(&apexes[other], j);
                        let distinct = ![a.vertex, b.vertex].contains(&apex_id)
                            && ![a.vertex, b.vertex].contains(&far_id);
                        if distinct && split_partner(&a, &b, apex, Some(far)).is_some() {
                            if a.key < b.key {
                                let region = edge_region(k, apex);
                                out.push(([a.vertex, far_id, apex_id], region));
                                out.push(([b.vertex, apex_id, far_id], region));
                            }
                            continue;
                        }
                    }
                    out.push(([a.vertex, b.vertex, apex_id], edge_region(k, apex)));
                }
                // The two triangles at a minimizer on a polygon vertex have no area.
                out.retain(|(t, _)| t[0] != t[1] && t[1] != t[2] && t[2] != t[0]);
                out
            })
            .collect()
    };
    let (elements, labels): (Vec<[u32; 3]>, Vec<u32>) = triangles.into_par_iter().unzip();
    let regions = labels
        .par_iter()
        .map(|&l| {
            if l == 0 {
                Region::Exterior
            } else {
                Region::Interior
            }
        })
        .collect();
    world.insert_resource(MeshOutput(TriMesh {
        vertices,
        elements,
        regions,
        materials: curve.touching().map(|_| Materials::labels(labels)),
        ..Default::default()
    }));
    Ok(())
}
