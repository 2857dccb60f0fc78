//! Face keys, orientations and the sorted-group scans behind conformity and boundary checks.

use std::ops::Range;
use std::sync::atomic::{AtomicU32, AtomicUsize, Ordering::Relaxed};

use rayon::prelude::*;

use crate::mesh::{Mesh, Region};

use super::*;

/// Parity of the permutation sorting `t` (true = odd). Equal tuples of the same vertex set have
/// the same orientation exactly when their parities agree.
#[inline]
pub(super) fn parity(t: &[u32]) -> bool {
    let mut odd = false;
    for i in 0..t.len() {
        for j in i + 1..t.len() {
            odd ^= t[i] > t[j];
        }
    }
    odd
}

#[inline]
pub(super) fn sort_small(t: &mut [u32]) {
    for i in 1..t.len() {
        let mut j = i;
        while j > 0 && t[j - 1] > t[j] {
            t.swap(j - 1, j);
            j -= 1;
        }
    }
}

#[inline]
pub(super) fn pack(t: &[u32]) -> u128 {
    t.iter().fold(0u128, |key, &v| (key << 32) | u128::from(v))
}

/// `t` without entry `skip`, in order, in the first `t.len() - 1` slots.
#[inline]
pub(super) fn without(t: &[u32], skip: usize) -> [u32; 3] {
    let mut out = [0u32; 3];
    let mut k = 0;
    for (j, &v) in t.iter().enumerate() {
        if j != skip {
            out[k] = v;
            k += 1;
        }
    }
    out
}

/// Face `i` of an element (the one opposite its vertex `i`), oriented outward for a positively
/// oriented element, in the first `N - 1` slots: the boundary of a simplex is the alternating
/// sum of its faces, so odd faces get their first two vertices swapped.
#[inline]
pub(super) fn oriented_face<const N: usize>(element: &[u32; N], i: usize) -> [u32; 3] {
    let mut face = without(element, i);
    if i % 2 == 1 {
        face.swap(0, 1);
    }
    face
}

/// Splits sorted `keys` into about `parts` ranges that do not cut a group of equal `key >> shift`.
pub(super) fn group_ranges(keys: &[u128], shift: u32, parts: usize) -> Vec<Range<usize>> {
    let n = keys.len();
    let mut cuts = vec![0];
    for p in 1..parts {
        let mut i = (n * p / parts).max(*cuts.last().unwrap());
        while i > 0 && i < n && keys[i] >> shift == keys[i - 1] >> shift {
            i += 1;
        }
        cuts.push(i);
    }
    cuts.push(n);
    cuts.dedup();
    cuts.windows(2).map(|w| w[0]..w[1]).collect()
}

/// Calls `visit` on every group of equal `key >> shift` of sorted `keys`, in parallel; one
/// accumulator per range, returned in key order (so results are deterministic).
pub(super) fn scan_groups<R: Send>(
    keys: &[u128],
    shift: u32,
    init: impl Fn() -> R + Sync,
    visit: impl Fn(&mut R, &[u128]) + Sync,
) -> Vec<R> {
    let parts = (keys.len() / 8192).clamp(1, rayon::current_num_threads() * 8);
    group_ranges(keys, shift, parts)
        .into_par_iter()
        .map(|range| {
            let mut acc = init();
            let keys = &keys[range];
            let mut i = 0;
            while i < keys.len() {
                let group = keys[i] >> shift;
                let mut j = i + 1;
                while j < keys.len() && keys[j] >> shift == group {
                    j += 1;
                }
                visit(&mut acc, &keys[i..j]);
                i = j;
            }
            acc
        })
        .collect()
}

#[inline]
pub(super) fn region_index(region: Region) -> usize {
    match region {
        Region::Interior => 0,
        Region::Exterior => 1,
    }
}

#[inline]
pub(super) fn region_of<const N: usize>(mesh: &Mesh<N>, e: usize) -> Region {
    mesh.regions.get(e).copied().unwrap_or(Region::Interior)
}

/// A face on the boundary of one region's sub-mesh.
#[derive(Clone, Copy)]
pub(super) struct BoundaryFace {
    /// `element << 2 | local face`.
    pub(super) payload: u32,
    /// The element on the other side is of the other region.
    pub(super) interface: bool,
}

impl BoundaryFace {
    pub(super) fn element(self) -> usize {
        (self.payload >> 2) as usize
    }
    pub(super) fn local(self) -> usize {
        (self.payload & 3) as usize
    }
}

#[derive(Default)]
pub(super) struct FaceScan {
    pub(super) overshared: usize,
    pub(super) conflicts: usize,
    pub(super) interface: usize,
    /// Boundary faces per region (interior, exterior), in key order.
    pub(super) boundary: [Vec<BoundaryFace>; 2],
}

