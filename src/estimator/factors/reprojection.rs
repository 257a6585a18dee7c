//! The visual reprojection factor of eq. (5), in the unit camera frame: a landmark with inverse depth
//! `rho` in its first observing keyframe i, seen in keyframe j. The residual is the difference of the
//! predicted and the observed unit rays projected on two orthogonal bases `b1`, `b2` of the observed
//! ray's tangent plane, whitened by `f / sigma_px`.
//!
//! Blocks: `[Pose_i, Pose_j, Extrinsic (t_bc, q_bc), rho (1), td (1)]`. The time offset enters through
//! the feature velocities: a feature measured at camera time `t_c` was at `uv - (td - td_k) v` when the
//! node's pose (taken at `t_c + td_k`) is at `t_c + td` (VINS-Mono's model; `td_k` is the offset the node
//! was created with). The tangent basis is taken at the raw observed ray, so it is a constant of the
//! factor and the Jacobians are exact.
//!
//! Stereo (issue 20): with `cam1` the observation in keyframe j is cam1's, the landmark carried
//! from cam0 into cam1 by the pair's calibration (`x_c1 = R_10 x_c0 + t_10`, a sixth block
//! `[t_10, q_10]`, estimated or held constant by the window); a cam1 observation in the anchor
//! keyframe itself is `SameFrameStereoFactor` (its pose cancels).
use crate::geometry::{quat_from_xyzw, skew, vec3, Mat3, Vec3};
use crate::solver::factor::{put, BlockKind, Factor};
use crate::vision::Vec2;
use nalgebra::{SMatrix, Vector2};

/// A feature in a keyframe: normalized undistorted coordinates, their velocity (1/s) and the time
/// offset of the node it belongs to; with a stereo pair, cam1's normalized coordinates of the same
/// feature in the same exposure (the factors take one camera's `uv` each).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FeatureObs {
    pub uv: Vec2,
    pub velocity: Vec2,
    pub td: f64,
    pub uv1: Option<Vec2>,
}

#[derive(Clone, Debug)]
pub struct ReprojectionFactor {
    pub i: FeatureObs,
    pub j: FeatureObs,
    /// `f / sigma` in 1 / (normalized units): focal length (px) over the pixel noise (px).
    pub weight: f64,
    basis: SMatrix<f64, 3, 2>,
    /// Stereo: keyframe j's observation is cam1's, through the sixth block `[t_10, q_10]`.
    stereo: bool,
}

const BLOCKS: [BlockKind; 5] = [BlockKind::Pose, BlockKind::Pose, BlockKind::Pose, BlockKind::Vector(1), BlockKind::Vector(1)];
const STEREO_BLOCKS: [BlockKind; 6] =
    [BlockKind::Pose, BlockKind::Pose, BlockKind::Pose, BlockKind::Vector(1), BlockKind::Vector(1), BlockKind::Pose];

/// `(R_10, t_10)` of a `[t_10, q_10]` block.
fn pair_of(x: &[f64]) -> (Mat3, Vec3) {
    (quat_from_xyzw(&x[3..7]).to_rotation_matrix().into_inner(), vec3(x))
}

/// Two orthonormal vectors spanning the plane orthogonal to the unit vector `n`.
fn tangent_basis(n: &Vec3) -> SMatrix<f64, 3, 2> {
    let a = if n.x.abs() < 0.9 { Vec3::x() } else { Vec3::y() };
    let b1 = (a - n * n.dot(&a)).normalize();
    let b2 = n.cross(&b1);
    SMatrix::<f64, 3, 2>::from_columns(&[b1, b2])
}

/// d(x / |x|) / dx.
fn normalize_jacobian(x: &Vec3) -> Mat3 {
    let n = x.norm();
    Mat3::identity() / n - x * x.transpose() / (n * n * n)
}

impl ReprojectionFactor {
    pub fn new(i: FeatureObs, j: FeatureObs, focal_px: f64, sigma_px: f64) -> Self {
        let basis = tangent_basis(&Vec3::new(j.uv.x, j.uv.y, 1.0).normalize());
        Self { i, j, weight: focal_px / sigma_px, basis, stereo: false }
    }

