//! The INS-centric driver (seed section II): the INS consumes every IMU sample and gives the real-time
//! output; GNSS fixes (queued, never overwritten) become window nodes at their own epochs by splitting
//! the IMU interval they fall in; every node goes to the sliding-window optimization on its own
//! thread (`optimizer`), whose optimized node is fed back to the INS, re-propagated through the IMU
//! samples buffered since that node. One node is in flight at a time: a node due while the previous
//! one is still being optimized waits for it, so each node enters the window after its predecessor
//! was optimized. Live, the INS goes on meanwhile and applies the outcome when it comes; a replay
//! waits for each outcome at the node that caused it, so its files are the same on every run.
use super::factors::FeatureObs;
use super::factors::LinearPrior;
use super::gnss_outliers::GnssTest;
use super::initialization::{InitResult, Initializer};
use super::optimizer::{Job, Optimizer, OptimizerThread, Outcome, VisualInput};
use super::state::{GnssFix, Key, Node, VisualFrame};
use super::visual_map::{VisualConfig, VisualMap};
use super::window::{SlidingWindow, WindowConfig};
use crate::anomaly::Anomalies;
use crate::config::Config;
use crate::frontend::{Extrinsic, FrameKind, FrameOutput, Observation};
use crate::geo::{Geodetic, LocalFrame};
use crate::geometry::Vec3;
use crate::imu::ins::{EarthModel, Ins, NavState};
use crate::imu::{ImuErrorModel, ImuSample, Preintegration};
use crate::solver::BlockKind;
use nalgebra::{DMatrix, DVector};
use std::collections::{BTreeSet, VecDeque};

/// Nodes closer in time than this are the same epoch (s).
const SAME_TIME_S: f64 = 1e-6;

/// A fix this soon after a keyframe joins the keyframe's node, moved back by the antenna's motion
/// over the gap as the INS has it (s). A 10 Hz receiver and a 20 Hz camera otherwise give pairs of
/// nodes a fraction of a millisecond apart whenever the estimated time offset is not exactly zero,
/// which fill the window twice as fast and push the keyframes, and the landmarks anchored in them,
/// out of it (`euroc`: a longer window was then worse, not better).
const FIX_JOIN_S: f64 = 0.010;

/// A frame this soon after a node joins it, its features moved back to the node's time through their
/// velocities (s). Those are measured between frames, so the gap must stay short: joining frames
/// 5 ms after the fixes (`robot`'s time offset) made `robot` worse on every seed tried.
const FRAME_JOIN_S: f64 = 0.001;

/// Solver iterations for the initialization's batch (it starts further from the optimum).
const BATCH_ITERATIONS: usize = 30;

/// A GNSS-RTK fix as received: geodetic position and std along north, east, down (m).
#[derive(Clone, Copy, Debug)]
pub struct GeodeticFix {
    pub t: f64,
    pub pos: Geodetic,
    pub std_ned: Vec3,
}

/// The INS side of a running estimator. The window itself is on the optimizer thread; here is what
/// the INS knows of its newest node (the anchor of the next preintegration).
struct Running {
    ins: Ins,
    /// None once the optimizer thread failed (the INS goes on alone, counted).
    optimizer: Option<OptimizerThread>,
    in_flight: bool,
    /// The newest node: its state (the optimized one once its outcome is in), whether it has a frame.
    anchor: NavState,
    anchor_visual: bool,
    anchor_gnss: bool,
    pre: Preintegration,
    since_node: Vec<ImuSample>,
    /// The IMU sample that ended at the newest node (for the coning terms of the re-propagation).
    prev_at_node: Option<ImuSample>,
    last_node_t: f64,
    /// The camera extrinsic and time offset as last estimated (None while vision waits).
    camera: Option<(Extrinsic, f64)>,
}

