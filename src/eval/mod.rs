//! Trajectory evaluation as `evo_ape` computes it: timestamp association (nearest stamp of the longer
//! trajectory within 10 ms, for each stamp of the shorter), optional SE(3) Umeyama alignment of the
//! estimate onto the truth, ATE = RMSE of position differences (m), ARE = RMSE of the rotation angle of
//! `q_ref^-1 q_est` (deg).
pub mod align;
pub mod nees;
pub mod plot;

use crate::geometry::{Quat, Vec3};
use crate::io::tum::Pose;
use serde::Serialize;

pub const MAX_DIFF_S: f64 = 0.01;

#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum EvalError {
    #[error("only {pairs} poses match in time (within {MAX_DIFF_S} s); are both files on the same clock?")]
    TooFewMatches { pairs: usize },
    #[error("alignment failed (degenerate trajectory)")]
    Degenerate,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Alignment {
    Se3,
    None,
}

#[derive(Clone, Debug, Serialize)]
pub struct Metrics {
    pub pairs: usize,
    pub ate_m: f64,
    pub ate_max_m: f64,
    /// The largest error of one step of the estimate (consecutive matched poses) against the truth's
    /// step over the same stamps (m), and the truth's time of it: a jump of the output, which an
    /// RMS over minutes hides and a controller following the output feels.
    pub step_max_m: f64,
    pub step_max_t: f64,
    pub are_deg: f64,
    pub alignment: String,
    /// Length of the truth's path over the matched span (m) and the ATE as a share of it (%): the
    /// figure drift is quoted in (None for a truth that never moves).
    pub distance_m: f64,
    pub ate_percent: Option<f64>,
    /// Set when the SE3 alignment cannot fix the rotation about the trajectory's main axis (a nearly
    /// straight track): its ARE then says more about the alignment than the estimate.
    pub warning: Option<String>,
}

/// The track must spread across its main axis by this many times the position error for an SE3
/// alignment to fix the rotation about that axis.
const MIN_LATERAL_SPREAD_PER_ATE: f64 = 3.0;

/// The path is measured between points this far apart in time (s): summing every step of a 200 Hz
/// motion-capture truth would add its jitter to the distance.
const DISTANCE_STEP_S: f64 = 0.5;

/// Length (m) of a time-ordered path of (t, position), measured every `DISTANCE_STEP_S`.
fn path_length(points: &[(f64, Vec3)]) -> f64 {
    let Some(&first) = points.first() else { return 0.0 };
    let (mut last, mut d) = (first, 0.0);
    for &(t, p) in points {
        if t - last.0 >= DISTANCE_STEP_S {
            d += (p - last.1).norm();
            last = (t, p);
        }
    }
    if let Some(&end) = points.last() {
        d += (end.1 - last.1).norm();
    }
    d
}

/// The RMS spread (m) of points across their main axis.
fn lateral_spread(points: &[Vec3]) -> f64 {
    let n = points.len() as f64;
    let mean = points.iter().sum::<Vec3>() / n;
    let cov = points.iter().map(|p| (p - mean) * (p - mean).transpose()).sum::<nalgebra::Matrix3<f64>>() / n;
    let mut ev: Vec<f64> = cov.symmetric_eigenvalues().iter().map(|v| v.max(0.0)).collect();
    ev.sort_by(|a, b| b.total_cmp(a));
    (ev[1] + ev[2]).sqrt()
}

/// Index pairs (ref, est) matched by time.
pub fn associate(reference: &[Pose], estimate: &[Pose], max_diff: f64) -> Vec<(usize, usize)> {
    let est_longer = estimate.len() > reference.len();
    let (short, long) = if est_longer { (reference, estimate) } else { (estimate, reference) };
    let mut out = Vec::new();
    for (i, s) in short.iter().enumerate() {
        let k = long.partition_point(|p| p.0 < s.0);
        let best = [k.wrapping_sub(1), k]
            .into_iter()
            .filter(|&j| j < long.len())
            .min_by(|&a, &b| (long[a].0 - s.0).abs().total_cmp(&(long[b].0 - s.0).abs()));
        if let Some(j) = best {
            if (long[j].0 - s.0).abs() <= max_diff {
                out.push(if est_longer { (i, j) } else { (j, i) });
            }
        }
    }
    out
}

