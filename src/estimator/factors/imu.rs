//! IMU preintegration factor with the Earth rotation compensated (seed eq. 4).
//!
//! Blocks: pose_{k-1} [p, q], speed-bias_{k-1} [v, bg, ba], pose_k, speed-bias_k. With R = R_wb(k-1),
//! dp = p_k - p_{k-1}, w = w_ie^w, g = g^w and T the interval:
//!   r_p = R^T (dp - v_{k-1} T - g T^2/2 + w x (T dp - g T^3/6)) - dp^(bg, ba)
//!   r_q = 2 vec( q_k^-1 (x) Exp(-w T) (x) q_{k-1} (x) dq^(bg) )
//!   r_v = R^T (v_k - v_{k-1} - g T + w x (dp + T v_k - g T^2/2)) - dv^(bg, ba)
//!   r_bg = bg_k - bg_{k-1},  r_ba = ba_k - ba_{k-1}
//! The w terms are the Coriolis and frame-rotation ("g/cor") corrections: the increments are integrated
//! in the inertially fixed b(k-1) frame while the world frame turns with the Earth. They are exact to
//! first order in w (the neglected terms are of order |w|^2 T^2, below 1e-8 for T < 10 s).
use crate::geometry::{exp_so3, quat_from_xyzw, quat_left_vec, quat_right_vec, right_jacobian, skew, vec3, Mat3, Quat, Vec3};
use crate::imu::preintegration::Mat15;
use crate::imu::Preintegration;
use crate::solver::factor::{put, BlockKind, Factor};
use nalgebra::{SMatrix, SVector};
use std::sync::Arc;

const BLOCKS: [BlockKind; 4] = [BlockKind::Pose, BlockKind::Vector(9), BlockKind::Pose, BlockKind::Vector(9)];

#[derive(Clone)]
pub struct ImuFactor {
    pre: Arc<Preintegration>,
    /// `L^-1` with `cov = L L^T`: whitens residuals and Jacobians.
    sqrt_info: Mat15,
}

impl ImuFactor {
    /// None when the preintegration's covariance is not positive definite (an empty interval).
    pub fn new(pre: Arc<Preintegration>) -> Option<Self> {
        let sqrt_info = pre.sqrt_information()?;
        Some(Self { pre, sqrt_info })
    }

    pub fn preintegration(&self) -> &Preintegration {
        &self.pre
    }
}

type J15x6 = SMatrix<f64, 15, 6>;
type J15x9 = SMatrix<f64, 15, 9>;

fn set3(m: &mut SMatrix<f64, 15, 6>, r: usize, c: usize, b: &Mat3) {
    m.fixed_view_mut::<3, 3>(r, c).copy_from(b);
}
fn set3_9(m: &mut SMatrix<f64, 15, 9>, r: usize, c: usize, b: &Mat3) {
    m.fixed_view_mut::<3, 3>(r, c).copy_from(b);
}

