//! Topological repair for the 3D quality stage: edge removals (3-2, 4-4, 5-6... flips) and
//! 2-3 flips around bad tets.
//!
//! Vertex moves cannot lift a tet whose four vertices lie on one planar part of the surface
//! (a snapped grid edge between two boundary cells): such a tet is the degenerate seam between
//! two triangulations of the same surface quad. A flip replaces a small cluster of tets by
//! another filling the same polytope, so it changes which of the two triangulations is used
//! and the seam disappears.
//!
//! A flip is kept only when every new tet is positive and the worst dihedral score of the
//! cluster rises. Flips inside one region never change the region boundary. A cluster with
//! both regions may be retagged only if every face that ends up between the regions has its
//! three vertices on the surface and every edge of the cluster stays on zero or two such faces,
//! so the interface stays on the input and manifold.

use glam::DVec3;
use smallvec::SmallVec;

use crate::mesh::{Region, TetMesh};

use crate::geometry::angles::{dihedral_score, orient3};

/// Whether a vertex lies on the input surface (cached, callable from many threads).
type OnSurface<'a> = dyn Fn(u32) -> bool + Sync + 'a;

/// A flip found on a snapshot of the mesh: the tets it removes and those it adds.
struct Proposal {
    old: SmallVec<[u32; 8]>,
    new: SmallVec<[([u32; 4], Region); 10]>,
}

/// The mesh with its vertex -> tets stars, where tets are removed by marking. The stars of the
/// tets there at the start are compressed rows ([`stars`](crate::systems::quality::stars));
/// tets added by flips go to a short list per vertex (`added_at` gives its slot): one small
/// vector per vertex was 100 bytes a vertex and the quality stage's largest table.
struct FlipMesh<'a> {
    mesh: &'a mut TetMesh,
    alive: Vec<bool>,
    offsets: Vec<u32>,
    items: Vec<u32>,
    added_at: Vec<u32>,
    added: Vec<SmallVec<[u32; 6]>>,
}

impl FlipMesh<'_> {
    fn points(&self, t: [u32; 4]) -> [DVec3; 4] {
        t.map(|v| self.mesh.vertices[v as usize])
    }

    fn score(&self, t: [u32; 4]) -> f64 {
        let [a, b, c, d] = self.points(t);
        dihedral_score(a, b, c, d)
    }

    /// Live tets containing all of `vertices`, ascending (every star is: tets are added with
    /// growing numbers), so the shortest star of the vertices gives the same list.
    fn tets_with(&self, vertices: &[u32]) -> SmallVec<[u32; 8]> {
        let (first, then) = vertices
            .iter()
            .map(|&v| self.star(v))
            .min_by_key(|(first, then)| first.len() + then.len())
            .expect("a face or edge has vertices");
        first
            .iter()
            .chain(then)
            .copied()
            .filter(|&e| {
                self.alive[e as usize] && {
                    let t = self.mesh.elements[e as usize];
                    vertices.iter().all(|v| t.contains(v))
                }
            })
            .collect()
    }

    /// Region on the other side of face `f` from tet `own`, if any tet is there.
    fn region_across(&self, f: [u32; 3], own: &[u32]) -> Option<Region> {
        self.tets_with(&f)
            .into_iter()
            .find(|e| !own.contains(e))
            .map(|e| self.mesh.regions[e as usize])
    }

    fn remove(&mut self, e: u32) {
        self.alive[e as usize] = false;
    }

    fn add(&mut self, t: [u32; 4], region: Region) -> u32 {
        let e = self.mesh.elements.len() as u32;
        self.mesh.elements.push(t);
        self.mesh.regions.push(region);
        self.alive.push(true);
        for v in t {
            let slot = &mut self.added_at[v as usize];
            if *slot == u32::MAX {
                *slot = self.added.len() as u32;
                self.added.push(SmallVec::new());
            }
            self.added[*slot as usize].push(e);
        }
        e
    }

    /// The tets around `v`, ascending: those of the start, then those added.
    fn star(&self, v: u32) -> (&[u32], &[u32]) {
        let v = v as usize;
        let first = &self.items[self.offsets[v] as usize..self.offsets[v + 1] as usize];
        let then = match self.added_at[v] {
            u32::MAX => &[][..],
            slot => &self.added[slot as usize][..],
        };
        (first, then)
    }
}

