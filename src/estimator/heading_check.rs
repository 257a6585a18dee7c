//! Re-opening an accepted heading the window's data disagree with (issue 22 item 2). The heading a
//! run starts from (the GNSS/INS alignment's, or the frame transform's after a start without GNSS)
//! lives on in the marginalization prior, which holds it with the std it was accepted at. When that
//! std was too small (a MAV's take-off: 2 deg off at a claimed 0.23, one seed in nine), the prior
//! defends the wrong heading against every fix that comes after. So, every `CHECK_EVERY_S` of
//! window time with fixes in it, the last `STRETCH_S` of track (the kept history's nodes and the
//! window's, with their preintegrations and fixes) is solved as a window of its own, with nothing
//! on its heading, and its newest node's yaw compared with the window's, against both claims'
//! std. Beyond `SIGMAS` of it, twice running (the second stretch has 5 s more of track), the
//! heading is re-opened: the window takes the stretch's states, and its prior's heading is
//! replaced by the stretch's (the prior gathers more as nodes leave). Counted and logged as
//! `heading_reopened`.
use super::factors::LinearPrior;
use super::state::Key;
use super::window::{SlidingWindow, WindowConfig};
use crate::geometry::yaw_between;
use crate::imu::ImuErrorModel;
use crate::solver::BlockKind;

/// Window time between checks (s): each costs one more solve and two marginal covariances of the
/// window, and a heading that is wrong while claimed right is a slow error (it grows with the
/// distance flown), not a jump.
pub const CHECK_EVERY_S: f64 = 5.0;

/// The disagreement, in the difference's std, that re-opens the heading: for gross errors only.
/// Both claims are overconfident on a MAV (the window's yaw NEES 5-13 on the EuRoC tracks; a
/// stretch 2.6 deg off at a claimed 0.89, V2_03 seed 1, which a 3-sigma test took and made the run
/// worse, 0.73 -> 1.18 deg ARE, while it helped on MH_03 seed 3 at 3.0 sigma, 1.05 -> 0.62): at 5
/// sigma none of the nine track runs re-opens, and a heading 20 deg off at a claimed 0.5 does.
pub const SIGMAS: f64 = 5.0;

/// Solver iterations of the solves with the heading released: the window's own budget (10) is
/// for a small step from the last solve, and a heading 10 deg off took 18 (a test's circle).
const CHECK_ITERATIONS: usize = 50;

/// The stretch of track (s) whose own heading the window's is tested against: the last 20 s, the
/// history's nodes and the window's (a MAV's take-off of 10-20 s gives the alignment a heading to a
/// degree or two; the gins window alone spans 1-2 s and gives 30-500 deg).
const STRETCH_S: f64 = 20.0;

/// The stretch's first velocity is the fixes' to find: a prior that holds nothing.
const LOOSE_SPEED_M_S: f64 = 100.0;

/// Fixes the window must hold for its own heading to mean anything.
const MIN_FIXES: usize = 3;

/// A heading re-opened: when, by how much the window's own data moved the newest node's yaw (rad,
/// positive turning about the down axis), and that difference's std (rad).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reopened {
    pub t: f64,
    pub yaw_change_rad: f64,
    pub std_rad: f64,
}

/// When the next check is due, and the IMU's bias priors for the stretch.
#[derive(Clone, Debug)]
pub struct HeadingCheck {
    next_t: Option<f64>,
    /// The sign of the last check's disagreement, when it was beyond the test.
    pending: Option<f64>,
    noise: ImuErrorModel,
}

impl HeadingCheck {
    pub fn new(noise: ImuErrorModel) -> Self {
        Self { next_t: None, pending: None, noise }
    }

