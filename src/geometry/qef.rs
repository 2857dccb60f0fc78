//! The quadric error function of dual contouring: the point closest, in the least-squares
//! sense, to a set of planes, solved around a reference point so that directions the planes do
//! not pin down (a flat patch pins only its normal) stay at the reference.
//!
//! On a smooth patch the answer is the reference point itself; where the planes meet at a
//! sharp edge or corner, it is the point of that edge or corner nearest the reference.

use glam::{DMat3, DVec3};

/// Sum of weighted planes n . x = n . q.
#[derive(Clone, Copy, Debug)]
pub struct Qef {
    ata: DMat3,
    atb: DVec3,
    weight: f64,
}

impl Default for Qef {
    /// No planes (note `DMat3::default()` is the identity, not zero).
    fn default() -> Self {
        Qef {
            ata: DMat3::ZERO,
            atb: DVec3::ZERO,
            weight: 0.0,
        }
    }
}

impl Qef {
    /// Adds the plane through `point` with unit `normal`, with a weight.
    pub fn add(&mut self, point: DVec3, normal: DVec3, weight: f64) {
        let n = normal * weight.sqrt();
        self.ata += DMat3::from_cols(n * n.x, n * n.y, n * n.z);
        self.atb += n * n.dot(point);
        self.weight += weight;
    }

    /// The least-squares point nearest `reference`, ignoring directions whose eigenvalue is
    /// below `relative` times the largest (they are free, so they stay at the reference).
    /// Also returns how many directions were pinned (1 flat, 2 edge, 3 corner).
    pub fn solve(&self, reference: DVec3, relative: f64) -> (DVec3, usize) {
        let (values, vectors) = symmetric_eigen(self.ata);
        let largest = values.iter().copied().fold(0.0, f64::max);
        if largest <= 0.0 {
            return (reference, 0);
        }
        let residual = self.atb - self.ata * reference;
        let mut x = reference;
        let mut rank = 0;
        for (value, v) in values.iter().zip(vectors) {
            if *value > relative * largest {
                x += v * (v.dot(residual) / value);
                rank += 1;
            }
        }
        (x, rank)
    }
}

/// Eigenvalues and unit eigenvectors of a symmetric 3x3 matrix (cyclic Jacobi rotations).
pub fn symmetric_eigen(m: DMat3) -> ([f64; 3], [DVec3; 3]) {
    let mut a = [
        [m.x_axis.x, m.y_axis.x, m.z_axis.x],
        [m.x_axis.y, m.y_axis.y, m.z_axis.y],
        [m.x_axis.z, m.y_axis.z, m.z_axis.z],
    ];
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    for _ in 0..32 {
        let off = a[0][1].powi(2) + a[0][2].powi(2) + a[1][2].powi(2);
        let scale = a[0][0].powi(2) + a[1][1].powi(2) + a[2][2].powi(2);
        if off <= 1e-30 * scale.max(f64::MIN_POSITIVE) {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            if a[p][q].abs() < 1e-300 {
                continue;
            }
            let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
            let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
            let t = if theta == 0.0 { 1.0 } else { t };
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            // A <- J^T A J with the rotation J in the (p, q) plane.
            for row in &mut a {
                let (akp, akq) = (row[p], row[q]);
                row[p] = c * akp - s * akq;
                row[q] = s * akp + c * akq;
            }
            #[allow(clippy::needless_range_loop)] // rows p and q are both read and written
            for k in 0..3 {
                let (apk, aqk) = (a[p][k], a[q][k]);
                a[p][k] = c * apk - s * aqk;
                a[q][k] = s * apk + c * aqk;
            }
            for row in &mut v {
                let (vp, vq) = (row[p], row[q]);
                row[p] = c * vp - s * vq;
                row[q] = s * vp + c * vq;
            }
        }
    }
    let values = [a[0][0], a[1][1], a[2][2]];
    let vectors = [0, 1, 2].map(|k| DVec3::new(v[0][k], v[1][k], v[2][k]));
    (values, vectors)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eigen_decomposition_reconstructs_the_matrix() {
        let m = DMat3::from_cols(
            DVec3::new(4.0, 1.0, -2.0),
            DVec3::new(1.0, 3.0, 0.5),
            DVec3::new(-2.0, 0.5, 1.0),
        );
        let (values, vectors) = symmetric_eigen(m);
        for (value, v) in values.iter().zip(vectors) {
            assert!((v.length() - 1.0).abs() < 1e-12);
            assert!((m * v - v * *value).length() < 1e-10);
        }
    }

    #[test]
    fn flat_patch_keeps_the_reference_and_an_edge_pulls_onto_it() {
        let mut flat = Qef::default();
        flat.add(DVec3::ZERO, DVec3::Z, 1.0);
        flat.add(DVec3::new(1.0, 0.0, 0.0), DVec3::Z, 1.0);
        let (x, rank) = flat.solve(DVec3::new(0.3, 0.2, 0.0), 0.1);
        assert_eq!(rank, 1);
        assert!((x - DVec3::new(0.3, 0.2, 0.0)).length() < 1e-12);
        // Two faces of a box meeting along the x axis.
        let mut edge = Qef::default();
        edge.add(DVec3::new(0.0, -0.5, 0.0), DVec3::Z, 1.0);
        edge.add(DVec3::new(0.0, 0.0, -0.5), DVec3::Y, 1.0);
        let (x, rank) = edge.solve(DVec3::new(0.3, -0.2, 0.0), 0.1);
        assert_eq!(rank, 2);
        assert!((x - DVec3::new(0.3, 0.0, 0.0)).length() < 1e-12);
    }
}
