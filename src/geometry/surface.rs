//! Closed triangle surfaces for 3D meshing: checks, clean-up and orientation ([`Surface`]),
//! and the spatial index the mesher queries ([`SurfaceIndex`]): closest points with
//! pseudo-normals, fast generalized winding numbers, segment crossings and box overlaps.
//!
//! The usual pipeline is [`Surface::prepared`]: [`Surface::cleaned`] (weld coincident
//! vertices, drop degenerate triangles), [`Surface::oriented`] (consistent, outward
//! orientation per closed component), then [`Surface::validate`] (closed, manifold).

use std::f64::consts::PI;

use glam::{DMat3, DVec3};
use rayon::prelude::*;

/// A triangle surface: shared vertices and triangles indexing them.
///
/// Readers hand over the raw content of a file; see [`Surface::prepared`] for the checks
/// and repairs done before meshing.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Surface {
    pub vertices: Vec<DVec3>,
    pub triangles: Vec<[u32; 3]>,
}

/// `(x, y, z)` for messages.
fn fmt_point(p: DVec3) -> String {
    format!("({}, {}, {})", p.x, p.y, p.z)
}

/// Twice the area vector of a triangle.
#[inline]
fn area_vector(a: DVec3, b: DVec3, c: DVec3) -> DVec3 {
    (b - a).cross(c - a)
}

/// True when the triangle has (numerically) zero area: its area is below a tiny fraction of
/// the square of its longest edge.
fn is_degenerate(a: DVec3, b: DVec3, c: DVec3) -> bool {
    let longest = (b - a)
        .length_squared()
        .max((c - b).length_squared())
        .max((a - c).length_squared());
    let cross = area_vector(a, b, c).length_squared();
    // |cross| <= 1e-13 * longest^2: flat beyond what floating point can tell apart.
    // Written so that NaN counts as degenerate.
    cross.partial_cmp(&(1e-26 * longest * longest)) != Some(std::cmp::Ordering::Greater)
}

/// Sorted list of the undirected edges of `triangles`: `(min << 32 | max, triangle, forward)`
/// where `forward` tells whether the triangle runs the edge from `min` to `max`.
fn sorted_edges(triangles: &[[u32; 3]]) -> Vec<(u64, u32, bool)> {
    let mut edges: Vec<(u64, u32, bool)> = Vec::with_capacity(triangles.len() * 3);
    for (t, tri) in triangles.iter().enumerate() {
        for k in 0..3 {
            let (u, v) = (tri[k], tri[(k + 1) % 3]);
            let key = ((u.min(v) as u64) << 32) | u.max(v) as u64;
            edges.push((key, t as u32, u < v));
        }
    }
    edges.par_sort_unstable();
    edges
}

/// Groups of equal keys in a sorted edge list, as index ranges.
fn edge_groups(edges: &[(u64, u32, bool)]) -> impl Iterator<Item = std::ops::Range<usize>> + '_ {
    let mut start = 0;
    std::iter::from_fn(move || {
        if start >= edges.len() {
            return None;
        }
        let key = edges[start].0;
        let mut end = start + 1;
        while end < edges.len() && edges[end].0 == key {
            end += 1;
        }
        let range = start..end;
        start = end;
        Some(range)
    })
}

fn edge_vertices(key: u64) -> (u32, u32) {
    ((key >> 32) as u32, key as u32)
}

/// Union-find with path halving.
pub(crate) struct DisjointSets(Vec<u32>);

impl DisjointSets {
    pub(crate) fn new(n: usize) -> Self {
        DisjointSets((0..n as u32).collect())
    }
    pub(crate) fn find(&mut self, mut x: u32) -> u32 {
        while self.0[x as usize] != x {
            let parent = self.0[self.0[x as usize] as usize];
            self.0[x as usize] = parent;
            x = parent;
        }
        x
    }
    /// Joins the sets of `a` and `b`; true when they were apart.
    pub(crate) fn union(&mut self, a: u32, b: u32) -> bool {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            self.0[ra.max(rb) as usize] = ra.min(rb);
        }
        ra != rb
    }
}

impl Surface {
    /// A surface from its parts.
    pub fn new(vertices: Vec<DVec3>, triangles: Vec<[u32; 3]>) -> Self {
        Surface {
            vertices,
            triangles,
        }
    }

    /// True when the surface has no triangle.
    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    /// Smallest box holding every vertex used by a triangle; `(+inf, -inf)` when empty.
    pub fn bounding_box(&self) -> (DVec3, DVec3) {
        let mut min = DVec3::INFINITY;
        let mut max = DVec3::NEG_INFINITY;
        for tri in &self.triangles {
            for &v in tri {
                if let Some(&p) = self.vertices.get(v as usize) {
                    min = min.min(p);
                    max = max.max(p);
                }
            }
        }
        (min, max)
    }

