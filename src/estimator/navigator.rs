//! The INS-centric driver (seed section II): the INS consumes every IMU sample and gives the real-time
//! output; GNSS fixes (queued, never overwritten) become window nodes at their own epochs by splitting
//! the IMU interval they fall in; every node goes to the sliding-window optimization on its own
//! thread (`optimizer`), whose optimized node is fed back to the INS, re-propagated through the IMU
//! samples buffered since that node. One node is in flight at a time: a node due while the previous
//! one is still being optimized waits for it, so each node enters the window after its predecessor
//! was optimized. Live, the INS goes on meanwhile and applies the outcome when it comes; a replay
//! waits for each outcome at the node that caused it, so its files are the same on every run.
//!
//! What is decided elsewhere: which fixes enter (`gnss_gate`), which node a frame or a fix joins
//! (`joining`), the start (`initialization`, `init_batch`), the window itself (`optimizer`).
use super::factors::FeatureObs;
use super::gnss_gate::GnssGate;
use super::init_batch::batch_window;
use super::initialization::{HeadingVerdict, InitResult, Initializer};
use super::joining::{place_frame, place_node, Anchor, FramePlace, NodePlace};
use super::optimizer::{Job, Optimizer, OptimizerStopped, OptimizerThread, Outcome, VisualInput};
use super::options::{EstimatorOptions, FrameInit, VisualOptions};
use super::output::{FrameStage, NavEvent, NavStats};
use super::state::{GnssFix, VisualFrame};
use super::visual_map::VisualMap;
use super::window::WindowConfig;
use crate::anomaly::{Anomalies, AnomalyKind};
use crate::frontend::FrameOutput;
use crate::geo::LocalFrame;
use crate::geometry::{yaw_between, Extrinsic, Vec3};
use crate::imu::ins::{mechanize, EarthModel, Ins, NavState};
use crate::imu::{ImuErrorModel, ImuSample, Preintegration};
use crate::measurements::{FrameFeedback, FrameKind, GeodeticFix, Observation};
use crate::time::{same_time, SAME_TIME_S};
use std::collections::{BTreeSet, VecDeque};

/// The frame fit's residuals, per degree of freedom against the fixes' std, that a rigid track
/// leaves (about 1 with white fixes; 3 admits a fix std claimed somewhat too small).
const FRAME_FIT_CHI2_PER_DOF: f64 = 3.0;

/// The closed-form fit's yaw std (deg) below which the transform becomes a variable of the window and
/// the fixes enter through it (seed 002's middle stage: seed 002 starts it at its first fit, this
/// project's issue 17 at 5 deg, where a first-order yaw is still a good linearization).
const FRAME_ESTIMATE_STD_DEG: f64 = 5.0;

/// Solver iterations for the initialization's batch (it starts further from the optimum).
const BATCH_ITERATIONS: usize = 30;

/// The INS side of a running estimator. The window itself is on the optimizer thread; here is what
/// the INS knows of its newest node (the anchor of the next preintegration).
struct Running {
    ins: Ins,
    /// None once the optimizer thread failed (the INS goes on alone, counted).
    optimizer: Option<OptimizerThread>,
    /// The newest node: its state (the optimized one once its outcome is in) and what it holds.
    anchor: NavState,
    holds: Anchor,
    pre: Preintegration,
    since_node: Vec<ImuSample>,
    /// The IMU sample that ended at the newest node (for the coning terms of the re-propagation).
    prev_at_node: Option<ImuSample>,
    /// Live: the samples between the last few nodes, oldest first, so that the outcome of a job
    /// queued behind others (for a node the INS has gone past by more nodes) can still restart the
    /// INS. Empty in a replay (each outcome is in before the next node).
    past: VecDeque<Segment>,
    last_node_t: f64,
    /// The camera extrinsic and time offset as last estimated (None while vision waits).
    camera: Option<(Extrinsic, f64)>,
    /// Started without GNSS: the fixes paired with the INS until the frame transform's closed-form
    /// fit is good enough to be estimated in the window.
    frame_fit: Option<FrameFit>,
    /// Then: the transform as the window estimates it, until its yaw std meets the criterion.
    frame_est: Option<FrameEstimate>,
    /// `FrameInit::SvdAlways` once the transform is known: every fix paired with the INS, for the
    /// fit again at each.
    refit: Option<FrameFit>,
}

impl Running {
    /// One sample: the INS, the preintegration since the newest node, and the samples kept for a
    /// re-propagation.
    fn step(&mut self, s: &ImuSample) {
        self.ins.propagate(s);
        self.pre.add(s);
        self.since_node.push(*s);
    }
}

/// The IMU samples from one node (at `t0`) to the next, and the sample that ended at `t0`.
struct Segment {
    t0: f64,
    prev: Option<ImuSample>,
    samples: Vec<ImuSample>,
}

/// Live: how long a fix waits for a frame before it at the front end (s).
const FIX_HOLD_S: f64 = 0.1;

/// Live: nodes whose samples are kept for a late outcome (more than the queue can hold).
const PAST_SEGMENTS: usize = MAX_BACKLOG + 2;

/// Live: jobs queued behind the window optimizer before the INS waits for one (an optimizer that
/// far behind has its frames dropped long before: `FRAME_BACKLOG`).
pub const MAX_BACKLOG: usize = 32;

/// Live: an image is not tracked while this many jobs wait for the optimizer (its solves are
/// slower than the frames come; the frame is dropped, counted, as for a busy front end).
pub const FRAME_BACKLOG: usize = 3;

/// The INS state now, from the optimized state of a node (`start`) through the samples since; and,
/// when `start` is older than the newest node (live: its job was queued behind others), the state
/// at the newest node on the way, which the next rewind starts from. None when the samples since
/// `start` are no longer kept.
/// `passed` sees the state at the end of every sample on the way.
fn repropagate(r: &Running, start: &NavState, mut passed: impl FnMut(&NavState)) -> Option<(NavState, Option<NavState>)> {
    let mut state = *start;
    let mut step = |state: &mut NavState, prev: Option<&ImuSample>, s: &ImuSample| {
        if s.t > start.t + SAME_TIME_S {
            *state = mechanize(&r.ins.earth, state, prev, s);
            passed(state);
        }
    };
    if start.t >= r.last_node_t - SAME_TIME_S {
        let mut prev = r.prev_at_node;
        for s in &r.since_node {
            step(&mut state, prev.as_ref(), s);
            prev = Some(*s);
        }
        return Some((state, None));
    }
    // The segment `start` falls in (node times and frame times are sample boundaries).
    let k = r.past.iter().rposition(|g| g.t0 <= start.t + SAME_TIME_S)?;
    let mut prev = r.past[k].prev;
    for g in r.past.iter().skip(k) {
        for s in &g.samples {
            step(&mut state, prev.as_ref(), s);
            prev = Some(*s);
        }
    }
    let newest = state;
    for s in &r.since_node {
        step(&mut state, prev.as_ref(), s);
        prev = Some(*s);
    }
    Some((state, Some(newest)))
}

