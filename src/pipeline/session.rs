//! One run of the estimator, whatever feeds it: the replay of a bag or of files, and the live ROS node
//! both push readings into a `Session` and drain what it produced. It owns the IMU sanitizer, the
//! navigator, the camera side (front-end thread) and the output files, and counts what came in.
//!
//! ```text
//!  push_imu ──> ImuSanitizer ──> Navigator (INS) ──────────────> events ──> drain(): trajectory.tum,
//!  push_fix ─────────────────────^   │  ^                                   keyframes.tum, gvins.nav
//!  push_image ─> VisualRunner ───────┘  └── optimizer thread (window)
//!                (front-end thread)
//! ```
use super::camera_feed::{CameraFeed, CameraMsg};
use super::error::RunError;
use super::latency::LatencyRecorder;
use super::outputs::Outputs;
use super::summary::{MinMean, Stat, Summary};
use super::visual::VisualRunner;
use crate::anomaly::{Anomalies, AnomalyKind};
use crate::config::{Config, Mode};
use crate::estimator::navigator::Navigator;
use crate::estimator::output::NavEvent;
use crate::estimator::state::Node;
use crate::geometry::Vec3;
use crate::imu::sample::SensorToBody;
use crate::imu::sanitize::ImuSanitizer;
use crate::imu::NavState;
use crate::measurements::{GeodeticFix, RawImu};
use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// How a session is run.
#[derive(Clone, Debug)]
pub struct SessionOptions {
    pub mode: Mode,
    /// Input at the data's pace (ROS, `--realtime`): frames the front end cannot keep up with are
    /// dropped, the INS goes on during each solve. Otherwise deterministic: same input, same files.
    pub live: bool,
    /// The output directory.
    pub out: PathBuf,
}

/// What `drain` wrote, for a listener (the ROS node publishes it).
#[derive(Default)]
pub struct Drained {
    pub states: Vec<NavState>,
    pub nodes: Vec<Node>,
    /// Landmarks that left the map since the last drain, at their final positions.
    pub map_points: Vec<(u64, Vec3)>,
}

pub struct Session {
    opts: SessionOptions,
    sanitizer: ImuSanitizer,
    nav: Navigator,
    visual: Option<VisualRunner>,
    outputs: Outputs,
    /// Replay: fixes in time order, each handed over when the IMU's clean time reaches it.
    held_fixes: VecDeque<GeodeticFix>,
    /// IMU and GNSS messages (rows) received, including those that were skipped.
    received: (usize, usize),
    /// First and last finite IMU stamp pushed, and the last clean sample's time.
    t_first: Option<f64>,
    t_last: Option<f64>,
    t_clean_end: Option<f64>,
    /// Frames dropped before they reached the session (a full subscriber queue).
    dropped_outside: usize,
    /// Live: how late each real-time pose is written after its sample arrived.
    latency: Option<LatencyRecorder>,
    memory: super::memory::MemorySampler,
    wall: Instant,
}

impl Session {
    /// A session writing into `opts.out`; `camera` is the image source for vins and gvins (a bag's
    /// camera thread, or `CameraFeed::pushed()` for `push_image`). `anomalies` may hold what the
    /// readers skipped already; `wall` is when the run started (reading included).
    pub fn new(
        cfg: &Config,
        opts: SessionOptions,
        camera: Option<CameraFeed>,
        anomalies: Anomalies,
        wall: Instant,
    ) -> Result<Self, RunError> {
        let outputs = Outputs::create(&opts.out, camera.is_some())?;
        let r_bs = SensorToBody(nalgebra::Matrix3::from_row_slice(&cfg.imu_to_body));
        let sanitizer = ImuSanitizer::new(r_bs, cfg.imudatarate);
        let nav = Navigator::new(cfg.estimator_options(opts.mode, opts.live)?, anomalies);
        let visual = match camera {
            Some(c) => Some(VisualRunner::new(cfg, c, opts.live)?),
            None => None,
        };
        if visual.is_some() {
            if let Some((_, ex1)) = cfg.camera1()? {
                log::info!(
                    "stereo: cam1 {:.3} m from cam0, images on {}",
                    cfg.camera().map(|(_, ex0)| (ex1.t_bc - ex0.t_bc).norm()).unwrap_or(f64::NAN),
                    cfg.image1_topic
                );
            }
        }
        let latency = opts.live.then(|| LatencyRecorder::new(cfg.imudatarate));
        Ok(Self {
            opts,
            sanitizer,
            nav,
            visual,
            outputs,
            held_fixes: VecDeque::new(),
            received: (0, 0),
            t_first: None,
            t_last: None,
            t_clean_end: None,
            dropped_outside: 0,
            latency,
            memory: Default::default(),
            wall,
        })
    }