/// Matches the faces of all elements whose vertex indices are in range: a counting sort of
/// the faces by their smallest vertex, then a sort of each (small) bucket by the others.
pub(super) fn scan_faces<const N: usize>(mesh: &Mesh<N>) -> FaceScan {
    supported!(N);
    let elements = &mesh.elements;
    assert!(
        elements.len() < MAX_ELEMENTS,
        "dcmesh::check: too many elements"
    );
    let nv = mesh.vertices.len();
    let valid = |element: &[u32; N]| element.iter().all(|&v| (v as usize) < nv);
    // The smallest vertex of a face is the element's smallest vertex `s0`, except for the face
    // opposite it, whose smallest vertex is the element's second smallest `s1`: two buckets per
    // element, N - 1 faces in the first. Returns s0, s1 and the local index of s0.
    let smallest_two = |element: &[u32; N]| {
        let mut i0 = 0;
        for i in 1..N {
            if element[i] < element[i0] {
                i0 = i;
            }
        }
        let s1 = (0..N)
            .filter(|&i| i != i0)
            .map(|i| element[i])
            .min()
            .unwrap();
        (element[i0] as usize, s1 as usize, i0)
    };
    // The vertices of face i other than its smallest, packed in ascending order.
    let others_of = |element: &[u32; N], i: usize| -> u64 {
        let mut face = without(element, i);
        sort_small(&mut face[..N - 1]);
        pack(&face[1..N - 1]) as u64
    };

    // Bucket sizes, then bucket starts; the scatter below advances each start to the bucket's
    // end.
    let mut ends: Vec<AtomicUsize> = (0..nv)
        .into_par_iter()
        .map(|_| AtomicUsize::new(0))
        .collect();
    elements
        .par_iter()
        .filter(|element| valid(element))
        .for_each(|element| {
            let (s0, s1, _) = smallest_two(element);
            ends[s0].fetch_add(N - 1, Relaxed);
            ends[s1].fetch_add(1, Relaxed);
        });
    let mut total = 0;
    for end in &mut ends {
        let size = *end.get_mut();
        *end.get_mut() = total;
        total += size;
    }
    // Only the face's element and local index are kept per face (4 bytes, not 12): its key is
    // recomputed bucket by bucket, since this table was the peak of a whole 3D run (the
    // repair's pinch test).
    let payloads: Vec<AtomicU32> = (0..total)
        .into_par_iter()
        .map(|_| AtomicU32::new(0))
        .collect();
    elements
        .par_iter()
        .enumerate()
        .filter(|(_, element)| valid(element))
        .for_each(|(e, element)| {
            let (s0, s1, i0) = smallest_two(element);
            let mut slot = ends[s0].fetch_add(N - 1, Relaxed);
            for i in 0..N {
                let slot = if i == i0 {
                    ends[s1].fetch_add(1, Relaxed)
                } else {
                    slot += 1;
                    slot - 1
                };
                payloads[slot].store(((e << 2) | i) as u32, Relaxed);
            }
        });

    let orientation = |payload: u32| {
        let e = (payload >> 2) as usize;
        let face = oriented_face(&elements[e], (payload & 3) as usize);
        parity(&face[..N - 1])
    };
    let visit = |acc: &mut FaceScan, group: &[(u64, u32)]| match group {
        [(_, payload)] => {
            let payload = *payload;
            let region = region_of(mesh, (payload >> 2) as usize);
            acc.boundary[region_index(region)].push(BoundaryFace {
                payload,
                interface: false,
            });
        }
        [(_, p), (_, q)] => {
            let (p, q) = (*p, *q);
            if orientation(p) == orientation(q) {
                acc.conflicts += 1;
            }
            let rp = region_of(mesh, (p >> 2) as usize);
            let rq = region_of(mesh, (q >> 2) as usize);
            if rp != rq {
                acc.interface += 1;
                acc.boundary[region_index(rp)].push(BoundaryFace {
                    payload: p,
                    interface: true,
                });
                acc.boundary[region_index(rq)].push(BoundaryFace {
                    payload: q,
                    interface: true,
                });
            }
        }
        _ => acc.overshared += 1,
    };
    const VERTICES_PER_TASK: usize = 4096;
    let parts: Vec<FaceScan> = (0..nv.div_ceil(VERTICES_PER_TASK))
        .into_par_iter()
        .map(|task| {
            let mut acc = FaceScan::default();
            let mut bucket: Vec<(u64, u32)> = Vec::new();
            let first = task * VERTICES_PER_TASK;
            let mut start = if first == 0 {
                0
            } else {
                ends[first - 1].load(Relaxed)
            };
            for end in &ends[first..(first + VERTICES_PER_TASK).min(nv)] {
                let end = end.load(Relaxed);
                bucket.clear();
                bucket.extend((start..end).map(|s| {
                    let payload = payloads[s].load(Relaxed);
                    let element = &elements[(payload >> 2) as usize];
                    (others_of(element, (payload & 3) as usize), payload)
                }));
                start = end;
                bucket.sort_unstable();
                let mut i = 0;
                while i < bucket.len() {
                    let mut j = i + 1;
                    while j < bucket.len() && bucket[j].0 == bucket[i].0 {
                        j += 1;
                    }
                    visit(&mut acc, &bucket[i..j]);
                    i = j;
                }
            }
            acc
        })
        .collect();

    let mut total = FaceScan::default();
    for (r, list) in total.boundary.iter_mut().enumerate() {
        list.reserve(parts.iter().map(|p| p.boundary[r].len()).sum());
    }
    for part in parts {
        total.overshared += part.overshared;
        total.conflicts += part.conflicts;
        total.interface += part.interface;
        for (list, more) in total.boundary.iter_mut().zip(part.boundary) {
            list.extend(more);
        }
    }
    total
}

