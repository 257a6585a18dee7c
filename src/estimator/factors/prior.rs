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

    /// The same information after the world frame moved by `x' = R x + t` (a pose's position and
    /// attitude, a speed-bias block's velocity; `bg_shift(i)` is subtracted from block i's gyro bias,
    /// which the move changes too: the Earth rate leaving it): `blocks[i]` says what block i is.
    /// The residual at the moved states equals the old one at the old states, since the position and
    /// velocity tangents are world-frame (their columns turn with R) and the attitude's is body-frame.
    pub fn move_world(&mut self, blocks: &[WorldBlock], r: &crate::geometry::Quat, t: &crate::geometry::Vec3) {
        let rm = r.to_rotation_matrix().into_inner();
        let mut off = 0;
        for (i, k) in self.kinds.iter().enumerate() {
            let n = k.tangent();
            match blocks.get(i) {
                Some(WorldBlock::Pose) => {
                    let x = &mut self.x0[i];
                    let p = rm * vec3(x) + t;
                    let q = r * crate::geometry::quat_from_xyzw(&x[3..7]);
                    x[..3].copy_from_slice(p.as_slice());
                    crate::geometry::quat_to_xyzw(&q, &mut x[3..7]);
                    let cols = self.j.columns(off, 3) * rm.transpose();
                    self.j.columns_mut(off, 3).copy_from(&cols);
                }
                Some(WorldBlock::SpeedBias { bg, ba }) => {
                    let x = &mut self.x0[i];
                    let v = rm * vec3(x);
                    x[..3].copy_from_slice(v.as_slice());
                    for a in 0..3 {
                        x[3 + a] -= bg[a];
                        x[6 + a] -= ba[a];
                    }
                    let cols = self.j.columns(off, 3) * rm.transpose();
                    self.j.columns_mut(off, 3).copy_from(&cols);
                }
                _ => {}
            }
            off += n;
        }
    }
}

impl LinearPrior {
    /// The prior given Euclidean block `i` held at `x` (a variable that becomes a constant: the
    /// frame transform once it is fixed): its columns leave and what they contributed at `x` goes into
    /// `r0`. Conditioning, not marginalizing: the block is known from now on, so the information it
    /// shared with the others stays with them. None when block `i` is not a vector of `x`'s size.
    pub fn condition_on(&self, i: usize, x: &[f64]) -> Option<LinearPrior> {
        let kind = *self.kinds.get(i)?;
        if kind != BlockKind::Vector(x.len()) {
            return None;
        }
        let off: usize = self.kinds[..i].iter().map(|k| k.tangent()).sum();
        let n = kind.tangent();
        let dx = DVector::from_iterator(n, x.iter().zip(&self.x0[i]).map(|(a, b)| a - b));
        let r0 = &self.r0 + self.j.columns(off, n) * dx;
        let j = self.j.clone().remove_columns(off, n);
        let mut kinds = self.kinds.clone();
        kinds.remove(i);
        let mut x0 = self.x0.clone();
        x0.remove(i);
        Some(LinearPrior::new(kinds, x0, r0, j))
    }
}

/// What a prior's block is to a move of the world frame.
#[derive(Clone, Copy, Debug)]
pub enum WorldBlock {
    Pose,
    /// With the gyro and accelerometer bias changes (old minus new, body frame) the move brings.
    SpeedBias {
        bg: crate::geometry::Vec3,
        ba: crate::geometry::Vec3,
    },
    /// Not in the world frame (extrinsic, time offset, inverse depth).
    Other,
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

