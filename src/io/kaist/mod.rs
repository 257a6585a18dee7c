//! KAIST Complex Urban sequences (urban38, urban39, ...) into what the estimator reads: a bag with
//! IC-GVINS's topics (`/imu0` the Xsens MTi-300 in our body frame, `/gnss0` the VRS-RTK as NavSatFix
//! with its std, `/cam0` the left camera debayered to mono8, `/cam1` the right one when the sequence
//! has `image/stereo_right` and a stereo calibration in `left.yaml` / `right.yaml`), `groundtruth.tum` (the IMU pose from
//! `global_pose.csv` in local NED at the first fix) and `config.yaml` (the sequence's own calibration
//! in IC-GVINS field names, the origin pinned to that fix). `icgvins kaist` is the command.
pub mod files;
pub mod frames;

use self::files::{CameraInfo, Extrinsic};
use self::frames::KaistFrames;
use crate::anomaly::{Anomalies, AnomalyKind};
use crate::config::{CameraConfig, Config};
use crate::geo::utm::{to_utm, UtmZone};
use crate::geo::{Geodetic, LocalFrame};
use crate::geometry::{quat_to_xyzw, Mat3, Quat, Vec3};
use crate::imu::error_model::IcGvinsImuModel;
use crate::io::bag::BagWriter;
use crate::io::ros_msgs::{self, Header, Image, Imu, NavSatFix};
use crate::io::tum;
use crate::io::IoError;
use std::io::Write;
use std::path::Path;

pub struct Options {
    /// Seconds after the first IMU sample to start from.
    pub start: f64,
    pub duration: Option<f64>,
    pub images: bool,
}

pub struct Report {
    pub imu: usize,
    pub fixes: usize,
    pub images: usize,
    pub truth: usize,
    pub duration: f64,
    pub anomalies: Anomalies,
}

/// The GPS antenna is taken at the IMU when the sequence has no `Vehicle2VRS.txt`.
fn lever_or_zero(root: &Path, frames: &KaistFrames) -> Result<Vec3, IoError> {
    let path = root.join("calibration/Vehicle2VRS.txt");
    if !path.exists() {
        log::warn!("kaist: {} is missing; the antenna lever arm is set to zero", path.display());
        return Ok(Vec3::zeros());
    }
    Ok(frames.in_body(&files::read_extrinsic(&path)?).1)
}

pub fn convert(root: &Path, out: &Path, opts: &Options) -> Result<Report, IoError> {
    let mut anomalies = Anomalies::default();
    let calib = root.join("calibration");
    let imu_ext = files::read_extrinsic(&calib.join("Vehicle2IMU.txt"))?;
    let imu = files::read_xsens(&root.join("sensor_data/xsens_imu.csv"), &mut anomalies)?;
    let vrs = files::read_vrs(&root.join("sensor_data/vrs_gps.csv"), &mut anomalies)?;
    let truth_rows = files::read_global_pose(&root.join("global_pose.csv"), &mut anomalies)?;
    let first_imu = imu.first().ok_or_else(|| IoError::content(root.join("sensor_data/xsens_imu.csv"), "no IMU rows"))?;
    let t0 = first_imu.t + opts.start;
    let t1 = opts.duration.map(|d| t0 + d).unwrap_or(f64::INFINITY);
    let inside = |t: f64| t >= t0 && t <= t1;

    // The world origin: the first usable fix in the span (fix state 0 has no position).
    let fixes: Vec<&files::VrsFix> = vrs
        .iter()
        .filter(|f| inside(f.t))
        .filter(|f| {
            f.fix_state != 0 || {
                anomalies.record(AnomalyKind::KaistGnssNoFix, || format!("VRS row at t={} has no fix; skipped", f.t));
                false
            }
        })
        .collect();
    let first = fixes
        .first()
        .ok_or_else(|| IoError::content(root.join("sensor_data/vrs_gps.csv"), format!("no GPS fix between t={t0:.3} and t={t1:.3}")))?;
    let frames = place_world(first, imu_ext)?;
    let origin = frames.world.origin;
    let lever = lever_or_zero(root, &frames)?;

    let camera = if opts.images { camera_setup(root, &frames, &mut anomalies)? } else { None };

    std::fs::create_dir_all(out).map_err(|e| IoError::create(out, e))?;
    let (n_imu, n_fix, n_img, last_t) = write_bag(root, out, &imu, &fixes, camera.as_ref(), &frames, (t0, t1), &mut anomalies)?;

    let n_truth = write_truth(out, &truth_rows, &frames, (t0, t1))?;

    let rate = imu_rate(&imu);
    let text = config(&origin, rate, &lever, camera.as_ref()).to_yaml(CONFIG_HEADER)?;
    std::fs::write(out.join("config.yaml"), text).map_err(|e| IoError::write(out.join("config.yaml"), e))?;
    Ok(Report { imu: n_imu, fixes: n_fix, images: n_img, truth: n_truth, duration: last_t - t0, anomalies })
}