    /// The landmark anchored in cam0 of keyframe i, observed by cam1 in keyframe j: blocks
    /// `[Pose_i, Pose_j, Extrinsic, rho, td, Stereo]`.
    pub fn new_stereo(i: FeatureObs, j: FeatureObs, focal_px: f64, sigma_px: f64) -> Self {
        Self { stereo: true, ..Self::new(i, j, focal_px, sigma_px) }
    }

    /// The landmark in keyframe j's camera frame (for depth checks and culling).
    pub fn point_in_j(&self, params: &[&[f64]]) -> Vec3 {
        self.chain(params).p_cj
    }

    fn chain(&self, x: &[&[f64]]) -> Chain {
        let (p_i, q_i) = (vec3(x[0]), quat_from_xyzw(&x[0][3..7]));
        let (p_j, q_j) = (vec3(x[1]), quat_from_xyzw(&x[1][3..7]));
        let (t_bc, q_bc) = (vec3(x[2]), quat_from_xyzw(&x[2][3..7]));
        let (rho, td) = (x[3][0], x[4][0]);
        let uv_i = self.i.uv - (td - self.i.td) * self.i.velocity;
        let xi = Vec3::new(uv_i.x, uv_i.y, 1.0);
        let p_ci = xi / rho;
        let p_bi = q_bc * p_ci + t_bc;
        let p_w = q_i * p_bi + p_i;
        let p_bj = q_j.inverse() * (p_w - p_j);
        let p_cj = q_bc.inverse() * (p_bj - t_bc);
        let r_bc = q_bc.to_rotation_matrix().into_inner();
        Chain {
            r_i: q_i.to_rotation_matrix().into_inner(),
            r_j: q_j.to_rotation_matrix().into_inner(),
            r_bc,
            xi,
            p_ci,
            p_bi,
            p_bj,
            p_cj,
            rho,
        }
    }
}

struct Chain {
    r_i: Mat3,
    r_j: Mat3,
    r_bc: Mat3,
    xi: Vec3,
    p_ci: Vec3,
    p_bi: Vec3,
    p_bj: Vec3,
    p_cj: Vec3,
    rho: f64,
}

impl Factor for ReprojectionFactor {
    fn num_residuals(&self) -> usize {
        2
    }
    fn blocks(&self) -> &[BlockKind] {
        if self.stereo {
            &STEREO_BLOCKS
        } else {
            &BLOCKS
        }
    }
    fn evaluate(&self, params: &[&[f64]], residuals: &mut [f64], jacobians: &mut [Option<&mut [f64]>]) -> bool {
        if params[3][0].abs() < 1e-9 {
            return false;
        }
        let c = self.chain(params);
        let td = params[4][0];
        let uv_j = self.j.uv - (td - self.j.td) * self.j.velocity;
        let obs = Vec3::new(uv_j.x, uv_j.y, 1.0);
        // The point in the observing camera: cam0 of j, or cam1 through the pair's calibration.
        let pair = self.stereo.then(|| pair_of(params[5]));
        let p_obs = match pair {
            Some((r_10, t_10)) => r_10 * c.p_cj + t_10,
            None => c.p_cj,
        };
        if p_obs.norm() < 1e-9 {
            return false;
        }
        let r: Vector2<f64> = self.weight * self.basis.transpose() * (p_obs.normalize() - obs.normalize());
        residuals[0] = r.x;
        residuals[1] = r.y;
        if jacobians.iter().all(|j| j.is_none()) {
            return true;
        }
        // d r / d p_cj, and the rotations that carry a change of p_ci or p_bi into p_cj.
        let d_r_pobs: SMatrix<f64, 2, 3> = self.weight * self.basis.transpose() * normalize_jacobian(&p_obs);
        let d_r_pcj = match pair {
            Some((r_10, _)) => d_r_pobs * r_10,
            None => d_r_pobs,
        };
        if let (Some((r_10, _)), Some(j)) = (pair, jacobians.get_mut(5).and_then(|j| j.as_deref_mut())) {
            // R_10 perturbed on the right, as every pose block: d(R_10 exp(a) p) / da = -R_10 [p]x.
            put(j, 6, 0, 0, &d_r_pobs);
            put(j, 6, 0, 3, &(d_r_pobs * (-r_10 * skew(&c.p_cj))));
        }
        let r_cb = c.r_bc.transpose();
        let r_cj_w = r_cb * c.r_j.transpose();
        let r_cj_bi = r_cj_w * c.r_i;
        if let Some(j) = jacobians[0].as_deref_mut() {
            put(j, 6, 0, 0, &(d_r_pcj * r_cj_w));
            put(j, 6, 0, 3, &(d_r_pcj * (-r_cj_bi * skew(&c.p_bi))));
        }
        if let Some(j) = jacobians[1].as_deref_mut() {
            put(j, 6, 0, 0, &(d_r_pcj * (-r_cj_w)));
            put(j, 6, 0, 3, &(d_r_pcj * (r_cb * skew(&c.p_bj))));
        }
        if let Some(j) = jacobians[2].as_deref_mut() {
            put(j, 6, 0, 0, &(d_r_pcj * (r_cj_bi - r_cb)));
            let d_rot = -r_cj_bi * c.r_bc * skew(&c.p_ci) + skew(&c.p_cj);
            put(j, 6, 0, 3, &(d_r_pcj * d_rot));
        }
        let r_cj_ci = r_cj_bi * c.r_bc;
        if let Some(j) = jacobians[3].as_deref_mut() {
            let d = d_r_pcj * (r_cj_ci * (-c.xi / (c.rho * c.rho)));
            j[0] = d.x;
            j[1] = d.y;
        }
        if let Some(j) = jacobians[4].as_deref_mut() {
            let v_i = Vec3::new(self.i.velocity.x, self.i.velocity.y, 0.0);
            let v_j = Vec3::new(self.j.velocity.x, self.j.velocity.y, 0.0);
            let from_i = d_r_pcj * (r_cj_ci * (-v_i / c.rho));
            let from_j = self.weight * self.basis.transpose() * normalize_jacobian(&obs) * v_j;
            let d = from_i + from_j;
            j[0] = d.x;
            j[1] = d.y;
        }
        true
    }
}

