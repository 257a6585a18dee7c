//! The optimization thread (seed section II): the sliding window lives here. The INS thread sends it
//! each new node (the INS-predicted state, the preintegration from the previous node, a fix, a
//! frame) and goes on propagating; the outcome (the node's optimized state, the nodes that left the
//! window, the verdicts for the front end) comes back and the INS applies it, re-propagating
//! through the samples it buffered since that node. Live, the INS never waits for a solve except when
//! the next node is due before the previous solve ended: there is at most one node in flight, so
//! every node enters the window after its predecessor was optimized. A deterministic replay waits
//! for each outcome (see `Navigator`).

use super::dropout::{Action, Dropouts};
use super::history::HistoryReport;
use super::options::DropoutOptions;
use super::state::{GnssFix, Node, NodeId, VisualFrame};
use super::window::{NewestMarginal, SlidingWindow};
use crate::geometry::Extrinsic;
use crate::geometry::Vec3;
use crate::imu::{NavState, Preintegration};
use crate::measurements::{FrameFeedback, NewLandmark};
use crossbeam_channel::{bounded, Receiver, Sender, TryRecvError};
use std::collections::BTreeMap;
use std::thread::JoinHandle;
use std::time::Instant;

/// What a frame gives the window: its features and the landmarks it triangulated.
pub struct VisualInput {
    pub frame: VisualFrame,
    pub landmarks: Vec<NewLandmark>,
}

pub enum Job {
    /// A new node at the INS state, joined to the newest node by `pre`; a fix with the std inflation
    /// it enters with. An observation frame's node leaves the window after its optimization.
    Node { state: NavState, pre: Box<Preintegration>, gnss: Option<(GnssFix, f64)>, visual: Option<VisualInput> },
    /// A fix and/or a frame at the newest node's own epoch.
    Attach { gnss: Option<(GnssFix, f64)>, visual: Option<VisualInput> },
    /// The world frame moves (`x' = R x + t`; the Earth rate in the new frame leaves the gyro biases,
    /// the gravity's change goes into the accelerometer biases): the start without GNSS entering the
    /// GNSS frame. The outcome is the moved newest node.
    MoveWorld(super::world_move::WorldChange),
    /// The estimate, window and history, moves rigidly (`x' = R x + t`) in the same world frame:
    /// the frame transform fitted again (`FrameInit::SvdAlways`). The outcome is the moved newest
    /// node.
    CorrectDrift { r: crate::geometry::Quat, t: Vec3 },
    /// Seed 002's middle stage of a start without GNSS: the transform from the start frame into the
    /// GNSS frame (`[yaw, t_gw]`, the closed-form fit's) becomes a variable of the window, and the
    /// fixes enter through it from now on. No outcome beyond the newest node.
    /// With the closed-form fit's information on it (eq. 10's Hessian over `[yaw, t_gw]`).
    EstimateFrame([f64; 4], Box<nalgebra::Matrix4<f64>>),
    /// The end of the data: every node still in the window is final.
    Finish,
    /// Features the front end found in the last keyframe after its result: they join its node. No
    /// outcome comes back.
    LateObservations(std::collections::BTreeMap<u64, super::factors::FeatureObs>),
}

impl Job {
    /// Whether an outcome comes back for it.
    fn answers(&self) -> bool {
        !matches!(self, Job::LateObservations(_))
    }
}