/// The world frame: local NED at the first usable fix, on the UTM zone the truth uses.
fn place_world(first: &files::VrsFix, imu_ext: Extrinsic) -> Result<KaistFrames, IoError> {
    let origin = Geodetic::from_degrees(first.lat_deg, first.lon_deg, first.altitude);
    let zone = UtmZone::of(first.lat_deg, first.lon_deg);
    let (e, n) = to_utm(origin.lat, origin.lon, zone);
    // The file's own UTM columns are on the grid the truth uses: they must agree with this zone.
    if ((e - first.utm.0).powi(2) + (n - first.utm.1).powi(2)).sqrt() > 1.0 {
        return Err(IoError::content(
            "sensor_data/vrs_gps.csv",
            format!(
                "the VRS UTM columns ({:.1}, {:.1}) are not zone {}'s ({e:.1}, {n:.1}) for lat {} lon {}; cannot place global_pose.csv",
                first.utm.0, first.utm.1, zone.number, first.lat_deg, first.lon_deg
            ),
        ));
    }
    Ok(KaistFrames { imu: imu_ext, zone, world: LocalFrame::new(origin) })
}

/// `kaist.bag`: IMU, fixes and images of the span `[t0, t1]` in one time-ordered stream; the counts
/// written and the last stamp.
#[allow(clippy::too_many_arguments)]
fn write_bag(
    root: &Path,
    out: &Path,
    imu: &[files::XsensSample],
    fixes: &[&files::VrsFix],
    camera: Option<&CameraSetup>,
    frames: &KaistFrames,
    (t0, t1): (f64, f64),
    anomalies: &mut Anomalies,
) -> Result<(usize, usize, usize, f64), IoError> {
    let inside = |t: f64| t >= t0 && t <= t1;
    let mut bag = BagWriter::create(&out.join("kaist.bag"))?;
    let imu_conn = bag.connection("/imu0", &ros_msgs::IMU);
    let gnss_conn = bag.connection("/gnss0", &ros_msgs::NAVSATFIX);
    let cam_conn = camera.map(|_| bag.connection("/cam0", &ros_msgs::IMAGE));
    let cam1_conn = camera.filter(|c| c.right.is_some()).map(|_| bag.connection("/cam1", &ros_msgs::IMAGE));

    // One time-ordered stream: IMU, fixes, images.
    enum Ev {
        Imu(usize),
        Fix(usize),
        Image(usize),
    }
    let mut events: Vec<(f64, u8, Ev)> = Vec::new();
    events.extend(imu.iter().enumerate().filter(|(_, s)| inside(s.t)).map(|(i, s)| (s.t, 0, Ev::Imu(i))));
    events.extend(fixes.iter().enumerate().map(|(i, f)| (f.t, 1, Ev::Fix(i))));
    if let Some(c) = camera {
        events.extend(c.stamps.iter().enumerate().filter(|(_, s)| inside(s.0)).map(|(i, s)| (s.0, 2, Ev::Image(i))));
    }
    events.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));

    let r_bi = frames.r_bi();
    let (mut n_imu, mut n_fix, mut n_img) = (0usize, 0usize, 0usize);
    let mut last_t = t0;
    for (t, _, ev) in &events {
        last_t = *t;
        match ev {
            Ev::Imu(i) => {
                let s = &imu[*i];
                let (w, f) = (r_bi * s.gyro, r_bi * s.accel);
                let msg = Imu::rates(n_imu as u32, s.t, [w.x, w.y, w.z], [f.x, f.y, f.z]);
                bag.write(imu_conn, s.t, &msg.serialize())?;
                n_imu += 1;
            }
            Ev::Fix(i) => {
                let f = fixes[*i];
                // NavSatFix covariance is ENU: longitude std east, latitude std north.
                let cov = [f.std.y.powi(2), 0.0, 0.0, 0.0, f.std.x.powi(2), 0.0, 0.0, 0.0, f.std.z.powi(2)];
                // 4 RTK fixed and 5 float are ground-based augmentation; the rest plain fixes.
                let status = if matches!(f.fix_state, 4 | 5) { 2 } else { 0 };
                let msg = NavSatFix {
                    header: Header { seq: n_fix as u32, stamp: f.t, frame_id: "gnss".into() },
                    status,
                    service: 1,
                    latitude: f.lat_deg,
                    longitude: f.lon_deg,
                    altitude: f.altitude,
                    position_covariance: cov,
                    position_covariance_type: 2,
                };
                bag.write(gnss_conn, f.t, &msg.serialize())?;
                n_fix += 1;
            }
            Ev::Image(i) => {
                let (Some(c), Some(conn)) = (camera, cam_conn) else { continue };
                let (ts, name) = &c.stamps[*i];
                let path = root.join("image/stereo_left").join(format!("{name}.png"));
                match read_image(&path, c.info.resolution) {
                    Ok(data) => {
                        let [w, h] = c.info.resolution;
                        let msg = Image::mono8(n_img as u32, *ts, "cam0", w, h, data);
                        bag.write(conn, *ts, &msg.serialize())?;
                        n_img += 1;
                    }
                    Err(e) => anomalies.record(AnomalyKind::KaistImageUnreadable, || e.to_string()),
                }
                // The right image of the same trigger, with the left one's stamp (one exposure); an
                // unreadable one leaves the left image to be used alone.
                if let (Some(right), Some(conn1)) = (&c.right, cam1_conn) {
                    let path = root.join("image/stereo_right").join(format!("{name}.png"));
                    match read_image(&path, right.info.resolution) {
                        Ok(data) => {
                            let [w, h] = right.info.resolution;
                            bag.write(conn1, *ts, &Image::mono8(n_img as u32, *ts, "cam1", w, h, data).serialize())?;
                        }
                        Err(e) => anomalies.record(AnomalyKind::KaistImageUnreadable, || e.to_string()),
                    }
                }
            }
        }
    }
    bag.finish()?;
    Ok((n_imu, n_fix, n_img, last_t))
}

