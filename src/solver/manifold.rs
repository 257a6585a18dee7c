//! The pose manifold `[p(3), q(4) xyzw]` with tangent `[dp, dtheta]`: `p + dp`, `q * Exp(dtheta)`
//! (the convention of `geometry::rotation`). Ceres calls these through the bridge; tests and the
//! marginalization call them directly, so there is one plus in the crate.
use crate::geometry::{exp_so3, log_so3, quat_from_xyzw, quat_to_xyzw, vec3};

pub fn pose_plus(x: &[f64], delta: &[f64], out: &mut [f64]) -> bool {
    if x.len() < 7 || delta.len() < 6 || out.len() < 7 {
        return false;
    }
    for i in 0..3 {
        out[i] = x[i] + delta[i];
    }
    let q = quat_from_xyzw(&x[3..7]) * exp_so3(&vec3(&delta[3..6]));
    quat_to_xyzw(&q, &mut out[3..7]);
    true
}

/// `y - x` in the tangent of x: `[py - px, Log(qx^-1 qy)]`.
pub fn pose_minus(y: &[f64], x: &[f64], out: &mut [f64]) -> bool {
    if x.len() < 7 || y.len() < 7 || out.len() < 6 {
        return false;
    }
    for i in 0..3 {
        out[i] = y[i] - x[i];
    }
    let d = log_so3(&(quat_from_xyzw(&x[3..7]).inverse() * quat_from_xyzw(&y[3..7])));
    out[3..6].copy_from_slice(d.as_slice());
    true
}
