//! GNSS/INS on a simulated land vehicle with an industrial MEMS IMU (ADIS16465 profile: noise, bias
//! instability, turn-on biases, scale factors) and 1 Hz RTK (2 cm / 4 cm, correlated multipath, a
//! 30 s outage): initialization from rest by the GNSS velocity, accuracy against exact truth, and
//! the estimated biases against the simulated ones.
use icgvins::anomaly::Anomalies;
use icgvins::config::{Config, Mode};
use icgvins::estimator::navigator::Navigator;
use icgvins::estimator::output::NavEvent;
use icgvins::geo::{Geodetic, LocalFrame};
use icgvins::geometry::Vec3;
use icgvins::imu::ins::EarthModel;
use icgvins::sim::gnss_model::{GnssModel, Zone, ZoneKind};
use icgvins::sim::imu_errors::{ImuCorruptor, ImuErrorProfile};
use icgvins::sim::imu_synth::increments;
use icgvins::sim::motion::{LandVehicle, Motion};
use icgvins::sim::spline::CubicBSpline;

#[test]
fn vehicle_with_adis16465_and_rtk() {
    // 10 s at rest, then 10 m/s with turns, for 180 s.
    let mut ctrl = vec![Vec3::zeros(); 12];
    let (mut p, mut heading, mut speed) = (Vec3::zeros(), 0.4f64, 0.0f64);
    for k in 0..180 {
        speed = (speed + 1.0).min(10.0);
        heading += 0.25 * ((k as f64) * 0.05).sin();
        p += Vec3::new(heading.cos(), heading.sin(), 0.0) * speed;
        ctrl.push(p);
    }
    let motion = LandVehicle::new(CubicBSpline::new(0.0, 1.0, ctrl).unwrap(), 0.4);
    let frame = LocalFrame::new(Geodetic::from_degrees(30.53, 114.35, 25.0));
    let earth = EarthModel::new(frame.clone(), true);
    let lever = Vec3::new(-0.073, 0.302, 0.087);
    let clean = increments(&motion, &earth, 200.0);
    let mut imu = ImuCorruptor::new(ImuErrorProfile::named("adis16465").unwrap(), 11);
    let model = GnssModel {
        zones: vec![Zone { time: Some([120.0, 150.0]), region: None, kind: ZoneKind::Outage, offset_m: 0.0 }],
        ..GnssModel::default()
    };
    let fixes = model.generate(&motion, &frame, &lever, 12);
    let yaml = "imudatarate: 200\nantlever: [-0.073, 0.302, 0.087]\norigin: [30.53, 114.35, 25.0]\n\
        imumodel: {arw: 0.1, vrw: 0.1, gbstd: 25, abstd: 2000, corrtime: 1}\noptimize_windows_size: 10\n";
    let cfg = Config::from_yaml(yaml).unwrap();
    let mut nav = Navigator::new(cfg.estimator_options(Mode::Gins, false).unwrap(), Anomalies::quiet());
    let mut fi = 0;
    let (mut sum2, mut n, mut max_out, mut max_att) = (0.0, 0.0, 0.0f64, 0.0f64);
    let mut last_bias = (Vec3::zeros(), Vec3::zeros());
    for s in &clean {
        while fi < fixes.len() && fixes[fi].0.t <= s.t + 1e-9 {
            nav.feed_gnss(&fixes[fi].0);
            fi += 1;
        }
        let m = imu.corrupt(s);
        nav.feed_imu(&m);
        let states: Vec<_> = nav.drain_events().filter_map(|e| if let NavEvent::State(s) = e { Some(s) } else { None }).collect();
        for e in states {
            let (pt, _, _, qt) = motion.state(e.t);
            let err = (e.p_wb - pt).norm();
            let t = e.t - motion.start();
            if (120.0..150.0).contains(&t) {
                max_out = max_out.max(err);
            } else if t > 30.0 {
                sum2 += err * err;
                n += 1.0;
                max_att = max_att.max(e.q_wb.angle_to(&qt).to_degrees());
            }
            last_bias = (e.bg, e.ba);
        }
    }
    println!("anomalies {:?} gnss used {} of {}", nav.anomalies().by_name(), nav.stats().gnss_used, fixes.len());
    assert!(nav.initialized(), "{}", nav.init_status());
    let rms = (sum2 / n).sqrt();
    let (bg_true, ba_true) = imu.biases();
    let dbg = (last_bias.0 - bg_true).norm().to_degrees() * 3600.0;
    let dba = (last_bias.1 - ba_true).norm() * 1e5;
    println!("sim vehicle: RMS {rms:.3} m with GNSS, max {max_out:.2} m in the 30 s outage, max attitude error {max_att:.3} deg; bias errors gyro {dbg:.1} deg/h, accel {dba:.0} mGal (true {:.1} deg/h, {:.0} mGal)", bg_true.norm().to_degrees() * 3600.0, ba_true.norm() * 1e5);
    // No worse than the fixes themselves (3D std 4.9 cm), with a 20 % margin for a 170 s run.
    assert!(rms < 0.059, "RMS {rms} m");
    // Every fix outside the outage is used, including those that coincide with timeout nodes.
    let after_init = fixes.iter().filter(|(f, _)| f.t > nav.stats().init_done_t.unwrap()).count();
    assert!(nav.stats().gnss_used > after_init, "{} fixes used, {after_init} came after the initialization", nav.stats().gnss_used);
    assert!(max_out < 5.0, "outage drift {max_out} m");
    assert!(max_att < 0.5, "attitude {max_att} deg");
}
