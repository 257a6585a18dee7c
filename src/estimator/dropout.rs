//! Long GNSS dropouts (issue 17 item 4; seed 002 IV.D, "re-initialisation stage"). A dropout is
//! detected at a fix when no fix came for `after_s` and no node of the window holds one (the last
//! fixed node has been marginalized: the window has had only the camera and the IMU to go on). Then:
//!
//! 1. **Position alignment.** The fix enters the window as any other; the window's own solve moves
//!    the live estimate onto it at once (measured: 3 m of drift to 3 cm in one solve, urban). If the
//!    chi-square test kept the fix at its weight, the newest node's move is the drift: the history's
//!    dropout nodes take their share of it (distance travelled) and a full-graph solve starts
//!    (`Optimizer`). A fix the test down-weighted (a tunnel exit's multipath) waits for the next.
//!    (Holding the fixes back until several agreed was tried: a window with no fix in it is free
//!    along the directions the fixes observe, and its solves moved the estimate 1.1 m off meanwhile;
//!    robot seed 3, see docs/experiments.md.)
//! 2. **Full alignment.** Once the fixes after the dropout alone fix a 4-DoF frame transform to the
//!    yaw criterion (`yaw_std_rad`, seed 002 eq. 10-11: the frame re-initialized), the yaw drift is
//!    observable too: a second full-graph solve. The full graph holds every relative constraint of
//!    the dropout, so its solution spreads the yaw and position error over the dropout's nodes as the
//!    seed's rotation averaging and position distribution approximate it.
use super::initialization::align_4dof;
use super::options::DropoutOptions;
use super::window::SlidingWindow;
use crate::geometry::Vec3;
use crate::imu::ImuErrorModel;

/// The re-initialized frame's fit residuals, per degree of freedom against the fixes' std, that a
/// rigid track leaves (about 1; 3 admits a std claimed somewhat too small: the frame fit's test).
const FIT_CHI2_PER_DOF: f64 = 3.0;

/// What a fix after the window's solve asks of the optimizer.
#[derive(Debug, PartialEq)]
pub enum Action {
    None,
    /// Position alignment: the history's nodes after `since_t` take their share of `shift` (the
    /// window's move at the fix); a full-graph solve starts.
    Align {
        shift: Vec3,
        since_t: f64,
    },
    /// The frame re-initialized after the dropout passed the criterion: the second full-graph solve.
    Solve,
}

enum Stage {
    Tracking,
    /// After a dropout; `since_t` the last fix before it.
    Returning {
        since_t: f64,
    },
    /// Aligned in position; the fixes since (antenna position in the window, fix, std) until their
    /// frame's yaw std passes the criterion.
    Realigning {
        pairs: Vec<(f64, Vec3, Vec3, f64)>,
    },
}

pub struct Dropouts {
    opts: DropoutOptions,
    noise: ImuErrorModel,
    last_fix_t: Option<f64>,
    stage: Stage,
}

/// A fix that entered the window, after the solve: its time, the antenna position the INS predicted
/// and the one solved, the fix, its std, and whether the chi-square test kept its weight.
#[derive(Clone, Copy, Debug)]
pub struct Solved {
    pub t: f64,
    pub predicted: Vec3,
    pub solved: Vec3,
    pub fix: Vec3,
    pub std: f64,
    pub kept: bool,
}

impl Dropouts {
    pub fn new(opts: DropoutOptions, noise: ImuErrorModel, window: &SlidingWindow) -> Self {
        let last_fix_t = window.nodes().filter_map(|n| n.gnss.as_ref().map(|g| g.fix.t)).reduce(f64::max);
        Self { opts, noise, last_fix_t, stage: Stage::Tracking }
    }

    /// A fix at `t` is about to enter the window: is it the first after a dropout?
    pub fn before_fix(&mut self, window: &SlidingWindow, t: f64) {
        let in_window = window.nodes().any(|n| n.gnss.is_some());
        if let (Stage::Tracking | Stage::Realigning { .. }, Some(last)) = (&self.stage, self.last_fix_t) {
            if t - last > self.opts.after_s && !in_window {
                log::info!("GNSS dropout of {:.1} s ended at t={t:.2}", t - last);
                self.stage = Stage::Returning { since_t: last };
            }
        }
    }