    /// Counts frames dropped before they reached the session (the ROS subscriber's full queue).
    pub fn count_dropped_frames(&mut self, n: usize) {
        self.dropped_outside += n;
    }

    /// Counts `n` messages lost before the one stamped `t` reached the node (live: a skip in the
    /// publisher's numbering), one anomaly of `kind` each.
    pub fn count_lost(&mut self, kind: AnomalyKind, n: u32, t: f64) {
        self.nav.anomalies_mut().record_n(kind, n.into(), || {
            format!("{n} message(s) just before the one at t={t:.3} never reached the node (the publisher's queue overflowed, or its source has a gap)")
        });
    }

    /// Counts messages (rows) received, whether or not they became readings.
    pub fn count_received(&mut self, imu: usize, gnss: usize) {
        self.received.0 += imu;
        self.received.1 += gnss;
    }

    /// Replay: the whole GNSS record, sorted by time; each fix goes to the navigator when the IMU's
    /// clean time reaches it, so a damaged IMU stamp far ahead (skipped by the sanitizer) cannot
    /// release every later fix at once.
    pub fn hold_fixes(&mut self, mut fixes: Vec<GeodeticFix>) {
        fixes.sort_by(|a, b| a.t.total_cmp(&b.t));
        self.held_fixes.extend(fixes);
    }

    /// The fixes still held for the replay are not used (it was stopped before them).
    pub fn drop_held_fixes(&mut self) {
        self.held_fixes.clear();
    }

    /// Live: a fix as it arrives (the navigator queues it until the IMU reaches its time).
    pub fn push_fix(&mut self, f: &GeodeticFix) {
        self.nav.feed_gnss(f);
    }

    /// A fix as a live receiver gives it, checked at the edge (`io::ros_convert::gnss`).
    pub fn push_fix_with(&mut self, convert: impl FnOnce(&mut Anomalies) -> Option<GeodeticFix>) {
        if let Some(f) = convert(self.nav.anomalies_mut()) {
            self.nav.feed_gnss(&f);
        }
    }

    /// Live: an image as it arrives; the front end takes it when the IMU reaches its time.
    pub fn push_image(&mut self, msg: CameraMsg) {
        if let Some(v) = self.visual.as_mut() {
            v.push(msg);
        }
    }

    /// A sample as it arrives now.
    pub fn push_imu(&mut self, raw: &RawImu) {
        self.push_imu_arrived(raw, Instant::now());
    }

    /// A sample that arrived at `at` (live: the subscriber's callback, or the replay's schedule),
    /// from when its pose's lateness counts.
    pub fn push_imu_arrived(&mut self, raw: &RawImu, at: Instant) {
        let t = raw.t();
        if let Some(l) = self.latency.as_mut() {
            l.arrived(t, at);
        }
        if t.is_finite() {
            self.t_first.get_or_insert(t);
            self.t_last = Some(t);
        }
        for s in self.sanitizer.push(raw, self.nav.anomalies_mut()) {
            self.t_clean_end = Some(s.t);
            // The clean time: a damaged stamp far ahead must not stop the sampling.
            self.memory.at(s.t);
            self.nav.clock_starts(s.t - s.dt);
            while self.held_fixes.front().is_some_and(|f| f.t <= s.t) {
                if let Some(f) = self.held_fixes.pop_front() {
                    self.nav.feed_gnss(&f);
                }
            }
            match self.visual.as_mut() {
                Some(v) => v.feed_imu(&mut self.nav, &s),
                None => self.nav.feed_imu(&s),
            }
        }
    }

    /// Writes what the navigator produced since the last call and returns it.
    pub fn drain(&mut self) -> Result<Drained, RunError> {
        let mut d = Drained::default();
        if let Some(v) = self.visual.as_mut() {
            for (t, kind, stats) in v.take_rows(false) {
                self.outputs.frame(t, kind, &stats)?;
            }
        }
        // A start without GNSS and without an origin is nowhere on the Earth until its first fix:
        // its poses go to trajectory.tum, gvins.nav (geodetic) starts with that fix.
        let frame = self.nav.frame().cloned();
        let events: Vec<NavEvent> = self.nav.drain_events().collect();
        for e in events {
            match e {
                NavEvent::State(s) => {
                    self.outputs.realtime(frame.as_ref(), &s)?;
                    if let Some(l) = self.latency.as_mut() {
                        l.written(s.t, Instant::now());
                    }
                    d.states.push(s);
                }
                NavEvent::Final(n) => {
                    self.outputs.keyframe(&n)?;
                    d.nodes.push(n);
                }
                NavEvent::Calibration { t, extrinsic, td, stereo } => self.outputs.calibration(t, &extrinsic, td, stereo.as_ref())?,
                NavEvent::MapPoint { id, p_w } => {
                    self.outputs.map_point(id, &p_w)?;
                    d.map_points.push((id, p_w));
                }
                NavEvent::Marginal(m) => self.outputs.marginal(&m)?,
                NavEvent::History(states) => Outputs::history(&self.opts.out, &states)?,
                NavEvent::FrameTransform { t, yaw, t_gw, yaw_std, fixes, stage } => {
                    self.outputs.frame_transform(t, yaw, &t_gw, yaw_std, fixes, stage.as_str())?
                }
            }
        }
        Ok(d)
    }

