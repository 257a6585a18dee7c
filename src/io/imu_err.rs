//! IMU error text (`imu_err.txt`, and the simulator's `groundtruth_biases.txt`): `t bg_x bg_y bg_z`
//! in deg/h and `ba_x ba_y ba_z` in mGal, body frame, IC-GVINS's IMU_ERR units in text.
use crate::geometry::Vec3;
use crate::imu::error_model::{DEG, HOUR, MGAL};
use std::io::Write;

pub fn write(w: &mut impl Write, t: f64, bg: &Vec3, ba: &Vec3) -> std::io::Result<()> {
    let g = bg / (DEG / HOUR);
    let a = ba / MGAL;
    writeln!(w, "{t:.6} {:.3} {:.3} {:.3} {:.2} {:.2} {:.2}", g.x, g.y, g.z, a.x, a.y, a.z)
}

/// Reads the rows back: (t, bg rad/s, ba m/s^2).
pub fn read(path: &std::path::Path) -> Result<Vec<(f64, Vec3, Vec3)>, String> {
    let mut out = Vec::new();
    let mut an = crate::anomaly::Anomalies::default();
    crate::io::text::for_each_row(path, 7, "imu_err_malformed_line", &mut an, |v, _| {
        out.push((v[0], Vec3::new(v[1], v[2], v[3]) * (DEG / HOUR), Vec3::new(v[4], v[5], v[6]) * MGAL));
    })?;
    Ok(out)
}
