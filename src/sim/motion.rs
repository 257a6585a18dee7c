//! Motion of a simulated body: pose, velocity, acceleration and angular rate in the world frame.
use super::so3_spline::So3Spline;
use super::spline::CubicBSpline;
use crate::geometry::{log_so3, Quat, Vec3};

pub trait Motion {
    /// The position spline; the motion is defined over its span.
    fn path(&self) -> &CubicBSpline;
    fn start(&self) -> f64 {
        self.path().start()
    }
    fn end(&self) -> f64 {
        self.path().end()
    }
    /// `p_wb`, `v_wb`, `a_wb` (world), `q_wb`.
    fn state(&self, t: f64) -> (Vec3, Vec3, Vec3, Quat);
    /// `w_wb` in the body frame, by a central difference of the attitude (O(h^2)).
    fn body_rate(&self, t: f64) -> Vec3 {
        let h = 1e-4;
        // Keep both points inside the motion's span: past its ends the splines are clamped.
        let t = t.clamp(self.start() + h, self.end() - h);
        let (_, _, _, qm) = self.state(t - h);
        let (_, _, _, qp) = self.state(t + h);
        // Log(q_m^-1 q_p) is the rotation over 2h, in the body frame at t to second order.
        log_so3(&(qm.inverse() * qp)) / (2.0 * h)
    }
}

/// A land vehicle on a C2 path: body x forward along the velocity, y right, z down (FRD), heading and
/// pitch following the velocity, no roll. Heading and pitch are a C2 spline of their own through the
/// path's knots, held while the vehicle is (nearly) at rest, where the velocity has no direction.
pub struct LandVehicle {
    pub path: CubicBSpline,
    /// Unwrapped yaw (x) and pitch (y), rad.
    attitude: CubicBSpline,
}

/// Below this speed (m/s) the heading is held.
const HOLD_SPEED: f64 = 0.2;

impl LandVehicle {
    /// `rest_heading` (rad) is the heading before the vehicle first moves.
    pub fn new(path: CubicBSpline, rest_heading: f64) -> Self {
        let (t0, dt) = (path.start(), path.knot_spacing());
        let n = path.len();
        let mut yaw = rest_heading;
        let mut pitch = 0.0;
        let mut ctrl = Vec::with_capacity(n);
        for k in 0..n {
            // The control point k mostly shapes the curve around knot k - 1.
            let t = t0 + (k as f64 - 1.0) * dt;
            let (_, v, _) = path.eval(t);
            if v.norm() > HOLD_SPEED {
                let y = v.y.atan2(v.x);
                // Unwrap: stay continuous across +-pi.
                yaw += (y - yaw + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
                pitch = (-v.z).atan2(v.xy().norm());
            }
            ctrl.push(Vec3::new(yaw, pitch, 0.0));
        }
        let attitude = CubicBSpline::new(t0, dt, ctrl).expect("same knots as the path");
        Self { path, attitude }
    }
}

impl Motion for LandVehicle {
    fn path(&self) -> &CubicBSpline {
        &self.path
    }
    fn state(&self, t: f64) -> (Vec3, Vec3, Vec3, Quat) {
        let (p, v, a) = self.path.eval(t);
        let (ang, _, _) = self.attitude.eval(t);
        (p, v, a, Quat::from_euler_angles(0.0, ang.y, ang.x))
    }
}

/// A free-moving body (MAV, handheld rig) whose attitude is its own C2 spline.
pub struct FreeBody {
    pub path: CubicBSpline,
    pub attitude: So3Spline,
}

impl Motion for FreeBody {
    fn path(&self) -> &CubicBSpline {
        &self.path
    }
    fn state(&self, t: f64) -> (Vec3, Vec3, Vec3, Quat) {
        let (p, v, a) = self.path.eval(t);
        (p, v, a, self.attitude.eval(t))
    }
}
