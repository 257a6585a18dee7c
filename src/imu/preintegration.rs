//! IMU preintegration with the Earth rotation compensated (seed eq. 4 and its reference [5]).
//!
//! The increments are integrated from the raw gyro (w_ib), so the attitude increment is relative to the
//! inertially fixed frame of b(k-1); the factor then applies the Earth-rotation quaternion Exp(-w_ie dt)
//! and the Coriolis/frame-rotation corrections (see `factors::imu`). Error state, here and in the
//! factor: `[dp, dtheta, dv, dbg, dba]` (15).
use super::error_model::ImuErrorModel;
use super::ins::{EarthModel, NavState};
use super::sample::ImuSample;
use super::strapdown::{compensate, scale_previous};
use crate::geometry::{exp_so3, right_jacobian, skew, Mat3, Quat, Vec3};
use nalgebra::SMatrix;

pub type Mat15 = SMatrix<f64, 15, 15>;

/// Re-integrate instead of the first-order bias correction once the bias moved this far from the
/// linearisation point (rad/s, m/s^2): re-integration of a node interval is cheap, the correction's
/// second-order error is not.
pub const REINTEGRATE_GYRO: f64 = 1e-4;
pub const REINTEGRATE_ACCEL: f64 = 1e-3;
/// How fast the unmeasured angular rate and specific force of a platform wander during an IMU data
/// gap, as random walks from the readings at its ends (rad/s per sqrt(s), m/s^2 per sqrt(s)).
const GAP_GYRO_WALK: f64 = 0.5;
const GAP_ACCEL_WALK: f64 = 2.0;

#[derive(Clone, Debug)]
pub struct Preintegration {
    pub t0: f64,
    pub dt: f64,
    pub bg_lin: Vec3,
    pub ba_lin: Vec3,
    pub dp: Vec3,
    pub dv: Vec3,
    pub dq: Quat,
    pub cov: Mat15,
    /// d(increments)/d(state at start, biases): the bias columns give the first-order correction.
    pub jac: Mat15,
    /// Gravity in the world frame over this interval (evaluated at the start position).
    pub g_w: Vec3,
    /// Earth rate in the world frame (zero when its compensation is off).
    pub w_ie: Vec3,
    noise: ImuErrorModel,
    /// The sample before the interval (for coning/sculling), and the interval's samples.
    before: Option<ImuSample>,
    samples: Vec<ImuSample>,
    /// `L^-1` with `cov = L L^T`, once per state of the covariance: the window builds its factors
    /// anew for every solve, and a finished interval's covariance no longer changes.
    sqrt_info: std::sync::OnceLock<Option<Mat15>>,
}

impl Preintegration {
    /// A preintegration from a node: its biases are the linearization point, the gravity is the
    /// normal gravity at its position; `before` is the sample that ended at the node (coning terms).
    pub fn at_node(node: &NavState, earth: &EarthModel, noise: ImuErrorModel, before: Option<ImuSample>) -> Self {
        Self::new(node.t, node.bg, node.ba, earth.gravity(&node.p_wb), earth.earth_rate(), noise, before)
    }

    pub fn new(t0: f64, bg: Vec3, ba: Vec3, g_w: Vec3, w_ie: Vec3, noise: ImuErrorModel, before: Option<ImuSample>) -> Self {
        Self {
            t0,
            dt: 0.0,
            bg_lin: bg,
            ba_lin: ba,
            dp: Vec3::zeros(),
            dv: Vec3::zeros(),
            dq: Quat::identity(),
            cov: Mat15::zeros(),
            jac: Mat15::identity(),
            g_w,
            w_ie,
            noise,
            before,
            samples: Vec::new(),
            sqrt_info: std::sync::OnceLock::new(),
        }
    }

    /// The whitening matrix `L^-1` (`cov = L L^T`); None when the covariance is not positive
    /// definite (an empty interval).
    pub fn sqrt_information(&self) -> Option<Mat15> {
        *self.sqrt_info.get_or_init(|| nalgebra::Cholesky::new(self.cov)?.l().try_inverse())
    }