/// The matched pairs (truth pose, estimate pose moved by the alignment).
fn aligned_pairs(reference: &[Pose], estimate: &[Pose], alignment: Alignment) -> Result<Vec<(Pose, Pose)>, EvalError> {
    let pairs = associate(reference, estimate, MAX_DIFF_S);
    if pairs.len() < 3 {
        return Err(EvalError::TooFewMatches { pairs: pairs.len() });
    }
    let (r, t) = match alignment {
        Alignment::Se3 => {
            let src: Vec<Vec3> = pairs.iter().map(|&(_, j)| estimate[j].1).collect();
            let dst: Vec<Vec3> = pairs.iter().map(|&(i, _)| reference[i].1).collect();
            align::umeyama_se3(&src, &dst).ok_or(EvalError::Degenerate)?
        }
        Alignment::None => (Quat::identity(), Vec3::zeros()),
    };
    Ok(pairs.iter().map(|&(i, j)| (reference[i], (estimate[j].0, r * estimate[j].1 + t, r * estimate[j].2))).collect())
}

/// The pose errors over time after association and alignment: (t, position error m, angle deg).
pub fn errors(reference: &[Pose], estimate: &[Pose], alignment: Alignment) -> Result<Vec<(f64, f64, f64)>, EvalError> {
    Ok(pose_errors(&aligned_pairs(reference, estimate, alignment)?))
}

fn pose_errors(pairs: &[(Pose, Pose)]) -> Vec<(f64, f64, f64)> {
    pairs.iter().map(|((tr, pr, qr), (_, p, q))| (*tr, (pr - p).norm(), qr.angle_to(q).to_degrees())).collect()
}

/// The largest step error (m) of consecutive aligned pairs and the truth's time of it.
fn largest_step_error(pairs: &[(Pose, Pose)]) -> (f64, f64) {
    pairs
        .windows(2)
        .map(|w| {
            let ((_, g0, _), (_, e0, _)) = w[0];
            let ((t1, g1, _), (_, e1, _)) = w[1];
            (((e1 - e0) - (g1 - g0)).norm(), t1)
        })
        .fold((0.0, f64::NAN), |best, x| if x.0 > best.0 { x } else { best })
}

pub fn evaluate(reference: &[Pose], estimate: &[Pose], alignment: Alignment) -> Result<Metrics, EvalError> {
    let pairs = aligned_pairs(reference, estimate, alignment)?;
    let (step_max_m, step_max_t) = largest_step_error(&pairs);
    let e = pose_errors(&pairs);
    let n = e.len() as f64;
    let ate_m = (e.iter().map(|x| x.1 * x.1).sum::<f64>() / n).sqrt();
    let truth_path: Vec<(f64, Vec3)> =
        associate(reference, estimate, MAX_DIFF_S).iter().map(|&(i, _)| (reference[i].0, reference[i].1)).collect();
    let distance_m = path_length(&truth_path);
    let warning = match alignment {
        Alignment::Se3 => {
            let pts: Vec<Vec3> = truth_path.iter().map(|p| p.1).collect();
            let spread = lateral_spread(&pts);
            (spread < MIN_LATERAL_SPREAD_PER_ATE * ate_m).then(|| format!("the track is nearly straight (it spreads {spread:.3} m across its main axis, the position error is {ate_m:.3} m): the SE3 alignment cannot fix the rotation about it, so the ARE is not meaningful (use --align none when both are in the same world frame)"))
        }
        Alignment::None => None,
    };
    Ok(Metrics {
        pairs: e.len(),
        ate_m,
        distance_m,
        ate_percent: (distance_m > 0.0).then(|| 100.0 * ate_m / distance_m),
        warning,
        ate_max_m: e.iter().map(|x| x.1).fold(0.0, f64::max),
        step_max_m,
        step_max_t,
        are_deg: (e.iter().map(|x| x.2 * x.2).sum::<f64>() / n).sqrt(),
        alignment: match alignment {
            Alignment::Se3 => "se3".into(),
            Alignment::None => "none".into(),
        },
    })
}

