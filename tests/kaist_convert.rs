//! `icgvins kaist` on a sample in KAIST Complex Urban's exact layout, written by this test from a
//! simulated `urban` drive (its camera is KAIST's 1280x560): the Xsens IMU forward-left-up at KAIST's
//! published Vehicle2IMU pose, the VRS-RTK rows (18 fields, the GNVTG letter included), the truth as
//! vehicle poses on the UTM grid, the left images as 8-bit BGGR Bayer PNGs of a coloured scene and the
//! calibration files. The conversion must give back the simulator's truth, IMU, fixes and calibration
//! exactly, and the estimator on the converted bag must do as well as on the simulator's own.
mod common;

use common::{bin, data_file, out_dir};
use icgvins::config::Config;
use icgvins::geo::utm::{to_utm, UtmZone};
use icgvins::geo::{Geodetic, LocalFrame};
use icgvins::geometry::{quat_from_xyzw, Mat3, Vec3};
use icgvins::io::bag::BagReader;
use icgvins::io::kaist::files::Extrinsic;
use icgvins::io::kaist::frames::{r_bv, KaistFrames};
use icgvins::io::ros_msgs::{Image, Imu, NavSatFix};
use std::fmt::Write as _;
use std::path::Path;
use std::process::Command;

const T_VI: [f64; 3] = [-0.07, 0.0, 1.7];

fn ns(t: f64) -> i64 {
    (t * 1e9).round() as i64
}

fn extrinsic_file(path: &Path, r: &Mat3, t: &Vec3) {
    let rs: Vec<String> = (0..3).flat_map(|i| (0..3).map(move |j| (i, j))).map(|(i, j)| format!("{}", r[(i, j)])).collect();
    std::fs::write(
        path,
        format!("Vehicle2Sensor extrinsic calibration parameter\nRPY: 0 0 0\nR: {}\nT: {} {} {}\n", rs.join(" "), t.x, t.y, t.z),
    )
    .unwrap();
}

/// A ROS camera_info file as KAIST's `left.yaml` / `right.yaml`; with a stereo pair its
/// rectification rotation and projection (`P[0][3] = -fx b` on the right camera).
fn camera_info(path: &Path, cam: &icgvins::config::CameraConfig, rect: Option<(&Mat3, f64)>) {
    let [fx, fy, cx, cy] = [cam.intrinsic[0], cam.intrinsic[1], cam.intrinsic[2], cam.intrinsic[3]];
    let d: Vec<String> = cam.distortion.iter().chain(std::iter::repeat(&0.0)).take(5).map(|v| format!("{v}")).collect();
    let mut text = format!(
        "image_width: {}\nimage_height: {}\ncamera_name: stereo_left\ncamera_matrix:\n  rows: 3\n  cols: 3\n  data: [{fx}, 0., {cx}, 0., {fy}, {cy}, 0., 0., 1.]\ndistortion_model: plumb_bob\ndistortion_coefficients:\n  rows: 1\n  cols: 5\n  data: [{}]\n",
        cam.resolution[0],
        cam.resolution[1],
        d.join(", ")
    );
    if let Some((r, b)) = rect {
        let rs: Vec<String> = r.transpose().iter().map(|v| format!("{v}")).collect();
        write!(text, "rectification_matrix:\n  rows: 3\n  cols: 3\n  data: [{}]\n", rs.join(", ")).unwrap();
        write!(text, "projection_matrix:\n  rows: 3\n  cols: 4\n  data: [{fx}, 0, {cx}, {}, 0, {fy}, {cy}, 0, 0, 0, 1, 0]\n", -fx * b)
            .unwrap();
    }
    std::fs::write(path, text).unwrap();
}

