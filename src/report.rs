//! The outcome of a meshing run and the JSON quality report built from it. Shared by both
//! dimensions: only the angle kind differs (corner angles in 2D, dihedral angles in 3D).

use std::sync::Arc;

use glam::DVec3;
use serde::Serialize;

use crate::check::{CheckOptions, MeshCheck, check};
use crate::geometry::Boundary;
use crate::mesh::Mesh;
use crate::pipeline::StageTiming;
use crate::regions::RegionSummary;
use crate::resources::QualityOutcome;
use crate::systems::quality::octree::Untangled;

/// A finished mesh with what it was built from and how long each stage took.
pub struct MeshResult<const N: usize> {
    /// The elements of the selected region(s).
    pub mesh: Mesh<N>,
    /// The input boundary the mesh conforms to.
    pub boundary: Arc<dyn Boundary>,
    /// Lower and upper corner of the root box (the exterior region reaches it).
    pub root_box: (DVec3, DVec3),
    /// Seconds per stage, summed over repair rounds, in stage order.
    pub stages: Vec<StageTiming>,
    /// Angle range before and after the quality stage, when it ran.
    pub quality: Option<QualityOutcome>,
    /// How many extra minimizers the extra-minimizer stage inserted.
    pub extra_minimizers: usize,
    /// 2D: how many shifted root boxes were meshed because the first mesh failed its check
    /// (the safety net of [`crate::tri::mesh_curve_unchecked`]); 0 when the first passed.
    pub box_retries: usize,
    /// 3D without the quality stage: what the local untangling of inverted construction tets
    /// changed (`None` when it did not run).
    pub construction_untangled: Option<Untangled>,
}

impl<const N: usize> MeshResult<N> {
    /// Checks docs/method.md §3 invariants 1-4: boundary vertices must lie within 1e-9 of the
    /// input's bounding-box diagonal.
    pub fn check(&self) -> MeshCheck {
        let (lo, hi) = self.boundary.bounds();
        // Polygons that touch at a point pinch the regions there.
        let options = CheckOptions::with_domain(self.root_box.0, self.root_box.1)
            .tolerance(1e-9 * (hi - lo).length())
            .pinches(self.boundary.touching().is_some());
        let boundary = self.boundary.clone();
        let distance = move |p: DVec3| boundary.distance(p);
        check(&self.mesh, &options, Some(&distance))
    }

    /// The mesh faces that approximate the input: the boundary facets not on the root box.
    pub fn interface_faces(&self) -> Vec<Vec<DVec3>> {
        let box_tag = self.mesh.boundary.box_tag();
        self.mesh
            .facets()
            .filter(|&(_, tag)| Some(tag) != box_tag)
            .map(|(f, _)| f.iter().map(|&v| self.mesh.vertices[v as usize]).collect())
            .collect()
    }

    /// Hausdorff distance between the mesh boundary and the input, relative to the input's
    /// bounding-box diagonal.
    pub fn hausdorff_rel(&self) -> f64 {
        let (lo, hi) = self.boundary.bounds();
        crate::geometry::hausdorff::to_boundary(self.boundary.as_ref(), &self.interface_faces())
            / (hi - lo).length()
    }

    /// The JSON report.
    pub fn report(&self) -> Report {
        self.report_with(&self.check())
    }

    /// [`MeshResult::report`] with `check`, which must be [`MeshResult::check`] of this mesh
    /// (made earlier, as [`crate::tri::mesh_curve_with_check`] does).
    pub fn report_with(&self, check: &MeshCheck) -> Report {
        Report {
            hausdorff_rel: self.hausdorff_rel(),
            quality_stage: self.quality,
            extra_minimizers: self.extra_minimizers,
            box_retries: self.box_retries,
            construction_untangled: self.construction_untangled,
            stages: self.stages.clone(),
            total_seconds: self.stages.iter().map(|s| s.seconds).sum(),
            ..Report::of_check(&self.mesh, check)
        }
    }
}

/// Elements or facets per group, as the report lists them.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct GroupCount {
    pub tag: u32,
    pub name: String,
    pub count: usize,
}

