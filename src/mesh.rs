//! Output meshes: vertices, elements, a region tag per element, and the tagged boundary facets.
//!
//! 2D and 3D share one type: vertices are always 3D points (z = 0 in 2D) so that every
//! writer and the report serve both dimensions. Writers take tags and group names only from
//! [`Mesh::cell_groups`], [`Mesh::cell_tags`], [`Mesh::boundary_groups`] and
//! [`Mesh::facets`], so that new kinds of regions need no change in the writers.

use glam::DVec3;
use rustc_hash::FxHashSet;

use crate::geometry::Boundary;

/// Which side of the input boundary an element lies on.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
#[repr(u8)]
pub enum Region {
    /// Enclosed by the input curve or surface. Tag 1 in output files.
    Interior = 1,
    /// Between the input and the root box. Tag 2 in output files.
    Exterior = 2,
}

impl Region {
    /// The integer tag written to files (1 inside, 2 outside).
    pub fn tag(self) -> u32 {
        self as u32
    }

    /// The group name written to files.
    pub fn name(self) -> &'static str {
        match self {
            Region::Interior => "interior",
            Region::Exterior => "exterior",
        }
    }
}

/// Facets (edges in 2D, triangles in 3D) where two regions meet or where the mesh meets the
/// root box, each with a boundary tag. Tags `1..=K` are the interfaces on the K closed
/// components of the input, in input order; tag `K + 1` is the root box.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BoundaryFacets {
    /// `N - 1` vertex indices per facet, flat; oriented outward from the region of lowest tag
    /// present beside it (the interior, when it is meshed), and outward from the mesh on the
    /// box.
    pub indices: Vec<u32>,
    /// One tag per facet.
    pub tags: Vec<u32>,
    /// `(tag, name)` of every boundary tag that may occur, in tag order.
    pub names: Vec<(u32, String)>,
}

impl BoundaryFacets {
    /// The tag of the root-box facets (the last name), if names are set.
    pub fn box_tag(&self) -> Option<u32> {
        self.names
            .last()
            .filter(|(_, name)| name == "box")
            .map(|(tag, _)| *tag)
    }

    /// Names for `components` interfaces and the box: `interface` alone for one component,
    /// else `interface_1`, `interface_2`, …, then `box`.
    pub fn names_for(components: usize) -> Vec<(u32, String)> {
        Self::with_box(Self::interface_names(components))
    }

    /// `interface` alone for one component (or none), else `interface_1`, `interface_2`, ….
    pub fn interface_names(components: usize) -> Vec<String> {
        if components <= 1 {
            return vec!["interface".to_owned()];
        }
        (1..=components).map(|k| format!("interface_{k}")).collect()
    }

    /// Tags 1, 2, … for `interfaces`, then `box`.
    pub fn with_box(interfaces: Vec<String>) -> Vec<(u32, String)> {
        let mut names: Vec<(u32, String)> = interfaces
            .into_iter()
            .enumerate()
            .map(|(k, name)| (k as u32 + 1, name))
            .collect();
        names.push((names.len() as u32 + 1, "box".to_owned()));
        names
    }
}

/// A simplicial mesh with `N` vertices per element: [`TriMesh`] (N = 3) or [`TetMesh`] (N = 4).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh<const N: usize> {
    /// Vertex positions; z = 0 for triangle meshes.
    pub vertices: Vec<DVec3>,
    /// Elements as vertex indices, positively oriented (counter-clockwise triangles,
    /// tetrahedra with positive signed volume).
    pub elements: Vec<[u32; N]>,
    /// One region per element.
    pub regions: Vec<Region>,
    /// Interface and box facets with their tags; empty until the mesher (or a reader) fills it.
    pub boundary: BoundaryFacets,
    /// Material tags and names when they are not the two sides (`--regions nested`).
    pub materials: Option<crate::regions::Materials>,
}

const _: () =
    assert!(size_of::<DVec3>() == 3 * size_of::<f64>() && align_of::<DVec3>() == align_of::<f64>());
const _: () = assert!(size_of::<Region>() == 1);

