//! The estimator under conditions that break others, on rendered `robot` sequences with exact truth:
//! a 10 s camera blackout and 50 m GNSS jumps claiming a fixed solution's 2 cm; and the `robot-hard`
//! scenario (a 13 mg accelerometer turn-on bias, a slow start the IMU cannot tell from rest, GNSS fixes
//! off the camera's frames). The full-length `robot-hard` figure is in scripts/bench.sh.
mod common;

use common::{bin, data_file, out_dir};
use std::path::Path;
use std::process::Command;

fn sim(spec: &Path, duration: &str, seed: &str, out: &Path) {
    let o = Command::new(bin())
        .args(["sim", "--spec"])
        .arg(spec)
        .args(["--duration", duration, "--seed", seed, "--out"])
        .arg(out)
        .env("ICGVINS_DATA", common::data_dir())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// `icgvins run` in gvins mode on `dir`'s sequence into `dir/run`, with extra environment variables.
fn run_with(dir: &Path, env: &[(&str, &str)]) -> std::process::Output {
    run_live_with(dir, false, env)
}

/// The same, `--realtime` when `live`.
fn run_live_with(dir: &Path, live: bool, env: &[(&str, &str)]) -> std::process::Output {
    Command::new(bin())
        .args(["run", "--mode", "gvins"])
        .args(live.then_some("--realtime"))
        .arg("--config")
        .arg(dir.join("config.yaml"))
        .arg("--bag")
        .arg(dir.join("sequence.bag"))
        .arg("--out")
        .arg(dir.join("run"))
        .envs(env.iter().copied())
        .output()
        .unwrap()
}

fn run(dir: &Path) -> (serde_json::Value, String) {
    let o = run_with(dir, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = serde_json::from_str(&std::fs::read_to_string(dir.join("run/summary.json")).unwrap()).unwrap();
    (s, String::from_utf8_lossy(&o.stderr).into_owned())
}

/// Real-time output against the truth, both in the world frame of the first fix: (t since the start,
/// position error, the error of the step from the previous pose).
fn errors(dir: &Path) -> Vec<(f64, f64, f64)> {
    let gt = icgvins::io::read_trajectory(&dir.join("groundtruth.tum")).unwrap();
    let est = icgvins::io::read_trajectory(&dir.join("run/trajectory.tum")).unwrap();
    let pairs = icgvins::eval::associate(&gt, &est, 0.003);
    let mut out = Vec::new();
    for w in pairs.windows(2) {
        let ((i0, j0), (i1, j1)) = (w[0], w[1]);
        let step = ((est[j1].1 - est[j0].1) - (gt[i1].1 - gt[i0].1)).norm();
        out.push((gt[i1].0 - 1000.0, (est[j1].1 - gt[i1].1).norm(), step));
    }
    out
}

/// The built-in `robot` scenario, 25 s, seed 3, into `dir`.
fn robot_25_s(dir: &Path) {
    let o = Command::new(bin()).args(["sim", "--scenario", "robot", "--duration", "25", "--seed", "3", "--out"]).arg(dir).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

fn robot_spec(edit: impl FnOnce(&mut serde_yaml::Value)) -> serde_yaml::Value {
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("src/sim/scenarios/robot.yaml")).unwrap();
    let mut v: serde_yaml::Value = serde_yaml::from_str(&text).unwrap();
    edit(&mut v);
    v
}

#[test]
fn a_camera_blackout_and_50_m_gnss_jumps_leave_no_mark() {
    if data_file("euroc_v101/mav0/cam0/data").is_none() {
        return;
    }
    let dir = out_dir("robust_blackout_jumps");
    // The lens covered over [25, 35) s; three 1 Hz fixes 50 m off over [45, 48) s, each claiming 2 cm.
    let spec = robot_spec(|v| {
        v["camera"]["blackouts"] = serde_yaml::from_str("[[25, 35]]").unwrap();
        let zones = v["gnss"]["zones"].as_sequence_mut().unwrap();
        zones.push(serde_yaml::from_str("{time: [45, 48], kind: jump, offset_m: 50}").unwrap());
    });
    std::fs::write(dir.join("spec.yaml"), serde_yaml::to_string(&spec).unwrap()).unwrap();
    sim(&dir.join("spec.yaml"), "60", "3", &dir);
    let (s, _) = run(&dir);
    let e = errors(&dir);
    let max_in =
        |a: f64, b: f64, k: usize| e.iter().filter(|x| x.0 >= a && x.0 < b).map(|x| if k == 1 { x.1 } else { x.2 }).fold(0.0, f64::max);
    let rms = (e.iter().map(|x| x.1 * x.1).sum::<f64>() / e.len() as f64).sqrt();
    println!("robot 60 s, blackout [25, 35) s, 50 m jumps [45, 48) s: RMS {rms:.3} m; max error in the blackout {:.3} m, around the jumps {:.3} m; largest step error {:.3} m; anomalies {}", max_in(25.0, 35.0, 1), max_in(44.0, 50.0, 1), max_in(0.0, 61.0, 2), s["anomalies"]);
    // Every black frame is counted and skipped; every jump is seen.
    assert_eq!(s["anomalies"]["image_unusable"].as_u64(), Some(200), "{s}");
    assert_eq!(s["anomalies"]["gnss_jump"].as_u64(), Some(3), "{s}");
    // INS + GNSS carry the blackout; the jumps move nothing. The bounds: this seed's figure plus the
    // spread over seeds 3-7 (RMS 0.044 m, 0.036-0.057; in the blackout 0.070 m, 0.040-0.090; around
    // the jumps 0.074 m, 0.035-0.074; the largest step error 0.068 m, 0.044-0.088).
    assert!(max_in(25.0, 36.0, 1) < 0.12, "error in the blackout {}", max_in(25.0, 36.0, 1));
    assert!(max_in(44.0, 50.0, 1) < 0.10, "error around the jumps {}", max_in(44.0, 50.0, 1));
    assert!(max_in(0.0, 61.0, 2) < 0.11, "a step of the output is {} m off the truth's", max_in(0.0, 61.0, 2));
    assert!(rms < 0.07, "RMS {rms}");
    // Tracking recovers: within a second of the light coming back the front end tracks and the
    // keyframes carry landmarks again.
    let csv = std::fs::read_to_string(dir.join("run/frontend.csv")).unwrap();
    let rows: Vec<Vec<String>> = csv.lines().skip(1).map(|l| l.split(',').map(String::from).collect()).collect();
    let after: Vec<&Vec<String>> =
        rows.iter().filter(|r| r[0].parse::<f64>().map(|t| (1036.0..1040.0).contains(&t)).unwrap_or(false)).collect();
    let tracked = after.iter().map(|r| r[3].parse::<f64>().unwrap()).sum::<f64>() / after.len().max(1) as f64;
    let landmarks = after.iter().filter(|r| r[1] == "keyframe").map(|r| r[6].parse::<u64>().unwrap()).max().unwrap_or(0);
    println!("after the blackout: {tracked:.0} features tracked per frame, keyframes with up to {landmarks} landmarks");
    assert!(after.len() >= 70 && tracked > 50.0 && landmarks > 20, "{} frames, {tracked} tracked, {landmarks} landmarks", after.len());
}

#[test]
fn robot_hard_starts_slowly_with_a_13_mg_bias_and_converges() {
    if data_file("euroc_v101/mav0/cam0/data").is_none() {
        return;
    }
    let dir = out_dir("robust_robot_hard");
    let spec = Path::new(env!("CARGO_MANIFEST_DIR")).join("src/sim/scenarios/robot_hard.yaml");
    sim(&spec, "90", "4", &dir);
    let (s, stderr) = run(&dir);
    let e = errors(&dir);
    let rms = (e.iter().map(|x| x.1 * x.1).sum::<f64>() / e.len() as f64).sqrt();
    // The slow start looks like rest to the IMU (no vibration, no turn): the GNSS shows the motion.
    let init = s["init_time_s"].as_f64().unwrap();
    println!("robot-hard 90 s: initialized after {init:.1} s; RMS {rms:.3} m; GNSS {} of {} used", s["gnss_used"], s["gnss_fixes"]);
    assert!(stderr.contains("the GNSS moved"), "{stderr}");
    // The bounds: this seed's figure plus the spread over seeds 4-8 (initialized after 20.4 s,
    // 20.4-21.4; RMS 0.042 m, 0.033-0.085; bias errors below).
    assert!(init < 23.0, "initialized after {init} s");
    assert!(rms < 0.10, "RMS {rms}");
    // Fixes 0.37 s off the frames: every one from the start of the motion on enters the estimator.
    let fixes = s["gnss_fixes"].as_u64().unwrap() as f64;
    assert!(s["gnss_used"].as_u64().unwrap() as f64 >= fixes - init.ceil(), "{s}");
    // The biases converge to the simulated ones (the 13 mg once the first turn separates it from tilt).
    let truth = icgvins::io::imu_err::read(&dir.join("groundtruth_biases.txt")).unwrap();
    let est = icgvins::io::imu_err::read(&dir.join("run/imu_err.txt")).unwrap();
    let (t, bg, ba) = *est.last().unwrap();
    let (_, tg, ta) = *truth.iter().min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs())).unwrap();
    let mg = 9.80665e-3;
    let dph = std::f64::consts::PI / 180.0 / 3600.0;
    println!(
        "final biases: accel {:.2?} mg (truth {:.2?}), gyro {:.1?} deg/h (truth {:.1?})",
        (ba / mg).as_slice(),
        (ta / mg).as_slice(),
        (bg / dph).as_slice(),
        (tg / dph).as_slice()
    );
    // Largest axis error 0.26 mg, 0.23-0.74 over the seeds (0.74 on seed 8: the accelerometer bound
    // stays 0.5 mg, tighter than the spread allows, as this seed is deterministic); 5.6 deg/h, 4.2-7.7.
    assert!((ba - ta).amax() < 0.5 * mg, "accel bias {ba} vs {ta}");
    assert!((bg - tg).amax() < 9.0 * dph, "gyro bias {bg} vs {tg}");
}

