//! Mesh invariant checker and quality statistics.
//!
//! [`check`] verifies the invariants of `docs/method.md` §3 on a [`TriMesh`](crate::TriMesh) or a [`TetMesh`](crate::TetMesh) and
//! gathers the numbers the quality report prints. Every test and benchmark runs it on the meshes
//! it makes; [`MeshCheck::assert_valid`] turns any broken invariant into a panic that lists them.
//!
//! What is checked:
//!
//! 1. Orientation: every element has a positive signed area / volume, decided with the exact
//!    predicates of the `robust` crate (a zero-volume sliver is non-positive, NaN too).
//! 2. Conformity: a face (sub-simplex of `N - 1` vertices, matched by its sorted vertex indices)
//!    lies in at most two elements, and two elements sharing it induce opposite orientations on
//!    it (otherwise they lie on the same side of it and overlap).
//! 3. Per region, the boundary of the region's sub-mesh is closed and manifold: every
//!    `(N - 2)`-sub-face of a boundary face (a vertex of a boundary edge in 2D, an edge of a
//!    boundary triangle in 3D) lies in exactly two boundary faces, with opposite orientations;
//!    in 3D the boundary triangles around a vertex also form a single fan (no pinched vertex).
//! 4. Tiling: interior and exterior meet exactly (every region-boundary face is an interface face
//!    or lies on the root box) and their measures add up to the measure of the root box.
//! 5. Boundary vertices lie on the input, when a distance function is given.
//!
//! Angles (triangle corners in 2D, tetrahedron dihedrals in 3D) are gathered as statistics
//! ([`AngleStats`]) and never make a mesh invalid.
//!
//! The checker is an oracle independent of the mesher on purpose: it shares the element
//! measure and angle formulas ([`crate::geometry::angles`], exact predicates) but none of the
//! mesher's indexes or construction code, and needs none (faces are matched by sorting their
//! keys). How far a mesh is from its input is measured in [`crate::geometry::hausdorff`].

use glam::DVec3;
use rayon::prelude::*;
use serde::Serialize;

use crate::geometry::angles::{TET_MAX_DIHEDRAL, TET_MIN_DIHEDRAL, TRI_MAX_ANGLE, TRI_MIN_ANGLE};
pub use crate::geometry::angles::{dihedral_angles, signed_measure, triangle_angles};
use crate::mesh::Mesh;

/// Angle range the 2D method aims for (degrees, `docs/method.md` §3 item 5).
pub const TARGET_ANGLES_2D: (f64, f64) = (TRI_MIN_ANGLE, TRI_MAX_ANGLE);
/// Dihedral angle range the 3D method aims for (degrees, `docs/method.md` §3 item 5).
pub const TARGET_ANGLES_3D: (f64, f64) = (TET_MIN_DIHEDRAL, TET_MAX_DIHEDRAL);
/// Largest accepted [`MeshCheck::tiling_error`] (relative).
pub const TILING_TOLERANCE: f64 = 1e-9;
/// A vertex lies on a plane of the root box when it is this close to it, relative to the box
/// diagonal.
pub const BOX_TOLERANCE: f64 = 1e-9;

const ANGLE_BINS: usize = 180;
/// Elements per parallel work item of the element pass.
const CHUNK: usize = 1 << 13;
/// Face keys carry the element index in 30 bits.
const MAX_ELEMENTS: usize = 1 << 30;

/// Compile-time guard: the checker knows triangles and tetrahedra only.
macro_rules! supported {
    ($n:ident) => {
        const {
            assert!(
                $n == 3 || $n == 4,
                "dcmesh::check supports triangles (N = 3) and tetrahedra (N = 4) only"
            )
        }
    };
}

// The pieces come after the macro, which they use.
mod angles;
mod boundary;
mod faces;
#[cfg(test)]
mod tests;

pub use angles::*;
pub use boundary::*;
pub use faces::pinched_vertices;
use faces::*;

// ---------------------------------------------------------------------------------------------
// Options and results
// ---------------------------------------------------------------------------------------------