    /// A block held at a value: the conditioned prior gives, at any value of the other blocks, the
    /// residual the full one gives with that block at the value.
    #[test]
    fn a_conditioned_prior_is_the_full_one_at_the_held_value() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        let kinds = vec![BlockKind::Pose, BlockKind::Vector(4), BlockKind::Vector(9)];
        let x0p = pose(&rvec(&mut rng, 5.0), &quat(&mut rng));
        let x0g: Vec<f64> = (0..4).map(|_| rng.gen_range(-1.0..1.0)).collect();
        let x0s: Vec<f64> = (0..9).map(|_| rng.gen_range(-1.0..1.0)).collect();
        let j = DMatrix::from_fn(19, 19, |_, _| rng.gen_range(-2.0..2.0));
        let r0 = DVector::from_fn(19, |_, _| rng.gen_range(-1.0..1.0));
        let full = LinearPrior::new(kinds, vec![x0p.to_vec(), x0g.clone(), x0s.clone()], r0, j);
        let held: Vec<f64> = x0g.iter().map(|v| v + rng.gen_range(-0.5..0.5)).collect();
        let cond = full.condition_on(1, &held).unwrap();
        assert_eq!(cond.kinds(), &[BlockKind::Pose, BlockKind::Vector(9)]);
        let q = crate::geometry::quat_from_xyzw(&x0p[3..]) * crate::geometry::exp_so3(&rvec(&mut rng, 0.3));
        let xp = pose(&(crate::geometry::vec3(&x0p) + rvec(&mut rng, 1.0)), &q);
        let xs: Vec<f64> = x0s.iter().map(|v| v + rng.gen_range(-0.5..0.5)).collect();
        let (mut a, mut b) = (vec![0.0; 19], vec![0.0; 19]);
        full.evaluate(&[&xp, &held, &xs], &mut a, &mut [None, None, None]);
        cond.evaluate(&[&xp, &xs], &mut b, &mut [None, None]);
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() < 1e-9, "{x} against {y}");
        }
        // Only a vector block of the value's size can be held.
        assert!(full.condition_on(0, &held).is_none());
        assert!(full.condition_on(2, &held).is_none());
    }

    /// Moving the world frame moves the prior with it: the moved prior at the moved states gives
    /// the residual the old one gave at the old states.
    #[test]
    fn a_moved_world_keeps_the_residual() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(4);
        let kinds = vec![BlockKind::Pose, BlockKind::Vector(9)];
        let x0p = pose(&rvec(&mut rng, 5.0), &quat(&mut rng));
        let x0s: Vec<f64> = (0..9).map(|_| rng.gen_range(-1.0..1.0)).collect();
        let j = DMatrix::from_fn(15, 15, |_, _| rng.gen_range(-2.0..2.0));
        let r0 = DVector::from_fn(15, |_, _| rng.gen_range(-1.0..1.0));
        let mut f = LinearPrior::new(kinds, vec![x0p.to_vec(), x0s.clone()], r0, j);
        let q = crate::geometry::quat_from_xyzw(&x0p[3..]) * crate::geometry::exp_so3(&rvec(&mut rng, 0.3));
        let xp = pose(&(crate::geometry::vec3(&x0p) + rvec(&mut rng, 1.0)), &q);
        let xs: Vec<f64> = x0s.iter().map(|v| v + rng.gen_range(-0.5..0.5)).collect();
        let eval = |f: &LinearPrior, p: &[f64], s: &[f64]| {
            let mut r = vec![0.0; 15];
            assert!(f.evaluate(&[p, s], &mut r, &mut [None, None]));
            DVector::from_vec(r)
        };
        let before = eval(&f, &xp, &xs);
        let (rz, t, shift, ba_shift) = (
            crate::geometry::rot_z(2.0),
            crate::geometry::Vec3::new(3.0, -4.0, 1.0),
            crate::geometry::Vec3::new(1e-4, -2e-5, 3e-5),
            crate::geometry::Vec3::new(-2e-3, 1e-3, 5e-3),
        );
        f.move_world(&[WorldBlock::Pose, WorldBlock::SpeedBias { bg: shift, ba: ba_shift }], &rz, &t);
        let xp2 = pose(&(rz * crate::geometry::vec3(&xp) + t), &(rz * q));
        let mut xs2 = xs.clone();
        let v = rz * crate::geometry::vec3(&xs);
        xs2[..3].copy_from_slice(v.as_slice());
        for a in 0..3 {
            xs2[3 + a] -= shift[a];
            xs2[6 + a] -= ba_shift[a];
        }
        let after = eval(&f, &xp2, &xs2);
        assert!((after - before).amax() < 1e-9);
    }
}