    /// After a solve of `window`: checks its prior's heading when a check is due (see the module),
    /// and re-opens it when the stretch's data disagree. The landmarks the window's second solve
    /// culled are returned with it (the front end hears of them).
    pub fn check(&mut self, window: &mut SlidingWindow) -> Option<(Reopened, Vec<u64>)> {
        let newest = window.newest()?.nav();
        if self.next_t.map(|t| newest.t < t).unwrap_or(false) {
            return None;
        }
        // While the frame transform is estimated its yaw is the heading (it has its own criterion).
        if window.frame_gw.is_some() || window.nodes().filter(|n| n.gnss.is_some()).count() < MIN_FIXES {
            return None;
        }
        self.next_t = Some(newest.t + CHECK_EVERY_S);
        let std_full = window.newest_yaw_std()?;
        let mut free = self.stretch(window, newest.t - STRETCH_S)?;
        if !free.optimize_with(CHECK_ITERATIONS).usable {
            return None;
        }
        let std_free = free.newest_yaw_std()?;
        let q_free = free.newest()?.nav().q_wb;
        let change = yaw_between(&newest.q_wb, &q_free);
        // Both claims as if independent: the window's estimate holds the stretch's data, so the
        // difference's variance is at most this (`std_free^2 - std_full^2` if both were exact;
        // taken so, a stretch that overlaps the initialization's track differed by 0.65 deg at
        // a std of 0.15: V2_03 seed 1).
        let std = std_free.hypot(std_full);
        log::debug!(
            "heading check at t={:.2}: the stretch turns it {:+.2} deg, std of the difference {:.2} deg (window {:.2}, stretch {:.2})",
            newest.t,
            change.to_degrees(),
            std.to_degrees(),
            std_full.to_degrees(),
            std_free.to_degrees()
        );
        if !(change.is_finite() && std.is_finite()) || change.abs() <= SIGMAS * std {
            self.pending = None;
            return None;
        }
        // A stretch's own heading can be as overconfident as the take-off's (one 8.3 deg off at a
        // claimed 2.3, V1_01 seed 1): the next check, with 5 s more of track, must agree.
        if self.pending != Some(change.signum()) {
            self.pending = Some(change.signum());
            return None;
        }
        self.pending = None;
        // The window takes the stretch's states for its nodes, and its prior the stretch's heading
        // at its oldest node in place of its own (the history's initial prior loses its heading
        // too: the final full-graph solve has the fixes).
        let states: Vec<_> = free.nodes().skip(free.len() - window.len()).map(|n| n.nav()).collect();
        let q_oldest = states.first()?.q_wb;
        window.set_states(&states);
        window.release_prior_yaw();
        window.add_prior_yaw(&q_oldest, std_free);
        if let Some(h) = window.history.as_mut() {
            h.release_prior_yaw();
        }
        window.reset_gnss_weights();
        let report = window.optimize_with(CHECK_ITERATIONS);
        Some((Reopened { t: newest.t, yaw_change_rad: change, std_rad: std }, report.culled.into_iter().collect()))
    }

    /// The last `STRETCH_S` of track as a window of its own: the history's nodes since `t0` and
    /// the window's, their preintegrations and fixes, no camera, no prior but the IMU's turn-on
    /// bias std on its first node: its heading is the fixes' and the IMU's over the stretch alone.
    fn stretch(&self, window: &SlidingWindow, t0: f64) -> Option<SlidingWindow> {
        let mut chain = window.history.as_ref().map(|h| h.since(t0)).unwrap_or_default();
        let mut tail = window.chain();
        if chain.is_empty() {
            // The first window node has no predecessor in the stretch.
            if let Some(first) = tail.first_mut() {
                first.2 = None;
            }
        }
        chain.append(&mut tail);
        if chain.len() < 2 || chain.iter().skip(1).any(|(_, _, pre)| pre.is_none()) {
            return None;
        }
        let cfg = WindowConfig { size: usize::MAX, keep_history: false, marginals: false, ..window.cfg.clone() };
        let mut w = SlidingWindow::new(cfg);
        for (state, fix, pre) in &chain {
            let id = w.push(state, pre.as_ref().map(|p| (**p).clone()), *fix);
            if w.len() == 1 {
                let (g, a) = (self.noise.gb_std, self.noise.ab_std);
                let std = [LOOSE_SPEED_M_S, LOOSE_SPEED_M_S, LOOSE_SPEED_M_S, g, g, g, a, a, a];
                let sb = w.newest()?.sb;
                w.add_prior(LinearPrior::diagonal(BlockKind::Vector(9), &sb, &std), vec![Key::SpeedBias(id)]);
            }
        }
        Some(w)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimator::factors::LinearPrior;
    use crate::estimator::gnss_outliers::GnssTest;
    use crate::estimator::state::{GnssFix, Key};
    use crate::estimator::window::WindowConfig;
    use crate::geometry::{rot_z, Quat, Vec3};
    use crate::imu::{ImuSample, NavState, Preintegration};
    use crate::solver::BlockKind;

    /// A level body flying a 4 m circle at 2 m/s (1 m/s^2 inwards, its attitude held), 20 cm
    /// fixes every 0.5 s, an exact IMU; the window starts with every attitude `yaw_err` off and a
    /// prior holding the first node's heading there at 0.5 deg (positions, speed and biases at the
    /// truth, loosely). Returns the window after its first solve and the true attitude.
    fn circle(yaw_err: f64, fix_noise: &[Vec3]) -> SlidingWindow {
        let noise = test_noise();
        let g_w = Vec3::new(0.0, 0.0, 9.8);
        let (radius, omega) = (4.0, 0.5);
        let p = |t: f64| radius * Vec3::new((omega * t).cos(), (omega * t).sin(), 0.0);
        let v = |t: f64| radius * omega * Vec3::new(-(omega * t).sin(), (omega * t).cos(), 0.0);
        let a = |t: f64| -omega * omega * p(t);
        let q_est = rot_z(yaw_err);
        let cfg = WindowConfig {
            size: 20,
            lever_arm: Vec3::zeros(),
            iterations: 10,
            gnss_test: GnssTest::default(),
            keep_history: false,
            marginals: false,
        };
        let mut w = SlidingWindow::new(cfg);
        let (dt, rate) = (0.5, 100.0);
        for (i, noise_i) in fix_noise.iter().enumerate() {
            let t = i as f64 * dt;
            let st = NavState { t, p_wb: p(t), q_wb: q_est, v_wb: v(t), bg: Vec3::zeros(), ba: Vec3::zeros() };
            let pre = (i > 0).then(|| {
                let t0 = t - dt;
                let mut pre = Preintegration::new(t0, Vec3::zeros(), Vec3::zeros(), g_w, Vec3::zeros(), noise, None);
                let steps = (dt * rate) as usize;
                for k in 1..=steps {
                    let tk = t0 + (k as f64 - 0.5) / rate;
                    // Body = world in attitude: the specific force is a - g.
                    pre.add(&ImuSample::new(t0 + k as f64 / rate, 1.0 / rate, Vec3::zeros(), (a(tk) - g_w) / rate));
                }
                pre
            });
            let id = w.push(&st, pre, Some(GnssFix { t, p_w: p(t) + noise_i, std: Vec3::repeat(0.2) }));
            if i == 0 {
                let node = w.newest().cloned().expect("a node");
                let att = 0.5f64.to_radians();
                let std = [0.2, 0.2, 0.2, att, att, att, 0.5, 0.5, 0.5, 1e-4, 1e-4, 1e-4, 1e-3, 1e-3, 1e-3];
                let j = nalgebra::DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(15, std.iter().map(|s| 1.0 / s)));
                let prior = LinearPrior::new(
                    vec![BlockKind::Pose, BlockKind::Vector(9)],
                    vec![node.pose.to_vec(), node.sb.to_vec()],
                    nalgebra::DVector::zeros(15),
                    j,
                );
                w.add_prior(prior, vec![Key::Pose(id), Key::SpeedBias(id)]);
            }
        }
        w.optimize();
        w
    }

