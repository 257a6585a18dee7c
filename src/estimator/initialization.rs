//! GNSS-aided initialization (seed III.B): zero-velocity detection gives roll, pitch and the gyro bias;
//! the heading comes from GNSS once the platform moves, either from the GNSS velocity (land vehicles,
//! as IC-GVINS) or from a 4-DoF alignment of INS-propagated and GNSS positions accepted on its yaw
//! variance (platforms that move sideways; seed 002 IV.C, eqs. 10-11). Both compare the GNSS with an
//! INS started at yaw zero from the end of the stationary period, so no body axis is assumed forward.
//! Every wait says why it is waiting.
use super::options::{HeadingSource, InitOptions};
use super::state::GnssFix;
use super::stationary::{motion_onset, StaticDetector, StaticSums};
use crate::geometry::{rot_z, rotation_between, Mat3, Quat, Vec3};
use crate::imu::ins::{EarthModel, Ins, NavState};
use crate::imu::{ImuErrorModel, ImuSample};
use crate::time::SAME_TIME_S;
use nalgebra::{Matrix4, Vector4};
use std::collections::VecDeque;

/// What the initialization hands to the window: a GNSS/INS batch from the start of the motion to
/// the fix that completed it (nodes at the start and at every fix since, in the aligned world frame,
/// and the IMU samples between them), and the standard deviations of the first node's prior.
#[derive(Clone, Debug)]
pub struct InitResult {
    /// The newest node's state (the time of the completing fix).
    pub state: NavState,
    pub nodes: Vec<(NavState, Option<GnssFix>)>,
    pub samples: Vec<ImuSample>,
    pub std_p: Vec3,
    /// World-frame attitude std (roll/pitch about north/east, yaw about down), rad.
    pub std_att_w: Vec3,
    pub std_v: f64,
    pub std_bg: f64,
    pub std_ba: f64,
    pub method: &'static str,
    /// The heading's own std when it was accepted (the alignment's, or the velocity heading's), rad.
    pub heading_std: f64,
    /// The yaw std (rad) the batch over these nodes must reach for the heading to be accepted: the
    /// alignment's std treats the yaw-free INS track as exact, the batch holds the whole IMU model.
    /// None for the velocity heading, which the batch cannot judge better.
    pub batch_yaw_criterion: Option<f64>,
}

/// The yaw std of the first node's prior after an alignment: loose, so that the batch over the whole
/// motion settles the yaw (the alignment's own std as the prior: euroc 0.12-0.88 m, ARE 9-13 deg).
const ALIGNED_YAW_PRIOR: f64 = 1.0;
/// The position std (m) of the first node's prior after an alignment.
const ALIGNED_POSITION_PRIOR: f64 = 10.0;

/// The start without GNSS: the first node's yaw and position priors define the gauge of the frame W
/// the camera and IMU navigate in (yaw zero and the origin at the end of the rest). The yaw's is the
/// frame criterion: the 4-DoF transform into the world, fixed at that std, absorbs it.
const VIO_YAW_PRIOR: f64 = 1.0f64 * std::f64::consts::PI / 180.0;
const VIO_POSITION_PRIOR: f64 = 1.0;

/// The specific force's magnitude at rest (m/s^2) that can be gravity: the normal gravity (9.780 at
/// the equator to 9.832 at the poles) and an accelerometer's bias and scale error on top.
const MEASURED_GRAVITY_RANGE: (f64, f64) = (9.6, 10.0);
/// Stationary samples kept to be taken back (s).
const STILL_KEPT_S: f64 = 30.0;
/// A fix this far (m, and 6 of its std) from the first one taken at rest shows motion the IMU did not
/// (a smooth, slow start on a straight has no vibration or turn to show).
const GNSS_MOTION_M: f64 = 0.3;
/// Velocity std (m/s) at the start of a motion the GNSS found: up to creeping speed.
const CREEP_STD_V: f64 = 0.2;
/// Velocity std (m/s) of a start from rest.
const STATIC_STD_V: f64 = 0.05;

struct Aligning {
    ins: Ins,
    /// Yaw-free attitude at the start, to measure how far the body turned since.
    q_start: Quat,
    t_start: f64,
    gyro_mean: Option<Vec3>,
    static_time: f64,
    /// INS antenna positions (yaw-zero frame) and GNSS antenna positions at the same epochs, with time
    /// since the start and the fix std.
    pairs: Vec<(f64, Vec3, Vec3, f64)>,
    /// Yaw-free INS states at the start and at each fix since, with the fix.
    nodes: Vec<(NavState, Option<GnssFix>)>,
    samples: Vec<ImuSample>,
    /// Velocity std of the start node: at rest it is known to be zero.
    std_v0: f64,
}