pub struct Navigator {
    noise: ImuErrorModel,
    with_earth_rate: bool,
    lever_b: Vec3,
    window_cfg: WindowConfig,
    node_max_interval: f64,
    gnss_threshold: f64,
    jump_threshold: f64,
    jump_window_s: f64,
    /// The last fix that agreed with the INS prediction.
    last_consistent_fix_t: Option<f64>,
    gnss_until: Option<f64>,
    earth: Option<EarthModel>,
    pending: VecDeque<GnssFix>,
    last_fix_t: Option<f64>,
    last_imu: Option<ImuSample>,
    init: Initializer,
    run: Option<Running>,
    /// Filled as the data goes; drained by the caller.
    pub realtime: Vec<NavState>,
    pub finished: Vec<Node>,
    pub fgo_ms: Vec<f64>,
    pub anomalies: Anomalies,
    pub gnss_used: usize,
    pub first_imu_t: Option<f64>,
    pub init_done_t: Option<f64>,
    pub init_method: Option<&'static str>,
    /// Landmarks with an observation in each keyframe, after its optimization.
    pub landmarks_per_keyframe: Vec<usize>,
    visual: Option<(VisualConfig, Extrinsic, f64)>,
    /// vins mode: GNSS is used this long after the initialization, then no more.
    gnss_after_init: Option<f64>,
    /// The window's verdicts since the front end last took them.
    feedback: FrameFeedback,
    /// Landmarks marginalized since the last frame's optimization (they go with its verdicts).
    retired_since_frame: BTreeSet<u64>,
    /// Frames given since the front end last took the verdicts.
    frames_since_take: usize,
    /// Live (real time): outcomes are applied as soon as they are ready, not at the next node.
    live: bool,
    /// After each visual optimization: time, extrinsic, time offset (extrinsic.txt).
    pub calibration: Vec<(f64, Extrinsic, f64)>,
    /// Final positions of the landmarks that left the window (landmarks.txt).
    pub map_points: Vec<(u64, Vec3)>,
    /// The time offset the last frame's observations were taken with, when it entered the window as
    /// a keyframe: its late-detected features join it with the same.
    last_keyframe_td: Option<f64>,
}

/// What the window tells the front end after a frame: landmarks culled as outliers, landmarks
/// marginalized (their tracks go on under new ids), and the refined positions of the rest.
#[derive(Clone, Debug, Default)]
pub struct FrameFeedback {
    pub removed: BTreeSet<u64>,
    pub retired: BTreeSet<u64>,
    pub points: Vec<(u64, Vec3)>,
}

impl Navigator {
    pub fn new(cfg: &Config, anomalies: Anomalies) -> Self {
        let noise = cfg.imu_error_model();
        let lever_b = Vec3::from(cfg.antlever);
        let window_cfg = WindowConfig {
            size: cfg.optimize_windows_size,
            lever_arm: lever_b,
            iterations: cfg.optimize_num_iterations,
            gnss_test: GnssTest { chi2: cfg.gnss.chi2 },
        };
        let earth = cfg
            .origin
            .map(|o| EarthModel { frame: LocalFrame::new(Geodetic::from_degrees(o[0], o[1], o[2])), with_earth_rate: cfg.iswithearth });
        Self {
            noise,
            with_earth_rate: cfg.iswithearth,
            lever_b,
            window_cfg,
            node_max_interval: cfg.node_max_interval,
            gnss_threshold: cfg.gnssthreshold,
            jump_threshold: cfg.gnss.jump_threshold,
            jump_window_s: cfg.gnss.jump_window_s,
            last_consistent_fix_t: None,
            gnss_until: cfg.isusegnssoutage.then_some(cfg.gnssoutagetime),
            earth,
            pending: VecDeque::new(),
            last_fix_t: None,
            last_imu: None,
            init: Initializer::new(cfg.init.clone(), noise, lever_b),
            run: None,
            realtime: Vec::new(),
            finished: Vec::new(),
            fgo_ms: Vec::new(),
            anomalies,
            gnss_used: 0,
            first_imu_t: None,
            init_done_t: None,
            init_method: None,
            landmarks_per_keyframe: Vec::new(),
            visual: None,
            gnss_after_init: None,
            feedback: FrameFeedback::default(),
            retired_since_frame: BTreeSet::new(),
            frames_since_take: 0,
            live: false,
            calibration: Vec::new(),
            map_points: Vec::new(),
            last_keyframe_td: None,
        }
    }