/// Number of boundary faces (oriented tuples of `m` vertices) that have a sub-face not shared by
/// exactly two faces with opposite orientations (with `pinches`: by as many faces of one
/// orientation as of the other).
pub(super) fn count_open_faces(faces: &[[u32; 3]], m: usize, pinches: bool) -> usize {
    assert!(
        faces.len() < 1 << 31,
        "dcmesh::check: too many boundary faces"
    );
    let mut keys: Vec<u128> = faces
        .par_iter()
        .enumerate()
        .flat_map_iter(|(f, face)| {
            let face = &face[..m];
            (0..m).map(move |j| {
                let mut sub = without(face, j);
                let sub = &mut sub[..m - 1];
                let bit = parity(sub) ^ (j % 2 == 1);
                sort_small(sub);
                (pack(sub) << 32) | ((f as u128) << 1) | u128::from(bit)
            })
        })
        .collect();
    keys.par_sort_unstable();
    let bad = scan_groups(&keys, 32, Vec::new, |bad: &mut Vec<u32>, group| {
        let closed = if pinches {
            2 * group.iter().filter(|&&k| k & 1 == 1).count() == group.len()
        } else {
            group.len() == 2 && (group[0] ^ group[1]) & 1 == 1
        };
        if !closed {
            bad.extend(group.iter().map(|&k| (k as u32) >> 1));
        }
    });
    let mut bad = bad.concat();
    bad.par_sort_unstable();
    bad.dedup();
    bad.len()
}

/// 3D: boundary vertices whose triangles form a closed fan that does not use all of them
/// (two or more fans: the surface is pinched there). Broken fans are left to
/// [`count_open_faces`].
pub(super) fn count_pinched(triangles: &[[u32; 3]]) -> usize {
    pinched(triangles).len()
}

/// The vertices [`count_pinched`] counts.
pub(super) fn pinched(triangles: &[[u32; 3]]) -> Vec<u32> {
    let mut keys: Vec<u128> = triangles
        .par_iter()
        .flat_map_iter(|&[a, b, c]| {
            [(a, b, c), (b, c, a), (c, a, b)].map(|(v, next, prev)| {
                (u128::from(v) << 64) | (u128::from(next) << 32) | u128::from(prev)
            })
        })
        .collect();
    keys.par_sort_unstable();
    let next = |k: u128| (k >> 32) as u32;
    let prev = |k: u128| k as u32;
    let found = scan_groups(&keys, 64, Vec::new, |pinched: &mut Vec<u32>, fan| {
        let start = next(fan[0]);
        let mut current = prev(fan[0]);
        let mut steps = 1;
        while current != start && steps <= fan.len() {
            match fan.binary_search_by_key(&current, |&k| next(k)) {
                Ok(i) => current = prev(fan[i]),
                Err(_) => return,
            }
            steps += 1;
        }
        if current == start && steps < fan.len() {
            pinched.push((fan[0] >> 64) as u32);
        }
    });
    found.concat()
}

/// Vertices where a region's boundary surface is pinched (two or more closed fans of boundary
/// triangles meet there), over both regions: where the mesher refines to repair topology.
/// Empty for triangle meshes.
pub fn pinched_vertices<const N: usize>(mesh: &Mesh<N>) -> Vec<u32> {
    if N != 4 {
        return Vec::new();
    }
    let faces = scan_faces(mesh);
    let mut all: Vec<u32> = [Region::Interior, Region::Exterior]
        .iter()
        .flat_map(|&r| pinched(&scanned_boundary(mesh, &faces, r)))
        .collect();
    all.sort_unstable();
    all.dedup();
    all
}
