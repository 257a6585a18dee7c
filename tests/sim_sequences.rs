//! `icgvins sim` end to end: the same seed gives the same bag byte for byte, message counts follow the
//! rates, Debian's rosbag reads it, and GNSS/INS on it tracks the exact truth.
mod common;

use common::{bin, data_file, out_dir};
use std::path::Path;
use std::process::Command;

fn sim(args: &[&str], out: &std::path::Path) -> std::process::Output {
    Command::new(bin()).arg("sim").args(args).arg("--out").arg(out).output().unwrap()
}

#[test]
fn robot_sequence_is_deterministic_and_gins_tracks_its_truth() {
    // Images included, a short run twice: the same seed gives the same bytes.
    let (a, b) = (out_dir("sim_robot_a"), out_dir("sim_robot_b"));
    for d in [&a, &b] {
        let o = Command::new(bin())
            .args(["sim", "--scenario", "robot", "--duration", "2", "--seed", "5", "--out"])
            .arg(d)
            .env("ICGVINS_DATA", common::data_dir())
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    assert_eq!(std::fs::read(a.join("sequence.bag")).unwrap(), std::fs::read(b.join("sequence.bag")).unwrap(), "same seed, same bag");
    // GNSS/INS over 90 s needs no images.
    let a = out_dir("sim_robot_gins");
    let o = sim(&["--scenario", "robot", "--duration", "90", "--seed", "5", "--no-camera"], &a);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (msgs, _) = icgvins::io::bag::BagReader::read(&a.join("sequence.bag"), &[]).unwrap();
    let imu = msgs.iter().filter(|m| m.topic == "/imu0").count();
    let gnss = msgs.iter().filter(|m| m.topic == "/gnss0").count();
    // 200 Hz for 90 s; 1 Hz RTK outside nothing (the corridor starts at 100 s).
    assert_eq!(imu, 90 * 200 + 1);
    assert!((90..=91).contains(&gnss), "{gnss} fixes");
    let run = a.join("run");
    let o = Command::new(bin())
        .args(["run", "--mode", "gins", "--config"])
        .arg(a.join("config.yaml"))
        .arg("--bag")
        .arg(a.join("sequence.bag"))
        .arg("--out")
        .arg(&run)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let gt = icgvins::io::read_trajectory(&a.join("groundtruth.tum")).unwrap();
    let est = icgvins::io::read_trajectory(&run.join("trajectory.tum")).unwrap();
    let m = icgvins::eval::evaluate(&gt, &est, icgvins::eval::Alignment::None).unwrap();
    println!("sim robot 90 s, GINS without alignment: ATE {:.3} m, ARE {:.3} deg", m.ate_m, m.are_deg);
    // RTK at 2 cm / 4 cm in the truth's own world frame: decimetre-free.
    assert!(m.ate_m < 0.1, "ATE {} m", m.ate_m);
    assert!(m.are_deg < 1.0, "ARE {} deg", m.are_deg);
}

#[test]
fn unknown_scenarios_and_bad_specs_are_one_line_errors() {
    let out = out_dir("sim_errors");
    let o = sim(&["--scenario", "moon"], &out);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && e.contains("moon") && e.trim().lines().count() == 1, "{e}");
    let spec = out.join("bad.yaml");
    std::fs::write(&spec, "imu: adis16465\norigin: [30, 114, 20]\nsegments:\n  - straight: 10\n  - turn: {angle: 90}\n").unwrap();
    let o = sim(&["--spec", spec.to_str().unwrap()], &out);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && e.contains("radius") && e.trim().lines().count() == 1, "{e}");
}

