//! The kept history (issue 17; seed 002 IV.D and its "final trajectory estimates"): every node that
//! leaves the window is kept with its fix, the preintegration to its successor and what the camera
//! said about its neighbourhood (`RelativePosesFactor`), so that the whole trajectory can be
//! optimized again: at the end of a run (`history.tum`), and after a long dropout.
//!
//! What a node costs: its state and fix (~200 B), the preintegration to its successor (two 15x15
//! matrices, 4 KB, plus the IMU samples it spans, 72 B each: 14 KB per second of data at 200 Hz)
//! and the visual constraint (`6m x r` with at most `MAX_OBSERVERS` observers: up to 7 KB).
//! `History::heap_bytes` counts it; `summary.json` reports it.
use super::factors::{GnssFactor, ImuFactor, LinearPrior, RelativePosesFactor};
use super::gnss_outliers::{inflation_for, GnssTest};
use super::marginalization::{marginalize, LinearizedFactor};
use super::state::{GnssFix, Key, Node, NodeId};
use super::world_move::WorldChange;
use crate::geometry::{vec3, Vec3};
use crate::imu::{NavState, Preintegration};
use crate::solver::Linearization;
use crate::solver::{BlockId, LinearSolver, Loss, Problem, SolverOptions};
use std::collections::BTreeMap;
use std::sync::Arc;

/// The visual constraint of a departing node keeps the keyframes nearest after it that saw its
/// landmarks, at most this many: the information of the farther ones reaches it through theirs, and
/// the cost stays bounded (the full `6m x 6m` of a 20-node window would be 115 KB per node).
pub const MAX_OBSERVERS: usize = 4;

/// A node as it left the window, with what ties it to its successors.
#[derive(Clone, Debug)]
pub struct Departed {
    pub node: Node,
    /// The preintegration to the next node (none for the last).
    pub imu_to_next: Option<(NodeId, Arc<Preintegration>)>,
    /// The camera's constraint on the observing nodes relative to this one.
    pub visual: Option<(Vec<NodeId>, RelativePosesFactor)>,
}

#[derive(Clone, Debug)]
struct HistoryNode {
    t: f64,
    pose: [f64; 7],
    sb: [f64; 9],
    gnss: Option<GnssFix>,
}

impl HistoryNode {
    fn nav(&self, id: NodeId) -> NavState {
        Node { id, t: self.t, pose: self.pose, sb: self.sb, gnss: None, visual: None }.nav()
    }

    /// Moves the node with the world (`WorldChange::nav`); its bias changes (gyro, accelerometer).
    fn move_by(&mut self, id: NodeId, change: &WorldChange) -> (Vec3, Vec3) {
        let old = self.nav(id);
        let new = change.nav(&old);
        let moved = Node::from_nav(id, &new);
        (self.pose, self.sb) = (moved.pose, moved.sb);
        change.bias_shift(&old, &new)
    }
}

/// What a full-graph solve did.
#[derive(Clone, Debug, Default)]
pub struct HistoryReport {
    pub nodes: usize,
    pub iterations: usize,
    pub solver_s: f64,
    pub usable: bool,
    /// Fixes the chi-square test down-weighted in the final step.
    pub reweighted: usize,
}

#[derive(Clone, Default)]
pub struct History {
    nodes: BTreeMap<NodeId, HistoryNode>,
    imu: Vec<(NodeId, NodeId, Arc<Preintegration>)>,
    visual: Vec<(NodeId, Vec<NodeId>, RelativePosesFactor)>,
    /// The initialization's prior, once every block it is on has left the window.
    prior: Option<(LinearPrior, Vec<Key>)>,
    heap: usize,
}

impl History {
    pub fn len(&self) -> usize {
        self.nodes.len()
    }
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// Bytes held (the IMU samples are counted at their size in the preintegration).
    pub fn heap_bytes(&self) -> usize {
        self.heap
    }

    pub fn add(&mut self, d: Departed) {
        let id = d.node.id;
        self.heap += std::mem::size_of::<HistoryNode>() + 32;
        self.nodes.insert(id, HistoryNode { t: d.node.t, pose: d.node.pose, sb: d.node.sb, gnss: d.node.gnss.map(|g| g.fix) });
        if let Some((next, pre)) = d.imu_to_next {
            self.heap += std::mem::size_of::<Preintegration>() + pre.samples_bytes();
            self.imu.push((id, next, pre));
        }
        if let Some((observers, f)) = d.visual {
            self.heap += f.heap_bytes() + observers.len() * 8;
            self.visual.push((id, observers, f));
        }
    }