/// A planar triangle mesh.
pub type TriMesh = Mesh<3>;
/// A tetrahedral mesh.
pub type TetMesh = Mesh<4>;

impl<const N: usize> Mesh<N> {
    /// Spatial dimension of the elements: 2 for triangles, 3 for tetrahedra.
    pub const DIM: usize = N - 1;

    /// Number of elements.
    pub fn len(&self) -> usize {
        self.elements.len()
    }

    /// True when the mesh has no element.
    pub fn is_empty(&self) -> bool {
        self.elements.is_empty()
    }

    /// Vertex coordinates as one flat slice, `x, y, z` per vertex, borrowed without a copy:
    /// what numpy or a GPU buffer takes.
    pub fn coords(&self) -> &[f64] {
        // SAFETY: `DVec3` is `#[repr(C)]` with three `f64` fields and no padding (asserted
        // below), so `n` vertices are `3n` initialized `f64`s.
        unsafe {
            std::slice::from_raw_parts(self.vertices.as_ptr().cast(), 3 * self.vertices.len())
        }
    }

    /// Element vertex indices as one flat slice, `N` per element, borrowed without a copy.
    pub fn indices(&self) -> &[u32] {
        self.elements.as_flattened()
    }

    /// The side of every element as its [`Region::tag`] byte, borrowed without a copy (the
    /// tags written to files are [`Mesh::cell_tags`]).
    pub fn region_tags(&self) -> &[u8] {
        // SAFETY: `Region` is a fieldless `#[repr(u8)]` enum: every value is one initialized
        // byte holding its tag.
        unsafe { std::slice::from_raw_parts(self.regions.as_ptr().cast(), self.regions.len()) }
    }