/// `t` with vertex `from` replaced by `to` in the same slot: the new tet keeps the orientation
/// of `t` on the face they share, which is what a flip needs (both apexes on one side).
fn substitute(t: [u32; 4], from: u32, to: u32) -> [u32; 4] {
    t.map(|w| if w == from { to } else { w })
}

/// True when the tet, in this vertex order, has positive volume.
fn is_positive(mesh: &TetMesh, t: [u32; 4]) -> bool {
    let p = t.map(|v| mesh.vertices[v as usize]);
    orient3(p[0], p[1], p[2], p[3]) > 0.0
}

/// The faces of a tet, as vertex triples.
fn faces(t: [u32; 4]) -> [[u32; 3]; 4] {
    [
        [t[1], t[2], t[3]],
        [t[0], t[2], t[3]],
        [t[0], t[1], t[3]],
        [t[0], t[1], t[2]],
    ]
}

fn sorted3(mut f: [u32; 3]) -> [u32; 3] {
    f.sort_unstable();
    f
}

/// Checks a retagging of a cluster: faces between regions have their vertices on the surface,
/// and each edge of the cluster lies on zero or two such faces. `old` are the tets being
/// replaced (ignored when looking across outer faces), `new` the replacement with regions.
fn interface_ok(
    fm: &FlipMesh,
    old: &[u32],
    new: &[([u32; 4], Region)],
    on_surface: &OnSurface,
) -> bool {
    // Every face of the new tets: inner faces appear twice, outer faces once.
    let mut all: SmallVec<[([u32; 3], Region); 16]> = SmallVec::new();
    for &(t, r) in new {
        for f in faces(t) {
            all.push((sorted3(f), r));
        }
    }
    let mut interface: SmallVec<[[u32; 3]; 16]> = SmallVec::new();
    for (i, &(f, r)) in all.iter().enumerate() {
        let twin = all.iter().enumerate().find(|&(j, g)| j != i && g.0 == f);
        match twin {
            Some((j, &(_, s))) => {
                if j > i && s != r {
                    interface.push(f);
                }
            }
            None => {
                if fm.region_across(f, old).is_some_and(|s| s != r) {
                    interface.push(f);
                }
            }
        }
    }
    if interface.iter().flatten().any(|&v| !on_surface(v)) {
        return false;
    }
    // Manifold: every edge of the cluster's faces is on 0 or 2 interface faces, counting the
    // interface faces outside the cluster too.
    let mut edges: SmallVec<[[u32; 2]; 32]> = SmallVec::new();
    for &(f, _) in &all {
        for (a, b) in [(f[0], f[1]), (f[1], f[2]), (f[0], f[2])] {
            let e = [a.min(b), a.max(b)];
            if !edges.contains(&e) {
                edges.push(e);
            }
        }
    }
    let cluster_faces: SmallVec<[[u32; 3]; 16]> = all.iter().map(|x| x.0).collect();
    for e in edges {
        let inside = interface
            .iter()
            .filter(|f| f.contains(&e[0]) && f.contains(&e[1]))
            .count();
        // Interface faces around e outside the cluster.
        let mut outside = 0;
        let mut seen: SmallVec<[[u32; 3]; 16]> = SmallVec::new();
        for t in fm.tets_with(&e) {
            if old.contains(&t) {
                continue;
            }
            let tet = fm.mesh.elements[t as usize];
            let r = fm.mesh.regions[t as usize];
            for f in faces(tet) {
                let f = sorted3(f);
                if !(f.contains(&e[0]) && f.contains(&e[1]))
                    || cluster_faces.contains(&f)
                    || seen.contains(&f)
                {
                    continue;
                }
                seen.push(f);
                let own = [t];
                if fm.region_across(f, &own).is_some_and(|s| s != r) {
                    outside += 1;
                }
            }
        }
        // Faces seen from both of their tets outside the cluster were counted once (dedup).
        let total = inside + outside;
        if total != 0 && total != 2 {
            return false;
        }
    }
    true
}

