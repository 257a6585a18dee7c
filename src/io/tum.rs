//! TUM trajectories: `t x y z qx qy qz qw`.
use super::text::for_each_row;
use crate::anomaly::{Anomalies, AnomalyKind};
use crate::geometry::{quat_from_xyzw, Quat, Vec3};
use crate::io::IoError;
use std::io::Write;
use std::path::Path;

pub type Pose = (f64, Vec3, Quat);

pub fn read(path: &Path, anomalies: &mut Anomalies) -> Result<Vec<Pose>, IoError> {
    let mut out = Vec::new();
    for_each_row(path, 8, AnomalyKind::TumMalformedLine, anomalies, |v, _| {
        out.push((v[0], Vec3::new(v[1], v[2], v[3]), quat_from_xyzw(&v[4..8])));
    })?;
    Ok(out)
}

pub fn write_pose(w: &mut impl Write, t: f64, p: &Vec3, q: &Quat) -> std::io::Result<()> {
    let c = q.coords;
    writeln!(w, "{t:.9} {:.6} {:.6} {:.6} {:.9} {:.9} {:.9} {:.9}", p.x, p.y, p.z, c.x, c.y, c.z, c.w)
}
