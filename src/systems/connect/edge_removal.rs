//! Edge removal on the construction (3D connect): the tets around an edge of a tet outside
//! the dihedral range, replaced by pyramids over the ring of their other vertices.
//!
//! The class it was made for: around an edge pq with both ends snapped onto the surface, the
//! bipyramid tet (p, q, m_i, m_j) of a face between two boundary cells (or of a face split at
//! a surface point) has four points on the surface, so on a planar patch (faceted input whose
//! facets are larger than the cells) it is flat or inverted whatever the minimizers do
//! (docs/design.md, *Inversions near the surface*). The tets around pq fill the polytope of p,
//! q and the ring (link) of their other vertices around the edge; that polytope is also the
//! union of the pyramids from p and from q over the ring triangulated without the edge, as
//! around a sign-change edge. A pyramid tet (p, m_i, m_j, x) with m_i, m_j on the surface is
//! positive as soon as the line m_i m_j passes between p and q and x lies off that surface
//! triangle. Both fill the same polytope with the same boundary faces, so the mesh stays
//! conforming, as long as no diagonal of the new triangulation is already an edge elsewhere.
//! Where the ring carries both regions it is cut at the two ring points where the region
//! changes and each part is triangulated apart: the regions then meet on (p, m_a, m_b) and
//! (q, m_a, m_b), so p, q, m_a and m_b must lie on the surface. Every edge of a bad tet with
//! an end on the surface is tried (the diagonal m_i m_j too: its ring is the face's polygon),
//! and the replacement is kept only where its worst tet is better than the worst it replaces
//! (by the dihedral score), so no tet's score falls below the worst it replaces; an angle
//! may still move inside the target (sphere level 7: smallest 25.20° -> 23.93°). Edges with both ends off the surface are
//! left to the paper's rules (inner edges of unmoved points and centres: the enumeration's
//! 45°-90° bound on them, docs/guarantee-3d.md, stays theirs).

use glam::DVec3;
use rayon::prelude::*;
use rustc_hash::{FxHashMap, FxHashSet};
use smallvec::SmallVec;

use super::octree::{Ring, Vtx};
use crate::geometry::angles::dihedral_score;
use crate::mesh::Region;
use crate::resources::Domain;

/// Tets around an edge, at most: a ring of 4 cells with each face split in two, and room.
const MAX_STAR: usize = 12;

/// Rounds of [`remove_edges`]: a round's new tets may themselves leave the range and gain from
/// a further removal.
pub(super) const ROUNDS: usize = 3;

/// Removes edges of the tets outside the dihedral range where the pyramids over their rings
/// are better (see the module doc), worst tets first; returns how many edges it removed.
/// `tets` are positively ordered.
pub(super) fn remove_edges(
    tets: &mut Vec<([u32; 4], Region)>,
    vertices: &[DVec3],
    boundary: &dyn crate::geometry::Boundary,
    domain: &Domain,
) -> usize {
    let score = |t: &[u32; 4]| {
        let p = t.map(|v| vertices[v as usize]);
        dihedral_score(p[0], p[1], p[2], p[3])
    };
    let mut bad: Vec<(f64, usize)> = tets
        .par_iter()
        .enumerate()
        .filter_map(|(i, (t, _))| {
            let s = score(t);
            (s < 0.0).then_some((s, i))
        })
        .collect();
    if bad.is_empty() {
        return 0;
    }
    bad.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    // The tets around every vertex of a bad tet and around their neighbours (the rings'
    // points, whose edges a new diagonal must not repeat).
    let near: FxHashSet<u32> = bad.iter().flat_map(|&(_, i)| tets[i].0).collect();
    let tracked: FxHashSet<u32> = tets
        .par_iter()
        .filter(|(t, _)| t.iter().any(|v| near.contains(v)))
        .flat_map_iter(|(t, _)| *t)
        .collect();
    let members: Vec<(u32, usize)> = tets
        .par_iter()
        .enumerate()
        .flat_map_iter(|(i, (t, _))| {
            t.iter()
                .copied()
                .filter(|v| tracked.contains(v))
                .map(move |v| (v, i))
                .collect::<SmallVec<[(u32, usize); 4]>>()
        })
        .collect();
    let mut around: FxHashMap<u32, Vec<usize>> = FxHashMap::default();
    for (v, i) in members {
        around.entry(v).or_default().push(i);
    }
    // A minimizer is on the surface up to rounding, far below any cell size.
    let tolerance = domain.root_size * 1e-9;
    let on_surface = |x: DVec3| boundary.distance(x) <= tolerance;
    let mut removed = vec![false; tets.len()];
    let mut count = 0;
    for (_, i) in bad {
        if removed[i] {
            continue;
        }
        let t = tets[i].0;
        let on: SmallVec<[bool; 4]> = t
            .iter()
            .map(|&v| on_surface(vertices[v as usize]))
            .collect();
        let mut best: Option<(f64, SmallVec<[usize; MAX_STAR]>, Replacement)> = None;
        for a in 0..4 {
            for b in a + 1..4 {
                if !on[a] && !on[b] {
                    continue;
                }
                let (p, q) = (t[a].min(t[b]), t[a].max(t[b]));
                let star: SmallVec<[usize; MAX_STAR]> = around[&p]
                    .iter()
                    .copied()
                    .filter(|&k| !removed[k] && tets[k].0.contains(&q))
                    .collect();
                if star.len() > MAX_STAR {
                    continue;
                }
                let ring: SmallVec<[([u32; 4], Region); MAX_STAR]> =
                    star.iter().map(|&k| tets[k]).collect();
                // A diagonal that is already an edge elsewhere would give faces shared by
                // four tets.
                let exists = |(u, w): (u32, u32)| {
                    around.get(&u).is_none_or(|list| {
                        list.iter()
                            .any(|&k| !removed[k] && !star.contains(&k) && tets[k].0.contains(&w))
                    })
                };
                if let Some((after, new, diagonals)) =
                    pyramids((p, q), &ring, vertices, &on_surface)
                    && best.as_ref().is_none_or(|b| after > b.0)
                    && !diagonals.into_iter().any(exists)
                {
                    best = Some((after, star, new));
                }
            }
        }
        if let Some((_, star, new)) = best {
            count += 1;
            for k in star {
                removed[k] = true;
            }
            for tet in new {
                let k = tets.len();
                tets.push(tet);
                removed.push(false);
                for v in tet.0 {
                    if let Some(list) = around.get_mut(&v) {
                        list.push(k);
                    }
                }
            }
        }
    }
    let mut k = 0;
    tets.retain(|_| {
        k += 1;
        !removed[k - 1]
    });
    count
}

