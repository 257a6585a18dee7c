//! A simulated sequence on disk: `scenario.yaml` (the spec it was made from, `--spec` reads it),
//! `sequence.bag` (sensor_msgs/Imu on /imu0, sensor_msgs/NavSatFix on
//! /gnss0; camera images on /cam0, and /cam1 for a stereo pair, come with the renderer), `groundtruth.tum` (the IMU pose at IMU rate in the
//! world frame the estimator will use: local NED at the first fix) and `config.yaml` (the estimator's
//! configuration, IC-GVINS field names, nothing from the truth: the calibration carries a user's errors).
use super::camera_sim::CameraSim;
use super::error::SimError;
use super::imu_errors::ImuCorruptor;
use super::scenario::Scenario;
use crate::config::{CameraConfig, Config, HeadingSource};
use crate::geo::{Geodetic, LocalFrame};
use crate::imu::error_model::IcGvinsImuModel;
use crate::imu::ins::EarthModel;
use crate::io::bag::BagWriter;
use crate::io::ros_msgs::{self, Header, Image, Imu, NavSatFix};
use crate::io::{tum, IoError};
use std::io::Write;
use std::path::Path;

pub struct SimReport {
    pub imu_messages: usize,
    pub images: usize,
    pub gnss_messages: usize,
    pub outliers: usize,
    pub duration: f64,
    pub distance: f64,
}