/// What [`check`] needs to know beyond the mesh.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CheckOptions {
    /// The root box (min, max). In 2D only x and y are used. Without it, the tiling is not
    /// measured and faces on the bounding box of the region boundaries count as box faces.
    pub domain: Option<(DVec3, DVec3)>,
    /// Absolute distance from the input beyond which a boundary vertex is "far".
    pub boundary_tolerance: f64,
    /// 2D: a region's boundary may touch itself at a vertex (as many boundary edges leave it
    /// as arrive), as where input polygons touch at a point. Off by default: elsewhere such a
    /// pinch is a topology error.
    pub pinches: bool,
}

impl Default for CheckOptions {
    fn default() -> Self {
        CheckOptions {
            domain: None,
            boundary_tolerance: 1e-9,
            pinches: false,
        }
    }
}

impl CheckOptions {
    /// Options for a mesh of the root box `[min, max]`, with a boundary tolerance of 1e-9 times
    /// the box diagonal (only x and y count for 2D meshes, whose z extent is 0).
    pub fn with_domain(min: DVec3, max: DVec3) -> Self {
        CheckOptions {
            domain: Some((min, max)),
            boundary_tolerance: 1e-9 * (max - min).length(),
            pinches: false,
        }
    }

    /// The same options, allowing pinched 2D region boundaries or not.
    pub fn pinches(self, pinches: bool) -> Self {
        CheckOptions { pinches, ..self }
    }

    /// The same options with another absolute boundary tolerance.
    pub fn tolerance(self, boundary_tolerance: f64) -> Self {
        CheckOptions {
            boundary_tolerance,
            ..self
        }
    }
}

/// Everything [`check`] found. Counts of zero (and `None` for what was not measured) mean the
/// invariant holds; [`MeshCheck::problems`] lists what does not.
#[derive(Debug, Clone, Serialize)]
pub struct MeshCheck {
    /// Number of vertices (used or not).
    pub vertices: usize,
    /// Number of elements.
    pub elements: usize,
    /// Elements in the interior region.
    pub interior_elements: usize,
    /// Elements in the exterior region.
    pub exterior_elements: usize,
    /// Elements referring to a vertex index that does not exist; they are left out of every
    /// other count.
    pub invalid_elements: usize,
    /// `regions.len() != elements.len()` (missing tags are read as interior).
    pub regions_mismatch: bool,
    /// Elements with signed measure <= 0 or NaN (exact predicate), invariant 1.
    pub non_positive: usize,
    /// Index of the first of them.
    pub first_non_positive: Option<usize>,
    /// Faces shared by more than two elements, invariant 2.
    pub overshared_faces: usize,
    /// Faces shared by two elements that induce the same orientation on it (they overlap).
    pub orientation_conflicts: usize,
    /// Region-boundary faces with a sub-face not shared by exactly two boundary faces of
    /// opposite orientation (summed over both regions): the boundary is not closed or not
    /// manifold.
    pub open_boundary: usize,
    /// 3D: boundary vertices whose boundary triangles form more than one fan (summed over both
    /// regions). Always 0 in 2D, where `open_boundary` already covers it.
    pub pinched_vertices: usize,
    /// Faces with an interior element on one side and an exterior one on the other.
    pub interface_faces: usize,
    /// Boundary faces of the interior sub-mesh (interface faces included).
    pub interior_boundary_faces: usize,
    /// Boundary faces of the exterior sub-mesh (interface and box faces included).
    pub exterior_boundary_faces: usize,
    /// With both regions present: region-boundary faces that are neither interface faces nor on
    /// the root box (the regions do not meet exactly, or there is a hole). 0 with one region.
    pub unmatched_boundary: usize,
    /// Total signed measure (area in 2D, volume in 3D) of the interior elements.
    pub measure_interior: f64,
    /// Total signed measure of the exterior elements.
    pub measure_exterior: f64,
    /// Measure of the root box, when given.
    pub box_measure: Option<f64>,
    /// `|interior + exterior - box| / box`, when the box is given and both regions are present.
    pub tiling_error: Option<f64>,
    /// Largest `distance_to_input` over the interface vertices (with both regions present) or
    /// over the boundary vertices not on the root box (with one region).
    pub max_boundary_distance: Option<f64>,
    /// Those of the vertices above farther than `boundary_tolerance` (or at a NaN distance).
    pub far_boundary_vertices: usize,
    /// Corner angles (2D) or dihedral angles (3D) of all elements.
    pub angles: AngleStats,
    /// The same for the interior elements.
    pub angles_interior: AngleStats,
    /// The same for the exterior elements.
    pub angles_exterior: AngleStats,
}

