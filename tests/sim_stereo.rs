//! The simulator's stereo pairs (issue 20): the second camera renders the same world at the same
//! instant, so the stereo matcher on a rendered pair, with the true calibration, must find the depth
//! the ray cast gives; a stereo sequence carries /cam1 beside an unchanged /cam0, and its config a
//! `cam1` with a user's calibration error.
use icgvins::frontend::stereo::{match_pair, StereoOptions, StereoRig};
use icgvins::geometry::{quat_from_xyzw, Extrinsic, Vec3};
use icgvins::sim::camera_sim::CameraSim;
use icgvins::sim::scenario::Scenario;
use icgvins::vision::ops::{CellRequest, ImageOps};
use icgvins::vision::{GrayImage, OpenCvOps};
use std::process::Command;

mod common;

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Matched share, epipolar distance (median) and the depth's error against the ray-cast truth as
/// the disparity error it amounts to (`f b |1/d - 1/d_true|`, px: independent of the depth;
/// median, 90th percentile) over the pairs at `times`; and the median relative depth error.
fn match_rendered(name: &str, times: &[f64], opts: &StereoOptions) -> (f64, f64, f64, f64, usize) {
    let fb = |rig: &StereoRig| rig.cam0.fx * rig.baseline_m();
    let s = Scenario::builtin(name).unwrap();
    let motion = s.motion(Some(60.0)).unwrap();
    let spec = s.camera.clone().unwrap();
    let c1 = s.camera1.clone().unwrap();
    let mut cam = CameraSim::new(&s, &spec, motion.as_ref(), 1).unwrap();
    let second = cam.second.as_ref().unwrap();
    let ex = |q: &[f64; 4], t: &[f64; 3]| Extrinsic { q_bc: quat_from_xyzw(q), t_bc: Vec3::from(*t) };
    let rig = StereoRig::new(cam.camera.clone(), &ex(&spec.q_b_c, &spec.t_b_c), second.camera.clone(), &ex(&c1.q_b_c, &c1.t_b_c));
    let ops = OpenCvOps::default();
    let (w, h) = (cam.camera.width as usize, cam.camera.height as usize);
    let cell = CellRequest { x: 0, y: 0, w, h, count: 200 };
    let (mut shares, mut epipolar, mut depth_err, mut disparity_err) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for &t in times {
        let t = motion.start() + t;
        let img0 = GrayImage::new(w, h, cam.image(motion.as_ref(), t)).unwrap();
        let img1 = GrayImage::new(w, h, cam.image1(motion.as_ref(), t).unwrap()).unwrap();
        let (p0, p1) = (ops.prepare(&img0).unwrap(), ops.prepare(&img1).unwrap());
        let corners = ops.detect(&p0, &[cell], &[], 20.0).remove(0);
        let (m, c) = match_pair(&ops, &p0, &p1, &corners, &rig, opts);
        assert_eq!(c.not_tracked + c.backward_failed + c.off_epipolar + c.matched, c.points);
        shares.push(m.len() as f64 / corners.len().max(1) as f64);
        epipolar.extend(m.iter().map(|x| x.epipolar_px));
        for x in &m {
            let (Some(d), Some(r)) = (x.depth0, cam.camera.ray(&corners[x.index])) else { continue };
            let Some(truth) = cam.depth(motion.as_ref(), t, (r.x / r.z, r.y / r.z)) else { continue };
            depth_err.push((d - truth).abs() / truth);
            disparity_err.push(fb(&rig) * (1.0 / d - 1.0 / truth).abs());
        }
    }
    let n = depth_err.len();
    let share = median(&mut shares);
    let epi = median(&mut epipolar);
    let rel50 = median(&mut depth_err);
    let d50 = median(&mut disparity_err);
    let d90 = disparity_err[n * 9 / 10];
    println!(
        "{name}: baseline {:.3} m, median {:.0} % of the corners matched, epipolar median {epi:.3} px, {n} depths: disparity error median {d50:.3} px, p90 {d90:.3} px (depth {:.2} % median)",
        rig.baseline_m(),
        100.0 * share,
        100.0 * rel50
    );
    (share, epi, d50, d90, n)
}

