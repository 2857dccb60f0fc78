//! Materials: a tag and a name for every element, and what the report says of each region.
//!
//! By default the tags are the two sides of the input (1 interior, 2 exterior). With
//! [`RegionMode::Nested`](crate::options::RegionMode) every region enclosed directly by an input
//! component gets its own tag, so a shell's cavity or a part inside a part is a material of its
//! own: the mesh is cut into connected pieces along the interface, and each piece takes the
//! innermost component that encloses a point of it far from the boundary.

use glam::DVec3;
use rayon::prelude::*;

use crate::check::signed_measure;
use crate::geometry::Boundary;
use crate::geometry::curve::Touching;
use crate::mesh::{Mesh, Region};

/// Tag of the region outside every input component.
pub const EXTERIOR_TAG: u32 = Region::Exterior as u32;

/// One region of the mesh as the report lists it.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct RegionSummary {
    pub tag: u32,
    pub name: String,
    pub elements: usize,
    /// Area of the region's triangles (2D).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub area: Option<f64>,
    /// Volume of the region's tetrahedra (3D).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub volume: Option<f64>,
}

impl RegionSummary {
    /// Area in 2D, volume in 3D.
    pub fn measure(&self) -> f64 {
        self.area.or(self.volume).unwrap_or(0.0)
    }
}

/// The tag of every element and the list of tags with their names.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Materials {
    /// One tag per element.
    pub tags: Vec<u32>,
    /// (tag, name) of every tag in use, sorted by tag.
    pub names: Vec<(u32, String)>,
}

/// Tag, name, element count and area (volume) of every region of `mesh`.
pub fn summary_of<const N: usize>(mesh: &Mesh<N>) -> Vec<RegionSummary> {
    match &mesh.materials {
        Some(materials) => materials.summary(mesh),
        None => Materials::parity(mesh).summary(mesh),
    }
}

/// Tag and name of the region outside every input component.
fn exterior() -> (u32, String) {
    (EXTERIOR_TAG, "exterior".to_string())
}

/// Tag and name of the region enclosed directly by input component `k` (from 0): the first
/// keeps the interior's tag 1, the others follow the exterior's tag 2.
pub fn component_tag(k: usize) -> (u32, String) {
    let tag = if k == 0 { 1 } else { k as u32 + 2 };
    (tag, format!("region_{}", k + 1))
}

impl Materials {
    /// The raw labels of the connect stage with touching polygons (0 outside, 1 + k inside
    /// loop k), unnamed until [`Materials::touching`] names them.
    pub fn labels(labels: Vec<u32>) -> Materials {
        Materials {
            tags: labels,
            names: Vec::new(),
        }
    }

    /// Tags and names for the raw labels of touching polygons: loop k encloses the region of
    /// [`component_tag`]`(k)`; outside every loop is the exterior, and so is a hole (a loop
    /// inside an odd number of others) unless `nested`, where it is a region of its own.
    pub fn touching(labels: &[u32], touching: &Touching, nested: bool) -> Materials {
        let tag_of_label: Vec<(u32, String)> = std::iter::once(exterior())
            .chain(touching.depth.iter().enumerate().map(|(k, &depth)| {
                if depth % 2 == 1 && !nested {
                    exterior()
                } else {
                    component_tag(k)
                }
            }))
            .collect();
        let tags: Vec<u32> = labels.iter().map(|&l| tag_of_label[l as usize].0).collect();
        let mut names: Vec<(u32, String)> = tag_of_label
            .into_iter()
            .filter(|(t, _)| tags.contains(t))
            .collect();
        names.sort();
        names.dedup();
        Materials { tags, names }
    }

    /// The default tags: the side of the input each element lies on.
    pub fn parity<const N: usize>(mesh: &Mesh<N>) -> Materials {
        let tags: Vec<u32> = mesh.regions.iter().map(|r| r.tag()).collect();
        let mut names = Vec::new();
        for (region, name) in [
            (Region::Interior, "interior"),
            (Region::Exterior, "exterior"),
        ] {
            if mesh.regions.contains(&region) {
                names.push((region.tag(), name.to_string()));
            }
        }
        Materials { tags, names }
    }

    /// One tag per region between nested boundaries (see the module doc).
    pub fn nested<const N: usize>(mesh: &Mesh<N>, boundary: &dyn Boundary) -> Materials {
        let pieces = pieces(mesh);
        let centroid =
            |e: &[u32; N]| e.iter().map(|&v| mesh.vertices[v as usize]).sum::<DVec3>() / N as f64;
        let depth: Vec<f64> = mesh
            .elements
            .par_iter()
            .map(|e| boundary.distance(centroid(e)))
            .collect();
        // The element of each piece farthest from the boundary stands for it.
        let count = pieces.iter().max().map_or(0, |&p| p as usize + 1);
        let mut representative = vec![usize::MAX; count];
        for (e, &p) in pieces.iter().enumerate() {
            let best = &mut representative[p as usize];
            if *best == usize::MAX || depth[e] > depth[*best] {
                *best = e;
            }
        }
        let measures: Vec<f64> = (0..boundary.primitive_components().1)
            .map(|k| boundary.component_measure(k))
            .collect();
        let piece_tag: Vec<(u32, String)> = representative
            .par_iter()
            .map(|&e| {
                let p = centroid(&mesh.elements[e]);
                (0..measures.len())
                    .filter(|&k| boundary.component_encloses(k, p))
                    .min_by(|&a, &b| measures[a].total_cmp(&measures[b]))
                    .map_or_else(exterior, component_tag)
            })
            .collect();
        let tags = pieces.iter().map(|&p| piece_tag[p as usize].0).collect();
        let mut names = piece_tag;
        names.sort();
        names.dedup();
        Materials { tags, names }
    }

