//! The KAIST Complex Urban files, as the dataset documents them and its file player reads them
//! (stamps are integer nanoseconds, fields comma separated):
//! - `sensor_data/xsens_imu.csv`: stamp, q xyzw, euler xyz, gyro xyz (rad/s), accel xyz (m/s^2),
//!   magnetometer xyz: 17 fields (the dataset's first sequences carried only the 8 orientation
//!   fields, which have nothing to navigate with);
//! - `sensor_data/vrs_gps.csv`: stamp, lat, lon, UTM x, UTM y, altitude, fix state (1 single,
//!   4 RTK fixed, 5 RTK float), satellites, horizontal precision, lat std, lon std, altitude std,
//!   heading valid, magnetic heading, speed knots, speed km/h, GNVTG mode (a letter)[, orthometric
//!   altitude]: 17 or 18 fields;
//! - `global_pose.csv`: stamp and the vehicle pose [R | t] row-major (3x4) on the UTM grid, the truth;
//! - `sensor_data/stereo_stamp.csv`: one stamp per stereo pair, `image/stereo_left/<stamp>.png`;
//! - `calibration/Vehicle2*.txt`: `R: r11 .. r33` and `T: x y z`, the sensor's pose in the vehicle
//!   frame (P_vehicle = R P_sensor + T); `calibration/left.yaml`: a ROS camera_info file.
use crate::anomaly::{Anomalies, AnomalyKind};
use crate::geometry::{Mat3, Vec3};
use crate::io::IoError;
use std::io::BufRead;
use std::path::Path;

pub struct XsensSample {
    pub t: f64,
    pub gyro: Vec3,
    pub accel: Vec3,
}

pub struct VrsFix {
    pub t: f64,
    pub lat_deg: f64,
    pub lon_deg: f64,
    pub utm: (f64, f64),
    pub altitude: f64,
    pub fix_state: i64,
    /// Latitude, longitude and altitude std (m).
    pub std: Vec3,
}

/// The vehicle's pose on the UTM grid (easting, northing, up).
pub struct VehiclePose {
    pub t: f64,
    pub r_gv: Mat3,
    pub p_gv: Vec3,
}

/// A sensor's pose in the vehicle frame: P_v = r P_s + t.
#[derive(Clone, Copy, Debug)]
pub struct Extrinsic {
    pub r: Mat3,
    pub t: Vec3,
}

pub struct CameraInfo {
    pub resolution: [u32; 2],
    /// fx fy cx cy
    pub intrinsic: [f64; 4],
    /// k1 k2 p1 p2 [k3]
    pub distortion: Vec<f64>,
    /// A stereo calibration's `rectification_matrix` (the rotation into the rectified frame) and
    /// `projection_matrix` (3x4, row-major; the right camera's `P[0][3]` is `-fx b`).
    pub rectification: Option<Mat3>,
    pub projection: Option<[f64; 12]>,
}

/// Calls `f` with the comma-separated fields of every non-empty line; a line `f` rejects is counted
/// as `kind` with the reason it gives.
fn for_each_line(
    path: &Path,
    kind: AnomalyKind,
    anomalies: &mut Anomalies,
    mut f: impl FnMut(&[&str]) -> Result<(), String>,
) -> Result<usize, IoError> {
    let reader = crate::io::text::open(path)?;
    let mut rows = 0;
    for (no, line) in reader.lines().enumerate() {
        let line = line.map_err(|e| IoError::read(path, e))?;
        let l = line.trim();
        if l.is_empty() {
            continue;
        }
        let fields: Vec<&str> = l.split(',').map(str::trim).collect();
        match f(&fields) {
            Ok(()) => rows += 1,
            Err(why) => anomalies.record(kind, || format!("{}:{}: {why}: {l:.60}", path.display(), no + 1)),
        }
    }
    Ok(rows)
}

fn numbers(fields: &[&str], idx: &[usize]) -> Result<Vec<f64>, String> {
    idx.iter()
        .map(|&i| {
            let s = fields.get(i).ok_or_else(|| format!("field {} missing", i + 1))?;
            let v: f64 = s.parse().map_err(|_| format!("field {} is not a number", i + 1))?;
            if v.is_finite() {
                Ok(v)
            } else {
                Err(format!("field {} is not finite", i + 1))
            }
        })
        .collect()
}

fn stamp(fields: &[&str]) -> Result<f64, String> {
    fields.first().and_then(|s| crate::io::text::ns_to_s(s)).ok_or_else(|| "the stamp is not integer nanoseconds".to_string())
}

