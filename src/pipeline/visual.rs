//! The camera side of a replay. The front end runs on its own thread: each image goes to it with the
//! INS prior at its time, and its keyframes come back to the navigator, which inserts them as nodes
//! at their own time (the IMU went on meanwhile) and hands them to the optimizer thread while the
//! front end works on the next image. The window's verdicts (culled, marginalized and refined
//! landmarks) go back with the next job. A keyframe's corner detection runs after its result went
//! out, while the window optimizes it; its new corners come with the next frame's result and join
//! the keyframe's node before that frame (they have no landmark yet, so the optimization did not
//! need them).
//!
//! Deterministic (the default): the result of frame k is always taken before frame k+1 is sent and
//! before any later node, the navigator waits for each optimization, and frame k+1 gets the verdicts
//! of frame k-1; so the files are the same on every run while the front end and the optimizer
//! overlap. Real time (`--realtime`, the ROS node): the INS thread never waits for the front end. A
//! frame that arrives while the front end is still busy waits in one slot and goes when it is free
//! (a newer frame replaces it, and the older is dropped and counted); one that arrives while the
//! window optimizer is behind by `FRAME_BACKLOG` jobs is dropped and counted; results are taken when
//! they are ready, and the INS goes on during each optimization (its outcome is applied when it
//! comes, the jobs behind it queued).
use super::camera_feed::{CameraFeed, CameraMsg};
use super::error::RunError;
use crate::anomaly::AnomalyKind;
use crate::config::Config;
use crate::estimator::navigator::{Navigator, FRAME_BACKLOG};
use crate::frontend::stereo::{StereoOptions, StereoRig};
use crate::frontend::{FrameOutput, FrameStats, Frontend, FrontendConfig, LateDetection};
use crate::geometry::Extrinsic;
use crate::geometry::{Quat, Vec3};
use crate::measurements::{FrameFeedback, FrameKind};
use crate::time::{same_time, SAME_TIME_S};
use crate::vision::{GrayImage, ImageError, OpenCvOps};
use crossbeam_channel::{bounded, Receiver, Sender, TryRecvError};
use std::collections::HashSet;
use std::thread::JoinHandle;

/// Longer than this between two images is a camera that stopped (a cable, a driver), counted.
const CAMERA_GAP_S: f64 = 1.0;

/// The OpenCV operations with the config's LK, corner and CLAHE settings.
pub(crate) fn image_ops(c: &FrontendConfig) -> OpenCvOps {
    OpenCvOps { window: c.lk_window, levels: c.lk_levels, back_levels: c.back_levels(), quality: c.corner_quality, clahe: c.clahe }
}

struct Job {
    t: f64,
    img: GrayImage,
    img1: Option<GrayImage>,
    prior: Option<(Quat, Vec3)>,
    extrinsic: Option<Extrinsic>,
    feedback: Option<FrameFeedback>,
}

/// A frame before it goes to the front end (live: while it waits for the front end to be free).
struct Held {
    t: f64,
    img: GrayImage,
    img1: Option<GrayImage>,
    prior: Option<(Quat, Vec3)>,
    extrinsic: Option<Extrinsic>,
}

/// A frame's result, and the corner detection of the frame before it, which the front end ran after
/// that frame's result went out (while the window optimized it).
struct JobResult {
    t: f64,
    out: Result<FrameOutput, ImageError>,
    late: Option<LateDetection>,
}

/// Fault injection for the tests of a dying front end: the thread panics at this frame (1-based).
/// Read once at start; unset in normal use.
const PANIC_AT_FRAME_ENV: &str = "ICGVINS_INJECT_FRONTEND_PANIC_AT";