    /// The corners of the triangles whose indices are in range.
    fn corners(&self) -> impl Iterator<Item = [DVec3; 3]> + '_ {
        self.triangles.iter().filter_map(|t| {
            let [a, b, c] = t.map(|v| self.vertices.get(v as usize).copied());
            Some([a?, b?, c?])
        })
    }

    /// Signed enclosed volume (positive for outward-oriented closed surfaces).
    pub fn signed_volume(&self) -> f64 {
        let Some(&origin) = self.vertices.first() else {
            return 0.0;
        };
        self.corners()
            .map(|[a, b, c]| (a - origin).dot((b - origin).cross(c - origin)))
            .sum::<f64>()
            / 6.0
    }

    /// Total area of the triangles.
    pub fn area(&self) -> f64 {
        self.corners()
            .map(|[a, b, c]| 0.5 * area_vector(a, b, c).length())
            .sum()
    }

    /// Checks that the surface can bound a volume: not empty, finite vertices, indices in
    /// range, no triangle using a vertex twice, every edge shared by exactly two triangles
    /// running it in opposite directions, and the triangles around every vertex forming a
    /// single fan. Several components and nested shells are allowed.
    ///
    /// Zero-area triangles are not rejected here: [`Surface::cleaned`] removes them.
    /// The message suits [`crate::error::Error::Geometry`].
    pub fn validate(&self) -> Result<(), String> {
        self.check_usable()?;
        let n = self.vertices.len();
        self.validate_edges(n)
    }

    /// The part of [`Surface::validate`] that any triangle soup must pass, closed or not:
    /// not empty, finite vertices, indices in range, no triangle using a vertex twice.
    pub fn check_usable(&self) -> Result<(), String> {
        if self.triangles.is_empty() {
            return Err("the surface is empty: it has no triangle".into());
        }
        if let Some((i, p)) = self
            .vertices
            .iter()
            .enumerate()
            .find(|(_, p)| !p.is_finite())
        {
            return Err(format!(
                "vertex {i} has a non-finite coordinate {}",
                fmt_point(*p)
            ));
        }
        let n = self.vertices.len();
        for (t, tri) in self.triangles.iter().enumerate() {
            if let Some(&v) = tri.iter().find(|&&v| v as usize >= n) {
                return Err(format!(
                    "triangle {t} refers to vertex {v}, but there are only {n} vertices"
                ));
            }
            if tri[0] == tri[1] || tri[1] == tri[2] || tri[2] == tri[0] {
                return Err(format!(
                    "triangle {t} uses a vertex twice (vertices {}, {}, {}): it is degenerate",
                    tri[0], tri[1], tri[2]
                ));
            }
        }
        Ok(())
    }

    /// Closed, manifold, consistently oriented; `n` vertices, every index in range.
    fn validate_edges(&self, n: usize) -> Result<(), String> {
        let edges = sorted_edges(&self.triangles);
        let mut open = (0usize, 0u64);
        let mut non_manifold = (0usize, 0u64, 0usize);
        let mut inconsistent = (0usize, 0u64);
        for range in edge_groups(&edges) {
            let group = &edges[range];
            let key = group[0].0;
            match group.len() {
                1 => {
                    if open.0 == 0 {
                        open.1 = key;
                    }
                    open.0 += 1;
                }
                2 => {
                    if group[0].2 == group[1].2 {
                        if inconsistent.0 == 0 {
                            inconsistent.1 = key;
                        }
                        inconsistent.0 += 1;
                    }
                }
                k => {
                    if non_manifold.0 == 0 {
                        non_manifold.1 = key;
                        non_manifold.2 = k;
                    }
                    non_manifold.0 += 1;
                }
            }
        }
        let edge_text = |key: u64| {
            let (u, v) = edge_vertices(key);
            format!(
                "the edge between vertices {} and {}",
                fmt_point(self.vertices[u as usize]),
                fmt_point(self.vertices[v as usize])
            )
        };
        let plural = |n: usize, one: &str, many: &str| {
            if n == 1 {
                format!("1 {one}")
            } else {
                format!("{n} {many}")
            }
        };
        let mut problems = Vec::new();
        if open.0 > 0 {
            problems.push(format!(
                "open boundary: {} to one triangle, e.g. {}",
                plural(open.0, "edge belongs", "edges belong"),
                edge_text(open.1)
            ));
        }
        if non_manifold.0 > 0 {
            problems.push(format!(
                "non-manifold: {} to more than two triangles, e.g. {} belongs to {} triangles",
                plural(non_manifold.0, "edge belongs", "edges belong"),
                edge_text(non_manifold.1),
                non_manifold.2
            ));
        }
        if inconsistent.0 > 0 {
            problems.push(format!(
                "inconsistent orientation: {} run in the same direction by both of their \
                 triangles, e.g. {}",
                plural(inconsistent.0, "edge is", "edges are"),
                edge_text(inconsistent.1)
            ));
        }
        if !problems.is_empty() {
            return Err(problems.join("; "));
        }

        // Every edge is now shared by two opposite half-edges: walk the fan around each
        // vertex and count the fans.
        let mut half: Vec<(u64, u32)> = Vec::with_capacity(self.triangles.len() * 3);
        for (t, tri) in self.triangles.iter().enumerate() {
            for k in 0..3 {
                let key = ((tri[k] as u64) << 32) | tri[(k + 1) % 3] as u64;
                half.push((key, (t * 3 + k) as u32));
            }
        }
        half.par_sort_unstable();
        let find = |u: u32, v: u32| -> u32 {
            let key = ((u as u64) << 32) | v as u64;
            let i = half.partition_point(|h| h.0 < key);
            half[i].1
        };
        let mut visited = vec![false; self.triangles.len() * 3];
        let mut fans = vec![0u32; n];
        let mut bad = (0usize, 0u32, 0u32);
        for corner in 0..visited.len() {
            if visited[corner] {
                continue;
            }
            let v = self.triangles[corner / 3][corner % 3];
            let mut c = corner;
            while !visited[c] {
                visited[c] = true;
                let tri = self.triangles[c / 3];
                let a = tri[(c % 3 + 1) % 3];
                // The triangle on the other side of v -> a runs a -> v; v follows a there.
                let opposite = find(a, v) as usize;
                c = opposite - opposite % 3 + (opposite % 3 + 1) % 3;
            }
            fans[v as usize] += 1;
            if fans[v as usize] == 2 {
                bad.0 += 1;
                if bad.0 == 1 {
                    bad.1 = v;
                }
            }
            if bad.0 > 0 && bad.1 == v {
                bad.2 = fans[v as usize];
            }
        }
        if bad.0 > 0 {
            return Err(format!(
                "non-manifold: {} where the surface touches itself, e.g. the triangles around \
                 vertex {} form {} separate fans",
                plural(bad.0, "vertex", "vertices"),
                fmt_point(self.vertices[bad.1 as usize]),
                bad.2
            ));
        }
        Ok(())
    }

    /// A copy with exactly coincident vertices welded, unused vertices dropped, and
    /// zero-area triangles removed.
    ///
    /// A zero-area triangle whose vertices are distinct (one lies on the opposite edge) is
    /// removed by splitting the triangle across its long edge at the middle vertex, so the
    /// surface stays closed. Triangles with out-of-range indices or non-finite vertices are
    /// kept so that [`Surface::validate`] still reports them.
    pub fn cleaned(&self) -> Surface {
        let n = self.vertices.len();
        // Weld on bit patterns (with -0 read as 0) and renumber in order of first use.
        let mut remap = vec![u32::MAX; n];
        let mut seen: std::collections::HashMap<[u64; 3], u32> =
            std::collections::HashMap::with_capacity(n);
        let mut vertices = Vec::new();
        let key = |p: DVec3| [p.x, p.y, p.z].map(|c| if c == 0.0 { 0u64 } else { c.to_bits() });
        let mut triangles: Vec<[u32; 3]> = Vec::with_capacity(self.triangles.len());
        for tri in &self.triangles {
            let mut out = *tri;
            for v in &mut out {
                if (*v as usize) < n {
                    let i = *v as usize;
                    if remap[i] == u32::MAX {
                        let p = self.vertices[i];
                        remap[i] = *seen.entry(key(p)).or_insert_with(|| {
                            vertices.push(p);
                            (vertices.len() - 1) as u32
                        });
                    }
                    *v = remap[i];
                }
            }
            if out[0] != out[1] && out[1] != out[2] && out[2] != out[0] {
                triangles.push(out);
            }
        }
        // An out-of-range index stays out of range: the new vertex count is not larger.
        debug_assert!(vertices.len() <= n);

        let valid = |t: &[u32; 3], vs: &[DVec3]| {
            t.iter()
                .all(|&v| (v as usize) < vs.len() && vs[v as usize].is_finite())
        };
        let degenerate = |t: &[u32; 3], vs: &[DVec3]| {
            valid(t, vs) && {
                let [a, b, c] = t.map(|v| vs[v as usize]);
                is_degenerate(a, b, c)
            }
        };

        // Remove zero-area triangles, repairing the T-junction each one leaves.
        for _pass in 0..8 {
            if !triangles.iter().any(|t| degenerate(t, &vertices)) {
                break;
            }
            let mut by_half_edge: std::collections::HashMap<(u32, u32), Vec<usize>> =
                std::collections::HashMap::new();
            for (i, t) in triangles.iter().enumerate() {
                for k in 0..3 {
                    by_half_edge
                        .entry((t[k], t[(k + 1) % 3]))
                        .or_default()
                        .push(i);
                }
            }
            let mut keep = vec![true; triangles.len()];
            let mut touched = vec![false; triangles.len()];
            let mut added = Vec::new();
            for i in 0..triangles.len() {
                let t = triangles[i];
                if touched[i] || !degenerate(&t, &vertices) {
                    continue;
                }
                let p = t.map(|v| vertices[v as usize]);
                // The long edge k runs from t[k] to t[k + 1]; t[k + 2] lies on it.
                let k = (0..3)
                    .max_by(|&x, &y| {
                        let lx = (p[(x + 1) % 3] - p[x]).length_squared();
                        let ly = (p[(y + 1) % 3] - p[y]).length_squared();
                        lx.total_cmp(&ly)
                    })
                    .unwrap_or(0);
                let (a, b, c) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
                keep[i] = false;
                touched[i] = true;
                if let Some(others) = by_half_edge.get(&(b, a))
                    && let [j] = others[..]
                    && !touched[j]
                    && keep[j]
                {
                    let o = triangles[j];
                    let m = (0..3).find(|&m| o[m] == b).unwrap_or(0);
                    let d = o[(m + 2) % 3];
                    if d != c {
                        triangles[j] = [b, c, d];
                        added.push([c, a, d]);
                        touched[j] = true;
                    }
                }
            }
            let mut next: Vec<[u32; 3]> = triangles
                .iter()
                .zip(&keep)
                .filter(|(_, k)| **k)
                .map(|(t, _)| *t)
                .collect();
            next.extend(added);
            triangles = next;
        }
        triangles.retain(|t| !degenerate(t, &vertices));

        // Drop vertices no longer used.
        let mut used = vec![u32::MAX; vertices.len()];
        let mut kept = Vec::with_capacity(vertices.len());
        for t in &mut triangles {
            for v in t.iter_mut() {
                if let Some(slot) = used.get_mut(*v as usize) {
                    if *slot == u32::MAX {
                        *slot = kept.len() as u32;
                        kept.push(vertices[*v as usize]);
                    }
                    *v = *slot;
                }
            }
        }
        Surface {
            vertices: kept,
            triangles,
        }
    }

    /// Connected components: a label per triangle (triangles sharing an edge share a
    /// label), labels numbered from 0, and their count.
    pub fn components(&self) -> (Vec<u32>, usize) {
        let n = self.triangles.len();
        let edges = sorted_edges(&self.triangles);
        let mut sets = DisjointSets::new(n);
        for range in edge_groups(&edges) {
            let group = &edges[range];
            for e in &group[1..] {
                sets.union(group[0].1, e.1);
            }
        }
        let mut label = vec![u32::MAX; n];
        let mut out = vec![0u32; n];
        let mut count = 0;
        for (t, slot) in out.iter_mut().enumerate() {
            let root = sets.find(t as u32) as usize;
            if label[root] == u32::MAX {
                label[root] = count;
                count += 1;
            }
            *slot = label[root];
        }
        (out, count as usize)
    }

    /// A copy where the triangles of each connected component run consistently (flipped
    /// to agree with their neighbours across edges shared by two triangles) and each
    /// component faces outward, except that a component inside an odd number of others faces
    /// inward: inside and outside then follow the even-odd rule of nesting (a shell's cavity
    /// is outside, an island in it inside), whatever orientation the input had.
    ///
    /// Triangles with out-of-range indices are left as they are.
    pub fn oriented(&self) -> Surface {
        self.oriented_by(|_| false)
    }

    /// [`Surface::oriented`], where a component holding a triangle for which `crosses` is
    /// true (it cuts through another component) neither counts as nested nor nests others:
    /// overlapping shells all face outward, so that winding numbers add up to their union.
    pub fn oriented_by(&self, crosses: impl Fn(u32) -> bool) -> Surface {
        let n_vertices = self.vertices.len();
        let valid = |t: &[u32; 3]| t.iter().all(|&v| (v as usize) < n_vertices);
        if !self.triangles.iter().all(valid) {
            return self.clone();
        }
        let n = self.triangles.len();
        let edges = sorted_edges(&self.triangles);
        // Neighbours across manifold edges: (other triangle, same direction?).
        let mut neighbours: Vec<smallvec::SmallVec<[(u32, bool); 3]>> =
            vec![smallvec::SmallVec::new(); n];
        for range in edge_groups(&edges) {
            if let [x, y] = edges[range]
                && x.1 != y.1
            {
                let same = x.2 == y.2;
                neighbours[x.1 as usize].push((y.1, same));
                neighbours[y.1 as usize].push((x.1, same));
            }
        }
        let mut flip = vec![false; n];
        let mut component = vec![u32::MAX; n];
        let mut count = 0u32;
        let mut stack = Vec::new();
        for seed in 0..n {
            if component[seed] != u32::MAX {
                continue;
            }
            component[seed] = count;
            stack.push(seed as u32);
            while let Some(t) = stack.pop() {
                let t = t as usize;
                for &(o, same) in &neighbours[t] {
                    let o = o as usize;
                    if component[o] == u32::MAX {
                        component[o] = count;
                        flip[o] = flip[t] ^ same;
                        stack.push(o as u32);
                    }
                }
            }
            count += 1;
        }
        let mut volume = vec![0.0f64; count as usize];
        let mut origin = vec![None; count as usize];
        for t in 0..n {
            let c = component[t] as usize;
            let [a, b, d] = self.triangles[t].map(|v| self.vertices[v as usize]);
            let o = *origin[c].get_or_insert(a);
            let v = (a - o).dot((b - o).cross(d - o));
            volume[c] += if flip[t] { -v } else { v };
        }
        // Nesting: a shell inside an odd number of others bounds a cavity (or a hole in a
        // hole...), so it faces inwards; winding numbers then alternate 1, 0, 1... like parity.
        let outward = |t: usize| {
            let tri = self.triangles[t];
            if flip[t] ^ (volume[component[t] as usize] < 0.0) {
                [tri[0], tri[2], tri[1]]
            } else {
                tri
            }
        };
        let mut free = vec![false; count as usize];
        for t in 0..n {
            if crosses(t as u32) {
                free[component[t] as usize] = true;
            }
        }
        let mut depth = vec![0u32; count as usize];
        if count > 1 {
            let mut probe = vec![None; count as usize];
            for (c, tri) in component.iter().zip(&self.triangles) {
                probe[*c as usize].get_or_insert(self.vertices[tri[0] as usize]);
            }
            let mut winding = vec![vec![0.0f64; count as usize]; count as usize];
            for (t, &c) in component.iter().enumerate() {
                let c = c as usize;
                let [a, b, d] = outward(t).map(|v| self.vertices[v as usize]);
                for (other, p) in probe.iter().enumerate() {
                    if other != c
                        && let Some(p) = p
                    {
                        winding[other][c] += solid_angle(a - *p, b - *p, d - *p);
                    }
                }
            }
            for (c, row) in winding.iter().enumerate() {
                depth[c] = row
                    .iter()
                    .enumerate()
                    .filter(|&(o, w)| {
                        o != c && !free[c] && !free[o] && *w / (4.0 * std::f64::consts::PI) > 0.5
                    })
                    .count() as u32;
            }
        }
        let triangles = (0..n)
            .map(|t| {
                let tri = outward(t);
                if depth[component[t] as usize] % 2 == 1 {
                    [tri[0], tri[2], tri[1]]
                } else {
                    tri
                }
            })
            .collect();
        Surface {
            vertices: self.vertices.clone(),
            triangles,
        }
    }

    /// Pairs of triangles `(s, t)`, `s < t`, that cut through each other: an edge of one
    /// crosses the inside of the other. Contact at shared vertices and edges, touching and
    /// coplanar overlaps do not count. `index` must be built from this surface.
    pub fn crossing_pairs(&self, index: &SurfaceIndex) -> Vec<(u32, u32)> {
        let mut pairs: Vec<(u32, u32)> = (0..self.triangles.len() as u32)
            .into_par_iter()
            .map_init(Vec::new, |near, s| {
                let Some(a) = index.triangle(s) else {
                    return Vec::new();
                };
                index.triangles_in_box(a[0].min(a[1]).min(a[2]), a[0].max(a[1]).max(a[2]), near);
                let ia = self.triangles[s as usize];
                near.iter()
                    .filter(|&&t| t > s)
                    .filter_map(|&t| {
                        let b = index.triangle(t)?;
                        triangles_cross(ia, &a, self.triangles[t as usize], &b).then_some((s, t))
                    })
                    .collect()
            })
            .flatten_iter()
            .collect();
        pairs.sort_unstable();
        pairs
    }

    /// The boundary of the triangles as a chain: the directed edges whose net count (runs
    /// from `u` to `v` minus runs from `v` to `u`) is not zero, repeated by that count and
    /// directed as the triangles run them. Empty for a closed, consistently oriented surface.
    pub fn boundary_chain(&self) -> Vec<(u32, u32)> {
        let edges = sorted_edges(&self.triangles);
        let mut chain = Vec::new();
        for range in edge_groups(&edges) {
            let group = &edges[range];
            let net: i64 = group.iter().map(|e| if e.2 { 1 } else { -1 }).sum();
            let (u, v) = edge_vertices(group[0].0);
            let edge = if net > 0 { (u, v) } else { (v, u) };
            chain.extend(std::iter::repeat_n(edge, net.unsigned_abs() as usize));
        }
        chain
    }

    /// [`Surface::cleaned`], then [`Surface::oriented`], then [`Surface::validate`]:
    /// the surface ready for [`SurfaceIndex::new`].
    pub fn prepared(&self) -> Result<Surface, String> {
        let surface = self.cleaned().oriented();
        surface.validate()?;
        Ok(surface)
    }
}