impl Factor for ImuFactor {
    fn num_residuals(&self) -> usize {
        15
    }
    fn blocks(&self) -> &[BlockKind] {
        &BLOCKS
    }
    fn evaluate(&self, params: &[&[f64]], residuals: &mut [f64], jacobians: &mut [Option<&mut [f64]>]) -> bool {
        let pre = &*self.pre;
        let (x0, s0, x1, s1) = (params[0], params[1], params[2], params[3]);
        let (p0, q0) = (vec3(x0), quat_from_xyzw(&x0[3..7]));
        let (p1, q1) = (vec3(x1), quat_from_xyzw(&x1[3..7]));
        let (v0, bg0, ba0) = (vec3(s0), vec3(&s0[3..]), vec3(&s0[6..]));
        let (v1, bg1, ba1) = (vec3(s1), vec3(&s1[3..]), vec3(&s1[6..]));
        let t = pre.dt;
        let (g, w) = (pre.g_w, pre.w_ie);
        let ws = skew(&w);
        let dbg = bg0 - pre.bg_lin;
        let dba = ba0 - pre.ba_lin;
        let dp_c = pre.dp + pre.j_p_bg() * dbg + pre.j_p_ba() * dba;
        let dv_c = pre.dv + pre.j_v_bg() * dbg + pre.j_v_ba() * dba;
        let phi_bg = pre.j_q_bg() * dbg;
        let dq_c = pre.dq * exp_so3(&phi_bg);

        let dp = p1 - p0;
        let pw = dp - v0 * t - 0.5 * g * t * t + ws * (t * dp - g * t * t * t / 6.0);
        let vw = v1 - v0 - g * t + ws * (dp + t * v1 - 0.5 * g * t * t);
        let r0 = q0.to_rotation_matrix().into_inner();
        let r0t = r0.transpose();
        let q_earth: Quat = exp_so3(&(-t * w));
        let mut qe = q1.inverse() * q_earth * q0 * dq_c;
        if qe.w < 0.0 {
            qe = Quat::new_unchecked(-qe.into_inner());
        }
        let mut r = SVector::<f64, 15>::zeros();
        r.fixed_rows_mut::<3>(0).copy_from(&(r0t * pw - dp_c));
        r.fixed_rows_mut::<3>(3).copy_from(&(2.0 * qe.vector()));
        r.fixed_rows_mut::<3>(6).copy_from(&(r0t * vw - dv_c));
        r.fixed_rows_mut::<3>(9).copy_from(&(bg1 - bg0));
        r.fixed_rows_mut::<3>(12).copy_from(&(ba1 - ba0));
        let rw = self.sqrt_info * r;
        residuals[..15].copy_from_slice(rw.as_slice());

        if jacobians.iter().all(|j| j.is_none()) {
            return true;
        }
        let i3 = Mat3::identity();
        let a = i3 + t * ws;
        let lq = quat_left_vec(&qe);
        if let Some(j) = jacobians[0].as_deref_mut() {
            let mut m = J15x6::zeros();
            set3(&mut m, 0, 0, &(-r0t * a));
            set3(&mut m, 0, 3, &skew(&(r0t * pw)));
            set3(&mut m, 3, 3, &(lq * dq_c.to_rotation_matrix().into_inner().transpose()));
            set3(&mut m, 6, 0, &(-r0t * ws));
            set3(&mut m, 6, 3, &skew(&(r0t * vw)));
            put(j, 6, 0, 0, &(self.sqrt_info * m));
        }
        if let Some(j) = jacobians[1].as_deref_mut() {
            let mut m = J15x9::zeros();
            set3_9(&mut m, 0, 0, &(-r0t * t));
            set3_9(&mut m, 0, 3, &(-pre.j_p_bg()));
            set3_9(&mut m, 0, 6, &(-pre.j_p_ba()));
            set3_9(&mut m, 3, 3, &(lq * right_jacobian(&phi_bg) * pre.j_q_bg()));
            set3_9(&mut m, 6, 0, &(-r0t));
            set3_9(&mut m, 6, 3, &(-pre.j_v_bg()));
            set3_9(&mut m, 6, 6, &(-pre.j_v_ba()));
            set3_9(&mut m, 9, 3, &(-i3));
            set3_9(&mut m, 12, 6, &(-i3));
            put(j, 9, 0, 0, &(self.sqrt_info * m));
        }
        if let Some(j) = jacobians[2].as_deref_mut() {
            let mut m = J15x6::zeros();
            set3(&mut m, 0, 0, &(r0t * a));
            set3(&mut m, 3, 3, &(-quat_right_vec(&qe)));
            set3(&mut m, 6, 0, &(r0t * ws));
            put(j, 6, 0, 0, &(self.sqrt_info * m));
        }
        if let Some(j) = jacobians[3].as_deref_mut() {
            let mut m = J15x9::zeros();
            set3_9(&mut m, 6, 0, &(r0t * a));
            set3_9(&mut m, 9, 3, &i3);
            set3_9(&mut m, 12, 6, &i3);
            put(j, 9, 0, 0, &(self.sqrt_info * m));
        }
        true
    }
}