/// What one job did.
#[derive(Default)]
pub struct Outcome {
    /// The job's node after the optimization (None when nothing was optimized or the solution is
    /// unusable): the INS restarts from it.
    pub state: Option<NavState>,
    /// The newest node left in the window (the previous one after an observation frame).
    pub anchor: Option<NavState>,
    pub finished: Vec<Node>,
    pub fgo_ms: Option<f64>,
    pub unusable: bool,
    /// Fixes that entered the window.
    pub gnss_used: usize,
    pub feedback: FrameFeedback,
    /// The job brought a frame (its verdicts are the front end's).
    pub frame: bool,
    /// The job's node stays in the window as its newest (not an observation frame, not an attach):
    /// the next preintegration starts from it.
    pub new_anchor: bool,
    /// An observation frame's preintegration after its optimization (re-linearized if the biases
    /// moved far): the next node's starts as this one.
    pub joined_pre: Option<Preintegration>,
    /// A keyframe's landmarks with an observation in it, after its optimization.
    pub landmarks_in_keyframe: Option<usize>,
    /// The reprojection noise (px) the window weights the camera with after this optimization.
    pub reprojection_std_px: Option<f64>,
    /// The camera extrinsic and time offset now (None without vision).
    pub camera: Option<(Extrinsic, f64)>,
    /// After an optimization with reprojection factors: its time and the calibration (extrinsic.txt).
    pub calibration: Option<(f64, Extrinsic, f64, Option<[f64; 7]>)>,
    /// Landmarks that left the window, at their final positions.
    pub map_points: Vec<(u64, Vec3)>,
    /// Node pairs whose IMU factor was left out (each the first time).
    pub imu_factors_left_out: Vec<(u64, u64)>,
    /// At the end: the whole history optimized once more (its states, oldest first), what the
    /// solve did and the bytes the history held.
    pub history: Option<FinalHistory>,
    /// A position alignment after a dropout: how far the estimate moved (m).
    pub aligned_m: Option<f64>,
    /// A full-graph solve's result taken: nodes it solved, how far it moved the window (m).
    pub full_solve: Option<(usize, f64)>,
    /// With `marginals`: the newest node and its marginal covariance after the solve.
    pub marginal: Option<NewestMarginal>,
    /// While the frame transform is estimated (`Job::EstimateFrame`): its value after the solve and,
    /// after a solve with a fix, its yaw std given the window (rad).
    pub frame_gw: Option<([f64; 4], Option<f64>)>,
}

/// The final full-graph solve over the kept history (seed 002's final trajectory estimates).
#[derive(Clone, Debug)]
pub struct FinalHistory {
    pub states: Vec<NavState>,
    pub report: HistoryReport,
    pub heap_bytes: usize,
}

/// Solver iterations of the final full-graph solve (over both of its steps): it starts from the
/// live estimates, which are close, but a dropout's drift is a long way down a flat valley.
const HISTORY_ITERATIONS: usize = 40;

/// A replay takes a full-graph solve's result this many jobs after the one that started it (the
/// window goes on meanwhile, as it does live, where the solve takes a few such jobs).
const REPLAY_SOLVE_JOBS: u64 = 10;

/// A full-graph solve's states by node (None when it was unusable).
type Solved = Option<BTreeMap<NodeId, ([f64; 7], [f64; 9])>>;

pub struct Optimizer {
    window: SlidingWindow,
    dropouts: Option<Dropouts>,
    /// A full-graph solve running on its own thread, and whether one is due after this job.
    full_solve: Option<(JoinHandle<Solved>, u64)>,
    solve_after: bool,
    /// Live: a full-graph solve's result is taken at the first job after it ended; a replay waits
    /// for it `REPLAY_SOLVE_JOBS` jobs after the one that started it, so its files are the same on
    /// every run.
    live: bool,
    /// Node and attach jobs handled.
    jobs: u64,
}

impl Optimizer {
    pub fn new(window: SlidingWindow) -> Self {
        Self { window, dropouts: None, full_solve: None, solve_after: false, live: false, jobs: 0 }
    }

    /// Handles long GNSS dropouts (`dropout`; needs the kept history for its full-graph solves).
    pub fn with_dropouts(mut self, opts: Option<DropoutOptions>, noise: crate::imu::ImuErrorModel, live: bool) -> Self {
        self.dropouts = opts.filter(|_| self.window.history.is_some()).map(|o| Dropouts::new(o, noise, &self.window));
        self.live = live;
        self
    }

