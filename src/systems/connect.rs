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
//! its triangle's centroid falls on (DESIGN.md §2b), so that a minimizer off the curve is only
//! ever surrounded by triangles of one region.

use bevy_ecs::prelude::*;
use glam::DVec3;
use rayon::prelude::*;

use crate::components::{Cell, CellMinimizers, ExtraSides, Position, Sign, VertexId};
use crate::mesh::{Region, TriMesh};
use crate::resources::{CellIndex, CurveInput, MeshOutput, VertexCount};

use super::minimize::{CellClass, classify, polygon_samples};
use super::quad::{across, cell_polygon};
use super::GridView;

fn region_of(sign: Sign) -> Region {
    match sign {
        Sign::Inside => Region::Interior,
        _ => Region::Exterior,
    }
}

/// Builds all triangles and the vertex array.
pub fn connect_quadtree(world: &mut World) {
    let curve = world.resource::<CurveInput>().0.clone();
    let triangles: Vec<([u32; 3], Region)> = {
        let world: &World = world;
        let grid = GridView::new(world);
        let index = world.resource::<CellIndex>();
        let mut query = world
            .try_query::<(&Cell, &CellMinimizers, Option<&ExtraSides>)>()
            .unwrap();
        let cells: Vec<_> = query.iter(world).collect();
        let vertex = |e: Entity| {
            let entity = world.entity(e);
            (entity.get::<Position>().unwrap().0, entity.get::<VertexId>().unwrap().0)
        };
        cells
            .par_iter()
            .flat_map_iter(|&(cell, minimizers, extra_sides)| {
                let samples = polygon_samples(&grid, cell.key);
                let polygon = cell_polygon(cell.key, |k| grid.contains(k));
                let class = classify(&samples);
                let (m, m_id) = vertex(minimizers.primary);
                let extra = minimizers.extra.map(vertex);
                let mask = extra_sides.map_or(0, |s| s.0);
                let n = samples.len();
                let mut out = Vec::with_capacity(n + 2);
                let edge_region = |k: usize, apex: DVec3| {
                    let (a, b) = (&samples[k], &samples[(k + 1) % n]);
                    match (a.sign, b.sign, class) {
                        (Sign::OnBoundary, Sign::OnBoundary, CellClass::Uniform(s)) => region_of(s),
                        (Sign::OnBoundary, Sign::OnBoundary, CellClass::Boundary) => {
                            let centroid = (a.position + b.position + apex) / 3.0;
                            if curve.is_inside(centroid.truncate()) {
                                Region::Interior
                            } else {
                                Region::Exterior
                            }
                        }
                        (Sign::OnBoundary, s, _) | (s, _, _) => region_of(s),
                    }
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
                        let _ = e;
                        out.push(if this_in { ([a.vertex, e_id, m_id], region) } else { ([a.vertex, m_id, e_id], region) });
                    }
                    let sign_change = !a.sign.is_zero() && !b.sign.is_zero() && a.sign != b.sign;
                    if sign_change {
                        if a.key < b.key {
                            let point = across(cell.key, polygon[k].side, a.key, b.key)
                                .expect("the curve never reaches the root box");
                            let (_, neighbor) = index.leaf_at(point, cell.key.level).unwrap();
                            let other = world.get::<CellMinimizers>(neighbor).unwrap();
                            let (_, n_id) = vertex(other.primary);
                            out.push(([a.vertex, n_id, m_id], region_of(a.sign)));
                            out.push(([b.vertex, m_id, n_id], region_of(b.sign)));
                        }
                        continue;
                    }
                    let (apex, apex_id) = match extra {
                        Some(e) if this_in => e,
                        _ => (m, m_id),
                    };
                    out.push(([a.vertex, b.vertex, apex_id], edge_region(k, apex)));
                }
                out
            })
            .collect()
    };
    let count = world.resource::<VertexCount>().0 as usize;
    let mut vertices = vec![DVec3::ZERO; count];
    let mut query = world.query::<(&VertexId, &Position)>();
    for (id, position) in query.iter(world) {
        vertices[id.0 as usize] = position.0;
    }
    let (elements, regions) = triangles.into_iter().unzip();
    world.insert_resource(MeshOutput(TriMesh {
        vertices,
        elements,
        regions,
    }));
}