    /// Turns on the visual part of the window (vins and gvins modes).
    pub fn enable_visual(&mut self, cfg: VisualConfig, ex: Extrinsic, td: f64) {
        self.visual = Some((cfg, ex, td));
    }

    /// vins mode: GNSS only for the initialization and `seconds` after it.
    pub fn gnss_only_for_init(&mut self, seconds: f64) {
        self.gnss_after_init = Some(seconds);
    }

    /// The INS state now (the front end's prior at an image time).
    pub fn ins_state(&self) -> Option<NavState> {
        self.run.as_ref().map(|r| r.ins.state)
    }

    /// Live input: the INS goes on while the window solves and applies each outcome as soon as it is
    /// ready (the default, for a deterministic replay, waits for it at the node that caused it).
    pub fn set_live(&mut self, live: bool) {
        self.live = live;
    }

    /// The camera extrinsic and time offset as currently estimated.
    pub fn camera_calibration(&self) -> Option<(Extrinsic, f64)> {
        self.run.as_ref()?.camera
    }

    /// The window's verdicts for the front end since it last took them.
    pub fn take_feedback(&mut self) -> Option<FrameFeedback> {
        self.frames_since_take = 0;
        let fb = std::mem::take(&mut self.feedback);
        (!fb.removed.is_empty() || !fb.retired.is_empty() || !fb.points.is_empty()).then_some(fb)
    }

    /// Whether feeding the IMU up to `t` would insert a node (a queued fix or a timeout node).
    pub fn node_due_by(&self, t: f64) -> bool {
        let Some(r) = self.run.as_ref() else { return self.pending.front().map(|f| f.t <= t).unwrap_or(false) };
        self.pending.front().map(|f| f.t <= t).unwrap_or(false) || t - r.last_node_t >= self.node_max_interval
    }

    /// Brings the INS back to `t` (after the newest node, before now) so that a node can be inserted
    /// there; returns the samples after `t` to replay, or None when `t` is not after the newest node.
    fn rewind_to(&mut self, t: f64) -> Option<Vec<ImuSample>> {
        let earth = self.earth.clone()?;
        let noise = self.noise;
        let r = self.run.as_mut()?;
        if t >= r.ins.state.t - SAME_TIME_S {
            return Some(Vec::new());
        }
        if t <= r.last_node_t + SAME_TIME_S {
            return None;
        }
        let (mut head, mut tail) = (Vec::new(), Vec::new());
        for s in &r.since_node {
            if s.t <= t + 1e-12 {
                head.push(*s);
            } else if s.t - s.dt < t {
                head.push(s.head(t));
                tail.push(s.tail(t));
            } else {
                tail.push(*s);
            }
        }
        let node = r.anchor;
        let mut pre = Preintegration::new(node.t, node.bg, node.ba, earth.gravity(&node.p_wb), earth.earth_rate(), noise, r.prev_at_node);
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
        let td = self.run.as_ref().and_then(|r| r.camera).map(|c| c.1);
        let Some(td) = td.filter(|_| out.kind != FrameKind::Tracking) else {
            self.no_new_points();
            return true;
        };
        let Some(r) = self.run.as_ref() else { return true };
        // The newest node is at the image time or just before it (a fix or a timeout node): the frame
        // joins it, whatever the IMU did since, its features taken at the node's time.
        let after_node = out.t - r.last_node_t;
        let near = after_node >= -SAME_TIME_S && after_node <= FRAME_JOIN_S && !r.anchor_visual;
        let keyframe = out.kind == FrameKind::Keyframe;
        // An observation frame joins only a fix's node (which stays when the frame leaves it); at
        // the very time of a timeout node it has nothing to add.
        let joins = near && (keyframe || r.anchor_gnss);
        if near && !joins && after_node <= SAME_TIME_S {
            self.no_new_points();
            return true;
        }
        let td_obs = if joins { td - after_node.max(0.0) } else { td };
        let frame = VisualFrame {
            keyframe,
            obs: out.observations.iter().map(|o| (o.id, FeatureObs { uv: o.uv, velocity: o.velocity, td: td_obs })).collect(),
        };
        let input = VisualInput { frame, landmarks: out.new_landmarks.clone() };
        if joins {
            if let Some(r) = self.run.as_mut() {
                r.anchor_visual = keyframe;
            }
            let sent = self.submit(Job::Attach { gnss: None, visual: Some(input) });
            self.last_keyframe_td = (keyframe && sent).then_some(td_obs);
            return true;
        }
        let Some(tail) = self.rewind_to(out.t) else { return false };
        if out.kind == FrameKind::Observation {
            // Not a node of the window for long: the INS keeps its preintegration uncut.
            let Some(r) = self.run.as_ref() else { return true };
            let job = Job::Node { state: r.ins.state, pre: r.pre.clone(), gnss: None, visual: Some(input) };
            self.submit(job);
        } else {
            let sent = self.add_node_with(None, Some(input));
            self.last_keyframe_td = (keyframe && sent).then_some(td_obs);
        }
        // Replay what the IMU gave after the frame's time.
        if let Some(r) = self.run.as_mut() {
            for s in &tail {
                r.ins.propagate(s);
                r.pre.add(s);
                r.since_node.push(*s);
            }
        }
        true
    }

