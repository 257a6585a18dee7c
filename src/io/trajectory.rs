//! Trajectories as a user hands them over (`--gt`, `--est`, a simulator track): TUM text or EuRoC ASL
//! ground truth (nanosecond CSV), told apart by their first data row.
use crate::anomaly::Anomalies;
use crate::io::tum::Pose;
use crate::io::IoError;
use std::path::Path;

/// Reads a trajectory in TUM or EuRoC ASL (nanosecond CSV) format.
pub fn read_trajectory(path: &Path) -> Result<Vec<Pose>, IoError> {
    let text = std::fs::read_to_string(path).map_err(|e| IoError::read(path, e))?;
    let first = text.lines().map(str::trim).find(|l| !l.is_empty() && !l.starts_with('#')).unwrap_or("");
    let mut an = Anomalies::default();
    let mut poses =
        if first.contains(',') && first.split(',').next().and_then(|s| s.trim().parse::<f64>().ok()).map(|t| t > 1e12).unwrap_or(false) {
            crate::io::euroc::read_groundtruth(path, &mut an)?
        } else {
            crate::io::tum::read(path, &mut an)?
        };
    poses.sort_by(|a, b| a.0.total_cmp(&b.0));
    if poses.is_empty() {
        return Err(IoError::content(path, "no poses"));
    }
    Ok(poses)
}