impl Report {
    /// What `dcmesh check` reports of a mesh that comes without its input or root box (the box
    /// faces are those on the bounding box of the region boundaries).
    pub fn of_mesh<const N: usize>(mesh: &Mesh<N>) -> Report {
        Report::of_check(mesh, &check(mesh, &CheckOptions::default(), None))
    }

    /// The measures of any mesh and its check: what `dcmesh check` reports. The parts that
    /// need the input or the pipeline are empty (`hausdorff_rel` is NaN, written as null).
    pub fn of_check<const N: usize>(mesh: &Mesh<N>, check: &MeshCheck) -> Report {
        let angles = &check.angles;
        let finite = |x: f64| if x.is_finite() { Some(x) } else { None };
        let (min, max) = (finite(angles.min_deg), finite(angles.max_deg));
        let three_d = N == 4;
        Report {
            dimension: N - 1,
            vertices: mesh.vertices.len(),
            elements: mesh.elements.len(),
            interior_elements: check.interior_elements,
            exterior_elements: check.exterior_elements,
            boundary_facets: mesh
                .boundary_groups()
                .into_iter()
                .map(|(tag, name)| GroupCount {
                    tag,
                    name,
                    count: mesh.facets_tagged(tag),
                })
                .collect(),
            angle_min_deg: min,
            angle_max_deg: max,
            histogram: angles.histogram.clone(),
            dihedral_min_deg: if three_d { min } else { None },
            dihedral_max_deg: if three_d { max } else { None },
            dihedral_histogram: three_d.then(|| angles.histogram.clone()),
            target_deg: angles.target_deg,
            outside_target: angles.below_target + angles.above_target,
            hausdorff_rel: f64::NAN,
            valid: check.is_valid(),
            problems: check.problems(),
            quality_stage: None,
            extra_minimizers: 0,
            box_retries: 0,
            construction_untangled: None,
            stages: Vec::new(),
            total_seconds: 0.0,
            regions: crate::regions::summary_of(mesh),
        }
    }
}

/// The quality report written by `--report`.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    /// 2 for triangle meshes, 3 for tetrahedral meshes.
    pub dimension: usize,
    pub vertices: usize,
    pub elements: usize,
    pub interior_elements: usize,
    pub exterior_elements: usize,
    /// Boundary facets per boundary group (`interface`…, `box`), as written to the files.
    pub boundary_facets: Vec<GroupCount>,
    /// Smallest and largest corner angle (2D) or dihedral angle (3D), in degrees.
    pub angle_min_deg: Option<f64>,
    pub angle_max_deg: Option<f64>,
    /// Counts of those angles in 1° bins: bin k holds [k, k+1).
    pub histogram: Vec<u64>,
    /// 3D only: the same as `angle_*` and `histogram`, under their own names.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dihedral_min_deg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dihedral_max_deg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dihedral_histogram: Option<Vec<u64>>,
    /// The guaranteed range the angles are held to.
    pub target_deg: (f64, f64),
    /// How many angles fall outside it.
    pub outside_target: u64,
    /// Hausdorff distance between mesh boundary and input over the input's bounding-box diagonal.
    pub hausdorff_rel: f64,
    /// True when invariants 1-4 hold; otherwise `problems` says what failed.
    pub valid: bool,
    pub problems: Vec<String>,
    /// Angle range before and after the quality stage.
    pub quality_stage: Option<QualityOutcome>,
    /// How many extra minimizers (paper §3.3, §4) the mesh has.
    pub extra_minimizers: usize,
    /// 2D: how many shifted root boxes the mesher tried after the first mesh failed its check.
    pub box_retries: usize,
    /// 3D with `--no-quality`: vertices moved and flips made to untangle the inverted tets
    /// the construction left after its repair rounds (0 and 0 when there were none).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub construction_untangled: Option<Untangled>,
    /// Wall time per stage.
    pub stages: Vec<StageTiming>,
    /// The stages' times summed (the command line adds `wall_seconds`, the whole run).
    pub total_seconds: f64,
    /// Every region of the mesh: tag, name, element count, area (2D) or volume (3D).
    pub regions: Vec<RegionSummary>,
}