pub fn read_xsens(path: &Path, anomalies: &mut Anomalies) -> Result<Vec<XsensSample>, IoError> {
    let mut out = Vec::new();
    let mut orientation_only = 0usize;
    for_each_line(path, AnomalyKind::KaistImuMalformed, anomalies, |f| {
        if f.len() == 8 {
            orientation_only += 1;
            return Err("orientation only (no gyro or accelerometer fields)".into());
        }
        if f.len() < 17 {
            return Err(format!("{} fields, 17 expected", f.len()));
        }
        let t = stamp(f)?;
        let v = numbers(f, &[8, 9, 10, 11, 12, 13])?;
        out.push(XsensSample { t, gyro: Vec3::new(v[0], v[1], v[2]), accel: Vec3::new(v[3], v[4], v[5]) });
        Ok(())
    })?;
    if out.is_empty() {
        return Err(if orientation_only > 0 {
            IoError::content(path, "only orientation rows (the dataset's early 8-field format); raw gyro and accelerometer data are needed")
        } else {
            IoError::content(path, "no IMU rows")
        });
    }
    Ok(out)
}

pub fn read_vrs(path: &Path, anomalies: &mut Anomalies) -> Result<Vec<VrsFix>, IoError> {
    let mut out = Vec::new();
    for_each_line(path, AnomalyKind::KaistGnssMalformed, anomalies, |f| {
        if f.len() < 17 {
            return Err(format!("{} fields, 17 or 18 expected", f.len()));
        }
        let t = stamp(f)?;
        let v = numbers(f, &[1, 2, 3, 4, 5, 6, 9, 10, 11])?;
        out.push(VrsFix {
            t,
            lat_deg: v[0],
            lon_deg: v[1],
            utm: (v[2], v[3]),
            altitude: v[4],
            fix_state: v[5] as i64,
            std: Vec3::new(v[6], v[7], v[8]),
        });
        Ok(())
    })?;
    Ok(out)
}

pub fn read_global_pose(path: &Path, anomalies: &mut Anomalies) -> Result<Vec<VehiclePose>, IoError> {
    let mut out = Vec::new();
    for_each_line(path, AnomalyKind::KaistTruthMalformed, anomalies, |f| {
        let t = stamp(f)?;
        let v = numbers(f, &(1..13).collect::<Vec<_>>())?;
        let r_gv = Mat3::new(v[0], v[1], v[2], v[4], v[5], v[6], v[8], v[9], v[10]);
        // A truth attitude that is not a rotation would poison every ARE computed against it.
        if ((r_gv.transpose() * r_gv) - Mat3::identity()).amax() > 1e-3 || r_gv.determinant() < 0.0 {
            return Err("the 3x3 part is not a rotation".into());
        }
        out.push(VehiclePose { t, r_gv, p_gv: Vec3::new(v[3], v[7], v[11]) });
        Ok(())
    })?;
    Ok(out)
}

pub fn read_stamps(path: &Path, anomalies: &mut Anomalies) -> Result<Vec<(f64, String)>, IoError> {
    let mut out = Vec::new();
    for_each_line(path, AnomalyKind::KaistStampMalformed, anomalies, |f| {
        let t = stamp(f)?;
        out.push((t, f[0].to_string()));
        Ok(())
    })?;
    Ok(out)
}

/// `calibration/Vehicle2<Sensor>.txt`.
pub fn read_extrinsic(path: &Path) -> Result<Extrinsic, IoError> {
    let text = std::fs::read_to_string(path).map_err(|e| IoError::read(path, e))?;
    let values = |key: &str, n: usize| -> Result<Vec<f64>, IoError> {
        let line =
            text.lines().find(|l| l.trim_start().starts_with(key)).ok_or_else(|| IoError::content(path, format!("no `{key}` line")))?;
        let v: Result<Vec<f64>, _> = line.trim_start()[key.len()..].split_whitespace().map(str::parse::<f64>).collect();
        match v {
            Ok(v) if v.len() == n && v.iter().all(|x| x.is_finite()) => Ok(v),
            _ => Err(IoError::content(path, format!("`{key}` needs {n} numbers"))),
        }
    };
    let r = values("R:", 9)?;
    let t = values("T:", 3)?;
    let r = Mat3::new(r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8]);
    if ((r.transpose() * r) - Mat3::identity()).amax() > 1e-3 || r.determinant() < 0.0 {
        return Err(IoError::content(path, "R is not a rotation"));
    }
    Ok(Extrinsic { r, t: Vec3::new(t[0], t[1], t[2]) })
}

