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