impl Aligning {
    /// A fix taken at the INS's current time: a pair for the alignment and a node for the batch.
    fn record(&mut self, fix: &GnssFix, lever_b: &Vec3) {
        let s = self.ins.state;
        self.pairs.push((fix.t - self.t_start, s.p_wb + s.q_wb * lever_b, fix.p_w, fix.std.amax()));
        self.nodes.push((s, Some(*fix)));
    }
}

pub struct Initializer {
    cfg: InitOptions,
    noise: ImuErrorModel,
    lever_b: Vec3,
    detector: StaticDetector,
    sums: StaticSums,
    /// Samples of the current detection window that are not yet counted as stationary.
    pending: Vec<ImuSample>,
    static_fixes: Vec<GnssFix>,
    /// The last `STILL_KEPT_S` of samples counted as stationary, to take back if the GNSS shows the
    /// platform was in fact moving.
    still: VecDeque<ImuSample>,
    aligning: Option<Aligning>,
    first_fix_t: Option<f64>,
    last_status: String,
    /// No heading is proposed before this time (s): the batch rejected the last one.
    retry_after: f64,
    /// When the batch rejected the first heading proposed (s).
    first_rejected: Option<f64>,
    /// The newest node of the last batch judged: its time, attitude and yaw std (rad).
    last_batch: Option<(f64, Quat, f64)>,
    /// `heading: vio`: the start, once the rest has ended, and the Earth model it navigates in
    /// (taken by the navigator).
    vio_start: Option<(InitResult, EarthModel)>,
    /// A rest whose specific force could not be gravity was logged (once).
    gravity_refused: bool,
}

impl Initializer {
    pub fn new(cfg: InitOptions, noise: ImuErrorModel, lever_b: Vec3) -> Self {
        let window = cfg.zupt_window_s;
        Self {
            cfg,
            noise,
            lever_b,
            detector: StaticDetector { window, samples: VecDeque::new() },
            sums: StaticSums::default(),
            pending: Vec::new(),
            static_fixes: Vec::new(),
            still: VecDeque::new(),
            aligning: None,
            first_fix_t: None,
            last_status: String::new(),
            retry_after: f64::NEG_INFINITY,
            first_rejected: None,
            last_batch: None,
            vio_start: None,
            gravity_refused: false,
        }
    }

    /// Why the initialization is still waiting (empty until something is known).
    pub fn status(&self) -> &str {
        &self.last_status
    }

    pub fn feed_imu(&mut self, s: &ImuSample, earth: Option<&EarthModel>) {
        if let Some(a) = self.aligning.as_mut() {
            a.ins.propagate(s);
            a.samples.push(*s);
            return;
        }
        self.detector.push(s);
        self.pending.push(*s);
        if !self.detector.full() {
            return;
        }
        let (sw, sf) = self.detector.stds();
        let stationary = sw < self.cfg.zupt_gyro_std && sf < self.cfg.zupt_accel_std;
        if stationary {
            for p in self.pending.drain(..) {
                self.sums.dtheta += p.dtheta;
                self.sums.dvel += p.dvel;
                self.sums.time += p.dt;
                self.sums.t_end = p.t;
                self.still.push_back(p);
            }
            while self.still.front().map(|f| s.t - f.t > STILL_KEPT_S).unwrap_or(false) {
                self.still.pop_front();
            }
            self.last_status = format!("stationary for {:.1} s; waiting for motion", self.sums.time);
            return;
        }
        let t_window_start = self.detector.samples.front().map(|f| f.t - f.dt).unwrap_or(s.t);
        self.pending.retain(|p| p.t > t_window_start);
        if self.sums.time >= self.cfg.zupt_window_s {
            let vio = self.cfg.heading == HeadingSource::Vio;
            if earth.is_some() || vio {
                // Motion began inside the current window, or before it more slowly than the spread
                // shows: end the stationary period where its means stop agreeing, and run the
                // yaw-free INS from there through the rest.
                let t_end = self.sums.t_end;
                let t_still = motion_onset(&self.still, &self.noise);
                let mut replay = self.rewind_still(t_still);
                replay.extend(self.detector.samples.iter().filter(|p| p.t > t_end).copied());
                let e = match earth {
                    Some(e) => e.clone(),
                    None => match self.unplaced_earth() {
                        Some(e) => e,
                        None => return,
                    },
                };
                self.start_aligning(&e, true, replay, &[]);
                if vio {
                    self.vio_start = self.vio_result(&e).map(|r| (r, e));
                }
            } else {
                self.last_status = "moving, but no GNSS fix yet to place the world origin".into();
            }
            return;
        }
        self.last_status = format!(
            "not stationary (gyro std {sw:.4} rad/s, accel std {sf:.3} m/s^2 over {:.1} s; thresholds {} / {})",
            self.cfg.zupt_window_s, self.cfg.zupt_gyro_std, self.cfg.zupt_accel_std
        );
        if let (Some(e), Some(t0)) = (earth, self.first_fix_t) {
            if s.t - t0 > self.cfg.static_timeout_s {
                log::info!(
                    "initialization: no stationary period within {:.0} s; levelling on the mean specific force while moving",
                    self.cfg.static_timeout_s
                );
                let replay: Vec<ImuSample> = self.detector.samples.iter().copied().collect();
                self.start_aligning(e, false, replay, &[]);
            }
        }
    }