/// The state at the end of an interval predicted from the start state by the preintegration (the
/// residual's zero), for building new nodes and for tests.
pub fn predict(pre: &Preintegration, p0: &Vec3, q0: &Quat, v0: &Vec3, bg: &Vec3, ba: &Vec3) -> (Vec3, Quat, Vec3) {
    let t = pre.dt;
    let (g, w) = (pre.g_w, pre.w_ie);
    let dbg = bg - pre.bg_lin;
    let dba = ba - pre.ba_lin;
    let dp_c = pre.dp + pre.j_p_bg() * dbg + pre.j_p_ba() * dba;
    let dv_c = pre.dv + pre.j_v_bg() * dbg + pre.j_v_ba() * dba;
    let dq_c = pre.dq * exp_so3(&(pre.j_q_bg() * dbg));
    let r0 = q0.to_rotation_matrix().into_inner();
    let ws = skew(&w);
    // Solve the position residual for dp: (I + T[w]x) dp = R dp_c + v0 T + g T^2/2 + w x g T^3/6.
    let a = Mat3::identity() + t * ws;
    let rhs = r0 * dp_c + v0 * t + 0.5 * g * t * t + ws * g * t * t * t / 6.0;
    let dp = a.try_inverse().unwrap_or_else(Mat3::identity) * rhs;
    // Velocity: (I + T[w]x) v1 = R dv_c + v0 + g T - w x (dp - g T^2/2).
    let rhs_v = r0 * dv_c + v0 + g * t - ws * (dp - 0.5 * g * t * t);
    let v1 = a.try_inverse().unwrap_or_else(Mat3::identity) * rhs_v;
    let q1 = exp_so3(&(-t * w)) * q0 * dq_c;
    (p0 + dp, q1, v1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimator::factors::test_states::*;
    use crate::imu::{ImuErrorModel, ImuSample};
    use crate::solver::factor::{linearize, max_relative_jacobian_error};
    use rand::SeedableRng;

    fn noise() -> ImuErrorModel {
        ImuErrorModel { arw: 1e-3, vrw: 1e-2, gb_rw: 1e-5, ab_rw: 1e-4, gb_std: 1e-3, ab_std: 1e-2 }
    }

    fn random_pre(rng: &mut rand::rngs::StdRng, earth: bool) -> Preintegration {
        let w = if earth { Vec3::new(5e-5, 0.0, -4e-5) } else { Vec3::zeros() };
        let bg = rvec(rng, 0.01);
        let ba = rvec(rng, 0.1);
        let mut pre = Preintegration::new(0.0, bg, ba, Vec3::new(0.0, 0.0, 9.79), w, noise(), None);
        let dt = 0.01;
        for k in 1..=100 {
            let wr = rvec(rng, 1.0);
            let f = rvec(rng, 3.0) + Vec3::new(0.0, 0.0, -9.8);
            pre.add(&ImuSample::new(k as f64 * dt, dt, wr * dt, f * dt));
        }
        pre
    }

    #[test]
    fn jacobians_match_central_differences() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        for case in 0..20 {
            let pre = Arc::new(random_pre(&mut rng, case % 2 == 0));
            let f = ImuFactor::new(pre.clone()).unwrap();
            let x0 = pose(&rvec(&mut rng, 20.0), &quat(&mut rng));
            let x1 = pose(&rvec(&mut rng, 20.0), &quat(&mut rng));
            let mut s0 = [0.0; 9];
            let mut s1 = [0.0; 9];
            for i in 0..3 {
                s0[i] = rng.gen_range(-5.0..5.0);
                s1[i] = rng.gen_range(-5.0..5.0);
                // Biases near the linearisation point, as the optimiser keeps them.
                s0[3 + i] = pre.bg_lin[i] + rng.gen_range(-1e-3..1e-3);
                s0[6 + i] = pre.ba_lin[i] + rng.gen_range(-1e-2..1e-2);
                s1[3 + i] = rng.gen_range(-0.01..0.01);
                s1[6 + i] = rng.gen_range(-0.1..0.1);
            }
            let e = max_relative_jacobian_error(&f, &[&x0, &s0, &x1, &s1], 1e-6);
            assert!(e < 1e-4, "case {case}: relative error {e}");
        }
    }

    use rand::Rng;

    #[test]
    fn predicted_state_zeroes_the_residual() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        let pre = random_pre(&mut rng, true);
        let (p0, q0, v0) = (Vec3::new(1.0, 2.0, 3.0), quat(&mut rng), Vec3::new(1.0, -1.0, 0.2));
        let (bg, ba) = (pre.bg_lin + Vec3::new(1e-4, 0.0, 0.0), pre.ba_lin);
        let (p1, q1, v1) = predict(&pre, &p0, &q0, &v0, &bg, &ba);
        let f = ImuFactor::new(Arc::new(pre)).unwrap();
        let mut s0 = [0.0; 9];
        s0[..3].copy_from_slice(v0.as_slice());
        s0[3..6].copy_from_slice(bg.as_slice());
        s0[6..].copy_from_slice(ba.as_slice());
        let mut s1 = s0;
        s1[..3].copy_from_slice(v1.as_slice());
        let lin = linearize(&f, &[&pose(&p0, &q0), &s0, &pose(&p1, &q1), &s1]).unwrap();
        assert!(lin.residuals.amax() < 1e-6, "{}", lin.residuals);
    }
}