// ---------------------------------------------------------------------------------------
// Spatial index
// ---------------------------------------------------------------------------------------

/// The closest point of a surface to a query point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClosestHit {
    /// The closest point on the surface.
    pub point: DVec3,
    /// Distance from the query point to `point`.
    pub distance: f64,
    /// Index of the triangle holding `point` (in the surface given to [`SurfaceIndex::new`]).
    pub triangle: u32,
    /// Unit pseudo-normal at `point`: the face normal inside a triangle, the average of the
    /// two face normals on an edge, the angle-weighted normal at a vertex. On a closed
    /// outward surface, `(query - point) · normal` is positive outside and negative inside.
    pub normal: DVec3,
}

/// Which part of a triangle holds a closest point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Feature {
    Vertex(u8),
    /// Edge k runs from vertex k to vertex k + 1.
    Edge(u8),
    Face,
}

/// A node of the hierarchy as built: internal nodes have their first child right after
/// them and their second `skip` places after them; leaves have `skip == 0`. Every node
/// covers the contiguous triangle slots `start..start + count`.
#[derive(Clone, Copy, Debug)]
struct BuildNode {
    min: DVec3,
    max: DVec3,
    start: u32,
    count: u32,
    skip: u32,
}

/// A node of the query hierarchy: a box rounded outwards to `f32`, and either a leaf
/// (`count > 0` triangles from slot `index`) or an internal node whose two children are
/// the pair `index`. Node `id` lives in pair `id / 2`, side `id % 2`; the root is node 0.
#[derive(Clone, Copy, Debug, Default)]
#[repr(C)]
struct Node {
    min: [f32; 3],
    max: [f32; 3],
    index: u32,
    count: u32,
}

/// Two sibling nodes, filling one cache line.
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(64))]
struct Pair([Node; 2]);

impl Node {
    #[inline]
    fn min(&self) -> DVec3 {
        DVec3::new(self.min[0] as f64, self.min[1] as f64, self.min[2] as f64)
    }
    #[inline]
    fn max(&self) -> DVec3 {
        DVec3::new(self.max[0] as f64, self.max[1] as f64, self.max[2] as f64)
    }
    #[inline]
    fn distance2(&self, p: DVec3) -> f64 {
        box_distance2(self.min(), self.max(), p)
    }
}

/// `x` rounded to an `f32` not above it.
fn f32_down(x: f64) -> f32 {
    let f = x as f32;
    if f as f64 > x { f.next_down() } else { f }
}

/// `x` rounded to an `f32` not below it.
fn f32_up(x: f64) -> f32 {
    let f = x as f32;
    if (f as f64) < x { f.next_up() } else { f }
}

/// Far-field data of a node for the winding number: the Taylor expansion of the solid
/// angle about the node's centre up to the terms in the second moments (Barill et al.),
/// with the node's links so that the traversal reads nothing else.
#[derive(Clone, Copy, Debug, Default)]
#[repr(C)]
struct WindingNode {
    /// Area-weighted centroid of the triangles.
    center: DVec3,
    /// (beta * radius of the ball around `center` holding the triangles)^2.
    far2: f64,
    /// As in [`Node`].
    index: u32,
    count: u32,
    /// Sum of the area vectors.
    normal: [f32; 3],
    /// Trace of `moment`.
    trace: f32,
    /// Σ A ⊗ (centroid - center), column-major: column j is Σ A (centroid - center)_j.
    moment: [f32; 9],
    /// Per component i of the area vector, the symmetric Σ A_i ∫ d dᵀ / area with
    /// d = x - center, as (xx, yy, zz, xy, xz, yz).
    second: [[f32; 6]; 3],
    /// Traces of `second`.
    second_trace: [f32; 3],
}

/// A bounding-volume hierarchy over a surface's triangles answering geometric queries.
/// Shared freely between threads: every query takes `&self`.
#[derive(Clone, Debug)]
pub struct SurfaceIndex {
    pairs: Vec<Pair>,
    /// Triangle slot range of each node id.
    ranges: Vec<(u32, u32)>,
    winding: Vec<WindingNode>,
    bounds: (DVec3, DVec3),
    /// Triangle corners in BVH slot order.
    corners: Vec<[DVec3; 3]>,
    /// Original triangle index of each slot.
    ids: Vec<u32>,
    /// Slot of each original triangle (`u32::MAX` for unusable ones).
    slots: Vec<u32>,
    /// Pseudo-normals of each slot: face, edges 0..3 (edge k runs from corner k to k + 1),
    /// vertices 0..3.
    pseudo_normals: Vec<[DVec3; 7]>,
    beta: f64,
}

/// Lays the built tree out in sibling pairs (depth first), recording each node's range.
fn lay_out(
    built: &[BuildNode],
    i: usize,
    pairs: &mut Vec<Pair>,
    ranges: &mut Vec<(u32, u32)>,
) -> Node {
    let b = &built[i];
    let mut node = Node {
        min: [f32_down(b.min.x), f32_down(b.min.y), f32_down(b.min.z)],
        max: [f32_up(b.max.x), f32_up(b.max.y), f32_up(b.max.z)],
        index: b.start,
        count: b.count,
    };
    if b.skip != 0 {
        let p = pairs.len();
        pairs.push(Pair::default());
        ranges.extend([(0, 0), (0, 0)]);
        let left = lay_out(built, i + 1, pairs, ranges);
        let right = lay_out(built, i + b.skip as usize, pairs, ranges);
        let (l, r) = (&built[i + 1], &built[i + b.skip as usize]);
        ranges[2 * p] = (l.start, l.count);
        ranges[2 * p + 1] = (r.start, r.count);
        pairs[p] = Pair([left, right]);
        node.index = p as u32;
        node.count = 0;
    }
    node
}

const MAX_LEAF: usize = 8;
const MIN_LEAF: usize = 4;
const BINS: usize = 16;
const STACK: usize = 128;
const PARALLEL_BUILD: usize = 4096;

#[derive(Clone, Copy)]
struct Item {
    min: DVec3,
    max: DVec3,
    centroid: DVec3,
    id: u32,
}

fn half_area(min: DVec3, max: DVec3) -> f64 {
    let d = (max - min).max(DVec3::ZERO);
    d.x * d.y + d.y * d.z + d.z * d.x
}

fn build(items: &mut [Item], start: usize, depth: u32) -> Vec<BuildNode> {
    let mut min = DVec3::INFINITY;
    let mut max = DVec3::NEG_INFINITY;
    let mut cmin = DVec3::INFINITY;
    let mut cmax = DVec3::NEG_INFINITY;
    for it in items.iter() {
        min = min.min(it.min);
        max = max.max(it.max);
        cmin = cmin.min(it.centroid);
        cmax = cmax.max(it.centroid);
    }
    let n = items.len();
    let leaf = BuildNode {
        min,
        max,
        start: start as u32,
        count: n as u32,
        skip: 0,
    };
    if n <= MIN_LEAF {
        return vec![leaf];
    }
    let extent = cmax - cmin;
    let mid = if extent.max_element() <= 0.0 || !extent.is_finite() {
        // All centroids coincide (or are not finite): split by count.
        if n <= MAX_LEAF {
            return vec![leaf];
        }
        n / 2
    } else if depth > 40 {
        median_split(items, extent)
    } else {
        match sah_split(items, cmin, extent, min, max) {
            Some(mid) => mid,
            None if n <= MAX_LEAF => return vec![leaf],
            None => median_split(items, extent),
        }
    };
    let (left, right) = items.split_at_mut(mid);
    let (l, r) = if n >= PARALLEL_BUILD {
        rayon::join(
            || build(left, start, depth + 1),
            || build(right, start + mid, depth + 1),
        )
    } else {
        (
            build(left, start, depth + 1),
            build(right, start + mid, depth + 1),
        )
    };
    let mut nodes = Vec::with_capacity(1 + l.len() + r.len());
    nodes.push(BuildNode {
        skip: 1 + l.len() as u32,
        ..leaf
    });
    nodes.extend(l);
    nodes.extend(r);
    nodes
}

fn median_split(items: &mut [Item], extent: DVec3) -> usize {
    let axis = if extent.x >= extent.y && extent.x >= extent.z {
        0
    } else if extent.y >= extent.z {
        1
    } else {
        2
    };
    let mid = items.len() / 2;
    items.select_nth_unstable_by(mid, |a, b| a.centroid[axis].total_cmp(&b.centroid[axis]));
    mid
}

/// Binned SAH over the three axes; `None` when a leaf is cheaper.
fn sah_split(
    items: &mut [Item],
    cmin: DVec3,
    extent: DVec3,
    min: DVec3,
    max: DVec3,
) -> Option<usize> {
    let n = items.len();
    let mut best: Option<(f64, usize, usize)> = None; // (cost, axis, split bin)
    for axis in 0..3 {
        if extent[axis] <= 0.0 {
            continue;
        }
        let scale = BINS as f64 / extent[axis];
        let bin_of = |c: f64| (((c - cmin[axis]) * scale) as usize).min(BINS - 1);
        let mut counts = [0usize; BINS];
        let mut bmin = [DVec3::INFINITY; BINS];
        let mut bmax = [DVec3::NEG_INFINITY; BINS];
        for it in items.iter() {
            let b = bin_of(it.centroid[axis]);
            counts[b] += 1;
            bmin[b] = bmin[b].min(it.min);
            bmax[b] = bmax[b].max(it.max);
        }
        // Costs of the right sides, swept from the right.
        let mut right_cost = [0.0f64; BINS];
        let (mut rmin, mut rmax, mut rn) = (DVec3::INFINITY, DVec3::NEG_INFINITY, 0usize);
        for b in (1..BINS).rev() {
            rmin = rmin.min(bmin[b]);
            rmax = rmax.max(bmax[b]);
            rn += counts[b];
            right_cost[b] = if rn > 0 {
                half_area(rmin, rmax) * rn as f64
            } else {
                0.0
            };
        }
        let (mut lmin, mut lmax, mut ln) = (DVec3::INFINITY, DVec3::NEG_INFINITY, 0usize);
        for b in 1..BINS {
            lmin = lmin.min(bmin[b - 1]);
            lmax = lmax.max(bmax[b - 1]);
            ln += counts[b - 1];
            if ln == 0 || ln == n {
                continue;
            }
            let cost = half_area(lmin, lmax) * ln as f64 + right_cost[b];
            if best.is_none_or(|(c, _, _)| cost < c) {
                best = Some((cost, axis, b));
            }
        }
    }
    let (cost, axis, split) = best?;
    let parent = half_area(min, max);
    // Traversal costs about one triangle test; a leaf costs n.
    if n <= MAX_LEAF && parent > 0.0 && 1.0 + cost / parent >= n as f64 {
        return None;
    }
    let scale = BINS as f64 / extent[axis];
    let bin_of = |c: f64| (((c - cmin[axis]) * scale) as usize).min(BINS - 1);
    let mut i = 0;
    for j in 0..n {
        if bin_of(items[j].centroid[axis]) < split {
            items.swap(i, j);
            i += 1;
        }
    }
    (i > 0 && i < n).then_some(i)
}