    /// `heading: vio`: the start in the gravity-aligned frame W once the rest has ended, with the
    /// Earth model W navigates in.
    pub fn take_vio_start(&mut self) -> Option<(InitResult, EarthModel)> {
        self.vio_start.take()
    }

    /// A start without GNSS that does not know where on the Earth it is (no `origin`, no fix during
    /// the rest): W's gravity is the specific force measured at rest. The latitude would only give
    /// the normal gravity (the Earth rate stays in the gyro bias until the frame is known, see
    /// `vio_result`); the measured magnitude is the normal gravity minus the vertical accelerometer
    /// bias, so that bias is zero in W by construction and the bias prior covers what it hides. When
    /// the frame transform is fixed the whole estimate moves into the world's normal gravity and the
    /// difference goes into the accelerometer bias (`world_move::WorldChange::nav`).
    /// None (and a status saying why) when what was measured cannot be gravity.
    fn unplaced_earth(&mut self) -> Option<EarthModel> {
        let g = if self.sums.time > 0.0 { (self.sums.dvel / self.sums.time).norm() } else { f64::NAN };
        if !(MEASURED_GRAVITY_RANGE.0..=MEASURED_GRAVITY_RANGE.1).contains(&g) {
            self.last_status = format!(
                "the specific force at rest is {g:.3} m/s^2, not gravity (9.78-9.83): check the accelerometer's units and scale; no start without an origin on it"
            );
            if !std::mem::replace(&mut self.gravity_refused, true) {
                log::warn!("initialization: {}", self.last_status);
            }
            return None;
        }
        log::info!("initialization: no origin and no GNSS fix yet; the start frame's gravity is the {g:.4} m/s^2 measured at rest");
        Some(EarthModel::unplaced(g))
    }

    /// The levelled, yaw-zero state at the end of the rest and the INS run since, as a batch: no
    /// fix, the gauge held by the first node's prior. The whole Earth rate stays in the gyro bias
    /// (the stationary gyro mean): its horizontal part points north, which W does not know yet. That
    /// is exact while the body keeps its attitude and off by at most 2 w_ie cos(lat) sin(turn / 2)
    /// (under 30 deg/h) after a turn, until the frame transform is known and it comes off.
    fn vio_result(&mut self, earth: &EarthModel) -> Option<InitResult> {
        let a = self.aligning.take()?;
        let s = a.ins.state;
        let bg = a.gyro_mean.unwrap_or(s.bg);
        let with_bias = |n: &NavState| NavState { bg, ..*n };
        let mut nodes: Vec<(NavState, Option<GnssFix>)> = a.nodes.iter().map(|(n, _)| (with_bias(n), None)).collect();
        if nodes.last().map(|(n, _)| s.t - n.t > SAME_TIME_S).unwrap_or(false) {
            nodes.push((with_bias(&s), None));
        }
        let g = earth.gravity_at_origin();
        let std_ba = self.noise.ab_std.max(self.cfg.accel_bias_prior);
        let tilt = (std_ba / g).max(1e-4);
        let std_bg = (self.noise.arw / a.static_time.max(1e-3).sqrt()).max(crate::geo::wgs84::OMEGA_E * 0.1);
        self.last_status = "started without GNSS (camera and IMU, yaw free)".into();
        Some(InitResult {
            state: with_bias(&s),
            nodes,
            samples: a.samples,
            std_p: Vec3::repeat(VIO_POSITION_PRIOR),
            std_att_w: Vec3::new(tilt, tilt, VIO_YAW_PRIOR),
            std_v: a.std_v0,
            std_bg,
            std_ba,
            method: "zero-velocity levelling, no GNSS (VIO)",
            heading_std: f64::INFINITY,
            batch_yaw_criterion: None,
        })
    }