/// Region assignments to try for a replacement of `count` tets, given the regions of the tets
/// it replaces: the single region when they agree; otherwise each region for all, then mixes.
fn region_options(old: &[Region], count: usize) -> SmallVec<[SmallVec<[Region; 10]>; 4]> {
    let first = old[0];
    let mut options = SmallVec::new();
    if old.iter().all(|&r| r == first) {
        options.push(SmallVec::from_elem(first, count));
        return options;
    }
    let majority = if old.iter().filter(|&&r| r == Region::Interior).count() * 2 >= old.len() {
        Region::Interior
    } else {
        Region::Exterior
    };
    let minority = if majority == Region::Interior {
        Region::Exterior
    } else {
        Region::Interior
    };
    options.push(SmallVec::from_elem(majority, count));
    options.push(SmallVec::from_elem(minority, count));
    if count == 2 {
        options.push(SmallVec::from_slice(&[majority, minority]));
        options.push(SmallVec::from_slice(&[minority, majority]));
    }
    options
}

/// True when no face of the new tets is already used by tets outside the cluster more than
/// the replacement allows: a face inside the new cluster (two new tets) must be new to the
/// mesh, a face on its outside may have one tet outside. Without this a flip can create a face
/// that already exists elsewhere (a non-convex ring), and three tets would share it.
fn conforming(fm: &FlipMesh, old: &[u32], new: &[[u32; 4]]) -> bool {
    let mut all: SmallVec<[[u32; 3]; 40]> = SmallVec::new();
    for &t in new {
        for f in faces(t) {
            all.push(sorted3(f));
        }
    }
    all.iter().all(|f| {
        let inside = all.iter().filter(|g| *g == f).count();
        let outside = fm
            .tets_with(f)
            .into_iter()
            .filter(|e| !old.contains(e))
            .count();
        inside + outside <= 2
    })
}

/// Checks replacing the tets `old` by `new` (ordered as the complex is oriented): all
/// positive, conforming, a better worst score, and a valid region assignment.
fn check_replace(
    fm: &FlipMesh,
    old: &[u32],
    new: &[[u32; 4]],
    on_surface: &OnSurface,
) -> Option<Proposal> {
    if !new.iter().all(|&t| is_positive(fm.mesh, t)) || !conforming(fm, old, new) {
        return None;
    }
    let oriented = new;
    let before = old
        .iter()
        .map(|&e| fm.score(fm.mesh.elements[e as usize]))
        .fold(f64::INFINITY, f64::min);
    let after = oriented
        .iter()
        .map(|&t| fm.score(t))
        .fold(f64::INFINITY, f64::min);
    if after <= before + 1e-9 {
        return None;
    }
    let old_regions: SmallVec<[Region; 8]> =
        old.iter().map(|&e| fm.mesh.regions[e as usize]).collect();
    for regions in region_options(&old_regions, oriented.len()) {
        let tagged: SmallVec<[([u32; 4], Region); 10]> = oriented
            .iter()
            .copied()
            .zip(regions.iter().copied())
            .collect();
        let same = old_regions.iter().all(|&r| r == old_regions[0]);
        if same || interface_ok(fm, old, &tagged, on_surface) {
            return Some(Proposal {
                old: SmallVec::from_slice(old),
                new: tagged,
            });
        }
    }
    None
}

/// Applies a proposal found on an earlier state if it still holds: its tets are all alive and
/// the checks pass on the current mesh. Returns true when applied.
///
/// `unchanged` says that no tet at any vertex of the proposal changed since the snapshot: every
/// check then still holds (they only look at tets through those vertices) and is skipped.
fn apply(fm: &mut FlipMesh, proposal: &Proposal, on_surface: &OnSurface, unchanged: bool) -> bool {
    if !proposal.old.iter().all(|&e| fm.alive[e as usize]) {
        return false;
    }
    let checked;
    let fresh = if unchanged {
        proposal
    } else {
        let new: SmallVec<[[u32; 4]; 10]> = proposal.new.iter().map(|x| x.0).collect();
        let Some(p) = check_replace(fm, &proposal.old, &new, on_surface) else {
            return false;
        };
        checked = p;
        &checked
    };
    for &e in &fresh.old {
        fm.remove(e);
    }
    for &(t, r) in &fresh.new {
        fm.add(t, r);
    }
    true
}

/// Largest ring an edge removal considers (a 7-ring has 42 triangulations).
const MAX_RING: usize = 7;

/// True when `seq` is an even permutation of `t` (both hold the same four vertices).
fn same_orientation(t: [u32; 4], seq: [u32; 4]) -> bool {
    let mut p = seq.map(|x| t.iter().position(|&y| y == x).unwrap());
    let mut swaps = 0;
    for i in 0..4 {
        while p[i] != i {
            let j = p[i];
            p.swap(i, j);
            swaps += 1;
        }
    }
    swaps % 2 == 0
}

