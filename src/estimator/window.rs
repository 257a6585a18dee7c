//! The sliding window (seed section III.D): nodes at GNSS epochs (and, later, keyframes), IMU
//! preintegration between consecutive nodes, GNSS-RTK factors, the marginalization prior; a two-step
//! optimization with the chi-square reweighting of GNSS outliers between the steps (III.D.5).
use super::factors::{GnssFactor, GnssFrameFactor, ImuFactor, LinearPrior};
use super::gnss_outliers::{inflation_for, GnssTest};
use super::history::{relative_constraint, Departed, History};
use super::marginalization::{covariance, jacobi_scale, marginalize, LinearizedFactor};
use super::state::{GnssFix, GnssObservation, Key, Node, NodeId, VisualFrame};
use super::visual_map::VisualMap;
use super::world_move::{world_block, WorldChange};
use crate::geometry::{Mat3, Vec3};
use crate::imu::{NavState, Preintegration};
use crate::solver::{linearize, BlockId, BlockKind, Factor, LinearSolver, Loss, Problem, ResidualId, SolverOptions};
use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::sync::Arc;

#[derive(Clone, Debug)]
pub struct WindowConfig {
    /// Nodes kept (IC-GVINS `optimize_windows_size`).
    pub size: usize,
    /// GNSS antenna lever arm in the body frame, m (IC-GVINS `antlever`).
    pub lever_arm: Vec3,
    /// Solver iterations over both steps (IC-GVINS `optimize_num_iterations`).
    pub iterations: usize,
    pub gnss_test: GnssTest,
    /// Keep every node that leaves the window (`history`), for the full-graph solves.
    pub keep_history: bool,
    /// After each solve, the newest node's marginal covariance (`newest_marginal`, for the
    /// consistency output `covariance.txt`; costs a marginalization of the whole window).
    pub marginals: bool,
}

#[derive(Clone, Debug, Default)]
pub struct OptimizeReport {
    pub iterations: usize,
    pub solver_s: f64,
    pub reweighted: usize,
    pub usable: bool,
    /// Cost after the last step (half the sum of squared whitened residuals).
    pub final_cost: f64,
    pub reprojection_factors: usize,
    /// Reprojection factors removed by the chi-square test, and landmarks removed by the culling.
    pub visual_outliers: usize,
    pub culled: BTreeSet<u64>,
}

#[derive(Clone)]
pub struct SlidingWindow {
    pub cfg: WindowConfig,
    nodes: VecDeque<Node>,
    /// `preints[i]` joins `nodes[i]` and `nodes[i + 1]`.
    preints: VecDeque<Arc<Preintegration>>,
    prior: Option<(LinearPrior, Vec<Key>)>,
    next_id: NodeId,
    /// Landmarks, extrinsic and time offset (vins and gvins modes).
    pub visual: Option<VisualMap>,
    /// The node the last keyframe's frame went to (late observations join it).
    last_keyframe_node: Option<NodeId>,
    /// Landmarks marginalized with their anchor since the caller last took them.
    pub retired: BTreeSet<u64>,
    /// Their final world positions (the map, `landmarks.txt`).
    pub retired_points: Vec<(u64, Vec3)>,
    /// Node pairs whose IMU factor was left out (its covariance is not positive definite), each once;
    /// the caller takes the new ones and counts them.
    bad_imu: BTreeSet<(NodeId, NodeId)>,
    pub new_bad_imu: Vec<(NodeId, NodeId)>,
    /// The nodes that left, with their constraints (when `keep_history`).
    pub history: Option<History>,
    /// Hold the oldest node's position and yaw where they are (the gauge) whenever no fix in the
    /// window observes them (a start in a yaw-free frame, a dropout after it): the solver's wide
    /// first trust region turns the rounding noise along unobservable directions into steps of
    /// hundreds of metres (measured: 533 m in one solve, euroc seed 2). Its tilt stays free:
    /// gravity observes it. (Only for runs started without GNSS so far; issue 19 has the others.)
    pub gauge_when_unobserved: bool,
    /// Seed 002's middle stage of a start without GNSS: the transform `[yaw, t_gw]` from the start
    /// frame W the nodes are in to the GNSS frame G the fixes are in, a variable of the window
    /// (`GnssFrameFactor`) until its yaw std meets the criterion and the window moves into G
    /// (`move_world`).
    pub frame_gw: Option<[f64; 4]>,
    /// What the closed-form fit's fixes (paired with the INS, never in the window) say of it: eq.
    /// 10's information at the fit.
    frame_prior: Option<LinearPrior>,
}

/// The newest node of the window and its marginal covariance blocks, world frame (`newest_marginal`).
#[derive(Clone, Debug, PartialEq)]
pub struct NewestMarginal {
    pub nav: NavState,
    /// Position, m^2.
    pub cov_p_w: Mat3,
    /// Velocity, (m/s)^2; None when nothing in the window holds the node's speed.
    pub cov_v_w: Option<Mat3>,
    /// Attitude error as a world-frame rotation vector (`R_true = Exp(e) R_est`), rad^2; its
    /// (2, 2) entry is the yaw's variance.
    pub cov_att_w: Mat3,
}

struct Built {
    problem: Problem,
    blocks: BTreeMap<Key, BlockId>,
    gnss: Vec<(usize, ResidualId)>,
    /// Reprojection residuals: landmark, observing node.
    visual: Vec<(u64, NodeId, ResidualId)>,
    /// Node pairs whose IMU factor could not be built (covariance not positive definite).
    bad_imu: Vec<(NodeId, NodeId)>,
}

impl SlidingWindow {
    pub fn new(cfg: WindowConfig) -> Self {
        let cfg_keep = cfg.keep_history;
        Self {
            cfg,
            nodes: VecDeque::new(),
            preints: VecDeque::new(),
            prior: None,
            next_id: 0,
            last_keyframe_node: None,
            visual: None,
            retired: BTreeSet::new(),
            retired_points: Vec::new(),
            bad_imu: BTreeSet::new(),
            new_bad_imu: Vec::new(),
            history: cfg_keep.then(History::default),
            gauge_when_unobserved: false,
            frame_gw: None,
            frame_prior: None,
        }
    }

    /// Notes an IMU factor left out of the problem (reported once per node pair).
    fn imu_factor_left_out(&mut self, a: NodeId, b: NodeId) {
        if self.bad_imu.insert((a, b)) {
            self.new_bad_imu.push((a, b));
        }
    }