    /// Takes the stationary samples after `t` back out of the sums; returns them in time order.
    fn rewind_still(&mut self, t: f64) -> Vec<ImuSample> {
        let mut replay = Vec::new();
        while self.still.back().map(|b| b.t > t).unwrap_or(false) {
            if let Some(b) = self.still.pop_back() {
                self.sums.dtheta -= b.dtheta;
                self.sums.dvel -= b.dvel;
                self.sums.time -= b.dt;
                replay.push(b);
            }
        }
        replay.reverse();
        self.sums.t_end = self.still.back().map(|b| b.t).unwrap_or(t);
        replay
    }

    /// When a fix taken "at rest" is far from the first: the time of the last fix still near it.
    fn moving_by_gnss(&self, fix: &GnssFix) -> Option<f64> {
        let first = self.static_fixes.first()?;
        let sigma = fix.std.x.max(fix.std.y).max(first.std.x.max(first.std.y));
        if (fix.p_w - first.p_w).xy().norm() <= GNSS_MOTION_M.max(6.0 * sigma) {
            return None;
        }
        // Two fixes at rest differ by sqrt(2) sigma per axis.
        let near = (3.0 * std::f64::consts::SQRT_2 * sigma).max(0.05);
        self.static_fixes.iter().rev().find(|f| (f.p_w - first.p_w).xy().norm() <= near).map(|f| f.t)
    }

    /// The GNSS shows motion since `t_still` that the IMU took for rest: its samples and fixes since
    /// then leave the stationary period and start the yaw-free INS there.
    fn start_after_creep(&mut self, t_still: f64, earth: &EarthModel) {
        let replay = self.rewind_still(t_still);
        let moving: Vec<GnssFix> = self.static_fixes.iter().filter(|f| f.t > self.sums.t_end).copied().collect();
        self.static_fixes.retain(|f| f.t <= self.sums.t_end);
        log::info!(
            "initialization: the GNSS moved while the IMU looked still; the stationary period ends at t={:.2}, {:.1} s back",
            self.sums.t_end,
            moving.last().map(|f| f.t - self.sums.t_end).unwrap_or(0.0)
        );
        let from_static = self.sums.time >= self.cfg.zupt_window_s;
        self.start_aligning(earth, from_static, replay, &moving);
        if let Some(a) = self.aligning.as_mut() {
            a.std_v0 = a.std_v0.max(CREEP_STD_V);
        }
    }

    /// The yaw-free INS from the end of the stationary period (or levelled while moving), run through
    /// `replay`; `moving` are fixes taken during those samples (the last one is fed by the caller).
    fn start_aligning(&mut self, earth: &EarthModel, from_static: bool, replay: Vec<ImuSample>, moving: &[GnssFix]) {
        let (f_mean, gyro_mean, t_start, static_time) = if from_static {
            (self.sums.dvel / self.sums.time, Some(self.sums.dtheta / self.sums.time), self.sums.t_end, self.sums.time)
        } else {
            let n: f64 = self.detector.samples.iter().map(|s| s.dt).sum();
            let f: Vec3 = self.detector.samples.iter().map(|s| s.dvel).sum::<Vec3>() / n;
            (f, None, self.detector.samples.back().map(|s| s.t).unwrap_or(0.0), 0.0)
        };
        let gamma = earth.gravity_at_origin();
        let f_dir = f_mean.normalize();
        // Only the accelerometer bias along gravity is observable at rest.
        let ba = (f_mean.norm() - gamma) * f_dir;
        // Level: the specific force at rest points up, -z in NED.
        let q_level = rotation_between(&f_dir, &(-Vec3::z()));
        // The vertical Earth rate is known without the heading; the horizontal part waits for it.
        let w_ie = earth.earth_rate();
        let bg = gyro_mean.map(|g| g - q_level.inverse() * Vec3::new(0.0, 0.0, w_ie.z)).unwrap_or_else(Vec3::zeros);
        let state = NavState { t: t_start, p_wb: Vec3::zeros(), q_wb: q_level, v_wb: Vec3::zeros(), bg, ba };
        let ins = Ins::new(earth.clone(), state);
        let mut pairs: Vec<(f64, Vec3, Vec3, f64)> = Vec::new();
        // Fixes taken at rest pair with the INS at rest.
        for f in &self.static_fixes {
            pairs.push((0.0, q_level * self.lever_b, f.p_w, f.std.amax()));
        }
        let nodes = vec![(state, None)];
        // Moving starts do not know their velocity: a loose prior lets the batch find it.
        let std_v0 = if from_static { STATIC_STD_V } else { 5.0 };
        let mut a = Aligning { ins, q_start: q_level, t_start, gyro_mean, static_time, pairs, nodes, samples: Vec::new(), std_v0 };
        // Fixes during the replay, except the newest (at the last sample), pair as they are passed.
        let mut fixes = moving.iter().filter(|f| f.t > t_start).peekable();
        let last = replay.last().map(|p| p.t).unwrap_or(t_start);
        for p in replay.iter().filter(|p| p.t > t_start) {
            while let Some(f) = fixes.next_if(|f| f.t < p.t - SAME_TIME_S && f.t < last - SAME_TIME_S) {
                a.record(f, &self.lever_b);
            }
            a.ins.propagate(p);
            a.samples.push(*p);
        }
        self.aligning = Some(a);
        self.last_status = "moving; waiting for the GNSS to fix the heading".into();
    }