/// The tets replacing the tets around an edge, positively ordered, with their regions.
type Replacement = SmallVec<[([u32; 4], Region); 16]>;

/// The new edges between ring points of a replacement.
type Diagonals = SmallVec<[(u32, u32); 8]>;

/// The points of a ring in order, with the region of the tet between each and the next.
type RingRegions = (SmallVec<[u32; MAX_STAR]>, SmallVec<[Region; MAX_STAR]>);

/// The pyramids over the ring of the edge (p, q) from the tets `around` it, with their worst
/// score, when it beats that of those tets and all are positive; `None` otherwise. Where the
/// tets around carry both regions, p, q and the two ring points where the region changes must
/// lie on the surface, which the regions then meet on.
fn pyramids(
    (p, q): (u32, u32),
    around: &[([u32; 4], Region)],
    vertices: &[DVec3],
    on_surface: &dyn Fn(DVec3) -> bool,
) -> Option<(f64, Replacement, Diagonals)> {
    let score = |t: &[u32; 4]| {
        let x = t.map(|v| vertices[v as usize]);
        dihedral_score(x[0], x[1], x[2], x[3])
    };
    let before = around
        .iter()
        .map(|(t, _)| score(t))
        .fold(f64::INFINITY, f64::min);
    if before >= 0.0 {
        return None;
    }
    let (ring, regions) = ring_order(p, q, around)?;
    let n = ring.len();
    let vtx = |id: u32| Vtx {
        id,
        at: vertices[id as usize],
        reference: vertices[id as usize],
    };
    // Where the region changes: ring[i] between the tets (i - 1, i) and (i, i + 1).
    let changes: SmallVec<[usize; 4]> = (0..n)
        .filter(|&i| regions[(i + n - 1) % n] != regions[i])
        .collect();
    let part = |from: usize, to: usize| -> (SmallVec<[Vtx; 8]>, Region) {
        let len = (to + n - from) % n + 1;
        (
            (0..len).map(|k| vtx(ring[(from + k) % n])).collect(),
            regions[from],
        )
    };
    let parts: SmallVec<[(SmallVec<[Vtx; 8]>, Region); 2]> = match changes[..] {
        [] => smallvec::smallvec![(ring.iter().map(|&v| vtx(v)).collect(), regions[0])],
        [s, t] => {
            let on = |v: u32| on_surface(vertices[v as usize]);
            if !on(ring[s]) || !on(ring[t]) || !on(p) || !on(q) {
                return None;
            }
            smallvec::smallvec![part(s, t), part(t, s)]
        }
        _ => return None,
    };
    let mut out = SmallVec::new();
    let mut after = f64::INFINITY;
    // The new edges between ring points: the cut and the triangulations' diagonals.
    let mut diagonals = Diagonals::new();
    let ring_edge = |u: u32, w: u32| {
        (0..n).any(|i| {
            let (a, b) = (ring[i], ring[(i + 1) % n]);
            (a, b) == (u, w) || (a, b) == (w, u)
        })
    };
    for (base, region) in parts {
        if base.len() < 3 {
            continue;
        }
        // The ring turns counter-clockwise seen along p -> q, so q is the end a base triangle
        // faces (as for a sign-change ring).
        let ring = Ring {
            base,
            ends: [(vtx(p), region, false), (vtx(q), region, true)],
        };
        let (triangles, s) = best_triangulation(&ring);
        after = after.min(s);
        for t in &triangles {
            for (i, j) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                let (u, w) = (ring.base[i].id, ring.base[j].id);
                let e = (u.min(w), u.max(w));
                if !ring_edge(u, w) && !diagonals.contains(&e) {
                    diagonals.push(e);
                }
            }
        }
        for t in ring.tets(&triangles) {
            out.push((t.map(|x| x.id), region));
        }
    }
    (after > before && after > -180.0).then_some((after, out, diagonals))
}

