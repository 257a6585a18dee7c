//! Keyframe selection (seed III.C.1): the average parallax against the last keyframe with the rotation
//! between the two frames compensated by the INS poses (not raw gyro), a keyframe at 20 px; without a
//! keyframe for 0.5 s an observation frame (used once by the window, then removed).
use crate::geometry::CameraPose;
use crate::geometry::{Quat, Vec3};
use crate::measurements::FrameKind;
use crate::vision::Vec2;

/// Normalized coordinates of a ray of frame 1 seen in frame 2 after the rotation `r_c2c1` only.
pub fn rotate_uv(r_c2c1: &Quat, uv: &Vec2) -> Option<Vec2> {
    let d = r_c2c1 * Vec3::new(uv.x, uv.y, 1.0);
    (d.z > 1e-6).then(|| Vec2::new(d.x / d.z, d.y / d.z))
}

/// Rotation-compensated parallax in pixels (focal length `f`) between a feature's normalized
/// coordinates in frame 1 and frame 2; without poses, the raw displacement.
pub fn parallax_px(uv1: &Vec2, uv2: &Vec2, poses: Option<(&CameraPose, &CameraPose)>, f: f64) -> f64 {
    let predicted = match poses {
        Some((p1, p2)) => rotate_uv(&p1.rotation_to(p2), uv1).unwrap_or(*uv1),
        None => *uv1,
    };
    (uv2 - predicted).norm() * f
}

pub struct KeyframePolicy {
    pub parallax: f64,
    pub max_interval: f64,
    pub min_interval: f64,
}

impl KeyframePolicy {
    /// `mean_parallax` over the features seen in both (None with no shared feature: the scene is new).
    pub fn decide(&self, t: f64, last_keyframe_t: Option<f64>, last_inserted_t: Option<f64>, mean_parallax: Option<f64>) -> FrameKind {
        let Some(kf_t) = last_keyframe_t else { return FrameKind::Keyframe };
        if t - kf_t < self.min_interval {
            return FrameKind::Tracking;
        }
        match mean_parallax {
            None => return FrameKind::Keyframe,
            Some(p) if p >= self.parallax => return FrameKind::Keyframe,
            _ => {}
        }
        let last = last_inserted_t.unwrap_or(kf_t).max(kf_t);
        if t - last >= self.max_interval {
            FrameKind::Observation
        } else {
            FrameKind::Tracking
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::exp_so3;

    #[test]
    fn pure_rotation_has_no_parallax_and_the_policy_follows_the_paper() {
        let p1 = CameraPose { q_wc: Quat::identity(), p_wc: Vec3::zeros() };
        let p2 = CameraPose { q_wc: exp_so3(&Vec3::new(0.02, -0.1, 0.03)), p_wc: Vec3::zeros() };
        let x = Vec3::new(0.3, -0.2, 1.0) * 7.0;
        let uv = |p: &CameraPose| {
            let c = p.to_camera(&x);
            Vec2::new(c.x / c.z, c.y / c.z)
        };
        assert!(parallax_px(&uv(&p1), &uv(&p2), Some((&p1, &p2)), 800.0) < 1e-9);
        assert!(parallax_px(&uv(&p1), &uv(&p2), None, 800.0) > 50.0);
        let k = KeyframePolicy { parallax: 20.0, max_interval: 0.5, min_interval: 0.08 };
        assert_eq!(k.decide(0.0, None, None, None), FrameKind::Keyframe);
        assert_eq!(k.decide(1.05, Some(1.0), None, Some(30.0)), FrameKind::Tracking);
        assert_eq!(k.decide(1.1, Some(1.0), None, Some(30.0)), FrameKind::Keyframe);
        assert_eq!(k.decide(1.3, Some(1.0), None, Some(5.0)), FrameKind::Tracking);
        assert_eq!(k.decide(1.5, Some(1.0), None, Some(5.0)), FrameKind::Observation);
        // After an observation frame the next one waits another interval.
        assert_eq!(k.decide(1.6, Some(1.0), Some(1.5), Some(5.0)), FrameKind::Tracking);
    }
}