/// Every triangulation of the convex polygon `0..n`, as index triples.
fn triangulations(n: usize) -> Vec<Vec<[usize; 3]>> {
    fn fan(lo: usize, hi: usize) -> Vec<Vec<[usize; 3]>> {
        if hi - lo < 2 {
            return vec![Vec::new()];
        }
        let mut all = Vec::new();
        for k in lo + 1..hi {
            for left in fan(lo, k) {
                for right in fan(k, hi) {
                    let mut t = left.clone();
                    t.extend_from_slice(&right);
                    t.push([lo, k, hi]);
                    all.push(t);
                }
            }
        }
        all
    }
    fan(0, n - 1)
}

/// Edge removal (a 3-2 flip for a ring of three, 4-4 for four, ...): replaces the n tets
/// around edge (u, v) by 2(n - 2) tets over the best triangulation of the ring of their
/// other vertices.
fn remove_edge(fm: &FlipMesh, u: u32, v: u32, on_surface: &OnSurface) -> Option<Proposal> {
    let around = fm.tets_with(&[u, v]);
    let n = around.len();
    if !(3..=MAX_RING).contains(&n) {
        return None;
    }
    // next[x] = y when (u, v, x, y) is oriented like the complex: the ring in cyclic order.
    let mut next: SmallVec<[(u32, u32); MAX_RING]> = SmallVec::new();
    for &e in &around {
        let t = fm.mesh.elements[e as usize];
        let mut others = t.into_iter().filter(|&w| w != u && w != v);
        let (x, y) = (others.next().unwrap(), others.next().unwrap());
        next.push(if same_orientation(t, [u, v, x, y]) {
            (x, y)
        } else {
            (y, x)
        });
    }
    let mut ring: SmallVec<[u32; MAX_RING]> = SmallVec::new();
    ring.push(next[0].0);
    while ring.len() < n {
        let last = *ring.last().unwrap();
        match next.iter().find(|&&(x, _)| x == last) {
            Some(&(_, y)) if !ring.contains(&y) => ring.push(y),
            _ => return None, // not a closed ring (the edge is on the root box)
        }
    }
    if next.iter().find(|&&(x, _)| x == ring[n - 1]).map(|p| p.1) != Some(ring[0]) {
        return None;
    }
    // Each ring triangle (i, j, k) gives the same two tets in every triangulation: score it
    // once (-inf when one of them is not positive).
    let mut memo = [f64::NAN; MAX_RING * MAX_RING * MAX_RING];
    let mut triangle_score = |i: usize, j: usize, k: usize| {
        let slot = &mut memo[(i * MAX_RING + j) * MAX_RING + k];
        if slot.is_nan() {
            let (a, b, c) = (ring[i], ring[j], ring[k]);
            let (up, down) = ([a, b, c, v], [b, a, c, u]);
            *slot = if is_positive(fm.mesh, up) && is_positive(fm.mesh, down) {
                fm.score(up).min(fm.score(down))
            } else {
                f64::NEG_INFINITY
            };
        }
        *slot
    };
    let before = around
        .iter()
        .map(|&e| fm.score(fm.mesh.elements[e as usize]))
        .fold(f64::INFINITY, f64::min);
    let mut best: Option<(f64, &[[usize; 3]])> = None;
    for triangles in &ring_triangulations()[n] {
        let worst = triangles
            .iter()
            .map(|&[i, j, k]| triangle_score(i, j, k))
            .fold(f64::INFINITY, f64::min);
        if worst > before + 1e-9 && best.is_none_or(|b| worst > b.0) {
            best = Some((worst, triangles));
        }
    }
    let mut tets: SmallVec<[[u32; 4]; 10]> = SmallVec::new();
    for &[i, j, k] in best?.1 {
        let (a, b, c) = (ring[i], ring[j], ring[k]);
        tets.push([a, b, c, v]);
        tets.push([b, a, c, u]);
    }
    check_replace(fm, &around, &tets, on_surface)
}

/// [`triangulations`] of every ring size up to [`MAX_RING`], computed once.
fn ring_triangulations() -> &'static [Vec<Vec<[usize; 3]>>] {
    static ALL: std::sync::OnceLock<Vec<Vec<Vec<[usize; 3]>>>> = std::sync::OnceLock::new();
    ALL.get_or_init(|| {
        (0..=MAX_RING)
            .map(|n| if n < 3 { Vec::new() } else { triangulations(n) })
            .collect()
    })
}

