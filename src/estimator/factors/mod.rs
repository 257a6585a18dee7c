//! The factors of the sliding window (eq. 3): IMU preintegration (eq. 4), visual reprojection (eq. 5),
//! GNSS-RTK (eq. 6), the linear prior left by marginalization and the history's relative poses. Each is tested against central differences through the
//! manifold plus (`solver::factor::max_relative_jacobian_error`).
pub mod gnss;
pub mod imu;
pub mod prior;
pub mod relative_poses;
pub mod reprojection;

pub use gnss::{GnssFactor, GnssFrameFactor};
pub use imu::ImuFactor;
pub use prior::{LinearPrior, WorldBlock};
pub use relative_poses::RelativePosesFactor;
pub use reprojection::{FeatureObs, ReprojectionFactor, SameFrameStereoFactor};

#[cfg(test)]
pub(crate) mod test_states {
    //! Random but plausible states for Jacobian tests.
    use crate::geometry::{exp_so3, Quat, Vec3};
    use rand::{rngs::StdRng, Rng};

    pub fn rvec(rng: &mut StdRng, s: f64) -> Vec3 {
        Vec3::new(rng.gen_range(-s..s), rng.gen_range(-s..s), rng.gen_range(-s..s))
    }

    pub fn quat(rng: &mut StdRng) -> Quat {
        exp_so3(&rvec(rng, 2.0))
    }

    pub fn pose(p: &Vec3, q: &Quat) -> [f64; 7] {
        crate::geometry::pose_block(p, q)
    }
}