    /// The newest INS time, else the newest IMU stamp.
    pub fn time(&self) -> f64 {
        self.nav.ins_state().map(|s| s.t).or(self.t_last).unwrap_or(0.0)
    }

    pub fn keyframes_written(&self) -> usize {
        self.outputs.keyframe_count
    }

    pub fn out_dir(&self) -> &Path {
        &self.opts.out
    }

    /// Ends the run: the last frame, the window's last nodes, every file flushed, summary.json.
    pub fn finish(mut self) -> Result<Summary, RunError> {
        // Fixes stamped well after the IMU ended are never reached: say so rather than lose them.
        let end = self.t_clean_end;
        for f in self.held_fixes.iter().filter(|f| end.is_some_and(|e| f.t > e + 1.0)) {
            self.nav.anomalies_mut().record(AnomalyKind::GnssAfterImuEnd, || {
                format!("GNSS fix at t={} comes after the IMU data ended (a damaged stamp or a shorter IMU log); unused", f.t)
            });
        }
        let (mut frames, mut frontend_ms, mut dropped, mut frontend_panicked) = (0, Stat::default(), 0, false);
        if let Some(mut v) = self.visual.take() {
            if let Some(w) = v.finish(&mut self.nav)? {
                // The camera's reading of a bag the IMU's reading already found damaged meets the same
                // damage: one count, and its own figures only in the log.
                if self.nav.anomalies_mut().count(AnomalyKind::BagDamaged) == 0 {
                    self.nav.anomalies_mut().record(AnomalyKind::BagDamaged, || w.clone());
                } else {
                    log::info!("camera: {w}");
                }
            }
            for (t, kind, stats) in v.take_rows(true) {
                self.outputs.frame(t, kind, &stats)?;
            }
            (frames, frontend_ms, dropped, frontend_panicked) = (v.frames, Stat::of(&v.frontend_ms), v.dropped, v.panicked);
        }
        self.nav.finish();
        self.drain()?;
        self.outputs.flush()?;
        if !self.nav.initialized() {
            log::warn!("the initialization did not complete: {}", self.nav.init_status());
        }
        let stats = self.nav.stats();
        let summary = Summary {
            mode: self.opts.mode.name().into(),
            imu_samples: self.received.0,
            gnss_fixes: self.received.1,
            gnss_used: stats.gnss_used,
            frames,
            keyframes: self.outputs.keyframe_count,
            realtime_poses: self.outputs.realtime_count,
            init_time_s: stats.init_done_t.zip(stats.first_imu_t).map(|(a, b)| a - b),
            init_method: stats.init_method.map(str::to_string),
            init_heading_std_deg: stats.init_heading_std.map(f64::to_degrees),
            wall_s: self.wall.elapsed().as_secs_f64(),
            data_s: self.t_last.zip(self.t_first).map(|(l, f)| l - f).unwrap_or(0.0),
            frontend_ms,
            fgo_ms: Stat::of(&stats.fgo_ms),
            landmarks_per_keyframe: MinMean::of(&stats.landmarks_per_keyframe),
            reprojection_std_px: (!stats.reprojection_std_px.is_empty()).then(|| Stat::of(&stats.reprojection_std_px)),
            dropped_frames: dropped + self.dropped_outside,
            output_latency_ms: self.latency.as_ref().and_then(LatencyRecorder::summary),
            anomalies: self.nav.anomalies().by_name(),
            origin: self.nav.frame().map(|f| [f.origin.lat.to_degrees(), f.origin.lon.to_degrees(), f.origin.h]),
            history: stats.history.clone(),
            dropouts: (stats.dropouts != Default::default()).then(|| stats.dropouts.clone()),
            // The final full-graph solve's own peak is over by now: in peak_rss_mb, not peak_anon_mb.
            memory: self.memory.finish(),
            interrupted: false,
            frontend_panicked,
        };
        summary.write(&self.opts.out)?;
        Ok(summary)
    }
}