    pub fn handle(&mut self, job: Job) -> Outcome {
        let mut out = Outcome::default();
        match job {
            Job::Node { state, pre, gnss, visual } => {
                self.take_full_solve(&mut out);
                let watch = gnss.map(|(fix, _)| self.before_fix(&fix, &state));
                let id = self.window.push(&state, Some(*pre), gnss.map(|g| g.0));
                if let Some((_, inflation)) = gnss {
                    self.window.inflate_newest_gnss(inflation);
                    out.gnss_used = 1;
                }
                let keyframe = visual.as_ref().map(|v| v.frame.keyframe);
                out.frame = keyframe.is_some();
                out.new_anchor = keyframe != Some(false);
                let mut ids = None;
                if let Some(v) = visual {
                    ids = Some(v.frame.obs.keys().copied().collect::<Vec<u64>>());
                    self.window.attach_visual(v.frame);
                    self.add_landmarks(&v.landmarks);
                }
                self.optimize(&mut out);
                if let Some(w) = watch {
                    self.after_fix(id, w, &mut out);
                }
                if keyframe == Some(false) {
                    // An observation frame's node: its one use is over (its preintegration goes
                    // back to the INS, which joins it to the next node's).
                    out.joined_pre =
                        self.window.remove_newest_observation().map(|p| std::sync::Arc::try_unwrap(p).unwrap_or_else(|p| (*p).clone()));
                }
                if let (Some(true), Some(ids)) = (keyframe, ids) {
                    out.landmarks_in_keyframe = Some(self.landmarks_seen(&ids));
                }
            }
            Job::Attach { gnss, visual } => {
                self.take_full_solve(&mut out);
                let mut attached = false;
                let mut watch = None;
                if let Some((fix, inflation)) = gnss {
                    let newest = self.window.newest().filter(|n| n.gnss.is_none()).map(|n| (n.id, n.nav()));
                    let w = newest.map(|(id, s)| (id, self.before_fix(&fix, &s)));
                    if self.window.attach_gnss(fix) {
                        self.window.inflate_newest_gnss(inflation);
                        out.gnss_used = 1;
                        attached = true;
                        watch = w;
                    }
                }
                let mut ids = None;
                out.frame = visual.is_some();
                let observation = visual.as_ref().map(|v| !v.frame.keyframe).unwrap_or(false);
                if let Some(v) = visual {
                    let keyframe = v.frame.keyframe;
                    let obs: Vec<u64> = v.frame.obs.keys().copied().collect();
                    if self.window.attach_visual(v.frame) {
                        self.add_landmarks(&v.landmarks);
                        attached = true;
                        ids = keyframe.then_some(obs);
                    }
                }
                if attached {
                    self.optimize(&mut out);
                }
                if let Some((id, w)) = watch {
                    self.after_fix(id, w, &mut out);
                }
                // An observation frame that joined a fix's node: the node stays, without it (only a
                // fix's node: the call would take any other node out of the window).
                if observation && attached && self.window.newest().map(|n| n.gnss.is_some()).unwrap_or(false) {
                    self.window.remove_newest_observation();
                }
                if let Some(ids) = ids {
                    out.landmarks_in_keyframe = Some(self.landmarks_seen(&ids));
                }
            }
            Job::LateObservations(obs) => {
                self.window.add_late_observations(obs);
                return out;
            }
            Job::EstimateFrame(x, info) => {
                self.window.estimate_frame(x, &info);
                out.frame_gw = Some((x, None));
            }
            Job::MoveWorld(change) => {
                self.window.move_world(&change);
                out.state = self.window.newest().map(|n| n.nav());
                // The front end's landmarks move too: it hears now, before its next frame's prior.
                out.frame = true;
            }
            Job::CorrectDrift { r, t } => {
                self.window.correct_drift(&r, &t);
                if let Some(h) = self.window.history.as_mut() {
                    h.transform(&r, &t);
                }
                out.state = self.window.newest().map(|n| n.nav());
                out.frame = true;
            }
            Job::Finish => {
                if let Some((h, _)) = self.full_solve.take() {
                    self.apply_full_solve(h, &mut out);
                }
                if let Some(v) = self.window.visual.as_ref() {
                    out.map_points = v.points(self.window.nodes_deque());
                }
                out.finished = self.window.nodes().cloned().collect();
                out.history = self.final_history();
                self.window = SlidingWindow::new(self.window.cfg.clone());
                return out;
            }
        }
        out.anchor = self.window.newest().map(|n| n.nav());
        out.feedback.retired = std::mem::take(&mut self.window.retired);
        if let Some(v) = self.window.visual.as_ref() {
            out.feedback.points = v.points(self.window.nodes_deque());
            out.camera = Some((v.extrinsic(), v.td));
        }
        out.map_points.append(&mut self.window.retired_points);
        out.imu_factors_left_out.append(&mut self.window.new_bad_imu);
        if std::mem::take(&mut self.solve_after) {
            self.spawn_full_solve();
        }
        out
    }

