//! Competing heading hypotheses. On a slow start the GNSS cannot yet tell the heading apart (a
//! heading error is absorbed by the accelerometer bias until the body turns or accelerates), so the
//! initialization starts one window per heading around the circle. Each takes every new node; the
//! window with the least total cost (marginalized cost included, no GNSS reweighting, so the costs
//! compare) drives the INS; rivals clearly worse are dropped, and when one is left, or after
//! `MAX_PROVISIONAL_S`, it is the estimator.
use super::factors::imu::predict;
use super::state::GnssFix;
use super::window::SlidingWindow;
use crate::geometry::euler_zyx;
use crate::imu::{NavState, Preintegration};

/// a - b wrapped into (-pi, pi].
fn angle_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(std::f64::consts::TAU);
    if d > std::f64::consts::PI {
        d - std::f64::consts::TAU
    } else {
        d
    }
}

/// A rival this much costlier than the best is dropped: 1/2 chi2 of 25 for the one heading dof, a
/// 5-sigma difference.
pub const PRUNE_MARGIN: f64 = 12.5;
/// Rivals whose heading came within this of the best's are the same solution (rad, 5 deg).
pub const MERGE_RAD: f64 = 5.0 * std::f64::consts::PI / 180.0;
/// The longest the hypotheses compete (s).
pub const MAX_PROVISIONAL_S: f64 = 30.0;

pub struct Rivals {
    windows: Vec<(SlidingWindow, f64)>,
    since: f64,
}

impl Rivals {
    pub fn new(windows: Vec<(SlidingWindow, f64)>, since: f64) -> Self {
        Self { windows, since }
    }

    pub fn len(&self) -> usize {
        self.windows.len()
    }

    pub fn is_empty(&self) -> bool {
        self.windows.is_empty()
    }

    /// Adds the new node to every rival (its state predicted from that rival's newest node), then
    /// optimizes and re-trims each.
    pub fn step(&mut self, pre: &Preintegration, gnss: Option<GnssFix>, iterations: usize) {
        for (w, total) in self.windows.iter_mut() {
            let Some(last) = w.newest().map(|n| n.nav()) else { continue };
            let (p, q, v) = predict(pre, &last.p_wb, &last.q_wb, &last.v_wb, &last.bg, &last.ba);
            let state = NavState { t: pre.t1(), p_wb: p, q_wb: q, v_wb: v, ..last };
            w.push(&state, Some(pre.clone()), gnss);
            let rep = w.optimize_with(iterations);
            *total = w.total_cost(&rep);
            w.trim();
        }
    }

    /// Swaps in a rival that beats `best`, drops the clearly worse ones; true when `best` changed.
    pub fn resolve(&mut self, best: &mut SlidingWindow, best_total: &mut f64) -> bool {
        let mut switched = false;
        if let Some(i) = (0..self.windows.len()).min_by(|&a, &b| self.windows[a].1.total_cmp(&self.windows[b].1)) {
            if self.windows[i].1 < *best_total {
                std::mem::swap(best, &mut self.windows[i].0);
                std::mem::swap(best_total, &mut self.windows[i].1);
                switched = true;
            }
        }
        let limit = *best_total + PRUNE_MARGIN;
        let heading = |w: &SlidingWindow| w.newest().map(|n| euler_zyx(&n.nav().q_wb).z);
        let best_heading = heading(best);
        self.windows.retain(|(w, c)| {
            // A rival that converged to the best's heading is the same solution.
            let same = match (heading(w), best_heading) {
                (Some(a), Some(b)) => angle_diff(a, b).abs() < MERGE_RAD,
                _ => false,
            };
            *c <= limit && !same
        });
        switched
    }

    /// The competition is over: one heading left, or time up.
    pub fn decided(&self, t: f64) -> bool {
        self.windows.is_empty() || t - self.since > MAX_PROVISIONAL_S
    }
}
