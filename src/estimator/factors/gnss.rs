//! GNSS-RTK position factor of eq. (6): `r = p_wb + R_wb l_b - p_gnss_w`, whitened by the fix's
//! (possibly inflated) standard deviations in the world (NED) axes.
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimator::factors::test_states::*;
    use crate::solver::factor::max_relative_jacobian_error;
    use rand::SeedableRng;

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
}