    /// Element count and area or volume of every tag, in tag order.
    pub fn summary<const N: usize>(&self, mesh: &Mesh<N>) -> Vec<RegionSummary> {
        self.names
            .iter()
            .map(|(tag, name)| {
                let (elements, measure) = mesh
                    .elements
                    .iter()
                    .zip(&self.tags)
                    .filter(|(_, t)| *t == tag)
                    .fold((0, 0.0), |(n, sum), (e, _)| {
                        (
                            n + 1,
                            sum + signed_measure(e.map(|v| mesh.vertices[v as usize])),
                        )
                    });
                RegionSummary {
                    tag: *tag,
                    name: name.clone(),
                    elements,
                    area: (N == 3).then_some(measure),
                    volume: (N == 4).then_some(measure),
                }
            })
            .collect()
    }

    /// The materials of the elements with the given indices, in that order.
    pub fn select(&self, elements: &[usize]) -> Materials {
        let tags: Vec<u32> = elements.iter().map(|&e| self.tags[e]).collect();
        let names = self
            .names
            .iter()
            .filter(|(t, _)| tags.contains(t))
            .cloned()
            .collect();
        Materials { tags, names }
    }
}

/// A label per element, numbered from 0: elements sharing a face (a side in 2D) on the same
/// side of the input are in one piece.
fn pieces<const N: usize>(mesh: &Mesh<N>) -> Vec<u32> {
    let mut faces: Vec<([u32; 3], u32)> = Vec::with_capacity(mesh.elements.len() * N);
    for (i, e) in mesh.elements.iter().enumerate() {
        for skip in 0..N {
            let mut key = [u32::MAX; 3];
            let mut slot = 0;
            for (j, &v) in e.iter().enumerate() {
                if j != skip {
                    key[slot] = v;
                    slot += 1;
                }
            }
            key[..N - 1].sort_unstable();
            faces.push((key, i as u32));
        }
    }
    faces.par_sort_unstable();
    let mut sets = crate::geometry::surface::DisjointSets::new(mesh.elements.len());
    for pair in faces.windows(2) {
        let ((fa, a), (fb, b)) = (pair[0], pair[1]);
        if fa == fb && mesh.regions[a as usize] == mesh.regions[b as usize] {
            sets.union(a, b);
        }
    }
    let mut label = vec![u32::MAX; mesh.elements.len()];
    let mut count = 0;
    (0..mesh.elements.len() as u32)
        .map(|e| {
            let root = sets.find(e) as usize;
            if label[root] == u32::MAX {
                label[root] = count;
                count += 1;
            }
            label[root]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two unit squares side by side, each split into two triangles, on different sides.
    fn two_squares() -> Mesh<3> {
        Mesh {
            vertices: vec![
                DVec3::new(0.0, 0.0, 0.0),
                DVec3::new(1.0, 0.0, 0.0),
                DVec3::new(2.0, 0.0, 0.0),
                DVec3::new(0.0, 1.0, 0.0),
                DVec3::new(1.0, 1.0, 0.0),
                DVec3::new(2.0, 1.0, 0.0),
            ],
            elements: vec![[0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4]],
            regions: vec![
                Region::Interior,
                Region::Interior,
                Region::Exterior,
                Region::Exterior,
            ],
            ..Default::default()
        }
    }

    #[test]
    fn pieces_stop_at_the_interface() {
        let mesh = two_squares();
        assert_eq!(pieces(&mesh), vec![0, 0, 1, 1]);
        let mut one_side = mesh.clone();
        one_side.regions = vec![Region::Interior; 4];
        assert_eq!(pieces(&one_side), vec![0; 4]);
    }

    #[test]
    fn summary_counts_and_measures_each_tag() {
        let mesh = two_squares();
        let materials = Materials::parity(&mesh);
        let summary = materials.summary(&mesh);
        assert_eq!(summary.len(), 2);
        assert_eq!((summary[0].tag, summary[0].name.as_str()), (1, "interior"));
        assert_eq!(summary[0].elements, 2);
        assert!((summary[0].measure() - 1.0).abs() < 1e-12);
        assert!(summary[1].volume.is_none());
        let kept = materials.select(&[2, 3]);
        assert_eq!(kept.tags, vec![2, 2]);
        assert_eq!(kept.names, vec![(2, "exterior".to_string())]);
    }
}