    fn test_noise() -> ImuErrorModel {
        ImuErrorModel { arw: 1e-4, vrw: 1e-3, gb_rw: 1e-6, ab_rw: 1e-5, gb_std: 1e-4, ab_std: 1e-3 }
    }

    /// Deterministic fix noise: +-20 cm, not white but without a trend.
    fn fix_noise(n: usize) -> Vec<Vec3> {
        (0..n).map(|i| 0.2 * Vec3::new((i as f64 * 2.3).sin(), (i as f64 * 1.7 + 0.4).cos(), 0.0)).collect()
    }

    #[test]
    fn a_confident_wrong_heading_is_reopened_and_a_right_one_is_not() {
        let noise = fix_noise(20);
        let mut right = circle(0.0, &noise);
        assert!(HeadingCheck::new(test_noise()).check(&mut right).is_none(), "a right heading held");
        let yaw_err = 20f64.to_radians();
        let mut wrong = circle(yaw_err, &noise);
        let before = yaw_between(&Quat::identity(), &wrong.newest().map(|n| n.nav().q_wb).expect("a node"));
        assert!(before.abs() > 0.5 * yaw_err, "the prior defends the wrong heading: {:.2} deg", before.to_degrees());
        let mut check = HeadingCheck::new(test_noise());
        assert!(check.check(&mut wrong).is_none(), "one check alone does not re-open");
        check.next_t = None;
        let (reopened, _) = check.check(&mut wrong).expect("re-opened at the second");
        let after = yaw_between(&Quat::identity(), &wrong.newest().map(|n| n.nav().q_wb).expect("a node"));
        assert!(after.abs() < 3.0 * reopened.std_rad && after.abs() < 0.2 * yaw_err, "{reopened:?}, {:.2} deg after", after.to_degrees());
        // The window takes the stretch's heading (its own solve after it moves it a little).
        let taken = reopened.yaw_change_rad - (after - before);
        assert!(
            taken.abs() < 0.2 * reopened.std_rad,
            "the window left the stretch's heading by {:.3} deg: {reopened:?}",
            taken.to_degrees()
        );
    }
}