/// 2-3 flip across face `f` of tet `e`.
fn flip_23(fm: &FlipMesh, e: u32, f: [u32; 3], on_surface: &OnSurface) -> Option<Proposal> {
    let other = fm.tets_with(&f).into_iter().find(|&x| x != e)?;
    let apex = |t: [u32; 4]| t.into_iter().find(|w| !f.contains(w)).unwrap();
    let own = fm.mesh.elements[e as usize];
    let g = apex(fm.mesh.elements[other as usize]);
    // Each new tet is `own` with one vertex of the shared face swapped for the far apex g.
    let new = f.map(|x| substitute(own, x, g));
    check_replace(fm, &[e, other], &new, on_surface)
}

/// The first flip that improves bad tet `e`: an edge removal on one of its edges, else a 2-3
/// flip across one of its faces.
fn plan(fm: &FlipMesh, e: u32, on_surface: &OnSurface) -> Option<Proposal> {
    let t = fm.mesh.elements[e as usize];
    let edges = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)];
    edges
        .iter()
        .find_map(|&(i, j)| remove_edge(fm, t[i], t[j], on_surface))
        .or_else(|| {
            faces(t)
                .into_iter()
                .find_map(|f| flip_23(fm, e, f, on_surface))
        })
}

/// Runs flip sweeps over the tets whose [`dihedral_score`] is below `below` until none applies
/// (at most `sweeps` times). `on_surface(p)` tells whether a vertex at p lies on the input surface. Returns
/// the number of flips; dead tets are dropped from the mesh at the end.
pub fn flip_bad_tets(
    mesh: &mut TetMesh,
    on_surface: &(dyn Fn(DVec3) -> bool + Sync),
    below: f64,
    sweeps: usize,
) -> usize {
    let listed = crate::systems::quality::scored_below(mesh, &tet_score, below);
    flip_listed(mesh, on_surface, below, sweeps, &listed, below).0
}

/// [`dihedral_score`] of a tet given by its points.
pub fn tet_score([a, b, c, d]: [DVec3; 4]) -> f64 {
    dihedral_score(a, b, c, d)
}

