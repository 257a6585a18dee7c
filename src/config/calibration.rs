//! Camera calibration files a user already has, read into `cam0` / `cam1` sections: an EuRoC
//! `mav0/camN/sensor.yaml` (one camera; `T_BS` maps camera to IMU coordinates) and a Kalibr
//! `camchain-imucam.yaml` (`cam0`, optionally `cam1`; `T_cam_imu` maps IMU to camera coordinates,
//! `timeshift_cam_imu` is `t_imu = t_cam + shift`, the same sign as `td_b_c`). Both give the camera
//! in the IMU sensor's frame; `imu_to_body` is applied by the caller. Only what the estimator
//! models is accepted: a pinhole camera with radial-tangential (or no) distortion.
use super::CameraConfig;
use crate::geometry::{Mat3, Quat, Vec3};
use serde::Deserialize;

/// A 4x4 homogeneous transform's rotation must be orthonormal to rounding; beyond it the file is
/// damaged or not a transform.
const ORTHONORMAL_TOL: f64 = 1e-4;

/// One camera as read, its extrinsic as the rotation and translation of camera into IMU coordinates.
#[derive(Clone, Debug, PartialEq)]
pub struct FileCamera {
    pub intrinsic: [f64; 4],
    pub distortion: Vec<f64>,
    pub resolution: [u32; 2],
    pub r_sc: Mat3,
    pub t_sc: Vec3,
    pub td: f64,
}

impl FileCamera {
    /// The config section, with `r_bs` (`imu_to_body`) taking the IMU sensor's frame to the body's.
    pub fn section(&self, r_bs: &Mat3) -> CameraConfig {
        let q = Quat::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(r_bs * self.r_sc));
        let t = r_bs * self.t_sc;
        let mut q_b_c = [0.0; 4];
        crate::geometry::quat_to_xyzw(&q, &mut q_b_c);
        CameraConfig {
            intrinsic: self.intrinsic.to_vec(),
            distortion: self.distortion.clone(),
            resolution: self.resolution,
            q_b_c,
            t_b_c: [t.x, t.y, t.z],
            td_b_c: self.td,
        }
    }
}

#[derive(Deserialize)]
struct EurocMatrix {
    rows: usize,
    cols: usize,
    data: Vec<f64>,
}

#[derive(Deserialize)]
#[allow(non_snake_case)]
struct EurocSensor {
    T_BS: EurocMatrix,
    resolution: [u32; 2],
    #[serde(default)]
    camera_model: Option<String>,
    intrinsics: Vec<f64>,
    #[serde(default)]
    distortion_model: Option<String>,
    distortion_coefficients: Vec<f64>,
}

#[derive(Deserialize)]
#[allow(non_snake_case)]
struct KalibrCamera {
    T_cam_imu: Vec<Vec<f64>>,
    camera_model: String,
    intrinsics: Vec<f64>,
    distortion_model: String,
    distortion_coeffs: Vec<f64>,
    resolution: [u32; 2],
    #[serde(default)]
    timeshift_cam_imu: f64,
}

/// The rotation and translation of a row-major 4x4 homogeneous transform, or why not.
fn transform(m: &[f64]) -> Result<(Mat3, Vec3), String> {
    if m.len() != 16 || !m.iter().all(|x| x.is_finite()) {
        return Err(format!("a 4x4 transform needs 16 finite numbers, got {}", m.len()));
    }
    let r = Mat3::new(m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10]);
    if (r.transpose() * r - Mat3::identity()).amax() > ORTHONORMAL_TOL || (r.determinant() - 1.0).abs() > ORTHONORMAL_TOL {
        return Err("its rotation is not orthonormal with determinant +1".into());
    }
    if m[12..15].iter().any(|x| x.abs() > ORTHONORMAL_TOL) || (m[15] - 1.0).abs() > ORTHONORMAL_TOL {
        return Err(format!("its last row must be [0 0 0 1], got {:?}", &m[12..16]));
    }
    Ok((r, Vec3::new(m[3], m[7], m[11])))
}

