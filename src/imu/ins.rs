//! INS mechanization of eq. (1) in the Earth-fixed world frame (local NED at the origin):
//!   p' = v,  v' = R_wb f + g(p) - 2 w_ie x v,  q' = 1/2 q (x) [0, w_ib - R_bw w_ie].
//! Discretised per IMU interval with the coning/sculling corrections of `strapdown`, the half-interval
//! Earth rotation of the specific-force increment and a midpoint Coriolis term.
use super::sample::ImuSample;
use super::strapdown::{compensate, scale_previous};
use crate::geo::LocalFrame;
use crate::geometry::{exp_so3, Quat, Vec3};

/// A full navigation state of the body (IMU) frame in the world frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NavState {
    pub t: f64,
    pub p_wb: Vec3,
    pub q_wb: Quat,
    pub v_wb: Vec3,
    pub bg: Vec3,
    pub ba: Vec3,
}

/// The Earth-related inputs of the mechanization.
#[derive(Clone, Debug)]
pub struct EarthModel {
    pub frame: LocalFrame,
    /// Compensate the Earth rotation (off = the paper's IC-VINS-E ablation).
    pub with_earth_rate: bool,
    /// The gravity's magnitude (m/s^2) when the frame is not placed on the Earth (a start without
    /// GNSS and without a configured origin): the specific force measured at rest, so that the
    /// vertical accelerometer bias is zero by construction; None: the normal gravity at the position.
    pub gravity_m_s2: Option<f64>,
}

impl EarthModel {
    /// The Earth model of a frame placed on the Earth (its normal gravity).
    pub fn new(frame: LocalFrame, with_earth_rate: bool) -> Self {
        Self { frame, with_earth_rate, gravity_m_s2: None }
    }

    pub fn earth_rate(&self) -> Vec3 {
        if self.with_earth_rate {
            self.frame.earth_rate()
        } else {
            Vec3::zeros()
        }
    }

    /// The Earth model of a frame not placed on the Earth: gravity of the measured magnitude
    /// `g_m_s2` along its down axis, no Earth rate (the frame's north is not known either).
    pub fn unplaced(g_m_s2: f64) -> Self {
        Self {
            frame: LocalFrame::new(crate::geo::Geodetic::from_degrees(0.0, 0.0, 0.0)),
            with_earth_rate: false,
            gravity_m_s2: Some(g_m_s2),
        }
    }

    /// The gravity's magnitude at the origin (m/s^2).
    pub fn gravity_at_origin(&self) -> f64 {
        self.gravity_m_s2.unwrap_or_else(|| crate::geo::normal_gravity(self.frame.origin.lat, self.frame.origin.h))
    }

    pub fn gravity(&self, p_w: &Vec3) -> Vec3 {
        let g = self.frame.gravity(p_w);
        match self.gravity_m_s2 {
            Some(m) => g.normalize() * m,
            None => g,
        }
    }
}

/// Propagates a state through one sample. `prev` is the previous sample (for coning/sculling).
pub fn mechanize(earth: &EarthModel, s: &NavState, prev: Option<&ImuSample>, imu: &ImuSample) -> NavState {
    let dt = imu.dt;
    let dth = imu.dtheta - s.bg * dt;
    let dvel = imu.dvel - s.ba * dt;
    let prev_c = prev.and_then(|p| scale_previous(&(p.dtheta - s.bg * p.dt), &(p.dvel - s.ba * p.dt), p.dt, dt));
    let inc = compensate(prev_c, &dth, &dvel);
    let w_ie = earth.earth_rate();
    let g = earth.gravity(&s.p_wb);
    let dv_w = exp_so3(&(-0.5 * dt * w_ie)) * (s.q_wb * inc.dv);
    let v_mid = s.v_wb + 0.5 * (dv_w + g * dt);
    let v = s.v_wb + dv_w + g * dt - 2.0 * w_ie.cross(&v_mid) * dt;
    let p = s.p_wb + 0.5 * (s.v_wb + v) * dt;
    let q = exp_so3(&(-dt * w_ie)) * s.q_wb * exp_so3(&inc.phi);
    NavState { t: imu.t, p_wb: p, q_wb: q, v_wb: v, bg: s.bg, ba: s.ba }
}

/// The running INS: a state and the last sample it consumed.
#[derive(Clone, Debug)]
pub struct Ins {
    pub earth: EarthModel,
    pub state: NavState,
    pub prev: Option<ImuSample>,
}

impl Ins {
    pub fn new(earth: EarthModel, state: NavState) -> Self {
        Self { earth, state, prev: None }
    }

    pub fn propagate(&mut self, imu: &ImuSample) -> NavState {
        self.state = mechanize(&self.earth, &self.state, self.prev.as_ref(), imu);
        self.prev = Some(*imu);
        self.state
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geo::Geodetic;

    /// Noise-free stationary IMU at latitude 30 deg for one hour: the INS must stay within 1 m.
    /// Without the Earth-rotation compensation the same data drifts by kilometres; both are printed.
    #[test]
    fn stationary_hour_at_30_degrees() {
        let frame = LocalFrame::new(Geodetic::from_degrees(30.0, 114.0, 30.0));
        let q_wb = Quat::from_euler_angles(0.02, -0.01, 1.0);
        let g = frame.gravity(&Vec3::zeros());
        let dt = 0.005;
        // Stationary in the Earth-fixed frame: the gyro reads the Earth rate, the accelerometers -g.
        let imu = |t: f64| ImuSample::new(t, dt, q_wb.inverse() * frame.earth_rate() * dt, q_wb.inverse() * (-g) * dt);
        let start = NavState { t: 0.0, p_wb: Vec3::zeros(), q_wb, v_wb: Vec3::zeros(), bg: Vec3::zeros(), ba: Vec3::zeros() };
        let mut drift = [0.0; 2];
        for (i, with_earth_rate) in [true, false].into_iter().enumerate() {
            let mut ins = Ins::new(EarthModel::new(frame.clone(), with_earth_rate), start);
            let n = (3600.0 / dt) as usize;
            for k in 1..=n {
                ins.propagate(&imu(k as f64 * dt));
            }
            drift[i] = ins.state.p_wb.norm();
        }
        println!("stationary 1 h at lat 30 deg: drift {:.3e} m with Earth rotation, {:.1} m without", drift[0], drift[1]);
        assert!(drift[0] < 1.0, "drift {} m", drift[0]);
        assert!(drift[1] > 100.0 * drift[0].max(1e-3));
    }
}