    pub fn len(&self) -> usize {
        self.nodes.len()
    }
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }
    pub fn nodes(&self) -> impl Iterator<Item = &Node> {
        self.nodes.iter()
    }
    pub fn newest(&self) -> Option<&Node> {
        self.nodes.back()
    }

    /// Appends a node with the state predicted by the INS; `pre` joins it to the previous newest node
    /// and must be given for every node but the first.
    pub fn push(&mut self, state: &NavState, pre: Option<Preintegration>, gnss: Option<GnssFix>) -> NodeId {
        let id = self.next_id;
        self.next_id += 1;
        let mut node = Node::from_nav(id, state);
        node.gnss = gnss.map(GnssObservation::new);
        if let (Some(p), false) = (pre, self.nodes.is_empty()) {
            self.preints.push_back(Arc::new(p));
        }
        self.nodes.push_back(node);
        id
    }

    /// Sets the std inflation of the newest node's fix (a fix known to be suspect before any solve).
    pub fn inflate_newest_gnss(&mut self, inflation: f64) {
        if let Some(g) = self.nodes.back_mut().and_then(|n| n.gnss.as_mut()) {
            g.inflation = inflation;
            g.entry = inflation;
        }
    }

    /// Attaches a fix to the newest node when it has none (a fix at a node's own epoch).
    pub fn attach_gnss(&mut self, fix: GnssFix) -> bool {
        match self.nodes.back_mut() {
            Some(n) if n.gnss.is_none() => {
                n.gnss = Some(GnssObservation::new(fix));
                true
            }
            _ => false,
        }
    }

    /// Gives the newest node what the camera saw (a fix's node at the image time gets both).
    pub fn attach_visual(&mut self, frame: VisualFrame) -> bool {
        self.last_keyframe_node = None;
        match self.nodes.back_mut() {
            Some(n) if n.visual.is_none() => {
                self.last_keyframe_node = frame.keyframe.then_some(n.id);
                n.visual = Some(frame);
                true
            }
            _ => false,
        }
    }

    /// Adds observations to the last keyframe's node, if it is still in the window.
    pub fn add_late_observations(&mut self, obs: BTreeMap<u64, super::factors::FeatureObs>) {
        let Some(i) = self.last_keyframe_node.and_then(|id| self.index(id)) else { return };
        if let Some(v) = self.nodes[i].visual.as_mut().filter(|v| v.keyframe) {
            v.obs.extend(obs);
        }
    }

    pub fn nodes_deque(&self) -> &VecDeque<Node> {
        &self.nodes
    }

    /// Adds a triangulated landmark to the map (anchored in the oldest keyframe that saw it).
    pub fn add_landmark(&mut self, id: u64, p_w: &Vec3) -> bool {
        let nodes = &self.nodes;
        self.visual.as_mut().map(|v| v.add(id, p_w, nodes)).unwrap_or(false)
    }

    /// Removes the newest node after its one use (an observation frame) and returns its
    /// preintegration, which the caller joins to the next one. A node with a fix stays, without its
    /// visual part.
    pub fn remove_newest_observation(&mut self) -> Option<Arc<Preintegration>> {
        let len = self.nodes.len();
        let n = self.nodes.back_mut()?;
        if n.visual.as_ref().map(|v| v.keyframe).unwrap_or(true) {
            return None;
        }
        let id = n.id;
        if n.gnss.is_some() || len < 2 {
            n.visual = None;
            return None;
        }
        if let Some(v) = self.visual.as_mut() {
            v.forget_node(id);
        }
        self.nodes.pop_back();
        self.next_id -= 1;
        self.preints.pop_back()
    }

    /// A prior on blocks of the window (the initialization's first-state prior).
    pub fn add_prior(&mut self, prior: LinearPrior, keys: Vec<Key>) {
        if let Some(h) = self.history.as_mut() {
            h.set_prior(prior.clone(), keys.clone());
        }
        self.prior = Some((prior, keys));
    }

    fn index(&self, id: NodeId) -> Option<usize> {
        let first = self.nodes.front()?.id;
        let i = id.checked_sub(first)? as usize;
        (i < self.nodes.len()).then_some(i)
    }

    fn value(&self, k: Key) -> Vec<f64> {
        match (k, k.node().and_then(|n| self.index(n))) {
            (Key::Pose(_), Some(i)) => self.nodes[i].pose.to_vec(),
            (Key::SpeedBias(_), Some(i)) => self.nodes[i].sb.to_vec(),
            (Key::Extrinsic, _) => self.visual.as_ref().map(|v| v.extrinsic.to_vec()).unwrap_or_default(),
            (Key::TimeOffset, _) => self.visual.as_ref().map(|v| vec![v.td]).unwrap_or_default(),
            (Key::Stereo, _) => self.visual.as_ref().and_then(|v| v.stereo.as_ref()).map(|s| s.0.to_vec()).unwrap_or_default(),
            (Key::Landmark(id), _) => self.visual.as_ref().and_then(|v| v.landmarks.get(&id)).map(|l| vec![l.rho]).unwrap_or_default(),
            (Key::FrameGw, _) => self.frame_gw.map(|g| g.to_vec()).unwrap_or_default(),
            _ => Vec::new(),
        }
    }

    /// A node's fix as a factor and the keys it is on: in the world frame, or in G through the
    /// transform while it is estimated.
    fn gnss_factor(&self, id: NodeId, obs: &GnssObservation) -> (Box<dyn Factor>, Vec<Key>) {
        let (std, lever_b) = (obs.fix.std * obs.inflation, self.cfg.lever_arm);
        match self.frame_gw {
            None => (Box::new(GnssFactor { p_w: obs.fix.p_w, std, lever_b }), vec![Key::Pose(id)]),
            Some(_) => (Box::new(GnssFrameFactor { p_g: obs.fix.p_w, std, lever_b }), vec![Key::Pose(id), Key::FrameGw]),
        }
    }

    /// The transform becomes a variable of the window at `x` (`[yaw, t_gw]`), with the information
    /// `info` of the fixes that fitted it (eq. 10's Hessian over `[yaw, t_gw]`), which are not in the
    /// window: without it the window would start from its own few fixes (measured: a 4.9 deg fit
    /// went 30 deg off at the first solves and came back biased by 6 deg).
    pub fn estimate_frame(&mut self, x: [f64; 4], info: &nalgebra::Matrix4<f64>) {
        self.frame_gw = Some(x);
        let h = nalgebra::DMatrix::from_fn(4, 4, |i, j| 0.5 * (info[(i, j)] + info[(j, i)]));
        // J^T J = H: the transposed Cholesky factor.
        self.frame_prior = h
            .cholesky()
            .map(|c| LinearPrior::new(vec![BlockKind::Vector(4)], vec![x.to_vec()], nalgebra::DVector::zeros(4), c.l().transpose()));
        if self.frame_prior.is_none() {
            log::warn!("the frame fit's information is not positive definite; the window estimates the transform from its own fixes");
        }
    }

    fn build(&self) -> Built {
        let mut bad_imu = Vec::new();
        let mut problem = Problem::new();
        let mut blocks = BTreeMap::new();
        for n in &self.nodes {
            blocks.insert(Key::Pose(n.id), problem.add_block(Key::Pose(n.id).kind(), &n.pose));
            blocks.insert(Key::SpeedBias(n.id), problem.add_block(Key::SpeedBias(n.id).kind(), &n.sb));
        }
        // Fixes through a transform that is itself estimated observe neither W's position nor its yaw.
        let observed = self.frame_gw.is_none() && self.nodes.iter().any(|n| n.gnss.is_some());
        if let Some(g) = &self.frame_gw {
            let id = problem.add_block(Key::FrameGw.kind(), g);
            blocks.insert(Key::FrameGw, id);
            if let Some(p) = &self.frame_prior {
                problem.add_residual(Box::new(p.clone()), &[id], Loss::None);
            }
        }
        if let Some(n) = self.nodes.front().filter(|_| self.gauge_when_unobserved && !observed) {
            problem.add_residual(Box::new(gauge_prior(n)), &[blocks[&Key::Pose(n.id)]], Loss::None);
        }
        let factors = self.visual.as_ref().map(|v| v.factors(&self.nodes)).unwrap_or_default();
        let prior_has = |k: Key| self.prior.as_ref().map(|(_, keys)| keys.contains(&k)).unwrap_or(false);
        if let Some(v) = &self.visual {
            if !factors.is_empty() || prior_has(Key::Extrinsic) || prior_has(Key::TimeOffset) {
                let ex = problem.add_block(Key::Extrinsic.kind(), &v.extrinsic);
                let td = problem.add_block(Key::TimeOffset.kind(), &[v.td]);
                if !v.cfg.estimate_extrinsic {
                    problem.set_constant(ex);
                }
                if !v.cfg.estimate_td {
                    problem.set_constant(td);
                }
                blocks.insert(Key::Extrinsic, ex);
                blocks.insert(Key::TimeOffset, td);
                problem.add_residual(Box::new(v.prior.clone()), &[ex, td], Loss::None);
            }
            if let (Some((x, prior)), true) = (&v.stereo, !factors.is_empty() || prior_has(Key::Stereo)) {
                let st = problem.add_block(Key::Stereo.kind(), x);
                if !v.cfg.estimate_stereo {
                    problem.set_constant(st);
                }
                blocks.insert(Key::Stereo, st);
                problem.add_residual(Box::new(prior.clone()), &[st], Loss::None);
            }
            for f in &factors {
                if let (false, Some(l)) = (blocks.contains_key(&Key::Landmark(f.id)), v.landmarks.get(&f.id)) {
                    blocks.insert(Key::Landmark(f.id), problem.add_block(BlockKind::Vector(1), &[l.rho]));
                }
            }
        }
        if let Some((prior, keys)) = &self.prior {
            let ids: Vec<BlockId> = keys.iter().filter_map(|k| blocks.get(k).copied()).collect();
            if ids.len() == keys.len() {
                problem.add_residual(Box::new(prior.clone()), &ids, Loss::None);
            }
        }
        for (i, pre) in self.preints.iter().enumerate() {
            let (a, b) = (self.nodes[i].id, self.nodes[i + 1].id);
            match ImuFactor::new(pre.clone()) {
                Some(f) => {
                    let ids = [blocks[&Key::Pose(a)], blocks[&Key::SpeedBias(a)], blocks[&Key::Pose(b)], blocks[&Key::SpeedBias(b)]];
                    problem.add_residual(Box::new(f), &ids, Loss::None);
                }
                None => bad_imu.push((a, b)),
            }
        }
        let mut gnss = Vec::new();
        for (i, n) in self.nodes.iter().enumerate() {
            if let Some(obs) = &n.gnss {
                let (f, keys) = self.gnss_factor(n.id, obs);
                let ids: Vec<BlockId> = keys.iter().map(|k| blocks[k]).collect();
                gnss.push((i, problem.add_residual(f, &ids, Loss::None)));
            }
        }
        let mut visual = Vec::new();
        let huber = self.visual.as_ref().map(|v| v.cfg.huber).unwrap_or(1.0);
        for f in factors {
            let ids: Vec<BlockId> = f.keys().iter().map(|k| blocks[k]).collect();
            let (id, node) = (f.id, f.node);
            let rid = problem.add_residual(f.into_factor(), &ids, Loss::Huber(huber));
            visual.push((id, node, rid));
        }
        Built { problem, blocks, gnss, visual, bad_imu }
    }

    fn write_back(&mut self, b: &Built) {
        for n in self.nodes.iter_mut() {
            n.pose.copy_from_slice(b.problem.value(b.blocks[&Key::Pose(n.id)]));
            n.sb.copy_from_slice(b.problem.value(b.blocks[&Key::SpeedBias(n.id)]));
        }
        if let (Some(g), Some(blk)) = (self.frame_gw.as_mut(), b.blocks.get(&Key::FrameGw)) {
            g.copy_from_slice(b.problem.value(*blk));
        }
        if let Some(v) = self.visual.as_mut() {
            if let Some(ex) = b.blocks.get(&Key::Extrinsic) {
                v.extrinsic.copy_from_slice(b.problem.value(*ex));
            }
            if let Some(td) = b.blocks.get(&Key::TimeOffset) {
                v.td = b.problem.value(*td)[0];
            }
            if let (Some(st), Some((x, _))) = (b.blocks.get(&Key::Stereo), v.stereo.as_mut()) {
                x.copy_from_slice(b.problem.value(*st));
            }
            for (id, l) in v.landmarks.iter_mut() {
                if let Some(blk) = b.blocks.get(&Key::Landmark(*id)) {
                    l.rho = b.problem.value(*blk)[0];
                }
            }
        }
    }

    /// Builds the problem from the window, solves it and takes the solution if usable.
    fn solve_step(&mut self, iterations: usize, report: &mut OptimizeReport) -> Built {
        let mut built = self.build();
        for (a, b) in std::mem::take(&mut built.bad_imu) {
            self.imu_factor_left_out(a, b);
        }
        // Landmarks make the normal equations arrow-shaped: eliminate them first (Schur).
        let linear_solver = if built.visual.is_empty() { LinearSolver::SparseNormalCholesky } else { LinearSolver::DenseSchur };
        let s = built.problem.solve(&SolverOptions { max_iterations: iterations, linear_solver, ..SolverOptions::default() });
        report.reprojection_factors = built.visual.len();
        report.iterations += s.iterations as usize;
        report.solver_s += s.time_s;
        report.usable = s.usable;
        report.final_cost = s.final_cost;
        if s.usable {
            self.write_back(&built);
        }
        built
    }

    /// The two-step optimization: solve, reweight GNSS outliers by the chi-square test, solve again if
    /// any weight changed; then re-integrate the intervals whose bias estimate moved far.
    pub fn optimize(&mut self) -> OptimizeReport {
        self.optimize_with(self.cfg.iterations)
    }

    /// `optimize` with a given iteration budget (the initialization's batch takes more).
    pub fn optimize_with(&mut self, iterations: usize) -> OptimizeReport {
        let mut report = OptimizeReport::default();
        if self.nodes.is_empty() {
            return report;
        }
        // Each solve judges the fixes that entered at full weight afresh, from that weight: carried
        // over, an inflation the test set at an estimate already discounting the fix can only grow
        // from solve to solve, so a window that a confident prior holds off its fixes never comes
        // back to them (`urban` seed 3: 5-7 m off the returning RTK fixes for 15 s). A fix the jump
        // test flagged on entry (against the INS prediction, before any solve) keeps what the solves
        // made of it: re-judged from its entry weight, two such multipath fixes in a row pulled a
        // weakly held window 4 m (`urban` seed 1).
        for obs in self.nodes.iter_mut().filter_map(|n| n.gnss.as_mut()) {
            if obs.entry <= 1.0 {
                obs.inflation = obs.entry;
            }
        }
        let half = (iterations / 2).max(1);
        let built = self.solve_step(half, &mut report);
        // Reweight from the residuals against each fix's own std, so that a fix inflated while the
        // estimate was poor regains its weight once the estimate agrees with it.
        let mut changed = false;
        // Reprojection factors failing the chi-square test leave the optimizer (their landmark stays).
        if let Some(v) = self.visual.as_mut() {
            if v.cfg.strict_culling {
                for (id, node, rid) in &built.visual {
                    let Some(r) = built.problem.evaluate_residual(*rid, 2) else { continue };
                    if r.iter().map(|x| x * x).sum::<f64>() > v.cfg.chi2 {
                        if let Some(l) = v.landmarks.get_mut(id) {
                            l.outliers.insert(*node);
                            report.visual_outliers += 1;
                        }
                    }
                }
            }
            changed = !built.visual.is_empty();
        }
        for (i, rid) in &built.gnss {
            let Some(r) = built.problem.evaluate_residual(*rid, 3) else { continue };
            let Some(obs) = self.nodes[*i].gnss.as_mut() else { continue };
            let chi2_own = r.iter().map(|x| x * x).sum::<f64>() * obs.inflation * obs.inflation;
            let inflation = inflation_for(chi2_own, &self.cfg.gnss_test);
            if inflation > 1.0 {
                report.reweighted += 1;
            }
            if (inflation - obs.inflation).abs() > 1e-3 * obs.inflation {
                obs.inflation = inflation;
                changed = true;
            }
        }
        if changed {
            self.solve_step(iterations.saturating_sub(half).max(1), &mut report);
        }
        self.finish_optimize(report)
    }

    /// Re-integrates the intervals whose bias estimate moved far.
    fn finish_optimize(&mut self, mut report: OptimizeReport) -> OptimizeReport {
        let nodes = &self.nodes;
        if let Some(v) = self.visual.as_mut() {
            report.culled = v.cull(nodes);
        }
        for i in 0..self.preints.len() {
            let (bg, ba) = (self.nodes[i].bg(), self.nodes[i].ba());
            let pre = Arc::make_mut(&mut self.preints[i]);
            pre.maybe_reintegrate(&bg, &ba);
        }
        report
    }

    /// Marginalizes the oldest node into the prior and returns it as finally estimated.
    pub fn marginalize_oldest(&mut self) -> Option<Node> {
        let oldest = self.nodes.front()?.clone();
        let marg = [Key::Pose(oldest.id), Key::SpeedBias(oldest.id)];
        let mut factors = Vec::new();
        let push = |f: &dyn Factor, keys: Vec<Key>, loss: Loss, w: &Self, out: &mut Vec<LinearizedFactor>| {
            out.extend(w.linearized(f, keys, loss));
        };
        if let Some((prior, keys)) = &self.prior {
            if keys.iter().any(|k| marg.contains(k)) {
                push(prior, keys.clone(), Loss::None, self, &mut factors);
            }
        }
        if let (Some(pre), true) = (self.preints.front(), self.nodes.len() > 1) {
            if let Some(f) = ImuFactor::new(pre.clone()) {
                let b = self.nodes[1].id;
                push(&f, vec![marg[0], marg[1], Key::Pose(b), Key::SpeedBias(b)], Loss::None, self, &mut factors);
            }
        }
        if let Some(obs) = &oldest.gnss {
            let (f, keys) = self.gnss_factor(oldest.id, obs);
            push(f.as_ref(), keys, Loss::None, self, &mut factors);
        }
        // The landmarks anchored here go with it, with all their reprojection factors.
        let mut visual_factors = Vec::new();
        let mut marg: Vec<Key> = marg.to_vec();
        if let Some(v) = &self.visual {
            let anchored: BTreeSet<u64> = v.anchored_at(oldest.id).into_iter().collect();
            // An observation frame is used once and removed: its factors are not kept in the prior.
            let once: BTreeSet<NodeId> =
                self.nodes.iter().filter(|n| n.visual.as_ref().map(|v| !v.keyframe).unwrap_or(false)).map(|n| n.id).collect();
            for f in v.factors(&self.nodes).into_iter().filter(|f| anchored.contains(&f.id) && !once.contains(&f.node)) {
                push(f.factor(), f.keys(), Loss::Huber(v.cfg.huber), self, &mut visual_factors);
            }
            marg.extend(anchored.iter().map(|&id| Key::Landmark(id)));
            self.retired_points.extend(anchored.iter().filter_map(|&id| v.point_w(id, &self.nodes).map(|p| (id, p))));
            self.retired.extend(anchored);
        }
        let prior_touches_marg = self.prior.as_ref().map(|(_, k)| k.iter().any(|k| marg.contains(k))).unwrap_or(false);
        let visual_history = self.history.as_ref().and_then(|_| relative_constraint(&visual_factors, oldest.id, |k| self.value(k)));
        factors.append(&mut visual_factors);
        let marginal = marginalize(&factors, &marg, |k| self.value(k));
        if self.history.is_some() {
            let visual = visual_history;
            let imu_to_next = self.preints.front().filter(|_| self.nodes.len() > 1).map(|p| (self.nodes[1].id, p.clone()));
            if let Some(h) = self.history.as_mut() {
                h.add(Departed { node: oldest.clone(), imu_to_next, visual });
            }
        }
        if let Some(v) = self.visual.as_mut() {
            for k in &marg {
                if let Key::Landmark(id) = k {
                    v.landmarks.remove(id);
                }
            }
        }
        if prior_touches_marg || marginal.is_some() {
            self.prior = marginal.map(|m| (m.prior, m.keys));
        }
        self.nodes.pop_front();
        if !self.preints.is_empty() {
            self.preints.pop_front();
        }
        Some(oldest)
    }

    /// Nodes beyond the window size are marginalized, oldest first.
    pub fn trim(&mut self) -> Vec<Node> {
        let mut out = Vec::new();
        while self.nodes.len() > self.cfg.size.max(2) {
            if let Some(n) = self.marginalize_oldest() {
                out.push(n);
            }
        }
        out
    }

    /// The newest node's marginal yaw std (rad, about the world's down axis) given everything in the
    /// window (`newest_marginal`). None when the window has no prior to invert (a yaw that nothing
    /// constrains has no std) or the information is singular.
    pub fn newest_yaw_std(&self) -> Option<f64> {
        let m = self.newest_marginal()?;
        let var = m.cov_att_w[(2, 2)];
        (var.is_finite() && var >= 0.0).then(|| var.sqrt())
    }

    /// A copy without the kept history, which a question about the window alone does not need
    /// and which grows with the run (a gvins node's visual constraint is up to 7 KB): copying it
    /// for each solve's marginal made `output_covariance` quadratic in the run's length.
    fn without_history(&self) -> SlidingWindow {
        SlidingWindow {
            cfg: self.cfg.clone(),
            nodes: self.nodes.clone(),
            preints: self.preints.clone(),
            prior: self.prior.clone(),
            next_id: self.next_id,
            visual: self.visual.clone(),
            last_keyframe_node: self.last_keyframe_node,
            retired: BTreeSet::new(),
            retired_points: Vec::new(),
            bad_imu: self.bad_imu.clone(),
            new_bad_imu: Vec::new(),
            history: None,
            gauge_when_unobserved: self.gauge_when_unobserved,
            frame_gw: self.frame_gw,
            frame_prior: self.frame_prior.clone(),
        }
    }

    /// The newest node's marginal covariance given everything in the window: every older node and
    /// landmark is marginalized out of a copy (at the current estimates, the linearization the
    /// solve ended at), and the information left on the newest node is inverted. Costs about what
    /// the marginalization of the whole window does; the consistency output (`covariance.txt`).
    pub fn newest_marginal(&self) -> Option<NewestMarginal> {
        let mut w = self.without_history();
        while w.nodes.len() > 1 {
            w.marginalize_oldest()?;
        }
        let newest = w.nodes.front()?.clone();
        let (prior, keys) = w.prior.as_ref()?;
        // The prior holds the calibration blocks too (extrinsic, time offset). A direction of them
        // nothing observes leaves it rank-deficient (21 rows on 22 columns), and the Cholesky
        // inverse of the whole gave position stds of 1e5-1e7 m on 13 of 1630 solves (`urban` seed
        // 1). When the whole is singular the calibration is marginalized first, its unobserved
        // directions cut; the node's block is then inverted, or has no covariance if it is
        // singular itself (12 of the 13). (Always marginalized, a weak but observed calibration
        // direction is cut too, and the node's std came out up to 31 % below the whole inverse's.)
        let node_keys = [Key::Pose(newest.id), Key::SpeedBias(newest.id)];
        let node_prior = match covariance(&(prior.j.transpose() * &prior.j)) {
            Some(cov) => (cov, keys.clone()),
            None => {
                let others: Vec<Key> = keys.iter().copied().filter(|k| !node_keys.contains(k)).collect();
                if others.is_empty() {
                    return None;
                }
                let m = marginalize(&[w.linearized(prior, keys.clone(), Loss::None)?], &others, |k| w.value(k))?;
                (covariance(&(m.prior.j.transpose() * &m.prior.j))?, m.keys)
            }
        };
        let (cov, keys) = node_prior;
        let (mut offset, mut pose_at, mut speed_at) = (0, None, None);
        for k in &keys {
            if *k == Key::Pose(newest.id) {
                pose_at = Some(offset);
            } else if *k == Key::SpeedBias(newest.id) {
                speed_at = Some(offset);
            }
            offset += k.kind().tangent();
        }
        let pose_at = pose_at?;
        let block = |at: usize| -> Mat3 { cov.fixed_view::<3, 3>(at, at).into_owned() };
        // The attitude tangent is body-frame (q Exp(d)): its world-frame error is R d.
        let nav = newest.nav();
        let r = nav.q_wb.to_rotation_matrix().into_inner();
        let finite = |m: &Mat3| m.iter().all(|x| x.is_finite());
        let m = NewestMarginal {
            nav,
            cov_p_w: block(pose_at),
            cov_v_w: speed_at.map(block),
            cov_att_w: r * block(pose_at + 3) * r.transpose(),
        };
        (finite(&m.cov_p_w) && finite(&m.cov_att_w) && m.cov_v_w.as_ref().map(finite).unwrap_or(true)).then_some(m)
    }

    /// Moves the whole window into another world frame (`x' = R x + t`: the start without GNSS
    /// entering the GNSS frame; it holds no fix yet): nodes, prior, the preintegrations' Earth rate (`w_ie`, world frame,
    /// after the move), each node's gyro bias losing that Earth rate, and the history. Landmarks are
    /// inverse depths in their anchors: they move with them.
    /// An estimated transform (`frame_gw`) is held where it is first: the prior is conditioned on
    /// it, and the fixes, in G already, become world-frame factors.
    pub fn move_world(&mut self, change: &WorldChange) {
        self.frame_prior = None;
        if let Some(g) = self.frame_gw.take() {
            if let Some((prior, keys)) = self.prior.as_mut() {
                if let Some(i) = keys.iter().position(|k| *k == Key::FrameGw) {
                    match prior.condition_on(i, &g) {
                        Some(p) => {
                            *prior = p;
                            keys.remove(i);
                        }
                        None => {
                            log::warn!("the window's prior could not be conditioned on the frame transform; it is dropped");
                            self.prior = None;
                        }
                    }
                }
            }
        }
        self.transform(change);
        for pre in self.preints.iter_mut() {
            let pre = Arc::make_mut(pre);
            pre.w_ie = change.w_ie;
            pre.g_w += change.dg;
        }
        if let Some(h) = self.history.as_mut() {
            h.move_world(change);
        }
    }

    /// Moves the window alone rigidly by `x' = R x + t` (a dropout's drift taken out, `dropout`):
    /// nodes, prior and landmarks; the Earth rate and the biases stay (the frame is the same, the
    /// estimate in it was off). The history is corrected by the caller.
    pub fn correct_drift(&mut self, r: &crate::geometry::Quat, t: &Vec3) {
        self.transform(&WorldChange::rigid(*r, *t));
    }

    fn transform(&mut self, change: &WorldChange) {
        let (r, t) = (&change.r, &change.t);
        let mut shift = BTreeMap::new();
        for n in self.nodes.iter_mut() {
            let old = n.nav();
            let s = change.nav(&old);
            shift.insert(n.id, change.bias_shift(&old, &s));
            *n = Node { pose: Node::from_nav(n.id, &s).pose, sb: Node::from_nav(n.id, &s).sb, ..n.clone() };
        }
        if let Some((prior, keys)) = self.prior.as_mut() {
            let blocks: Vec<super::factors::WorldBlock> = keys.iter().map(|k| world_block(k, &shift)).collect();
            prior.move_world(&blocks, r, t);
        }
    }

    /// A factor linearized at the current estimate, its robust loss applied as the solver saw it.
    fn linearized(&self, f: &dyn Factor, keys: Vec<Key>, loss: Loss) -> Option<LinearizedFactor> {
        let v: Vec<Vec<f64>> = keys.iter().map(|k| self.value(*k)).collect();
        let refs: Vec<&[f64]> = v.iter().map(|x| x.as_slice()).collect();
        let mut lin = linearize(f, &refs)?;
        if let Loss::Huber(d) = loss {
            // Iteratively reweighted: scale by sqrt(rho'(s)) as the solver saw it.
            let s = lin.residuals.norm_squared();
            if s > d * d {
                let w = (d / s.sqrt()).sqrt();
                lin.residuals *= w;
                lin.jacobians.iter_mut().for_each(|j| *j *= w);
            }
        }
        Some(LinearizedFactor { keys, lin })
    }

    /// The estimated frame transform's yaw std (rad) given everything in the window (seed 002's
    /// eq. 10-11 with the whole window in place of the fixes alone: the camera/IMU track's own
    /// uncertainty over the fixes' span is in it, which eq. 9 adds by hand). The information of
    /// every factor at the current estimate, the gauge prior included, with the landmarks eliminated
    /// one by one (each a scalar) and the rest inverted; the calibration blocks are held at their
    /// estimates (they barely couple to the yaw of G). None without an estimated transform or when
    /// the information is singular.
    pub fn frame_yaw_std(&self) -> Option<f64> {
        self.frame_gw?;
        let mut factors = Vec::new();
        if let Some((prior, keys)) = &self.prior {
            factors.extend(self.linearized(prior, keys.clone(), Loss::None));
        }
        if let Some(n) = self.nodes.front().filter(|_| self.gauge_when_unobserved) {
            factors.extend(self.linearized(&gauge_prior(n), vec![Key::Pose(n.id)], Loss::None));
        }
        if let Some(p) = &self.frame_prior {
            factors.extend(self.linearized(p, vec![Key::FrameGw], Loss::None));
        }
        for (i, pre) in self.preints.iter().enumerate() {
            let (a, b) = (self.nodes[i].id, self.nodes[i + 1].id);
            if let Some(f) = ImuFactor::new(pre.clone()) {
                factors.extend(self.linearized(&f, vec![Key::Pose(a), Key::SpeedBias(a), Key::Pose(b), Key::SpeedBias(b)], Loss::None));
            }
        }
        for n in &self.nodes {
            if let Some(obs) = &n.gnss {
                let (f, keys) = self.gnss_factor(n.id, obs);
                factors.extend(self.linearized(f.as_ref(), keys, Loss::None));
            }
        }
        if let Some(v) = &self.visual {
            for f in v.factors(&self.nodes) {
                factors.extend(self.linearized(f.factor(), f.keys(), Loss::Huber(v.cfg.huber)));
            }
        }
        // Dense over the node blocks and the transform; each landmark's column kept apart.
        let mut offset = BTreeMap::new();
        let mut n = 0;
        for k in std::iter::once(Key::FrameGw).chain(self.nodes.iter().flat_map(|nd| [Key::Pose(nd.id), Key::SpeedBias(nd.id)])) {
            offset.insert(k, n);
            n += k.kind().tangent();
        }
        let mut h = nalgebra::DMatrix::<f64>::zeros(n, n);
        let mut lm: BTreeMap<u64, (f64, nalgebra::DVector<f64>)> = BTreeMap::new();
        for f in &factors {
            let rows = f.lin.residuals.len();
            // The factor's Jacobian over the dense blocks, and its landmark column if it has one.
            let mut jd = nalgebra::DMatrix::<f64>::zeros(rows, n);
            let mut jl: Option<(u64, nalgebra::DVector<f64>)> = None;
            for (k, j) in f.keys.iter().zip(&f.lin.jacobians) {
                match (k, offset.get(k)) {
                    (Key::Landmark(id), _) => jl = Some((*id, j.column(0).into_owned())),
                    (_, Some(&o)) => jd.columns_mut(o, j.ncols()).copy_from(j),
                    // Calibration blocks: held.
                    _ => {}
                }
            }
            h += jd.transpose() * &jd;
            if let Some((id, c)) = jl {
                let e = lm.entry(id).or_insert_with(|| (0.0, nalgebra::DVector::zeros(n)));
                e.0 += c.norm_squared();
                e.1 += jd.transpose() * c;
            }
        }
        for (hll, hnl) in lm.values() {
            if *hll > 0.0 {
                h -= hnl * hnl.transpose() / *hll;
            }
        }
        // Jacobi-scaled: the blocks span many orders of magnitude.
        let d = jacobi_scale(&h);
        let dm = nalgebra::DMatrix::from_diagonal(&d);
        let scaled = &dm * &h * &dm;
        let inv = (0.5 * (&scaled + scaled.transpose())).cholesky()?.inverse();
        let var = inv[(0, 0)] * d[0] * d[0];
        (var.is_finite() && var > 0.0).then(|| var.sqrt())
    }

    /// The GNSS antenna's position of a node still in the window.
    pub fn antenna_w(&self, id: NodeId) -> Option<Vec3> {
        let s = self.nodes[self.index(id)?].nav();
        Some(s.p_wb + s.q_wb * self.cfg.lever_arm)
    }

    pub fn reweighted_fixes(&self) -> usize {
        self.nodes.iter().filter(|n| n.gnss.map(|g| g.inflation > 1.0).unwrap_or(false)).count()
    }
}

