//! EuRoC ASL files: `imu0/data.csv` (t[ns], gyro xyz, accel xyz) and `state_groundtruth_estimate0`
//! (t[ns], p xyz, q wxyz, ...).
use super::text::for_each_row;
use crate::anomaly::{Anomalies, AnomalyKind};
use crate::geometry::{Quat, Vec3};
use crate::io::IoError;
use crate::measurements::RawImu;
use nalgebra::Quaternion;
use std::path::Path;

/// The row's first field as nanoseconds (a float's value when it is not an integer).
fn ns_to_s(v: f64, raw: &str) -> f64 {
    let first = raw.split(|c: char| c == ',' || c.is_whitespace()).next().unwrap_or("");
    super::text::ns_to_s(first).unwrap_or(v * 1e-9)
}

pub fn read_imu(path: &Path, anomalies: &mut Anomalies) -> Result<Vec<RawImu>, IoError> {
    let mut out = Vec::new();
    for_each_row(path, 7, AnomalyKind::ImuMalformedLine, anomalies, |v, raw| {
        out.push(RawImu::Rate { t: ns_to_s(v[0], raw), gyro: Vec3::new(v[1], v[2], v[3]), accel: Vec3::new(v[4], v[5], v[6]) });
    })?;
    Ok(out)
}

/// Ground truth poses (t, p, q) from an EuRoC ASL ground-truth CSV.
pub fn read_groundtruth(path: &Path, anomalies: &mut Anomalies) -> Result<Vec<(f64, Vec3, Quat)>, IoError> {
    let mut out = Vec::new();
    for_each_row(path, 8, AnomalyKind::GtMalformedLine, anomalies, |v, raw| {
        let q = Quat::from_quaternion(Quaternion::new(v[4], v[5], v[6], v[7]));
        out.push((ns_to_s(v[0], raw), Vec3::new(v[1], v[2], v[3]), q));
    })?;
    Ok(out)
}

/// A camera of an EuRoC `mav0/camN/sensor.yaml`: its pinhole radial-tangential model and `T_BS` as
/// the extrinsic (`P_b = R_bc P_c + t_bc`, the body being EuRoC's IMU frame).
pub fn read_camera_sensor(path: &Path) -> Result<(crate::vision::Camera, crate::geometry::Extrinsic), IoError> {
    let text = crate::config::calibration::read_file(path).map_err(|e| IoError::content(path, e))?;
    let cams = crate::config::calibration::parse(&text).map_err(|e| IoError::content(path, e))?;
    let [cam] = cams.as_slice() else {
        return Err(IoError::content(path, format!("{} cameras where a sensor.yaml has one", cams.len())));
    };
    crate::config::camera_of("camera", &cam.section(&crate::geometry::Mat3::identity())).map_err(|e| IoError::content(path, e))
}

#[cfg(test)]
mod sensor_tests {
    use super::*;

    #[test]
    fn a_camera_sensor_yaml_reads_and_a_damaged_one_is_an_error() {
        let dir = std::env::temp_dir().join(format!("icgvins-sensor-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let good = "%YAML:1.0\nsensor_type: camera\nT_BS:\n  cols: 4\n  rows: 4\n  data: [0.0, -1.0, 0.0, 0.1,\n         1.0, 0.0, 0.0, 0.2,\n         0.0, 0.0, 1.0, 0.3,\n         0.0, 0.0, 0.0, 1.0]\nrate_hz: 20\nresolution: [752, 480]\nintrinsics: [457.5, 456.1, 380.0, 255.2] #fu, fv, cu, cv\ndistortion_model: radial-tangential\ndistortion_coefficients: [-0.28, 0.07, -0.0001, -3.5e-05]\n";
        let p = dir.join("sensor.yaml");
        std::fs::write(&p, good).unwrap();
        let (cam, ex) = read_camera_sensor(&p).unwrap();
        assert_eq!((cam.width, cam.height, cam.fx, cam.cy), (752, 480, 457.5, 255.2));
        assert_eq!(ex.t_bc, Vec3::new(0.1, 0.2, 0.3));
        assert!((ex.q_bc * Vec3::x() - Vec3::y()).norm() < 1e-12, "the camera's x is the body's y");
        // Windows line ends and a non-ASCII comment read the same.
        std::fs::write(&p, good.replace('\n', "\r\n").replace("#fu", "# focale \u{e9}\u{e9} fu")).unwrap();
        assert_eq!(read_camera_sensor(&p).unwrap().0, cam);
        for (from, to) in
            [("1.0, 0.0, 0.0, 0.2", "2.0, 0.0, 0.0, 0.2"), ("[752, 480]", "[752]"), ("intrinsics", "intrinsic_s"), ("]\nrate", "\nrate")]
        {
            std::fs::write(&p, good.replace(from, to)).unwrap();
            let e = read_camera_sensor(&p).unwrap_err().to_string();
            assert!(!e.contains('\n') && e.contains("sensor.yaml"), "{to}: {e}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