#[test]
fn euroc_scenario_follows_the_real_track() {
    let Some(truth) = data_file("euroc_v101/groundtruth.tum") else { return };
    let out = out_dir("sim_euroc");
    let o = Command::new(bin())
        .args(["sim", "--scenario", "euroc", "--no-camera", "--out"])
        .arg(&out)
        .env("ICGVINS_DATA", common::data_dir())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let sim = icgvins::io::read_trajectory(&out.join("groundtruth.tum")).unwrap();
    let real = icgvins::io::read_trajectory(&truth).unwrap();
    // Same shape (the clocks differ: compare by index over the same span, both at their own rates).
    let span_sim = sim.last().unwrap().0 - sim[0].0;
    let span_real = real.last().unwrap().0 - real[0].0;
    assert!((span_sim - span_real).abs() < 0.2, "{span_sim} vs {span_real}");
    let len = |t: &[icgvins::io::tum::Pose]| t.windows(2).map(|w| (w[1].1 - w[0].1).norm()).sum::<f64>();
    let (ls, lr) = (len(&sim), len(&real));
    println!("sim euroc: {span_sim:.1} s, path {ls:.2} m (real {lr:.2} m)");
    assert!((ls - lr).abs() < 0.05 * lr, "path length {ls} vs {lr}");
    let (msgs, _) = icgvins::io::bag::BagReader::read(&out.join("sequence.bag"), &[]).unwrap();
    let gnss = msgs.iter().filter(|m| m.topic == "/gnss0").count() as f64;
    assert!((gnss - span_sim * 10.0).abs() < 2.0, "10 Hz GNSS: {gnss}");
}

/// Built-in scenarios at full length, through their repeats and stops: the IMU stream is clean (no
/// sample the sanitizer would reject: no heading flip at a standstill, no step in speed).
#[test]
fn builtin_scenarios_give_clean_imu_streams() {
    use icgvins::anomaly::Anomalies;
    use icgvins::imu::sample::SensorToBody;
    use icgvins::imu::sanitize::ImuSanitizer;
    for name in ["robot", "urban"] {
        let out = out_dir(&format!("sim_clean_{name}"));
        let o = sim(&["--scenario", name, "--duration", "400", "--no-camera"], &out);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let (msgs, _) = icgvins::io::bag::BagReader::read(&out.join("sequence.bag"), &["/imu0"]).unwrap();
        let rate = if name == "robot" { 200.0 } else { 100.0 };
        let mut san = ImuSanitizer::new(SensorToBody(icgvins::geometry::Mat3::identity()), rate);
        let mut an = Anomalies::quiet();
        let mut max_w: f64 = 0.0;
        for m in &msgs {
            let imu = icgvins::io::ros_msgs::Imu::deserialize(&m.data).unwrap();
            max_w = max_w.max(imu.angular_velocity.iter().map(|x| x.abs()).fold(0.0, f64::max));
            san.push(&icgvins::io::ros_convert::imu(&imu), &mut an);
        }
        println!("{name}: {} IMU messages, max rate {max_w:.2} rad/s, anomalies {:?}", msgs.len(), an.by_name());
        assert!(an.by_name().is_empty(), "{name}: {:?}", an.by_name());
        assert!(max_w < 3.0, "{name}: {max_w} rad/s");
    }
}