/// A landmark's cam1 observation in its own anchor keyframe: `x_c1 = R_10 (x_i(td) / rho) + t_10`,
/// residual as `ReprojectionFactor`'s. Blocks `[rho (1), td (1), Stereo]`: the pose and the body
/// extrinsic cancel between the two cameras of one frame.
#[derive(Clone, Debug)]
pub struct SameFrameStereoFactor {
    pub i: FeatureObs,
    /// cam1's observation (its node's offset is `i`'s: the pair is one frame).
    pub j: FeatureObs,
    pub weight: f64,
    basis: SMatrix<f64, 3, 2>,
}

const SAME_FRAME_BLOCKS: [BlockKind; 3] = [BlockKind::Vector(1), BlockKind::Vector(1), BlockKind::Pose];

impl SameFrameStereoFactor {
    pub fn new(i: FeatureObs, j: FeatureObs, focal_px: f64, sigma_px: f64) -> Self {
        let basis = tangent_basis(&Vec3::new(j.uv.x, j.uv.y, 1.0).normalize());
        Self { i, j, weight: focal_px / sigma_px, basis }
    }
}

impl Factor for SameFrameStereoFactor {
    fn num_residuals(&self) -> usize {
        2
    }
    fn blocks(&self) -> &[BlockKind] {
        &SAME_FRAME_BLOCKS
    }
    fn evaluate(&self, params: &[&[f64]], residuals: &mut [f64], jacobians: &mut [Option<&mut [f64]>]) -> bool {
        let (rho, td) = (params[0][0], params[1][0]);
        if rho.abs() < 1e-9 {
            return false;
        }
        let (r_10, t_10) = pair_of(params[2]);
        let uv_i = self.i.uv - (td - self.i.td) * self.i.velocity;
        let xi = Vec3::new(uv_i.x, uv_i.y, 1.0);
        let p_c1 = r_10 * (xi / rho) + t_10;
        let uv_j = self.j.uv - (td - self.j.td) * self.j.velocity;
        let obs = Vec3::new(uv_j.x, uv_j.y, 1.0);
        if p_c1.norm() < 1e-9 {
            return false;
        }
        let r: Vector2<f64> = self.weight * self.basis.transpose() * (p_c1.normalize() - obs.normalize());
        residuals[0] = r.x;
        residuals[1] = r.y;
        let d_r_p: SMatrix<f64, 2, 3> = self.weight * self.basis.transpose() * normalize_jacobian(&p_c1);
        if let Some(j) = jacobians[0].as_deref_mut() {
            let d = d_r_p * (r_10 * (-xi / (rho * rho)));
            j[0] = d.x;
            j[1] = d.y;
        }
        if let Some(j) = jacobians[1].as_deref_mut() {
            let v_i = Vec3::new(self.i.velocity.x, self.i.velocity.y, 0.0);
            let v_j = Vec3::new(self.j.velocity.x, self.j.velocity.y, 0.0);
            let d = d_r_p * (r_10 * (-v_i / rho)) + self.weight * self.basis.transpose() * normalize_jacobian(&obs) * v_j;
            j[0] = d.x;
            j[1] = d.y;
        }
        if let Some(j) = jacobians[2].as_deref_mut() {
            put(j, 6, 0, 0, &d_r_p);
            put(j, 6, 0, 3, &(d_r_p * (-r_10 * skew(&(xi / rho)))));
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

    /// A random observation inside a VI-Sensor-like field of view, moving, with a small offset.
    fn obs(rng: &mut rand::rngs::StdRng) -> FeatureObs {
        FeatureObs {
            uv: Vec2::new(rng.gen_range(-0.6..0.6), rng.gen_range(-0.4..0.4)),
            velocity: Vec2::new(rng.gen_range(-0.5..0.5), rng.gen_range(-0.5..0.5)),
            td: rng.gen_range(-0.01..0.01),
            uv1: None,
        }
    }

    #[test]
    fn jacobians_match_central_differences() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        for _ in 0..30 {
            let f = ReprojectionFactor::new(obs(&mut rng), obs(&mut rng), 800.0, 1.5);
            let xi = pose(&rvec(&mut rng, 20.0), &quat(&mut rng));
            let xj = pose(&rvec(&mut rng, 20.0), &quat(&mut rng));
            let ex = pose(&rvec(&mut rng, 0.2), &quat(&mut rng));
            let rho = [rng.gen_range(0.02..1.0)];
            let td = [rng.gen_range(-0.02..0.02)];
            let e = max_relative_jacobian_error(&f, &[&xi, &xj, &ex, &rho, &td], 1e-6);
            assert!(e < 1e-4, "relative error {e}");
        }
    }

    /// A landmark projected exactly gives a zero residual; the time offset shifts it along the velocity.
    #[test]
    fn exact_projection_has_zero_residual() {
        let (p_i, q_i) = (Vec3::new(1.0, 2.0, 0.5), crate::geometry::exp_so3(&Vec3::new(0.1, -0.2, 0.3)));
        let (p_j, q_j) = (Vec3::new(1.8, 2.3, 0.4), crate::geometry::exp_so3(&Vec3::new(0.12, -0.25, 0.2)));
        let (t_bc, q_bc) = (Vec3::new(0.1, 0.0, 0.05), crate::geometry::exp_so3(&Vec3::new(1.2, 0.1, 1.3)));
        let uv_i = Vec2::new(0.1, -0.05);
        let depth = 6.0;
        let p_w = q_i * (q_bc * (Vec3::new(uv_i.x, uv_i.y, 1.0) * depth) + t_bc) + p_i;
        let p_cj = q_bc.inverse() * (q_j.inverse() * (p_w - p_j) - t_bc);
        let uv_j = Vec2::new(p_cj.x / p_cj.z, p_cj.y / p_cj.z);
        let f = ReprojectionFactor::new(
            FeatureObs { uv: uv_i, velocity: Vec2::zeros(), td: 0.0, uv1: None },
            FeatureObs { uv: uv_j, velocity: Vec2::zeros(), td: 0.0, uv1: None },
            800.0,
            1.5,
        );
        let (xi, xj, ex) = (pose(&p_i, &q_i), pose(&p_j, &q_j), pose(&t_bc, &q_bc));
        let mut r = [0.0; 2];
        assert!(f.evaluate(&[&xi, &xj, &ex, &[1.0 / depth], &[0.0]], &mut r, &mut [None, None, None, None, None]));
        assert!(r[0].abs() < 1e-9 && r[1].abs() < 1e-9, "{r:?}");
    }

    /// A VI-Sensor-like pair: 11 cm along x, cam1 turned by up to a degree; `(R_10, t_10)` and
    /// the `[t_10, q_10]` block.
    fn stereo_pair(rng: &mut rand::rngs::StdRng) -> (Mat3, Vec3, [f64; 7]) {
        let q = crate::geometry::exp_so3(&(rvec(rng, 1.0) * 0.017));
        let t = Vec3::new(-0.11, 0.0, 0.0) + rvec(rng, 0.005);
        (q.to_rotation_matrix().into_inner(), t, pose(&t, &q))
    }

    #[test]
    fn stereo_jacobians_match_central_differences() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(12);
        for _ in 0..30 {
            let (_, _, pair) = stereo_pair(&mut rng);
            let f = ReprojectionFactor::new_stereo(obs(&mut rng), obs(&mut rng), 800.0, 1.5);
            let xi = pose(&rvec(&mut rng, 20.0), &quat(&mut rng));
            let xj = pose(&rvec(&mut rng, 20.0), &quat(&mut rng));
            let ex = pose(&rvec(&mut rng, 0.2), &quat(&mut rng));
            let rho = [rng.gen_range(0.02..1.0)];
            let td = [rng.gen_range(-0.02..0.02)];
            let e = max_relative_jacobian_error(&f, &[&xi, &xj, &ex, &rho, &td, &pair], 1e-6);
            assert!(e < 1e-4, "relative error {e}");
            let same = SameFrameStereoFactor::new(obs(&mut rng), obs(&mut rng), 800.0, 1.5);
            let e = max_relative_jacobian_error(&same, &[&rho, &td, &pair], 1e-6);
            assert!(e < 1e-4, "same-frame relative error {e}");
        }
    }

