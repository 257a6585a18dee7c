//! The crate's one rotation convention, written down once.
//!
//! - Quaternions are Hamilton and unit. `q_ab` (and `r_ab`, its matrix) rotates a vector from frame b into
//!   frame a: `v_a = q_ab * v_b`. So `q_wb` is the body attitude in the world frame.
//! - Storage (parameter blocks, files, TUM, IC-GVINS configs): `[x, y, z, w]`, the order of nalgebra's
//!   `coords`, Eigen and TUM.
//! - Perturbations are on the right, in the body frame: `q = q_hat * Exp(dtheta)`. Pose blocks are
//!   `[p(3), q(4)]` with the tangent `[dp, dtheta]`, `p = p_hat + dp`.
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

pub type Quat = UnitQuaternion<f64>;
pub type Vec3 = Vector3<f64>;
pub type Mat3 = Matrix3<f64>;

/// The skew-symmetric matrix with `skew(a) * b = a x b`.
pub fn skew(v: &Vec3) -> Mat3 {
    Mat3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// SO(3) exponential of a rotation vector.
pub fn exp_so3(v: &Vec3) -> Quat {
    Quat::from_scaled_axis(*v)
}

/// SO(3) logarithm: the rotation vector, angle in [0, pi].
pub fn log_so3(q: &Quat) -> Vec3 {
    // Take the short way round: q and -q are the same rotation.
    let q = if q.w < 0.0 { Quat::new_unchecked(-q.into_inner()) } else { *q };
    q.scaled_axis()
}

/// The right Jacobian of SO(3): `Exp(v + d) ~ Exp(v) Exp(Jr(v) d)`.
pub fn right_jacobian(v: &Vec3) -> Mat3 {
    let t = v.norm();
    let s = skew(v);
    if t < 1e-8 {
        return Mat3::identity() - 0.5 * s;
    }
    Mat3::identity() - (1.0 - t.cos()) / (t * t) * s + (t - t.sin()) / (t * t * t) * s * s
}

/// The inverse of the right Jacobian: `Log(Exp(v) Exp(d)) ~ v + Jr^-1(v) d`.
pub fn right_jacobian_inv(v: &Vec3) -> Mat3 {
    let t = v.norm();
    let s = skew(v);
    if t < 1e-8 {
        return Mat3::identity() + 0.5 * s;
    }
    Mat3::identity() + 0.5 * s + (1.0 / (t * t) - (1.0 + t.cos()) / (2.0 * t * t.sin())) * s * s
}

/// d vec(q (x) [1, a/2]) / d a times 2, i.e. the lower-right block of the left-product matrix of `q`:
/// `w I + [v]x`. Used for Jacobians of `2 vec(q_err)` attitude residuals.
pub fn quat_left_vec(q: &Quat) -> Mat3 {
    Mat3::identity() * q.w + skew(&q.vector().into_owned())
}

/// The lower-right block of the right-product matrix of `q`: `w I - [v]x`.
pub fn quat_right_vec(q: &Quat) -> Mat3 {
    Mat3::identity() * q.w - skew(&q.vector().into_owned())
}

/// Reads `[x, y, z, w]`, normalising (parameter blocks drift off the unit sphere in floating point).
pub fn quat_from_xyzw(s: &[f64]) -> Quat {
    UnitQuaternion::from_quaternion(Quaternion::new(s[3], s[0], s[1], s[2]))
}

/// A pose parameter block `[x, y, z, qx, qy, qz, qw]` (the window's pose, extrinsic and stereo
/// blocks).
pub fn pose_block(p: &Vec3, q: &Quat) -> [f64; 7] {
    let mut x = [0.0; 7];
    x[..3].copy_from_slice(p.as_slice());
    quat_to_xyzw(q, &mut x[3..]);
    x
}

/// Writes `[x, y, z, w]`.
pub fn quat_to_xyzw(q: &Quat, out: &mut [f64]) {
    let c = q.coords;
    out[..4].copy_from_slice(&[c.x, c.y, c.z, c.w]);
}

/// Vector from the first three values of a slice.
pub fn vec3(s: &[f64]) -> Vec3 {
    Vec3::new(s[0], s[1], s[2])
}

/// A rotation about the world z (down in NED) axis: the yaw that 4-DoF alignments solve for.
pub fn rot_z(yaw: f64) -> Quat {
    Quat::from_axis_angle(&Vector3::z_axis(), yaw)
}

/// The rotation about the world's down (z) axis that takes attitude `from` to `to` (rad): the heading
/// difference of two world-frame attitudes, whatever their tilt.
pub fn yaw_between(from: &Quat, to: &Quat) -> f64 {
    let d = (to * from.inverse()).to_rotation_matrix();
    let m = d.matrix();
    (m[(1, 0)] - m[(0, 1)]).atan2(m[(0, 0)] + m[(1, 1)])
}

/// Roll, pitch, yaw (rad) of `q_nb` for an FRD body in NED, the convention of IC-GVINS's nav output.
pub fn euler_zyx(q: &Quat) -> Vec3 {
    let r = q.to_rotation_matrix();
    let m = r.matrix();
    let pitch = (-m[(2, 0)]).clamp(-1.0, 1.0).asin();
    let roll = m[(2, 1)].atan2(m[(2, 2)]);
    let yaw = m[(1, 0)].atan2(m[(0, 0)]);
    Vec3::new(roll, pitch, yaw)
}

/// The rotation that takes unit vector `a` onto unit vector `b` by the shortest arc.
pub fn rotation_between(a: &Vec3, b: &Vec3) -> Quat {
    UnitQuaternion::rotation_between(a, b).unwrap_or_else(|| {
        // Opposite vectors: turn half way round any axis normal to a.
        let axis = if a.x.abs() < 0.9 { a.cross(&Vec3::x()) } else { a.cross(&Vec3::y()) };
        Quat::from_axis_angle(&nalgebra::Unit::new_normalize(axis), std::f64::consts::PI)
    })
}

#[cfg(test)]
mod tests {

    #[test]
    fn yaw_between_is_the_heading_change_whatever_the_tilt() {
        let tilted = Quat::from_axis_angle(&Vector3::x_axis(), 0.4) * Quat::from_axis_angle(&Vector3::y_axis(), -0.2);
        let turned = rot_z(0.3) * tilted;
        assert!((yaw_between(&tilted, &turned) - 0.3).abs() < 1e-12);
        assert!((yaw_between(&turned, &tilted) + 0.3).abs() < 1e-12);
    }
    use super::*;

    #[test]
    fn right_jacobian_matches_exp_expansion() {
        let v = Vec3::new(0.3, -0.2, 0.5);
        let d = Vec3::new(1e-6, -2e-6, 0.5e-6);
        let lhs = exp_so3(&(v + d));
        let rhs = exp_so3(&v) * exp_so3(&(right_jacobian(&v) * d));
        assert!(lhs.angle_to(&rhs) < 1e-11);
        let back = log_so3(&(exp_so3(&v) * exp_so3(&d)));
        assert!((back - (v + right_jacobian_inv(&v) * d)).norm() < 1e-11);
    }

    #[test]
    fn storage_order_is_xyzw() {
        let q = exp_so3(&Vec3::new(0.1, 0.2, 0.3));
        let mut s = [0.0; 4];
        quat_to_xyzw(&q, &mut s);
        assert_eq!(s[3], q.w);
        assert!(quat_from_xyzw(&s).angle_to(&q) < 1e-15);
        // q_ab rotates b-vectors into a: the x axis turned 90 deg about z is the y axis.
        let r = rot_z(std::f64::consts::FRAC_PI_2);
        assert!((r * Vec3::x() - Vec3::y()).norm() < 1e-15);
    }

    #[test]
    fn euler_round_trip() {
        let q = Quat::from_euler_angles(0.1, -0.2, 2.5);
        let e = euler_zyx(&q);
        assert!((e - Vec3::new(0.1, -0.2, 2.5)).norm() < 1e-12);
    }
}
