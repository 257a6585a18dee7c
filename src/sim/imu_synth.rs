//! Error-free IMU increments of a motion, consistent with the INS model of `imu::ins`: the gyro
//! measures w_ib = w_wb + R_bw w_ie and the accelerometers f = R_bw (a - g(p) + 2 w_ie x v), both
//! integrated over each interval in the body frame (Gauss-Legendre, 4 points on each of 4 sub-intervals)
//! as a real sensor integrates them.
use super::motion::Motion;
use crate::imu::ins::EarthModel;
use crate::imu::ImuSample;

const GL_X: [f64; 4] = [-0.861_136_311_594_052_6, -0.339_981_043_584_856_3, 0.339_981_043_584_856_3, 0.861_136_311_594_052_6];
const GL_W: [f64; 4] = [0.347_854_845_137_453_9, 0.652_145_154_862_546_1, 0.652_145_154_862_546_1, 0.347_854_845_137_453_9];
const SUB: usize = 4;

pub fn increments(motion: &dyn Motion, earth: &EarthModel, rate_hz: f64) -> Vec<ImuSample> {
    let dt = 1.0 / rate_hz;
    let n = ((motion.end() - motion.start()) / dt).floor() as usize;
    let w_ie = earth.earth_rate();
    (1..=n)
        .map(|k| {
            let t1 = motion.start() + k as f64 * dt;
            let t0 = t1 - dt;
            let (mut dth, mut dv) = (crate::geometry::Vec3::zeros(), crate::geometry::Vec3::zeros());
            let h = dt / SUB as f64;
            for s in 0..SUB {
                let mid = t0 + (s as f64 + 0.5) * h;
                for (x, w) in GL_X.iter().zip(GL_W) {
                    let t = mid + 0.5 * h * x;
                    let (p, v, a, q) = motion.state(t);
                    let q_bw = q.inverse();
                    let w_ib = motion.body_rate(t) + q_bw * w_ie;
                    let f = q_bw * (a - earth.gravity(&p) + 2.0 * w_ie.cross(&v));
                    dth += w_ib * (0.5 * h * w);
                    dv += f * (0.5 * h * w);
                }
            }
            ImuSample::new(t1, dt, dth, dv)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geo::{Geodetic, LocalFrame};
    use crate::geometry::Vec3;
    use crate::imu::ins::{Ins, NavState};
    use crate::sim::spline::CubicBSpline;

    /// 60 s of the built-in `urban` scenario (15 m/s, stops, turns, a slope) synthesised without
    /// noise and mechanized by the INS: within 1 cm and 0.01 deg of the truth.
    #[test]
    fn ins_reproduces_an_error_free_urban_segment() {
        let scenario = crate::sim::scenario::Scenario::builtin("urban").unwrap();
        let motion = scenario.motion(Some(120.0)).unwrap();
        let earth = EarthModel::new(LocalFrame::new(Geodetic::from_degrees(37.5, 127.0, 40.0)), true);
        let imu = increments(motion.as_ref(), &earth, 100.0);
        // From 50 s to 110 s: up to 15 m/s, a 90 deg turn, a 4 % slope.
        let t0 = motion.start() + 50.0;
        let (p0, v0, _, q0) = motion.state(t0);
        let mut ins = Ins::new(earth, NavState { t: t0, p_wb: p0, q_wb: q0, v_wb: v0, bg: Vec3::zeros(), ba: Vec3::zeros() });
        let (mut max_p, mut max_att, mut top_speed) = (0.0f64, 0.0f64, 0.0f64);
        for s in imu.iter().filter(|s| s.t > t0 + 1e-9).take_while(|s| s.t <= t0 + 60.0) {
            let st = ins.propagate(s);
            let (p, v, _, q) = motion.state(s.t);
            max_p = max_p.max((st.p_wb - p).norm());
            max_att = max_att.max(st.q_wb.angle_to(&q).to_degrees());
            top_speed = top_speed.max(v.norm());
        }
        println!("error-free urban, 60 s up to {top_speed:.1} m/s: INS within {max_p:.2e} m and {max_att:.2e} deg");
        assert!(top_speed > 14.0);
        assert!(max_p <= 0.01 && max_att <= 0.01, "{max_p} m, {max_att} deg");
    }

    /// A free-moving body tumbling through 3D (MAV-like): the same consistency.
    #[test]
    fn ins_reproduces_an_error_free_free_body() {
        use crate::geometry::{exp_so3, Quat};
        use crate::sim::motion::FreeBody;
        use crate::sim::so3_spline::So3Spline;
        let n = 70;
        let pos: Vec<Vec3> = (0..n)
            .map(|k| {
                let t = k as f64 * 0.5;
                Vec3::new(3.0 * (0.3 * t).sin(), 2.0 * (0.2 * t).cos(), 0.5 * (0.5 * t).sin())
            })
            .collect();
        let att: Vec<Quat> = (0..n)
            .map(|k| {
                let t = k as f64 * 0.5;
                exp_so3(&Vec3::new(0.3 * (0.4 * t).sin(), 0.2 * (0.3 * t).cos(), 0.1 * t))
            })
            .collect();
        let motion = FreeBody { path: CubicBSpline::new(0.0, 0.5, pos).unwrap(), attitude: So3Spline::new(0.0, 0.5, att).unwrap() };
        let earth = EarthModel::new(LocalFrame::new(Geodetic::from_degrees(47.4, 8.5, 450.0)), true);
        let imu = increments(&motion, &earth, 200.0);
        let (p0, v0, _, q0) = motion.state(motion.start());
        let mut ins = Ins::new(earth, NavState { t: motion.start(), p_wb: p0, q_wb: q0, v_wb: v0, bg: Vec3::zeros(), ba: Vec3::zeros() });
        let (mut max_p, mut max_att) = (0.0f64, 0.0f64);
        for s in &imu {
            let st = ins.propagate(s);
            let (p, _, _, q) = motion.state(s.t);
            max_p = max_p.max((st.p_wb - p).norm());
            max_att = max_att.max(st.q_wb.angle_to(&q).to_degrees());
        }
        println!("error-free free body, {:.0} s: INS within {max_p:.2e} m and {max_att:.2e} deg", motion.end() - motion.start());
        assert!(max_p <= 0.01 && max_att <= 0.01, "{max_p} m, {max_att} deg");
    }
}