#[inline]
fn box_distance2(min: DVec3, max: DVec3, p: DVec3) -> f64 {
    let d = (min - p).max(p - max).max(DVec3::ZERO);
    d.length_squared()
}

/// Closest point of triangle `abc` to `p` and the feature holding it (Ericson's regions).
#[inline]
fn closest_on_triangle(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> (DVec3, Feature) {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, Feature::Vertex(0));
    }
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return (b, Feature::Vertex(1));
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 && d1 > d3 {
        let v = d1 / (d1 - d3);
        return (a + ab * v, Feature::Edge(0));
    }
    let cp = p - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return (c, Feature::Vertex(2));
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 && d2 > d6 {
        let w = d2 / (d2 - d6);
        return (a + ac * w, Feature::Edge(2));
    }
    let va = d3 * d6 - d5 * d4;
    let e = d4 - d3;
    let f = d5 - d6;
    if va <= 0.0 && e >= 0.0 && f >= 0.0 && e + f > 0.0 {
        let w = e / (e + f);
        return (b + (c - b) * w, Feature::Edge(1));
    }
    let sum = va + vb + vc;
    if sum.is_nan() || sum <= 0.0 || va < 0.0 || vb < 0.0 || vc < 0.0 {
        // Zero-area (or numerically flat) triangle.
        return closest_on_flat_triangle(p, &[a, b, c]);
    }
    let denom = 1.0 / sum;
    (a + ab * (vb * denom) + ac * (vc * denom), Feature::Face)
}

