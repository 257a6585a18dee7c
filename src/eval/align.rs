//! Umeyama's least-squares rigid alignment (no scale), as evo's `align(correct_scale=False)`.
use crate::geometry::{Mat3, Quat, Vec3};
use nalgebra::Rotation3;

/// The rotation and translation with `dst ~ R src + t`.
pub fn umeyama_se3(src: &[Vec3], dst: &[Vec3]) -> Option<(Quat, Vec3)> {
    if src.len() != dst.len() || src.len() < 3 {
        return None;
    }
    let n = src.len() as f64;
    let ms = src.iter().sum::<Vec3>() / n;
    let md = dst.iter().sum::<Vec3>() / n;
    let mut cov = Mat3::zeros();
    for (s, d) in src.iter().zip(dst) {
        cov += (d - md) * (s - ms).transpose();
    }
    cov /= n;
    let svd = cov.svd(true, true);
    let (u, vt) = (svd.u?, svd.v_t?);
    let mut s = Mat3::identity();
    if u.determinant() * vt.determinant() < 0.0 {
        s[(2, 2)] = -1.0;
    }
    let r = u * s * vt;
    let q = Quat::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    Some((q, md - r * ms))
}