    /// The tag of every element, in element order.
    /// The materials' tags when set, else the side's.
    pub fn cell_tags(&self) -> Box<dyn ExactSizeIterator<Item = u32> + '_> {
        match &self.materials {
            Some(m) => Box::new(m.tags.iter().copied()),
            None => Box::new(self.regions.iter().map(|r| r.tag())),
        }
    }

    /// `(tag, name)` of the cell groups present, in tag order (`1 interior`, `2 exterior`, or
    /// the materials' under `--regions nested`).
    pub fn cell_groups(&self) -> Vec<(u32, String)> {
        if let Some(materials) = &self.materials {
            return materials.names.clone();
        }
        let mut present: Vec<Region> = self.regions.clone();
        present.sort_unstable();
        present.dedup();
        present
            .into_iter()
            .map(|r| (r.tag(), r.name().to_owned()))
            .collect()
    }

    /// The material of element `e` while meshing: its label in the materials when set
    /// (touching polygons), else its side's tag. Flips and region changes keep it.
    #[inline]
    pub fn material_of(&self, e: usize) -> u32 {
        match &self.materials {
            Some(m) => m.tags[e],
            None => self.regions[e].tag(),
        }
    }

    /// Gives element `t` the region and material of element `u`.
    pub fn copy_material(&mut self, t: usize, u: usize) {
        self.regions[t] = self.regions[u];
        if let Some(m) = &mut self.materials {
            m.tags[t] = m.tags[u];
        }
    }

    /// Number of boundary facets.
    pub fn facet_count(&self) -> usize {
        self.boundary.tags.len()
    }

    /// The boundary facets as `N - 1` vertex indices with their tag.
    pub fn facets(&self) -> impl ExactSizeIterator<Item = (&[u32], u32)> + '_ {
        self.boundary
            .indices
            .chunks_exact(N - 1)
            .zip(self.boundary.tags.iter().copied())
    }

    /// `(tag, name)` of the boundary groups that have facets, in tag order.
    pub fn boundary_groups(&self) -> Vec<(u32, String)> {
        let present: FxHashSet<u32> = self.boundary.tags.iter().copied().collect();
        self.boundary
            .names
            .iter()
            .filter(|(tag, _)| present.contains(tag))
            .cloned()
            .collect()
    }

    /// Number of facets with boundary tag `tag`.
    pub fn facets_tagged(&self, tag: u32) -> usize {
        self.boundary.tags.iter().filter(|&&t| t == tag).count()
    }

    /// The sub-mesh of the elements in `region`, with unused vertices dropped.
    pub fn region(&self, region: Region) -> Mesh<N> {
        self.filter(|r| r == region)
    }

    /// The sub-mesh of the elements whose region passes `keep`, with unused vertices dropped.
    /// Boundary facets stay when all their vertices do.
    pub fn filter(&self, keep: impl Fn(Region) -> bool) -> Mesh<N> {
        self.filter_elements(|e| keep(self.regions[e]))
    }

    /// The sub-mesh of the elements whose index passes `keep`, with unused vertices dropped.
    pub fn filter_elements(&self, keep: impl Fn(usize) -> bool) -> Mesh<N> {
        let mut remap = vec![u32::MAX; self.vertices.len()];
        let mut out = Mesh::default();
        // Sized up front: this copy is made while the unfiltered mesh is alive, near the
        // peak memory of a run, where doubling vectors would add up to as much again.
        let count = (0..self.elements.len()).filter(|&i| keep(i)).count();
        out.elements.reserve_exact(count);
        out.regions.reserve_exact(count);
        let mut kept = Vec::new();
        if self.materials.is_some() {
            kept.reserve_exact(count);
        }
        for (i, (element, &region)) in self.elements.iter().zip(&self.regions).enumerate() {
            if !keep(i) {
                continue;
            }
            let mut new_element = [0u32; N];
            for (slot, &v) in new_element.iter_mut().zip(element) {
                if remap[v as usize] == u32::MAX {
                    remap[v as usize] = out.vertices.len() as u32;
                    out.vertices.push(self.vertices[v as usize]);
                }
                *slot = remap[v as usize];
            }
            out.elements.push(new_element);
            out.regions.push(region);
            if self.materials.is_some() {
                kept.push(i);
            }
        }
        out.materials = self.materials.as_ref().map(|m| m.select(&kept));
        out.boundary.names = self.boundary.names.clone();
        for (facet, tag) in self.facets() {
            if facet.iter().all(|&v| remap[v as usize] != u32::MAX) {
                out.boundary
                    .indices
                    .extend(facet.iter().map(|&v| remap[v as usize]));
                out.boundary.tags.push(tag);
            }
        }
        out
    }

    /// Finds the boundary facets: faces where two regions meet (tagged by the closed input
    /// component nearest to their centre) and faces of the mesh on a side of the root box
    /// `[lo, hi]`. `eps` is the distance within which a vertex counts as on the box.
    pub fn find_boundary(&mut self, root_box: (DVec3, DVec3), eps: f64, input: &dyn Boundary) {
        let (component_of, interfaces) = input.interface_groups();
        let components = interfaces.len();
        let names = BoundaryFacets::with_box(interfaces);
        let box_tag = components as u32 + 1;
        let (lo, hi) = root_box;
        let on_box = |facet: &[u32]| {
            let points: Vec<DVec3> = facet.iter().map(|&v| self.vertices[v as usize]).collect();
            (0..Self::DIM).any(|a| {
                points.iter().all(|p| (p[a] - lo[a]).abs() <= eps)
                    || points.iter().all(|p| (p[a] - hi[a]).abs() <= eps)
            })
        };
        // The boundary of each cell group, lowest tag first: interfaces between two groups
        // come out once, oriented outward from the lower tag.
        let sides: Vec<Vec<Vec<u32>>> = match &self.materials {
            None => {
                let mut regions = self.regions.clone();
                regions.sort_unstable();
                regions.dedup();
                regions
                    .into_iter()
                    .map(|r| crate::check::region_boundary(self, r))
                    .collect()
            }
            Some(materials) => materials
                .names
                .iter()
                .map(|(tag, _)| {
                    let group = Mesh::<N> {
                        vertices: self.vertices.clone(),
                        elements: self.elements.clone(),
                        regions: materials
                            .tags
                            .iter()
                            .map(|t| {
                                if t == tag {
                                    Region::Interior
                                } else {
                                    Region::Exterior
                                }
                            })
                            .collect(),
                        ..Mesh::default()
                    };
                    crate::check::region_boundary(&group, Region::Interior)
                })
                .collect(),
        };
        let mut seen: FxHashSet<Vec<u32>> = FxHashSet::default();
        let mut facets = BoundaryFacets {
            names,
            ..BoundaryFacets::default()
        };
        for side in sides {
            for facet in side {
                let tag = if on_box(&facet) {
                    box_tag
                } else {
                    let mut key = facet.clone();
                    key.sort_unstable();
                    if !seen.insert(key) {
                        continue;
                    }
                    if components <= 1 {
                        1
                    } else {
                        let centre = facet
                            .iter()
                            .map(|&v| self.vertices[v as usize])
                            .sum::<DVec3>()
                            / facet.len() as f64;
                        component_of[input.closest(centre).primitive as usize] + 1
                    }
                };
                facets.indices.extend_from_slice(&facet);
                facets.tags.push(tag);
            }
        }
        self.boundary = facets;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_triangles() -> TriMesh {
        TriMesh {
            vertices: vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::ONE.with_z(0.0)],
            elements: vec![[0, 1, 2], [1, 3, 2]],
            regions: vec![Region::Interior, Region::Exterior],
            ..TriMesh::default()
        }
    }

    #[test]
    fn region_filter_drops_unused_vertices() {
        let mesh = two_triangles();
        let inner = mesh.region(Region::Interior);
        assert_eq!(inner.vertices.len(), 3);
        assert_eq!(inner.elements, vec![[0, 1, 2]]);
        let outer = mesh.region(Region::Exterior);
        assert_eq!(outer.elements, vec![[0, 1, 2]]);
        assert_eq!(outer.vertices[0], DVec3::X);
    }

    #[test]
    fn flat_views_follow_the_vectors() {
        let mesh = TetMesh {
            vertices: vec![DVec3::ZERO, DVec3::X, DVec3::new(0.5, 2.0, -3.0), DVec3::Z],
            elements: vec![[0, 1, 2, 3], [3, 2, 1, 0]],
            regions: vec![Region::Exterior, Region::Interior],
            ..Default::default()
        };
        let coords = mesh.coords();
        assert_eq!(coords.len(), 12);
        assert_eq!(&coords[6..9], &[0.5, 2.0, -3.0]);
        assert_eq!(coords.as_ptr().cast(), mesh.vertices.as_ptr());
        assert_eq!(mesh.indices(), &[0, 1, 2, 3, 3, 2, 1, 0]);
        assert_eq!(mesh.region_tags(), &[2, 1]);
    }

    #[test]
    fn boundary_facets_of_two_triangles_in_the_unit_square() {
        let mut mesh = two_triangles();
        let curve = crate::geometry::curve::Curve::new(
            vec![vec![
                glam::DVec2::new(1.0, 0.0),
                glam::DVec2::new(0.0, 1.0),
                glam::DVec2::new(-1.0, -1.0),
            ]],
            crate::geometry::curve::Sampling {
                max_turn_deg: 10.0,
                chord_error: 0.1,
            },
        )
        .unwrap();
        mesh.find_boundary((DVec3::ZERO, DVec3::ONE.with_z(0.0)), 1e-9, &curve);
        // The diagonal is the interface, the four sides the box.
        assert_eq!(mesh.facet_count(), 5);
        assert_eq!(
            mesh.boundary_groups(),
            [(1, "interface".to_owned()), (2, "box".to_owned())]
        );
        assert_eq!(mesh.facets_tagged(1), 1);
        assert_eq!(mesh.facets_tagged(2), 4);
        let (diagonal, _) = mesh.facets().find(|(_, t)| *t == 1).unwrap();
        // Oriented with the interior on its left: from (1, 0) to (0, 1).
        assert_eq!(diagonal, [1, 2]);
        assert_eq!(
            mesh.cell_groups(),
            [(1, "interior".to_owned()), (2, "exterior".to_owned())]
        );

        // The interior triangle keeps the interface and the two box sides it has.
        let inner = mesh.region(Region::Interior);
        assert_eq!(inner.facets_tagged(1), 1);
        assert_eq!(inner.facets_tagged(2), 2);
    }
}