    pub fn samples(&self) -> &[ImuSample] {
        &self.samples
    }

    pub fn t1(&self) -> f64 {
        self.t0 + self.dt
    }

    pub fn add(&mut self, s: &ImuSample) {
        let prev = self.samples.last().copied().or(self.before);
        self.integrate(prev.as_ref(), s);
        self.samples.push(*s);
    }

    fn integrate(&mut self, prev: Option<&ImuSample>, s: &ImuSample) {
        let dt = s.dt;
        if dt <= 0.0 {
            return;
        }
        let dth = s.dtheta - self.bg_lin * dt;
        let dvel = s.dvel - self.ba_lin * dt;
        let prev_c = prev.and_then(|p| scale_previous(&(p.dtheta - self.bg_lin * p.dt), &(p.dvel - self.ba_lin * p.dt), p.dt, dt));
        let inc = compensate(prev_c, &dth, &dvel);
        let r = self.dq.to_rotation_matrix().into_inner();
        let rdv = r * inc.dv;

        // Error-state transition and noise input.
        let mut a = Mat15::identity();
        let dr = exp_so3(&inc.phi).to_rotation_matrix().into_inner();
        let jr = right_jacobian(&inc.phi);
        let sk = skew(&inc.dv);
        a.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-0.5 * r * sk * dt));
        a.fixed_view_mut::<3, 3>(0, 6).copy_from(&(Mat3::identity() * dt));
        // Bias terms of the velocity increment, including the rotation term 1/2 dtheta x dvel.
        let dinc_dbg = 0.5 * dt * skew(&dvel);
        let dinc_dba = -dt * (Mat3::identity() + 0.5 * skew(&dth));
        a.fixed_view_mut::<3, 3>(0, 9).copy_from(&(0.5 * r * dinc_dbg * dt));
        a.fixed_view_mut::<3, 3>(0, 12).copy_from(&(0.5 * r * dinc_dba * dt));
        a.fixed_view_mut::<3, 3>(3, 3).copy_from(&dr.transpose());
        a.fixed_view_mut::<3, 3>(3, 9).copy_from(&(-jr * dt));
        a.fixed_view_mut::<3, 3>(6, 3).copy_from(&(-r * sk));
        a.fixed_view_mut::<3, 3>(6, 9).copy_from(&(r * dinc_dbg));
        a.fixed_view_mut::<3, 3>(6, 12).copy_from(&(r * dinc_dba));
        // A bridged sample's rates are a guess: the unmeasured rates wander from the readings at the
        // gap's ends (a Brownian bridge), whose integral over a gap g has variance walk^2 g^3 / 12,
        // spread over the gap's samples.
        let qa = self.noise.arw.powi(2) * dt + GAP_GYRO_WALK.powi(2) * dt * s.gap.powi(2) / 12.0;
        let qv = self.noise.vrw.powi(2) * dt + GAP_ACCEL_WALK.powi(2) * dt * s.gap.powi(2) / 12.0;
        let mut q = Mat15::zeros();
        let jq = jr * jr.transpose() * qa;
        q.fixed_view_mut::<3, 3>(3, 3).copy_from(&jq);
        q.fixed_view_mut::<3, 3>(6, 6).copy_from(&(Mat3::identity() * qv));
        q.fixed_view_mut::<3, 3>(0, 0).copy_from(&(Mat3::identity() * qv * dt * dt / 3.0));
        q.fixed_view_mut::<3, 3>(0, 6).copy_from(&(Mat3::identity() * qv * 0.5 * dt));
        q.fixed_view_mut::<3, 3>(6, 0).copy_from(&(Mat3::identity() * qv * 0.5 * dt));
        for i in 9..12 {
            q[(i, i)] = self.noise.gb_rw.powi(2) * dt;
        }
        for i in 12..15 {
            q[(i, i)] = self.noise.ab_rw.powi(2) * dt;
        }
        self.cov = a * self.cov * a.transpose() + q;
        self.sqrt_info = std::sync::OnceLock::new();
        self.jac = a * self.jac;

        self.dp += self.dv * dt + 0.5 * rdv * dt;
        self.dv += rdv;
        self.dq *= exp_so3(&inc.phi);
        self.dt += dt;
    }

    /// Starts again from the raw samples with new linearisation biases.
    pub fn reintegrate(&mut self, bg: Vec3, ba: Vec3) {
        let samples = std::mem::take(&mut self.samples);
        let before = self.before;
        *self = Preintegration::new(self.t0, bg, ba, self.g_w, self.w_ie, self.noise, before);
        for s in &samples {
            self.add(s);
        }
    }

    /// Re-integrates when the bias estimate moved past the first-order correction's range.
    /// The IMU samples it spans (kept for re-integration).
    pub fn samples_len(&self) -> usize {
        self.samples.len()
    }

    /// Bytes its samples take (capacity, not length: a vector grown sample by sample holds up to
    /// twice what it uses).
    pub fn samples_bytes(&self) -> usize {
        self.samples.capacity() * std::mem::size_of::<ImuSample>()
    }

    pub fn maybe_reintegrate(&mut self, bg: &Vec3, ba: &Vec3) -> bool {
        let far = (bg - self.bg_lin).amax() > REINTEGRATE_GYRO || (ba - self.ba_lin).amax() > REINTEGRATE_ACCEL;
        if far {
            self.reintegrate(*bg, *ba);
        }
        far
    }

    pub fn j_p_bg(&self) -> Mat3 {
        self.jac.fixed_view::<3, 3>(0, 9).into_owned()
    }
    pub fn j_p_ba(&self) -> Mat3 {
        self.jac.fixed_view::<3, 3>(0, 12).into_owned()
    }
    pub fn j_q_bg(&self) -> Mat3 {
        self.jac.fixed_view::<3, 3>(3, 9).into_owned()
    }
    pub fn j_v_bg(&self) -> Mat3 {
        self.jac.fixed_view::<3, 3>(6, 9).into_owned()
    }
    pub fn j_v_ba(&self) -> Mat3 {
        self.jac.fixed_view::<3, 3>(6, 12).into_owned()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::log_so3;

    /// The first-order bias Jacobians predict what re-integration with a moved bias gives.
    #[test]
    fn bias_jacobians_match_reintegration() {
        let noise = ImuErrorModel { arw: 1e-3, vrw: 1e-2, gb_rw: 1e-5, ab_rw: 1e-4, gb_std: 1e-3, ab_std: 1e-2 };
        let mut pre = Preintegration::new(0.0, Vec3::zeros(), Vec3::zeros(), Vec3::new(0.0, 0.0, 9.8), Vec3::zeros(), noise, None);
        let dt = 0.005;
        for k in 1..=200 {
            let t = k as f64 * dt;
            let w = Vec3::new(0.3 * t.sin(), 0.2, -0.4 * t.cos());
            let f = Vec3::new(1.0 + t, -0.5 * t, -9.8);
            pre.add(&ImuSample::new(t, dt, w * dt, f * dt));
        }
        let dbg = Vec3::new(1e-5, -2e-5, 1.5e-5);
        let dba = Vec3::new(2e-4, 1e-4, -3e-4);
        let mut moved = pre.clone();
        moved.reintegrate(dbg, dba);
        let dq_lin = pre.dq * crate::geometry::exp_so3(&(pre.j_q_bg() * dbg));
        let dp_lin = pre.dp + pre.j_p_bg() * dbg + pre.j_p_ba() * dba;
        let dv_lin = pre.dv + pre.j_v_bg() * dbg + pre.j_v_ba() * dba;
        // Errors are second order in the bias change: far below the first-order effect.
        let rot_err = log_so3(&(dq_lin.inverse() * moved.dq)).norm();
        let rot_eff = log_so3(&(pre.dq.inverse() * moved.dq)).norm();
        assert!(rot_err < 1e-3 * rot_eff, "{rot_err} vs {rot_eff}");
        assert!((dp_lin - moved.dp).norm() < 1e-3 * (pre.dp - moved.dp).norm());
        assert!((dv_lin - moved.dv).norm() < 1e-3 * (pre.dv - moved.dv).norm());
    }
}