fn front_end_thread(mut fe: Frontend<OpenCvOps>, jobs: Receiver<Job>, results: Sender<JobResult>) {
    let mut late = None;
    let panic_at: Option<usize> = std::env::var(PANIC_AT_FRAME_ENV).ok().and_then(|v| v.parse().ok());
    for (k, job) in jobs.into_iter().enumerate() {
        if panic_at == Some(k + 1) {
            panic!("{PANIC_AT_FRAME_ENV}: injected front-end panic at frame {}", k + 1);
        }
        if let Some(fb) = job.feedback {
            fe.remove(&fb.removed.iter().copied().collect::<HashSet<u64>>());
            fe.retire(&fb.retired.iter().copied().collect::<HashSet<u64>>());
            fe.update_landmarks(&fb.points);
        }
        if let Some(ex) = job.extrinsic {
            fe.extrinsic = ex;
        }
        let out = fe.process_deferred_pair(job.t, &job.img, job.img1.as_ref(), job.prior);
        if results.send(JobResult { t: job.t, out, late: late.take() }).is_err() {
            return;
        }
        late = fe.detect_pending();
    }
}

pub struct VisualRunner {
    feed: CameraFeed,
    next: Option<CameraMsg>,
    jobs: Option<Sender<Job>>,
    results: Receiver<JobResult>,
    worker: Option<JoinHandle<()>>,
    in_flight: bool,
    /// Live: the frame that came while the front end was busy, handed over when it is free.
    held: Option<Held>,
    /// The time of the frame at the front end.
    in_flight_t: Option<f64>,
    /// The front-end thread has ended before the run (counted once).
    stopped: bool,
    /// It ended by a panic: the run fails once its outputs are written.
    pub panicked: bool,
    realtime: bool,
    td0: f64,
    last_t: Option<f64>,
    /// The INS poses of the last `HISTORY_S` (t, q_wb, p_wb): a frame that arrives after the IMU
    /// passed its time (live, a large message behind small ones) gets its prior at its own time.
    history: std::collections::VecDeque<(f64, Quat, Vec3)>,
    pub frames: usize,
    pub keyframes: usize,
    pub dropped: usize,
    pub frontend_ms: Vec<f64>,
    /// Per-frame statistics not yet written to frontend.csv (`take_rows`).
    log: Vec<(f64, FrameKind, FrameStats)>,
    /// With `cam1`: its image size.
    stereo: Option<(usize, usize)>,
}

/// How far back the INS poses are kept for late frames (s).
const HISTORY_S: f64 = 2.0;

impl VisualRunner {
    /// Starts the front-end thread.
    pub fn new(cfg: &Config, feed: CameraFeed, realtime: bool) -> Result<Self, RunError> {
        let (camera, ex) = cfg.camera()?;
        let td0 = cfg.cam0.as_ref().map(|c| c.td_b_c).unwrap_or(0.0);
        let ops = image_ops(&cfg.frontend);
        let mut fe = Frontend::new(ops, camera.clone(), ex, cfg.frontend_options());
        let stereo = cfg.camera1()?;
        if let Some((cam1, ex1)) = stereo.clone() {
            fe = fe.with_stereo(StereoRig::new(camera, &ex, cam1, &ex1), StereoOptions::default());
        }
        let (jobs, job_rx) = bounded::<Job>(1);
        let (res_tx, results) = bounded::<JobResult>(1);
        let worker = std::thread::Builder::new()
            .name("front-end".into())
            .spawn(move || {
                crate::thread_priority::step_back(crate::thread_priority::Worker::Pipeline, realtime);
                front_end_thread(fe, job_rx, res_tx)
            })
            .map_err(|e| RunError::Thread(format!("cannot start the front-end thread: {e}")))?;
        Ok(Self {
            feed,
            next: None,
            jobs: Some(jobs),
            results,
            worker: Some(worker),
            in_flight: false,
            held: None,
            in_flight_t: None,
            stopped: false,
            panicked: false,
            realtime,
            td0,
            last_t: None,
            history: std::collections::VecDeque::new(),
            frames: 0,
            keyframes: 0,
            dropped: 0,
            frontend_ms: Vec::new(),
            log: Vec::new(),
            stereo: stereo.map(|(c, _)| (c.width as usize, c.height as usize)),
        })
    }

    /// Live: an image as it arrives.
    pub fn push(&mut self, msg: CameraMsg) {
        self.feed.push(msg);
    }