/// The start without GNSS (seed 002 IV.C): INS antenna positions in W paired with fixes in the world
/// frame G, until the 4-DoF transform's yaw std is below the criterion.
#[derive(Default)]
struct FrameFit {
    pairs: Vec<(f64, Vec3, Vec3, f64)>,
}

/// The transform `[yaw, t_gw]` while a variable of the window, from its latest outcome, and its
/// yaw std after the latest solve with a fix (rad); the fixes it has taken.
struct FrameEstimate {
    x: [f64; 4],
    yaw_std: Option<f64>,
    fixes: usize,
}

enum Phase {
    /// Levelling and heading: no INS output yet.
    Initializing(Box<Initializer>),
    Running(Box<Running>),
}

pub struct Navigator {
    noise: ImuErrorModel,
    with_earth_rate: bool,
    lever_b: Vec3,
    window_cfg: WindowConfig,
    node_max_interval: f64,
    gate: GnssGate,
    earth: Option<EarthModel>,
    pending: VecDeque<GnssFix>,
    last_imu: Option<ImuSample>,
    phase: Phase,
    events: VecDeque<NavEvent>,
    stats: NavStats,
    anomalies: Anomalies,
    visual: Option<VisualOptions>,
    /// vins mode: GNSS is used this long after the initialization, then no more.
    gnss_after_init: Option<f64>,
    /// The window's verdicts since the front end last took them.
    feedback: FrameFeedback,
    /// Landmarks marginalized since the last frame's optimization (they go with its verdicts).
    retired_since_frame: BTreeSet<u64>,
    /// Frames given since the front end last took the verdicts.
    frames_since_take: usize,
    live: bool,
    /// Live: the oldest frame time at the front end (or waiting for it) not yet given back.
    frame_out: Option<f64>,
    /// The time offset the last frame's observations were taken with, when it entered the window as
    /// a keyframe: its late-detected features join it with the same.
    last_keyframe_td: Option<f64>,
    /// `init.heading: vio`: start without GNSS; the frame transform's yaw std criterion (rad) and
    /// its minimum track (m).
    vio: Option<(f64, f64)>,
    dropout: Option<super::options::DropoutOptions>,
    frame_init: FrameInit,
}

impl Navigator {
    pub fn new(opts: EstimatorOptions, anomalies: Anomalies) -> Self {
        let earth = opts.origin.map(|o| EarthModel::new(LocalFrame::new(o), opts.with_earth_rate));
        let vio = (opts.init.heading == super::options::HeadingSource::Vio).then_some((opts.init.yaw_std_rad, opts.init.min_distance_m));
        Self {
            noise: opts.noise,
            with_earth_rate: opts.with_earth_rate,
            lever_b: opts.lever_b,
            node_max_interval: opts.node_max_interval_s,
            gate: GnssGate::new(opts.gnss),
            earth,
            pending: VecDeque::new(),
            last_imu: None,
            phase: Phase::Initializing(Box::new(Initializer::new(opts.init, opts.noise, opts.lever_b))),
            window_cfg: opts.window,
            events: VecDeque::new(),
            stats: NavStats::default(),
            anomalies,
            visual: opts.visual,
            gnss_after_init: opts.gnss_after_init_s,
            feedback: FrameFeedback::default(),
            retired_since_frame: BTreeSet::new(),
            frames_since_take: 0,
            live: opts.live,
            frame_out: None,
            last_keyframe_td: None,
            vio,
            dropout: opts.dropout,
            frame_init: opts.frame_init,
        }
    }

    fn run(&self) -> Option<&Running> {
        match &self.phase {
            Phase::Running(r) => Some(r),
            Phase::Initializing(_) => None,
        }
    }

    fn run_mut(&mut self) -> Option<&mut Running> {
        match &mut self.phase {
            Phase::Running(r) => Some(r),
            Phase::Initializing(_) => None,
        }
    }

    /// The INS state now (the front end's prior at an image time).
    pub fn ins_state(&self) -> Option<NavState> {
        self.run().map(|r| r.ins.state)
    }

    /// The camera extrinsic and time offset as currently estimated.
    pub fn camera_calibration(&self) -> Option<(Extrinsic, f64)> {
        self.run()?.camera
    }

    pub fn frame(&self) -> Option<&LocalFrame> {
        self.earth.as_ref().map(|e| &e.frame)
    }

    pub fn initialized(&self) -> bool {
        self.run().is_some()
    }

    /// Why the initialization is still waiting (empty until something is known).
    pub fn init_status(&self) -> &str {
        match &self.phase {
            Phase::Initializing(init) => init.status(),
            Phase::Running(_) => "initialized",
        }
    }

