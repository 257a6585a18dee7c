//! The camera side of a replay: the front end fed with each image and the INS prior at its time, its
//! keyframes given to the navigator, and the window's verdicts (culled, marginalized and refined
//! landmarks) given back to the front end.
use super::camera_feed::{CameraFeed, CameraMsg};
use crate::config::Config;
use crate::estimator::navigator::Navigator;
use crate::estimator::visual_map::VisualConfig;
use crate::frontend::{FrameKind, Frontend};
use crate::vision::OpenCvOps;
use std::collections::HashSet;

/// Chi-square threshold (2 dof, 95 %) for reprojection factors after the first step (IC-GVINS).
const REPROJECTION_CHI2: f64 = 5.991;
/// Observation and landmark culling thresholds of III.D.5, px.
const MAX_OBS_ERR_PX: f64 = 4.5;
const MAX_MEAN_ERR_PX: f64 = 1.5;

pub struct VisualRunner {
    fe: Frontend<OpenCvOps>,
    feed: CameraFeed,
    next: Option<CameraMsg>,
    td0: f64,
    last_t: Option<f64>,
    pub frames: usize,
    pub keyframes: usize,
    pub frontend_ms: Vec<f64>,
}

pub fn visual_config(cfg: &Config, focal_px: f64) -> VisualConfig {
    VisualConfig {
        focal_px,
        sigma_px: cfg.reprojection_error_std,
        depth_range: (cfg.frontend.min_depth, cfg.frontend.max_depth),
        strict_culling: cfg.strict_culling,
        chi2: REPROJECTION_CHI2,
        max_obs_err_px: MAX_OBS_ERR_PX,
        max_mean_err_px: MAX_MEAN_ERR_PX,
        huber: 1.0,
        estimate_extrinsic: cfg.optimize_estimate_extrinsic,
        estimate_td: cfg.optimize_estimate_td,
        extrinsic_std: (cfg.calibration_std.extrinsic_m, cfg.calibration_std.extrinsic_deg.to_radians()),
        td_std: cfg.calibration_std.td_s,
    }
}

impl VisualRunner {
    /// Sets up the front end and turns on the navigator's visual window.
    pub fn new(cfg: &Config, feed: CameraFeed, nav: &mut Navigator) -> Result<Self, String> {
        let (camera, ex) = cfg.camera()?;
        let td0 = cfg.cam0.as_ref().map(|c| c.td_b_c).unwrap_or(0.0);
        nav.enable_visual(visual_config(cfg, camera.fx), ex, td0);
        let ops = OpenCvOps { clahe: cfg.frontend.clahe, window: cfg.frontend.lk_window, levels: cfg.frontend.lk_levels, ..OpenCvOps::default() };
        let fe = Frontend::new(ops, camera, ex, cfg.tracking());
        Ok(Self { fe, feed, next: None, td0, last_t: None, frames: 0, keyframes: 0, frontend_ms: Vec::new() })
    }

    /// IMU-clock time of the next image (`t_cam + td`, td as estimated now), waiting for the reader.
    pub fn next_time(&mut self, nav: &Navigator) -> Option<f64> {
        if self.next.is_none() {
            self.next = self.feed.rx.recv().ok();
        }
        let td = nav.camera_calibration().map(|c| c.1).unwrap_or(self.td0);
        self.next.as_ref().map(|m| m.t + td)
    }

    /// Stops the reader (images after the last IMU sample have no INS to go with); its warning.
    pub fn finish(self) -> Result<Option<String>, String> {
        self.feed.finish()
    }

    /// Processes the next image at the navigator's current time.
    pub fn process_next(&mut self, nav: &mut Navigator, t: f64) {
        let Some(msg) = self.next.take() else { return };
        let img = match msg.image {
            Ok(i) => i,
            Err(e) => {
                nav.anomalies.record("image_undecodable", || format!("image at t={:.3}: {e}; skipped", msg.t));
                return;
            }
        };
        if self.last_t.map(|l| t <= l).unwrap_or(false) {
            nav.anomalies.record("image_time_backwards", || format!("image at t={:.3} is not after the previous one; skipped", msg.t));
            return;
        }
        if let Some((ex, _)) = nav.camera_calibration() {
            self.fe.extrinsic = ex;
        }
        let prior = nav.ins_state().map(|s| (s.q_wb, s.p_wb));
        let out = match self.fe.process(t, &img, prior) {
            Ok(o) => o,
            Err(e) => {
                nav.anomalies.record("image_unusable", || format!("image at t={:.3}: {e}; skipped", msg.t));
                return;
            }
        };
        self.last_t = Some(t);
        self.frames += 1;
        self.frontend_ms.push(out.stats.total_ms);
        if out.kind == FrameKind::Keyframe {
            self.keyframes += 1;
        }
        let fb = nav.add_frame(&out);
        self.fe.remove(&fb.removed.iter().copied().collect::<HashSet<u64>>());
        self.fe.retire(&fb.retired.iter().copied().collect::<HashSet<u64>>());
        self.fe.update_landmarks(&fb.points);
    }
}