    /// A fix is about to enter the window at a node whose INS state is `s` (`dropout`): the antenna
    /// position predicted, to compare with the solved one after.
    fn before_fix(&mut self, fix: &GnssFix, s: &NavState) -> (GnssFix, Vec3) {
        // (While the frame transform is estimated the fixes are in another frame than the nodes:
        // no dropout is watched for until the window is in G.)
        if let Some(d) = self.dropouts.as_mut().filter(|_| self.window.frame_gw.is_none()) {
            d.before_fix(&self.window, fix.t);
        }
        (*fix, s.p_wb + s.q_wb * self.window.cfg.lever_arm)
    }

    /// After the solve with a fix at node `id`: a return from a dropout is aligned, the full-graph
    /// solves start (`dropout`).
    fn after_fix(&mut self, id: NodeId, (fix, predicted): (GnssFix, Vec3), out: &mut Outcome) {
        let Some(d) = self.dropouts.as_mut().filter(|_| self.window.frame_gw.is_none()) else { return };
        let node = self.window.nodes().find(|n| n.id == id);
        let (Some(solved), Some(obs)) = (self.window.antenna_w(id), node.and_then(|n| n.gnss)) else { return };
        let kept = obs.inflation <= 1.0;
        let f = super::dropout::Solved { t: fix.t, predicted, solved, fix: fix.p_w, std: fix.std.amax(), kept };
        match d.after_fix(f) {
            Action::None => {}
            Action::Align { shift, since_t } => {
                if let Some(h) = self.window.history.as_mut() {
                    h.spread_shift(since_t, &shift);
                }
                out.aligned_m = Some(shift.norm());
                self.solve_after = true;
            }
            Action::Solve => self.solve_after = true,
        }
    }

    /// Starts a full-graph solve on its own thread (seed 002 IV.D): a copy of the window is
    /// marginalized into a copy of the history, which is optimized whole. The window goes on meanwhile.
    fn spawn_full_solve(&mut self) {
        if self.full_solve.is_some() {
            // One at a time (live, the one running is taken first): this one starts after it.
            self.solve_after = true;
            return;
        }
        let mut w = self.window.clone();
        let (lever, test) = (w.cfg.lever_arm, w.cfg.gnss_test);
        let live = self.live;
        let spawned = std::thread::Builder::new().name("full-graph".into()).spawn(move || {
            crate::thread_priority::step_back(crate::thread_priority::Worker::Background, live);
            while w.marginalize_oldest().is_some() {}
            let h = w.history.as_mut()?;
            let report = h.optimize(lever, &test, HISTORY_ITERATIONS);
            log::debug!(
                "full-graph solve: {} nodes, {} iterations, {:.2} s, usable {}",
                report.nodes,
                report.iterations,
                report.solver_s,
                report.usable
            );
            report.usable.then(|| h.blocks())
        });
        match spawned {
            Ok(h) => self.full_solve = Some((h, self.jobs)),
            Err(e) => log::warn!("cannot start the full-graph solve: {e}; the history waits for the final one"),
        }
    }