    /// Feeds a fix taken at the time of the last IMU sample. Returns the result once the heading is known.
    pub fn feed_gnss(&mut self, fix: &GnssFix, earth: &EarthModel) -> Option<InitResult> {
        self.first_fix_t.get_or_insert(fix.t);
        if self.cfg.heading == HeadingSource::Vio {
            // The fix placed the origin (when none is configured); the heading waits for the camera.
            return None;
        }
        if self.aligning.is_none() {
            if !(self.sums.time > 0.0 && self.detector.full()) {
                return None;
            }
            self.static_fixes.push(*fix);
            let t_still = self.moving_by_gnss(fix);
            self.static_fixes.retain(|f| fix.t - f.t < 10.0);
            match t_still {
                Some(t) => self.start_after_creep(t, earth),
                None => return None,
            }
        }
        let a = self.aligning.as_mut()?;
        let s = a.ins.state;
        a.record(fix, &self.lever_b);
        let (yaw, std_yaw, std_p, method, heading_std) = match self.cfg.heading {
            HeadingSource::Velocity => {
                let (yaw, std_yaw) = velocity_heading(&a.pairs, self.cfg.min_speed, &mut self.last_status)?;
                (yaw, std_yaw, Vec3::repeat(fix.std.amax()), "GNSS velocity heading", std_yaw)
            }
            HeadingSource::Vio => return None,
            HeadingSource::Alignment => {
                let al = align_4dof(&a.pairs, &self.noise)?;
                let dist = a.pairs.iter().map(|p| (p.2 - a.pairs[0].2).xy().norm()).fold(0.0, f64::max);
                self.last_status = format!(
                    "4-DoF alignment: yaw std {:.2} deg after {:.1} m (accept below {:.2} deg, from {} m)",
                    al.std_yaw.to_degrees(),
                    dist,
                    self.cfg.yaw_std_rad.to_degrees(),
                    self.cfg.min_distance_m
                );
                if al.std_yaw > self.cfg.yaw_std_rad || dist < self.cfg.min_distance_m || fix.t < self.retry_after {
                    return None;
                }
                // The first node's yaw and position priors are loose: the batch's GNSS/INS data settle
                // them (its own fixes place it).
                (al.yaw, al.std_yaw.max(ALIGNED_YAW_PRIOR), Vec3::repeat(ALIGNED_POSITION_PRIOR), "4-DoF GNSS/INS alignment", al.std_yaw)
            }
        };
        let rz = rot_z(yaw);
        // Antenna positions: GNSS = Rz (p0 + R0 l) + t; solve t from this fix.
        let ant0 = s.p_wb + s.q_wb * self.lever_b;
        let t = fix.p_w - rz * ant0;
        let w_ie = earth.earth_rate();
        let bg = match a.gyro_mean {
            // With the heading known the full Earth rate comes off the stationary gyro mean.
            Some(g) => g - (rz * a.q_start).inverse() * w_ie,
            None => s.bg,
        };
        let aligned = |n: &NavState| NavState { t: n.t, p_wb: rz * n.p_wb + t, q_wb: rz * n.q_wb, v_wb: rz * n.v_wb, bg, ba: n.ba };
        let mut nodes: Vec<(NavState, Option<GnssFix>)> = a.nodes.iter().map(|(n, f)| (aligned(n), *f)).collect();
        let mut state = aligned(&s);
        if a.std_v0 > STATIC_STD_V {
            // Not started from rest: the INS began with no velocity. The fixes give the start velocity
            // (and offset) it lacked; the batch then starts from a trajectory that matches them.
            if let Some((d0, v0)) = start_velocity_fit(&nodes, &self.lever_b, a.t_start) {
                for (n, _) in nodes.iter_mut() {
                    let tau = n.t - a.t_start;
                    n.p_wb += d0 + v0 * tau;
                    n.v_wb += v0;
                }
                let tau = state.t - a.t_start;
                state.p_wb += d0 + v0 * tau;
                state.v_wb += v0;
            }
        }
        let g = earth.gravity_at_origin();
        // Tilt after levelling is the horizontal accelerometer bias over g (not a fixed 0.5 deg).
        let std_ba = self.noise.ab_std.max(self.cfg.accel_bias_prior);
        let tilt = (std_ba / g).max(1e-4);
        let std_bg = match a.gyro_mean {
            Some(_) => (self.noise.arw / a.static_time.max(1e-3).sqrt()).max(crate::geo::wgs84::OMEGA_E * 0.1),
            None => self.noise.gb_std.max(self.cfg.gyro_bias_prior),
        };
        Some(InitResult {
            state,
            nodes,
            // Kept: the batch may reject this heading, and the next proposal starts from the same place.
            samples: a.samples.clone(),
            std_p: std_p.map(|x| x.max(fix.std.amax())),
            std_att_w: Vec3::new(tilt, tilt, std_yaw.max(tilt)),
            std_v: a.std_v0,
            std_bg,
            std_ba,
            method,
            heading_std,
            batch_yaw_criterion: matches!(self.cfg.heading, HeadingSource::Alignment).then_some(self.cfg.yaw_std_rad),
        })
    }

