//! Uniform cubic B-spline of 3-vectors: C2, so a trajectory built on it has continuous acceleration,
//! hence continuous specific force and (for a vehicle whose heading follows its velocity) continuous
//! angular rate.
use crate::geometry::Vec3;

#[derive(Clone, Debug)]
pub struct CubicBSpline {
    t0: f64,
    dt: f64,
    ctrl: Vec<Vec3>,
}

impl CubicBSpline {
    /// Control points spaced `dt` apart; the curve is defined on `[t0, t0 + (n - 3) dt]`.
    pub fn new(t0: f64, dt: f64, ctrl: Vec<Vec3>) -> Option<Self> {
        (ctrl.len() >= 4 && dt > 0.0).then_some(Self { t0, dt, ctrl })
    }

    pub fn start(&self) -> f64 {
        self.t0
    }

    pub fn knot_spacing(&self) -> f64 {
        self.dt
    }

    /// Number of control points.
    pub fn len(&self) -> usize {
        self.ctrl.len()
    }

    pub fn is_empty(&self) -> bool {
        self.ctrl.is_empty()
    }

    pub fn end(&self) -> f64 {
        self.t0 + (self.ctrl.len() - 3) as f64 * self.dt
    }

    /// Value and first two time derivatives at `t` (clamped to the defined range).
    pub fn eval(&self, t: f64) -> (Vec3, Vec3, Vec3) {
        let s = ((t - self.t0) / self.dt).clamp(0.0, (self.ctrl.len() - 3) as f64);
        let i = (s.floor() as usize).min(self.ctrl.len() - 4);
        let u = s - i as f64;
        let (u2, u3) = (u * u, u * u * u);
        // Basis functions of the uniform cubic B-spline and their derivatives in u.
        let b = [(1.0 - u).powi(3) / 6.0, (3.0 * u3 - 6.0 * u2 + 4.0) / 6.0, (-3.0 * u3 + 3.0 * u2 + 3.0 * u + 1.0) / 6.0, u3 / 6.0];
        let db = [-(1.0 - u).powi(2) / 2.0, (3.0 * u2 - 4.0 * u) / 2.0, (-3.0 * u2 + 2.0 * u + 1.0) / 2.0, u2 / 2.0];
        let ddb = [1.0 - u, 3.0 * u - 2.0, -3.0 * u + 1.0, u];
        let (mut p, mut v, mut a) = (Vec3::zeros(), Vec3::zeros(), Vec3::zeros());
        for k in 0..4 {
            let c = self.ctrl[i + k];
            p += c * b[k];
            v += c * db[k];
            a += c * ddb[k];
        }
        (p, v / self.dt, a / (self.dt * self.dt))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivatives_match_differences_and_reproduce_a_line() {
        let ctrl: Vec<Vec3> = (0..10).map(|k| Vec3::new(k as f64, (k as f64 * 0.7).sin(), 0.1 * (k * k) as f64)).collect();
        let s = CubicBSpline::new(0.0, 0.5, ctrl).unwrap();
        let h = 1e-5;
        for &t in &[0.3, 1.1, 2.49, 3.2] {
            let (_, v, a) = s.eval(t);
            let (pm, vm, _) = s.eval(t - h);
            let (pp, vp, _) = s.eval(t + h);
            assert!(((pp - pm) / (2.0 * h) - v).norm() < 1e-6);
            assert!(((vp - vm) / (2.0 * h) - a).norm() < 1e-5);
        }
        // Collinear, evenly spaced control points give uniform motion.
        let line = CubicBSpline::new(0.0, 1.0, (0..6).map(|k| Vec3::new(2.0 * k as f64, 0.0, 0.0)).collect()).unwrap();
        let (_, v, a) = line.eval(1.3);
        assert!((v.x - 2.0).abs() < 1e-12 && a.norm() < 1e-12);
    }
}