/// Pinhole with radial-tangential coefficients (4 or 5), or none at all.
fn lens(camera_model: &str, distortion_model: &str, intrinsics: &[f64], coeffs: &[f64]) -> Result<([f64; 4], Vec<f64>), String> {
    if camera_model != "pinhole" {
        return Err(format!("camera model `{camera_model}`: only `pinhole` is modelled"));
    }
    let distortion = match distortion_model {
        "radtan" | "radial-tangential" if (4..=5).contains(&coeffs.len()) => coeffs.to_vec(),
        "none" if coeffs.iter().all(|c| *c == 0.0) => vec![0.0; 4],
        "radtan" | "radial-tangential" | "none" => {
            return Err(format!("distortion `{distortion_model}` with {} coefficients {coeffs:?}", coeffs.len()))
        }
        other => return Err(format!("distortion model `{other}`: only `radtan` (radial-tangential) is modelled")),
    };
    match intrinsics {
        [fx, fy, cx, cy] if intrinsics.iter().all(|v| v.is_finite()) && *fx > 0.0 && *fy > 0.0 => Ok(([*fx, *fy, *cx, *cy], distortion)),
        _ => Err(format!("intrinsics must be 4 finite numbers [fu fv cu cv] with positive focal lengths, got {intrinsics:?}")),
    }
}

/// A calibration file is a few kilobytes; a path to a device or a huge file is refused, not read.
const MAX_FILE_BYTES: u64 = 1 << 20;

/// The text of a calibration file: a regular file of at most `MAX_FILE_BYTES`.
pub fn read_file(path: &std::path::Path) -> Result<String, String> {
    use std::io::Read;
    let meta = std::fs::metadata(path).map_err(|e| format!("cannot read: {e}"))?;
    if !meta.is_file() || meta.len() > MAX_FILE_BYTES {
        return Err(format!("not a calibration file (a regular file of at most {MAX_FILE_BYTES} bytes)"));
    }
    let mut text = String::new();
    let file = std::fs::File::open(path).map_err(|e| format!("cannot read: {e}"))?;
    file.take(MAX_FILE_BYTES).read_to_string(&mut text).map_err(|e| format!("cannot read: {e}"))?;
    Ok(text)
}

/// YAML as OpenCV's FileStorage writes it (EuRoC's and KAIST's calibration files): its leading
/// `%YAML:1.0` directive, which a YAML 1.2 parser rejects, is dropped; `!!opencv-matrix` tags stay
/// (indexing a `Value` looks through them). The error is one line.
pub fn opencv_yaml(text: &str) -> Result<serde_yaml::Value, String> {
    let mut body = text.trim_start_matches('\u{feff}');
    while body.trim_start().starts_with('%') {
        body = body.split_once('\n').map(|(_, rest)| rest).unwrap_or("");
    }
    serde_yaml::from_str(body).map_err(|e| e.to_string().replace('\n', " "))
}

fn typed<T: serde::de::DeserializeOwned>(v: serde_yaml::Value, what: &str) -> Result<T, String> {
    serde_yaml::from_value(v).map_err(|e| format!("{what}: {}", e.to_string().replace('\n', " ")))
}