    /// The newest node of the last batch judged (time, attitude), to find in the next batch.
    pub fn last_batch(&self) -> Option<(f64, Quat)> {
        self.last_batch.map(|(t, q, _)| (t, q))
    }

    /// Whether the batch's heading is taken. `newest` is the batch's newest node (time, attitude, yaw
    /// std in rad); `revisited` the yaw (rad) this batch gives the last batch's newest node minus
    /// what that batch gave it. Taken when the std is below the criterion and the revisited yaw
    /// moved by at most `HEADING_AGREE_SIGMAS` of the last batch's std (a second look with a second
    /// more of track: a heading one batch claims and the next moves off is not taken); after
    /// `HEADING_WAIT_S` of rejections, an agreeing one below `HEADING_FALLBACK` criteria, so that a
    /// take-off too gentle for the criterion still starts, with the std it has (logged). Else the
    /// initialization keeps collecting and asks again `HEADING_RETRY_S` later.
    pub fn judge_heading(&mut self, newest: (f64, Quat, f64), revisited: Option<f64>) -> HeadingVerdict {
        let (t, _, batch_std) = newest;
        let criterion = self.cfg.yaw_std_rad;
        let agrees = match (self.last_batch, revisited) {
            (Some((_, _, std)), Some(d)) => d.abs() <= HEADING_AGREE_SIGMAS * std,
            _ => false,
        };
        self.last_batch = Some(newest);
        let first = *self.first_rejected.get_or_insert(t);
        if agrees && batch_std <= criterion {
            return HeadingVerdict::Accepted;
        }
        if agrees && t - first >= HEADING_WAIT_S && batch_std <= HEADING_FALLBACK * criterion {
            return HeadingVerdict::AcceptedAfterWait(t - first);
        }
        self.retry_after = t + HEADING_RETRY_S;
        self.last_status = format!(
            "4-DoF alignment: the batch's yaw std is {:.2} deg (accept below {:.2} deg){}; collecting more track",
            batch_std.to_degrees(),
            criterion.to_degrees(),
            match revisited {
                Some(d) if !agrees => format!(", and it moved the last batch's heading by {:.2} deg", d.to_degrees()),
                _ => String::new(),
            }
        );
        HeadingVerdict::Rejected
    }
}

/// What the batch's yaw std makes of a proposed heading.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum HeadingVerdict {
    Accepted,
    /// Accepted above the criterion after waiting this long (s) for it.
    AcceptedAfterWait(f64),
    Rejected,
}

/// How long (s) the batch may reject headings before one within `HEADING_FALLBACK` criteria is taken.
/// The real EuRoC V1_01 take-off: the alignment meets 1 deg after 20 s, the batch 2 deg 30 s later.
const HEADING_WAIT_S: f64 = 30.0;
const HEADING_FALLBACK: f64 = 3.0;
/// Sigmas by which a heading may move when the next batch looks at it again.
const HEADING_AGREE_SIGMAS: f64 = 3.0;

/// Seconds between batch checks of a heading the batch rejected: a batch over the whole take-off
/// costs tens of ms, once a second bounds it while more track comes in.
const HEADING_RETRY_S: f64 = 1.0;