    /// What the run produced since the last call, in order: real-time states, final nodes, the
    /// calibration after each visual solve, landmarks that left the window.
    pub fn drain_events(&mut self) -> std::collections::vec_deque::Drain<'_, NavEvent> {
        self.events.drain(..)
    }

    pub fn stats(&self) -> &NavStats {
        &self.stats
    }

    pub fn anomalies(&self) -> &Anomalies {
        &self.anomalies
    }

    /// The run's counter: the adapters around the navigator (IMU sanitizer, front end, readers)
    /// count into it too, so that summary.json has one table.
    pub fn anomalies_mut(&mut self) -> &mut Anomalies {
        &mut self.anomalies
    }

    /// The window's verdicts for the front end since it last took them.
    pub fn take_feedback(&mut self) -> Option<FrameFeedback> {
        self.frames_since_take = 0;
        let fb = std::mem::take(&mut self.feedback);
        (!fb.removed.is_empty() || !fb.retired.is_empty() || !fb.points.is_empty()).then_some(fb)
    }

    /// Whether feeding the IMU up to `t` would insert a node (a queued fix or a timeout node).
    pub fn node_due_by(&self, t: f64) -> bool {
        let fix_due = self.pending.front().map(|f| f.t <= t).unwrap_or(false);
        match self.run() {
            None => fix_due,
            Some(r) => fix_due || t - r.last_node_t >= self.node_max_interval,
        }
    }

    /// Brings the INS back to `t` (after the newest node, before now) so that a node can be inserted
    /// there; returns the samples after `t` to replay, or None when `t` is not after the newest node.
    fn rewind_to(&mut self, t: f64) -> Option<Vec<ImuSample>> {
        let noise = self.noise;
        let r = self.run_mut()?;
        // The Earth model the INS navigates in (a start without GNSS: no Earth rate until the
        // frame is known), not the world's.
        let earth = r.ins.earth.clone();
        if t >= r.ins.state.t - SAME_TIME_S {
            return Some(Vec::new());
        }
        if t <= r.last_node_t + SAME_TIME_S {
            return None;
        }
        let (mut head, mut tail) = (Vec::new(), Vec::new());
        for s in &r.since_node {
            if s.t <= t + SAME_TIME_S {
                head.push(*s);
            } else if s.t - s.dt < t {
                head.push(s.head(t));
                tail.push(s.tail(t));
            } else {
                tail.push(*s);
            }
        }
        let node = r.anchor;
        let mut pre = Preintegration::at_node(&node, &earth, noise, r.prev_at_node);
        r.ins.state = node;
        r.ins.prev = r.prev_at_node;
        for s in &head {
            r.ins.propagate(s);
            pre.add(s);
        }
        r.pre = pre;
        r.since_node = head;
        Some(tail)
    }

    /// A frame that optimized nothing: the refined points the front end gets are those of the last
    /// frame since its previous job, so after this one none (it keeps its own until the next).
    fn no_new_points(&mut self) {
        if self.frames_since_take > 1 {
            self.feedback.points.clear();
        }
    }

    /// A keyframe or observation frame of the front end at its time `out.t` (at most the current INS
    /// time, after the newest node): a node with its features and new landmarks, optimized on the
    /// optimizer thread; an observation frame's node leaves the window after it. False when the frame
    /// came too late (a node was inserted after its time): it is dropped.
    pub fn add_frame(&mut self, out: &FrameOutput) -> bool {
        self.sync();
        self.frames_since_take += 1;
        self.last_keyframe_td = None;
        // No camera in gins mode.
        let td = self.run().and_then(|r| r.camera).map(|c| c.1);
        let Some(td) = td.filter(|_| out.kind != FrameKind::Tracking) else {
            self.no_new_points();
            return true;
        };
        let Some(r) = self.run() else { return true };
        let keyframe = out.kind == FrameKind::Keyframe;
        let place = place_frame(out.t - r.last_node_t, r.holds, keyframe);
        let td_obs = match place {
            FramePlace::Skip => {
                self.no_new_points();
                return true;
            }
            FramePlace::JoinNewest { shift_s } => td - shift_s,
            FramePlace::NewNode => td,
        };
        let frame = VisualFrame {
            keyframe,
            obs: out.observations.iter().map(|o| (o.id, FeatureObs { uv: o.uv, velocity: o.velocity, td: td_obs, uv1: o.uv1 })).collect(),
        };
        let input = VisualInput { frame, landmarks: out.new_landmarks.clone() };
        if matches!(place, FramePlace::JoinNewest { .. }) {
            // The newest node is at the image time or just before it (a fix or a timeout node): the
            // frame joins it, whatever the IMU did since, its features taken at the node's time.
            if let Some(r) = self.run_mut() {
                r.holds.visual = keyframe;
            }
            let sent = self.submit(Job::Attach { gnss: None, visual: Some(input) });
            self.last_keyframe_td = (keyframe && sent).then_some(td_obs);
            return true;
        }
        let Some(tail) = self.rewind_to(out.t) else { return false };
        if out.kind == FrameKind::Observation {
            // Not a node of the window for long: the INS keeps its preintegration uncut.
            let Some(r) = self.run() else { return true };
            let job = Job::Node { state: r.ins.state, pre: Box::new(r.pre.clone()), gnss: None, visual: Some(input) };
            self.submit(job);
        } else {
            let sent = self.add_node_with(None, Some(input));
            self.last_keyframe_td = (keyframe && sent).then_some(td_obs);
        }
        // Replay what the IMU gave after the frame's time.
        self.replay_tail(&tail);
        true
    }

    /// After a node inserted back in time (`rewind_to`): the samples since it, again.
    fn replay_tail(&mut self, tail: &[ImuSample]) {
        if let Some(r) = self.run_mut() {
            for s in tail {
                r.step(s);
            }
        }
    }

    /// The corners the front end found in the last frame after its result (`LateDetection`): they
    /// join that frame's keyframe node, which they are first seen in, before any later frame's
    /// landmarks can be anchored there. Nothing when that frame did not become a keyframe node.
    pub fn add_late_observations(&mut self, obs: &[Observation]) {
        let Some(td) = self.last_keyframe_td.take() else { return };
        if obs.is_empty() {
            return;
        }
        let obs = obs.iter().map(|o| (o.id, FeatureObs { uv: o.uv, velocity: o.velocity, td, uv1: o.uv1 })).collect();
        // No outcome comes back (the job is not in flight); live it goes behind the jobs queued,
        // its keyframe's among them.
        let sent = self.run_mut().and_then(|r| r.optimizer.as_mut()).map(|o| o.submit(Job::LateObservations(obs)).is_ok());
        if sent == Some(false) {
            self.optimizer_lost();
        }
    }

    /// Queues a fix; it is used when the IMU reaches its time. Bad fixes are counted and skipped.
    pub fn feed_gnss(&mut self, f: &GeodeticFix) {
        if !self.gate.admit(f, self.last_imu.map(|s| s.t), &mut self.anomalies) {
            return;
        }
        let with_earth_rate = self.with_earth_rate;
        let earth = self.earth.get_or_insert_with(|| EarthModel::new(LocalFrame::new(f.pos), with_earth_rate));
        let p_w = earth.frame.to_world(&f.pos);
        self.pending.push_back(GnssFix { t: f.t, p_w, std: f.std_ned });
    }

    /// Live: the oldest frame given to the front end (or waiting for it) and not back yet. A fix
    /// after it waits for it (up to `FIX_HOLD_S`), then goes in at its own time: its node first
    /// would leave the frame behind a later node, dropped (`frame_late`; 4 % of the EuRoC frames
    /// with 10 Hz fixes, measured).
    pub fn set_frame_out(&mut self, t: Option<f64>) {
        self.frame_out = t;
    }

    /// Live: a fix the IMU has gone past (held for a frame): the INS goes back to its time for its
    /// node, then on through the samples since. False when a node came after its time already.
    fn step_gnss_back(&mut self, fix: &GnssFix) -> bool {
        let Some(tail) = self.rewind_to(fix.t) else { return false };
        self.step_gnss(fix);
        self.replay_tail(&tail);
        true
    }

    /// Feeds one clean IMU sample; fixes that fall inside it split it.
    pub fn feed_imu(&mut self, s: &ImuSample) {
        self.feed(s, true);
    }

    /// Feeds the part of a sample up to an image time: no real-time output for it (the output stays
    /// at the IMU rate; the rest of the sample gives it).
    pub fn feed_imu_head(&mut self, s: &ImuSample) {
        self.feed(s, false);
    }

    /// The data's clock starts at `t` (the first IMU sample's start): the zero of `gnss.outages`.
    /// A replay says so before it hands over the fixes up to that sample, so that an outage from the
    /// start holds for them too (else the first fix, fed before any sample, placed the origin).
    pub fn clock_starts(&mut self, t: f64) {
        let first = *self.stats.first_imu_t.get_or_insert(t);
        self.gate.set_origin(first);
    }

    fn feed(&mut self, s: &ImuSample, output: bool) {
        self.clock_starts(s.t - s.dt);
        self.poll();
        let mut rest = *s;
        while let Some(fix) = self.pending.front().copied() {
            if fix.t > rest.t {
                break;
            }
            let held = self.frame_out.is_some_and(|tf| tf < fix.t - SAME_TIME_S) && rest.t - fix.t <= FIX_HOLD_S;
            if self.live && held && self.run().is_some() {
                break;
            }
            self.pending.pop_front();
            if fix.t <= rest.t - rest.dt {
                // Older than this interval: the IMU went past it already (held for a frame, or a
                // late message).
                let late = rest.t - rest.dt - fix.t;
                if late > SAME_TIME_S && self.live && self.run().is_some() && self.step_gnss_back(&fix) {
                    continue;
                }
                if late > SAME_TIME_S {
                    self.anomalies.record(AnomalyKind::GnssLate, || {
                        format!("GNSS fix at t={} arrived {late:.3} s after the IMU passed it; skipped", fix.t)
                    });
                    continue;
                }
            } else if fix.t < rest.t {
                let head = rest.head(fix.t);
                self.step_imu(&head);
                rest = rest.tail(fix.t);
            } else {
                self.step_imu(&rest);
                rest = ImuSample { dt: 0.0, dtheta: Vec3::zeros(), dvel: Vec3::zeros(), ..rest };
            }
            self.step_gnss(&fix);
        }
        if rest.dt > 0.0 {
            self.step_imu(&rest);
        }
        if let (Some(state), true) = (self.ins_state(), output) {
            self.events.push_back(NavEvent::State(state));
        }
    }

    fn step_imu(&mut self, s: &ImuSample) {
        let earth = self.earth.as_ref();
        match &mut self.phase {
            Phase::Initializing(init) => {
                init.feed_imu(s, earth);
                if let Some((res, e)) = init.take_vio_start() {
                    // Until the frame is known the Earth rate stays in the gyro bias (see
                    // `Initializer::vio_result`); with no origin yet, W's gravity is the one
                    // measured at rest (`Initializer::unplaced_earth`).
                    self.start(res, EarthModel { with_earth_rate: false, ..e });
                }
            }
            Phase::Running(r) => r.step(s),
        }
        self.last_imu = Some(*s);
        let due = self.run().map(|r| s.t - r.last_node_t >= self.node_max_interval).unwrap_or(false);
        if due {
            self.add_node_with(None, None);
        }
    }

    fn step_gnss(&mut self, fix: &GnssFix) {
        let Some(earth) = self.earth.clone() else { return };
        // The prediction the fix is checked against includes the last optimization.
        self.sync();
        let started = match &mut self.phase {
            Phase::Initializing(init) => Some(init.feed_gnss(fix, &earth)),
            Phase::Running(_) => None,
        };
        match started {
            Some(Some(res)) => return self.start(res, earth),
            Some(None) => return,
            None => {}
        }
        if self.run().map(|r| r.frame_fit.is_some()).unwrap_or(false) && !self.fit_frame(fix, &earth) {
            // Not in the frame the window navigates in yet: the fix is a pair of the fit only. (As
            // dormant nodes, the fixes at 10 Hz shrank the camera/IMU window to 1 s of track, and
            // the VIO diverged on V1_01 with fixes from the take-off.)
            return;
        }
        self.estimate_frame(fix, &earth);
        self.refit_frame(fix);
        let Some(s) = self.ins_state() else { return };
        let mut predicted = s.p_wb + s.q_wb * self.lever_b;
        if let Some(e) = self.run().and_then(|r| r.frame_est.as_ref()) {
            // The fix is in G, the INS still in W.
            predicted = crate::geometry::rot_z(e.x[0]) * predicted + Vec3::new(e.x[1], e.x[2], e.x[3]);
        }
        let d = (fix.p_w - predicted).norm();
        let inflation = self.gate.inflation(fix.t, d, fix.std.max(), &mut self.anomalies);
        self.add_node_with(Some((*fix, inflation)), None);
    }

    fn start(&mut self, res: InitResult, earth: EarthModel) {
        let Some(mut window) = batch_window(&res, &earth, self.noise, &self.window_cfg) else { return };
        window.gauge_when_unobserved = self.vio.is_some();
        let rep = window.optimize_with(BATCH_ITERATIONS);
        log::debug!(
            "init batch at t={:.2}: {} nodes, {} iterations, cost {:.1}, {} reweighted fixes; priors bg {:.1} deg/h ba {:.2} mg v {:.2} m/s att {:.3?} deg; yaw std {:.2?}",
            res.state.t,
            window.len(),
            rep.iterations,
            rep.final_cost,
            rep.reweighted,
            res.std_bg.to_degrees() * 3600.0,
            res.std_ba / 9.81e-3,
            res.std_v,
            res.std_att_w.map(f64::to_degrees),
            window.newest_yaw_std().map(f64::to_degrees)
        );
        if !rep.usable {
            return;
        }
        let mut heading_std = res.heading_std;
        if let (Some(criterion), Phase::Initializing(init)) = (res.batch_yaw_criterion, &mut self.phase) {
            // The batch's marginal yaw holds the IMU's drift that the alignment took as exact.
            let batch_std = window.newest_yaw_std().unwrap_or(f64::INFINITY);
            let newest = window.newest().map(|n| (n.t, n.nav().q_wb)).unwrap_or((res.state.t, res.state.q_wb));
            let revisited = init
                .last_batch()
                .and_then(|(t, q)| window.nodes().find(|n| crate::time::same_time(n.t, t)).map(|n| yaw_between(&q, &n.nav().q_wb)));
            match init.judge_heading((newest.0, newest.1, batch_std), revisited) {
                HeadingVerdict::Accepted => {}
                HeadingVerdict::AcceptedAfterWait(waited) => log::warn!(
                    "heading accepted at the batch's yaw std {:.2} deg after {waited:.0} s without reaching {:.2} deg",
                    batch_std.to_degrees(),
                    criterion.to_degrees()
                ),
                HeadingVerdict::Rejected => {
                    self.anomalies.record(AnomalyKind::HeadingRejected, || {
                        format!(
                            "t={:.2}: alignment yaw std {:.2} deg, the batch's {:.2} deg; waiting for more track",
                            res.state.t,
                            res.heading_std.to_degrees(),
                            batch_std.to_degrees()
                        )
                    });
                    return;
                }
            }
            heading_std = batch_std;
        }
        self.stats.gnss_used += window.nodes().filter(|n| n.gnss.is_some()).count();
        self.events.extend(window.trim().into_iter().map(NavEvent::Final));
        window.visual = self.visual.as_ref().map(|v| VisualMap::new(v.map.clone(), &v.extrinsic, v.td_s));
        // vins: GNSS a little longer than the initialization.
        if let Some(s) = self.gnss_after_init {
            self.gate.use_until(res.state.t + s);
        }
        let newest = window.newest().map(|n| n.nav()).unwrap_or(res.state);
        let pre = Preintegration::at_node(&newest, &earth, self.noise, self.last_imu);
        let mut ins = Ins::new(earth, newest);
        ins.prev = self.last_imu;
        let camera = window.visual.as_ref().map(|v| (v.extrinsic(), v.td));
        let holds = Anchor { visual: false, gnss: window.newest().map(|n| n.gnss.is_some()).unwrap_or(false) };
        let optimizer = match OptimizerThread::spawn(Optimizer::new(window).with_dropouts(self.dropout.clone(), self.noise, self.live)) {
            Ok(o) => Some(o),
            Err(e) => {
                self.anomalies.record(AnomalyKind::OptimizerStopped, || format!("{e}; the INS goes on without the window"));
                None
            }
        };
        self.phase = Phase::Running(Box::new(Running {
            ins,
            optimizer,
            anchor: newest,
            holds,
            pre,
            since_node: Vec::new(),
            prev_at_node: self.last_imu,
            past: VecDeque::new(),
            last_node_t: newest.t,
            camera,
            frame_fit: self.vio.map(|_| FrameFit::default()),
            frame_est: None,
            refit: None,
        }));
        self.stats.init_done_t = Some(res.state.t);
        self.stats.init_method = Some(res.method);
        // Started without GNSS: the heading's std is the frame transform's, once it is fixed.
        self.stats.init_heading_std = heading_std.is_finite().then_some(heading_std);
        log::info!(
            "initialized at t={:.3} by {}, yaw std {:.2} deg, over {} nodes",
            res.state.t,
            res.method,
            heading_std.to_degrees(),
            res.nodes.len()
        );
    }

    /// Started without GNSS: pairs the fix with the INS antenna position in W and fits the 4-DoF
    /// transform into the world (`align_4dof`, weighted by the fixes' std alone: the camera and IMU
    /// track over the seconds of the fit drifts far less than the fixes' noise). `criterion`: once its
    /// yaw std is below `FRAME_ESTIMATE_STD_DEG` over enough track, the transform becomes a variable
    /// of the window (`estimate_frame` fixes it). Seed 002's baselines (`svd_once`, `svd_always`):
    /// once the fixes are further apart than their noise, everything moves into the world frame and
    /// the Earth rate comes off the gyro bias. True when the fix can then enter the window.
    fn fit_frame(&mut self, fix: &GnssFix, earth: &EarthModel) -> bool {
        let Some((_, min_track)) = self.vio else { return true };
        let lever_b = self.lever_b;
        let noise = self.noise;
        let Some(r) = self.run_mut() else { return false };
        let s = r.ins.state;
        let Some(fit) = r.frame_fit.as_mut() else { return true };
        fit.pairs.push((0.0, s.p_wb + s.q_wb * lever_b, fix.p_w, fix.std.amax()));
        let pairs = fit.pairs.clone();
        let Some(al) = super::initialization::align_4dof(&pairs, &noise) else { return false };
        let (track, t) = (al.track_m, al.t);
        // The yaw std holds only if the track is as rigid as the fit assumes: the residuals must be
        // the fixes' noise. They are not while the camera has not yet settled the scale and the
        // track (a take-off with fixes from its first second: fixed 68 deg off at a claimed 0.98
        // deg, V1_01 seed 1); then the older half of the pairs goes.
        let consistent = al.chi2_per_dof <= FRAME_FIT_CHI2_PER_DOF;
        let criterion_mode = self.frame_init == FrameInit::Criterion;
        let estimate = consistent && criterion_mode && al.std_yaw <= FRAME_ESTIMATE_STD_DEG.to_radians() && track >= min_track;
        // Seed 002's baselines: fixes further apart than their noise.
        let fixed = consistent && !criterion_mode && track >= 3.0 * pairs.iter().map(|p| p.3).fold(0.0, f64::max);
        let stage = if fixed { FrameStage::Fixed } else { FrameStage::Fitting };
        self.events.push_back(NavEvent::FrameTransform { t: fix.t, yaw: al.yaw, t_gw: t, yaw_std: al.std_yaw, fixes: pairs.len(), stage });
        if estimate {
            log::info!(
                "frame transform estimated in the window from t={:.2}: yaw {:.2} deg (closed-form std {:.2} deg) over {} fixes and {track:.1} m",
                fix.t,
                al.yaw.to_degrees(),
                al.std_yaw.to_degrees(),
                pairs.len()
            );
            let x = [al.yaw, t.x, t.y, t.z];
            let Some(r) = self.run_mut() else { return false };
            r.frame_fit = None;
            r.frame_est = Some(FrameEstimate { x, yaw_std: None, fixes: 0 });
            return self.submit(Job::EstimateFrame(x, Box::new(al.info)));
        }
        if !consistent && pairs.len() >= 10 {
            log::debug!(
                "frame fit at t={:.2}: residuals {:.1}x the fixes' noise over {} pairs; the older half goes",
                fix.t,
                al.chi2_per_dof.sqrt(),
                pairs.len()
            );
            if let Some(fit) = self.run_mut().and_then(|r| r.frame_fit.as_mut()) {
                fit.pairs.drain(..pairs.len() / 2);
            }
        }
        if !fixed {
            return false;
        }
        log::info!(
            "frame transform fixed at t={:.2}: yaw {:.2} deg (std {:.2} deg) over {} fixes and {track:.1} m; the estimate moves into the GNSS frame",
            fix.t,
            al.yaw.to_degrees(),
            al.std_yaw.to_degrees(),
            pairs.len()
        );
        self.enter_world(&pairs, al.yaw, al.t, al.std_yaw, earth)
    }

    /// While the window estimates the transform: once its yaw std after a solve with a fix is below
    /// the criterion (eq. 11 with the window's information), the transform is fixed there and the
    /// estimate moves into the GNSS frame; the fix then enters as any other.
    fn estimate_frame(&mut self, fix: &GnssFix, earth: &EarthModel) {
        let Some((criterion, _)) = self.vio else { return };
        let Some(e) = self.run_mut().and_then(|r| r.frame_est.as_mut()) else { return };
        e.fixes += 1;
        let met = e.yaw_std.is_some_and(|s| s <= criterion);
        if met {
            // The outcomes still due move the transform a little further: fixed where they leave it.
            self.settle();
        }
        let Some(e) = self.run().and_then(|r| r.frame_est.as_ref()) else { return };
        let (x, std, fixes) = (e.x, e.yaw_std.unwrap_or(f64::NAN), e.fixes);
        let (yaw, t) = (x[0], Vec3::new(x[1], x[2], x[3]));
        let stage = if met { FrameStage::Fixed } else { FrameStage::Estimating };
        self.events.push_back(NavEvent::FrameTransform { t: fix.t, yaw, t_gw: t, yaw_std: std, fixes, stage });
        if met {
            log::info!(
                "frame transform fixed at t={:.2}: yaw {:.2} deg (the window's std {:.2} deg) after {fixes} fixes through it; the estimate moves into the GNSS frame",
                fix.t,
                yaw.to_degrees(),
                std.to_degrees()
            );
            self.enter_world(&[], yaw, t, std, earth);
        }
    }

    /// Everything moves into the world frame by the transform (`yaw`, `t`), the Earth rate leaves the
    /// gyro biases; whether the move went to the optimizer. `pairs`: the fixes paired with the INS
    /// for `FrameInit::SvdAlways`'s fits after it.
    fn enter_world(&mut self, pairs: &[(f64, Vec3, Vec3, f64)], yaw: f64, t: Vec3, yaw_std: f64, earth: &EarthModel) -> bool {
        self.settle();
        let rz = crate::geometry::rot_z(yaw);
        let always = self.frame_init == FrameInit::SvdAlways;
        let Some(r) = self.run_mut() else { return false };
        let w_ie = earth.earth_rate();
        // W's gravity was measured at rest when it had no origin: the world's normal gravity
        // replaces it (zero when W had the world's origin).
        let dg = super::world_move::gravity_change(&r.ins.earth, earth);
        r.frame_fit = None;
        r.frame_est = None;
        r.refit = always.then(|| FrameFit { pairs: pairs.iter().map(|p| (p.0, rz * p.1 + t, p.2, p.3)).collect() });
        r.ins.earth = earth.clone();
        r.pre.w_ie = w_ie;
        r.pre.g_w += dg;
        // The anchor's move; the optimized node comes back with the outcome and the INS re-propagates.
        let change = super::world_move::WorldChange { r: rz, t, w_ie, dg };
        r.anchor = change.nav(&r.anchor);
        r.ins.state = change.nav(&r.ins.state);
        self.stats.init_heading_std = Some(yaw_std);
        self.submit(Job::MoveWorld(change))
    }

    /// A start without GNSS whose transform never reached the criterion (GNSS for too short a track,
    /// then gone): the history, solved at the end, is moved into the world frame by the best fit
    /// there is, if its residuals are the fixes' noise (`trajectory.tum` stays as published, in the
    /// start frame). Counted.
    fn enter_world_at_end(&mut self) {
        let Some(earth) = self.earth.clone() else { return };
        if let Some(e) = self.run().and_then(|r| r.frame_est.as_ref()) {
            // Still a variable of the window: its last estimate, with the std it has.
            let (x, std, fixes) = (e.x, e.yaw_std.unwrap_or(f64::NAN), e.fixes);
            self.anomalies.record(AnomalyKind::FrameNotFixed, || {
                format!(
                    "the frame transform never reached its criterion: history.tum moved into the world by the window's estimate, yaw std {:.2} deg after {fixes} fixes",
                    std.to_degrees()
                )
            });
            let (t_now, t_gw) = (self.ins_state().map(|s| s.t).unwrap_or(f64::NAN), Vec3::new(x[1], x[2], x[3]));
            self.events.push_back(NavEvent::FrameTransform { t: t_now, yaw: x[0], t_gw, yaw_std: std, fixes, stage: FrameStage::Fixed });
            self.enter_world(&[], x[0], t_gw, std, &earth);
            self.settle();
            return;
        }
        let Some(pairs) = self.run().and_then(|r| r.frame_fit.as_ref()).map(|f| f.pairs.clone()) else { return };
        let Some(al) = super::initialization::align_4dof(&pairs, &self.noise).filter(|al| al.chi2_per_dof <= FRAME_FIT_CHI2_PER_DOF) else {
            return;
        };
        self.anomalies.record(AnomalyKind::FrameNotFixed, || {
            format!(
                "the frame transform never reached its criterion: history.tum moved into the world by the last fit, yaw std {:.2} deg over {} fixes and {:.1} m",
                al.std_yaw.to_degrees(),
                pairs.len(),
                al.track_m
            )
        });
        let t = self.ins_state().map(|s| s.t).unwrap_or(f64::NAN);
        self.events.push_back(NavEvent::FrameTransform {
            t,
            yaw: al.yaw,
            t_gw: al.t,
            yaw_std: al.std_yaw,
            fixes: pairs.len(),
            stage: FrameStage::Fixed,
        });
        self.enter_world(&pairs, al.yaw, al.t, al.std_yaw, &earth);
        self.settle();
    }

    /// `FrameInit::SvdAlways`: the transform fitted again over every fix so far, and the whole
    /// estimate moved by the change before the fix enters.
    fn refit_frame(&mut self, fix: &GnssFix) {
        if self.run().is_some_and(|r| r.refit.is_some()) {
            self.settle();
        }
        let (lever_b, noise) = (self.lever_b, self.noise);
        let Some(r) = self.run_mut() else { return };
        let s = r.ins.state;
        let Some(fit) = r.refit.as_mut() else { return };
        fit.pairs.push((0.0, s.p_wb + s.q_wb * lever_b, fix.p_w, fix.std.amax()));
        let Some(al) = super::initialization::align_4dof(&fit.pairs, &noise) else { return };
        let (rz, t) = (crate::geometry::rot_z(al.yaw), al.t);
        for p in fit.pairs.iter_mut() {
            p.1 = rz * p.1 + t;
        }
        let change = super::world_move::WorldChange::rigid(rz, t);
        r.anchor = change.nav(&r.anchor);
        r.ins.state = change.nav(&r.ins.state);
        self.submit(Job::CorrectDrift { r: rz, t });
    }

    /// A node now, with a fix (and the std inflation it enters with) and/or a keyframe, handed to the
    /// optimizer (live, the INS goes on from its predicted state until the outcome is in).
    /// Whether the job went to the optimizer.
    fn add_node_with(&mut self, gnss: Option<(GnssFix, f64)>, visual: Option<VisualInput>) -> bool {
        self.sync();
        let (noise, lever_b, live) = (self.noise, self.lever_b, self.live);
        let Some(r) = self.run_mut() else { return false };
        // The node's preintegration in the Earth model the INS navigates in: in a start without
        // GNSS that has no Earth rate until the frame is known (the gyro bias holds it), and the
        // world's would take it off twice.
        let earth = r.ins.earth.clone();
        match place_node(r.pre.dt, r.holds, gnss.is_some(), visual.is_some()) {
            NodePlace::AttachNewest => {
                r.holds.visual |= visual.is_some();
                r.holds.gnss |= gnss.is_some();
                return self.submit(Job::Attach { gnss, visual });
            }
            NodePlace::FixJoinsKeyframe => {
                // Moved back by the antenna's motion since the keyframe (the INS's, over at most
                // FIX_JOIN_S).
                let Some((fix, inflation)) = gnss else { return false };
                let (now, node) = (r.ins.state, r.anchor);
                let moved = (now.p_wb + now.q_wb * lever_b) - (node.p_wb + node.q_wb * lever_b);
                let at_node = GnssFix { t: node.t, p_w: fix.p_w - moved, std: fix.std };
                r.holds.gnss = true;
                return self.submit(Job::Attach { gnss: Some((at_node, inflation)), visual: None });
            }
            NodePlace::NewNode => {}
        }
        let state = r.ins.state;
        let pre = std::mem::replace(&mut r.pre, Preintegration::at_node(&state, &earth, noise, r.ins.prev));
        r.anchor = state;
        r.holds = Anchor { visual: visual.is_some(), gnss: gnss.is_some() };
        let samples = std::mem::take(&mut r.since_node);
        if live {
            r.past.push_back(Segment { t0: r.last_node_t, prev: r.prev_at_node, samples });
            while r.past.len() > PAST_SEGMENTS {
                r.past.pop_front();
            }
        }
        r.prev_at_node = r.ins.prev;
        r.last_node_t = state.t;
        self.submit(Job::Node { state, pre: Box::new(pre), gnss, visual })
    }

    /// Sends a job to the optimizer (a replay: after the one in flight is applied, one at a time;
    /// live: queued behind it); whether it went.
    fn submit(&mut self, job: Job) -> bool {
        self.sync();
        if self.live && self.optimizer_backlog() >= MAX_BACKLOG {
            // Far behind for long (the camera's frames are dropped before this, `FRAME_BACKLOG`):
            // the queue stays bounded, and the output pauses for one solve, counted.
            let n = self.optimizer_backlog();
            self.anomalies
                .record(AnomalyKind::OptimizerBehind, || format!("{n} jobs queued for the window optimizer; the INS waited for one"));
            self.wait_one();
        }
        let live = self.live;
        let Some(opt) = self.run_mut().and_then(|r| r.optimizer.as_mut()) else { return false };
        let sent = if live { opt.submit(job) } else { opt.send(job) }.is_ok();
        if !sent {
            self.optimizer_lost();
        }
        if !live {
            // A replay waits for each optimization: every outcome is applied at the node that caused
            // it, so the real-time output and the next image's time offset and prior are the same on
            // every run (the front end still works on the next image meanwhile).
            self.sync();
        }
        sent
    }

    /// Applies the outcomes that are due: a replay waits for the one in flight; live, those ready
    /// now (the INS thread never waits for the optimizer, `submit` aside).
    fn sync(&mut self) {
        if self.live {
            self.poll();
        } else {
            self.wait_one();
        }
    }

    /// Applies the outcome of the job in flight, waiting for it; whether there was one.
    fn wait_one(&mut self) -> bool {
        let Some(opt) = self.run_mut().and_then(|r| r.optimizer.as_mut()) else { return false };
        match opt.wait() {
            Ok(Some(o)) => {
                self.apply(o);
                true
            }
            Ok(None) => false,
            Err(_) => {
                self.optimizer_lost();
                false
            }
        }
    }

    /// Every outcome still due, waited for: before the whole estimate moves (into the GNSS frame,
    /// by a drift correction) and at the end, so that no outcome from before the move comes after
    /// it. Live, the output pauses for that long (once per run, at the frame transform's fix).
    fn settle(&mut self) {
        while self.wait_one() {}
    }

    /// Live: applies the outcomes that are ready.
    fn poll(&mut self) {
        if !self.live {
            return;
        }
        loop {
            let Some(opt) = self.run_mut().and_then(|r| r.optimizer.as_mut()) else { return };
            match opt.poll() {
                Ok(Some(o)) => self.apply(o),
                Ok(None) => return,
                Err(_) => return self.optimizer_lost(),
            }
        }
    }

    /// Jobs handed to the optimizer that have not answered (live; 0 in a replay between calls).
    pub fn optimizer_backlog(&self) -> usize {
        self.run().and_then(|r| r.optimizer.as_ref()).map(OptimizerThread::backlog).unwrap_or(0)
    }

    fn optimizer_lost(&mut self) {
        let Some(r) = self.run_mut() else { return };
        let why =
            r.optimizer.take().and_then(|mut o| o.join().err()).map(|e| e.to_string()).unwrap_or_else(|| OptimizerStopped.to_string());
        self.anomalies.record(AnomalyKind::OptimizerStopped, || format!("{why}; the INS goes on without the window"));
    }

    /// An optimization's outcome: the final nodes and the front end's verdicts are kept, and the INS
    /// restarts from the optimized node, re-propagated through the samples buffered since.
    fn apply(&mut self, o: Outcome) {
        self.events.extend(o.finished.into_iter().map(NavEvent::Final));
        self.stats.fgo_ms.extend(o.fgo_ms);
        if o.unusable {
            self.anomalies
                .record(AnomalyKind::FgoUnusable, || "the window optimization returned an unusable solution; INS continues".into());
        }
        self.stats.gnss_used += o.gnss_used;
        let d = &mut self.stats.dropouts;
        if let Some(m) = o.aligned_m {
            d.aligned += 1;
            d.largest_alignment_m = d.largest_alignment_m.max(m);
        }
        if let Some((nodes, m)) = o.full_solve {
            log::info!("full-graph solve after a dropout taken: {nodes} nodes, the window moved {m:.3} m");
            d.full_solves += 1;
            d.largest_solve_move_m = d.largest_solve_move_m.max(m);
        }
        for (a, b) in &o.imu_factors_left_out {
            self.anomalies.record(AnomalyKind::ImuFactorLeftOut, || {
                format!("the IMU factor between window nodes {a} and {b} has a covariance that is not positive definite; left out")
            });
        }
        // The front end hears after each frame: the landmarks that frame's optimization culled, those
        // marginalized since the previous frame, the refined positions.
        self.retired_since_frame.extend(o.feedback.retired);
        if o.frame {
            self.feedback.removed.extend(o.feedback.removed);
            self.feedback.retired.append(&mut self.retired_since_frame);
            self.feedback.points = o.feedback.points;
        }
        self.stats.landmarks_per_keyframe.extend(o.landmarks_in_keyframe);
        self.stats.reprojection_std_px.extend(o.reprojection_std_px);
        self.events.extend(o.calibration.map(|(t, extrinsic, td, stereo)| NavEvent::Calibration { t, extrinsic, td, stereo }));
        self.events.extend(o.map_points.into_iter().map(|(id, p_w)| NavEvent::MapPoint { id, p_w }));
        // In the start frame W of a start without GNSS the estimate has no world yaw to compare.
        let in_start_frame = self.run().is_some_and(|r| r.frame_fit.is_some() || r.frame_est.is_some());
        self.events.extend(o.marginal.filter(|_| !in_start_frame).map(NavEvent::Marginal));
        let noise = self.noise;
        let Some(r) = self.run_mut() else { return };
        r.camera = o.camera;
        if let (Some(e), Some((x, std))) = (r.frame_est.as_mut(), o.frame_gw) {
            e.x = x;
            if std.is_some() {
                e.yaw_std = std;
            }
        }
        if let Some(a) = o.anchor.filter(|a| (a.t - r.last_node_t).abs() <= SAME_TIME_S) {
            if o.new_anchor {
                // The next node's preintegration starts at the optimized biases of a new node (it
                // goes on from the old ones after an observation frame or an attached fix: the
                // factor corrects for the bias change to first order).
                let mut pre = Preintegration::at_node(&a, &r.ins.earth, noise, r.prev_at_node);
                for s in &r.since_node {
                    pre.add(s);
                }
                r.pre = pre;
            }
            r.anchor = a;
        }
        // (Live, a keyframe node may have come since the observation frame: the INS's
        // preintegration starts there now, and the joined one is not its.)
        if let Some(mut pre) = o.joined_pre.filter(|p| same_time(p.t0, r.pre.t0)) {
            let t_obs = pre.t1();
            for s in r.since_node.iter().filter(|s| s.t > t_obs + SAME_TIME_S) {
                pre.add(s);
            }
            r.pre = pre;
        }
        if let Some(start) = o.state {
            // Live, the nodes queued behind this outcome were handed over at the INS's states
            // before it: they start from the corrected ones.
            let mut states = Vec::new();
            let queued = r.optimizer.as_ref().is_some_and(|o| o.queued() > 0);
            match repropagate(r, &start, |s| {
                if queued {
                    states.push(*s)
                }
            }) {
                Some((state, newest)) => {
                    r.ins.state = state;
                    if let Some(a) = newest {
                        r.anchor = a;
                    }
                    if let Some(opt) = r.optimizer.as_mut() {
                        for q in opt.queued_states_mut() {
                            if let Some(s) = states.iter().find(|s| same_time(s.t, q.t)) {
                                *q = *s;
                            }
                        }
                    }
                }
                None => log::debug!("the outcome for the node at t={:.3} came after its samples were dropped; not used", start.t),
            }
        }
    }

    /// Ends the run: the nodes still in the window are final now.
    pub fn finish(&mut self) {
        self.settle();
        self.enter_world_at_end();
        let Some(mut opt) = self.run_mut().and_then(|r| r.optimizer.take()) else { return };
        if let Ok(Some(o)) = opt.finish() {
            self.events.extend(o.finished.into_iter().map(NavEvent::Final));
            self.events.extend(o.map_points.into_iter().map(|(id, p_w)| NavEvent::MapPoint { id, p_w }));
            if let Some(h) = o.history {
                let r = &h.report;
                log::info!(
                    "history: {} nodes ({:.1} MB) optimized in {} iterations, {:.2} s{}",
                    r.nodes,
                    h.heap_bytes as f64 / 1e6,
                    r.iterations,
                    r.solver_s,
                    if r.usable { "" } else { ", unusable: history.tum keeps the live estimates" }
                );
                self.stats.history = Some(super::output::HistoryStats {
                    nodes: r.nodes,
                    iterations: r.iterations,
                    solve_s: r.solver_s,
                    usable: r.usable,
                    reweighted_fixes: r.reweighted,
                    heap_mb: h.heap_bytes as f64 / 1e6,
                });
                self.events.push_back(NavEvent::History(h.states));
            }
        }
        if let Err(e) = opt.join() {
            self.anomalies.record(AnomalyKind::OptimizerStopped, || e.to_string());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geo::Geodetic;
    use crate::geometry::Quat;

    const DT: f64 = 0.005;

    /// A body moving north at 1 m/s, level, the accelerometer holding it against gravity.
    fn moving(t: f64) -> NavState {
        NavState {
            t,
            p_wb: Vec3::new(t, 0.0, 0.0),
            q_wb: Quat::identity(),
            v_wb: Vec3::new(1.0, 0.0, 0.0),
            bg: Vec3::zeros(),
            ba: Vec3::zeros(),
        }
    }

    /// Samples over (t0, t1] of that motion.
    fn samples(earth: &EarthModel, t0: f64, t1: f64) -> Vec<ImuSample> {
        let g = earth.gravity(&Vec3::zeros());
        let n = ((t1 - t0) / DT).round() as usize;
        (1..=n).map(|k| ImuSample { t: t0 + k as f64 * DT, dt: DT, dtheta: Vec3::zeros(), dvel: -g * DT, gap: 0.0 }).collect()
    }

    /// Nodes at 0, 0.1, 0.2, 0.3 s; the INS at 0.4 s; live segments between the nodes.
    fn running() -> Running {
        let earth = EarthModel::new(LocalFrame::new(Geodetic::from_degrees(30.0, 114.0, 20.0)), false);
        let noise = ImuErrorModel { arw: 1e-3, vrw: 1e-3, gb_rw: 1e-6, ab_rw: 1e-5, gb_std: 1e-5, ab_std: 1e-3 };
        let node_ts = [0.0, 0.1, 0.2, 0.3];
        let past = node_ts.windows(2).map(|w| Segment { t0: w[0], prev: None, samples: samples(&earth, w[0], w[1]) }).collect();
        let since_node = samples(&earth, 0.3, 0.4);
        let anchor = moving(0.3);
        Running {
            ins: Ins::new(earth.clone(), moving(0.4)),
            optimizer: None,
            anchor,
            holds: Anchor { visual: true, gnss: false },
            pre: Preintegration::at_node(&anchor, &earth, noise, None),
            since_node,
            prev_at_node: None,
            past,
            last_node_t: 0.3,
            camera: None,
            frame_fit: None,
            frame_est: None,
            refit: None,
        }
    }

    #[test]
    fn a_late_outcome_restarts_the_ins_through_the_kept_segments() {
        let r = running();
        // The newest node's own outcome: through the samples since it alone.
        let shifted = |t: f64| NavState { p_wb: moving(t).p_wb + Vec3::new(0.0, 0.5, 0.0), ..moving(t) };
        let (now, newest) = repropagate(&r, &shifted(0.3), |_| {}).expect("the newest node");
        assert!(newest.is_none());
        assert!((now.p_wb - shifted(0.4).p_wb).norm() < 1e-6, "{:?}", now.p_wb);
        // An outcome two nodes back (its job was queued live): the correction reaches the INS now
        // and the newest node, which the next rewind starts from.
        let (now, newest) = repropagate(&r, &shifted(0.1), |_| {}).expect("a kept node");
        assert!((now.p_wb - shifted(0.4).p_wb).norm() < 1e-6, "{:?}", now.p_wb);
        let newest = newest.expect("the newest node's state on the way");
        assert!((newest.t - 0.3).abs() < 1e-9 && (newest.p_wb - shifted(0.3).p_wb).norm() < 1e-6, "{newest:?}");
        // Inside a segment (an observation frame's time).
        let (now, _) = repropagate(&r, &shifted(0.15), |_| {}).expect("inside a kept segment");
        assert!((now.p_wb - shifted(0.4).p_wb).norm() < 1e-6, "{:?}", now.p_wb);
        // Older than every kept segment: not used.
        assert!(repropagate(&r, &shifted(-0.1), |_| {}).is_none());
    }
}