/// One image stamped 1e6 s ahead (a damaged header, written with Debian's rosbag): it is skipped and
/// counted, not waited for, which would hold back every image after it (the camera would stop).
#[test]
fn an_image_stamped_far_ahead_does_not_stop_the_camera() {
    if data_file("euroc_v101/mav0/cam0/data").is_none() || !common::tool_available("rosbag", "help") {
        return;
    }
    let dir = out_dir("robust_image_stamp");
    let o = Command::new(bin())
        .args(["sim", "--scenario", "robot", "--duration", "16", "--seed", "5", "--out"])
        .arg(&dir)
        .env("ICGVINS_DATA", common::data_dir())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let script = "import rosbag, rospy, sys\n\
        src, dst = rosbag.Bag(sys.argv[1]), rosbag.Bag(sys.argv[2], 'w')\n\
        n = 0\n\
        for topic, msg, t in src.read_messages():\n\
        \x20   if topic == '/cam0':\n\
        \x20       n += 1\n\
        \x20       if n == 100: msg.header.stamp = rospy.Time(msg.header.stamp.to_sec() + 1e6)\n\
        \x20   dst.write(topic, msg, t)\n\
        dst.close()\n";
    let damaged = dir.join("damaged.bag");
    let o = Command::new("/usr/bin/python3").arg("-c").arg(script).arg(dir.join("sequence.bag")).arg(&damaged).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = Command::new(bin())
        .args(["run", "--mode", "gvins", "--config"])
        .arg(dir.join("config.yaml"))
        .arg("--bag")
        .arg(&damaged)
        .arg("--out")
        .arg(dir.join("run"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("run/summary.json")).unwrap()).unwrap();
    println!("{}", s["anomalies"]);
    assert_eq!(s["anomalies"]["image_time_jump"].as_u64(), Some(1), "{s}");
    // 321 images: all but the damaged one reach the front end (without the check only the 99 before it).
    assert!(s["frames"].as_u64().unwrap() >= 315, "{s}");
}