/// The offset and start velocity (world frame) that best carry the INS antenna positions of `nodes`
/// onto their fixes, weighted by the fixes' std: `fix - ins = d0 + v0 (t - t0)`.
fn start_velocity_fit(nodes: &[(NavState, Option<GnssFix>)], lever_b: &Vec3, t0: f64) -> Option<(Vec3, Vec3)> {
    let (mut s, mut st, mut stt) = (0.0, 0.0, 0.0);
    let (mut sd, mut std_) = (Vec3::zeros(), Vec3::zeros());
    let mut n = 0;
    for (node, fix) in nodes {
        let Some(f) = fix else { continue };
        let w = 1.0 / f.std.amax().max(1e-3).powi(2);
        let tau = node.t - t0;
        let d = f.p_w - (node.p_wb + node.q_wb * lever_b);
        s += w;
        st += w * tau;
        stt += w * tau * tau;
        sd += d * w;
        std_ += d * (w * tau);
        n += 1;
    }
    let det = s * stt - st * st;
    if n < 2 || det.abs() < 1e-12 {
        return None;
    }
    let v0 = (std_ * s - sd * st) / det;
    let d0 = (sd - v0 * st) / s;
    Some((d0, v0))
}

/// Heading from the GNSS velocity against the yaw-free INS velocity over the last second.
fn velocity_heading(pairs: &[(f64, Vec3, Vec3, f64)], min_speed: f64, status: &mut String) -> Option<(f64, f64)> {
    let last = pairs.last()?;
    let prev = pairs.iter().rev().find(|p| last.0 - p.0 >= 0.9)?;
    let dt = last.0 - prev.0;
    let vg = (last.2 - prev.2) / dt;
    let vi = (last.1 - prev.1) / dt;
    *status = format!("waiting for GNSS speed above {min_speed} m/s (now {:.2} m/s)", vg.xy().norm());
    if vg.xy().norm() < min_speed || vi.xy().norm() < 0.5 * min_speed {
        return None;
    }
    let yaw = vg.y.atan2(vg.x) - vi.y.atan2(vi.x);
    let std_v = 2.0f64.sqrt() * last.3.max(prev.3) / dt;
    Some((yaw, (std_v / vg.xy().norm()).atan()))
}

pub struct Alignment {
    pub yaw: f64,
    pub std_yaw: f64,
    pub std_t: Vec3,
    /// `g = Rz(yaw) a + t`.
    pub t: Vec3,
    /// The fit's residuals against the fixes' own std, per degree of freedom (about 1 when the
    /// track is as rigid as the fit assumes).
    pub chi2_per_dof: f64,
    /// The fixes' largest horizontal distance from the first (m).
    pub track_m: f64,
    /// Eq. 10's Hessian over `[yaw, t]`.
    pub info: Matrix4<f64>,
}

/// INS position uncertainty (m) `tau` s after the start of the yaw-free INS: velocity random walk and
/// an acceleration error of the accelerometer bias std (the levelling tilt, the bias it absorbed, and
/// what vibration adds on a real platform are all of that order).
fn ins_position_std(noise: &ImuErrorModel, tau: f64) -> f64 {
    let vrw = noise.vrw * noise.vrw * tau.powi(3) / 3.0;
    let ab = 0.5 * noise.ab_std * tau * tau;
    (vrw + ab * ab).sqrt()
}