/// `groundtruth.tum`: the IMU pose of each `global_pose.csv` row in the span, in the world frame.
fn write_truth(out: &Path, truth_rows: &[files::VehiclePose], frames: &KaistFrames, (t0, t1): (f64, f64)) -> Result<usize, IoError> {
    let inside = |t: f64| t >= t0 && t <= t1;
    let gt_path = out.join("groundtruth.tum");
    let mut gt = std::io::BufWriter::new(std::fs::File::create(&gt_path).map_err(|e| IoError::create(&gt_path, e))?);
    writeln!(gt, "# t x y z qx qy qz qw: IMU pose in the world frame (local NED at the first GPS fix), from global_pose.csv")
        .map_err(|e| IoError::write(&gt_path, e))?;
    let mut n_truth = 0;
    for v in truth_rows.iter().filter(|v| inside(v.t)) {
        let (p, q) = frames.body_pose(v);
        tum::write_pose(&mut gt, v.t, &p, &q).map_err(|e| IoError::write(&gt_path, e))?;
        n_truth += 1;
    }
    gt.flush().map_err(|e| IoError::write(&gt_path, e))?;
    Ok(n_truth)
}

struct CameraSetup {
    info: CameraInfo,
    r_bc: Mat3,
    t_bc: Vec3,
    stamps: Vec<(f64, String)>,
    right: Option<RightCamera>,
}

/// The pair's right camera: its lens and its pose in the body frame.
struct RightCamera {
    info: CameraInfo,
    r_bc: Mat3,
    t_bc: Vec3,
}

/// The right camera's pose in the body frame from a ROS stereo calibration: both cameras rotate
/// into one rectified frame (`rectification_matrix` R_l, R_r) in which the right one sits `b` along
/// x (`P_r[0][3] = -fx' b`): `x_r = R_r^T (R_l x_l - [b 0 0])`.
fn right_camera(left: &CameraInfo, right: CameraInfo, r_bc0: &Mat3, t_bc0: &Vec3, path: &Path) -> Result<RightCamera, IoError> {
    let (Some(r_l), Some(r_r), Some(p)) = (left.rectification, right.rectification, right.projection) else {
        return Err(IoError::content(
            path,
            "a stereo pair needs rectification_matrix in left.yaml and right.yaml and projection_matrix in right.yaml",
        ));
    };
    let b = -p[3] / p[0];
    if !(b > 0.0 && b < 10.0) {
        return Err(IoError::content(path, format!("projection_matrix gives a baseline of {b} m")));
    }
    // cam0 in cam1 (x_1 = r_10 x_0 + t_10), then cam1 in the body.
    let r_10 = r_r.transpose() * r_l;
    let t_10 = -(r_r.transpose() * Vec3::new(b, 0.0, 0.0));
    let r_bc = r_bc0 * r_10.transpose();
    let t_bc = t_bc0 - r_bc * t_10;
    Ok(RightCamera { info: right, r_bc, t_bc })
}

