// INS-generated truth: an arbitrary IMU sequence propagated by the INS gives exact truth states;
// the navigator fed the same IMU and truth GNSS must follow it.
use icgvins::anomaly::Anomalies;
use icgvins::config::Config;
use icgvins::estimator::navigator::{GeodeticFix, Navigator};
use icgvins::geo::{Geodetic, LocalFrame};
use icgvins::geometry::*;
use icgvins::imu::ins::{EarthModel, Ins, NavState};
use icgvins::imu::ImuSample;
fn main() {
    let frame = LocalFrame::new(Geodetic::from_degrees(30.0, 114.0, 20.0));
    let earth = EarthModel { frame: frame.clone(), with_earth_rate: true };
    let q0 = Quat::from_euler_angles(0.0, 0.0, 0.8);
    let s0 = NavState { t: 0.0, p_wb: Vec3::zeros(), q_wb: q0, v_wb: Vec3::zeros(), bg: Vec3::zeros(), ba: Vec3::zeros() };
    let mut truth = Ins::new(earth.clone(), s0);
    let dt = 0.005;
    let mut imu = Vec::new();
    let mut states = Vec::new();
    for k in 1..=(60.0 / dt) as usize {
        let t = k as f64 * dt;
        // Stationary 5 s, then accelerate forward with some turning.
        let (w_b, a_b) = if t < 5.0 { (Vec3::zeros(), Vec3::zeros()) } else { (Vec3::new(0.0, 0.0, 0.1 * (0.3 * t).sin()), Vec3::new(0.5 * (0.2 * t).cos(), 0.1 * (0.5*t).sin(), 0.0)) };
        // Body-frame kinematic input -> sensor reading: w_ib = w_wb + R_bw w_ie, f = a - g + 2 w x v (approx)
        let st = truth.state;
        let w_ib = w_b + st.q_wb.inverse() * earth.earth_rate();
        let g = earth.gravity(&st.p_wb);
        let f = a_b - st.q_wb.inverse() * g + st.q_wb.inverse() * (2.0 * earth.earth_rate().cross(&st.v_wb));
        let s = ImuSample { t, dt, dtheta: w_ib * dt, dvel: f * dt };
        truth.propagate(&s);
        imu.push(s);
        states.push(truth.state);
    }
    let yaml = std::fs::read_to_string(std::env::args().nth(1).unwrap()).unwrap();
    let cfg = Config::from_yaml(&yaml).unwrap();
    let mut nav = Navigator::new(&cfg, Anomalies::default());
    let mut gi = 0.1;
    let mut max_err: f64 = 0.0;
    for (s, st) in imu.iter().zip(&states) {
        while gi <= s.t + 1e-9 {
            // truth position at gi: nearest state (GNSS at sample times)
            let idx = ((gi / dt).round() as usize).saturating_sub(1);
            let p = states[idx].p_wb;
            nav.feed_gnss(&GeodeticFix { t: states[idx].t, pos: frame.to_geodetic(&p), std_ned: Vec3::repeat(0.02) });
            gi += 0.1;
        }
        nav.feed_imu(s);
        for e in nav.realtime.drain(..) {
            let err = (e.p_wb - st.p_wb).norm();
            max_err = max_err.max(err);
            if ((e.t * 200.0).round() as i64) % 1000 == 0 { println!("t={:.1} err {:.4} m att {:.4} deg v_err {:.4} bg {:?} ba {:?} yawdiff {:.3}", e.t, err, e.q_wb.angle_to(&st.q_wb).to_degrees(), (e.v_wb - st.v_wb).norm(), e.bg.as_slice(), e.ba.as_slice(), (euler_zyx(&e.q_wb).z - euler_zyx(&st.q_wb).z).to_degrees()); }
        }
    }
    println!("max err {max_err}");
}