/// The sample: everything in KAIST's files from the simulated sequence in `sim` (the right camera
/// too when the sequence is a stereo one).
fn write_sample(sim: &Path, root: &Path) {
    for d in ["sensor_data", "calibration", "image/stereo_left", "image/stereo_right"] {
        std::fs::create_dir_all(root.join(d)).unwrap();
    }
    let cfg = Config::load(&sim.join("config.yaml")).unwrap();
    let cam = cfg.cam0.clone().unwrap();
    let (msgs, _) = BagReader::read(&sim.join("sequence.bag"), &["/imu0", "/gnss0", "/cam0", "/cam1"]).unwrap();

    // Calibration: the body frame is the IMU, forward-right-down; KAIST gives poses in the vehicle's
    // forward-left-up frame.
    let r_vb = r_bv().transpose();
    let t_vi = Vec3::from(T_VI);
    extrinsic_file(&root.join("calibration/Vehicle2IMU.txt"), &Mat3::identity(), &t_vi);
    let r_bc = quat_from_xyzw(&cam.q_b_c).to_rotation_matrix().into_inner();
    extrinsic_file(&root.join("calibration/Vehicle2Stereo.txt"), &(r_vb * r_bc), &(t_vi + r_vb * Vec3::from(cam.t_b_c)));
    extrinsic_file(&root.join("calibration/Vehicle2VRS.txt"), &Mat3::identity(), &(t_vi + r_vb * Vec3::from(cfg.antlever)));
    match cfg.camera1().unwrap() {
        None => camera_info(&root.join("calibration/left.yaml"), &cam, None),
        Some((_, ex1)) => {
            // The rectified frame: x along the baseline (cam1's centre seen from cam0), y as
            // close to cam0's as that allows.
            let (r_10, t_10) = cfg.camera().unwrap().1.in_camera(&ex1);
            let c1 = -(r_10.transpose() * t_10);
            let e1 = c1.normalize();
            let e2 = Vec3::z().cross(&e1).normalize();
            let r_l = Mat3::from_rows(&[e1.transpose(), e2.transpose(), e1.cross(&e2).transpose()]);
            camera_info(&root.join("calibration/left.yaml"), &cam, Some((&r_l, 0.0)));
            let r_r = r_l * r_10.transpose();
            camera_info(&root.join("calibration/right.yaml"), cfg.cam1.as_ref().unwrap(), Some((&r_r, c1.norm())));
        }
    }

    let mut imu = String::new();
    let mut vrs = String::new();
    let mut stamps = String::new();
    let mut first_fix: Option<Geodetic> = None;
    for m in &msgs {
        match m.topic.as_str() {
            "/imu0" => {
                let s = Imu::deserialize(&m.data).unwrap();
                // Body (FRD) to the Xsens (FLU, aligned with the vehicle).
                let w = r_vb * Vec3::from(s.angular_velocity);
                let f = r_vb * Vec3::from(s.linear_acceleration);
                writeln!(imu, "{},0,0,0,1,0,0,0,{},{},{},{},{},{},0.1,0.2,0.3", ns(s.header.stamp), w.x, w.y, w.z, f.x, f.y, f.z).unwrap();
            }
            "/gnss0" => {
                let g = NavSatFix::deserialize(&m.data).unwrap();
                let zone = UtmZone::of(g.latitude, g.longitude);
                let (e, n) = to_utm(g.latitude.to_radians(), g.longitude.to_radians(), zone);
                let c = g.position_covariance;
                first_fix.get_or_insert(Geodetic::from_degrees(g.latitude, g.longitude, g.altitude));
                // stamp, lat, lon, x, y, alt, fix 4, sats, hdop, lat std, lon std, alt std, heading
                // valid, heading, knots, km/h, GNVTG mode, orthometric altitude.
                writeln!(
                    vrs,
                    "{},{:.10},{:.10},{:.4},{:.4},{:.4},4,14,0.7,{:.4},{:.4},{:.4},0,0.0,0.0,0.0,A,{:.4}",
                    ns(g.header.stamp),
                    g.latitude,
                    g.longitude,
                    e,
                    n,
                    g.altitude,
                    c[4].sqrt(),
                    c[0].sqrt(),
                    c[8].sqrt(),
                    g.altitude - 20.0
                )
                .unwrap();
            }
            "/cam1" => {
                let img = Image::deserialize(&m.data).unwrap();
                write_bayer_png(&root.join(format!("image/stereo_right/{}.png", ns(img.header.stamp))), &img);
            }
            _ => {
                let img = Image::deserialize(&m.data).unwrap();
                let stamp = ns(img.header.stamp);
                writeln!(stamps, "{stamp}").unwrap();
                write_bayer_png(&root.join(format!("image/stereo_left/{stamp}.png")), &img);
            }
        }
    }
    std::fs::write(root.join("sensor_data/xsens_imu.csv"), imu).unwrap();
    std::fs::write(root.join("sensor_data/vrs_gps.csv"), vrs).unwrap();
    std::fs::write(root.join("sensor_data/stereo_stamp.csv"), stamps).unwrap();

    // The truth: the vehicle's pose on the UTM grid, 3x4 row-major.
    let origin = first_fix.unwrap();
    let frames = KaistFrames {
        imu: Extrinsic { r: Mat3::identity(), t: t_vi },
        zone: UtmZone::of(origin.lat.to_degrees(), origin.lon.to_degrees()),
        world: LocalFrame::new(origin),
    };
    let gt = icgvins::io::read_trajectory(&sim.join("groundtruth.tum")).unwrap();
    let mut poses = String::new();
    for (t, p, q) in &gt {
        let v = frames.vehicle_pose(*t, p, q);
        let (r, x) = (v.r_gv, v.p_gv);
        writeln!(
            poses,
            "{},{},{},{},{:.6},{},{},{},{:.6},{},{},{},{:.6}",
            ns(*t),
            r[(0, 0)],
            r[(0, 1)],
            r[(0, 2)],
            x.x,
            r[(1, 0)],
            r[(1, 1)],
            r[(1, 2)],
            x.y,
            r[(2, 0)],
            r[(2, 1)],
            r[(2, 2)],
            x.z
        )
        .unwrap();
    }
    std::fs::write(root.join("global_pose.csv"), poses).unwrap();
}