/// The other vertices of the tets around (p, q) in order around the edge, counter-clockwise
/// seen along p -> q (each tet (p, q, x, y) positive gives the step x -> y), with the region of
/// the tet between each and the next; `None` when they do not close into one ring.
fn ring_order(p: u32, q: u32, around: &[([u32; 4], Region)]) -> Option<RingRegions> {
    let steps: SmallVec<[(u32, u32, Region); MAX_STAR]> = around
        .iter()
        .map(|&(t, region)| {
            let rest: SmallVec<[u32; 2]> =
                t.iter().copied().filter(|&v| v != p && v != q).collect();
            let (x, y) = (rest[0], rest[1]);
            // (p, q, x, y) is an even permutation of the positive order t: then x -> y.
            let target = [p, q, x, y];
            let index: SmallVec<[usize; 4]> = target
                .iter()
                .map(|v| t.iter().position(|w| w == v).unwrap())
                .collect();
            let inversions = (0..4)
                .flat_map(|i| (i + 1..4).map(move |j| (i, j)))
                .filter(|&(i, j)| index[i] > index[j])
                .count();
            if inversions % 2 == 0 {
                (x, y, region)
            } else {
                (y, x, region)
            }
        })
        .collect();
    let n = steps.len();
    let mut ring: SmallVec<[u32; MAX_STAR]> = SmallVec::new();
    let mut regions: SmallVec<[Region; MAX_STAR]> = SmallVec::new();
    let mut at = steps[0].0;
    for _ in 0..n {
        let mut next = steps.iter().filter(|s| s.0 == at);
        let step = next.next()?;
        if next.next().is_some() || ring.contains(&at) {
            return None;
        }
        ring.push(at);
        regions.push(step.2);
        at = step.1;
    }
    (at == ring[0]).then_some((ring, regions))
}

/// The triangulation of the ring's base whose pyramid tets from both ends have the best worst
/// score, with that score: over all triangulations of the polygon (dynamic programming on its
/// sub-polygons), not only the fans, since a ring here may have up to [`MAX_STAR`] points.
fn best_triangulation(ring: &Ring) -> (SmallVec<[[usize; 3]; 12]>, f64) {
    let n = ring.base.len();
    let triangle = |i: usize, k: usize, j: usize| {
        ring.tets(&[[i, k, j]])
            .map(|t| dihedral_score(t[0].at, t[1].at, t[2].at, t[3].at))
            .fold(f64::INFINITY, f64::min)
    };
    // best[i][j]: the best worst score of the polygon i..=j (j - i >= 2), and its apex k.
    let mut best = vec![vec![(f64::INFINITY, usize::MAX); n]; n];
    for len in 2..n {
        for i in 0..n - len {
            let j = i + len;
            let b = (i + 1..j)
                .map(|k| (triangle(i, k, j).min(best[i][k].0).min(best[k][j].0), k))
                .fold((f64::NEG_INFINITY, usize::MAX), |b, x| {
                    if x.0 > b.0 { x } else { b }
                });
            best[i][j] = b;
        }
    }
    let mut triangles = SmallVec::new();
    let mut stack: SmallVec<[(usize, usize); 12]> = smallvec::smallvec![(0, n - 1)];
    while let Some((i, j)) = stack.pop() {
        if j - i < 2 {
            continue;
        }
        let k = best[i][j].1;
        triangles.push([i, k, j]);
        stack.push((i, k));
        stack.push((k, j));
    }
    (triangles, best[0][n - 1].0)
}