pub fn write_sequence(s: &Scenario, duration: Option<f64>, seed: u64, out: &Path) -> Result<SimReport, SimError> {
    std::fs::create_dir_all(out).map_err(|e| IoError::create(out, e))?;
    // The spec as simulated, for `--spec`: a built-in scenario made editable.
    let spec_path = out.join("scenario.yaml");
    std::fs::write(&spec_path, s.to_yaml()?).map_err(|e| IoError::write(&spec_path, e))?;
    let motion = s.motion(duration)?;
    let origin = Geodetic::from_degrees(s.origin[0], s.origin[1], s.origin[2]);
    let sim_frame = LocalFrame::new(origin);
    let earth = EarthModel::new(sim_frame.clone(), true);
    let lever = crate::geometry::Vec3::from(s.lever_arm);
    let fixes = s.gnss.generate(motion.as_ref(), &sim_frame, &lever, seed.wrapping_mul(2).wrapping_add(1));
    // The estimator's world: NED at the first fix. The truth is written in it.
    let world = fixes.first().map(|f| LocalFrame::new(f.0.pos)).unwrap_or_else(|| sim_frame.clone());
    let to_world = |p: &crate::geometry::Vec3| world.to_world(&sim_frame.to_geodetic(p));
    let r_ws = {
        // Rotation between the two NED frames (they differ by the curvature between the origins).
        let e_sim = sim_frame.origin.r_en();
        let e_w = world.origin.r_en();
        crate::geometry::Quat::from_matrix(&(e_w.transpose() * e_sim))
    };

    let profile = s.imu_profile()?;
    let mut corrupt = ImuCorruptor::new(profile.clone(), seed);
    let mut bag = BagWriter::create(&out.join("sequence.bag"))?;
    let imu_conn = bag.connection("/imu0", &ros_msgs::IMU);
    let gnss_conn = bag.connection("/gnss0", &ros_msgs::NAVSATFIX);
    let mut cam = match &s.camera {
        Some(spec) => Some(CameraSim::new(s, spec, motion.as_ref(), seed)?),
        None => None,
    };
    let cam_conn = cam.as_ref().map(|_| bag.connection("/cam0", &ros_msgs::IMAGE));
    let cam1_conn = cam.as_ref().filter(|c| c.second.is_some()).map(|_| bag.connection("/cam1", &ros_msgs::IMAGE));
    let mut frames = 0usize;
    let gt_path = out.join("groundtruth.tum");
    let mut gt = std::io::BufWriter::new(std::fs::File::create(&gt_path).map_err(|e| IoError::create(&gt_path, e))?);
    writeln!(gt, "# t x y z qx qy qz qw: IMU pose in the world frame (local NED at the first GNSS fix)")
        .map_err(|e| IoError::write(&gt_path, e))?;
    let bias_path = out.join("groundtruth_biases.txt");
    let mut biases = std::io::BufWriter::new(std::fs::File::create(&bias_path).map_err(|e| IoError::create(&bias_path, e))?);
    writeln!(biases, "# t bg_x bg_y bg_z [deg/h] ba_x ba_y ba_z [mGal]: the simulated IMU's biases (turn-on + instability), 1 Hz")
        .map_err(|e| IoError::write(&bias_path, e))?;
    let per_second = s.imu_rate_hz.round().max(1.0) as usize;
    let dt = 1.0 / s.imu_rate_hz;
    let length = duration.unwrap_or(s.duration).min(motion.end() - motion.start());
    let n = (length / dt).floor() as usize;
    let w_ie = earth.earth_rate();
    let mut fi = 0;
    let mut distance = 0.0;
    let mut last_p: Option<crate::geometry::Vec3> = None;
    for k in 0..=n {
        let t = motion.start() + k as f64 * dt;
        // Fixes up to this time first, so that the bag is in time order.
        while fi < fixes.len() && fixes[fi].0.t <= t {
            let f = &fixes[fi].0;
            let cov_enu = [f.std_ned.y.powi(2), 0.0, 0.0, 0.0, f.std_ned.x.powi(2), 0.0, 0.0, 0.0, f.std_ned.z.powi(2)];
            let msg = NavSatFix {
                header: Header { seq: fi as u32, stamp: stamp(f.t), frame_id: "gnss".into() },
                status: 2,
                service: 1,
                latitude: f.pos.lat.to_degrees(),
                longitude: f.pos.lon.to_degrees(),
                altitude: f.pos.h,
                position_covariance: cov_enu,
                position_covariance_type: 2,
            };
            bag.write(gnss_conn, stamp(f.t), &msg.serialize())?;
            fi += 1;
        }
        // Camera frames up to this time, likewise.
        if let (Some(c), Some(conn)) = (cam.as_mut(), cam_conn) {
            let rate = c.spec.rate_hz;
            while (frames as f64) / rate <= t - motion.start() && (frames as f64) / rate <= length {
                let t_cam = motion.start() + frames as f64 / rate;
                let data = c.image(motion.as_ref(), t_cam);
                let (w, h) = (c.camera.width, c.camera.height);
                let msg = Image::mono8(frames as u32, stamp(t_cam), "cam0", w, h, data);
                bag.write(conn, stamp(t_cam), &msg.serialize())?;
                // The pair's second image carries the same stamp (one trigger).
                if let (Some(data), Some(conn1)) = (c.image1(motion.as_ref(), t_cam), cam1_conn) {
                    let msg = Image::mono8(frames as u32, stamp(t_cam), "cam1", w, h, data);
                    bag.write(conn1, stamp(t_cam), &msg.serialize())?;
                }
                frames += 1;
            }
        }
        let (p, v, a, q) = motion.state(t);
        let q_bw = q.inverse();
        let w_ib = motion.body_rate(t) + q_bw * w_ie;
        let f = q_bw * (a - earth.gravity(&p) + 2.0 * w_ie.cross(&v));
        check_range(&profile, t, &w_ib, &f)?;
        let (wm, fm) = corrupt.corrupt_rates(t, dt, &w_ib, &f);
        if k % per_second == 0 {
            crate::io::imu_err::write(&mut biases, stamp(t), &corrupt.biases().0, &corrupt.biases().1)
                .map_err(|e| IoError::write(&bias_path, e))?;
        }
        let msg = Imu::rates(k as u32, stamp(t), [wm.x, wm.y, wm.z], [fm.x, fm.y, fm.z]);
        bag.write(imu_conn, stamp(t), &msg.serialize())?;
        tum::write_pose(&mut gt, stamp(t), &to_world(&p), &(r_ws * q)).map_err(|e| IoError::write(&gt_path, e))?;
        if let Some(lp) = last_p {
            distance += (p - lp).norm();
        }
        last_p = Some(p);
    }
    bag.finish()?;
    gt.flush().map_err(|e| IoError::write(&gt_path, e))?;
    biases.flush().map_err(|e| IoError::write(&bias_path, e))?;
    // The truth's world origin goes into the config: a dropout over the first fixes (`gnss.outages`)
    // or a start without GNSS then keeps the world frame the truth is written in.
    let origin = [world.origin.lat.to_degrees(), world.origin.lon.to_degrees(), world.origin.h];
    std::fs::write(out.join("config.yaml"), estimator_config(s, &profile, &Calibration::measured(s, seed), origin)?)
        .map_err(|e| IoError::write(out.join("config.yaml"), e))?;
    Ok(SimReport {
        images: frames,
        imu_messages: n + 1,
        gnss_messages: fi,
        outliers: fixes[..fi].iter().filter(|f| f.1).count(),
        duration: n as f64 * dt,
        distance,
    })
}

