//! Motions from real tracks: a TUM or EuRoC ASL pose file (a free-moving body; its world frame is
//! taken as ENU, z up, and turned into NED) or an i2Nav GNSS file (a land vehicle on the 1 Hz RTK
//! positions). Samples are resampled uniformly and used as B-spline control points.
use super::error::SimError;
use super::motion::{FreeBody, LandVehicle, Motion};
use super::so3_spline::So3Spline;
use super::spline::CubicBSpline;
use crate::anomaly::Anomalies;
use crate::geo::LocalFrame;
use crate::geometry::{Mat3, Quat, Vec3};
use crate::io::tum::Pose;
use serde::{Deserialize, Serialize};
use std::path::Path;

#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Track {
    /// Path of the track; relative paths are taken from ICGVINS_DATA (default ../shared/data).
    pub file: String,
    pub format: TrackFormat,
}

#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum TrackFormat {
    /// TUM or EuRoC ASL poses: a free-moving body.
    Poses,
    /// i2Nav/KF-GINS GNSS text: a land vehicle.
    I2navGnss,
}

pub fn resolve(file: &str) -> std::path::PathBuf {
    let p = Path::new(file);
    if p.is_absolute() || p.exists() {
        return p.to_path_buf();
    }
    let data = std::env::var_os("ICGVINS_DATA").map(std::path::PathBuf::from).unwrap_or_else(|| std::path::PathBuf::from("../shared/data"));
    data.join(file)
}

/// ENU world (z up) to NED.
fn enu_to_ned() -> Mat3 {
    Mat3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -1.0)
}

/// Knot spacing of a pose track's spline (s). A motion-capture truth at 200 Hz carries mm of jitter
/// that a spline through every sample turns into hundreds of m/s^2 and deg/s (MH_03 asked 2000 deg/s
/// of an IMU whose real recording never leaves +-1000); knots at 20 Hz, each the mean of the
/// samples around it, keep a MAV's motion (a few Hz) and drop the jitter. A track already this
/// sparse (the V1_01 truth is at 20 Hz) is used as it is.
const POSE_KNOT_S: f64 = 0.05;

/// The mean of the poses within `half` s of each `dt`-spaced time from the first pose: positions
/// averaged, quaternions averaged on one hemisphere and normalised (the chordal mean).
fn smooth(poses: &[Pose], dt: f64, half: f64) -> Vec<Pose> {
    let (t0, t1) = (poses[0].0, poses[poses.len() - 1].0);
    let n = ((t1 - t0) / dt).floor() as usize;
    let mut lo = 0;
    (0..=n)
        .map(|k| {
            let t = t0 + k as f64 * dt;
            while lo + 1 < poses.len() && poses[lo].0 < t - half {
                lo += 1;
            }
            let near = poses[lo..].iter().take_while(|p| p.0 <= t + half);
            let (mut p_sum, mut q_sum, mut m) = (Vec3::zeros(), nalgebra::Vector4::<f64>::zeros(), 0.0f64);
            let q_ref = poses[lo].2.coords;
            for p in near {
                let c = p.2.coords;
                p_sum += p.1;
                q_sum += if c.dot(&q_ref) < 0.0 { -c } else { c };
                m += 1.0;
            }
            let q = Quat::from_quaternion(nalgebra::Quaternion::from(q_sum / m.max(1.0)));
            (t, p_sum / m.max(1.0), q)
        })
        .collect()
}

/// Linear/slerp resampling at `dt` from the first pose.
fn resample(poses: &[Pose], dt: f64) -> Vec<Pose> {
    let (t0, t1) = (poses[0].0, poses[poses.len() - 1].0);
    let n = ((t1 - t0) / dt).floor() as usize;
    let mut j = 0;
    (0..=n)
        .map(|k| {
            let t = t0 + k as f64 * dt;
            while j + 2 < poses.len() && poses[j + 1].0 < t {
                j += 1;
            }
            let (a, b) = (&poses[j], &poses[(j + 1).min(poses.len() - 1)]);
            let f = if b.0 > a.0 { ((t - a.0) / (b.0 - a.0)).clamp(0.0, 1.0) } else { 0.0 };
            (t, a.1 + (b.1 - a.1) * f, a.2.slerp(&b.2, f))
        })
        .collect()
}

/// The motion of a track, with its time starting at 0.
pub fn motion(track: &Track) -> Result<Box<dyn Motion>, SimError> {
    let path = resolve(&track.file);
    match track.format {
        TrackFormat::Poses => {
            let poses = crate::io::read_trajectory(&path)?;
            if poses.len() < 8 {
                return Err(format!("track {}: too few poses", path.display()).into());
            }
            let spacing = (poses[poses.len() - 1].0 - poses[0].0) / (poses.len() - 1) as f64;
            let dense = spacing < 0.5 * POSE_KNOT_S;
            let dt = if dense { POSE_KNOT_S } else { spacing.max(0.005) };
            let r = enu_to_ned();
            let q_r = Quat::from_matrix(&r);
            let t0 = poses[0].0;
            let p0 = r * poses[0].1;
            let samples = if dense { smooth(&poses, dt, 0.5 * dt) } else { resample(&poses, dt) };
            let pos: Vec<Vec3> = samples.iter().map(|s| r * s.1 - p0).collect();
            let att: Vec<Quat> = samples.iter().map(|s| q_r * s.2).collect();
            // The cumulative spline at t follows the sample one knot later: start one knot early.
            let start = samples[0].0 - t0 - dt;
            Ok(Box::new(FreeBody {
                path: CubicBSpline::new(start, dt, pos).ok_or("track too short")?,
                attitude: So3Spline::new(start, dt, att).ok_or("track too short")?,
            }))
        }
        TrackFormat::I2navGnss => {
            let mut an = Anomalies::quiet();
            let fixes = crate::io::i2nav::read_gnss(&path, &mut an)?;
            if fixes.len() < 8 {
                return Err(format!("track {}: too few fixes", path.display()).into());
            }
            let frame = LocalFrame::new(fixes[0].pos);
            let dt = (fixes[fixes.len() - 1].t - fixes[0].t) / (fixes.len() - 1) as f64;
            let pos: Vec<Vec3> = fixes.iter().map(|f| frame.to_world(&f.pos)).collect();
            let first_move = pos.iter().find(|p| p.xy().norm() > 1.0).copied().unwrap_or_else(Vec3::x);
            Ok(Box::new(LandVehicle::new(CubicBSpline::new(-dt, dt, pos).ok_or("track too short")?, first_move.y.atan2(first_move.x))))
        }
    }
}