    /// The fix after the window's solve.
    pub fn after_fix(&mut self, f: Solved) -> Action {
        match &mut self.stage {
            Stage::Tracking => {
                self.last_fix_t = Some(f.t);
                Action::None
            }
            Stage::Returning { since_t } => {
                if !f.kept {
                    // Down-weighted by the test: not the drift, perhaps multipath. The next fix.
                    return Action::None;
                }
                let since_t = *since_t;
                self.last_fix_t = Some(f.t);
                let shift = f.solved - f.predicted;
                log::info!("t={:.2}: position alignment after the dropout: the estimate moved {:.2} m onto the fix", f.t, shift.norm());
                self.stage = Stage::Realigning { pairs: vec![(0.0, f.solved, f.fix, f.std)] };
                Action::Align { shift, since_t }
            }
            Stage::Realigning { pairs } => {
                self.last_fix_t = Some(f.t);
                if !f.kept {
                    return Action::None;
                }
                // The fixes alone fix the frame: over the seconds since the alignment the track's
                // drift is far below their noise.
                pairs.push((0.0, f.predicted, f.fix, f.std));
                let Some(al) = align_4dof(pairs, &self.noise) else { return Action::None };
                if al.std_yaw > self.opts.yaw_std_rad || al.track_m < self.opts.min_track_m || al.chi2_per_dof > FIT_CHI2_PER_DOF {
                    return Action::None;
                }
                log::info!(
                    "frame re-initialized after the dropout at t={:.2}: yaw {:.2} deg off (std {:.2} deg) over {} fixes",
                    f.t,
                    al.yaw.to_degrees(),
                    al.std_yaw.to_degrees(),
                    pairs.len()
                );
                self.stage = Stage::Tracking;
                Action::Solve
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimator::gnss_outliers::GnssTest;
    use crate::estimator::state::GnssFix;
    use crate::estimator::window::WindowConfig;
    use crate::imu::NavState;

    fn window(nodes: &[(f64, Vec3)], fixed: bool) -> SlidingWindow {
        let cfg = WindowConfig {
            size: 50,
            lever_arm: Vec3::zeros(),
            iterations: 5,
            gnss_test: GnssTest::default(),
            keep_history: true,
            marginals: false,
        };
        let mut w = SlidingWindow::new(cfg);
        for &(t, p_wb) in nodes {
            let s =
                NavState { t, p_wb, q_wb: crate::geometry::Quat::identity(), v_wb: Vec3::zeros(), bg: Vec3::zeros(), ba: Vec3::zeros() };
            w.push(&s, None, fixed.then_some(GnssFix { t, p_w: p_wb, std: Vec3::repeat(0.2) }));
        }
        w
    }

    fn noise() -> ImuErrorModel {
        ImuErrorModel { arw: 1e-4, vrw: 1e-3, gb_rw: 1e-6, ab_rw: 1e-5, gb_std: 1e-4, ab_std: 1e-3 }
    }

    fn solved(t: f64, predicted: Vec3, solved: Vec3, kept: bool) -> Solved {
        Solved { t, predicted, solved, fix: solved, std: 0.2, kept }
    }

    /// A car at 10 m/s along north whose estimate drifted 3 m east during a 20 s dropout: the first
    /// fix after it is down-weighted by the window's test and changes nothing; the next, kept, gives
    /// the window's move as the drift; the fixes after that re-initialize the frame once 1 deg is
    /// reached over the track, once.
    #[test]
    fn a_return_is_aligned_at_the_first_kept_fix_and_the_frame_reinitialized() {
        let opts = DropoutOptions { after_s: 10.0, yaw_std_rad: 1f64.to_radians(), min_track_m: 1.0 };
        let truth = |t: f64| Vec3::new(10.0 * t, 0.0, 0.0);
        let before = window(&[(0.0, truth(0.0))], true);
        let mut d = Dropouts::new(opts, noise(), &before);
        let drift = Vec3::new(0.0, 3.0, 0.0);
        let after = window(&[(19.0, truth(19.0) - drift), (20.0, truth(20.0) - drift)], false);
        d.before_fix(&after, 20.0);
        assert_eq!(d.after_fix(solved(20.0, truth(20.0) - drift, truth(20.0) - drift + Vec3::new(0.0, 30.0, 0.0), false)), Action::None);
        d.before_fix(&after, 21.0);
        assert_eq!(d.after_fix(solved(21.0, truth(21.0) - drift, truth(21.0), true)), Action::Align { shift: drift, since_t: 0.0 });
        let mut solved_at = None;
        for t in (22..60).map(f64::from) {
            // The window holds the fixes now: no new dropout.
            d.before_fix(&window(&[(t, truth(t))], true), t);
            match d.after_fix(solved(t, truth(t), truth(t), true)) {
                Action::None => {}
                Action::Solve => {
                    solved_at = Some(t);
                    break;
                }
                a => panic!("{a:?}"),
            }
        }
        let t = solved_at.expect("the frame re-initialized");
        // 0.2 m / (10 m * sqrt(sum of squared distances from the centroid)) < 1 deg after ~4 fixes.
        assert!((2.0..=6.0).contains(&(t - 21.0)), "after {} fixes", t - 21.0);
        assert_eq!(d.after_fix(solved(t + 1.0, truth(t + 1.0), truth(t + 1.0), true)), Action::None);
    }

    /// A gap shorter than `after_s`, or one with a fix still in the window, is no dropout.
    #[test]
    fn short_gaps_and_fixes_in_the_window_are_no_dropout() {
        let opts = DropoutOptions { after_s: 5.0, yaw_std_rad: 1f64.to_radians(), min_track_m: 1.0 };
        let empty = window(&[(0.0, Vec3::zeros())], false);
        let held = window(&[(0.0, Vec3::zeros())], true);
        let mut d = Dropouts::new(opts, noise(), &held);
        for (t, w) in [(4.0, &empty), (12.0, &held)] {
            d.before_fix(w, t);
            assert_eq!(d.after_fix(solved(t, Vec3::zeros(), Vec3::new(1.0, 0.0, 0.0), true)), Action::None, "t={t}");
        }
        d.before_fix(&empty, 18.0);
        assert!(
            matches!(d.after_fix(solved(18.0, Vec3::zeros(), Vec3::new(1.0, 0.0, 0.0), true)), Action::Align { since_t, .. } if since_t == 12.0)
        );
    }
}
