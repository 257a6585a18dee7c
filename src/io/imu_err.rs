//! IMU error text (`imu_err.txt`, and the simulator's `groundtruth_biases.txt`): `t bg_x bg_y bg_z`
//! in deg/h and `ba_x ba_y ba_z` in mGal, body frame, IC-GVINS's IMU_ERR units in text.
use crate::anomaly::AnomalyKind;
use crate::geometry::Vec3;
use crate::imu::error_model::{DEG, HOUR, MGAL};
use crate::io::IoError;
use std::io::Write;

pub fn write(w: &mut impl Write, t: f64, bg: &Vec3, ba: &Vec3) -> std::io::Result<()> {
    let g = bg / (DEG / HOUR);
    let a = ba / MGAL;
    writeln!(w, "{t:.6} {:.3} {:.3} {:.3} {:.2} {:.2} {:.2}", g.x, g.y, g.z, a.x, a.y, a.z)
}

/// Reads the rows back: (t, bg rad/s, ba m/s^2). These files are written by this program, so a row
/// that is not 7 numbers is an error (a truncated or foreign file), not a skip.
pub fn read(path: &std::path::Path) -> Result<Vec<(f64, Vec3, Vec3)>, IoError> {
    const KIND: AnomalyKind = AnomalyKind::ImuErrMalformedLine;
    let mut out = Vec::new();
    let mut an = crate::anomaly::Anomalies::quiet();
    crate::io::text::for_each_row(path, 7, KIND, &mut an, |v, _| {
        out.push((v[0], Vec3::new(v[1], v[2], v[3]) * (DEG / HOUR), Vec3::new(v[4], v[5], v[6]) * MGAL));
    })?;
    match an.count(KIND) {
        0 => Ok(out),
        n => Err(IoError::content(path, format!("{n} rows are not `t bg_x bg_y bg_z ba_x ba_y ba_z`"))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_round_trip_and_a_bad_row_is_an_error() {
        let dir = std::env::temp_dir().join(format!("icgvins_imu_err_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("imu_err.txt");
        let (bg, ba) = (Vec3::new(1e-4, -2e-4, 3e-4), Vec3::new(0.13, -0.02, 0.005));
        let mut text = b"# header\n".to_vec();
        write(&mut text, 12.5, &bg, &ba).unwrap();
        std::fs::write(&path, &text).unwrap();
        let rows = read(&path).unwrap();
        assert_eq!(rows.len(), 1);
        assert!((rows[0].1 - bg).norm() < 1e-6 && (rows[0].2 - ba).norm() < 1e-6, "{rows:?}");
        text.extend_from_slice(b"13.0 1 2 3\n");
        std::fs::write(&path, &text).unwrap();
        let err = read(&path).unwrap_err().to_string();
        assert!(err.contains("1 rows"), "{err}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
