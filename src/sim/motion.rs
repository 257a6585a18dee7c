//! Motion of a simulated body: pose, velocity, acceleration and angular rate in the world frame.
use super::so3_spline::So3Spline;
use super::spline::CubicBSpline;
use crate::geometry::{log_so3, Quat, Vec3};

pub trait Motion {
    fn start(&self) -> f64;
    fn end(&self) -> f64;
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
/// pitch following the velocity, no roll. At rest it keeps `rest_heading` (rad), which should be the
/// direction it starts off in.
pub struct LandVehicle {
    pub path: CubicBSpline,
    pub rest_heading: f64,
}

impl LandVehicle {
    fn attitude(&self, v: &Vec3) -> Quat {
        if v.norm() < 1e-9 {
            return Quat::from_euler_angles(0.0, 0.0, self.rest_heading);
        }
        let yaw = v.y.atan2(v.x);
        let pitch = (-v.z).atan2(v.xy().norm());
        Quat::from_euler_angles(0.0, pitch, yaw)
    }
}

impl Motion for LandVehicle {
    fn start(&self) -> f64 {
        self.path.start()
    }
    fn end(&self) -> f64 {
        self.path.end()
    }
    fn state(&self, t: f64) -> (Vec3, Vec3, Vec3, Quat) {
        let (p, v, a) = self.path.eval(t);
        (p, v, a, self.attitude(&v))
    }
}

/// A free-moving body (MAV, handheld rig) whose attitude is its own C2 spline.
pub struct FreeBody {
    pub path: CubicBSpline,
    pub attitude: So3Spline,
}

impl Motion for FreeBody {
    fn start(&self) -> f64 {
        self.path.start()
    }
    fn end(&self) -> f64 {
        self.path.end()
    }
    fn state(&self, t: f64) -> (Vec3, Vec3, Vec3, Quat) {
        let (p, v, a) = self.path.eval(t);
        (p, v, a, self.attitude.eval(t))
    }
}