/// The evaluation as an SVG (top view and error over time).
pub fn plot_svg(reference: &[Pose], estimate: &[Pose], alignment: Alignment) -> Result<String, EvalError> {
    let pairs = aligned_pairs(reference, estimate, alignment)?;
    let truth: Vec<(f64, f64)> = pairs.iter().map(|(g, _)| (g.1.x, g.1.y)).collect();
    let est: Vec<(f64, f64)> = pairs.iter().map(|(_, e)| (e.1.x, e.1.y)).collect();
    let err: Vec<(f64, f64)> = pairs.iter().map(|(g, e)| (g.0, (g.1 - e.1).norm())).collect();
    Ok(plot::svg("icgvins eval", &truth, &est, &err))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::rot_z;

    #[test]
    fn se3_alignment_removes_a_rigid_transform_and_none_keeps_it() {
        let truth: Vec<Pose> = (0..100)
            .map(|k| {
                let t = k as f64 * 0.1;
                (t, Vec3::new(t.sin() * 5.0, t.cos() * 3.0, 0.1 * t), Quat::from_euler_angles(0.0, 0.0, t))
            })
            .collect();
        let (r, tr) = (rot_z(0.5), Vec3::new(10.0, -3.0, 2.0));
        let est: Vec<Pose> = truth.iter().map(|(t, p, q)| (*t + 0.002, r * p + tr, r * q)).collect();
        let m = evaluate(&truth, &est, Alignment::Se3).unwrap();
        assert_eq!(m.pairs, 100);
        assert!(m.ate_m < 1e-9 && m.are_deg < 1e-6, "{m:?}");
        let m = evaluate(&truth, &est, Alignment::None).unwrap();
        assert!(m.ate_m > 5.0 && (m.are_deg - 0.5f64.to_degrees()).abs() < 1e-6);
    }

    #[test]
    fn the_largest_step_error_finds_a_jump_and_ignores_a_constant_offset() {
        // 10 s at 2 m/s, 100 Hz; the estimate 0.5 m off throughout (no step error), and from 6 s on
        // a further 0.3 m north: one step of 0.3 m at t = 6.
        let truth: Vec<Pose> = (0..=1000).map(|k| (k as f64 / 100.0, Vec3::new(0.02 * k as f64, 0.0, 0.0), Quat::identity())).collect();
        let est: Vec<Pose> = truth
            .iter()
            .map(|(t, p, q)| (*t, p + Vec3::new(0.0, 0.5, 0.0) + if *t >= 6.0 { Vec3::new(0.3, 0.0, 0.0) } else { Vec3::zeros() }, *q))
            .collect();
        let m = evaluate(&truth, &est, Alignment::None).unwrap();
        assert!((m.step_max_m - 0.3).abs() < 1e-9 && (m.step_max_t - 6.0).abs() < 1e-9, "{} at {}", m.step_max_m, m.step_max_t);
        let m = evaluate(&truth, &truth, Alignment::None).unwrap();
        assert!(m.step_max_m < 1e-12, "{}", m.step_max_m);
    }

    #[test]
    fn distance_is_the_truth_path_without_its_jitter() {
        // 100 s at 1 m/s sampled at 200 Hz with +-1 mm alternating jitter across the track: every
        // step summed would add 0.4 m per second of it; the 0.5 s chords keep it out.
        let truth: Vec<Pose> = (0..=20000)
            .map(|k| {
                let t = k as f64 / 200.0;
                let jitter = if k % 2 == 0 { 1e-3 } else { -1e-3 };
                (t, Vec3::new(t, jitter, 0.0), Quat::identity())
            })
            .collect();
        let est: Vec<Pose> = truth.iter().map(|(t, p, q)| (*t, p + Vec3::new(0.0, 0.0, 0.5), *q)).collect();
        let m = evaluate(&truth, &est, Alignment::None).unwrap();
        assert!((m.distance_m - 100.0).abs() < 0.01, "{}", m.distance_m);
        let share = m.ate_percent.unwrap();
        assert!((share - 0.5).abs() < 1e-3, "{share}");
    }
}