    /// Takes a full-graph solve's result once it is there (a replay waits for it).
    fn take_full_solve(&mut self, out: &mut Outcome) {
        self.jobs += 1;
        let ready = match &self.full_solve {
            Some((h, _)) if self.live => h.is_finished(),
            Some((_, started)) => self.jobs >= started + REPLAY_SOLVE_JOBS,
            None => false,
        };
        if !ready {
            return;
        }
        if let Some((h, _)) = self.full_solve.take() {
            self.apply_full_solve(h, out);
        }
    }

    /// The history takes the solution; the window moves rigidly (yaw and position) by what the
    /// solve did to its oldest node, the one the history joins it at. Newer nodes that left the window
    /// since the solve started move with it.
    fn apply_full_solve(&mut self, h: JoinHandle<Solved>, out: &mut Outcome) {
        let Ok(Some(solved)) = h.join() else {
            log::warn!("the full-graph solve after the dropout was unusable; the estimate stays");
            return;
        };
        // The node the window joins the solved graph at: its oldest that was solved, or (when all
        // of those have left since) the newest solved one in the history. Its move is the window's.
        let solved_state =
            |id: NodeId| solved.get(&id).map(|(pose, sb)| Node { id, t: 0.0, pose: *pose, sb: *sb, gnss: None, visual: None }.nav());
        let in_window = self.window.nodes().find(|n| solved.contains_key(&n.id)).map(|n| (n.id, n.nav()));
        let in_history = || {
            let id = *solved.keys().next_back()?;
            Some((id, self.window.history.as_ref()?.state(id)?))
        };
        let (mut r, mut t) = (crate::geometry::Quat::identity(), Vec3::zeros());
        if let Some((old, new)) = in_window.or_else(in_history).and_then(|(id, old)| Some((old, solved_state(id)?))) {
            r = crate::geometry::rot_z(crate::geometry::yaw_between(&old.q_wb, &new.q_wb));
            t = new.p_wb - r * old.p_wb;
        }
        self.window.correct_drift(&r, &t);
        if let Some(hist) = self.window.history.as_mut() {
            hist.take_solution(&solved, &r, &t);
        }
        let moved = self.window.newest().map(|n| n.nav().p_wb).map(|p| (p - (r.inverse() * (p - t))).norm()).unwrap_or(0.0);
        out.full_solve = Some((solved.len(), moved));
    }

    /// Every node still in the window joins the history (marginalized in turn, so that each leaves
    /// its constraints), and the whole history is optimized.
    fn final_history(&mut self) -> Option<FinalHistory> {
        self.window.history.as_ref()?;
        while self.window.marginalize_oldest().is_some() {}
        let (lever, test) = (self.window.cfg.lever_arm, self.window.cfg.gnss_test);
        let h = self.window.history.as_mut()?;
        let report = h.optimize(lever, &test, HISTORY_ITERATIONS);
        Some(FinalHistory { states: h.states(), report, heap_bytes: h.heap_bytes() })
    }

    fn add_landmarks(&mut self, landmarks: &[NewLandmark]) {
        for l in landmarks {
            self.window.add_landmark(l.id, &l.p_w);
        }
    }

    fn landmarks_seen(&self, ids: &[u64]) -> usize {
        self.window.visual.as_ref().map(|v| ids.iter().filter(|id| v.landmarks.contains_key(id)).count()).unwrap_or(0)
    }

