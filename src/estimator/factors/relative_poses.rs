//! What the camera said about a node's neighbourhood, kept after its landmarks left the window (the
//! history's visual constraint, seed 002's "relative pose error" residuals of OKVIS2).
//!
//! When a node is marginalized, the reprojection factors of the landmarks anchored in it are
//! linearized, the landmarks eliminated and the anchor's pose held fixed: what is left is the
//! information on the poses of the keyframes that saw them, relative to the anchor. Those factors
//! depend only on `T_a^-1 T_k` (inverse depth in the anchor frame), so that information is the
//! information of the relative poses: it moves with the trajectory when a later correction rotates
//! or shifts it (a dropout's re-alignment), where a linear prior in world coordinates would fight
//! the correction. The residual, per observing node k,
//!   `e_k = [R_a^T (p_k - p_a) - t_ak ; Log(R_ak^T R_a^T R_k)]`,
//! is whitened by `L` (`L^T L` = the relative information, rank-reduced: a monocular pair does not
//! see its scale).
use crate::geometry::{quat_from_xyzw, right_jacobian_inv, skew, vec3, Mat3, Quat, Vec3};
use crate::solver::factor::{BlockKind, Factor};
use nalgebra::{DMatrix, DVector};

#[derive(Clone, Debug)]
pub struct RelativePosesFactor {
    kinds: Vec<BlockKind>,
    /// The relative poses at linearization, per observing node: `R_a^T (p_k - p_a)`, `R_a^T R_k`.
    t_ak: Vec<Vec3>,
    q_ak: Vec<Quat>,
    /// Rows: independent directions; columns: `[dt, dtheta]` of each observing node's relative pose.
    sqrt_info: DMatrix<f64>,
}

impl RelativePosesFactor {
    /// From the anchor's pose `x_a`, the observing poses `x_k` (the linearization point) and the
    /// information `h` on the observing poses' tangents (the manifold's `[dp, dtheta]`, world
    /// position, body attitude) with the anchor held fixed. None when it carries no information.
    pub fn from_information(x_a: &[f64], x_k: &[&[f64]], h: &DMatrix<f64>) -> Option<Self> {
        let m = x_k.len();
        if m == 0 || h.nrows() != 6 * m || h.ncols() != 6 * m {
            return None;
        }
        let (p_a, q_a) = (vec3(x_a), quat_from_xyzw(&x_a[3..7]));
        let r_aw = q_a.inverse().to_rotation_matrix().into_inner();
        let mut t_ak = Vec::with_capacity(m);
        let mut q_ak = Vec::with_capacity(m);
        // At the linearization point de_k = blockdiag(R_a^T, I) dx_k, so H_e = M^-T H M^-1 with
        // M^-1 = blockdiag(R_a, I).
        let mut m_inv = DMatrix::<f64>::zeros(6 * m, 6 * m);
        for (k, x) in x_k.iter().enumerate() {
            t_ak.push(r_aw * (vec3(x) - p_a));
            q_ak.push(q_a.inverse() * quat_from_xyzw(&x[3..7]));
            m_inv.view_mut((6 * k, 6 * k), (3, 3)).copy_from(&r_aw.transpose());
            m_inv.view_mut((6 * k + 3, 6 * k + 3), (3, 3)).copy_from(&Mat3::identity());
        }
        let he = m_inv.transpose() * h * &m_inv;
        let sqrt_info = sqrt_of_information(&(0.5 * (&he + he.transpose())))?;
        Some(Self { kinds: vec![BlockKind::Pose; m + 1], t_ak, q_ak, sqrt_info })
    }

    /// The observing nodes' count (the factor's blocks are the anchor and then these).
    pub fn observers(&self) -> usize {
        self.t_ak.len()
    }

    /// Heap bytes held (the history reports what a node costs).
    pub fn heap_bytes(&self) -> usize {
        self.sqrt_info.len() * 8 + self.t_ak.len() * (24 + 32) + self.kinds.len() * std::mem::size_of::<BlockKind>()
    }
}

/// Eigenvalues below this fraction of the largest are directions the camera did not see (the
/// monocular scale, a landmark-poor axis): no rows for them.
const SQRT_INFO_REL_EPS: f64 = 1e-9;

