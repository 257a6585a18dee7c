//! Front-end thresholds, each with the paper's (or IC-GVINS's hard-coded) default; the IC-GVINS config
//! fields `track_min_parallax`, `track_max_interval`, `track_max_features` and
//! `track_check_histogram` set theirs.
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct FrontendConfig {
    /// Detection grid cell, px.
    pub grid_px: usize,
    /// Minimum separation between features, px.
    pub min_distance: f64,
    /// Image border in which features are not kept, px.
    pub border: f64,
    /// Forward-backward tracking check, px.
    pub fb_threshold: f64,
    /// RANSAC threshold of the fundamental-matrix test, px.
    pub ransac_px: f64,
    /// Minimum parallax since its first keyframe for a feature to be triangulated, px.
    pub triangulation_parallax: f64,
    /// A triangulation reprojecting worse than this in either view is rejected, px.
    pub triangulation_max_error_px: f64,
    /// A feature whose triangulation is rejected with this multiple of `triangulation_parallax` is an
    /// outlier track (a moving object) and ends; below it, it keeps tracking.
    pub outlier_parallax_factor: f64,
    /// Shi-Tomasi quality level relative to the best corner of its cell.
    pub corner_quality: f64,
    /// Depths outside this range are triangulation failures, m.
    pub min_depth: f64,
    pub max_depth: f64,
    /// Minimum time between keyframes, s (IC-GVINS: 0.08).
    pub min_keyframe_interval: f64,
    /// Predict the optical flow from the INS pose (false: the paper's IC-VINS-I ablation).
    pub ins_aided: bool,
    /// Equalize with CLAHE before tracking.
    pub clahe: bool,
    /// LK window (px) and pyramid levels.
    pub lk_window: i32,
    pub lk_levels: i32,
    /// Pyramid levels of the forward-backward checks, between frames and (stereo) from cam1 back
    /// to cam0 (none: `lk_levels`, IC-GVINS's; 0: the image alone). It starts where the feature
    /// came from, where a right forward track ends within `fb_threshold`: the coarse levels only
    /// widen the reach of a wrong one, and each costs what a level of the forward pass does
    /// (`docs/experiments.md`, session 25).
    pub fb_levels: Option<i32>,
    /// A mean intensity jump larger than this between frames (grey levels) restarts the tracks
    /// (IC-GVINS's abrupt illumination check, `track_check_histogram`).
    pub illumination_jump: f64,
    /// Frames further apart than this (s: a blackout, a stalled camera) are not tracked across; the
    /// tracks restart (optical flow over seconds finds look-alikes, not the same corners).
    pub max_track_gap: f64,
}

impl FrontendConfig {
    /// The levels the backward check searches.
    pub fn back_levels(&self) -> i32 {
        self.fb_levels.unwrap_or(self.lk_levels)
    }
}

impl Default for FrontendConfig {
    fn default() -> Self {
        Self {
            grid_px: 200,
            min_distance: 30.0,
            border: 5.0,
            fb_threshold: 0.5,
            ransac_px: 1.0,
            triangulation_parallax: 10.0,
            triangulation_max_error_px: 3.0,
            outlier_parallax_factor: 3.0,
            corner_quality: 0.05,
            min_depth: 1.0,
            max_depth: 100.0,
            min_keyframe_interval: 0.08,
            ins_aided: true,
            clahe: false,
            lk_window: 21,
            lk_levels: 3,
            fb_levels: None,
            illumination_jump: 60.0,
            max_track_gap: 1.0,
        }
    }
}

/// The front end's options: the IC-GVINS fields it reads and its own section's thresholds.
#[derive(Clone, Debug, PartialEq)]
pub struct FrontendOptions {
    pub max_features: usize,
    /// Average rotation-compensated parallax that makes a keyframe, px.
    pub keyframe_parallax: f64,
    /// Without a keyframe for this long an observation frame is inserted, s.
    pub max_interval: f64,
    pub check_histogram: bool,
    pub cfg: FrontendConfig,
}