    /// Optimizes, marginalizes beyond the window size.
    fn optimize(&mut self, out: &mut Outcome) {
        let t0 = Instant::now();
        let report = self.window.optimize();
        out.feedback.removed.extend(report.culled.iter().copied());
        let newest = self.window.newest().map(|n| n.nav());
        let t_node = newest.map(|n| n.t).unwrap_or(f64::NAN);
        out.finished = self.window.trim();
        out.fgo_ms = Some(t0.elapsed().as_secs_f64() * 1e3);
        if let Some(v) = self.window.visual.as_ref().filter(|_| report.reprojection_factors > 0) {
            out.calibration = Some((t_node, v.extrinsic(), v.td, v.stereo.as_ref().map(|s| s.0)));
            out.reprojection_std_px = Some(v.cfg.sigma_px);
        }
        out.unusable = !report.usable;
        out.state = newest.filter(|s| s.p_wb.iter().chain(s.v_wb.iter()).all(|x| x.is_finite()));
        if self.window.cfg.marginals && report.usable {
            out.marginal = self.window.newest_marginal();
        }
        // The std costs a factorization of the window: after the solves that brought a fix only.
        out.frame_gw = self.window.frame_gw.map(|x| (x, (out.gnss_used > 0).then(|| self.window.frame_yaw_std()).flatten()));
    }
}

/// The optimizer thread is gone (it panicked or could not take a job): the INS goes on alone.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("the optimizer thread stopped")]
pub struct OptimizerStopped;

/// The optimizer thread could not start, or it panicked.
#[derive(Debug, thiserror::Error)]
pub enum OptimizerThreadError {
    #[error("cannot start the optimizer thread: {0}")]
    Start(std::io::Error),
    #[error("the optimizer thread panicked")]
    Panicked,
}

/// Fault injection for the tests of a slow optimizer: `JOB:SECONDS` stalls the thread before that
/// job (1-based). Read once at start; unset in normal use.
const STALL_ENV: &str = "ICGVINS_INJECT_OPTIMIZER_STALL";

fn injected_stall() -> Option<(usize, std::time::Duration)> {
    let v = std::env::var(STALL_ENV).ok()?;
    let (job, secs) = v.split_once(':')?;
    let secs: f64 = secs.parse().ok().filter(|s: &f64| s.is_finite() && *s >= 0.0 && *s <= 600.0)?;
    Some((job.parse().ok()?, std::time::Duration::from_secs_f64(secs)))
}

/// The optimizer on its own thread, joined by bounded channels, and the protocol with it: at most one
/// job that answers is in flight; its outcome is taken (waited for, or polled live) before the next
/// one goes. Live, the jobs behind it wait in a queue on this side.
pub struct OptimizerThread {
    jobs: Option<Sender<Job>>,
    outcomes: Receiver<Outcome>,
    worker: Option<JoinHandle<()>>,
    in_flight: bool,
    /// Live: the jobs behind the one in flight, in order (the INS thread never waits to hand one
    /// over); each goes when the outcome before it is taken.
    queue: std::collections::VecDeque<Job>,
    /// A queued job could not be handed over after an outcome was taken: said at the next call.
    lost: bool,
}

impl OptimizerThread {
    pub fn spawn(mut opt: Optimizer) -> Result<Self, OptimizerThreadError> {
        let (jobs, job_rx) = bounded::<Job>(1);
        let (out_tx, outcomes) = bounded::<Outcome>(1);
        let live = opt.live;
        let stall = injected_stall();
        let worker = std::thread::Builder::new()
            .name("optimizer".into())
            .spawn(move || {
                crate::thread_priority::step_back(crate::thread_priority::Worker::Pipeline, live);
                // The newest node before the job: the tests of a stall know from it which frames'
                // jobs came during the stall (every later one).
                let mut newest_t = f64::NAN;
                for (k, job) in job_rx.into_iter().enumerate() {
                    if let Some((at, d)) = stall.filter(|s| s.0 == k + 1) {
                        log::warn!(
                            "{STALL_ENV}: the optimizer stalls for {:.1} s at job {at}, after the node at t={newest_t:.3}",
                            d.as_secs_f64()
                        );
                        std::thread::sleep(d);
                    }
                    let answers = job.answers();
                    let out = opt.handle(job);
                    newest_t = out.anchor.map_or(newest_t, |a| a.t);
                    if answers && out_tx.send(out).is_err() {
                        return;
                    }
                }
            })
            .map_err(OptimizerThreadError::Start)?;
        Ok(Self { jobs: Some(jobs), outcomes, worker: Some(worker), in_flight: false, queue: Default::default(), lost: false })
    }