#[test]
fn rendered_pairs_give_the_true_depth() {
    if common::data_file("euroc_v101/mav0/cam0/data").is_none() {
        return;
    }
    // Measured (seed 1, deterministic): robot 88 % matched, epipolar 0.074 px, disparity error
    // median 0.114 px, p90 1.21 px over 677 depths; urban 77 %, 0.114, 0.210, 1.17 over 559; euroc
    // 98 %, 0.038, 0.060, 0.201 over 391. The routes have a tail the room has not (a candidate,
    // not checked: poles' and facades' edges, where the two cameras see different backgrounds). KAIST's 47 cm bar needs a
    // guess near its 9-20 m facades: from the default 5 m the disparity guess is 35-58 px off and
    // only 34 % matched (the front end will guess from the map's depths).
    let default = StereoOptions::default();
    let far = StereoOptions { guess_depth_m: 15.0, ..StereoOptions::default() };
    for (name, times, opts, min_share, max_epi, max_d50, max_d90, min_n) in [
        ("robot-stereo", [14.0, 20.0, 28.0, 52.0], &default, 0.85, 0.08, 0.12, 1.3, 650),
        ("urban-stereo", [14.0, 22.0, 30.0, 45.0], &far, 0.75, 0.12, 0.22, 1.25, 530),
    ] {
        let (share, epi, d50, d90, n) = match_rendered(name, &times, opts);
        assert!(share >= min_share, "{name}: median share matched {share}");
        assert!(epi <= max_epi, "{name}: epipolar median {epi} px");
        assert!(d50 <= max_d50 && d90 <= max_d90 && n >= min_n, "{name}: disparity error median {d50} px, p90 {d90} px over {n}");
    }
    if common::data_file("euroc_v101/groundtruth.tum").is_some() {
        let (share, epi, d50, d90, n) = match_rendered("euroc-stereo", &[5.0, 20.0, 40.0], &default);
        assert!(share >= 0.95 && epi <= 0.045 && d50 <= 0.07 && d90 <= 0.22 && n >= 370, "euroc-stereo: {share} {epi} {d50} {d90} {n}");
    }
}