    /// The corners the front end found in the last frame after its result (`LateDetection`): they
    /// join that frame's keyframe node, which they are first seen in, before any later frame's
    /// landmarks can be anchored there. Nothing when that frame did not become a keyframe node.
    pub fn add_late_observations(&mut self, obs: &[Observation]) {
        let Some(td) = self.last_keyframe_td.take() else { return };
        if obs.is_empty() {
            return;
        }
        let obs = obs.iter().map(|o| (o.id, FeatureObs { uv: o.uv, velocity: o.velocity, td })).collect();
        let sent = self.run.as_ref().and_then(|r| r.optimizer.as_ref()).map(|o| o.send(Job::LateObservations(obs)));
        if sent == Some(false) {
            self.optimizer_lost();
        }
    }

    pub fn frame(&self) -> Option<&LocalFrame> {
        self.earth.as_ref().map(|e| &e.frame)
    }

    pub fn initialized(&self) -> bool {
        self.run.is_some()
    }

    pub fn init_status(&self) -> &str {
        self.init.status()
    }

    /// Queues a fix; it is used when the IMU reaches its time. Bad fixes are counted and skipped.
    pub fn feed_gnss(&mut self, f: &GeodeticFix) {
        let vals = [f.t, f.pos.lat, f.pos.lon, f.pos.h, f.std_ned.x, f.std_ned.y, f.std_ned.z];
        if !vals.iter().all(|v| v.is_finite()) {
            self.anomalies.record("gnss_non_finite", || format!("GNSS fix at t={} has NaN/Inf; skipped", f.t));
            return;
        }
        if f.std_ned.min() <= 0.0 {
            self.anomalies.record("gnss_zero_std", || format!("GNSS fix at t={} has a zero std; skipped", f.t));
            return;
        }
        if f.std_ned.max() > self.gnss_threshold {
            self.anomalies.record("gnss_std_above_threshold", || {
                format!("GNSS fix at t={} has std {:.2} m > gnssthreshold {}; skipped", f.t, f.std_ned.max(), self.gnss_threshold)
            });
            return;
        }
        if let Some(imu_t) = self.last_imu.map(|s| s.t).filter(|t| f.t > t + crate::imu::sanitize::MAX_BRIDGE_S) {
            // Live, a fix thrown far ahead (a damaged stamp) would sit at the head of the queue and
            // make every later fix look like time going backwards.
            self.anomalies.record("gnss_time_jump", || {
                format!("GNSS fix at t={} is {:.1} s ahead of the IMU (a damaged stamp); skipped", f.t, f.t - imu_t)
            });
            return;
        }
        if let Some(last) = self.last_fix_t {
            if f.t <= last {
                self.anomalies.record("gnss_time_backwards", || format!("GNSS time {} is not after {}; skipped", f.t, last));
                return;
            }
        }
        if self.gnss_until.map(|u| f.t > u).unwrap_or(false) {
            return;
        }
        self.last_fix_t = Some(f.t);
        let earth = self.earth.get_or_insert_with(|| EarthModel { frame: LocalFrame::new(f.pos), with_earth_rate: self.with_earth_rate });
        let p_w = earth.frame.to_world(&f.pos);
        self.pending.push_back(GnssFix { t: f.t, p_w, std: f.std_ned });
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

    fn feed(&mut self, s: &ImuSample, output: bool) {
        self.first_imu_t.get_or_insert(s.t - s.dt);
        self.poll();
        let mut rest = *s;
        while let Some(fix) = self.pending.front().copied() {
            if fix.t > rest.t {
                break;
            }
            self.pending.pop_front();
            if fix.t <= rest.t - rest.dt {
                // Older than this interval: the IMU went past it already (a late message).
                let late = rest.t - rest.dt - fix.t;
                if late > 1e-6 {
                    self.anomalies
                        .record("gnss_late", || format!("GNSS fix at t={} arrived {late:.3} s after the IMU passed it; skipped", fix.t));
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
        if let (Some(r), true) = (&self.run, output) {
            self.realtime.push(r.ins.state);
        }
    }

    fn step_imu(&mut self, s: &ImuSample) {
        match self.run.as_mut() {
            None => self.init.feed_imu(s, self.earth.as_ref()),
            Some(r) => {
                r.ins.propagate(s);
                r.pre.add(s);
                r.since_node.push(*s);
            }
        }
        self.last_imu = Some(*s);
        let due = self.run.as_ref().map(|r| s.t - r.last_node_t >= self.node_max_interval).unwrap_or(false);
        if due {
            self.add_node_with(None, None);
        }
    }

    fn step_gnss(&mut self, fix: &GnssFix) {
        let Some(earth) = self.earth.clone() else { return };
        // The prediction the fix is checked against includes the last optimization.
        self.sync();
        if self.run.is_none() {
            if let Some(res) = self.init.feed_gnss(fix, &earth) {
                self.start(res, earth);
            }
            return;
        }
        let mut inflation = 1.0;
        if let Some(r) = &self.run {
            let s = r.ins.state;
            let predicted = s.p_wb + s.q_wb * self.lever_b;
            let d = (fix.p_w - predicted).norm();
            if d > self.jump_threshold && d > 10.0 * fix.std.max() {
                let recent = self.last_consistent_fix_t.map(|t| fix.t - t <= self.jump_window_s).unwrap_or(false);
                if recent {
                    // Enters at the chi-square threshold: too weak to drag the window along, and the
                    // test after the solve gives it its weight back if the estimate comes to agree.
                    inflation = d / (fix.std.max() * self.window_cfg.gnss_test.chi2.sqrt());
                    self.anomalies.record("gnss_jump", || {
                        format!("GNSS fix at t={} is {d:.1} m from the INS prediction (std {:.2} m); down-weighted", fix.t, fix.std.max())
                    });
                } else {
                    self.anomalies.record("gnss_jump_after_gap", || {
                        format!(
                            "GNSS fix at t={} is {d:.1} m from the INS prediction, {:.0} s after the last consistent fix; taken as it is",
                            fix.t,
                            self.last_consistent_fix_t.map(|t| fix.t - t).unwrap_or(f64::INFINITY)
                        )
                    });
                }
            }
        }
        if inflation == 1.0 {
            self.last_consistent_fix_t = Some(fix.t);
        }
        self.add_node_with(Some((*fix, inflation)), None);
    }

    fn new_preintegration(&self, earth: &EarthModel, node: &NavState) -> Preintegration {
        Preintegration::new(node.t, node.bg, node.ba, earth.gravity(&node.p_wb), earth.earth_rate(), self.noise, self.last_imu)
    }

    /// The initialization's GNSS/INS batch as a window: nodes at the start of the motion and at every
    /// fix since, joined by preintegrations of the samples between them (split at the fix times).
    fn batch_window(&self, res: &InitResult, earth: &EarthModel) -> Option<SlidingWindow> {
        let mut window = SlidingWindow::new(self.window_cfg.clone());
        let mut samples = res.samples.iter().peekable();
        let mut before: Option<ImuSample> = None;
        let mut prev_state: Option<NavState> = None;
        for (state, fix) in &res.nodes {
            let state = *state;
            let pre = prev_state.map(|p| {
                let mut pre = Preintegration::new(p.t, p.bg, p.ba, earth.gravity(&p.p_wb), earth.earth_rate(), self.noise, before);
                while let Some(s) = samples.next_if(|s| s.t <= state.t + 1e-9) {
                    if s.t > p.t + 1e-9 {
                        pre.add(s);
                        before = Some(*s);
                    }
                }
                pre
            });
            if pre.as_ref().map(|p| p.dt <= 0.0).unwrap_or(false) {
                continue;
            }
            window.push(&state, pre, *fix);
            prev_state = Some(state);
        }
        let first = window.nodes().next().cloned()?;
        let mut first_res = res.clone();
        first_res.state = first.nav();
        window.add_prior(initial_prior(&first_res, &first), vec![Key::Pose(first.id), Key::SpeedBias(first.id)]);
        Some(window)
    }

    fn start(&mut self, res: InitResult, earth: EarthModel) {
        let Some(mut window) = self.batch_window(&res, &earth) else { return };
        if !window.optimize_with(BATCH_ITERATIONS).usable {
            return;
        }
        self.gnss_used += window.nodes().filter(|n| n.gnss.is_some()).count();
        let done = window.trim();
        self.finished.extend(done);
        window.visual = self.visual.as_ref().map(|(c, ex, td)| VisualMap::new(c.clone(), ex, *td));
        // vins: GNSS a little longer than the initialization.
        if let Some(s) = self.gnss_after_init {
            self.gnss_until = Some(res.state.t + s);
        }
        let newest = window.newest().map(|n| n.nav()).unwrap_or(res.state);
        let pre = self.new_preintegration(&earth, &newest);
        let mut ins = Ins::new(earth, newest);
        ins.prev = self.last_imu;
        let camera = window.visual.as_ref().map(|v| (v.extrinsic(), v.td));
        let anchor_gnss = window.newest().map(|n| n.gnss.is_some()).unwrap_or(false);
        let optimizer = match OptimizerThread::spawn(Optimizer::new(window)) {
            Ok(o) => Some(o),
            Err(e) => {
                self.anomalies.record("optimizer_stopped", || format!("{e}; the INS goes on without the window"));
                None
            }
        };
        self.run = Some(Running {
            ins,
            optimizer,
            in_flight: false,
            anchor: newest,
            anchor_visual: false,
            anchor_gnss,
            pre,
            since_node: Vec::new(),
            prev_at_node: self.last_imu,
            last_node_t: newest.t,
            camera,
        });
        self.init_done_t = Some(res.state.t);
        self.init_method = Some(res.method);
        eprintln!("initialized at t={:.3} by {} over {} nodes", res.state.t, res.method, res.nodes.len());
    }

    /// A node now, with a fix (and the std inflation it enters with) and/or a keyframe, handed to the
    /// optimizer (live, the INS goes on from its predicted state until the outcome is in).
    /// Whether the job went to the optimizer.
    fn add_node_with(&mut self, gnss: Option<(GnssFix, f64)>, visual: Option<VisualInput>) -> bool {
        self.sync();
        let Some(earth) = self.earth.clone() else { return false };
        let noise = self.noise;
        let Some(r) = self.run.as_mut() else { return false };
        if r.pre.dt <= SAME_TIME_S {
            // Nothing to integrate since the newest node (a fix at the time a timeout node was just
            // inserted): the fix joins that node instead of being lost.
            r.anchor_visual |= visual.is_some();
            r.anchor_gnss |= gnss.is_some();
            return self.submit(Job::Attach { gnss, visual });
        }
        if let (Some((fix, inflation)), None, true) = (gnss, visual.as_ref(), r.pre.dt <= FIX_JOIN_S && r.anchor_visual && !r.anchor_gnss) {
            // A fix just after a keyframe: it joins the keyframe's node, moved back by the antenna's
            // motion since (the INS's, over at most FIX_JOIN_S).
            let (now, node) = (r.ins.state, r.anchor);
            let moved = (now.p_wb + now.q_wb * self.lever_b) - (node.p_wb + node.q_wb * self.lever_b);
            let at_node = GnssFix { t: node.t, p_w: fix.p_w - moved, std: fix.std };
            r.anchor_gnss = true;
            return self.submit(Job::Attach { gnss: Some((at_node, inflation)), visual: None });
        }
        let state = r.ins.state;
        let pre = std::mem::replace(
            &mut r.pre,
            Preintegration::new(state.t, state.bg, state.ba, earth.gravity(&state.p_wb), earth.earth_rate(), noise, r.ins.prev),
        );
        r.anchor = state;
        r.anchor_visual = visual.is_some();
        r.anchor_gnss = gnss.is_some();
        r.since_node.clear();
        r.prev_at_node = r.ins.prev;
        r.last_node_t = state.t;
        self.submit(Job::Node { state, pre, gnss, visual })
    }

    /// Sends a job to the optimizer, after the one in flight is applied (one at a time); whether it
    /// went.
    fn submit(&mut self, job: Job) -> bool {
        self.sync();
        let Some(r) = self.run.as_mut() else { return false };
        let Some(opt) = r.optimizer.as_ref() else { return false };
        let sent = opt.send(job);
        if sent {
            r.in_flight = true;
        } else {
            self.optimizer_lost();
        }
        if !self.live {
            // A replay waits for each optimization: every outcome is applied at the node that caused
            // it, so the real-time output and the next image's time offset and prior are the same on
            // every run (the front end still works on the next image meanwhile).
            self.sync();
        }
        sent
    }

    /// Applies the outcome of the job in flight, waiting for it.
    fn sync(&mut self) {
        let Some(r) = self.run.as_mut().filter(|r| r.in_flight) else { return };
        r.in_flight = false;
        match r.optimizer.as_ref().and_then(|o| o.recv()) {
            Some(o) => self.apply(o),
            None => self.optimizer_lost(),
        }
    }

    /// Live: applies the outcome of the job in flight if it is ready.
    fn poll(&mut self) {
        if !self.live {
            return;
        }
        let Some(r) = self.run.as_mut().filter(|r| r.in_flight) else { return };
        match r.optimizer.as_ref().map(|o| o.try_recv()) {
            Some(Ok(None)) => {}
            Some(Ok(Some(o))) => {
                r.in_flight = false;
                self.apply(o);
            }
            _ => self.optimizer_lost(),
        }
    }

    fn optimizer_lost(&mut self) {
        let Some(r) = self.run.as_mut() else { return };
        r.in_flight = false;
        let why = r.optimizer.take().and_then(|mut o| o.join().err()).unwrap_or_else(|| "the optimizer thread stopped".into());
        self.anomalies.record("optimizer_stopped", || format!("{why}; the INS goes on without the window"));
    }

    /// An optimization's outcome: the final nodes and the front end's verdicts are kept, and the INS
    /// restarts from the optimized node, re-propagated through the samples buffered since.
    fn apply(&mut self, o: Outcome) {
        self.finished.extend(o.finished);
        self.fgo_ms.extend(o.fgo_ms);
        if o.unusable {
            self.anomalies.record("fgo_unusable", || "the window optimization returned an unusable solution; INS continues".into());
        }
        self.gnss_used += o.gnss_used;
        // The front end hears after each frame: the landmarks that frame's optimization culled, those
        // marginalized since the previous frame, the refined positions.
        self.retired_since_frame.extend(o.feedback.retired);
        if o.frame {
            self.feedback.removed.extend(o.feedback.removed);
            self.feedback.retired.append(&mut self.retired_since_frame);
            self.feedback.points = o.feedback.points;
        }
        self.landmarks_per_keyframe.extend(o.landmarks_in_keyframe);
        self.calibration.extend(o.calibration);
        self.map_points.extend(o.map_points);
        let noise = self.noise;
        let Some(r) = self.run.as_mut() else { return };
        r.camera = o.camera;
        if let Some(a) = o.anchor.filter(|a| (a.t - r.last_node_t).abs() <= SAME_TIME_S) {
            if o.new_anchor {
                // The next node's preintegration starts at the optimized biases of a new node (it
                // goes on from the old ones after an observation frame or an attached fix: the
                // factor corrects for the bias change to first order).
                let earth = &r.ins.earth;
                let mut pre = Preintegration::new(a.t, a.bg, a.ba, earth.gravity(&a.p_wb), earth.earth_rate(), noise, r.prev_at_node);
                for s in &r.since_node {
                    pre.add(s);
                }
                r.pre = pre;
            }
            r.anchor = a;
        }
        if let Some(mut pre) = o.joined_pre {
            let t_obs = pre.t1();
            for s in r.since_node.iter().filter(|s| s.t > t_obs + SAME_TIME_S) {
                pre.add(s);
            }
            r.pre = pre;
        }
        if let Some(start) = o.state {
            let mut state = start;
            let mut prev = r.prev_at_node;
            for s in &r.since_node {
                if s.t > start.t + SAME_TIME_S {
                    state = crate::imu::ins::mechanize(&r.ins.earth, &state, prev.as_ref(), s);
                }
                prev = Some(*s);
            }
            r.ins.state = state;
        }
    }

    /// Ends the run: the nodes still in the window are final now.
    pub fn finish(&mut self) {
        self.sync();
        let Some(mut opt) = self.run.as_mut().and_then(|r| r.optimizer.take()) else { return };
        if opt.send(Job::Finish) {
            if let Some(o) = opt.recv() {
                self.finished.extend(o.finished);
                self.map_points.extend(o.map_points);
            }
        }
        if let Err(e) = opt.join() {
            self.anomalies.record("optimizer_stopped", || e.clone());
        }
    }
}

/// The first node's prior: position, world-frame attitude (tilt and yaw), velocity and biases.
fn initial_prior(res: &InitResult, node: &Node) -> LinearPrior {
    let r_wb = res.state.q_wb.to_rotation_matrix().into_inner();
    // Attitude errors in the world frame: dtheta_w = R_wb dtheta_b.
    let mut j = DMatrix::<f64>::zeros(15, 15);
    for i in 0..3 {
        j[(i, i)] = 1.0 / res.std_p[i];
    }
    let att = nalgebra::Matrix3::from_diagonal(&res.std_att_w.map(|s| 1.0 / s)) * r_wb;
    j.view_mut((3, 3), (3, 3)).copy_from(&att);
    for i in 6..9 {
        j[(i, i)] = 1.0 / res.std_v;
    }
    for i in 9..12 {
        j[(i, i)] = 1.0 / res.std_bg;
    }
    for i in 12..15 {
        j[(i, i)] = 1.0 / res.std_ba;
    }
    LinearPrior::new(vec![BlockKind::Pose, BlockKind::Vector(9)], vec![node.pose.to_vec(), node.sb.to_vec()], DVector::zeros(15), j)
}