/// Position (1 mm) and world yaw (0.001 deg) of a node held at their current values: the gauge of a
/// window that nothing absolute observes. Not marginalized: each solve holds the oldest node anew.
fn gauge_prior(n: &Node) -> LinearPrior {
    let (p_std, yaw_std) = (1e-3, 1e-3f64.to_radians());
    let mut j = nalgebra::DMatrix::zeros(4, 6);
    for i in 0..3 {
        j[(i, i)] = 1.0 / p_std;
    }
    // The world yaw of a body-frame attitude perturbation: e_z^T R_wb dtheta.
    let row = Vec3::z().transpose() * n.nav().q_wb.to_rotation_matrix().into_inner() / yaw_std;
    for c in 0..3 {
        j[(3, 3 + c)] = row[c];
    }
    LinearPrior::new(vec![BlockKind::Pose], vec![n.pose.to_vec()], nalgebra::DVector::zeros(4), j)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::imu::ImuErrorModel;

    /// A 10-node window without history, for the tests.
    fn small_cfg() -> WindowConfig {
        WindowConfig {
            size: 10,
            lever_arm: Vec3::zeros(),
            iterations: 5,
            gnss_test: GnssTest::default(),
            keep_history: false,
            marginals: false,
        }
    }

    /// An IMU model for the tests' short windows.
    fn test_noise() -> ImuErrorModel {
        ImuErrorModel { arw: 1e-4, vrw: 1e-3, gb_rw: 1e-5, ab_rw: 1e-4, gb_std: 1e-3, ab_std: 0.01 }
    }

    /// At rest at the world origin, level, at time `t`.
    fn at_rest(t: f64) -> NavState {
        NavState {
            t,
            p_wb: Vec3::zeros(),
            q_wb: crate::geometry::Quat::identity(),
            v_wb: Vec3::zeros(),
            bg: Vec3::zeros(),
            ba: Vec3::zeros(),
        }
    }

    /// A 2 cm fix at the world origin.
    fn fix_at_origin(t: f64) -> GnssFix {
        GnssFix { t, p_w: Vec3::zeros(), std: Vec3::repeat(0.02) }
    }

    #[test]
    fn an_imu_factor_without_a_usable_covariance_is_reported_once() {
        let cfg = small_cfg();
        let mut w = SlidingWindow::new(cfg);
        let (noise, state, fix) = (test_noise(), at_rest, fix_at_origin);
        w.push(&state(0.0), None, Some(fix(0.0)));
        // Nothing integrated: a zero covariance, which no Cholesky takes.
        let empty = Preintegration::new(0.0, Vec3::zeros(), Vec3::zeros(), Vec3::new(0.0, 0.0, 9.8), Vec3::zeros(), noise, None);
        let b = w.push(&state(0.0), Some(empty), Some(fix(0.0)));
        w.optimize();
        w.optimize();
        assert_eq!(w.new_bad_imu, vec![(b - 1, b)], "reported once over two solves");
    }

    /// A prior confidently 1 m off (5 cm) against 2 cm fixes at the truth: each solve's chi-square
    /// test judges the fixes from the weight they entered with, so solving the same window again
    /// does not walk it further from its fixes. (Carried over from the last solve, an inflation
    /// judged at an estimate that already discounted the fix only grows: in `urban` seed 3 that
    /// ratchet held the window 5-7 m off the returning RTK fixes for 15 s.)
    #[test]
    fn re_solving_an_unchanged_window_does_not_walk_away_from_its_fixes() {
        let mut w = SlidingWindow::new(WindowConfig { iterations: 30, ..small_cfg() });
        let (noise, fix) = (test_noise(), fix_at_origin);
        let g_w = Vec3::new(0.0, 0.0, 9.8);
        let first = w.push(&at_rest(0.0), None, None);
        for k in 1..=3 {
            let t0 = (k - 1) as f64;
            let mut pre = Preintegration::new(t0, Vec3::zeros(), Vec3::zeros(), g_w, Vec3::zeros(), noise, None);
            for i in 1..=100 {
                let dt = 0.01;
                pre.add(&crate::imu::ImuSample { t: t0 + i as f64 * dt, dt, dtheta: Vec3::zeros(), dvel: -g_w * dt, gap: 0.0 });
            }
            w.push(&at_rest(k as f64), Some(pre), Some(fix(k as f64)));
        }
        let mut x0 = w.nodes().next().unwrap().pose.to_vec();
        x0[0] = 1.0;
        // Pose, speed and biases held, so that the IMU carries the prior's position to the fixes.
        let std = [0.05, 0.05, 0.05, 1e-3, 1e-3, 1e-3, 0.01, 0.01, 0.01, 1e-5, 1e-5, 1e-5, 1e-3, 1e-3, 1e-3];
        let j = nalgebra::DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(15, std.iter().map(|s| 1.0 / s)));
        let prior = LinearPrior::new(vec![BlockKind::Pose, BlockKind::Vector(9)], vec![x0, vec![0.0; 9]], nalgebra::DVector::zeros(15), j);
        w.add_prior(prior, vec![Key::Pose(first), Key::SpeedBias(first)]);
        let north = |w: &SlidingWindow| w.nodes().map(|n| n.pose[0]).collect::<Vec<f64>>();
        w.optimize();
        let once = north(&w);
        let reweighted = w.nodes().filter_map(|n| n.gnss).filter(|g| g.inflation > 1.0).count();
        assert!(reweighted > 0, "the fixes disagree with the prior and are reweighted: {once:?}");
        for _ in 0..3 {
            w.optimize();
        }
        let again = north(&w);
        for (a, b) in once.iter().zip(&again) {
            assert!((a - b).abs() < 1e-3, "re-solving moved the window: {once:?} -> {again:?}");
        }
    }

    /// One node held at the origin (1 m) and a fix 5 m north (10 cm) with a stale inflation of 50 left
    /// by an earlier solve: entered at full weight, the fix is judged from its own weight again and
    /// the solve ends where a fresh one does (4.95 m north, no reweighting); flagged on entry
    /// (inflation 5, 4.4 m north when fresh), it starts from the weight it was left with, and the
    /// reweighting after the first step keeps it held off (1.3 m).
    #[test]
    fn a_flagged_jump_keeps_its_inflation_and_a_full_weight_fix_starts_afresh() {
        let solve = |entry: f64, stale: Option<f64>| -> f64 {
            let mut w = SlidingWindow::new(WindowConfig { iterations: 30, ..small_cfg() });
            let fix = GnssFix { t: 0.0, p_w: Vec3::new(5.0, 0.0, 0.0), std: Vec3::repeat(0.1) };
            let id = w.push(&at_rest(0.0), None, Some(fix));
            w.inflate_newest_gnss(entry);
            let x0 = w.nodes().next().unwrap().pose.to_vec();
            let std = [1.0, 1.0, 1.0, 1e-3, 1e-3, 1e-3, 0.01, 0.01, 0.01, 1e-5, 1e-5, 1e-5, 1e-3, 1e-3, 1e-3];
            let j = nalgebra::DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(15, std.iter().map(|s| 1.0 / s)));
            let prior =
                LinearPrior::new(vec![BlockKind::Pose, BlockKind::Vector(9)], vec![x0, vec![0.0; 9]], nalgebra::DVector::zeros(15), j);
            w.add_prior(prior, vec![Key::Pose(id), Key::SpeedBias(id)]);
            if let (Some(k), Some(g)) = (stale, w.nodes.back_mut().and_then(|n| n.gnss.as_mut())) {
                g.inflation = k;
            }
            w.optimize();
            w.nodes[0].pose[0]
        };
        let fresh = solve(1.0, None);
        assert!((fresh - 4.95).abs() < 0.01, "a fresh solve: {fresh}");
        let full_weight = solve(1.0, Some(50.0));
        assert!((full_weight - fresh).abs() < 1e-6, "a full-weight fix starts afresh: {full_weight} against {fresh}");
        let flagged = solve(5.0, Some(50.0));
        assert!((flagged - 1.3).abs() < 0.1, "a flagged jump keeps the weight it was left with: {flagged}");
    }

    /// The newest node's marginal blocks are the inverse information of a prior on its pose and
    /// speed, the attitude turned into the world frame (`R C R^T`); with no speed held there is no
    /// velocity block.
    #[test]
    fn newest_marginal_is_the_inverse_information_in_the_world_frame() {
        let cfg = small_cfg();
        let q = crate::geometry::Quat::from_axis_angle(&Vec3::x_axis(), 0.7) * crate::geometry::Quat::from_axis_angle(&Vec3::z_axis(), 1.1);
        let st = NavState { t: 3.0, p_wb: Vec3::new(1.0, 2.0, 3.0), q_wb: q, v_wb: Vec3::x(), bg: Vec3::zeros(), ba: Vec3::zeros() };
        let pose_std = [0.1, 0.2, 0.3, 0.01, 0.02, 0.03];
        let sb_std = [0.5, 0.6, 0.7, 1e-3, 1e-3, 1e-3, 1e-2, 1e-2, 1e-2];
        let diag = |s: &[f64]| Mat3::from_diagonal(&Vec3::new(s[0] * s[0], s[1] * s[1], s[2] * s[2]));
        let r = q.to_rotation_matrix().into_inner();
        for with_speed in [true, false] {
            let mut w = SlidingWindow::new(cfg.clone());
            let id = w.push(&st, None, None);
            let node = w.newest().unwrap().clone();
            let (mut kinds, mut x0, mut keys, mut inv) =
                (vec![BlockKind::Pose], vec![node.pose.to_vec()], vec![Key::Pose(id)], pose_std.to_vec());
            if with_speed {
                kinds.push(BlockKind::Vector(9));
                x0.push(node.sb.to_vec());
                keys.push(Key::SpeedBias(id));
                inv.extend_from_slice(&sb_std);
            }
            let j = nalgebra::DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(inv.len(), inv.iter().map(|s| 1.0 / s)));
            w.add_prior(LinearPrior::new(kinds, x0, nalgebra::DVector::zeros(inv.len()), j), keys);
            let m = w.newest_marginal().unwrap();
            assert!((m.cov_p_w - diag(&pose_std[..3])).norm() < 1e-12);
            assert!((m.cov_att_w - r * diag(&pose_std[3..]) * r.transpose()).norm() < 1e-12);
            assert_eq!(m.nav.t, 3.0);
            match m.cov_v_w {
                Some(c) => assert!(with_speed && (c - diag(&sb_std[..3])).norm() < 1e-12),
                None => assert!(!with_speed),
            }
            let yaw = w.newest_yaw_std().unwrap();
            assert!((yaw * yaw - m.cov_att_w[(2, 2)]).abs() < 1e-15);
        }
    }

    /// With the track held exact, the window's std of the estimated frame transform's yaw is seed
    /// 002's eq. 10 over the fixes alone (`align_4dof`); a node leaving the window takes its fix's
    /// information on the transform into the prior, which the move into G conditions away.
    #[test]
    fn the_frame_transforms_std_is_eq_10_when_the_track_is_exact() {
        let cfg = small_cfg();
        let (yaw, t) = (0.7, Vec3::new(3.0, -2.0, 0.5));
        let rz = crate::geometry::rot_z(yaw);
        let mut w = SlidingWindow::new(cfg);
        let mut pairs = Vec::new();
        for k in 0..8 {
            let s = k as f64 / 7.0;
            let p = Vec3::new(6.0 * s, 2.0 * s * s, 0.1 * s);
            let st = NavState {
                t: s,
                p_wb: p,
                q_wb: crate::geometry::Quat::identity(),
                v_wb: Vec3::zeros(),
                bg: Vec3::zeros(),
                ba: Vec3::zeros(),
            };
            let std = 0.02 + 0.01 * s;
            w.push(&st, None, Some(GnssFix { t: s, p_w: rz * p + t, std: Vec3::repeat(std) }));
            pairs.push((0.0, p, rz * p + t, std));
        }
        // Every pose held to 1 um and 1e-7 rad (and the speed and biases, which nothing else holds
        // here, to 1).
        let nodes: Vec<Node> = w.nodes().cloned().collect();
        let keys: Vec<Key> = nodes.iter().flat_map(|n| [Key::Pose(n.id), Key::SpeedBias(n.id)]).collect();
        let kinds = keys.iter().map(|k| k.kind()).collect();
        let x0 = nodes.iter().flat_map(|n| [n.pose.to_vec(), n.sb.to_vec()]).collect();
        let inv = nalgebra::DVector::from_iterator(
            15 * nodes.len(),
            (0..15 * nodes.len()).map(|i| match i % 15 {
                0..=2 => 1e6,
                3..=5 => 1e7,
                _ => 1.0,
            }),
        );
        w.add_prior(LinearPrior::new(kinds, x0, nalgebra::DVector::zeros(inv.len()), nalgebra::DMatrix::from_diagonal(&inv)), keys);
        assert!(w.frame_yaw_std().is_none(), "no transform estimated yet");
        w.frame_gw = Some([yaw, t.x, t.y, t.z]);
        let zero = crate::imu::ImuErrorModel { arw: 0.0, vrw: 0.0, gb_rw: 0.0, ab_rw: 0.0, gb_std: 0.0, ab_std: 0.0 };
        let eq10 = crate::estimator::initialization::align_4dof(&pairs, &zero).unwrap().std_yaw;
        let got = w.frame_yaw_std().unwrap();
        assert!((got / eq10 - 1.0).abs() < 1e-3, "{got} against eq. 10's {eq10}");
        // The oldest node leaves: the transform is in the prior; the move into G conditions it away
        // and the fixes become world-frame factors.
        w.marginalize_oldest().unwrap();
        assert!(w.prior.as_ref().unwrap().1.contains(&Key::FrameGw));
        w.move_world(&WorldChange::rigid(rz, t));
        assert!(w.frame_gw.is_none());
        let (prior, keys) = w.prior.as_ref().unwrap();
        assert!(!keys.contains(&Key::FrameGw));
        assert_eq!(prior.kinds().len(), keys.len());
        let built = w.build();
        assert_eq!(built.gnss.len(), 7);
        for (_, rid) in &built.gnss {
            let r = built.problem.evaluate_residual(*rid, 3).unwrap();
            assert!(r.iter().all(|x| x.abs() < 1e-6), "{r:?}");
        }
    }

    /// The newest node's yaw std is the world-frame yaw of its information: with a body-frame prior
    /// of 0.01 / 0.02 / 0.1 rad about x / y / z, the world yaw is body z when level, body y when the
    /// body is rolled 90 deg (its y axis then points down); a fix and a second node do not change
    /// an unobservable yaw's std by more than the preintegration's gyro noise.
    #[test]
    fn newest_yaw_std_is_the_world_yaw_of_the_information() {
        let cfg = small_cfg();
        let std = [1.0, 1.0, 1.0, 0.01, 0.02, 0.1];
        for (q, expect) in [
            (crate::geometry::Quat::identity(), 0.1),
            (crate::geometry::Quat::from_axis_angle(&Vec3::x_axis(), std::f64::consts::FRAC_PI_2), 0.02),
        ] {
            let mut w = SlidingWindow::new(cfg.clone());
            let st = NavState { t: 0.0, p_wb: Vec3::zeros(), q_wb: q, v_wb: Vec3::zeros(), bg: Vec3::zeros(), ba: Vec3::zeros() };
            let id = w.push(&st, None, None);
            let node = w.newest().unwrap().clone();
            w.add_prior(LinearPrior::diagonal(BlockKind::Pose, &node.pose, &std), vec![Key::Pose(id)]);
            let got = w.newest_yaw_std().unwrap();
            assert!((got - expect).abs() < 1e-9, "{got} vs {expect}");
        }
        // No prior: nothing to invert.
        let mut w = SlidingWindow::new(cfg);
        let st = NavState {
            t: 0.0,
            p_wb: Vec3::zeros(),
            q_wb: crate::geometry::Quat::identity(),
            v_wb: Vec3::zeros(),
            bg: Vec3::zeros(),
            ba: Vec3::zeros(),
        };
        w.push(&st, None, None);
        assert!(w.newest_yaw_std().is_none());
    }
}