/// `calibration/left.yaml` (ROS camera_info: image_width, image_height, camera_matrix.data,
/// distortion_coefficients.data).
pub fn read_camera_info(path: &Path) -> Result<CameraInfo, IoError> {
    let text = crate::config::calibration::read_file(path).map_err(|e| IoError::content(path, e))?;
    let y = crate::config::calibration::opencv_yaml(&text).map_err(|e| IoError::content(path, e))?;
    let num = |v: &serde_yaml::Value| v.as_f64().or_else(|| v.as_i64().map(|i| i as f64));
    let list = |key: &str| -> Result<Vec<f64>, IoError> {
        let data = y
            .get(key)
            .and_then(|m| m.get("data"))
            .and_then(|d| d.as_sequence())
            .ok_or_else(|| IoError::content(path, format!("no `{key}.data`")))?;
        data.iter().map(|v| num(v).ok_or_else(|| IoError::content(path, format!("`{key}.data` holds a non-number")))).collect()
    };
    let size = |key: &str| {
        y.get(key).and_then(num).filter(|v| *v >= 1.0).map(|v| v as u32).ok_or_else(|| IoError::content(path, format!("no `{key}`")))
    };
    let k = list("camera_matrix")?;
    let d = list("distortion_coefficients")?;
    if k.len() != 9 || !(4..=5).contains(&d.len()) {
        return Err(IoError::content(path, "camera_matrix needs 9 numbers and distortion_coefficients 4 or 5"));
    }
    if !k.iter().chain(&d).all(|v| v.is_finite()) {
        return Err(IoError::content(path, "camera_matrix and distortion_coefficients must be finite"));
    }
    // The stereo pair's fields, when the file has them (a ROS stereo calibration writes both).
    let rectification = match y.get("rectification_matrix") {
        None => None,
        Some(_) => {
            let r = list("rectification_matrix")?;
            let r = (r.len() == 9).then(|| Mat3::from_row_slice(&r)).filter(|r| {
                r.iter().all(|v| v.is_finite()) && ((r.transpose() * r) - Mat3::identity()).amax() <= 1e-4 && r.determinant() > 0.0
            });
            Some(r.ok_or_else(|| IoError::content(path, "rectification_matrix is not a rotation"))?)
        }
    };
    let projection = match y.get("projection_matrix") {
        None => None,
        Some(_) => {
            let p = list("projection_matrix")?;
            let p: [f64; 12] = p.try_into().map_err(|_| IoError::content(path, "projection_matrix needs 12 numbers"))?;
            if !p.iter().all(|v| v.is_finite()) || !(p[0] > 0.0) {
                return Err(IoError::content(path, "projection_matrix needs finite numbers and a positive focal length"));
            }
            Some(p)
        }
    };
    Ok(CameraInfo {
        resolution: [size("image_width")?, size("image_height")?],
        intrinsic: [k[0], k[4], k[2], k[5]],
        distortion: d,
        rectification,
        projection,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// KAIST's calibration as ROS writes a camera_info and as OpenCV's FileStorage writes one
    /// (`%YAML:1.0`, `!!opencv-matrix` tags, `dt`): the same camera, the stereo fields included.
    #[test]
    fn a_camera_info_reads_alike_in_ros_and_opencv_form() {
        let ros = "image_width: 1280\nimage_height: 560\ncamera_name: stereo_right\ncamera_matrix:\n  rows: 3\n  cols: 3\n  data: [813.78, 0.35, 613.86, 0., 808.52, 249.41, 0., 0., 1.]\ndistortion_model: plumb_bob\ndistortion_coefficients:\n  rows: 1\n  cols: 5\n  data: [-0.05, 0.11, -0.0011, 0.0004, 0.]\nrectification_matrix:\n  rows: 3\n  cols: 3\n  data: [0.9999, 0.0136, -0.0012, -0.0136, 0.9999, 0.0009, 0.0012, -0.0009, 1.0]\nprojection_matrix:\n  rows: 3\n  cols: 4\n  data: [775.37, 0., 619.47, -368.42, 0., 775.37, 257.18, 0., 0., 0., 1., 0.]\n";
        let opencv = format!(
            "%YAML:1.0\n---\n{}",
            ros.replace("matrix:\n  rows", "matrix: !!opencv-matrix\n  rows")
                .replace("coefficients:\n  rows", "coefficients: !!opencv-matrix\n  rows")
                .replace("  data:", "  dt: d\n  data:")
        );
        assert!(opencv.matches("!!opencv-matrix").count() == 4);
        let dir = std::env::temp_dir().join(format!("icgvins-caminfo-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let read = |name: &str, text: &str| {
            let p = dir.join(name);
            std::fs::write(&p, text).unwrap();
            read_camera_info(&p).unwrap_or_else(|e| panic!("{name}: {e}"))
        };
        let (a, b) = (read("ros.yaml", ros), read("opencv.yaml", &opencv));
        std::fs::remove_dir_all(&dir).unwrap();
        assert_eq!((a.resolution, a.intrinsic, &a.distortion), (b.resolution, b.intrinsic, &b.distortion));
        assert_eq!((a.rectification, a.projection), (b.rectification, b.projection));
        assert_eq!(a.intrinsic, [813.78, 808.52, 613.86, 249.41]);
        // KAIST's pair: -P[0][3] / P[0][0] is its 47.5 cm baseline.
        let p = a.projection.unwrap();
        assert!((-p[3] / p[0] - 0.4751).abs() < 1e-4);
    }
}