/// `L` with `L^T L = h` over the directions `h` informs (rows: eigenvectors scaled by sqrt(eigenvalue)).
fn sqrt_of_information(h: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let eig = nalgebra::SymmetricEigen::new(h.clone());
    let max = eig.eigenvalues.amax();
    if !(max > 0.0 && max.is_finite()) {
        return None;
    }
    let keep: Vec<usize> = (0..h.nrows()).filter(|&i| eig.eigenvalues[i] > max * SQRT_INFO_REL_EPS).collect();
    let mut l = DMatrix::zeros(keep.len(), h.ncols());
    for (row, &i) in keep.iter().enumerate() {
        l.row_mut(row).copy_from(&(eig.eigenvectors.column(i).transpose() * eig.eigenvalues[i].sqrt()));
    }
    Some(l)
}

impl Factor for RelativePosesFactor {
    fn num_residuals(&self) -> usize {
        self.sqrt_info.nrows()
    }
    fn blocks(&self) -> &[BlockKind] {
        &self.kinds
    }
    fn evaluate(&self, params: &[&[f64]], residuals: &mut [f64], jacobians: &mut [Option<&mut [f64]>]) -> bool {
        let m = self.t_ak.len();
        let (p_a, q_a) = (vec3(params[0]), quat_from_xyzw(&params[0][3..7]));
        let r_aw = q_a.inverse().to_rotation_matrix().into_inner();
        let mut e = DVector::zeros(6 * m);
        // de/d(anchor) stacked over k, and de_k/d(node k) per k.
        let mut d_anchor = DMatrix::zeros(6 * m, 6);
        let mut d_node: Vec<[Mat3; 2]> = Vec::with_capacity(m);
        for k in 0..m {
            let x = params[k + 1];
            let (p_k, q_k) = (vec3(x), quat_from_xyzw(&x[3..7]));
            let d = p_k - p_a;
            let q_rel = q_a.inverse() * q_k;
            let phi = crate::geometry::log_so3(&(self.q_ak[k].inverse() * q_rel));
            if !phi.iter().all(|v| v.is_finite()) {
                return false;
            }
            e.fixed_rows_mut::<3>(6 * k).copy_from(&(r_aw * d - self.t_ak[k]));
            e.fixed_rows_mut::<3>(6 * k + 3).copy_from(&phi);
            let jr_inv = right_jacobian_inv(&phi);
            let r_rel = q_rel.to_rotation_matrix().into_inner();
            d_anchor.view_mut((6 * k, 0), (3, 3)).copy_from(&(-r_aw));
            d_anchor.view_mut((6 * k, 3), (3, 3)).copy_from(&skew(&(r_aw * d)));
            d_anchor.view_mut((6 * k + 3, 3), (3, 3)).copy_from(&(-jr_inv * r_rel.transpose()));
            d_node.push([r_aw, jr_inv]);
        }
        let r = &self.sqrt_info * &e;
        residuals[..r.len()].copy_from_slice(r.as_slice());
        let rows = self.sqrt_info.nrows();
        if let Some(jac) = jacobians[0].as_deref_mut() {
            write_row_major(jac, &(&self.sqrt_info * &d_anchor));
        }
        for k in 0..m {
            if let Some(jac) = jacobians[k + 1].as_deref_mut() {
                let mut dk = DMatrix::zeros(6, 6);
                dk.view_mut((0, 0), (3, 3)).copy_from(&d_node[k][0]);
                dk.view_mut((3, 3), (3, 3)).copy_from(&d_node[k][1]);
                let block = self.sqrt_info.view((0, 6 * k), (rows, 6)) * dk;
                write_row_major(jac, &block);
            }
        }
        true
    }
}