/// A front-end thread that panics mid-run (injected at its 150th frame, of 500 in 25 s): the run
/// goes on as GNSS/INS to the end of the data, every output file is complete, summary.json counts the
/// stop and the frames it dropped and says the front end panicked, and the exit is non-zero with one
/// line saying why.
#[test]
fn a_panicked_front_end_leaves_complete_outputs_and_a_failed_exit() {
    let dir = out_dir("robot_frontend_panic");
    robot_25_s(&dir);
    let o = run_with(&dir, &[("ICGVINS_INJECT_FRONTEND_PANIC_AT", "150")]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "a panicked front end must fail the run");
    let last = err.trim().lines().last().unwrap_or("");
    assert!(last.contains("front-end thread panicked") && last.contains("outputs"), "{err}");
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("run/summary.json")).unwrap()).unwrap();
    assert_eq!(s["frontend_panicked"], true, "{s}");
    assert_eq!(s["anomalies"]["frontend_stopped"], 1, "{s}");
    // 500 frames at 20 Hz: 149 tracked, every later one dropped, the 150th (lost with the thread)
    // and those sent before the thread was seen gone included.
    let (frames, dropped) = (s["frames"].as_u64().unwrap_or(0), s["dropped_frames"].as_u64().unwrap_or(0));
    assert_eq!((frames, frames + dropped), (149, 500), "{s}");
    // The INS and GNSS went on: real-time poses to the end of the data, whole lines.
    let est = icgvins::io::read_trajectory(&dir.join("run/trajectory.tum")).unwrap();
    let gt = icgvins::io::read_trajectory(&dir.join("groundtruth.tum")).unwrap();
    let (end_est, end_gt) = (est.last().unwrap().0, gt.last().unwrap().0);
    assert!(end_gt - end_est < 0.01, "the output stopped at {end_est}, the data at {end_gt}");
    let m = icgvins::eval::evaluate(&gt, &est, icgvins::eval::Alignment::None).unwrap();
    println!("front end panicked at frame 150: {} frames, {} dropped; ATE {:.3} m", s["frames"], s["dropped_frames"], m.ate_m);
    // 0.052 m; 0.048-0.065 over seeds 3-6.
    assert!(m.ate_m < 0.07, "the run after the panic lost its way: ATE {} m", m.ate_m);
}