/// The cameras of one calibration file (EuRoC `sensor.yaml`: one; Kalibr camchain: cam0 and, if
/// there, cam1), or what is wrong with it in one line.
pub fn parse(text: &str) -> Result<Vec<FileCamera>, String> {
    let value = opencv_yaml(text)?;
    let map = value.as_mapping().ok_or("not a YAML mapping")?;
    let has = |k: &str| map.contains_key(serde_yaml::Value::from(k));
    if has("T_BS") {
        let s: EurocSensor = typed(value, "EuRoC sensor.yaml")?;
        if (s.T_BS.rows, s.T_BS.cols) != (4, 4) {
            return Err(format!("T_BS is {}x{}, not 4x4", s.T_BS.rows, s.T_BS.cols));
        }
        let (r_sc, t_sc) = transform(&s.T_BS.data).map_err(|e| format!("T_BS: {e}"))?;
        let model = s.camera_model.as_deref().unwrap_or("pinhole");
        let dist = s.distortion_model.as_deref().unwrap_or("radial-tangential");
        let (intrinsic, distortion) = lens(model, dist, &s.intrinsics, &s.distortion_coefficients)?;
        return Ok(vec![FileCamera { intrinsic, distortion, resolution: s.resolution, r_sc, t_sc, td: 0.0 }]);
    }
    if !has("cam0") {
        return Err("neither an EuRoC sensor.yaml (`T_BS`) nor a Kalibr camchain (`cam0`)".into());
    }
    let mut out = Vec::new();
    for name in ["cam0", "cam1"] {
        let Some(v) = map.get(serde_yaml::Value::from(name)) else { break };
        let c: KalibrCamera = typed(v.clone(), name)?;
        let rows: Vec<f64> = c.T_cam_imu.iter().flatten().copied().collect();
        if c.T_cam_imu.len() != 4 || c.T_cam_imu.iter().any(|r| r.len() != 4) {
            return Err(format!("{name}.T_cam_imu must be 4 rows of 4 numbers"));
        }
        let (r_cs, t_cs) = transform(&rows).map_err(|e| format!("{name}.T_cam_imu: {e}"))?;
        let (intrinsic, distortion) =
            lens(&c.camera_model, &c.distortion_model, &c.intrinsics, &c.distortion_coeffs).map_err(|e| format!("{name}: {e}"))?;
        if !c.timeshift_cam_imu.is_finite() {
            return Err(format!("{name}.timeshift_cam_imu must be finite"));
        }
        // T_cam_imu takes IMU coordinates into the camera's; the config wants the inverse.
        let r_sc = r_cs.transpose();
        out.push(FileCamera { intrinsic, distortion, resolution: c.resolution, r_sc, t_sc: -(r_sc * t_cs), td: c.timeshift_cam_imu });
    }
    if map.contains_key(serde_yaml::Value::from("cam2")) {
        log::warn!("the Kalibr camchain has more than two cameras: cam2 and beyond are not used");
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn data_dir() -> std::path::PathBuf {
        std::path::PathBuf::from(
            std::env::var("ICGVINS_DATA").unwrap_or_else(|_| concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data").into()),
        )
    }

    /// A Kalibr camchain written from a camera's `T_BS` (inverted, as Kalibr reports it).
    fn camchain_of(cams: &[FileCamera]) -> String {
        let mut out = String::new();
        for (k, c) in cams.iter().enumerate() {
            let r = c.r_sc.transpose();
            let t = -(r * c.t_sc);
            out += &format!("cam{k}:\n  T_cam_imu:\n");
            for i in 0..3 {
                out += &format!("  - [{:?}, {:?}, {:?}, {:?}]\n", r[(i, 0)], r[(i, 1)], r[(i, 2)], t[i]);
            }
            out += "  - [0.0, 0.0, 0.0, 1.0]\n  cam_overlaps: []\n  camera_model: pinhole\n";
            out += &format!("  distortion_coeffs: {:?}\n  distortion_model: radtan\n", c.distortion);
            out += &format!("  intrinsics: {:?}\n  resolution: {:?}\n  rostopic: /cam{k}/image_raw\n", c.intrinsic, c.resolution);
            out += &format!("  timeshift_cam_imu: {}\n", c.td);
        }
        out
    }

    /// The real EuRoC V1_01 pair: its `sensor.yaml` files, and the same pair as a Kalibr camchain,
    /// give the same cameras; the known cam0 figures come through.
    #[test]
    fn the_euroc_pair_reads_alike_from_its_sensor_files_and_a_kalibr_camchain() {
        let dir = data_dir().join("euroc_v101/mav0");
        let read = |cam: &str| match std::fs::read_to_string(dir.join(cam).join("sensor.yaml")) {
            Ok(text) => Some(parse(&text).unwrap_or_else(|e| panic!("{cam}: {e}"))),
            Err(e) if std::env::var("CI").as_deref() == Ok("true") => panic!("{cam}/sensor.yaml: {e}"),
            Err(_) => None,
        };
        let (Some(c0), Some(c1)) = (read("cam0"), read("cam1")) else { return };
        assert_eq!((c0.len(), c1.len()), (1, 1));
        let (c0, c1) = (&c0[0], &c1[0]);
        assert_eq!((c0.resolution, c0.intrinsic[0], c0.td), ([752, 480], 458.654, 0.0));
        assert!((c0.t_sc - Vec3::new(-0.0216401454975, -0.064676986768, 0.00981073058949)).norm() < 1e-12);
        // The pair's baseline, as the VI-Sensor's datasheet gives it: 11 cm.
        let baseline = (c1.t_sc - c0.t_sc).norm();
        assert!((baseline - 0.110).abs() < 0.001, "{baseline}");
        let kalibr = parse(&camchain_of(&[c0.clone(), c1.clone()])).unwrap();
        assert_eq!(kalibr.len(), 2);
        for (a, b) in kalibr.iter().zip([c0, c1]) {
            assert_eq!((a.intrinsic, &a.distortion, a.resolution, a.td), (b.intrinsic, &b.distortion, b.resolution, b.td));
            assert!((a.r_sc - b.r_sc).amax() < 1e-12 && (a.t_sc - b.t_sc).norm() < 1e-12, "{a:?} against {b:?}");
        }
        // imu_to_body turns the camera with the IMU: a body whose x is the sensor's y.
        let r_bs = Mat3::new(0.0, 1.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 1.0);
        let s = c0.section(&r_bs);
        let q = crate::geometry::quat_from_xyzw(&s.q_b_c);
        assert!((q.to_rotation_matrix().matrix() - r_bs * c0.r_sc).amax() < 1e-12);
        assert!((Vec3::from(s.t_b_c) - r_bs * c0.t_sc).norm() < 1e-15);
    }

    /// What the estimator does not model, or a damaged file, is one line naming what is wrong.
    #[test]
    fn an_unmodelled_or_damaged_calibration_is_one_line() {
        let cam = FileCamera {
            intrinsic: [458.0, 457.0, 367.0, 248.0],
            distortion: vec![-0.28, 0.07, 0.0002, 1.8e-5],
            resolution: [752, 480],
            r_sc: Mat3::identity(),
            t_sc: Vec3::new(0.1, 0.0, 0.0),
            td: 0.002,
        };
        let good = camchain_of(std::slice::from_ref(&cam));
        let back = parse(&good).unwrap();
        assert_eq!(back.len(), 1);
        assert_eq!((back[0].td, back[0].t_sc), (0.002, Vec3::new(0.1, 0.0, 0.0)));
        for (from, to, says) in [
            ("distortion_model: radtan", "distortion_model: equidistant", "equidistant"),
            ("camera_model: pinhole", "camera_model: omni", "omni"),
            ("  - [0.0, 0.0, 0.0, 1.0]\n", "", "4 rows"),
            ("intrinsics: [458.0", "intrinsics: [-458.0", "intrinsics"),
            ("cam0:", "camera0:", "neither"),
            ("T_cam_imu:\n  - [1.0", "T_cam_imu:\n  - [2.0", "orthonormal"),
            ("resolution: [752, 480]", "resolution: [752]", "cam0"),
        ] {
            assert!(good.contains(from), "{from}");
            let e = parse(&good.replacen(from, to, 1)).unwrap_err();
            assert!(e.contains(says) && !e.contains('\n'), "{to}: {e}");
        }
        assert!(parse("- 1\n- 2\n").unwrap_err().contains("mapping"));
        assert!(!parse("cam0: [\n").unwrap_err().contains('\n'));
    }
}