/// Rendered images: one per camera period, mono8 at the configured resolution, textured (not blank),
/// and the config carries the camera calibration.
#[test]
fn robot_camera_renders_textured_frames() {
    let out = out_dir("sim_camera");
    let o = Command::new(bin())
        .args(["sim", "--scenario", "robot", "--duration", "2", "--out"])
        .arg(&out)
        .env("ICGVINS_DATA", common::data_dir())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (msgs, _) = icgvins::io::bag::BagReader::read(&out.join("sequence.bag"), &["/cam0"]).unwrap();
    assert_eq!(msgs.len(), 41, "20 Hz for 2 s");
    for m in msgs.iter().step_by(10) {
        let img = icgvins::io::ros_msgs::Image::deserialize(&m.data).unwrap();
        assert_eq!((img.width, img.height, img.encoding.as_str(), img.step), (1280, 1024, "mono8", 1280));
        let n = img.data.len() as f64;
        let mean = img.data.iter().map(|&v| v as f64).sum::<f64>() / n;
        let std = (img.data.iter().map(|&v| (v as f64 - mean).powi(2)).sum::<f64>() / n).sqrt();
        assert!(std > 15.0, "a textured scene has contrast: std {std}");
    }
    let cfg = icgvins::config::Config::load(&out.join("config.yaml")).unwrap();
    let cam = cfg.cam0.clone().expect("config.yaml has cam0");
    assert_eq!(cam.resolution, [1280, 1024]);
    // The calibration is a user's, not the truth: off by the scenario's 1-sigma errors per axis
    // (5 mm, 0.1 deg, lever arm 1 cm), so within 4 sigma of it and not on it.
    let truth = icgvins::sim::scenario::Scenario::builtin("robot").unwrap();
    let spec = truth.camera.clone().unwrap();
    let dt = (icgvins::geometry::Vec3::from(cam.t_b_c) - icgvins::geometry::Vec3::from(spec.t_b_c)).abs().max();
    let dq = icgvins::geometry::quat_from_xyzw(&cam.q_b_c).angle_to(&icgvins::geometry::quat_from_xyzw(&spec.q_b_c)).to_degrees();
    let dl = (icgvins::geometry::Vec3::from(cfg.antlever) - icgvins::geometry::Vec3::from(truth.lever_arm)).abs().max();
    // Intrinsics 0.5 px and distortion k1 / k2 5e-4 per coefficient; the tangential terms as simulated.
    let dk = cam.intrinsic.iter().zip(&spec.intrinsic).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    let dd: Vec<f64> = cam.distortion.iter().zip(&spec.distortion).map(|(a, b)| (a - b).abs()).collect();
    println!(
        "config calibration off the truth by {:.1} mm, {dq:.3} deg, lever arm {:.1} mm, intrinsics {dk:.2} px, distortion {dd:?}",
        dt * 1e3,
        dl * 1e3
    );
    assert!(dt > 1e-4 && dt < 0.02 && dq > 1e-3 && dq < 0.7 && dl > 1e-4 && dl < 0.04, "{dt} m {dq} deg {dl} m");
    assert!(
        dk > 1e-3 && dk < 2.0 && dd[0] > 1e-6 && dd[0] < 2e-3 && dd[1] > 1e-6 && dd[1] < 2e-3 && dd[2] == 0.0 && dd[3] == 0.0,
        "{dk} px {dd:?}"
    );
    // The start's bias prior is the IMU's datasheet turn-on spread, not IC-GVINS's 7200 deg/h / 20 mg.
    let imu = icgvins::sim::imu_errors::ImuErrorProfile::named("adis16465").unwrap();
    assert_eq!((cfg.init.gyro_bias_prior, cfg.init.accel_bias_prior), (imu.gb_turn_on, imu.ab_turn_on));
}