impl MeshCheck {
    /// One line per broken invariant; empty when the mesh is valid.
    pub fn problems(&self) -> Vec<String> {
        let mut out = Vec::new();
        if self.invalid_elements > 0 {
            out.push(format!(
                "{} elements refer to vertices that do not exist (there are {})",
                self.invalid_elements, self.vertices
            ));
        }
        if self.regions_mismatch {
            out.push(format!(
                "region tags do not match the {} elements",
                self.elements
            ));
        }
        if self.non_positive > 0 {
            out.push(format!(
                "{} elements with non-positive (or NaN) signed measure, first is element {}",
                self.non_positive,
                self.first_non_positive
                    .map_or("?".to_string(), |e| e.to_string())
            ));
        }
        if self.overshared_faces > 0 {
            out.push(format!(
                "{} faces shared by more than two elements",
                self.overshared_faces
            ));
        }
        if self.orientation_conflicts > 0 {
            out.push(format!(
                "{} faces shared by two elements with the same orientation (overlap)",
                self.orientation_conflicts
            ));
        }
        if self.open_boundary > 0 {
            out.push(format!(
                "{} region-boundary faces on an open or non-manifold boundary",
                self.open_boundary
            ));
        }
        if self.pinched_vertices > 0 {
            out.push(format!(
                "{} pinched (non-manifold) region-boundary vertices",
                self.pinched_vertices
            ));
        }
        if self.unmatched_boundary > 0 {
            out.push(format!(
                "{} region-boundary faces are neither interface faces nor on the root box",
                self.unmatched_boundary
            ));
        }
        if let Some(error) = self.tiling_error
            && (error.is_nan() || error > TILING_TOLERANCE)
        {
            out.push(format!(
                "interior {} + exterior {} does not tile the box {} (relative error {error:e})",
                self.measure_interior,
                self.measure_exterior,
                self.box_measure.unwrap_or(f64::NAN)
            ));
        }
        if self.far_boundary_vertices > 0 {
            out.push(format!(
                "{} boundary vertices off the input (max distance {:e})",
                self.far_boundary_vertices,
                self.max_boundary_distance.unwrap_or(f64::NAN)
            ));
        }
        out
    }

    /// True when no invariant is broken.
    pub fn is_valid(&self) -> bool {
        self.problems().is_empty()
    }

    /// Panics with the list of problems when an invariant is broken.
    #[track_caller]
    pub fn assert_valid(&self) {
        let problems = self.problems();
        if !problems.is_empty() {
            panic!(
                "invalid mesh ({} vertices, {} elements):\n  - {}",
                self.vertices,
                self.elements,
                problems.join("\n  - ")
            );
        }
    }
}

/// Which planes of the root box a point lies on.
struct BoxPlanes {
    min: DVec3,
    max: DVec3,
    tolerance: f64,
    axes: usize,
}

impl BoxPlanes {
    fn new(min: DVec3, max: DVec3, axes: usize) -> Self {
        let diagonal = (max - min)
            .truncate()
            .extend(if axes == 3 { max.z - min.z } else { 0.0 });
        BoxPlanes {
            min,
            max,
            tolerance: BOX_TOLERANCE * diagonal.length(),
            axes,
        }
    }

    /// Bit `2 * axis + side` set for every box plane `p` lies on.
    #[inline]
    fn planes(&self, p: DVec3) -> u8 {
        let mut mask = 0;
        for axis in 0..self.axes {
            if (p[axis] - self.min[axis]).abs() <= self.tolerance {
                mask |= 1 << (2 * axis);
            }
            if (p[axis] - self.max[axis]).abs() <= self.tolerance {
                mask |= 1 << (2 * axis + 1);
            }
        }
        mask
    }