    /// IMU-clock time of the next image (`t_cam + td`, td as estimated now), waiting for the reader.
    pub fn next_time(&mut self, nav: &Navigator) -> Option<f64> {
        if self.next.is_none() {
            self.next = self.feed.recv();
        }
        let td = nav.camera_calibration().map(|c| c.1).unwrap_or(self.td0);
        self.next.as_ref().map(|m| m.t + td)
    }

    /// The front end's result, if one is out (waiting for it when `block`). (Not `recv_timeout` with
    /// a zero timeout: that parks the thread, measured at 1 ms a call on the INS thread.)
    fn take_result(&mut self, block: bool) -> Option<JobResult> {
        if !self.in_flight {
            return None;
        }
        let r = if block {
            self.results.recv().ok()
        } else {
            match self.results.try_recv() {
                Ok(r) => Some(r),
                Err(TryRecvError::Empty) => return None,
                Err(TryRecvError::Disconnected) => None,
            }
        };
        self.in_flight_t = None;
        self.in_flight = false;
        r
    }

    /// Inserts a front-end result as a node (the optimization runs here), after completing the
    /// previous frame with its late detection.
    fn insert(&mut self, nav: &mut Navigator, JobResult { t, out: res, late }: JobResult) {
        if let Some(late) = late {
            if let (Some(log), Some(ms)) = (self.log.last_mut(), self.frontend_ms.last_mut()) {
                log.2.new = late.new;
                log.2.features = late.features;
                log.2.detect_ms += late.detect_ms;
                log.2.total_ms += late.detect_ms;
                *ms += late.detect_ms;
            }
            if late.keyframe {
                nav.add_late_observations(&late.observations);
            }
        }
        let out = match res {
            Ok(o) => o,
            Err(e) => {
                nav.anomalies_mut().record(AnomalyKind::ImageUnusable, || format!("image at t={t:.3}: {e}; skipped"));
                return;
            }
        };
        self.frames += 1;
        self.frontend_ms.push(out.stats.total_ms);
        self.log.push((out.t, out.kind, out.stats));
        if out.kind == FrameKind::Keyframe {
            self.keyframes += 1;
        }
        if !nav.add_frame(&out) {
            self.dropped += 1;
            nav.anomalies_mut().record(AnomalyKind::FrameLate, || format!("frame at t={t:.3} came after a later node; dropped"));
        }
    }

    fn collect(&mut self, nav: &mut Navigator, block: bool) {
        if let Some(r) = self.take_result(block) {
            self.insert(nav, r);
        }
    }

    /// Before the IMU is fed up to `t`: a frame still at the front end is inserted first if a node
    /// would come after it (deterministic mode), or taken if ready (real time).
    pub fn before_imu(&mut self, nav: &mut Navigator, t: f64) {
        if self.realtime {
            if let Some(r) = self.take_result(false) {
                // The front end is free: the frame waiting for it goes first, then the result.
                if let Some(h) = self.held.take() {
                    self.dispatch(nav, h);
                }
                self.insert(nav, r);
            }
            self.tell_frame_out(nav);
        } else if self.in_flight && nav.node_due_by(t) {
            self.collect(nav, true);
        }
    }

