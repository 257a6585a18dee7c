//! `summary.json`: what a run processed, how long it took and what it had to skip.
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
    pub wall_s: f64,
    pub data_s: f64,
    pub frontend_ms: Stat,
    pub fgo_ms: Stat,
    pub landmarks_per_keyframe: MinMean,
    pub dropped_frames: usize,
    pub anomalies: BTreeMap<String, u64>,
    pub origin: Option<[f64; 3]>,
}

impl Summary {
    /// What a run did: `counts` are the IMU and GNSS messages received, `frames` the front end's
    /// (frames, time per frame, dropped), `data_s` the span of the data.
    pub fn of_run(
        nav: &crate::estimator::navigator::Navigator,
        outputs: &super::outputs::Outputs,
        mode: &str,
        counts: (usize, usize),
        frames: (usize, Stat, usize),
        wall_s: f64,
        data_s: f64,
    ) -> Self {
        Summary {
            mode: mode.into(),
            imu_samples: counts.0,
            gnss_fixes: counts.1,
            gnss_used: nav.gnss_used,
            frames: frames.0,
            keyframes: outputs.keyframe_count,
            realtime_poses: outputs.realtime_count,
            init_time_s: nav.init_done_t.zip(nav.first_imu_t).map(|(a, b)| a - b),
            init_method: nav.init_method.map(str::to_string),
            wall_s,
            data_s,
            frontend_ms: frames.1,
            fgo_ms: Stat::of(&nav.fgo_ms),
            landmarks_per_keyframe: MinMean::of(&nav.landmarks_per_keyframe),
            dropped_frames: frames.2,
            anomalies: nav.anomalies.counts().iter().map(|(k, v)| (k.to_string(), *v)).collect(),
            origin: nav.frame().map(|f| [f.origin.lat.to_degrees(), f.origin.lon.to_degrees(), f.origin.h]),
        }
    }

    /// `DIR/summary.json`.
    pub fn write(&self, dir: &std::path::Path) -> Result<(), String> {
        let json = serde_json::to_string_pretty(self).map_err(|e| e.to_string())?;
        std::fs::write(dir.join("summary.json"), json + "\n").map_err(|e| format!("cannot write summary.json: {e}"))
    }
}