    /// The initialization's prior on the first node(s): kept so that the full graph has the
    /// information the window started with.
    pub fn set_prior(&mut self, prior: LinearPrior, keys: Vec<Key>) {
        self.prior = Some((prior, keys));
    }

    /// Moves the history into another world frame, as `SlidingWindow::move_world` does the window.
    pub fn move_world(&mut self, change: &WorldChange) {
        let mut shift = BTreeMap::new();
        for (&id, n) in self.nodes.iter_mut() {
            shift.insert(id, n.move_by(id, change));
        }
        for (_, _, pre) in self.imu.iter_mut() {
            let pre = Arc::make_mut(pre);
            pre.w_ie = change.w_ie;
            pre.g_w += change.dg;
        }
        if let Some((prior, keys)) = self.prior.as_mut() {
            let blocks: Vec<_> = keys.iter().map(|k| super::world_move::world_block(k, &shift)).collect();
            prior.move_world(&blocks, &change.r, &change.t);
        }
    }

    /// A dropout's position drift taken out (seed 002 IV.D, position alignment): the nodes after
    /// `after_t` (the last fix before it) move by `shift` in proportion to the distance travelled
    /// since then, the newest by all of it (the window, beyond, moves by all of it too).
    pub fn spread_shift(&mut self, after_t: f64, shift: &Vec3) {
        let dropout: Vec<NodeId> = self.nodes.iter().filter(|(_, n)| n.t > after_t).map(|(&id, _)| id).collect();
        let before = self.nodes.values().rev().find(|n| n.t <= after_t).map(|n| vec3(&n.pose));
        let mut last = before.or_else(|| dropout.first().map(|id| vec3(&self.nodes[id].pose)));
        let mut travelled = Vec::with_capacity(dropout.len());
        let mut d = 0.0;
        for id in &dropout {
            let p = vec3(&self.nodes[id].pose);
            d += last.map(|l| (p - l).norm()).unwrap_or(0.0);
            last = Some(p);
            travelled.push(d);
        }
        if d <= 0.0 {
            return;
        }
        for (id, di) in dropout.iter().zip(travelled) {
            if let Some(n) = self.nodes.get_mut(id) {
                for a in 0..3 {
                    n.pose[a] += shift[a] * di / d;
                }
            }
        }
    }

    /// Moves every node rigidly by `x' = R x + t` in the same world frame (the biases and the Earth
    /// rate stay).
    pub fn transform(&mut self, r: &crate::geometry::Quat, t: &Vec3) {
        let change = WorldChange::rigid(*r, *t);
        for (&id, n) in self.nodes.iter_mut() {
            n.move_by(id, &change);
        }
    }

    /// Every node's pose and speed-bias block, by id (what a full-graph solve gives back).
    pub fn blocks(&self) -> BTreeMap<NodeId, ([f64; 7], [f64; 9])> {
        self.nodes.iter().map(|(&id, n)| (id, (n.pose, n.sb))).collect()
    }

    /// Takes a full-graph solve's states for the nodes it had; the nodes that left the window after
    /// it started (`newer`: ids above its newest) move by the window's own correction `x' = R x + t`.
    pub fn take_solution(&mut self, solved: &BTreeMap<NodeId, ([f64; 7], [f64; 9])>, r: &crate::geometry::Quat, t: &Vec3) {
        let newest_solved = solved.keys().next_back().copied();
        let change = WorldChange::rigid(*r, *t);
        for (&id, n) in self.nodes.iter_mut() {
            if let Some((pose, sb)) = solved.get(&id) {
                (n.pose, n.sb) = (*pose, *sb);
            } else if newest_solved.map(|s| id > s).unwrap_or(false) {
                n.move_by(id, &change);
            }
        }
    }

    /// A node's state.
    pub fn state(&self, id: NodeId) -> Option<NavState> {
        self.nodes.get(&id).map(|n| n.nav(id))
    }

    /// The nodes' states, oldest first.
    pub fn states(&self) -> Vec<NavState> {
        self.nodes.iter().map(|(&id, n)| n.nav(id)).collect()
    }