fn write_row_major(out: &mut [f64], m: &DMatrix<f64>) {
    for r in 0..m.nrows() {
        for c in 0..m.ncols() {
            out[r * m.ncols() + c] = m[(r, c)];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimator::factors::test_states::*;
    use crate::geometry::exp_so3;
    use crate::solver::factor::max_relative_jacobian_error;
    use rand::{Rng, SeedableRng};

    fn random_information(rng: &mut rand::rngs::StdRng, n: usize, rank: usize) -> DMatrix<f64> {
        let a = DMatrix::from_fn(rank, n, |_, _| rng.gen_range(-3.0..3.0));
        a.transpose() * a
    }

    #[test]
    fn jacobians_match_central_differences() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        for m in 1..4 {
            for _ in 0..10 {
                let xa = pose(&rvec(&mut rng, 20.0), &quat(&mut rng));
                let xs: Vec<[f64; 7]> = (0..m).map(|_| pose(&rvec(&mut rng, 20.0), &quat(&mut rng))).collect();
                let refs: Vec<&[f64]> = xs.iter().map(|x| x.as_slice()).collect();
                let f = RelativePosesFactor::from_information(&xa, &refs, &random_information(&mut rng, 6 * m, 6 * m - 1)).unwrap();
                // Away from the linearization point, where Jr^-1 and the anchor's rotation matter.
                let moved = |x: &[f64; 7], rng: &mut rand::rngs::StdRng| {
                    pose(&(vec3(x) + rvec(rng, 0.5)), &(quat_from_xyzw(&x[3..]) * exp_so3(&rvec(rng, 0.3))))
                };
                let xa2 = moved(&xa, &mut rng);
                let xs2: Vec<[f64; 7]> = xs.iter().map(|x| moved(x, &mut rng)).collect();
                let mut params: Vec<&[f64]> = vec![&xa2];
                params.extend(xs2.iter().map(|x| x.as_slice()));
                let e = max_relative_jacobian_error(&f, &params, 1e-6);
                assert!(e < 1e-4, "m={m}: relative error {e}");
            }
        }
    }

    /// A rigid motion of the anchor and the observers together leaves the residual at zero; moving
    /// one observer does not; the information on the observers is the one given.
    #[test]
    fn the_residual_sees_relative_poses_only() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        let xa = pose(&rvec(&mut rng, 20.0), &quat(&mut rng));
        let xs: Vec<[f64; 7]> = (0..2).map(|_| pose(&rvec(&mut rng, 20.0), &quat(&mut rng))).collect();
        let refs: Vec<&[f64]> = xs.iter().map(|x| x.as_slice()).collect();
        let h = random_information(&mut rng, 12, 12);
        let f = RelativePosesFactor::from_information(&xa, &refs, &h).unwrap();
        let (q_g, t_g) = (exp_so3(&Vec3::new(0.3, -1.0, 2.0)), Vec3::new(5.0, -3.0, 1.0));
        let moved = |x: &[f64; 7]| pose(&(q_g * vec3(x) + t_g), &(q_g * quat_from_xyzw(&x[3..])));
        let (xa2, xs2): ([f64; 7], Vec<[f64; 7]>) = (moved(&xa), xs.iter().map(moved).collect());
        let eval = |a: &[f64; 7], others: &[[f64; 7]]| {
            let mut params: Vec<&[f64]> = vec![a];
            params.extend(others.iter().map(|x| x.as_slice()));
            let mut r = vec![0.0; f.num_residuals()];
            let mut none: Vec<Option<&mut [f64]>> = params.iter().map(|_| None).collect();
            assert!(f.evaluate(&params, &mut r, &mut none));
            DVector::from_vec(r)
        };
        assert!(eval(&xa2, &xs2).amax() < 1e-9);
        let mut xs3 = xs.clone();
        xs3[1][0] += 0.1;
        assert!(eval(&xa, &xs3).amax() > 1e-3);
        // J^T J at the linearization point, over the observers, is h.
        let mut params: Vec<&[f64]> = vec![&xa];
        params.extend(xs.iter().map(|x| x.as_slice()));
        let lin = crate::solver::linearize(&f, &params).unwrap();
        let j = DMatrix::from_fn(f.num_residuals(), 12, |r, c| lin.jacobians[1 + c / 6][(r, c % 6)]);
        let err = (j.transpose() * &j - &h).amax() / h.amax();
        assert!(err < 1e-9, "{err}");
    }
}
