//! GNSS-RTK position factor of eq. (6): `r = p_wb + R_wb l_b - p_gnss_w`, whitened by the fix's
//! (possibly inflated) standard deviations in the world (NED) axes; and seed 002's eq. (5), the same
//! fix against a node in the camera/IMU start frame W through the 4-DoF transform to the GNSS frame G
//! (`GnssFrameFactor`), while that transform is a variable of the window.
use crate::geometry::{quat_from_xyzw, skew, vec3, Vec3};
use crate::solver::factor::{put, BlockKind, Factor};
use nalgebra::SMatrix;

#[derive(Clone, Debug)]
pub struct GnssFactor {
    pub p_w: Vec3,
    pub std: Vec3,
    pub lever_b: Vec3,
}

impl Factor for GnssFactor {
    fn num_residuals(&self) -> usize {
        3
    }
    fn blocks(&self) -> &[BlockKind] {
        &[BlockKind::Pose]
    }
    fn evaluate(&self, params: &[&[f64]], residuals: &mut [f64], jacobians: &mut [Option<&mut [f64]>]) -> bool {
        let x = params[0];
        let p = vec3(x);
        let q = quat_from_xyzw(&x[3..7]);
        let r = p + q * self.lever_b - self.p_w;
        let w = Vec3::new(1.0 / self.std.x, 1.0 / self.std.y, 1.0 / self.std.z);
        for i in 0..3 {
            residuals[i] = r[i] * w[i];
        }
        if let Some(j) = jacobians[0].as_deref_mut() {
            let d = SMatrix::<f64, 3, 3>::from_diagonal(&w);
            let rm = q.to_rotation_matrix().into_inner();
            put(j, 6, 0, 0, &d);
            put(j, 6, 0, 3, &(d * (-rm * skew(&self.lever_b))));
        }
        true
    }
}

/// Seed 002 eq. (5): `r = Rz(yaw) (p_wb + R_wb l_b) + t_gw - p_gnss_g` on a node in W and the
/// transform `[yaw, t_gw]` (`x_G = Rz(yaw) x_W + t_gw`), whitened as `GnssFactor` is. Only the yaw
/// of the transform is free: W is gravity-aligned, as G (local NED) is.
#[derive(Clone, Debug)]
pub struct GnssFrameFactor {
    pub p_g: Vec3,
    pub std: Vec3,
    pub lever_b: Vec3,
}

impl Factor for GnssFrameFactor {
    fn num_residuals(&self) -> usize {
        3
    }
    fn blocks(&self) -> &[BlockKind] {
        &[BlockKind::Pose, BlockKind::Vector(4)]
    }
    fn evaluate(&self, params: &[&[f64]], residuals: &mut [f64], jacobians: &mut [Option<&mut [f64]>]) -> bool {
        let (x, g) = (params[0], params[1]);
        let q = quat_from_xyzw(&x[3..7]);
        let a_w = vec3(x) + q * self.lever_b;
        let rz = crate::geometry::rot_z(g[0]).to_rotation_matrix().into_inner();
        let a_g = rz * a_w;
        let r = a_g + vec3(&g[1..4]) - self.p_g;
        let w = Vec3::new(1.0 / self.std.x, 1.0 / self.std.y, 1.0 / self.std.z);
        for i in 0..3 {
            residuals[i] = r[i] * w[i];
        }
        let d = SMatrix::<f64, 3, 3>::from_diagonal(&w);
        if let Some(j) = jacobians[0].as_deref_mut() {
            let rm = q.to_rotation_matrix().into_inner();
            put(j, 6, 0, 0, &(d * rz));
            put(j, 6, 0, 3, &(d * rz * (-rm * skew(&self.lever_b))));
        }
        if let Some(j) = jacobians.get_mut(1).and_then(|j| j.as_deref_mut()) {
            // d(Rz(yaw) a)/d yaw = e_z x (Rz a).
            let dyaw = d * Vec3::z().cross(&a_g);
            put(j, 4, 0, 0, &dyaw);
            put(j, 4, 0, 1, &d);
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimator::factors::test_states::*;
    use crate::solver::factor::max_relative_jacobian_error;
    use rand::{Rng, SeedableRng};

    #[test]
    fn jacobians_match_central_differences() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        for _ in 0..20 {
            let f = GnssFactor { p_w: rvec(&mut rng, 50.0), std: Vec3::new(0.02, 0.03, 0.05), lever_b: rvec(&mut rng, 1.0) };
            let x = pose(&rvec(&mut rng, 50.0), &quat(&mut rng));
            let e = max_relative_jacobian_error(&f, &[&x], 1e-6);
            assert!(e < 1e-4, "relative error {e}");
        }
    }

    #[test]
    fn frame_factor_jacobians_match_central_differences() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(8);
        for _ in 0..20 {
            let f = GnssFrameFactor { p_g: rvec(&mut rng, 50.0), std: Vec3::new(0.02, 0.03, 0.05), lever_b: rvec(&mut rng, 1.0) };
            let x = pose(&rvec(&mut rng, 50.0), &quat(&mut rng));
            let t = rvec(&mut rng, 20.0);
            let g = [rng.gen_range(-3.0..3.0), t.x, t.y, t.z];
            let e = max_relative_jacobian_error(&f, &[&x, &g], 1e-6);
            assert!(e < 1e-4, "relative error {e}");
        }
    }

    /// At the transform that maps W onto G the frame factor is the world factor.
    #[test]
    fn frame_factor_at_the_true_transform_is_the_world_factor() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(9);
        let (yaw, t) = (0.7, Vec3::new(3.0, -4.0, 0.5));
        let rz = crate::geometry::rot_z(yaw);
        let lever_b = rvec(&mut rng, 1.0);
        let (p_w, q_w) = (rvec(&mut rng, 50.0), quat(&mut rng));
        let p_g = rvec(&mut rng, 50.0);
        let std = Vec3::new(0.02, 0.03, 0.05);
        let mut r_frame = [0.0; 3];
        GnssFrameFactor { p_g, std, lever_b }.evaluate(&[&pose(&p_w, &q_w), &[yaw, t.x, t.y, t.z]], &mut r_frame, &mut [None, None]);
        let mut r_world = [0.0; 3];
        GnssFactor { p_w: p_g, std, lever_b }.evaluate(&[&pose(&(rz * p_w + t), &(rz * q_w))], &mut r_world, &mut [None]);
        for i in 0..3 {
            assert!((r_frame[i] - r_world[i]).abs() < 1e-9, "{r_frame:?} against {r_world:?}");
        }
    }
}