#[test]
fn a_stereo_sequence_is_the_mono_one_plus_cam1() {
    let run = |scenario: &str, out: &std::path::Path| {
        common::simulate(&["--scenario", scenario, "--duration", "1.5", "--seed", "3"], out);
    };
    let (mono, stereo) = (common::out_dir("sim_stereo_mono"), common::out_dir("sim_stereo_pair"));
    run("robot", &mono);
    run("robot-stereo", &stereo);
    let read = |dir: &std::path::Path, topic: &str| icgvins::io::bag::BagReader::read(&dir.join("sequence.bag"), &[topic]).unwrap().0;
    let (m0, s0, s1) = (read(&mono, "/cam0"), read(&stereo, "/cam0"), read(&stereo, "/cam1"));
    assert_eq!(read(&mono, "/cam1").len(), 0, "mono has no /cam1");
    assert_eq!((m0.len(), s0.len(), s1.len()), (31, 31, 31), "20 Hz for 1.5 s on each camera");
    for ((a, b), c) in m0.iter().zip(&s0).zip(&s1) {
        assert!(a.data == b.data, "cam0 of the stereo scenario is the mono scenario's, to the byte");
        assert_eq!(b.time, c.time, "one trigger: the pair shares its stamp");
        let (i0, i1) =
            (icgvins::io::ros_msgs::Image::deserialize(&b.data).unwrap(), icgvins::io::ros_msgs::Image::deserialize(&c.data).unwrap());
        assert_eq!((i1.width, i1.height, i1.header.stamp), (i0.width, i0.height, i0.header.stamp));
        assert!(i0.data != i1.data, "the second camera sees from elsewhere");
    }
    let (cm, cs) = (
        icgvins::config::Config::load(&mono.join("config.yaml")).unwrap(),
        icgvins::config::Config::load(&stereo.join("config.yaml")).unwrap(),
    );
    assert!(cm.cam1.is_none());
    assert_eq!(format!("{:?}", cm.cam0), format!("{:?}", cs.cam0), "the same cam0 calibration");
    let (cam1, ex1) = cs.camera1().unwrap().expect("config.yaml has cam1");
    let (_, ex0) = cs.camera().unwrap();
    // A user's calibration of the pair: cam1 on the IMU carries cam0's 5 mm / 0.1 deg, the bar
    // between them a stereo calibration's 0.5 mm / 0.02 deg per axis.
    let s = Scenario::builtin("robot-stereo").unwrap();
    let (c0, c1) = (s.camera.unwrap(), s.camera1.unwrap());
    let dt = (ex1.t_bc - Vec3::from(c1.t_b_c)).abs().max();
    let bar = ex0.q_bc.inverse() * (ex1.t_bc - ex0.t_bc);
    let bar_true = quat_from_xyzw(&c0.q_b_c).inverse() * (Vec3::from(c1.t_b_c) - Vec3::from(c0.t_b_c));
    let rel = (ex0.q_bc.inverse() * ex1.q_bc).angle_to(&(quat_from_xyzw(&c0.q_b_c).inverse() * quat_from_xyzw(&c1.q_b_c))).to_degrees();
    let bar_err = (bar - bar_true).abs().max();
    println!(
        "cam1 in config.yaml: {:.1} mm off the truth, the bar {:.2} mm and {rel:.3} deg off, fx {:.2}",
        dt * 1e3,
        bar_err * 1e3,
        cam1.fx
    );
    assert!(dt > 1e-4 && dt < 0.02, "cam1 {dt} m off");
    assert!(bar_err > 1e-6 && bar_err < 2e-3 && rel > 1e-4 && rel < 0.1, "the bar {bar_err} m, {rel} deg off");
    assert_eq!(cs.image1_topic, "/cam1");
}