    /// The next image, at the navigator's current time `t` (its IMU-clock time).
    pub fn on_image(&mut self, nav: &mut Navigator, t: f64) {
        let Some(msg) = self.next.take() else { return };
        if !t.is_finite() {
            nav.anomalies_mut().record(AnomalyKind::ImageBadStamp, || format!("image stamp {} is not a number; skipped", msg.t));
            return;
        }
        for _ in 0..msg.lone1 {
            nav.anomalies_mut().record(AnomalyKind::StereoUnpaired, || {
                format!("a cam1 image before t={:.3} had no cam0 image at its stamp; dropped", msg.t)
            });
        }
        let img = match msg.image {
            Ok(i) => i,
            Err(e) => {
                nav.anomalies_mut().record(AnomalyKind::ImageUndecodable, || format!("image at t={:.3}: {e}; skipped", msg.t));
                return;
            }
        };
        let img1 = self.stereo.and_then(|size| match msg.image1 {
            Some(Ok(i)) => match i.check_usable(size) {
                Ok(()) => Some(i),
                Err(e) => {
                    nav.anomalies_mut()
                        .record(AnomalyKind::ImageUnusable, || format!("cam1 image at t={:.3}: {e}; the frame goes mono", msg.t));
                    None
                }
            },
            Some(Err(e)) => {
                nav.anomalies_mut()
                    .record(AnomalyKind::ImageUndecodable, || format!("cam1 image at t={:.3}: {e}; the frame goes mono", msg.t));
                None
            }
            None => {
                nav.anomalies_mut()
                    .record(AnomalyKind::StereoUnpaired, || format!("image at t={:.3} came without its cam1 partner; used mono", msg.t));
                None
            }
        });
        if self.last_t.map(|l| t <= l).unwrap_or(false) {
            nav.anomalies_mut()
                .record(AnomalyKind::ImageTimeBackwards, || format!("image at t={:.3} is not after the previous one; skipped", msg.t));
            return;
        }
        if let Some(l) = self.last_t.filter(|l| t - l > CAMERA_GAP_S) {
            nav.anomalies_mut()
                .record(AnomalyKind::ImageGap, || format!("no image for {:.1} s before t={t:.3}; the INS and GNSS carried it", t - l));
        }
        self.last_t = Some(t);
        let frame = Held { t, img, img1, prior: self.prior_at(nav, t), extrinsic: nav.camera_calibration().map(|c| c.0) };
        if self.realtime {
            // Live, the INS thread never waits for the front end (nor, through it, the optimizer):
            // a frame that finds the front end busy waits for it in one slot (a newer frame takes
            // the slot, the older is dropped); one that finds the optimizer behind by more than
            // the frames is not tracked. Both counted as dropped.
            let previous = self.take_result(false);
            if nav.optimizer_backlog() >= FRAME_BACKLOG {
                self.dropped += 1;
            } else if self.in_flight {
                self.dropped += usize::from(self.held.replace(frame).is_some());
            } else {
                self.dispatch(nav, frame);
            }
            if let Some(r) = previous {
                self.insert(nav, r);
            }
            self.tell_frame_out(nav);
            return;
        }
        let previous = self.take_result(true);
        self.dispatch(nav, frame);
        // The previous frame's optimization runs while the front end works on this one.
        if let Some(r) = previous {
            self.insert(nav, r);
        }
    }

    /// Live: the navigator hears which frame is out, so that a fix after it waits for it.
    fn tell_frame_out(&self, nav: &mut Navigator) {
        nav.set_frame_out(self.in_flight_t.or(self.held.as_ref().map(|h| h.t)));
    }

    /// Hands a frame to the front end, with what the window decided since the last one.
    fn dispatch(&mut self, nav: &mut Navigator, f: Held) {
        if self.worker.as_ref().is_some_and(|w| w.is_finished()) {
            // The front end died (a panic): the frame cannot be tracked. Counted once as the
            // stop, every frame as dropped; the INS and GNSS go on.
            if !self.stopped {
                self.stopped = true;
                nav.anomalies_mut().record(AnomalyKind::FrontendStopped, || {
                    format!("the front-end thread stopped at t={:.3}; the run goes on without the camera", f.t)
                });
            }
            self.dropped += 1;
            return;
        }
        let job = Job { t: f.t, img: f.img, img1: f.img1, prior: f.prior, extrinsic: f.extrinsic, feedback: nav.take_feedback() };
        if let Some(tx) = &self.jobs {
            self.in_flight = tx.send(job).is_ok();
            self.in_flight_t = self.in_flight.then_some(f.t);
            // The thread is gone but not yet seen finished: this frame is lost with it.
            self.dropped += usize::from(!self.in_flight);
        }
    }