/// Weighted yaw + translation between yaw-free INS antenna positions `a` and GNSS positions `g`
/// (horizontal Procrustes, vertical mean), and its covariance from the Hessian of eq. (10).
pub fn align_4dof(pairs: &[(f64, Vec3, Vec3, f64)], noise: &ImuErrorModel) -> Option<Alignment> {
    if pairs.len() < 3 {
        return None;
    }
    let w: Vec<f64> = pairs.iter().map(|p| 1.0 / (p.3 * p.3 + ins_position_std(noise, p.0).powi(2))).collect();
    let ws: f64 = w.iter().sum();
    let ca: Vec3 = pairs.iter().zip(&w).map(|(p, wi)| p.1 * *wi).sum::<Vec3>() / ws;
    let cg: Vec3 = pairs.iter().zip(&w).map(|(p, wi)| p.2 * *wi).sum::<Vec3>() / ws;
    let (mut sxx, mut sxy) = (0.0, 0.0);
    for (p, wi) in pairs.iter().zip(&w) {
        let a = p.1 - ca;
        let g = p.2 - cg;
        sxx += wi * (a.x * g.x + a.y * g.y);
        sxy += wi * (a.x * g.y - a.y * g.x);
    }
    let yaw = sxy.atan2(sxx);
    let rz = rot_z(yaw);
    // Hessian over [t (3), yaw]: d e / d t = I, d e / d yaw = z x (Rz a).
    let mut h = Matrix4::<f64>::zeros();
    for (p, wi) in pairs.iter().zip(&w) {
        let ra = rz * p.1;
        let dyaw = Vec3::z().cross(&ra);
        let mut e = nalgebra::Matrix3x4::<f64>::zeros();
        e.fixed_view_mut::<3, 3>(0, 0).copy_from(&Mat3::identity());
        e.fixed_view_mut::<3, 1>(0, 3).copy_from(&dyaw);
        h += e.transpose() * e * *wi;
    }
    let p = h.try_inverse()?;
    let d: Vector4<f64> = p.diagonal();
    if d.iter().any(|x| !x.is_finite() || *x < 0.0) {
        return None;
    }
    let t = cg - rz * ca;
    let chi2: f64 = pairs.iter().map(|p| (p.2 - (rz * p.1 + t)).norm_squared() / (p.3 * p.3)).sum();
    let chi2_per_dof = chi2 / (3 * pairs.len()).saturating_sub(4).max(1) as f64;
    let track_m = pairs.iter().map(|p| (p.2 - pairs[0].2).xy().norm()).fold(0.0, f64::max);
    // Reordered to `[yaw, t]`.
    let perm = [3, 0, 1, 2];
    let info = Matrix4::from_fn(|i, j| h[(perm[i], perm[j])]);
    Some(Alignment { yaw, std_yaw: d[3].sqrt(), std_t: Vec3::new(d[0].sqrt(), d[1].sqrt(), d[2].sqrt()), t, chi2_per_dof, track_m, info })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn alignment_recovers_yaw_and_its_variance_shrinks_with_distance() {
        let noise = ImuErrorModel { arw: 1e-4, vrw: 1e-3, gb_rw: 1e-5, ab_rw: 1e-4, gb_std: 1e-3, ab_std: 0.01 };
        let yaw = 0.7;
        let t = Vec3::new(3.0, -2.0, 0.5);
        let make = |len: f64| -> Vec<(f64, Vec3, Vec3, f64)> {
            (0..20)
                .map(|k| {
                    let s = k as f64 / 19.0;
                    let a = Vec3::new(len * s, 0.3 * len * s * s, 0.1 * s);
                    (s * 5.0, a, rot_z(yaw) * a + t, 0.02)
                })
                .collect()
        };
        let short = align_4dof(&make(1.0), &noise).unwrap();
        let long = align_4dof(&make(10.0), &noise).unwrap();
        assert!((long.yaw - yaw).abs() < 1e-9);
        assert!(long.std_yaw < short.std_yaw / 5.0);
    }

    /// A start without GNSS and without an origin: W's gravity is the specific force measured at
    /// rest (the vertical accelerometer bias zero in it); an accelerometer in the wrong units does
    /// not start, and says why.
    #[test]
    fn a_vio_start_with_no_origin_takes_its_gravity_from_the_rest() {
        let noise = ImuErrorModel { arw: 1e-4, vrw: 1e-3, gb_rw: 1e-5, ab_rw: 1e-4, gb_std: 1e-3, ab_std: 0.01 };
        let cfg = InitOptions {
            heading: HeadingSource::Vio,
            zupt_gyro_std: 0.01,
            zupt_accel_std: 0.1,
            zupt_window_s: 1.0,
            min_speed: 1.0,
            yaw_std_rad: 1f64.to_radians(),
            min_distance_m: 1.0,
            static_timeout_s: 30.0,
            gyro_bias_prior: 1e-4,
            accel_bias_prior: 0.01,
        };
        let run = |f_rest: Vec3| {
            let mut init = Initializer::new(cfg.clone(), noise, Vec3::zeros());
            let dt = 0.005;
            for k in 1..=1200 {
                let t = k as f64 * dt;
                // 4 s at rest, then a wobble no detector takes for rest.
                let (w, a) = if t <= 4.0 {
                    (Vec3::zeros(), f_rest)
                } else {
                    let s = (t * 40.0).sin();
                    (Vec3::new(0.5 * s, 0.0, 0.3), f_rest + Vec3::new(2.0 * s, 0.0, 0.0))
                };
                init.feed_imu(&ImuSample::new(t, dt, w * dt, a * dt), None);
                if let Some((res, earth)) = init.take_vio_start() {
                    return Ok((res, earth));
                }
            }
            Err(init.status().to_string())
        };
        let f_rest = Vec3::new(0.1, -0.2, -9.84);
        let (res, earth) = run(f_rest).expect("no start");
        assert_eq!(earth.gravity_m_s2.map(|g| (g - f_rest.norm()).abs() < 1e-9), Some(true), "{:?}", earth.gravity_m_s2);
        assert!(!earth.with_earth_rate);
        assert!(res.state.ba.norm() < 1e-9, "{:?}", res.state.ba);
        // At rest the levelled attitude and W's gravity explain the specific force.
        let a = res.nodes[0].0.q_wb * f_rest + earth.gravity(&Vec3::zeros());
        assert!(a.norm() < 1e-9, "{a:?}");
        let err = run(f_rest / 9.81).expect_err("started on a specific force of 1 m/s^2");
        assert!(err.contains("units"), "{err}");
    }
}