/// Sensor clock: sequences start at 1000 s so that no stamp is near zero.
fn stamp(t: f64) -> f64 {
    1000.0 + t
}

/// The calibration a user would configure: the simulated one with `calibration_error`.
struct Calibration {
    lever_arm: [f64; 3],
    /// Camera rotation `[x y z w]` and translation (m) in the body frame.
    q_b_c: [f64; 4],
    t_b_c: [f64; 3],
    /// `[fx, fy, cx, cy]` and the distortion coefficients.
    intrinsic: Vec<f64>,
    distortion: Vec<f64>,
    /// The second camera's, likewise (its own draws).
    cam1: Option<CameraConfig>,
}

impl Calibration {
    fn measured(s: &Scenario, seed: u64) -> Self {
        use crate::geometry::Vec3;
        // Its own stream, so that the sensor data are those of the seed whatever the errors.
        let mut noise = super::noise::Noise::new(seed ^ 0x00ca_11b4_a7e5_u64);
        let err = &s.calibration_error;
        let lever = Vec3::from(s.lever_arm) + noise.gauss3(err.lever_arm_m);
        let (q_b_c, t_b_c) = match &s.camera {
            Some(c) => {
                let q = crate::geometry::quat_from_xyzw(&c.q_b_c)
                    * crate::geometry::Quat::from_scaled_axis(noise.gauss3(err.extrinsic_deg.to_radians()));
                let t = Vec3::from(c.t_b_c) + noise.gauss3(err.extrinsic_m);
                ([q.i, q.j, q.k, q.w], [t.x, t.y, t.z])
            }
            None => ([0.0, 0.0, 0.0, 1.0], [0.0; 3]),
        };
        // Drawn after the extrinsic, so that a seed's extrinsic and lever arm are those it had before
        // the intrinsics got an error.
        let (intrinsic, distortion) = match &s.camera {
            Some(c) => {
                let k: Vec<f64> = c.intrinsic.iter().map(|v| v + noise.gauss() * err.intrinsic_px).collect();
                let d: Vec<f64> =
                    c.distortion.iter().enumerate().map(|(i, v)| if i < 2 { v + noise.gauss() * err.distortion } else { *v }).collect();
                (k, d)
            }
            None => (Vec::new(), Vec::new()),
        };
        // The second camera from a stream of its own, so that a stereo scenario's cam0 calibration
        // is the mono scenario's.
        let cam1 = match (&s.camera, &s.camera1) {
            (Some(c0), Some(c1)) => {
                use crate::geometry::{quat_from_xyzw, Quat};
                let mut noise = super::noise::Noise::new(seed ^ 0x00ca_11b4_a7e5_0001_u64);
                // The true cam0-cam1 transform, measured with the stereo calibration's error, on
                // top of cam0's measured pose.
                let (q_bc0, q_bc1) = (quat_from_xyzw(&c0.q_b_c), quat_from_xyzw(&c1.q_b_c));
                let q_01 = q_bc0.inverse() * q_bc1 * Quat::from_scaled_axis(noise.gauss3(err.stereo_deg.to_radians()));
                let t_01 = q_bc0.inverse() * (Vec3::from(c1.t_b_c) - Vec3::from(c0.t_b_c)) + noise.gauss3(err.stereo_m);
                let q_bc0_m = quat_from_xyzw(&q_b_c);
                let q = q_bc0_m * q_01;
                let t = Vec3::from(t_b_c) + q_bc0_m * t_01;
                // cam0's lens error shared (one calibration of the pair), and a little of its own.
                let k: Vec<f64> = c1
                    .intrinsic
                    .iter()
                    .zip(intrinsic.iter().zip(&c0.intrinsic))
                    .map(|(v, (m0, t0))| v + (m0 - t0) + noise.gauss() * err.stereo_px)
                    .collect();
                let d: Vec<f64> =
                    c1.distortion.iter().zip(distortion.iter().zip(&c0.distortion)).map(|(v, (m0, t0))| v + (m0 - t0)).collect();
                Some(CameraConfig {
                    intrinsic: k,
                    distortion: d,
                    resolution: c0.resolution,
                    q_b_c: [q.i, q.j, q.k, q.w],
                    t_b_c: [t.x, t.y, t.z],
                    td_b_c: 0.0,
                })
            }
            _ => None,
        };
        Self { lever_arm: [lever.x, lever.y, lever.z], q_b_c, t_b_c, intrinsic, distortion, cam1 }
    }
}

