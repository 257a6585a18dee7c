use icgvins::anomaly::Anomalies;
use icgvins::geo::{Geodetic, LocalFrame};
use icgvins::geometry::*;
use icgvins::imu::ins::{EarthModel, Ins, NavState};
use icgvins::imu::sample::SensorToBody;
use icgvins::imu::sanitize::ImuSanitizer;
use std::path::Path;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let t_start: f64 = args[1].parse().unwrap();
    let dur: f64 = args[2].parse().unwrap();
    let d = Path::new("../shared/data/euroc_v101");
    let mut an = Anomalies::default();
    let raw = icgvins::io::euroc::read_imu(&d.join("mav0/imu0/data.csv"), &mut an).unwrap();
    let text = std::fs::read_to_string(d.join("groundtruth.csv")).unwrap();
    let gt: Vec<Vec<f64>> = text.lines().skip(1).map(|l| l.split(',').map(|x| x.parse::<f64>().unwrap()).collect()).collect();
    let t0 = raw[0].t();
    let r_ne = Mat3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -1.0);
    let q_ne = Quat::from_matrix(&r_ne);
    let row = |t: f64| gt.iter().min_by(|a, b| ((a[0] * 1e-9 - t).abs()).total_cmp(&(b[0] * 1e-9 - t).abs())).unwrap().clone();
    let g0 = row(t0 + t_start);
    let q = q_ne * Quat::from_quaternion(nalgebra::Quaternion::new(g0[4], g0[5], g0[6], g0[7]));
    let frame = LocalFrame::new(Geodetic::from_degrees(47.376887, 8.548024, 450.0));
    let p0 = r_ne * Vec3::new(g0[1], g0[2], g0[3]);
    let st = NavState { t: g0[0] * 1e-9, p_wb: p0, q_wb: q, v_wb: r_ne * Vec3::new(g0[8], g0[9], g0[10]), bg: Vec3::new(g0[11], g0[12], g0[13]), ba: Vec3::new(g0[14], g0[15], g0[16]) };
    let mut ins = Ins::new(EarthModel { frame, with_earth_rate: true }, st);
    let mut san = ImuSanitizer::new(SensorToBody(Mat3::identity()), 200.0);
    let mut next = 1.0;
    for r in &raw {
        for s in san.push(r, &mut an) {
            if s.t <= st.t { continue; }
            ins.propagate(&s);
            if s.t - st.t >= next {
                let g = row(s.t);
                let pt = r_ne * Vec3::new(g[1], g[2], g[3]);
                let qt = q_ne * Quat::from_quaternion(nalgebra::Quaternion::new(g[4], g[5], g[6], g[7]));
                println!("{:.1}s pos err {:.3} m vel err {:.3} att err {:.3} deg", s.t - st.t, (ins.state.p_wb - pt).norm(), (ins.state.v_wb - r_ne * Vec3::new(g[8], g[9], g[10])).norm(), qt.angle_to(&ins.state.q_wb).to_degrees());
                next += 1.0;
            }
        }
        if r.t() > st.t + dur { break; }
    }
}
