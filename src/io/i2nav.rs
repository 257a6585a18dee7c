//! i2Nav / KF-GINS text formats: IMU increments (`t dtheta_xyz[rad] dvel_xyz[m/s]`) and GNSS
//! positions (`t lat[deg] lon[deg] h[m] std_n std_e std_d [m]`).
use super::text::for_each_row;
use crate::anomaly::{Anomalies, AnomalyKind};
use crate::geo::Geodetic;
use crate::geometry::Vec3;
use crate::io::IoError;
use crate::measurements::{GeodeticFix, RawImu};
use std::path::Path;

pub fn read_imu(path: &Path, anomalies: &mut Anomalies) -> Result<Vec<RawImu>, IoError> {
    let mut out = Vec::new();
    for_each_row(path, 7, AnomalyKind::ImuMalformedLine, anomalies, |v, _| {
        out.push(RawImu::Increment { t: v[0], dtheta: Vec3::new(v[1], v[2], v[3]), dvel: Vec3::new(v[4], v[5], v[6]) });
    })?;
    Ok(out)
}

pub fn read_gnss(path: &Path, anomalies: &mut Anomalies) -> Result<Vec<GeodeticFix>, IoError> {
    let mut out = Vec::new();
    for_each_row(path, 7, AnomalyKind::GnssMalformedLine, anomalies, |v, _| {
        out.push(GeodeticFix { t: v[0], pos: Geodetic::from_degrees(v[1], v[2], v[3]), std_ned: Vec3::new(v[4], v[5], v[6]) });
    })?;
    Ok(out)
}