/// The error-free motion must stay within what the IMU measures: a track or route that asks for more
/// is an error of the scenario (a real unit would saturate; silently clipped or skipped samples would
/// hand the estimator an INS error the scenario does not state).
fn check_range(
    p: &super::imu_errors::ImuErrorProfile,
    t: f64,
    w_ib: &crate::geometry::Vec3,
    f: &crate::geometry::Vec3,
) -> Result<(), SimError> {
    let (w_dps, f_g) = (w_ib.amax().to_degrees(), f.amax() / crate::geo::gravity::G0);
    if w_dps > p.range_dps || f_g > p.range_g {
        return Err(format!(
            "the motion at t={t:.3} s needs {w_dps:.0} deg/s and {f_g:.1} g, beyond the IMU's +-{} deg/s, +-{} g \
             (a jittery track? give a smoother one, or an IMU with the range: `range_dps`, `range_g`)",
            p.range_dps, p.range_g
        )
        .into());
    }
    Ok(())
}

/// The estimator's `config.yaml` for this sequence: `Config` serialised, every field written.
fn estimator_config(
    s: &Scenario,
    p: &super::imu_errors::ImuErrorProfile,
    calib: &Calibration,
    origin: [f64; 3],
) -> Result<String, SimError> {
    let free_body = matches!(&s.track, Some(t) if t.format == super::track::TrackFormat::Poses);
    let imumodel = IcGvinsImuModel { arw: p.arw, vrw: p.vrw, gbstd: p.gb_std, abstd: p.ab_std, corrtime: p.corr_time_h };
    let mut cfg = Config::for_sequence(s.imu_rate_hz, calib.lever_arm, imumodel);
    cfg.origin = Some(origin);
    // The datasheet's turn-on spread, not IC-GVINS's 7200 deg/h / 20 mg: with 20 mg the roll (or
    // pitch) and the accelerometer bias that a straight start cannot tell apart wandered by 1.3
    // deg before the first turn (`robot` seed 2; ARE 0.36 against 0.17 deg). A unit beyond its
    // datasheet (robot-hard's 13 mg) is still found: the turns observe it.
    cfg.init.gyro_bias_prior = p.gb_turn_on;
    cfg.init.accel_bias_prior = p.ab_turn_on;
    if free_body {
        // A free-moving body has no forward axis to trust: align positions instead, with its
        // zero-velocity thresholds from the sensor's own noise (3 sigma per sample, to the 0.1 mrad/s
        // and 1 mm/s^2 a user would write) and the alignment accepted at seed 002's 1 deg.
        let rate = s.imu_rate_hz.sqrt();
        let four_places = |x: f64| format!("{x:.4}").parse().unwrap_or(x);
        cfg.init.heading = HeadingSource::Alignment;
        cfg.init.zupt_gyro_std = four_places((3.0 * p.arw.to_radians() / 60.0 * rate).max(0.002));
        cfg.init.zupt_accel_std = four_places((3.0 * p.vrw / 60.0 * rate).max(0.1));
        cfg.init.yaw_std_deg = 1.0;
        cfg.init.min_distance = 0.5;
    }
    if let Some(c) = &s.camera {
        cfg.track_max_features = c.max_features;
        // The time offset is left at 0 for the estimator to find (the truth's td is not a calibration).
        cfg.cam0 = Some(CameraConfig {
            intrinsic: calib.intrinsic.clone(),
            distortion: calib.distortion.clone(),
            resolution: c.resolution,
            q_b_c: calib.q_b_c,
            t_b_c: calib.t_b_c,
            td_b_c: 0.0,
        });
        cfg.cam1 = calib.cam1.clone();
    }
    let header = "# Estimator configuration for this simulated sequence (IC-GVINS field names, every field\n\
                  # written). The IMU figures are the profile's datasheet values a user would configure\n\
                  # (turn-on biases as the start's bias prior); the lever arm and the camera calibration\n\
                  # carry the scenario's calibration_error; nothing here comes from the truth.\n";
    Ok(cfg.to_yaml(header)?)
}
