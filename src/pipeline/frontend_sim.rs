//! The front end alone on a simulated scenario, with the truth poses as its INS priors: each frame is
//! rendered once and given to every front-end variant (INS-aided or not, feature counts), and what
//! they did is measured against the exact truth (the renderer's world, ray-cast for depths). The
//! front-end tests and `icgvins bench frontend` run this.
use crate::frontend::{FrameStats, Frontend, FrontendOptions};
use crate::measurements::FrameKind;
use crate::sim::camera_sim::CameraSim;
use crate::sim::error::SimError;
use crate::sim::scenario::Scenario;
use crate::vision::{bare_opencv_frame, BareTiming, GrayImage, OpenCvOps};
use std::collections::BTreeMap;

#[derive(Clone, Debug)]
pub struct Variant {
    pub name: String,
    pub ins_aided: bool,
    pub max_features: usize,
    /// `frontend.fb_levels` (none: the default).
    pub fb_levels: Option<i32>,
}

#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct VariantReport {
    pub name: String,
    pub frames: usize,
    pub keyframes: usize,
    pub tracked_per_frame_mean: f64,
    pub features_per_frame_mean: f64,
    /// Keyframes a landmark's feature was seen in, on average.
    pub mean_track_keyframes: f64,
    pub landmarks: usize,
    pub depth_rel_error_median: f64,
    pub depth_rel_error_p90: f64,
    /// Valid (triangulated) landmarks among a keyframe's features: minimum over the measured span, mean.
    pub landmarks_per_keyframe_min: usize,
    pub landmarks_per_keyframe_mean: f64,
    /// Per-keyframe (t, landmarks), for plots of where they dropped.
    pub landmarks_by_time: Vec<(f64, usize)>,
    pub frontend_ms_median: f64,
    pub frontend_ms_p95: f64,
    pub track_ms_median: f64,
    pub detect_ms_median: f64,
    /// Over the frames that found new corners (most frames only track).
    pub detect_ms_median_detecting: f64,
}

/// OpenCV alone on the same frames (`vision::bare_opencv_frame`), measured in the same run.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct BaselineReport {
    pub frames: usize,
    pub corners_mean: f64,
    pub detect_ms_median: f64,
    pub lk_ms_median: f64,
}

pub fn percentile(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mut s = v.to_vec();
    s.sort_by(|a, b| a.total_cmp(b));
    s[((s.len() - 1) as f64 * q).round() as usize]
}

struct Run {
    variant: Variant,
    fe: Frontend<OpenCvOps>,
    stats: Vec<(f64, FrameKind, FrameStats)>,
    keyframe_t: BTreeMap<u64, f64>,
    kf_obs: BTreeMap<u64, usize>,
    depth_err: Vec<f64>,
}