fn camera_setup(root: &Path, frames: &KaistFrames, anomalies: &mut Anomalies) -> Result<Option<CameraSetup>, IoError> {
    let stamps_path = root.join("sensor_data/stereo_stamp.csv");
    if !stamps_path.exists() {
        log::warn!("kaist: {} is missing; converting without images", stamps_path.display());
        return Ok(None);
    }
    let info = files::read_camera_info(&root.join("calibration/left.yaml"))?;
    let cam: Extrinsic = files::read_extrinsic(&root.join("calibration/Vehicle2Stereo.txt"))?;
    let (r_bc, t_bc) = frames.in_body(&cam);
    let right_path = root.join("calibration/right.yaml");
    let right = if right_path.exists() && root.join("image/stereo_right").is_dir() {
        Some(right_camera(&info, files::read_camera_info(&right_path)?, &r_bc, &t_bc, &right_path)?)
    } else {
        log::info!("kaist: no calibration/right.yaml or image/stereo_right; the left camera alone");
        None
    };
    Ok(Some(CameraSetup { info, r_bc, t_bc, stamps: files::read_stamps(&stamps_path, anomalies)?, right }))
}

/// An image as mono8: KAIST stores the raw 8-bit Bayer mosaic as a one-channel PNG; an image
/// already in colour (a user's own debayering) is converted to grey as it is.
fn read_image(path: &Path, resolution: [u32; 2]) -> Result<Vec<u8>, IoError> {
    let file = std::fs::File::open(path).map_err(|e| IoError::open(path, e))?;
    let dec = png::Decoder::new(std::io::BufReader::new(file));
    let info = dec.read_info().map_err(|e| IoError::content(path, e))?.info().clone();
    let (w, h) = (info.width as usize, info.height as usize);
    if [info.width, info.height] != resolution {
        return Err(IoError::content(path, format!("{w}x{h}, its calibration says {}x{}", resolution[0], resolution[1])));
    }
    let mosaic = info.color_type == png::ColorType::Grayscale && info.bit_depth == png::BitDepth::Eight;
    if mosaic {
        let grey = crate::io::png_image::read_gray_png(path)?;
        Ok(crate::vision::bayer::bayer_to_gray(w, h, w, &grey.data))
    } else {
        Ok(crate::io::png_image::read_gray_png(path)?.data)
    }
}

/// The median IMU rate (Hz): the Xsens runs at 100 Hz, but the file says what it was.
fn imu_rate(imu: &[files::XsensSample]) -> f64 {
    let mut dts: Vec<f64> = imu.windows(2).map(|w| w[1].t - w[0].t).filter(|d| *d > 0.0).collect();
    if dts.is_empty() {
        return 100.0;
    }
    dts.sort_by(f64::total_cmp);
    (1.0 / dts[dts.len() / 2]).round()
}

const CONFIG_HEADER: &str = "# KAIST Complex Urban sequence converted by `icgvins kaist`: the sequence's own calibration in\n\
     # IC-GVINS field names, every field written. The IMU figures are the Xsens MTi-300 datasheet's\n\
     # (config/kaist.yaml); the world origin is the first fix the converter kept (groundtruth.tum is\n\
     # in NED at it).\n";

/// The sequence's estimator config.
fn config(origin: &Geodetic, rate: f64, lever: &Vec3, cam: Option<&CameraSetup>) -> Config {
    let xsens = IcGvinsImuModel { arw: 0.6, vrw: 0.035, gbstd: 10.0, abstd: 15.0, corrtime: 1.0 };
    let mut cfg = Config::for_sequence(rate, [lever.x, lever.y, lever.z], xsens);
    cfg.origin = Some([origin.lat.to_degrees(), origin.lon.to_degrees(), origin.h]);
    if let Some(c) = cam {
        cfg.track_max_features = 200;
        cfg.cam0 = Some(camera_config(&c.info, &c.r_bc, &c.t_bc));
        cfg.cam1 = c.right.as_ref().map(|r| camera_config(&r.info, &r.r_bc, &r.t_bc));
    }
    cfg
}

/// One camera of the config: its camera_info file and its pose in the body frame.
fn camera_config(info: &CameraInfo, r_bc: &Mat3, t_bc: &Vec3) -> CameraConfig {
    let mut q_b_c = [0.0; 4];
    quat_to_xyzw(&Quat::from_matrix(r_bc), &mut q_b_c);
    CameraConfig {
        intrinsic: info.intrinsic.to_vec(),
        distortion: info.distortion.clone(),
        resolution: info.resolution,
        q_b_c,
        t_b_c: [t_bc.x, t_bc.y, t_bc.z],
        td_b_c: 0.0,
    }
}
