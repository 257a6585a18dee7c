//! A linear prior on a set of blocks: `r = r0 + J (x [-] x0)`, where `[-]` is each block's manifold
//! minus. Marginalization (eq. 3's `r_p - H_p X`) leaves one, and the initialization uses one for the
//! first state.
use crate::geometry::{right_jacobian_inv, vec3};
use crate::solver::factor::{BlockKind, Factor};
use crate::solver::manifold::pose_minus;
use nalgebra::{DMatrix, DVector};

#[derive(Clone, Debug)]
pub struct LinearPrior {
    kinds: Vec<BlockKind>,
    /// Linearisation points, one per block.
    pub x0: Vec<Vec<f64>>,
    pub r0: DVector<f64>,
    /// Rows: residuals; columns: the blocks' tangents side by side.
    pub j: DMatrix<f64>,
}

impl LinearPrior {
    pub fn new(kinds: Vec<BlockKind>, x0: Vec<Vec<f64>>, r0: DVector<f64>, j: DMatrix<f64>) -> Self {
        debug_assert_eq!(j.ncols(), kinds.iter().map(|k| k.tangent()).sum::<usize>());
        Self { kinds, x0, r0, j }
    }

    /// A Gaussian prior `x ~ N(x0, diag(std^2))` on one block.
    pub fn diagonal(kind: BlockKind, x0: &[f64], std: &[f64]) -> Self {
        let n = kind.tangent();
        let j = DMatrix::from_diagonal(&DVector::from_iterator(n, std.iter().map(|s| 1.0 / s)));
        Self::new(vec![kind], vec![x0.to_vec()], DVector::zeros(n), j)
    }

    pub fn kinds(&self) -> &[BlockKind] {
        &self.kinds
    }
}

impl Factor for LinearPrior {
    fn num_residuals(&self) -> usize {
        self.j.nrows()
    }
    fn blocks(&self) -> &[BlockKind] {
        &self.kinds
    }
    fn evaluate(&self, params: &[&[f64]], residuals: &mut [f64], jacobians: &mut [Option<&mut [f64]>]) -> bool {
        let n: usize = self.j.ncols();
        let mut dx = DVector::zeros(n);
        // d(x [-] x0)/d(tangent of x): identity, with Jr^-1(dtheta) for the rotation part of a pose.
        let mut d_minus: Vec<DMatrix<f64>> = Vec::with_capacity(self.kinds.len());
        let mut off = 0;
        for (i, k) in self.kinds.iter().enumerate() {
            let t = k.tangent();
            let mut dm = DMatrix::identity(t, t);
            match k {
                BlockKind::Pose => {
                    let mut d = [0.0; 6];
                    if !pose_minus(params[i], &self.x0[i], &mut d) {
                        return false;
                    }
                    dx.rows_mut(off, 6).copy_from_slice(&d);
                    dm.view_mut((3, 3), (3, 3)).copy_from(&right_jacobian_inv(&vec3(&d[3..])));
                }
                BlockKind::Vector(_) => {
                    for c in 0..t {
                        dx[off + c] = params[i][c] - self.x0[i][c];
                    }
                }
            }
            d_minus.push(dm);
            off += t;
        }
        let r = &self.r0 + &self.j * &dx;
        residuals[..r.len()].copy_from_slice(r.as_slice());
        let m = self.j.nrows();
        let mut off = 0;
        for (i, k) in self.kinds.iter().enumerate() {
            let t = k.tangent();
            if let Some(jac) = jacobians[i].as_deref_mut() {
                let block = self.j.view((0, off), (m, t)) * &d_minus[i];
                for rr in 0..m {
                    for c in 0..t {
                        jac[rr * t + c] = block[(rr, c)];
                    }
                }
            }
            off += t;
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimator::factors::test_states::*;
    use crate::solver::factor::max_relative_jacobian_error;
    use rand::{Rng, SeedableRng};

    #[test]
    fn jacobians_match_central_differences() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        for _ in 0..20 {
            let kinds = vec![BlockKind::Pose, BlockKind::Vector(9)];
            let x0p = pose(&rvec(&mut rng, 5.0), &quat(&mut rng));
            let x0s: Vec<f64> = (0..9).map(|_| rng.gen_range(-1.0..1.0)).collect();
            let j = DMatrix::from_fn(12, 15, |_, _| rng.gen_range(-2.0..2.0));
            let r0 = DVector::from_fn(12, |_, _| rng.gen_range(-1.0..1.0));
            let f = LinearPrior::new(kinds, vec![x0p.to_vec(), x0s.clone()], r0, j);
            // Evaluate away from the linearisation point, where Jr^-1 matters.
            let q = crate::geometry::quat_from_xyzw(&x0p[3..]) * crate::geometry::exp_so3(&rvec(&mut rng, 0.3));
            let xp = pose(&(crate::geometry::vec3(&x0p) + rvec(&mut rng, 1.0)), &q);
            let xs: Vec<f64> = x0s.iter().map(|v| v + rng.gen_range(-0.5..0.5)).collect();
            let e = max_relative_jacobian_error(&f, &[&xp, &xs], 1e-6);
            assert!(e < 1e-4, "relative error {e}");
        }
    }
}