    /// Live: hands a job over, or queues it behind the one in flight; never waits.
    pub fn submit(&mut self, job: Job) -> Result<(), OptimizerStopped> {
        if self.lost {
            return Err(OptimizerStopped);
        }
        if self.in_flight || !self.queue.is_empty() {
            self.queue.push_back(job);
            return Ok(());
        }
        self.send(job)
    }

    /// Jobs waiting behind the one in flight.
    pub fn queued(&self) -> usize {
        self.queue.len()
    }

    /// The INS states the queued nodes were handed over with (their initial values in the window).
    pub fn queued_states_mut(&mut self) -> impl Iterator<Item = &mut NavState> {
        self.queue.iter_mut().filter_map(|j| match j {
            Job::Node { state, .. } => Some(state),
            _ => None,
        })
    }

    /// Jobs handed over or queued that have not answered yet.
    pub fn backlog(&self) -> usize {
        self.queue.len() + usize::from(self.in_flight)
    }

    /// After an outcome was taken: the queued jobs go, up to the next that answers.
    fn send_queued(&mut self) {
        while !self.in_flight {
            let Some(job) = self.queue.pop_front() else { break };
            if self.send(job).is_err() {
                self.lost = true;
                self.queue.clear();
                break;
            }
        }
    }

    /// Hands a job over; one that answers is in flight until its outcome is taken.
    pub fn send(&mut self, job: Job) -> Result<(), OptimizerStopped> {
        let answers = job.answers();
        let sent = self.jobs.as_ref().map(|j| j.send(job).is_ok()).unwrap_or(false);
        if !sent {
            self.in_flight = false;
            return Err(OptimizerStopped);
        }
        self.in_flight |= answers;
        Ok(())
    }

    /// The outcome of the job in flight, waiting for it; None when nothing is in flight.
    pub fn wait(&mut self) -> Result<Option<Outcome>, OptimizerStopped> {
        if self.lost {
            return Err(OptimizerStopped);
        }
        if !self.in_flight {
            return Ok(None);
        }
        self.in_flight = false;
        let o = self.outcomes.recv().map_err(|_| OptimizerStopped)?;
        self.send_queued();
        Ok(Some(o))
    }

    /// The outcome of the job in flight if it is ready.
    pub fn poll(&mut self) -> Result<Option<Outcome>, OptimizerStopped> {
        if self.lost {
            return Err(OptimizerStopped);
        }
        if !self.in_flight {
            return Ok(None);
        }
        match self.outcomes.try_recv() {
            Ok(o) => {
                self.in_flight = false;
                self.send_queued();
                Ok(Some(o))
            }
            Err(TryRecvError::Empty) => Ok(None),
            Err(TryRecvError::Disconnected) => {
                self.in_flight = false;
                Err(OptimizerStopped)
            }
        }
    }

    /// The end of the data: the window's last nodes and landmarks (after the job in flight).
    /// (The caller takes the outcomes still due first; any left are dropped here.)
    pub fn finish(&mut self) -> Result<Option<Outcome>, OptimizerStopped> {
        while self.backlog() > 0 {
            self.wait()?;
        }
        self.send(Job::Finish)?;
        self.wait()
    }

    /// Stops the thread; an error if it panicked.
    pub fn join(&mut self) -> Result<(), OptimizerThreadError> {
        self.jobs = None;
        match self.worker.take() {
            Some(w) => w.join().map_err(|_| OptimizerThreadError::Panicked),
            None => Ok(()),
        }
    }
}

impl Drop for OptimizerThread {
    fn drop(&mut self) {
        let _ = self.join();
    }
}