    /// Optimizes the whole history: IMU factors between consecutive nodes, every fix (the chi-square
    /// reweighting between two solves, as the window does), the camera's relative constraints and
    /// the initialization's prior. The nodes take the solution when it is usable.
    pub fn optimize(&mut self, lever_b: Vec3, test: &GnssTest, iterations: usize) -> HistoryReport {
        let mut report = HistoryReport { nodes: self.nodes.len(), ..Default::default() };
        if self.nodes.len() < 2 {
            return report;
        }
        let mut inflation: BTreeMap<NodeId, f64> = self.nodes.iter().filter(|(_, n)| n.gnss.is_some()).map(|(&id, _)| (id, 1.0)).collect();
        let half = (iterations / 2).max(1);
        for step in 0..2 {
            let (mut problem, blocks, gnss) = self.build(lever_b, &inflation);
            let opts = SolverOptions {
                max_iterations: if step == 0 { half } else { iterations.saturating_sub(half).max(1) },
                linear_solver: LinearSolver::SparseNormalCholesky,
                ..SolverOptions::default()
            };
            let s = problem.solve(&opts);
            report.iterations += s.iterations as usize;
            report.solver_s += s.time_s;
            report.usable = s.usable;
            if !s.usable {
                return report;
            }
            for (id, n) in self.nodes.iter_mut() {
                n.pose.copy_from_slice(problem.value(blocks[id].0));
                n.sb.copy_from_slice(problem.value(blocks[id].1));
            }
            if step == 1 {
                break;
            }
            // The window's test against each fix's own std, on the full graph's residuals.
            let mut changed = false;
            report.reweighted = 0;
            for (id, rid) in gnss {
                let Some(r) = problem.evaluate_residual(rid, 3) else { continue };
                let k_old = inflation[&id];
                let chi2_own = r.iter().map(|x| x * x).sum::<f64>() * k_old * k_old;
                let k = inflation_for(chi2_own, test);
                report.reweighted += usize::from(k > 1.0);
                if (k - k_old).abs() > 1e-3 * k_old {
                    inflation.insert(id, k);
                    changed = true;
                }
            }
            if !changed {
                break;
            }
            // Intervals whose bias estimate moved far are integrated again before the second solve.
            for (a, _, pre) in self.imu.iter_mut() {
                if let Some(n) = self.nodes.get(a) {
                    let (bg, ba) = (Vec3::new(n.sb[3], n.sb[4], n.sb[5]), Vec3::new(n.sb[6], n.sb[7], n.sb[8]));
                    Arc::make_mut(pre).maybe_reintegrate(&bg, &ba);
                }
            }
        }
        report
    }

    #[allow(clippy::type_complexity)]
    fn build(
        &self,
        lever_b: Vec3,
        inflation: &BTreeMap<NodeId, f64>,
    ) -> (Problem, BTreeMap<NodeId, (BlockId, BlockId)>, Vec<(NodeId, crate::solver::ResidualId)>) {
        let mut problem = Problem::new();
        let mut blocks = BTreeMap::new();
        for (&id, n) in &self.nodes {
            let p = problem.add_block(Key::Pose(id).kind(), &n.pose);
            let sb = problem.add_block(Key::SpeedBias(id).kind(), &n.sb);
            blocks.insert(id, (p, sb));
        }
        for (a, b, pre) in &self.imu {
            let (Some(&(pa, sa)), Some(&(pb, sbb))) = (blocks.get(a), blocks.get(b)) else { continue };
            // The window counted and left out an interval without a usable covariance already.
            if let Some(f) = ImuFactor::new(pre.clone()) {
                problem.add_residual(Box::new(f), &[pa, sa, pb, sbb], Loss::None);
            }
        }
        let mut gnss = Vec::new();
        for (&id, n) in &self.nodes {
            if let Some(fix) = &n.gnss {
                let k = inflation.get(&id).copied().unwrap_or(1.0);
                let f = GnssFactor { p_w: fix.p_w, std: fix.std * k, lever_b };
                gnss.push((id, problem.add_residual(Box::new(f), &[blocks[&id].0], Loss::None)));
            }
        }
        for (anchor, observers, f) in &self.visual {
            let ids: Option<Vec<BlockId>> = std::iter::once(anchor).chain(observers.iter()).map(|id| blocks.get(id).map(|b| b.0)).collect();
            if let Some(ids) = ids {
                problem.add_residual(Box::new(f.clone()), &ids, Loss::None);
            }
        }
        if let Some((prior, keys)) = &self.prior {
            let ids: Option<Vec<BlockId>> = keys
                .iter()
                .map(|k| match k {
                    Key::Pose(id) => blocks.get(id).map(|b| b.0),
                    Key::SpeedBias(id) => blocks.get(id).map(|b| b.1),
                    _ => None,
                })
                .collect();
            if let Some(ids) = ids {
                problem.add_residual(Box::new(prior.clone()), &ids, Loss::None);
            }
        }
        (problem, blocks, gnss)
    }
}

