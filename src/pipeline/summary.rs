//! `summary.json`: what a run processed, how long it took and what it had to skip.
use crate::io::IoError;
use serde::Serialize;
use std::collections::BTreeMap;

#[derive(Clone, Debug, Serialize, Default)]
pub struct Stat {
    pub median: Option<f64>,
    pub p95: Option<f64>,
}

impl Stat {
    /// Median and 95th percentile (nearest rank); None for no samples.
    pub fn of(values: &[f64]) -> Self {
        if values.is_empty() {
            return Self::default();
        }
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        let at = |q: f64| v[((q * (v.len() - 1) as f64).round() as usize).min(v.len() - 1)];
        Self { median: Some(at(0.5)), p95: Some(at(0.95)) }
    }
}

/// Live runs: how late each real-time pose was written after its IMU sample arrived (ms).
#[derive(Clone, Debug, Serialize, Default)]
pub struct Latency {
    pub median: Option<f64>,
    pub p95: Option<f64>,
    pub max: Option<f64>,
    /// The sensor time of the latest pose (s).
    pub max_t: Option<f64>,
    /// Poses written more than one IMU period after their sample arrived: the output paused.
    pub over_one_period: usize,
    pub imu_period_ms: f64,
}

#[derive(Clone, Debug, Serialize, Default)]
pub struct MinMean {
    pub min: Option<f64>,
    pub mean: Option<f64>,
}

impl MinMean {
    pub fn of(values: &[usize]) -> Self {
        if values.is_empty() {
            return Self::default();
        }
        Self { min: values.iter().min().map(|&v| v as f64), mean: Some(values.iter().sum::<usize>() as f64 / values.len() as f64) }
    }
}

#[derive(Clone, Debug, Serialize, Default)]
pub struct Summary {
    pub mode: String,
    pub imu_samples: usize,
    pub gnss_fixes: usize,
    pub gnss_used: usize,
    pub frames: usize,
    pub keyframes: usize,
    pub realtime_poses: usize,
    /// Seconds of data before the initialization completed.
    pub init_time_s: Option<f64>,
    pub init_method: Option<String>,
    /// The yaw std (deg) claimed for the heading the initialization started with.
    pub init_heading_std_deg: Option<f64>,
    pub wall_s: f64,
    pub data_s: f64,
    pub frontend_ms: Stat,
    pub fgo_ms: Stat,
    pub landmarks_per_keyframe: MinMean,
    /// The reprojection noise (px) the window weighted the camera with, over its optimizations
    /// (constant unless `reprojection_error_online`); written with a camera.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reprojection_std_px: Option<Stat>,
    pub dropped_frames: usize,
    /// Live runs (`--realtime`, the ROS node): the real-time output's lateness (written only then).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub output_latency_ms: Option<Latency>,
    pub anomalies: BTreeMap<String, u64>,
    pub origin: Option<[f64; 3]>,
    /// The final full-graph solve over the kept history (`history.tum`), when kept.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub history: Option<crate::estimator::output::HistoryStats>,
    /// Long GNSS dropouts and the returns after them (written when there was one).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dropouts: Option<crate::estimator::output::DropoutStats>,
    /// Peak resident set and peak anonymous memory (MB; Linux).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub memory: Option<super::memory::MemoryStats>,
    /// Stopped by Ctrl-C before the end of the data (written only then).
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub interrupted: bool,
    /// The front-end thread panicked; the files hold what was processed (written only then).
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub frontend_panicked: bool,
}

impl Summary {
    /// `DIR/summary.json`.
    pub fn write(&self, dir: &std::path::Path) -> Result<(), IoError> {
        let path = dir.join("summary.json");
        // Plain numbers, strings and maps: serialising cannot fail.
        let json = serde_json::to_string_pretty(self).unwrap_or_default();
        std::fs::write(&path, json + "\n").map_err(|e| IoError::write(&path, e))
    }
}