/// Live (`--realtime`), the INS thread never waits for the window optimizer: with the optimizer
/// stalled for 3 s (injected), the IMU-rate output goes on (no pose written more than a fraction of
/// the stall late), the frames that came meanwhile are dropped and counted instead of queued
/// without bound, and the estimate comes back after it.
#[test]
fn a_stalled_optimizer_does_not_stop_the_real_time_output() {
    let dir = out_dir("robot_optimizer_stall");
    robot_25_s(&dir);
    let o = run_live_with(&dir, true, &[("ICGVINS_INJECT_OPTIMIZER_STALL", "100:3")]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    // Every job after the node named here waits out the stall.
    let t_stall: f64 = err
        .split("stalls for 3.0 s at job 100, after the node at t=")
        .nth(1)
        .and_then(|r| r.split_whitespace().next())
        .and_then(|t| t.parse().ok())
        .unwrap_or_else(|| panic!("the stall was not injected: {err}"));
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("run/summary.json")).unwrap()).unwrap();
    let lat = &s["output_latency_ms"];
    let (max, over) = (lat["max"].as_f64().unwrap_or(f64::INFINITY), lat["over_one_period"].as_u64().unwrap_or(u64::MAX));
    let (frames, dropped) = (s["frames"].as_u64().unwrap_or(0), s["dropped_frames"].as_u64().unwrap_or(0));
    // The frames tracked in the stall (its first 2.5 s in data time: the rest may come as it ends;
    // after the node's own frame, which is a few ms of time offset before it).
    let csv = std::fs::read_to_string(dir.join("run/frontend.csv")).unwrap();
    let stall = (t_stall + 0.02)..(t_stall + 2.5);
    let tracked: Vec<(f64, String)> = csv
        .lines()
        .skip(1)
        .filter_map(|l| {
            let mut f = l.split(',');
            Some((f.next()?.parse().ok()?, f.next()?.to_string()))
        })
        .filter(|(t, _)| stall.contains(t))
        .collect();
    let jobs = tracked.iter().filter(|(_, kind)| kind != "tracking").count();
    // 500 frames at 20 Hz from the first at 999.9 s.
    let came = (0..500).map(|k| 999.9 + 0.05 * k as f64).filter(|t| stall.contains(t)).count() as u64;
    let errs = errors(&dir);
    let after = errs.iter().filter(|e| e.0 > 22.0).map(|e| e.1).fold(0.0, f64::max);
    println!("optimizer stalled 3 s after t={t_stall:.3}: output latency max {max:.1} ms, {over} poses over one IMU period; {} of {came} frames in its first 2.5 s tracked ({jobs} for the window), {dropped} dropped in all; error in the last 3 s {after:.3} m", tracked.len());
    // Waiting on the optimizer, the output would have paused for the whole stall.
    assert!(max < 300.0, "a pose was written {max} ms late: the output waited for the optimizer");
    // Every frame is tracked or counted as dropped.
    assert_eq!(frames + dropped, 500, "{s}");
    // Frames go to the front end until FRAME_BACKLOG jobs wait on the optimizer (the one stalled
    // and those queued behind it); the frame at the front end and the one waiting for it then
    // still come in: at most FRAME_BACKLOG + 1 frames for the window (keyframes and observation
    // frames; a fix's job takes a place too), the rest of the stall's frames dropped.
    let bound = icgvins::estimator::navigator::FRAME_BACKLOG + 1;
    assert!(jobs <= bound, "{jobs} frames for the window tracked in the stall (bound {bound}): {tracked:?}");
    assert!(
        dropped >= came.saturating_sub(tracked.len() as u64),
        "{dropped} frames dropped, {came} came in the stall, {} tracked",
        tracked.len()
    );
    assert!(s["anomalies"].get("optimizer_behind").is_none(), "{s}");
    // 0.054 m in a run beside a simulation (live: it varies with the timing).
    assert!(after < 0.08, "the estimate did not come back after the stall: {after} m");
}