/// The camera's constraint a departing node leaves: from the linearized reprojection factors of
/// the landmarks anchored in it (keys `[anchor pose, observing pose, extrinsic, landmark, time
/// offset]`, robust weights applied), the anchor pose, extrinsic and time offset held fixed, the
/// landmarks eliminated. None without observers.
pub fn relative_constraint(
    factors: &[LinearizedFactor],
    anchor: NodeId,
    value: impl Fn(Key) -> Vec<f64>,
) -> Option<(Vec<NodeId>, RelativePosesFactor)> {
    let mut observers: Vec<NodeId> = factors
        .iter()
        .filter_map(|f| match f.keys.get(1) {
            Some(Key::Pose(n)) if *n != anchor => Some(*n),
            _ => None,
        })
        .collect();
    observers.sort_unstable();
    observers.dedup();
    observers.truncate(MAX_OBSERVERS);
    let mut landmarks = Vec::new();
    let mut lin = Vec::new();
    for f in factors {
        let (Some(Key::Pose(n)), Some(Key::Landmark(l))) = (f.keys.get(1), f.keys.get(3)) else { continue };
        if !observers.contains(n) || f.lin.jacobians.len() < 4 {
            continue;
        }
        landmarks.push(Key::Landmark(*l));
        lin.push(LinearizedFactor {
            keys: vec![Key::Pose(*n), Key::Landmark(*l)],
            lin: Linearization {
                residuals: f.lin.residuals.clone(),
                jacobians: vec![f.lin.jacobians[1].clone(), f.lin.jacobians[3].clone()],
            },
        });
    }
    landmarks.sort_unstable();
    landmarks.dedup();
    // A stereo pair's own-frame factor (keys `[landmark, time offset, stereo]`) holds the depth the
    // observers' constraint rests on: it goes in with the time offset and the pair fixed.
    for f in factors {
        if let ([Key::Landmark(l), Key::TimeOffset, ..], Some(j)) = (f.keys.as_slice(), f.lin.jacobians.first()) {
            if landmarks.binary_search(&Key::Landmark(*l)).is_ok() {
                lin.push(LinearizedFactor {
                    keys: vec![Key::Landmark(*l)],
                    lin: Linearization { residuals: f.lin.residuals.clone(), jacobians: vec![j.clone()] },
                });
            }
        }
    }
    let m = marginalize(&lin, &landmarks, &value)?;
    let kept: Vec<NodeId> = m.keys.iter().filter_map(|k| k.node()).collect();
    if kept.len() != m.keys.len() || kept.is_empty() {
        return None;
    }
    let h = m.prior.j.transpose() * &m.prior.j;
    let x_a = value(Key::Pose(anchor));
    let xs: Vec<Vec<f64>> = kept.iter().map(|&n| value(Key::Pose(n))).collect();
    let refs: Vec<&[f64]> = xs.iter().map(|x| x.as_slice()).collect();
    let f = RelativePosesFactor::from_information(&x_a, &refs, &h)?;
    Some((kept, f))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::imu::{ImuErrorModel, ImuSample};

    /// A level body at 1 m/s along north, exact IMU, fixes at every other node: the history's
    /// nodes, stored with a drift of 5 cm and 0.1 m/s more per node across the track, come back to
    /// the truth once optimized.
    #[test]
    fn the_full_graph_takes_a_drifted_history_back_to_the_fixes() {
        let noise = ImuErrorModel { arw: 1e-4, vrw: 1e-3, gb_rw: 1e-6, ab_rw: 1e-5, gb_std: 1e-4, ab_std: 1e-3 };
        let g_w = Vec3::new(0.0, 0.0, 9.8);
        let (dt_node, rate) = (0.5, 100.0);
        let truth = |t: f64| NavState {
            t,
            p_wb: Vec3::new(t, 0.0, 0.0),
            q_wb: crate::geometry::Quat::identity(),
            v_wb: Vec3::new(1.0, 0.0, 0.0),
            bg: Vec3::zeros(),
            ba: Vec3::zeros(),
        };
        let mut h = History::default();
        let n = 20;
        for i in 0..n {
            let t = i as f64 * dt_node;
            let mut s = truth(t);
            s.p_wb.y += 0.05 * i as f64;
            s.v_wb.y += 0.1 * i as f64;
            let mut node = Node::from_nav(i, &s);
            if i % 2 == 0 {
                let fix = GnssFix { t, p_w: truth(t).p_wb, std: Vec3::repeat(0.02) };
                node.gnss = Some(super::super::state::GnssObservation::new(fix));
            }
            let imu_to_next = (i + 1 < n).then(|| {
                let mut pre = Preintegration::new(t, Vec3::zeros(), Vec3::zeros(), g_w, Vec3::zeros(), noise, None);
                let steps = (dt_node * rate) as usize;
                for k in 1..=steps {
                    // Specific force of an unaccelerated body: minus gravity.
                    pre.add(&ImuSample::new(t + k as f64 / rate, 1.0 / rate, Vec3::zeros(), -g_w / rate));
                }
                (i + 1, Arc::new(pre))
            });
            h.add(Departed { node, imu_to_next, visual: None });
        }
        let report = h.optimize(Vec3::zeros(), &GnssTest::default(), 20);
        assert!(report.usable && report.nodes == n as usize, "{report:?}");
        let worst = h.states().iter().map(|s| (s.p_wb - truth(s.t).p_wb).norm()).fold(0.0, f64::max);
        assert!(worst < 0.02, "worst position error {worst} m after the solve (0.95 m before)");
        let v_err = h.states().iter().map(|s| (s.v_wb - truth(s.t).v_wb).norm()).fold(0.0, f64::max);
        assert!(v_err < 0.02, "worst velocity error {v_err} m/s (1.9 before)");
        // The bytes counted: 20 nodes, 19 intervals of 50 samples.
        let sample = std::mem::size_of::<ImuSample>();
        assert!(h.heap_bytes() >= 19 * (std::mem::size_of::<Preintegration>() + 50 * sample), "{}", h.heap_bytes());
    }

    /// A dropout's position drift: the nodes after the last fix move by their share of the
    /// distance travelled since it, the newest by all of it; the nodes before it stay.
    #[test]
    fn a_dropout_shift_is_spread_by_distance_travelled() {
        let mut h = History::default();
        for i in 0..6u64 {
            let s = NavState {
                t: i as f64,
                // 1 m per node, but the fourth step 3 m: the shares follow the distance, not the count.
                p_wb: Vec3::new(if i >= 4 { i as f64 + 2.0 } else { i as f64 }, 0.0, 0.0),
                q_wb: crate::geometry::Quat::identity(),
                v_wb: Vec3::zeros(),
                bg: Vec3::zeros(),
                ba: Vec3::zeros(),
            };
            h.add(Departed { node: Node::from_nav(i, &s), imu_to_next: None, visual: None });
        }
        h.spread_shift(1.0, &Vec3::new(0.0, 6.0, 0.0));
        let y: Vec<f64> = h.states().iter().map(|s| s.p_wb.y).collect();
        // Travelled since t=1: 1, 2, 5, 6 m of 6.
        let want = [0.0, 0.0, 1.0, 2.0, 5.0, 6.0];
        for (a, b) in y.iter().zip(want) {
            assert!((a - b).abs() < 1e-12, "{y:?}");
        }
    }

    /// A full-graph solve's result: the nodes it solved take its states, those that joined the
    /// history after it started move with the window's correction, the older ones it had not are
    /// not touched.
    #[test]
    fn a_solution_is_taken_and_newer_nodes_move_with_the_window() {
        let mut h = History::default();
        let at = |i: u64| NavState {
            t: i as f64,
            p_wb: Vec3::new(i as f64, 0.0, 0.0),
            q_wb: crate::geometry::Quat::identity(),
            v_wb: Vec3::new(1.0, 0.0, 0.0),
            bg: Vec3::zeros(),
            ba: Vec3::zeros(),
        };
        for i in 0..5u64 {
            h.add(Departed { node: Node::from_nav(i, &at(i)), imu_to_next: None, visual: None });
        }
        // Solved: nodes 1 and 2, 0.5 m north of where they were.
        let solved: BTreeMap<NodeId, ([f64; 7], [f64; 9])> = (1..3u64)
            .map(|i| {
                let mut s = at(i);
                s.p_wb.y += 0.5;
                let n = Node::from_nav(i, &s);
                (i, (n.pose, n.sb))
            })
            .collect();
        let r = crate::geometry::rot_z(0.1);
        let t = Vec3::new(0.0, 0.5, 0.0);
        h.take_solution(&solved, &r, &t);
        let s = h.states();
        assert_eq!(s[0].p_wb, at(0).p_wb, "a node the solve did not have, older than it, stays");
        for (i, n) in s.iter().enumerate().skip(1).take(2) {
            assert!((n.p_wb - (at(i as u64).p_wb + Vec3::new(0.0, 0.5, 0.0))).norm() < 1e-12);
        }
        for (i, n) in s.iter().enumerate().skip(3) {
            let want = r * at(i as u64).p_wb + t;
            assert!((n.p_wb - want).norm() < 1e-12, "node {i}: {:?} against {want:?}", n.p_wb);
            assert!((n.v_wb - r * at(i as u64).v_wb).norm() < 1e-12);
            assert!((crate::geometry::yaw_between(&at(i as u64).q_wb, &n.q_wb) - 0.1).abs() < 1e-12);
        }
    }
}