/// Runs the variants over camera times `[from, to)` of `scenario` (seed as for `icgvins sim`);
/// statistics count from `measure_from` on (after the tracks have warmed up). With `baseline:
/// Some(n)`, bare OpenCV on every measured frame too, between the variants (the same frames, the
/// same machine state): Shi-Tomasi for `n` corners, LK forward and back.
pub fn run(
    scenario: &Scenario,
    seed: u64,
    from: f64,
    to: f64,
    measure_from: f64,
    variants: &[Variant],
    baseline: Option<usize>,
) -> Result<(Vec<VariantReport>, Option<BaselineReport>), SimError> {
    let spec = scenario.camera.as_ref().ok_or("the scenario has no camera")?;
    let motion = scenario.motion(Some(to + 2.0))?;
    let mut cam = CameraSim::new(scenario, spec, motion.as_ref(), seed)?;
    let q_bc = crate::geometry::quat_from_xyzw(&spec.q_b_c);
    let ex = crate::geometry::Extrinsic { q_bc, t_bc: crate::geometry::Vec3::from(spec.t_b_c) };
    let mut runs: Vec<Run> = variants
        .iter()
        .map(|v| {
            let mut params = FrontendOptions {
                max_features: v.max_features,
                keyframe_parallax: 20.0,
                max_interval: 0.5,
                check_histogram: false,
                cfg: Default::default(),
            };
            params.cfg.ins_aided = v.ins_aided;
            params.cfg.fb_levels = v.fb_levels.or(params.cfg.fb_levels);
            Run {
                variant: v.clone(),
                fe: Frontend::new(super::visual::image_ops(&params.cfg), cam.camera.clone(), ex, params),
                stats: Vec::new(),
                keyframe_t: BTreeMap::new(),
                kf_obs: BTreeMap::new(),
                depth_err: Vec::new(),
            }
        })
        .collect();
    let (w, h) = (cam.camera.width as usize, cam.camera.height as usize);
    let mut k = (from * spec.rate_hz).ceil() as usize;
    let mut prev: Option<GrayImage> = None;
    let mut bare: Vec<BareTiming> = Vec::new();
    let min_distance = crate::frontend::FrontendConfig::default().min_distance;
    loop {
        let t_cam = motion.start() + k as f64 / spec.rate_hz;
        if t_cam >= motion.start() + to {
            break;
        }
        k += 1;
        let img = GrayImage::new(w, h, cam.image(motion.as_ref(), t_cam)).map_err(|e| e.to_string())?;
        // The INS prior is the IMU pose at the exposure's IMU time, here the truth.
        let (p_wb, _, _, q_wb) = motion.state(t_cam + spec.td_b_c);
        for r in runs.iter_mut() {
            let out = match r.fe.process(t_cam, &img, Some((q_wb, p_wb))) {
                Ok(o) => o,
                Err(_) => continue,
            };
            let measured = t_cam >= motion.start() + measure_from;
            if let Some(kf) = out.keyframe {
                r.keyframe_t.insert(kf, t_cam);
                for o in &out.observations {
                    *r.kf_obs.entry(o.id).or_insert(0) += 1;
                }
            }
            for l in &out.new_landmarks {
                let Some(&t_anchor) = r.keyframe_t.get(&l.anchor) else { continue };
                if let (true, Some(d)) = (measured, cam.depth(motion.as_ref(), t_anchor, (l.anchor_uv.x, l.anchor_uv.y))) {
                    r.depth_err.push((l.depth - d).abs() / d);
                }
            }
            if measured {
                r.stats.push((t_cam, out.kind, out.stats));
            }
        }
        if let (Some(n), Some(p)) = (baseline, prev.as_ref()) {
            if t_cam >= motion.start() + measure_from {
                bare.push(bare_opencv_frame(p, &img, n, min_distance).map_err(|e| e.to_string())?);
            }
        }
        if baseline.is_some() {
            prev = Some(img);
        }
    }
    let base = baseline.map(|_| BaselineReport {
        frames: bare.len(),
        corners_mean: bare.iter().map(|b| b.corners as f64).sum::<f64>() / bare.len().max(1) as f64,
        detect_ms_median: percentile(&bare.iter().map(|b| b.detect_ms).collect::<Vec<_>>(), 0.5),
        lk_ms_median: percentile(&bare.iter().map(|b| b.lk_ms).collect::<Vec<_>>(), 0.5),
    });
    Ok((runs.into_iter().map(report).collect(), base))
}

fn report(r: Run) -> VariantReport {
    let n = r.stats.len().max(1) as f64;
    let kfs: Vec<(f64, usize)> = r.stats.iter().filter(|s| s.1 == FrameKind::Keyframe).map(|s| (s.0, s.2.landmarks)).collect();
    let ms: Vec<f64> = r.stats.iter().map(|s| s.2.total_ms).collect();
    let track_ms: Vec<f64> = r.stats.iter().map(|s| s.2.track_ms).collect();
    let detect_ms: Vec<f64> = r.stats.iter().map(|s| s.2.detect_ms).collect();
    let lens: Vec<f64> = r.kf_obs.values().map(|&c| c as f64).collect();
    VariantReport {
        name: r.variant.name.clone(),
        frames: r.stats.len(),
        keyframes: kfs.len(),
        tracked_per_frame_mean: r.stats.iter().map(|s| s.2.tracked as f64).sum::<f64>() / n,
        features_per_frame_mean: r.stats.iter().map(|s| s.2.features as f64).sum::<f64>() / n,
        mean_track_keyframes: lens.iter().sum::<f64>() / lens.len().max(1) as f64,
        landmarks: r.depth_err.len(),
        depth_rel_error_median: percentile(&r.depth_err, 0.5),
        depth_rel_error_p90: percentile(&r.depth_err, 0.9),
        landmarks_per_keyframe_min: kfs.iter().map(|k| k.1).min().unwrap_or(0),
        landmarks_per_keyframe_mean: kfs.iter().map(|k| k.1 as f64).sum::<f64>() / kfs.len().max(1) as f64,
        landmarks_by_time: kfs,
        frontend_ms_median: percentile(&ms, 0.5),
        frontend_ms_p95: percentile(&ms, 0.95),
        track_ms_median: percentile(&track_ms, 0.5),
        detect_ms_median: percentile(&detect_ms, 0.5),
        detect_ms_median_detecting: percentile(&r.stats.iter().filter(|s| s.2.new > 0).map(|s| s.2.detect_ms).collect::<Vec<_>>(), 0.5),
    }
}