/// Every EuRoC truth track drives the simulated ADIS16448 within its +-1000 deg/s, +-18 g, with an
/// IMU stream the sanitizer takes whole (the 200 Hz motion-capture jitter once asked for 2000 deg/s
/// on MH_03), V1_01 no faster than its real recording turns; a motion beyond a profile's range is a
/// one-line error of the spec.
#[test]
fn euroc_tracks_stay_within_the_imu() {
    use icgvins::anomaly::Anomalies;
    use icgvins::imu::sample::SensorToBody;
    use icgvins::imu::sanitize::ImuSanitizer;
    let spec_of = |track: &str, imu: &str| {
        let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("src/sim/scenarios/euroc.yaml")).unwrap();
        text.replace("file: euroc_v101/groundtruth.tum", &format!("file: {track}")).replace("imu: adis16448", imu)
    };
    for track in ["trajectories/euroc_V1_01_easy.txt", "trajectories/euroc_MH_03_medium.txt", "trajectories/euroc_V2_03_difficult.txt"] {
        let Some(_) = data_file(track) else { continue };
        let name = Path::new(track).file_stem().unwrap().to_string_lossy().to_string();
        let out = out_dir(&format!("sim_track_{name}"));
        let spec = out.join("spec.yaml");
        std::fs::write(&spec, spec_of(track, "imu: adis16448")).unwrap();
        let o = sim(&["--spec", spec.to_str().unwrap(), "--no-camera"], &out);
        assert!(o.status.success(), "{name}: {}", String::from_utf8_lossy(&o.stderr));
        let (msgs, _) = icgvins::io::bag::BagReader::read(&out.join("sequence.bag"), &["/imu0"]).unwrap();
        let mut san = ImuSanitizer::new(SensorToBody(icgvins::geometry::Mat3::identity()), 200.0);
        let mut an = Anomalies::quiet();
        let (mut max_w, mut max_f): (f64, f64) = (0.0, 0.0);
        for m in &msgs {
            let imu = icgvins::io::ros_msgs::Imu::deserialize(&m.data).unwrap();
            max_w = max_w.max(imu.angular_velocity.iter().map(|x| x.abs()).fold(0.0, f64::max));
            max_f = max_f.max(imu.linear_acceleration.iter().map(|x| x.abs()).fold(0.0, f64::max));
            san.push(&icgvins::io::ros_convert::imu(&imu), &mut an);
        }
        println!("{name}: {} IMU messages, max rate {:.0} deg/s, max specific force {max_f:.1} m/s^2", msgs.len(), max_w.to_degrees());
        assert!(an.by_name().is_empty(), "{name}: {:?}", an.by_name());
        assert!(max_w.to_degrees() < 1000.0 && max_f < 18.0 * 9.80665, "{name}: {max_w} rad/s, {max_f} m/s^2");
        if name.contains("V1_01") {
            // The real V1_01 recording turns at 48 deg/s at the most (and 16.4 m/s^2 with the
            // airframe's vibration); the track's motion alone must not turn faster (44 deg/s here).
            assert!(max_w.to_degrees() < 48.0, "{name}: {} deg/s", max_w.to_degrees());
        }
        // A unit with a +-20 deg/s range cannot follow a MAV: the spec is refused, on one line.
        let narrow = "imu:\n  arw: 0.58\n  vrw: 0.12\n  gb_std: 14.5\n  ab_std: 250\n  corr_time_h: 1\n  gb_turn_on: 500\n  ab_turn_on: 5000\n  scale_ppm: 1000\n  range_dps: 20\n  range_g: 18";
        std::fs::write(&spec, spec_of(track, narrow)).unwrap();
        let o = sim(&["--spec", spec.to_str().unwrap(), "--no-camera", "--duration", "60"], &out_dir(&format!("sim_narrow_{name}")));
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && e.contains("deg/s") && e.contains("range") && e.trim().lines().count() == 1, "{e}");
    }
}

/// Ctrl-C during a run: the replay stops at the next sample and every file is complete (whole
/// lines, summary.json saying it was interrupted), with a non-zero exit.
#[test]
fn ctrl_c_finishes_the_outputs() {
    let out = out_dir("sim_ctrl_c");
    let o = sim(&["--scenario", "robot", "--duration", "40", "--no-camera", "--seed", "2"], &out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let run = out.join("run");
    let child = Command::new(bin())
        .args(["run", "--mode", "gins", "--realtime", "--config"])
        .arg(out.join("config.yaml"))
        .arg("--bag")
        .arg(out.join("sequence.bag"))
        .arg("--out")
        .arg(&run)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // At the data's pace: 20 s is past the initialization (at 12 s), well before the end (40 s).
    std::thread::sleep(std::time::Duration::from_secs(20));
    let kill = Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(kill.success());
    let started = std::time::Instant::now();
    let o = child.wait_with_output().unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && e.contains("interrupted"), "{e}");
    assert!(started.elapsed().as_secs_f64() < 10.0, "the stop took {:?}", started.elapsed());
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["interrupted"], true, "{s}");
    assert!(s["anomalies"].get("gnss_after_imu_end").is_none(), "{s}");
    for (f, fields) in [("trajectory.tum", 8), ("keyframes.tum", 8), ("imu_err.txt", 7)] {
        let text = std::fs::read_to_string(run.join(f)).unwrap();
        assert!(text.ends_with('\n'), "{f}: the last line is cut");
        let rows: Vec<&str> = text.lines().filter(|l| !l.starts_with('#')).collect();
        assert!(rows.len() > 3, "{f}: {} rows", rows.len());
        assert!(rows.iter().all(|l| l.split_whitespace().count() == fields), "{f}: a cut row");
    }
    let n = std::fs::read_to_string(run.join("trajectory.tum")).unwrap().lines().count();
    // 28 s of output (from 12 s to 40 s) at 200 Hz would be 5600 poses: it stopped mid-way.
    assert!(n < 4000, "{n} poses");
}