/// [`flip_bad_tets`] given `listed`, ascending, holding every tet whose score is below `keep`
/// (at least `below`), so that no full scan is needed. Returns the number of flips and the
/// survivors of `listed` with the new tets below `keep`, renumbered as the dead tets are
/// dropped, ascending: flips move no vertex, so that again holds every tet below `keep`.
pub fn flip_listed(
    mesh: &mut TetMesh,
    on_surface: &(dyn Fn(DVec3) -> bool + Sync),
    below: f64,
    sweeps: usize,
    listed: &[u32],
    keep: f64,
) -> (usize, Vec<u32>) {
    use rayon::prelude::*;
    let original = mesh.elements.len() as u32;
    use std::sync::atomic::{AtomicU8, Ordering};
    let positions = mesh.vertices.clone();
    let cache: Vec<AtomicU8> = (0..positions.len()).map(|_| AtomicU8::new(0)).collect();
    let on_surface = |v: u32| {
        let slot = &cache[v as usize];
        let mut known = slot.load(Ordering::Relaxed);
        if known == 0 {
            known = 1 + u8::from(on_surface(positions[v as usize]));
            slot.store(known, Ordering::Relaxed);
        }
        known == 2
    };
    let on_surface: &OnSurface = &on_surface;
    let (offsets, items) = crate::systems::quality::stars(mesh);
    let alive = vec![true; mesh.elements.len()];
    let added_at = vec![u32::MAX; mesh.vertices.len()];
    let mut fm = FlipMesh {
        mesh,
        alive,
        offsets,
        items,
        added_at,
        added: Vec::new(),
    };
    let mut flips = 0;
    // Positions do not change here, so a tet's score never does: after the first scan only
    // the new bad tets and the old ones next to a change can need a flip.
    let mut bad: Vec<u32> = listed
        .par_iter()
        .copied()
        .filter(|&e| fm.score(fm.mesh.elements[e as usize]) < below)
        .collect();
    for _ in 0..sweeps {
        // Plan on a snapshot in parallel, then apply in order, each proposal checked again
        // against the mesh as the earlier ones left it: the result does not depend on threads.
        let view = &fm;
        let proposals: Vec<Proposal> = bad
            .par_iter()
            .filter_map(|&e| plan(view, e, on_surface))
            .collect();
        let first_new = fm.mesh.elements.len() as u32;
        let mut changed = 0;
        let mut touched = vec![false; fm.mesh.vertices.len()];
        for proposal in &proposals {
            let unchanged = proposal.old.iter().all(|&e| {
                fm.mesh.elements[e as usize]
                    .iter()
                    .all(|&v| !touched[v as usize])
            });
            if apply(&mut fm, proposal, on_surface, unchanged) {
                changed += 1;
                for &e in &proposal.old {
                    for v in fm.mesh.elements[e as usize] {
                        touched[v as usize] = true;
                    }
                }
            }
        }
        flips += changed;
        if changed == 0 {
            break;
        }
        let view = &fm;
        // A bad tet whose surroundings did not change would find no flip again.
        bad.retain(|&e| {
            view.alive[e as usize]
                && view.mesh.elements[e as usize]
                    .iter()
                    .any(|&v| touched[v as usize])
        });
        bad.extend((first_new..view.mesh.elements.len() as u32).filter(|&e| {
            view.alive[e as usize] && view.score(view.mesh.elements[e as usize]) < below
        }));
    }
    let total = fm.mesh.elements.len() as u32;
    let view = &fm;
    let added: Vec<u32> = (original..total)
        .into_par_iter()
        .filter(|&e| view.alive[e as usize] && view.score(view.mesh.elements[e as usize]) < keep)
        .collect();
    let FlipMesh { mesh, alive, .. } = fm;
    // Compacted number of each surviving tet.
    let mut renumber = Vec::with_capacity(alive.len());
    let mut next = 0u32;
    for &a in &alive {
        renumber.push(next);
        next += u32::from(a);
    }
    let still: Vec<u32> = listed
        .iter()
        .chain(&added)
        .filter(|&&e| alive[e as usize])
        .map(|&e| renumber[e as usize])
        .collect();
    let mut keep_element = alive.iter();
    let mut keep_region = alive.iter();
    mesh.elements.retain(|_| *keep_element.next().unwrap());
    mesh.regions.retain(|_| *keep_region.next().unwrap());
    (flips, still)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Three tets around an edge where one of them is flat: the 3-2 flip removes it.
    #[test]
    fn flat_tet_is_flipped_away() {
        // Edge (0,1) along x; ring 2, 3, 4 with 2, 3 coplanar with the edge.
        let vertices = vec![
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(0.5, -1.0, 0.0),
            DVec3::new(0.5, 1.0, 0.0),
            DVec3::new(0.5, 0.0, 1.0),
        ];
        let mut mesh = TetMesh {
            vertices,
            elements: vec![[0, 1, 2, 3], [0, 1, 3, 4], [0, 1, 4, 2]],
            regions: vec![Region::Interior; 3],
            ..Default::default()
        };
        let volume_before: f64 = volume(&mesh);
        let flips = flip_bad_tets(&mut mesh, &|_| true, 0.0, 4);
        assert_eq!(flips, 1);
        assert_eq!(mesh.elements.len(), 2);
        for t in &mesh.elements {
            let p = t.map(|v| mesh.vertices[v as usize]);
            assert!(orient3(p[0], p[1], p[2], p[3]) > 0.0);
        }
        assert!((volume(&mesh) - volume_before).abs() < 1e-12);
    }

    #[test]
    fn ring_triangulations_are_catalan_many() {
        let counts: Vec<usize> = (3..=7).map(|n| triangulations(n).len()).collect();
        assert_eq!(counts, [1, 2, 5, 14, 42]);
        assert!(triangulations(5).iter().all(|t| t.len() == 3));
    }

    #[test]
    fn orientation_parity() {
        assert!(same_orientation([1, 2, 3, 4], [2, 1, 4, 3]));
        assert!(!same_orientation([1, 2, 3, 4], [2, 1, 3, 4]));
        assert!(same_orientation([1, 2, 3, 4], [2, 3, 1, 4]));
    }

    fn volume(m: &TetMesh) -> f64 {
        m.elements
            .iter()
            .map(|t| {
                let p = t.map(|v| m.vertices[v as usize]);
                (p[1] - p[0]).cross(p[2] - p[0]).dot(p[3] - p[0]).abs() / 6.0
            })
            .sum()
    }
}
