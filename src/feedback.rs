//! What a run tells its user besides the mesh: where the worst angle is, for the warning that
//! angles fall outside the target.

use glam::DVec3;
use rayon::prelude::*;

use crate::check::{TARGET_ANGLES_2D, TARGET_ANGLES_3D, dihedral_angles, triangle_angles};
use crate::mesh::Mesh;

/// The angle farthest outside the target range, and where it is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorstAngle {
    /// The angle, in degrees (a corner angle in 2D, a dihedral angle in 3D).
    pub deg: f64,
    /// Centroid of its element.
    pub at: DVec3,
    /// The target range it falls outside of.
    pub target_deg: (f64, f64),
}

/// The angle farthest outside the target, or `None` when every angle is inside it.
pub fn worst_angle<const N: usize>(mesh: &Mesh<N>) -> Option<WorstAngle> {
    let target = if N == 3 {
        TARGET_ANGLES_2D
    } else {
        TARGET_ANGLES_3D
    };
    let beyond = |deg: f64| (target.0 - deg).max(deg - target.1);
    let (excess, deg, element) = mesh
        .elements
        .par_iter()
        .enumerate()
        .filter_map(|(i, e)| {
            let p: Vec<DVec3> = e.iter().map(|&v| mesh.vertices[v as usize]).collect();
            let angles: Vec<f64> = if N == 3 {
                triangle_angles(p[0], p[1], p[2]).to_vec()
            } else {
                dihedral_angles(p[0], p[1], p[2], p[3]).to_vec()
            };
            angles
                .into_iter()
                .map(|deg| (beyond(deg), deg, i))
                .filter(|(excess, _, _)| *excess > 0.0)
                .max_by(|a, b| a.0.total_cmp(&b.0))
        })
        .max_by(|a, b| a.0.total_cmp(&b.0).then(b.2.cmp(&a.2)))?;
    debug_assert!(excess > 0.0);
    let at = mesh.elements[element]
        .iter()
        .map(|&v| mesh.vertices[v as usize])
        .sum::<DVec3>()
        / N as f64;
    Some(WorstAngle {
        deg,
        at,
        target_deg: target,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::Region;

    #[test]
    fn finds_the_flattest_triangle() {
        let mesh = Mesh::<3> {
            vertices: vec![
                DVec3::ZERO,
                DVec3::X,
                DVec3::new(0.5, 0.8, 0.0),
                DVec3::new(3.0, 0.0, 0.0),
                DVec3::new(4.0, 0.0, 0.0),
                DVec3::new(3.5, 0.05, 0.0),
            ],
            elements: vec![[0, 1, 2], [3, 4, 5]],
            regions: vec![Region::Interior; 2],
            ..Default::default()
        };
        let worst = worst_angle(&mesh).expect("the flat triangle is outside the target");
        // The apex of the flat triangle: 2 atan(0.5 / 0.05).
        let apex = 2.0 * 10f64.atan().to_degrees();
        assert!((worst.deg - apex).abs() < 1e-9, "{worst:?}");
        assert!((worst.at.x - 3.5).abs() < 1e-12);
        let good = Mesh::<3> {
            elements: vec![[0, 1, 2]],
            regions: vec![Region::Interior],
            ..mesh
        };
        assert_eq!(worst_angle(&good), None);
    }
}