/// `robot-stereo` replayed with its `cam1` and without (the same bag: mono ignores /cam1): the pair
/// is matched in every keyframe, nothing goes unpaired, vins (the camera and IMU alone after the
/// start) is far better with it, and the window takes the pair's transform closer to the truth.
#[test]
fn a_stereo_run_uses_cam1_and_mono_ignores_it() {
    if common::data_file("euroc_v101/mav0/cam0/data").is_none() {
        return;
    }
    let dir = common::out_dir("sim_stereo_run");
    common::simulate(&["--scenario", "robot-stereo", "--duration", "40", "--seed", "2"], &dir);
    let text = std::fs::read_to_string(dir.join("config.yaml")).unwrap();
    let mut mono: serde_yaml::Value = serde_yaml::from_str(&text).unwrap();
    mono.as_mapping_mut().unwrap().remove("cam1");
    std::fs::write(dir.join("mono.yaml"), serde_yaml::to_string(&mono).unwrap()).unwrap();
    let run = |config: &str, out: &str| {
        let o = common::run_mode("vins", &dir.join(config), &dir.join("sequence.bag"), &dir.join(out));
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let e = Command::new(common::bin())
            .args(["eval", "--align", "se3", "--gt"])
            .arg(dir.join("groundtruth.tum"))
            .arg("--est")
            .arg(dir.join(out).join("trajectory.tum"))
            .output()
            .unwrap();
        let line = String::from_utf8_lossy(&e.stdout).to_string();
        let ate: f64 = line.split_whitespace().nth(1).and_then(|v| v.parse().ok()).unwrap_or(f64::NAN);
        let csv = std::fs::read_to_string(dir.join(out).join("frontend.csv")).unwrap();
        let keyframes: Vec<Vec<String>> =
            csv.lines().skip(1).map(|l| l.split(',').map(String::from).collect()).filter(|r: &Vec<String>| r[1] == "keyframe").collect();
        let stereo = keyframes.iter().map(|r| r[11].parse::<f64>().unwrap()).sum::<f64>() / keyframes.len().max(1) as f64;
        let features = keyframes.iter().map(|r| r[2].parse::<f64>().unwrap()).sum::<f64>() / keyframes.len().max(1) as f64;
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join(out).join("summary.json")).unwrap()).unwrap();
        println!(
            "{config}: ATE {ate:.3} m (se3), {stereo:.1} of {features:.1} features per keyframe matched in cam1, anomalies {}",
            summary["anomalies"]
        );
        (ate, stereo, summary["anomalies"].clone())
    };
    let (ate_stereo, matched, anomalies) = run("config.yaml", "stereo");
    let (ate_mono, none, _) = run("mono.yaml", "mono");
    // The pair's transform as estimated (the last line of extrinsic.txt) and as configured,
    // against the simulator's truth.
    let truth_of = |q: &[f64; 4], t: &[f64; 3]| Extrinsic { q_bc: quat_from_xyzw(q), t_bc: Vec3::from(*t) };
    let s = Scenario::builtin("robot-stereo").unwrap();
    let (c0, c1) = (s.camera.unwrap(), s.camera1.unwrap());
    let (r_true, t_true) = truth_of(&c0.q_b_c, &c0.t_b_c).in_camera(&truth_of(&c1.q_b_c, &c1.t_b_c));
    let cfg = icgvins::config::Config::load(&dir.join("config.yaml")).unwrap();
    let (r_cfg, t_cfg) = cfg.camera().unwrap().1.in_camera(&cfg.camera1().unwrap().unwrap().1);
    let last = std::fs::read_to_string(dir.join("stereo/extrinsic.txt")).unwrap().lines().last().unwrap().to_string();
    let v: Vec<f64> = last.split_whitespace().map(|x| x.parse().unwrap()).collect();
    assert_eq!(v.len(), 14, "extrinsic.txt of a pair: t, cam0 (6), td, the pair (6): {last}");
    let r_est = nalgebra::Rotation3::from_euler_angles(v[11].to_radians(), v[12].to_radians(), v[13].to_radians()).into_inner();
    let angle = |r: &nalgebra::Matrix3<f64>| nalgebra::Rotation3::from_matrix_unchecked(r_true.transpose() * r).angle().to_degrees();
    let (rot_cfg, rot_est) = (angle(&r_cfg), angle(&r_est));
    let (dt_cfg, dt_est) = ((t_cfg - t_true).norm() * 1e3, (Vec3::new(v[8], v[9], v[10]) - t_true).norm() * 1e3);
    println!("the pair's transform: configured {rot_cfg:.4} deg / {dt_cfg:.2} mm off, estimated {rot_est:.4} deg / {dt_est:.2} mm off");
    assert_eq!(none, 0.0);
    assert!(anomalies.get("stereo_unpaired").is_none(), "{anomalies}");
    // Measured (seed 2, deterministic): 68.2 features per keyframe matched, ATE 0.033 m against
    // 0.241 m mono (0.14x; 0.155 m, 0.64x, with the pair's transform held as configured); the
    // pair's rotation 0.0307 deg off as configured, 0.0159 deg as estimated, its translation
    // 0.85 and 1.09 mm (inside its 1 mm prior per axis).
    assert!(matched >= 60.0, "{matched} features per keyframe matched in cam1");
    assert!(ate_stereo <= 0.2 * ate_mono, "stereo {ate_stereo} m against mono {ate_mono} m");
    assert!(rot_est <= 0.7 * rot_cfg && dt_est <= 1.5, "the pair's transform estimated {rot_est} deg / {dt_est} mm off");
}