    /// True when all the points lie on one common box plane.
    fn on_one_plane(&self, points: impl Iterator<Item = DVec3>) -> bool {
        points.fold(u8::MAX, |mask, p| mask & self.planes(p)) != 0
    }
}

// ---------------------------------------------------------------------------------------------
// The checker
// ---------------------------------------------------------------------------------------------

struct ElementPass {
    non_positive: usize,
    first_non_positive: Option<usize>,
    invalid: usize,
    count: [usize; 2],
    measure: [f64; 2],
    angles: [AngleAcc; 2],
}

/// Checks the invariants of `mesh` (see the module documentation) and gathers its statistics.
///
/// `distance_to_input`, when given, is evaluated on the interface vertices (both regions
/// present) or on the boundary vertices off the root box (one region present).
pub fn check<const N: usize>(
    mesh: &Mesh<N>,
    options: &CheckOptions,
    distance_to_input: Option<&(dyn Fn(DVec3) -> f64 + Sync)>,
) -> MeshCheck {
    supported!(N);
    let target = target_for::<N>();
    let vertices = &mesh.vertices;

    // Pass 1: orientation, measures and angles, per element.
    let parts: Vec<ElementPass> = mesh
        .elements
        .par_chunks(CHUNK)
        .enumerate()
        .map(|(c, chunk)| {
            let mut acc = ElementPass {
                non_positive: 0,
                first_non_positive: None,
                invalid: 0,
                count: [0; 2],
                measure: [0.0; 2],
                angles: [AngleAcc::new(target), AngleAcc::new(target)],
            };
            for (k, element) in chunk.iter().enumerate() {
                let e = c * CHUNK + k;
                let Some(points) = element_points(vertices, element) else {
                    acc.invalid += 1;
                    continue;
                };
                let r = region_index(region_of(mesh, e));
                acc.count[r] += 1;
                let measure = signed_measure(points);
                if measure.is_nan() || measure <= 0.0 {
                    acc.non_positive += 1;
                    acc.first_non_positive.get_or_insert(e);
                }
                if measure.is_finite() {
                    acc.measure[r] += measure;
                }
                add_element_angles(&points, &mut acc.angles[r]);
            }
            acc
        })
        .collect();
    let mut non_positive = 0;
    let mut first_non_positive = None;
    let mut invalid_elements = 0;
    let mut count = [0; 2];
    let mut measure = [0.0; 2];
    let mut angles = [AngleAcc::new(target), AngleAcc::new(target)];
    for part in &parts {
        non_positive += part.non_positive;
        first_non_positive = first_non_positive.or(part.first_non_positive);
        invalid_elements += part.invalid;
        for r in 0..2 {
            count[r] += part.count[r];
            measure[r] += part.measure[r];
            angles[r].merge(&part.angles[r]);
        }
    }
    let mut all_angles = angles[0].clone();
    all_angles.merge(&angles[1]);
    let both_regions = count[0] > 0 && count[1] > 0;

    // Pass 2: face matching.
    let faces = scan_faces(mesh);
    let tuples: [Vec<[u32; 3]>; 2] = faces.boundary.each_ref().map(|list| {
        list.par_iter()
            .map(|f| oriented_face(&mesh.elements[f.element()], f.local()))
            .collect()
    });

    // Pass 3: closure of each region's boundary.
    let mut open_boundary = 0;
    let mut pinched_vertices = 0;
    for list in &tuples {
        open_boundary += count_open_faces(list, N - 1, options.pinches && N == 3);
        if N == 4 {
            pinched_vertices += count_pinched(list);
        }
    }

    // Pass 4: the two regions meet exactly, or on the root box.
    let axes = N - 1;
    let box_planes = match options.domain {
        Some((min, max)) => Some(BoxPlanes::new(min, max, axes)),
        None if both_regions => {
            let (min, max) = (0..2)
                .into_par_iter()
                .flat_map_iter(|r| {
                    let tuples = &tuples[r];
                    faces.boundary[r]
                        .iter()
                        .zip(tuples)
                        .filter(|(f, _)| !f.interface)
                        .flat_map(|(_, t)| t[..N - 1].iter().map(|&v| vertices[v as usize]))
                })
                .fold(
                    || (DVec3::INFINITY, DVec3::NEG_INFINITY),
                    |(lo, hi), p| (lo.min(p), hi.max(p)),
                )
                .reduce(
                    || (DVec3::INFINITY, DVec3::NEG_INFINITY),
                    |(a, b), (c, d)| (a.min(c), b.max(d)),
                );
            (min.cmple(max).all()).then(|| BoxPlanes::new(min, max, axes))
        }
        None => None,
    };
    let unmatched_boundary = if both_regions {
        (0..2)
            .map(|r| {
                faces.boundary[r]
                    .par_iter()
                    .zip(&tuples[r])
                    .filter(|(f, t)| {
                        !f.interface
                            && !box_planes.as_ref().is_some_and(|planes| {
                                planes
                                    .on_one_plane(t[..N - 1].iter().map(|&v| vertices[v as usize]))
                            })
                    })
                    .count()
            })
            .sum()
    } else {
        0
    };

    // Pass 5: tiling.
    let box_measure: Option<f64> = options
        .domain
        .map(|(min, max)| (max - min).to_array()[..axes].iter().product());
    let tiling_error = match box_measure {
        Some(b) if both_regions => Some((measure[0] + measure[1] - b).abs() / b),
        _ => None,
    };

    // Pass 6: boundary vertices against the input.
    let (max_boundary_distance, far_boundary_vertices) = match distance_to_input {
        Some(distance) if count[0] + count[1] > 0 => {
            let mut measured: Vec<u32> = if both_regions {
                faces.boundary[0]
                    .iter()
                    .zip(&tuples[0])
                    .filter(|(f, _)| f.interface)
                    .flat_map(|(_, t)| t[..N - 1].iter().copied())
                    .collect()
            } else {
                let r = if count[0] > 0 { 0 } else { 1 };
                // With one region, `box_planes` is the domain's (if any).
                let on_box = |v: u32| {
                    box_planes
                        .as_ref()
                        .is_some_and(|b| b.planes(vertices[v as usize]) != 0)
                };
                tuples[r]
                    .iter()
                    .flat_map(|t| t[..N - 1].iter().copied())
                    .filter(|&v| !on_box(v))
                    .collect()
            };
            measured.par_sort_unstable();
            measured.dedup();
            if measured.is_empty() {
                (None, 0)
            } else {
                let tolerance = options.boundary_tolerance;
                let (max, far) = measured
                    .par_iter()
                    .map(|&v| {
                        let d = distance(vertices[v as usize]);
                        if d.is_nan() { f64::INFINITY } else { d }
                    })
                    .fold(
                        || (0.0f64, 0usize),
                        |(max, far), d| (max.max(d), far + usize::from(d > tolerance)),
                    )
                    .reduce(|| (0.0, 0), |(a, b), (c, d)| (a.max(c), b + d));
                (Some(max), far)
            }
        }
        _ => (None, 0),
    };

    MeshCheck {
        vertices: vertices.len(),
        elements: mesh.elements.len(),
        interior_elements: count[0],
        exterior_elements: count[1],
        invalid_elements,
        regions_mismatch: mesh.regions.len() != mesh.elements.len(),
        non_positive,
        first_non_positive,
        overshared_faces: faces.overshared,
        orientation_conflicts: faces.conflicts,
        open_boundary,
        pinched_vertices,
        interface_faces: faces.interface,
        interior_boundary_faces: faces.boundary[0].len(),
        exterior_boundary_faces: faces.boundary[1].len(),
        unmatched_boundary,
        measure_interior: measure[0],
        measure_exterior: measure[1],
        box_measure,
        tiling_error,
        max_boundary_distance,
        far_boundary_vertices,
        angles: all_angles.finish(),
        angles_interior: angles[0].finish(),
        angles_exterior: angles[1].finish(),
    }
}