    /// A landmark seen by cam1, in another keyframe or in its own, projected exactly: zero residuals.
    #[test]
    fn exact_stereo_projection_has_zero_residual() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(13);
        let (r_10, t_10, pair) = stereo_pair(&mut rng);
        let (p_i, q_i) = (Vec3::new(1.0, 2.0, 0.5), crate::geometry::exp_so3(&Vec3::new(0.1, -0.2, 0.3)));
        let (p_j, q_j) = (Vec3::new(1.8, 2.3, 0.4), crate::geometry::exp_so3(&Vec3::new(0.12, -0.25, 0.2)));
        let (t_bc, q_bc) = (Vec3::new(0.1, 0.0, 0.05), crate::geometry::exp_so3(&Vec3::new(1.2, 0.1, 1.3)));
        let uv_i = Vec2::new(0.1, -0.05);
        let depth = 6.0;
        let p_ci = Vec3::new(uv_i.x, uv_i.y, 1.0) * depth;
        let p_w = q_i * (q_bc * p_ci + t_bc) + p_i;
        let in_cam1 = |p_c0: Vec3| {
            let p = r_10 * p_c0 + t_10;
            FeatureObs { uv: Vec2::new(p.x / p.z, p.y / p.z), velocity: Vec2::zeros(), td: 0.0, uv1: None }
        };
        let obs_i = FeatureObs { uv: uv_i, velocity: Vec2::zeros(), td: 0.0, uv1: None };
        let f = ReprojectionFactor::new_stereo(obs_i, in_cam1(q_bc.inverse() * (q_j.inverse() * (p_w - p_j) - t_bc)), 800.0, 1.5);
        let (xi, xj, ex) = (pose(&p_i, &q_i), pose(&p_j, &q_j), pose(&t_bc, &q_bc));
        let mut r = [0.0; 2];
        assert!(f.evaluate(&[&xi, &xj, &ex, &[1.0 / depth], &[0.0], &pair], &mut r, &mut [None, None, None, None, None, None]));
        assert!(r[0].abs() < 1e-9 && r[1].abs() < 1e-9, "{r:?}");
        let same = SameFrameStereoFactor::new(obs_i, in_cam1(p_ci), 800.0, 1.5);
        assert!(same.evaluate(&[&[1.0 / depth], &[0.0], &pair], &mut r, &mut [None, None, None]));
        assert!(r[0].abs() < 1e-9 && r[1].abs() < 1e-9, "{r:?}");
        // The wrong depth is seen by the baseline alone.
        assert!(same.evaluate(&[&[1.0 / (2.0 * depth)], &[0.0], &pair], &mut r, &mut [None, None, None]));
        assert!(r[0].hypot(r[1]) * 1.5 > 5.0, "{r:?}: a depth twice too far moves cam1's ray by pixels");
    }
}