/// The grey frame as a colour scene (warm light: R 100 %, G 90 %, B 70 % of the grey) seen through a
/// BGGR colour filter: what KAIST's PNGs hold.
fn write_bayer_png(path: &Path, img: &Image) {
    let (w, h) = (img.width as usize, img.height as usize);
    let gain = |x: usize, y: usize| match (y % 2, x % 2) {
        (0, 0) => 0.7,
        (1, 1) => 1.0,
        _ => 0.9,
    };
    let data: Vec<u8> = (0..w * h).map(|i| (img.data[i] as f64 * gain(i % w, i / w)).round() as u8).collect();
    let mut enc = png::Encoder::new(std::io::BufWriter::new(std::fs::File::create(path).unwrap()), w as u32, h as u32);
    enc.set_color(png::ColorType::Grayscale);
    enc.set_depth(png::BitDepth::Eight);
    enc.write_header().unwrap().write_image_data(&data).unwrap();
}

fn run(config: &Path, bag: &Path, out: &Path) {
    let o = common::run_gvins(config, bag, out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

fn metrics(gt: &Path, est: &Path, align: icgvins::eval::Alignment) -> icgvins::eval::Metrics {
    let gt = icgvins::io::read_trajectory(gt).unwrap();
    let est = icgvins::io::read_trajectory(est).unwrap();
    icgvins::eval::evaluate(&gt, &est, align).unwrap()
}

#[test]
fn a_kaist_layout_converts_back_to_the_simulated_sequence() {
    if data_file("euroc_v101/mav0/cam0/data").is_none() {
        return;
    }
    let dir = out_dir("kaist_convert");
    let sim = dir.join("sim");
    let o = Command::new(bin())
        .args(["sim", "--scenario", "urban", "--duration", "40", "--seed", "2", "--out"])
        .arg(&sim)
        .env("ICGVINS_DATA", common::data_dir())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let root = dir.join("urban_sample");
    write_sample(&sim, &root);

    let conv = dir.join("converted");
    let o = Command::new(bin()).args(["kaist", "--root"]).arg(&root).arg("--out").arg(&conv).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    println!("{}", String::from_utf8_lossy(&o.stdout));

    // The truth comes back in the same world frame: UTM grid, convergence and lever arms undone.
    let m = metrics(&sim.join("groundtruth.tum"), &conv.join("groundtruth.tum"), icgvins::eval::Alignment::None);
    println!("converted truth against the simulator's: {:.2e} m, {:.2e} deg over {} poses", m.ate_m, m.are_deg, m.pairs);
    assert!(m.ate_m < 1e-3 && m.are_deg < 1e-5, "truth off by {} m / {} deg", m.ate_m, m.are_deg);

    // The same messages: IMU back in the body frame, fixes with their std, images grey.
    let (a, _) = BagReader::read(&sim.join("sequence.bag"), &["/imu0", "/gnss0", "/cam0"]).unwrap();
    let (b, _) = BagReader::read(&conv.join("kaist.bag"), &["/imu0", "/gnss0", "/cam0"]).unwrap();
    for topic in ["/imu0", "/gnss0", "/cam0"] {
        assert_eq!(a.iter().filter(|m| m.topic == topic).count(), b.iter().filter(|m| m.topic == topic).count(), "{topic} count");
    }
    let imu = |v: &[icgvins::io::bag::BagMessage]| {
        v.iter().filter(|m| m.topic == "/imu0").map(|m| Imu::deserialize(&m.data).unwrap()).collect::<Vec<_>>()
    };
    for (x, y) in imu(&a).iter().zip(imu(&b).iter()) {
        assert!((x.header.stamp - y.header.stamp).abs() < 1e-9);
        for k in 0..3 {
            assert!(
                (x.angular_velocity[k] - y.angular_velocity[k]).abs() < 1e-12
                    && (x.linear_acceleration[k] - y.linear_acceleration[k]).abs() < 1e-12
            );
        }
    }
    let fix = |v: &[icgvins::io::bag::BagMessage]| {
        v.iter().filter(|m| m.topic == "/gnss0").map(|m| NavSatFix::deserialize(&m.data).unwrap()).collect::<Vec<_>>()
    };
    for (x, y) in fix(&a).iter().zip(fix(&b).iter()) {
        assert!(
            (x.latitude - y.latitude).abs() < 1e-9 && (x.longitude - y.longitude).abs() < 1e-9 && (x.altitude - y.altitude).abs() < 1e-3
        );
        for k in [0, 4, 8] {
            assert!((x.position_covariance[k].sqrt() - y.position_covariance[k].sqrt()).abs() < 1e-4, "std {k}");
        }
    }
    let image = b.iter().find(|m| m.topic == "/cam0").map(|m| Image::deserialize(&m.data).unwrap()).unwrap();
    let original = a.iter().find(|m| m.topic == "/cam0").map(|m| Image::deserialize(&m.data).unwrap()).unwrap();
    assert_eq!((image.encoding.as_str(), image.width, image.height), ("mono8", original.width, original.height));
    // Debayered: (R + 2G + B) / 4 = 0.875 of the grey, smoothed by the demosaicing but without the
    // filter's checkerboard (neighbouring pixels differ as little as in the scene itself).
    let mean = |d: &[u8]| d.iter().map(|&v| v as f64).sum::<f64>() / d.len() as f64;
    let ratio = mean(&image.data) / mean(&original.data);
    assert!((ratio - 0.875).abs() < 0.01, "grey ratio {ratio}");
    let checker = |d: &[u8]| d.chunks(2).map(|c| (c[0] as f64 - c[1] as f64).abs()).sum::<f64>() / d.len() as f64;
    assert!(checker(&image.data) <= checker(&original.data), "{} vs {}", checker(&image.data), checker(&original.data));

    // The calibration the converter wrote is the simulator's.
    let sc = Config::load(&sim.join("config.yaml")).unwrap();
    let cc = Config::load(&conv.join("config.yaml")).unwrap();
    let (s0, c0) = (sc.cam0.clone().unwrap(), cc.cam0.clone().unwrap());
    let dq = quat_from_xyzw(&s0.q_b_c).angle_to(&quat_from_xyzw(&c0.q_b_c));
    assert!(dq < 1e-9 && (Vec3::from(s0.t_b_c) - Vec3::from(c0.t_b_c)).norm() < 1e-9, "extrinsic");
    assert!((Vec3::from(sc.antlever) - Vec3::from(cc.antlever)).norm() < 1e-9, "lever arm");
    assert_eq!((s0.intrinsic.clone(), s0.resolution), (c0.intrinsic.clone(), c0.resolution));

    // The estimator on the converted bag, with the simulated IMU's error model (the converter writes
    // the MTi-300's, which this simulated IMU is not), against the run on the simulator's own bag.
    let own = std::fs::read_to_string(sim.join("config.yaml")).unwrap();
    let imumodel: String = own
        .lines()
        .skip_while(|l| !l.starts_with("imumodel:"))
        .take_while(|l| l.starts_with("imumodel:") || l.starts_with("  "))
        .map(|l| format!("{l}\n"))
        .collect();
    let converted = std::fs::read_to_string(conv.join("config.yaml")).unwrap();
    let mut kept = String::new();
    let mut skipping = false;
    for l in converted.lines() {
        if l.starts_with("imumodel:") {
            skipping = true;
            kept += &imumodel;
            continue;
        }
        if skipping && l.starts_with("  ") {
            continue;
        }
        skipping = false;
        kept += l;
        kept.push('\n');
    }
    std::fs::write(conv.join("run.yaml"), kept).unwrap();
    run(&sim.join("config.yaml"), &sim.join("sequence.bag"), &dir.join("run_sim"));
    run(&conv.join("run.yaml"), &conv.join("kaist.bag"), &dir.join("run_kaist"));
    // Both are in the world frame of the first fix, so no alignment is needed (40 s of this drive are
    // nearly straight: an SE3 alignment could not fix the roll about it).
    let ms = metrics(&sim.join("groundtruth.tum"), &dir.join("run_sim/trajectory.tum"), icgvins::eval::Alignment::None);
    let mk = metrics(&conv.join("groundtruth.tum"), &dir.join("run_kaist/trajectory.tum"), icgvins::eval::Alignment::None);
    println!(
        "gvins on the simulator's bag: ATE {:.3} m, ARE {:.3} deg; on the converted KAIST bag: ATE {:.3} m, ARE {:.3} deg",
        ms.ate_m, ms.are_deg, mk.ate_m, mk.are_deg
    );
    assert!(mk.ate_m <= 1.5 * ms.ate_m + 0.02, "converted {} m vs original {} m", mk.ate_m, ms.ate_m);
    // Both start from the same levelling, node and heading (-0.72 deg), and their yaw stays within
    // 0.1 deg of each other over the run; the ARE is the roll and pitch of this straight drive, which
    // the converter's rounding of the IMU moves by 0.07 deg (0.354 / 0.288 deg) to 0.28 deg (0.309 /
    // 0.593 deg, this version's levelling) between the two bags.
    assert!(mk.are_deg <= ms.are_deg + 0.3, "converted {} deg vs original {} deg", mk.are_deg, ms.are_deg);
    let se3 = metrics(&conv.join("groundtruth.tum"), &dir.join("run_kaist/trajectory.tum"), icgvins::eval::Alignment::Se3);
    assert!(se3.warning.is_some(), "a straight 40 s drive must be flagged: the SE3 alignment cannot fix its roll");
}

/// The right camera: `urban-stereo` (KAIST's 47 cm pair) written with its right images and a ROS
/// stereo calibration (`left.yaml` / `right.yaml` with their rectification and projection)
/// converts to /cam1 beside /cam0, stamp for stamp, and to the simulator's `cam1`.
#[test]
fn a_kaist_stereo_pair_converts_to_cam1() {
    if data_file("euroc_v101/mav0/cam0/data").is_none() {
        return;
    }
    let dir = out_dir("kaist_convert_stereo");
    let sim = dir.join("sim");
    common::simulate(&["--scenario", "urban-stereo", "--duration", "3", "--seed", "2"], &sim);
    let root = dir.join("urban_sample");
    write_sample(&sim, &root);
    let conv = dir.join("converted");
    let o = Command::new(bin()).args(["kaist", "--root"]).arg(&root).arg("--out").arg(&conv).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    let (a, _) = BagReader::read(&sim.join("sequence.bag"), &["/cam0", "/cam1"]).unwrap();
    let (b, _) = BagReader::read(&conv.join("kaist.bag"), &["/cam0", "/cam1"]).unwrap();
    let stamps = |v: &[icgvins::io::bag::BagMessage], topic: &str| -> Vec<f64> {
        v.iter().filter(|m| m.topic == topic).map(|m| Image::deserialize(&m.data).unwrap().header.stamp).collect()
    };
    let (left, right) = (stamps(&b, "/cam0"), stamps(&b, "/cam1"));
    assert!(left.len() >= 25, "{} pairs", left.len());
    assert_eq!(right, left, "one stamp per pair");
    assert_eq!(stamps(&a, "/cam1").len(), right.len());
    let grey = |v: &[icgvins::io::bag::BagMessage]| {
        let im = v.iter().find(|m| m.topic == "/cam1").map(|m| Image::deserialize(&m.data).unwrap()).unwrap();
        (im.encoding.clone(), im.data.iter().map(|&x| x as f64).sum::<f64>() / im.data.len() as f64)
    };
    let ((enc, converted), (_, original)) = (grey(&b), grey(&a));
    assert_eq!(enc, "mono8");
    assert!((converted / original - 0.875).abs() < 0.01, "right image debayered: grey ratio {}", converted / original);

    let (sc, cc) = (Config::load(&sim.join("config.yaml")).unwrap(), Config::load(&conv.join("config.yaml")).unwrap());
    let (s1, c1) = (sc.cam1.clone().unwrap(), cc.cam1.clone().expect("the converted config has cam1"));
    let dq = quat_from_xyzw(&s1.q_b_c).angle_to(&quat_from_xyzw(&c1.q_b_c));
    let dt = (Vec3::from(s1.t_b_c) - Vec3::from(c1.t_b_c)).norm();
    println!("cam1 from the KAIST calibration: {:.1e} rad, {dt:.1e} m off the simulator's", dq);
    assert!(dq < 1e-9 && dt < 1e-9, "cam1 {dq} rad / {dt} m off");
    assert_eq!((s1.intrinsic, s1.resolution), (c1.intrinsic, c1.resolution));
    assert_eq!(cc.image1_topic, "/cam1");
}