/// Closest point of segment `ab` to `p` and its parameter.
#[inline]
fn closest_on_segment(p: DVec3, a: DVec3, b: DVec3) -> (DVec3, f64) {
    let d = b - a;
    let l2 = d.length_squared();
    let t = if l2 > 0.0 {
        ((p - a).dot(d) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a + d * t, t)
}

/// Closest point of a zero-area triangle: the closest of its three edges.
fn closest_on_flat_triangle(p: DVec3, corners: &[DVec3; 3]) -> (DVec3, Feature) {
    let mut best = (corners[0], Feature::Vertex(0), f64::INFINITY);
    for k in 0..3 {
        let (q, t) = closest_on_segment(p, corners[k], corners[(k + 1) % 3]);
        let d2 = (p - q).length_squared();
        if d2 < best.2 {
            let feature = if t <= 0.0 {
                Feature::Vertex(k as u8)
            } else if t >= 1.0 {
                Feature::Vertex(((k + 1) % 3) as u8)
            } else {
                Feature::Edge(k as u8)
            };
            best = (q, feature, d2);
        }
    }
    (best.0, best.1)
}

/// Solid angle of triangle `abc` seen from the origin (Van Oosterom & Strackee), signed
/// positive when the triangle turns counter-clockwise seen from the origin.
#[inline]
pub(crate) fn solid_angle(a: DVec3, b: DVec3, c: DVec3) -> f64 {
    let la = a.length();
    let lb = b.length();
    let lc = c.length();
    let det = a.dot(b.cross(c));
    let den = la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la;
    2.0 * det.atan2(den)
}

#[inline]
fn orient3d(a: DVec3, b: DVec3, c: DVec3, d: DVec3) -> f64 {
    let p = |v: DVec3| robust::Coord3D {
        x: v.x,
        y: v.y,
        z: v.z,
    };
    robust::orient3d(p(a), p(b), p(c), p(d))
}

/// True when segment `p`–`q` crosses triangle `t`: its ends strictly on opposite sides of
/// the plane, the crossing in the closed triangle (an edge through an edge counts, as in
/// mirror-symmetric input), by exact predicates.
fn pierces(p: DVec3, q: DVec3, t: &[DVec3; 3]) -> bool {
    let dp = orient3d(t[0], t[1], t[2], p);
    let dq = orient3d(t[0], t[1], t[2], q);
    if !((dp > 0.0 && dq < 0.0) || (dp < 0.0 && dq > 0.0)) {
        return false;
    }
    let s = [
        orient3d(p, q, t[0], t[1]),
        orient3d(p, q, t[1], t[2]),
        orient3d(p, q, t[2], t[0]),
    ];
    s.iter().all(|&x| x >= 0.0) || s.iter().all(|&x| x <= 0.0)
}

/// True when triangles `a` and `b` (vertex indices `ia`, `ib`) cut through each other.
/// Neighbours sharing an edge never do; sharing a vertex, only their opposite edges can.
pub(crate) fn triangles_cross(ia: [u32; 3], a: &[DVec3; 3], ib: [u32; 3], b: &[DVec3; 3]) -> bool {
    let shared: Vec<usize> = (0..3).filter(|&k| ib.contains(&ia[k])).collect();
    let edges_pierce = |x: &[DVec3; 3], skip: Option<usize>, y: &[DVec3; 3]| {
        (0..3)
            .filter(|&k| skip.is_none_or(|v| k != v && (k + 1) % 3 != v))
            .any(|k| pierces(x[k], x[(k + 1) % 3], y))
    };
    match shared[..] {
        [] => edges_pierce(a, None, b) || edges_pierce(b, None, a),
        [ka] => {
            let kb = ib.iter().position(|&v| v == ia[ka]).unwrap_or(0);
            edges_pierce(a, Some(ka), b) || edges_pierce(b, Some(kb), a)
        }
        _ => false,
    }
}

/// Separating-axis test of a triangle against the box `center ± half` (touching counts).
fn triangle_box_overlap(center: DVec3, half: DVec3, tri: &[DVec3; 3]) -> bool {
    let v = [tri[0] - center, tri[1] - center, tri[2] - center];
    // Box face normals.
    let tmin = v[0].min(v[1]).min(v[2]);
    let tmax = v[0].max(v[1]).max(v[2]);
    if tmin.cmpgt(half).any() || tmax.cmplt(-half).any() {
        return false;
    }
    // Triangle normal.
    let e = [v[1] - v[0], v[2] - v[1], v[0] - v[2]];
    let normal = e[0].cross(e[1]);
    let r = half.dot(normal.abs());
    if normal.dot(v[0]).abs() > r {
        return false;
    }
    // Edge × box axis.
    for edge in e {
        for axis in [DVec3::X, DVec3::Y, DVec3::Z] {
            let a = edge.cross(axis);
            let p0 = a.dot(v[0]);
            let p1 = a.dot(v[1]);
            let p2 = a.dot(v[2]);
            let r = half.dot(a.abs());
            if p0.min(p1).min(p2) > r || p0.max(p1).max(p2) < -r {
                return false;
            }
        }
    }
    true
}

impl SurfaceIndex {
    /// Builds the index of `surface` (copied). The surface should be valid (see
    /// [`Surface::prepared`]); triangles with out-of-range indices are ignored.
    pub fn new(surface: &Surface) -> SurfaceIndex {
        let vertices = &surface.vertices;
        // Triangles with an out-of-range index become [MAX; 3] and are left out.
        let triangles: Vec<[u32; 3]> = surface
            .triangles
            .iter()
            .map(|t| {
                if t.iter().all(|&v| (v as usize) < vertices.len()) {
                    *t
                } else {
                    [u32::MAX; 3]
                }
            })
            .collect();
        let usable = |t: &[u32; 3]| t[0] != u32::MAX;
        let corners_of = |t: &[u32; 3]| t.map(|v| vertices[v as usize]);

        let mut items: Vec<Item> = triangles
            .par_iter()
            .enumerate()
            .filter(|(_, t)| usable(t))
            .map(|(i, t)| {
                let [a, b, c] = corners_of(t);
                Item {
                    min: a.min(b).min(c),
                    max: a.max(b).max(c),
                    centroid: (a + b + c) / 3.0,
                    id: i as u32,
                }
            })
            .collect();
        let built = if items.is_empty() {
            Vec::new()
        } else {
            build(&mut items, 0, 0)
        };
        let mut pairs = Vec::new();
        let mut ranges = Vec::new();
        let mut bounds = (DVec3::INFINITY, DVec3::NEG_INFINITY);
        if let Some(root) = built.first() {
            bounds = (root.min, root.max);
            pairs.push(Pair::default());
            ranges.extend([(root.start, root.count), (0, 0)]);
            pairs[0].0[0] = lay_out(&built, 0, &mut pairs, &mut ranges);
        }
        drop(built);
        let ids: Vec<u32> = items.iter().map(|it| it.id).collect();
        let mut slots = vec![u32::MAX; triangles.len()];
        for (slot, &id) in ids.iter().enumerate() {
            slots[id as usize] = slot as u32;
        }
        let corners: Vec<[DVec3; 3]> = ids
            .iter()
            .map(|&i| corners_of(&triangles[i as usize]))
            .collect();
        // Pseudo-normals.
        let face_normals: Vec<DVec3> = triangles
            .par_iter()
            .map(|t| {
                if !usable(t) {
                    return DVec3::ZERO;
                }
                let [a, b, c] = corners_of(t);
                area_vector(a, b, c).normalize_or_zero()
            })
            .collect();
        let mut edge_normals = vec![[DVec3::ZERO; 3]; triangles.len()];
        let edges = sorted_edges(&triangles);
        for range in edge_groups(&edges) {
            let group = &edges[range];
            let (u, v) = edge_vertices(group[0].0);
            if u == u32::MAX {
                continue;
            }
            let sum: DVec3 = group.iter().map(|e| face_normals[e.1 as usize]).sum();
            let normal = sum.normalize_or_zero();
            for e in group {
                let t = triangles[e.1 as usize];
                for k in 0..3 {
                    let (x, y) = (t[k], t[(k + 1) % 3]);
                    if (x == u && y == v) || (x == v && y == u) {
                        edge_normals[e.1 as usize][k] = normal;
                    }
                }
            }
        }
        let mut vertex_normals = vec![DVec3::ZERO; vertices.len()];
        for (t, tri) in triangles.iter().enumerate() {
            if !usable(tri) {
                continue;
            }
            let p = corners_of(tri);
            for k in 0..3 {
                let e1 = p[(k + 1) % 3] - p[k];
                let e2 = p[(k + 2) % 3] - p[k];
                let angle = e1.angle_between(e2);
                if angle.is_finite() {
                    vertex_normals[tri[k] as usize] += face_normals[t] * angle;
                }
            }
        }
        for n in &mut vertex_normals {
            *n = n.normalize_or_zero();
        }
        let pseudo_normals = ids
            .iter()
            .map(|&t| {
                let t = t as usize;
                let [e0, e1, e2] = edge_normals[t];
                let [v0, v1, v2] = triangles[t].map(|v| vertex_normals[v as usize]);
                [face_normals[t], e0, e1, e2, v0, v1, v2]
            })
            .collect();

        let mut index = SurfaceIndex {
            pairs,
            ranges,
            winding: Vec::new(),
            bounds,
            corners,
            ids,
            slots,
            pseudo_normals,
            beta: 2.0,
        };
        index.winding = index.winding_nodes();
        index
    }

    /// The far-field data of every node, from the triangles of its slot range.
    fn winding_nodes(&self) -> Vec<WindingNode> {
        let beta2 = self.beta * self.beta;
        let area: Vec<(DVec3, DVec3)> = self
            .corners
            .iter()
            .map(|[a, b, c]| (0.5 * area_vector(*a, *b, *c), (*a + *b + *c) / 3.0))
            .collect();
        self.ranges
            .par_iter()
            .enumerate()
            .map(|(id, &(start, count))| {
                if count == 0 {
                    return WindingNode::default();
                }
                let node = self.node(id as u32);
                let range = start as usize..(start + count) as usize;
                let mut normal = DVec3::ZERO;
                let mut weighted = DVec3::ZERO;
                let mut weight = 0.0;
                let mut plain = DVec3::ZERO;
                for &(a, c) in &area[range.clone()] {
                    normal += a;
                    let w = a.length();
                    weighted += c * w;
                    weight += w;
                    plain += c;
                }
                let center = if weight > 0.0 {
                    weighted / weight
                } else {
                    plain / count as f64
                };
                let mut moment = DMat3::ZERO;
                let mut second = [DMat3::ZERO; 3];
                let mut radius2: f64 = 0.0;
                let outer = |u: DVec3, v: DVec3| DMat3::from_cols(u * v.x, u * v.y, u * v.z);
                for (&(a, c), corners) in area[range.clone()].iter().zip(&self.corners[range]) {
                    let d = c - center;
                    moment += outer(a, d);
                    let v = corners.map(|p| p - center);
                    let sum = v[0] + v[1] + v[2];
                    // ∫ d dᵀ over the triangle, divided by its area.
                    let s = (outer(v[0], v[0])
                        + outer(v[1], v[1])
                        + outer(v[2], v[2])
                        + outer(sum, sum))
                        * (1.0 / 12.0);
                    for (i, m) in second.iter_mut().enumerate() {
                        *m += s * a[i];
                    }
                    for p in v {
                        radius2 = radius2.max(p.length_squared());
                    }
                }
                let trace = |m: &DMat3| m.x_axis.x + m.y_axis.y + m.z_axis.z;
                let f = |v: DVec3| [v.x as f32, v.y as f32, v.z as f32];
                let m = moment.to_cols_array().map(|x| x as f32);
                let symmetric = |m: &DMat3| {
                    [
                        m.x_axis.x, m.y_axis.y, m.z_axis.z, m.y_axis.x, m.z_axis.x, m.z_axis.y,
                    ]
                    .map(|x| x as f32)
                };
                WindingNode {
                    center,
                    far2: beta2 * radius2,
                    index: node.index,
                    count: node.count,
                    normal: f(normal),
                    trace: trace(&moment) as f32,
                    moment: m,
                    second: [
                        symmetric(&second[0]),
                        symmetric(&second[1]),
                        symmetric(&second[2]),
                    ],
                    second_trace: [
                        trace(&second[0]) as f32,
                        trace(&second[1]) as f32,
                        trace(&second[2]) as f32,
                    ],
                }
            })
            .collect()
    }

    #[inline]
    fn node(&self, id: u32) -> &Node {
        &self.pairs[(id >> 1) as usize].0[(id & 1) as usize]
    }

    /// Sets the accuracy parameter of [`SurfaceIndex::winding_number`]: a node is
    /// approximated when the query is farther than `beta` times its radius (default 2;
    /// larger is slower and more accurate).
    pub fn set_beta(&mut self, beta: f64) {
        self.beta = beta.max(1.0);
        self.winding = self.winding_nodes();
    }

    /// Number of triangles indexed.
    pub fn len(&self) -> usize {
        self.ids.len()
    }

    /// True when no triangle is indexed.
    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }

    /// Bounding box of the surface; `(+inf, -inf)` when empty.
    pub fn bounding_box(&self) -> (DVec3, DVec3) {
        self.bounds
    }

    /// The closest point of the surface to `p`. On an empty index the hit has infinite
    /// distance, triangle `u32::MAX` and a zero normal.
    pub fn closest_point(&self, p: DVec3) -> ClosestHit {
        let mut best_d2 = f64::INFINITY;
        let mut best = (p, Feature::Face, usize::MAX);
        if !self.pairs.is_empty() {
            let mut stack = [(0u32, 0.0f64); STACK];
            stack[0] = (0, self.node(0).distance2(p));
            let mut sp = 1;
            while sp > 0 {
                sp -= 1;
                let (i, d2) = stack[sp];
                if d2 >= best_d2 {
                    continue;
                }
                let node = self.node(i);
                if node.count > 0 {
                    let start = node.index as usize;
                    for slot in start..start + node.count as usize {
                        let c = &self.corners[slot];
                        let (q, feature) = closest_on_triangle(p, c[0], c[1], c[2]);
                        let d2 = (p - q).length_squared();
                        if d2 < best_d2 {
                            best_d2 = d2;
                            best = (q, feature, slot);
                        }
                    }
                    continue;
                }
                let pair = &self.pairs[node.index as usize].0;
                let (l, r) = (2 * node.index, 2 * node.index + 1);
                let dl = pair[0].distance2(p);
                let dr = pair[1].distance2(p);
                let (near, dn, far, df) = if dl <= dr {
                    (l, dl, r, dr)
                } else {
                    (r, dr, l, dl)
                };
                if df < best_d2 {
                    stack[sp] = (far, df);
                    sp += 1;
                }
                if dn < best_d2 {
                    stack[sp] = (near, dn);
                    sp += 1;
                }
            }
        }
        let (point, feature, slot) = best;
        if slot == usize::MAX {
            return ClosestHit {
                point: p,
                distance: f64::INFINITY,
                triangle: u32::MAX,
                normal: DVec3::ZERO,
            };
        }
        let t = self.ids[slot] as usize;
        let normals = &self.pseudo_normals[slot];
        let normal = match feature {
            Feature::Face => normals[0],
            Feature::Edge(k) => normals[1 + k as usize],
            Feature::Vertex(k) => normals[4 + k as usize],
        };
        ClosestHit {
            point,
            distance: best_d2.sqrt(),
            triangle: t as u32,
            normal,
        }
    }

    /// Generalized winding number of the surface at `p` (Barill et al. 2018): about 1
    /// inside a closed outward surface, 0 outside, 2 inside two nested shells. Far nodes
    /// of the hierarchy use a second-order dipole expansion, near triangles exact solid
    /// angles.
    pub fn winding_number(&self, p: DVec3) -> f64 {
        if self.pairs.is_empty() {
            return 0.0;
        }
        let mut sum = 0.0;
        let mut stack = [0u32; STACK];
        let mut sp = 1;
        while sp > 0 {
            sp -= 1;
            let i = stack[sp] as usize;
            let w = &self.winding[i];
            let r = w.center - p;
            let d2 = r.length_squared();
            if d2 > w.far2 {
                let inv2 = 1.0 / d2;
                let inv3 = inv2 * inv2.sqrt();
                let inv5 = inv3 * inv2;
                let v = |a: [f32; 3]| DVec3::new(a[0] as f64, a[1] as f64, a[2] as f64);
                let first = r.dot(v(w.normal)) * inv3;
                let m = &w.moment;
                let mr = v([m[0], m[1], m[2]]) * r.x
                    + v([m[3], m[4], m[5]]) * r.y
                    + v([m[6], m[7], m[8]]) * r.z;
                let second = (w.trace as f64 - 3.0 * r.dot(mr) * inv2) * inv3;
                let sym = |s: &[f32; 6]| {
                    let [xx, yy, zz, xy, xz, yz] = s.map(|x| x as f64);
                    DVec3::new(
                        xx * r.x + xy * r.y + xz * r.z,
                        xy * r.x + yy * r.y + yz * r.z,
                        xz * r.x + yz * r.y + zz * r.z,
                    )
                };
                let c = [sym(&w.second[0]), sym(&w.second[1]), sym(&w.second[2])];
                let contracted = c[0].x + c[1].y + c[2].z;
                let cubic = r.dot(DVec3::new(r.dot(c[0]), r.dot(c[1]), r.dot(c[2])));
                let third = 0.5
                    * (-3.0 * (2.0 * contracted + r.dot(v(w.second_trace))) * inv5
                        + 15.0 * cubic * inv5 * inv2);
                sum += first + second + third;
                continue;
            }
            if w.count > 0 {
                let start = w.index as usize;
                for c in &self.corners[start..start + w.count as usize] {
                    sum += solid_angle(c[0] - p, c[1] - p, c[2] - p);
                }
            } else {
                stack[sp] = 2 * w.index + 1;
                stack[sp + 1] = 2 * w.index;
                sp += 2;
            }
        }
        sum / (4.0 * PI)
    }

    /// Winding number summed exactly over every triangle (slow; for checks).
    pub fn winding_number_exact(&self, p: DVec3) -> f64 {
        self.corners
            .iter()
            .map(|c| solid_angle(c[0] - p, c[1] - p, c[2] - p))
            .sum::<f64>()
            / (4.0 * PI)
    }

    /// True when the winding number at `p` is above 1/2.
    pub fn is_inside(&self, p: DVec3) -> bool {
        self.winding_number(p) > 0.5
    }

    /// Distance to the surface, negative inside (inside by winding number).
    pub fn signed_distance(&self, p: DVec3) -> f64 {
        let d = self.closest_point(p).distance;
        if self.is_inside(p) { -d } else { d }
    }

    /// The first crossing of segment `a`–`b` with the surface: its parameter `t` in [0, 1]
    /// from `a` and the point. Crossings are found with exact orientation predicates, so a
    /// segment through an edge or a vertex is not missed; a segment lying in a triangle's
    /// plane does not cross it.
    pub fn segment_crossing(&self, a: DVec3, b: DVec3) -> Option<(f64, DVec3)> {
        if self.pairs.is_empty() || a == b {
            return None;
        }
        let d = b - a;
        let inv = d.recip();
        let mut best_t = f64::INFINITY;
        // Parametric interval of the segment inside a box, or None.
        let slab = |node: &Node, t_max: f64| -> Option<f64> {
            let (min, max) = (node.min(), node.max());
            let t1 = (min - a) * inv;
            let t2 = (max - a) * inv;
            // A zero direction component gives ±inf or NaN (0 * inf); handle it by containment.
            let mut lo: f64 = 0.0;
            let mut hi: f64 = t_max.min(1.0);
            for k in 0..3 {
                if d[k] == 0.0 {
                    if a[k] < min[k] || a[k] > max[k] {
                        return None;
                    }
                } else {
                    lo = lo.max(t1[k].min(t2[k]));
                    hi = hi.min(t1[k].max(t2[k]));
                }
            }
            (lo <= hi).then_some(lo)
        };
        let mut stack = [0u32; STACK];
        let mut sp = 0;
        if slab(self.node(0), 1.0).is_some() {
            sp = 1;
        }
        while sp > 0 {
            sp -= 1;
            let node = self.node(stack[sp]);
            if node.count > 0 {
                let start = node.index as usize;
                for c in &self.corners[start..start + node.count as usize] {
                    let da = orient3d(c[0], c[1], c[2], a);
                    let db = orient3d(c[0], c[1], c[2], b);
                    if (da > 0.0 && db > 0.0) || (da < 0.0 && db < 0.0) || (da == 0.0 && db == 0.0)
                    {
                        continue;
                    }
                    let s1 = orient3d(a, b, c[0], c[1]);
                    let s2 = orient3d(a, b, c[1], c[2]);
                    let s3 = orient3d(a, b, c[2], c[0]);
                    let positive = s1 >= 0.0 && s2 >= 0.0 && s3 >= 0.0;
                    let negative = s1 <= 0.0 && s2 <= 0.0 && s3 <= 0.0;
                    if !(positive || negative) || (s1 == 0.0 && s2 == 0.0 && s3 == 0.0) {
                        continue;
                    }
                    let t = (da / (da - db)).clamp(0.0, 1.0);
                    if t < best_t {
                        best_t = t;
                    }
                }
                continue;
            }
            let pair = &self.pairs[node.index as usize].0;
            let (l, r) = (2 * node.index, 2 * node.index + 1);
            let tl = slab(&pair[0], best_t);
            let tr = slab(&pair[1], best_t);
            match (tl, tr) {
                (Some(x), Some(y)) => {
                    let (near, far) = if x <= y { (l, r) } else { (r, l) };
                    stack[sp] = far;
                    stack[sp + 1] = near;
                    sp += 2;
                }
                (Some(_), None) => {
                    stack[sp] = l;
                    sp += 1;
                }
                (None, Some(_)) => {
                    stack[sp] = r;
                    sp += 1;
                }
                (None, None) => {}
            }
        }
        best_t.is_finite().then(|| (best_t, a + d * best_t))
    }

    /// Clears `out` and fills it with the triangles overlapping the box `min`–`max`
    /// (touching counts), by bounding boxes first and then an exact separating-axis test.
    pub fn triangles_in_box(&self, min: DVec3, max: DVec3, out: &mut Vec<u32>) {
        out.clear();
        if self.pairs.is_empty() {
            return;
        }
        let center = (min + max) * 0.5;
        let half = (max - min) * 0.5;
        let overlaps = |n: &Node| !(n.min().cmpgt(max).any() || n.max().cmplt(min).any());
        let mut stack = [0u32; STACK];
        let mut sp = 1;
        while sp > 0 {
            sp -= 1;
            let node = self.node(stack[sp]);
            if !overlaps(node) {
                continue;
            }
            if node.count > 0 {
                let start = node.index as usize;
                for slot in start..start + node.count as usize {
                    let c = &self.corners[slot];
                    let tmin = c[0].min(c[1]).min(c[2]);
                    let tmax = c[0].max(c[1]).max(c[2]);
                    if tmin.cmpgt(max).any() || tmax.cmplt(min).any() {
                        continue;
                    }
                    if triangle_box_overlap(center, half, c) {
                        out.push(self.ids[slot]);
                    }
                }
            } else {
                stack[sp] = 2 * node.index + 1;
                stack[sp + 1] = 2 * node.index;
                sp += 2;
            }
        }
    }

    /// Corners of triangle `t` (numbered as in the surface given to
    /// [`SurfaceIndex::new`]), or `None` when there is no such triangle or it was left out.
    pub fn triangle(&self, t: u32) -> Option<[DVec3; 3]> {
        let slot = *self.slots.get(t as usize)?;
        self.corners.get(slot as usize).copied()
    }
}

