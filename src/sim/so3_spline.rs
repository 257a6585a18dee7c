//! Uniform cumulative cubic B-spline on SO(3): `R(u) = R_i Exp(b1 W1) Exp(b2 W2) Exp(b3 W3)` with
//! `Wj = Log(R_{i+j-1}^-1 R_{i+j})` and the cumulative basis of the position spline, so attitude is
//! C2 like the position and the angular rate is continuous.
use crate::geometry::{exp_so3, log_so3, Quat};

#[derive(Clone, Debug)]
pub struct So3Spline {
    t0: f64,
    dt: f64,
    ctrl: Vec<Quat>,
}

impl So3Spline {
    pub fn new(t0: f64, dt: f64, ctrl: Vec<Quat>) -> Option<Self> {
        (ctrl.len() >= 4 && dt > 0.0).then_some(Self { t0, dt, ctrl })
    }

    pub fn eval(&self, t: f64) -> Quat {
        let s = ((t - self.t0) / self.dt).clamp(0.0, (self.ctrl.len() - 3) as f64);
        let i = (s.floor() as usize).min(self.ctrl.len() - 4);
        let u = s - i as f64;
        let (u2, u3) = (u * u, u * u * u);
        let b = [(5.0 + 3.0 * u - 3.0 * u2 + u3) / 6.0, (1.0 + 3.0 * u + 3.0 * u2 - 2.0 * u3) / 6.0, u3 / 6.0];
        let mut q = self.ctrl[i];
        for j in 1..4 {
            let w = log_so3(&(self.ctrl[i + j - 1].inverse() * self.ctrl[i + j]));
            q *= exp_so3(&(w * b[j - 1]));
        }
        q
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Vec3;

    #[test]
    fn constant_rotation_rate_is_reproduced_and_the_curve_is_smooth() {
        let w = Vec3::new(0.1, -0.3, 0.5);
        let ctrl: Vec<Quat> = (0..12).map(|k| exp_so3(&(w * k as f64 * 0.1))).collect();
        let s = So3Spline::new(0.0, 0.1, ctrl).unwrap();
        // A constant-rate rotation is a geodesic: the spline follows it (shifted by one knot).
        let q = s.eval(0.55);
        let expect = exp_so3(&(w * 0.65));
        assert!(q.angle_to(&expect) < 1e-9, "{}", q.angle_to(&expect));
        let h = 1e-4;
        let rate = log_so3(&(s.eval(0.3 - h).inverse() * s.eval(0.3 + h))) / (2.0 * h);
        assert!((rate - w).norm() < 1e-6);
    }
}
