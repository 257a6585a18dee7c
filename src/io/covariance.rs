//! `covariance.txt` (`output_covariance`): after each window solve, the newest node's estimate and
//! its marginal covariance, world frame, for consistency checks against truth (`icgvins nees`).
//! Each covariance block is written as its upper triangle, row by row (xx xy xz yy yz zz).
use crate::anomaly::AnomalyKind;
use crate::estimator::window::NewestMarginal;
use crate::geometry::{quat_from_xyzw, Mat3, Quat, Vec3};
use crate::io::IoError;
use std::io::Write;

pub const HEADER: &str =
    "# t x y z qx qy qz qw vx vy vz P_pp(6) P_vv(6, nan when unheld) P_aa(6): the newest window node after each solve, \
world frame (local NED at the origin); P_aa is the attitude error as a world-frame rotation vector (R_true = Exp(e) R_est), \
blocks as upper triangles xx xy xz yy yz zz [m^2, (m/s)^2, rad^2]";

const FIELDS: usize = 29;

/// One row as read back.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    pub t: f64,
    pub p_wb: Vec3,
    pub q_wb: Quat,
    pub v_wb: Vec3,
    pub cov_p_w: Mat3,
    pub cov_v_w: Option<Mat3>,
    pub cov_att_w: Mat3,
}

fn upper(m: &Mat3) -> [f64; 6] {
    [m[(0, 0)], m[(0, 1)], m[(0, 2)], m[(1, 1)], m[(1, 2)], m[(2, 2)]]
}

fn from_upper(v: &[f64]) -> Mat3 {
    Mat3::new(v[0], v[1], v[2], v[1], v[3], v[4], v[2], v[4], v[5])
}

pub fn write(w: &mut impl Write, m: &NewestMarginal) -> std::io::Result<()> {
    let s = &m.nav;
    let c = s.q_wb.coords;
    write!(
        w,
        "{:.9} {:.6} {:.6} {:.6} {:.9} {:.9} {:.9} {:.9} {:.6} {:.6} {:.6}",
        s.t, s.p_wb.x, s.p_wb.y, s.p_wb.z, c.x, c.y, c.z, c.w, s.v_wb.x, s.v_wb.y, s.v_wb.z
    )?;
    let v = m.cov_v_w.as_ref().map(upper).unwrap_or([f64::NAN; 6]);
    for x in upper(&m.cov_p_w).iter().chain(v.iter()).chain(upper(&m.cov_att_w).iter()) {
        write!(w, " {x:.6e}")?;
    }
    writeln!(w)
}

/// Reads the rows back. The file is written by this program, so a row that is not 29 numbers is an
/// error (a truncated or foreign file), not a skip.
pub fn read(path: &std::path::Path) -> Result<Vec<Row>, IoError> {
    const KIND: AnomalyKind = AnomalyKind::CovarianceMalformedLine;
    let mut out = Vec::new();
    let mut an = crate::anomaly::Anomalies::quiet();
    crate::io::text::for_each_row(path, FIELDS, KIND, &mut an, |v, _| {
        let v_block = &v[17..23];
        out.push(Row {
            t: v[0],
            p_wb: Vec3::new(v[1], v[2], v[3]),
            q_wb: quat_from_xyzw(&v[4..8]),
            v_wb: Vec3::new(v[8], v[9], v[10]),
            cov_p_w: from_upper(&v[11..17]),
            cov_v_w: v_block.iter().all(|x| x.is_finite()).then(|| from_upper(v_block)),
            cov_att_w: from_upper(&v[23..29]),
        });
    })?;
    match an.count(KIND) {
        0 => Ok(out),
        n => Err(IoError::content(path, format!("{n} rows are not the {FIELDS} numbers of `covariance.txt`"))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::imu::NavState;

    #[test]
    fn a_row_reads_back_as_written() {
        let a = Mat3::new(4.0, 0.5, -0.25, 0.5, 2.0, 0.125, -0.25, 0.125, 1.0) * 1e-4;
        let nav = NavState {
            t: 12.5,
            p_wb: Vec3::new(1.0, -2.0, 3.0),
            q_wb: Quat::from_axis_angle(&Vec3::z_axis(), 0.3),
            v_wb: Vec3::new(0.5, 0.25, -0.125),
            bg: Vec3::zeros(),
            ba: Vec3::zeros(),
        };
        let dir = std::env::temp_dir().join(format!("icgvins-cov-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("covariance.txt");
        let mut buf = Vec::new();
        writeln!(buf, "{HEADER}").unwrap();
        write(&mut buf, &NewestMarginal { nav, cov_p_w: a, cov_v_w: Some(a * 2.0), cov_att_w: a * 3.0 }).unwrap();
        write(&mut buf, &NewestMarginal { nav, cov_p_w: a, cov_v_w: None, cov_att_w: a }).unwrap();
        std::fs::write(&path, &buf).unwrap();
        let rows = read(&path).unwrap();
        assert_eq!(rows.len(), 2);
        assert!((rows[0].cov_att_w - a * 3.0).norm() < 1e-12);
        assert!((rows[0].cov_v_w.unwrap() - a * 2.0).norm() < 1e-12);
        assert!(rows[1].cov_v_w.is_none());
        assert!((rows[0].q_wb.angle_to(&nav.q_wb)) < 1e-8 && (rows[0].p_wb - nav.p_wb).norm() < 1e-6);
        std::fs::write(&path, "1 2 3\n").unwrap();
        assert!(read(&path).is_err(), "a short row is an error");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