/// The point of triangle (a, b, c) closest to `p`.
pub fn closest_point_on_triangle(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> DVec3 {
    closest_on_triangle(p, a, b, c).0
}

/// True when the triangle overlaps the closed box [min, max] (separating axes).
pub fn triangle_meets_box(min: DVec3, max: DVec3, triangle: &[DVec3; 3]) -> bool {
    triangle_box_overlap((min + max) * 0.5, (max - min) * 0.5, triangle)
}

/// Closed, outward-oriented test and demo shapes.
pub mod shapes {
    use std::collections::HashMap;

    use glam::DVec3;

    use super::Surface;

    /// A sphere made by subdividing an icosahedron `subdivisions` times:
    /// 20 · 4^subdivisions triangles (6 gives 81,920), vertices on the sphere.
    pub fn icosphere(subdivisions: u32, center: DVec3, radius: f64) -> Surface {
        let phi = (1.0 + 5f64.sqrt()) / 2.0;
        let mut vertices: Vec<DVec3> = Vec::new();
        for a in [-1.0, 1.0] {
            for b in [-phi, phi] {
                vertices.push(DVec3::new(a, b, 0.0));
                vertices.push(DVec3::new(0.0, a, b));
                vertices.push(DVec3::new(b, 0.0, a));
            }
        }
        // Faces: the triples of vertices at mutual distance 2 (the edge length).
        let mut triangles: Vec<[u32; 3]> = Vec::new();
        let near = |i: usize, j: usize| ((vertices[i] - vertices[j]).length() - 2.0).abs() < 1e-9;
        for i in 0..12 {
            for j in i + 1..12 {
                for k in j + 1..12 {
                    if near(i, j) && near(j, k) && near(k, i) {
                        let (a, b, c) = (vertices[i], vertices[j], vertices[k]);
                        if (b - a).cross(c - a).dot(a + b + c) > 0.0 {
                            triangles.push([i as u32, j as u32, k as u32]);
                        } else {
                            triangles.push([i as u32, k as u32, j as u32]);
                        }
                    }
                }
            }
        }
        for v in &mut vertices {
            *v = v.normalize();
        }
        for _ in 0..subdivisions {
            let mut midpoints: HashMap<(u32, u32), u32> = HashMap::new();
            let mut next = Vec::with_capacity(triangles.len() * 4);
            let mut midpoint = |a: u32, b: u32, vertices: &mut Vec<DVec3>| {
                *midpoints.entry((a.min(b), a.max(b))).or_insert_with(|| {
                    let m = (vertices[a as usize] + vertices[b as usize]).normalize();
                    vertices.push(m);
                    (vertices.len() - 1) as u32
                })
            };
            for &[a, b, c] in &triangles {
                let ab = midpoint(a, b, &mut vertices);
                let bc = midpoint(b, c, &mut vertices);
                let ca = midpoint(c, a, &mut vertices);
                next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
            }
            triangles = next;
        }
        for v in &mut vertices {
            *v = center + *v * radius;
        }
        Surface {
            vertices,
            triangles,
        }
    }

    /// A torus around the z axis through the origin: tube centre at distance
    /// `major_radius`, tube radius `minor_radius`, `n_major` × `n_minor` quads split in two
    /// (each count at least 3).
    pub fn torus(major_radius: f64, minor_radius: f64, n_major: u32, n_minor: u32) -> Surface {
        let (nu, nv) = (n_major.max(3), n_minor.max(3));
        let mut vertices = Vec::with_capacity((nu * nv) as usize);
        for i in 0..nu {
            let u = 2.0 * std::f64::consts::PI * i as f64 / nu as f64;
            for j in 0..nv {
                let v = 2.0 * std::f64::consts::PI * j as f64 / nv as f64;
                let ring = major_radius + minor_radius * v.cos();
                vertices.push(DVec3::new(
                    ring * u.cos(),
                    ring * u.sin(),
                    minor_radius * v.sin(),
                ));
            }
        }
        let id = |i: u32, j: u32| (i % nu) * nv + (j % nv);
        let mut triangles = Vec::with_capacity((2 * nu * nv) as usize);
        for i in 0..nu {
            for j in 0..nv {
                let (p00, p10, p11, p01) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
                triangles.push([p00, p10, p11]);
                triangles.push([p00, p11, p01]);
            }
        }
        Surface {
            vertices,
            triangles,
        }
    }

    /// The axis-aligned box `min`–`max` as 12 triangles.
    pub fn cuboid(min: DVec3, max: DVec3) -> Surface {
        let vertices = (0..8)
            .map(|i| {
                DVec3::new(
                    if i & 1 == 0 { min.x } else { max.x },
                    if i & 2 == 0 { min.y } else { max.y },
                    if i & 4 == 0 { min.z } else { max.z },
                )
            })
            .collect();
        let triangles = vec![
            [0, 2, 3],
            [0, 3, 1], // z = min
            [4, 5, 7],
            [4, 7, 6], // z = max
            [0, 1, 5],
            [0, 5, 4], // y = min
            [2, 6, 7],
            [2, 7, 3], // y = max
            [0, 4, 6],
            [0, 6, 2], // x = min
            [1, 3, 7],
            [1, 7, 5], // x = max
        ];
        Surface {
            vertices,
            triangles,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::shapes::{cuboid, icosphere, torus};
    use super::*;
    use proptest::prelude::*;

    fn brute_closest(s: &Surface, p: DVec3) -> f64 {
        s.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|v| s.vertices[v as usize]);
                (closest_on_triangle(p, a, b, c).0 - p).length()
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// A star-shaped random closed surface: an icosphere with radially jittered vertices.
    fn bumpy_sphere(seed: u64, subdivisions: u32, amplitude: f64) -> Surface {
        let mut s = icosphere(subdivisions, DVec3::new(0.3, -0.2, 0.1), 1.0);
        let mut state = seed | 1;
        let c = DVec3::new(0.3, -0.2, 0.1);
        for v in &mut s.vertices {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let jitter = 1.0 + amplitude * (2.0 * (state % 10_000) as f64 / 10_000.0 - 1.0);
            *v = c + (*v - c) * jitter;
        }
        s
    }

    fn tet(offset: DVec3) -> Surface {
        Surface {
            vertices: vec![
                offset,
                offset + DVec3::X,
                offset + DVec3::Y,
                offset + DVec3::Z,
            ],
            triangles: vec![[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]],
        }
    }

    fn merge(a: &Surface, b: &Surface) -> Surface {
        let mut s = a.clone();
        let n = s.vertices.len() as u32;
        s.vertices.extend(&b.vertices);
        s.triangles
            .extend(b.triangles.iter().map(|t| t.map(|v| v + n)));
        s
    }

    #[test]
    fn shapes_are_closed_and_outward() {
        for (s, volume) in [
            (icosphere(3, DVec3::ONE, 2.0), 4.0 / 3.0 * PI * 8.0),
            (torus(2.0, 0.5, 64, 32), 2.0 * PI * PI * 2.0 * 0.25),
            (cuboid(DVec3::ZERO, DVec3::new(1.0, 2.0, 3.0)), 6.0),
        ] {
            s.validate().unwrap();
            let v = s.signed_volume();
            assert!(
                v > 0.0 && (v - volume).abs() < 0.05 * volume,
                "{v} vs {volume}"
            );
        }
        assert_eq!(icosphere(6, DVec3::ZERO, 1.0).triangles.len(), 81_920);
        tet(DVec3::ZERO).validate().unwrap();
        assert!(tet(DVec3::ZERO).signed_volume() > 0.0);
    }

    #[test]
    fn empty_and_nan_and_range() {
        let e = Surface::default().validate().unwrap_err();
        assert!(e.contains("empty"), "{e}");
        let mut s = tet(DVec3::ZERO);
        s.vertices[2].y = f64::NAN;
        let e = s.validate().unwrap_err();
        assert!(e.contains("vertex 2") && e.contains("non-finite"), "{e}");
        let mut s = tet(DVec3::ZERO);
        s.triangles[1][2] = 9;
        let e = s.validate().unwrap_err();
        assert!(e.contains("triangle 1") && e.contains("vertex 9"), "{e}");
        // Cleaning keeps the problems visible.
        assert!(s.cleaned().validate().unwrap_err().contains("vertex 9"));
        let mut s = tet(DVec3::ZERO);
        s.vertices[0] = DVec3::INFINITY;
        assert!(s.cleaned().validate().unwrap_err().contains("non-finite"));
    }

    #[test]
    fn open_box() {
        let mut s = cuboid(DVec3::ZERO, DVec3::ONE);
        s.triangles.truncate(10);
        let e = s.validate().unwrap_err();
        assert!(
            e.starts_with(
                "open boundary: 4 edges belong to one triangle, e.g. the edge between vertices ("
            ),
            "{e}"
        );
    }

    #[test]
    fn tetrahedra_sharing_an_edge_are_non_manifold() {
        // Second tetrahedron: rotated about the z axis through the origin so that it shares
        // the edge (0,0,0)-(0,0,1) with the first.
        let mut b = tet(DVec3::ZERO);
        for v in &mut b.vertices {
            *v = DVec3::new(-v.x, -v.y, v.z);
        }
        let s = merge(&tet(DVec3::ZERO), &b).cleaned();
        let e = s.validate().unwrap_err();
        assert!(
            e.contains("non-manifold") && e.contains("belongs to 4 triangles"),
            "{e}"
        );
    }

    #[test]
    fn tetrahedra_sharing_a_vertex_are_non_manifold() {
        let s = merge(&tet(DVec3::ZERO), &tet(DVec3::X)).cleaned();
        let e = s.validate().unwrap_err();
        assert!(
            e.contains("non-manifold: 1 vertex")
                && e.contains("(1, 0, 0)")
                && e.contains("2 separate fans"),
            "{e}"
        );
    }

    #[test]
    fn inconsistent_orientation_is_reported_and_fixed() {
        let mut s = icosphere(1, DVec3::ZERO, 1.0);
        s.triangles[5].swap(1, 2);
        let e = s.validate().unwrap_err();
        assert!(e.starts_with("inconsistent orientation: 3 edges"), "{e}");
        let o = s.oriented();
        o.validate().unwrap();
        assert!(o.signed_volume() > 0.0);
        assert!(s.prepared().is_ok());
    }

    #[test]
    fn oriented_flips_inside_out_components() {
        let outer = icosphere(2, DVec3::ZERO, 2.0);
        let mut inner = icosphere(2, DVec3::ZERO, 1.0);
        for t in &mut inner.triangles {
            t.swap(1, 2);
        }
        let mut far = tet(DVec3::splat(5.0));
        for t in &mut far.triangles {
            t.swap(1, 2);
        }
        let s = merge(&merge(&outer, &inner), &far);
        assert_eq!(s.components().1, 3);
        let o = s.oriented();
        o.validate().unwrap();
        let v = o.signed_volume();
        // The inner sphere bounds a cavity: it faces inwards, so its volume counts negative
        // and the winding number inside it is 0.
        let expected = 4.0 / 3.0 * PI * (8.0 - 1.0) + 1.0 / 6.0;
        assert!((v - expected).abs() < 0.1 * expected, "{v}");
        let index = SurfaceIndex::new(&o);
        assert!(index.winding_number(DVec3::splat(0.1)).abs() < 0.02);
        assert!((index.winding_number(DVec3::new(1.5, 0.0, 0.0)) - 1.0).abs() < 0.02);
        assert!((index.winding_number(DVec3::new(5.1, 5.1, 5.1)) - 1.0).abs() < 0.02);
        assert!(index.winding_number(DVec3::new(3.0, 0.0, 0.0)).abs() < 0.02);
    }

    #[test]
    fn cleaning_welds_soup_and_drops_unused() {
        let s = icosphere(2, DVec3::ZERO, 1.0);
        // Triangle soup, as STL gives it, with an unused vertex.
        let mut soup = Surface::default();
        soup.vertices.push(DVec3::splat(7.0));
        for t in &s.triangles {
            let n = soup.vertices.len() as u32;
            soup.vertices.extend(t.map(|v| s.vertices[v as usize]));
            soup.triangles.push([n, n + 1, n + 2]);
        }
        assert!(soup.validate().is_err());
        let c = soup.cleaned();
        assert_eq!(c.vertices.len(), s.vertices.len());
        assert_eq!(c.triangles.len(), s.triangles.len());
        c.validate().unwrap();
    }

    #[test]
    fn cleaning_repairs_zero_area_caps() {
        // A cube whose top face has a flat triangle: the top-face diagonal is split at its
        // midpoint m, with triangle (a, b, m) flat and the other top triangle split in two.
        let mut s = cuboid(DVec3::ZERO, DVec3::ONE);
        // Top face is [4,5,7],[4,7,6]; put m on edge 4-7 and replace [4,5,7] with
        // [4,5,m],[5,7,m] and add the flat [4,m,7]... written as the cap (7, 4, m) whose long
        // edge 7->4 is shared with [4,7,6].
        let m = s.vertices.len() as u32;
        s.vertices.push((s.vertices[4] + s.vertices[7]) * 0.5);
        s.triangles.retain(|t| *t != [4, 5, 7]);
        s.triangles.extend([[4, 5, m], [5, 7, m], [7, 4, m]]);
        assert!(
            s.validate().is_ok(),
            "topologically closed with a flat triangle"
        );
        let c = s.cleaned();
        c.validate().unwrap();
        assert_eq!(c.triangles.len(), 14);
        assert!((c.signed_volume() - 1.0).abs() < 1e-12);
        assert!((c.area() - 6.0).abs() < 1e-12);
        // A needle: a triangle using the same position twice is welded away.
        let mut s = cuboid(DVec3::ZERO, DVec3::ONE);
        s.vertices.push(DVec3::ZERO);
        s.triangles.push([0, 8, 3]);
        let c = s.cleaned();
        assert_eq!(c.triangles.len(), 12);
        assert_eq!(c.vertices.len(), 8);
    }

    #[test]
    fn winding_numbers() {
        let s = icosphere(4, DVec3::ZERO, 1.0);
        let index = SurfaceIndex::new(&s);
        for p in [
            DVec3::ZERO,
            DVec3::new(0.5, 0.3, -0.2),
            DVec3::new(0.0, 0.0, 0.98),
        ] {
            assert!((index.winding_number(p) - 1.0).abs() < 5e-3, "{p}");
            assert!(index.is_inside(p));
        }
        for p in [
            DVec3::splat(1.0),
            DVec3::new(0.0, 0.0, 1.02),
            DVec3::new(100.0, 0.0, 0.0),
        ] {
            assert!(index.winding_number(p).abs() < 5e-3, "{p}");
            assert!(!index.is_inside(p));
        }
        let nested = merge(&s, &icosphere(3, DVec3::ZERO, 0.5));
        let index = SurfaceIndex::new(&nested);
        assert!((index.winding_number(DVec3::ZERO) - 2.0).abs() < 5e-3);
        assert!((index.winding_number(DVec3::new(0.7, 0.0, 0.0)) - 1.0).abs() < 5e-3);
        assert!(index.signed_distance(DVec3::new(0.75, 0.0, 0.0)) < 0.0);
        assert!(index.signed_distance(DVec3::new(0.0, 1.5, 0.0)) > 0.0);
    }

    #[test]
    fn small_and_degenerate_inputs() {
        // A single tetrahedron: the root is a leaf.
        let index = SurfaceIndex::new(&tet(DVec3::ZERO));
        assert_eq!(index.len(), 4);
        let hit = index.closest_point(DVec3::new(0.2, 0.2, -1.0));
        assert_eq!(hit.triangle, 3);
        assert!((hit.distance - 1.0).abs() < 1e-15 && hit.normal == DVec3::NEG_Z);
        assert_eq!(index.triangle(3), Some([DVec3::ZERO, DVec3::Y, DVec3::X]));
        assert_eq!(index.triangle(4), None);
        assert!((index.winding_number(DVec3::splat(0.1)) - 1.0).abs() < 1e-12);
        // Zero-area triangles and out-of-range indices do not break the queries.
        let mut s = cuboid(DVec3::ZERO, DVec3::ONE);
        s.vertices.push(DVec3::new(0.5, 0.5, 1.0));
        s.triangles.extend([[4, 7, 8], [4, 8, 8], [0, 1, 99]]);
        let index = SurfaceIndex::new(&s);
        assert_eq!(index.len(), 14);
        assert_eq!(index.triangle(14), None);
        for p in [
            DVec3::new(0.5, 0.5, 1.5),
            DVec3::new(0.2, 0.2, 1.1),
            DVec3::splat(0.5),
        ] {
            let hit = index.closest_point(p);
            assert!(hit.point.is_finite() && hit.normal.is_finite(), "{p}");
            let expected = (1.0 - p.z)
                .abs()
                .min(if p.z < 1.0 { 0.5 } else { f64::INFINITY });
            assert!(
                (hit.distance - expected).abs() < 1e-12,
                "{p}: {}",
                hit.distance
            );
        }
        let (q, _) = closest_on_triangle(
            DVec3::new(0.5, 1.0, 0.0),
            DVec3::ZERO,
            DVec3::X,
            DVec3::new(0.5, 0.0, 0.0),
        );
        assert_eq!(q, DVec3::new(0.5, 0.0, 0.0));
    }

    #[test]
    fn queries_on_empty_index() {
        let index = SurfaceIndex::new(&Surface::default());
        assert!(index.is_empty());
        assert_eq!(index.closest_point(DVec3::ZERO).triangle, u32::MAX);
        assert_eq!(index.winding_number(DVec3::ZERO), 0.0);
        assert_eq!(index.segment_crossing(DVec3::ZERO, DVec3::ONE), None);
        let mut out = vec![1];
        index.triangles_in_box(DVec3::ZERO, DVec3::ONE, &mut out);
        assert!(out.is_empty());
    }

    #[test]
    fn segment_crossings() {
        let s = icosphere(3, DVec3::ZERO, 1.0);
        let index = SurfaceIndex::new(&s);
        let (t, p) = index
            .segment_crossing(DVec3::ZERO, DVec3::new(2.0, 0.0, 0.0))
            .unwrap();
        assert!(
            (p.x - 1.0).abs() < 0.01 && (t - p.x / 2.0).abs() < 1e-12,
            "{t} {p}"
        );
        // First crossing from outside.
        let (t, p) = index
            .segment_crossing(DVec3::new(-3.0, 0.01, 0.02), DVec3::new(3.0, 0.01, 0.02))
            .unwrap();
        assert!(p.x < -0.98 && (t - (p.x + 3.0) / 6.0).abs() < 1e-12, "{p}");
        assert!(
            index
                .segment_crossing(DVec3::new(2.0, 2.0, 0.0), DVec3::new(2.0, -2.0, 0.0))
                .is_none()
        );
        assert!(
            index
                .segment_crossing(DVec3::ZERO, DVec3::new(0.5, 0.0, 0.0))
                .is_none()
        );
        // Through edges and a vertex of a cube: not missed.
        let cube = SurfaceIndex::new(&cuboid(DVec3::ZERO, DVec3::ONE));
        let (t, p) = cube
            .segment_crossing(DVec3::splat(0.5), DVec3::splat(1.5))
            .unwrap();
        assert!((t - 0.5).abs() < 1e-12 && (p - DVec3::ONE).length() < 1e-12);
        let (t, _) = cube
            .segment_crossing(DVec3::splat(0.5), DVec3::new(0.5, 0.5, 2.5))
            .unwrap();
        assert!((t - 0.25).abs() < 1e-12);
        let hit = cube.segment_crossing(DVec3::new(0.5, 0.5, 0.5), DVec3::new(2.5, 2.5, 0.5));
        assert!((hit.unwrap().0 - 0.25).abs() < 1e-12);
        let hit = cube.segment_crossing(DVec3::new(0.25, 0.25, 2.0), DVec3::new(0.75, 0.75, 0.0));
        assert!(
            (hit.unwrap().0 - 0.5).abs() < 1e-12,
            "diagonal of the top face"
        );
    }

    #[test]
    fn triangle_box_separating_axis() {
        let tri = [
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(0.0, 1.0, 0.0),
            DVec3::new(0.0, 0.0, 1.0),
        ];
        // Boxes overlap, triangle misses the corner box [0, 0.3]^3.
        assert!(!triangle_box_overlap(
            DVec3::splat(0.15),
            DVec3::splat(0.15),
            &tri
        ));
        assert!(triangle_box_overlap(
            DVec3::splat(0.2),
            DVec3::splat(0.15),
            &tri
        ));
        // Touching a vertex counts.
        assert!(triangle_box_overlap(
            DVec3::new(1.5, 0.0, 0.0),
            DVec3::splat(0.5),
            &tri
        ));
        // Separated only by the axis of the hypotenuse crossed with z.
        let flat = [DVec3::ZERO, DVec3::X, DVec3::Y];
        assert!(!triangle_box_overlap(
            DVec3::new(0.75, 0.75, 0.0),
            DVec3::new(0.15, 0.15, 0.1),
            &flat
        ));
        assert!(triangle_box_overlap(
            DVec3::new(0.5, 0.5, 0.0),
            DVec3::new(0.15, 0.15, 0.1),
            &flat
        ));
    }

    #[test]
    fn boxes_match_brute_force() {
        let s = torus(2.0, 0.7, 40, 20);
        let index = SurfaceIndex::new(&s);
        let mut out = Vec::new();
        let mut state = 12345u64;
        let mut rnd = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..200 {
            let c = DVec3::new(rnd() * 6.0 - 3.0, rnd() * 6.0 - 3.0, rnd() * 2.0 - 1.0);
            let h = DVec3::new(rnd(), rnd(), rnd()) * 0.4;
            index.triangles_in_box(c - h, c + h, &mut out);
            out.sort_unstable();
            let expected: Vec<u32> = (0..s.triangles.len() as u32)
                .filter(|&t| {
                    triangle_box_overlap(
                        c,
                        h,
                        &s.triangles[t as usize].map(|v| s.vertices[v as usize]),
                    )
                })
                .collect();
            assert_eq!(out, expected);
        }
        let (min, max) = index.bounding_box();
        assert!((min - DVec3::new(-2.7, -2.7, -0.7)).abs().max_element() < 1e-9);
        assert!((max - DVec3::new(2.7, 2.7, 0.7)).abs().max_element() < 0.01);
    }

    #[test]
    fn index_is_sync() {
        fn check<T: Sync + Send>() {}
        check::<SurfaceIndex>();
    }

    #[test]
    fn parallel_queries() {
        let s = icosphere(5, DVec3::ZERO, 1.0);
        let index = SurfaceIndex::new(&s);
        let point = |i: usize| DVec3::new(i as f64 / 1000.0 * 2.4 - 1.2, 0.1, 0.0);
        let parallel: Vec<(bool, f64)> = (0..1000)
            .into_par_iter()
            .map(|i| {
                (
                    index.is_inside(point(i)),
                    index.closest_point(point(i)).distance,
                )
            })
            .collect();
        for (i, &(inside, d)) in parallel.iter().enumerate() {
            assert_eq!(inside, index.winding_number_exact(point(i)) > 0.5);
            assert_eq!(d, index.closest_point(point(i)).distance);
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        #[test]
        fn closest_point_matches_brute_force_on_bumpy_spheres(
            seed in any::<u64>(),
            points in prop::collection::vec((-2.0f64..2.0, -2.0f64..2.0, -2.0f64..2.0), 20),
        ) {
            let s = bumpy_sphere(seed, 2, 0.25);
            s.validate().unwrap();
            let index = SurfaceIndex::new(&s);
            for (x, y, z) in points {
                let p = DVec3::new(x, y, z);
                let hit = index.closest_point(p);
                let brute = brute_closest(&s, p);
                prop_assert!((hit.distance - brute).abs() <= 1e-12 * (1.0 + brute));
                prop_assert!(((hit.point - p).length() - hit.distance).abs() < 1e-12);
                let t = s.triangles[hit.triangle as usize].map(|v| s.vertices[v as usize]);
                prop_assert!((closest_on_triangle(p, t[0], t[1], t[2]).0 - p).length() <= hit.distance + 1e-12);
                // Winding number and pseudo-normal agree on the side.
                let exact = index.winding_number_exact(p);
                let fast = index.winding_number(p);
                prop_assert!((exact - fast).abs() < 0.02, "{} vs {}", exact, fast);
                if hit.distance > 1e-6 {
                    let outside = (p - hit.point).dot(hit.normal) > 0.0;
                    prop_assert_eq!(outside, exact < 0.5);
                    prop_assert_eq!(index.signed_distance(p) < 0.0, exact > 0.5);
                }
            }
        }

        #[test]
        fn closest_point_matches_brute_force_on_tori(
            major in 1.0f64..3.0,
            minor in 0.1f64..0.9,
            points in prop::collection::vec((-4.0f64..4.0, -4.0f64..4.0, -1.5f64..1.5), 20),
        ) {
            let s = torus(major, minor, 24, 12);
            let index = SurfaceIndex::new(&s);
            for (x, y, z) in points {
                let p = DVec3::new(x, y, z);
                let hit = index.closest_point(p);
                let brute = brute_closest(&s, p);
                prop_assert!((hit.distance - brute).abs() <= 1e-12 * (1.0 + brute));
                let exact = index.winding_number_exact(p);
                prop_assert!((exact - index.winding_number(p)).abs() < 0.02);
                if hit.distance > 1e-6 {
                    prop_assert_eq!((p - hit.point).dot(hit.normal) > 0.0, exact < 0.5);
                }
            }
        }

        #[test]
        fn segment_crossing_changes_side(
            a in (-2.0f64..2.0, -2.0f64..2.0, -2.0f64..2.0),
            b in (-2.0f64..2.0, -2.0f64..2.0, -2.0f64..2.0),
        ) {
            let s = bumpy_sphere(7, 2, 0.25);
            let index = SurfaceIndex::new(&s);
            let (a, b) = (DVec3::new(a.0, a.1, a.2), DVec3::new(b.0, b.1, b.2));
            let (ia, ib) = (index.is_inside(a), index.is_inside(b));
            match index.segment_crossing(a, b) {
                None => prop_assert_eq!(ia, ib),
                Some((t, p)) => {
                    prop_assert!((0.0..=1.0).contains(&t));
                    prop_assert!(index.closest_point(p).distance < 1e-9);
                    // Nothing crosses before t.
                    if t > 1e-9 {
                        prop_assert!(index.segment_crossing(a, a + (b - a) * (t * 0.999)).is_none());
                    }
                }
            }
        }
    }

    /// Speed on an 81,920-triangle sphere (subdivision 6, 1% radial noise):
    /// `cargo test --release --lib geometry::surface::tests::speed -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn speed() {
        let s = bumpy_sphere(99, 6, 0.01);
        let start = std::time::Instant::now();
        let index = SurfaceIndex::new(&s);
        let build = start.elapsed();
        let center = DVec3::new(0.3, -0.2, 0.1);
        let mut state = 1u64;
        let mut rnd = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        // Z-order of a 256^3 grid over [-1.5, 1.5]^3 + center, for a coherent query order.
        let morton = |p: &DVec3| {
            let q = ((*p - center + DVec3::splat(1.5)) * (256.0 / 3.0)).as_uvec3();
            (0..8).fold(0u64, |k, b| {
                k | (((q.x >> b) & 1) as u64) << (3 * b)
                    | (((q.y >> b) & 1) as u64) << (3 * b + 1)
                    | (((q.z >> b) & 1) as u64) << (3 * b + 2)
            })
        };
        let n = 50_000;
        let edge = (s.vertices[s.triangles[0][0] as usize]
            - s.vertices[s.triangles[0][1] as usize])
            .length();
        println!(
            "{} triangles (edge ≈ {edge:.4}), index built in {:.1} ms",
            s.triangles.len(),
            build.as_secs_f64() * 1e3
        );
        for band in [0.01, 0.05] {
            let mut points: Vec<DVec3> = (0..n)
                .map(|_| {
                    let d = DVec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5).normalize();
                    let hit = index.closest_point(center + d);
                    hit.point + d * (2.0 * rnd() - 1.0) * band
                })
                .collect();
            for order in ["random order", "z-order"] {
                if order == "z-order" {
                    points.sort_by_key(morton);
                }
                let mut best = [f64::INFINITY; 3];
                let mut check = 0.0;
                for _ in 0..5 {
                    let t = std::time::Instant::now();
                    for p in &points {
                        check += index.closest_point(*p).distance;
                    }
                    best[0] = best[0].min(t.elapsed().as_secs_f64() / n as f64);
                    let t = std::time::Instant::now();
                    for p in &points {
                        check += index.winding_number(*p);
                    }
                    best[1] = best[1].min(t.elapsed().as_secs_f64() / n as f64);
                    let t = std::time::Instant::now();
                    for p in &points {
                        check += index.signed_distance(*p);
                    }
                    best[2] = best[2].min(t.elapsed().as_secs_f64() / n as f64);
                }
                println!(
                    "within ±{band} of the surface, {order}: closest point {:.2} µs, winding \
                     number {:.2} µs, signed distance {:.2} µs ({check:.1})",
                    best[0] * 1e6,
                    best[1] * 1e6,
                    best[2] * 1e6
                );
            }
            let max_err = points
                .iter()
                .take(2000)
                .map(|p| (index.winding_number(*p) - index.winding_number_exact(*p)).abs())
                .fold(0.0, f64::max);
            println!("  max winding number error (beta 2) on 2000 points: {max_err:.2e}");
        }
    }
}