    /// The INS pose at `t`: the current one, or interpolated in the history when the INS is past `t`.
    fn prior_at(&self, nav: &Navigator, t: f64) -> Option<(Quat, Vec3)> {
        let now = nav.ins_state()?;
        if now.t <= t + SAME_TIME_S {
            return Some((now.q_wb, now.p_wb));
        }
        let k = self.history.iter().position(|h| h.0 >= t)?;
        let b = self.history[k];
        if k == 0 {
            return same_time(b.0, t).then_some((b.1, b.2));
        }
        let a = self.history[k - 1];
        let w = ((t - a.0) / (b.0 - a.0).max(1e-12)).clamp(0.0, 1.0);
        Some((a.1.slerp(&b.1, w), a.2 + (b.2 - a.2) * w))
    }

    fn remember(&mut self, nav: &Navigator) {
        if let Some(s) = nav.ins_state() {
            if self.history.back().map(|h| s.t > h.0).unwrap_or(true) {
                self.history.push_back((s.t, s.q_wb, s.p_wb));
            }
            while self.history.front().map(|h| s.t - h.0 > HISTORY_S).unwrap_or(false) {
                self.history.pop_front();
            }
        }
    }

    /// The per-frame rows (`frontend.csv`) that are final: all but the newest, which the next
    /// frame's late detection may still complete; `all` at the end.
    pub fn take_rows(&mut self, all: bool) -> Vec<(f64, FrameKind, FrameStats)> {
        let keep = usize::from(!all).min(self.log.len());
        let n = self.log.len() - keep;
        self.log.drain(..n).collect()
    }

    /// One clean IMU sample with the images inside it: the INS is brought to each image time for its
    /// prior, and a frame still at the front end is inserted before a later node.
    pub fn feed_imu(&mut self, nav: &mut Navigator, s: &crate::imu::ImuSample) {
        let mut rest = *s;
        while let Some(t_img) = self.next_time(nav) {
            if t_img > rest.t + crate::imu::sanitize::MAX_BRIDGE_S {
                // A stamp thrown far ahead (a damaged message): waiting for the IMU to reach it would
                // hold back every image after it.
                nav.anomalies_mut().record(AnomalyKind::ImageTimeJump, || {
                    format!("image stamped {t_img:.3}, {:.1} s ahead of the IMU (a damaged stamp); skipped", t_img - rest.t)
                });
                self.next = None;
                continue;
            }
            if t_img > rest.t {
                break;
            }
            if t_img > rest.t - rest.dt + SAME_TIME_S {
                let head = rest.head(t_img);
                self.before_imu(nav, head.t);
                nav.feed_imu_head(&head);
                self.remember(nav);
                rest = rest.tail(t_img);
            }
            self.on_image(nav, t_img);
        }
        self.before_imu(nav, rest.t);
        nav.feed_imu(&rest);
        self.remember(nav);
    }

    /// Takes the last frame, stops the threads; the camera reader's warning (a damaged bag).
    pub fn finish(&mut self, nav: &mut Navigator) -> Result<Option<String>, RunError> {
        self.collect(nav, true);
        if let Some(h) = self.held.take() {
            self.dispatch(nav, h);
            self.collect(nav, true);
        }
        self.jobs = None;
        if let Some(w) = self.worker.take() {
            // A panic is not the run's end: the outputs are still written, then the caller fails.
            if w.join().is_err() {
                self.panicked = true;
                if !self.stopped {
                    self.stopped = true;
                    nav.anomalies_mut().record(AnomalyKind::FrontendStopped, || "the front-end thread panicked".into());
                }
            }
        }
        // Images the pushed queue lost before the front end saw them are dropped frames too, and
        // live, those read too late to be taken before the end.
        self.dropped += self.feed.dropped();
        if self.realtime {
            let td = nav.camera_calibration().map(|c| c.1).unwrap_or(self.td0);
            if let Some(now) = nav.ins_state() {
                self.dropped += usize::from(self.next.take().is_some_and(|m| m.t + td <= now.t));
                self.dropped += self.feed.unread_before(now.t - td);
            }
        }
        self.feed.finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_image_ops_defaults_are_the_config_sections() {
        let (a, b) = (image_ops(&FrontendConfig::default()), OpenCvOps::default());
        assert_eq!((a.window, a.levels, a.quality, a.clahe), (b.window, b.levels, b.quality, b.clahe));
    }
}
