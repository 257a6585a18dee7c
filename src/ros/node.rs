//! `icgvins ros`: the live ROS 1 node. Subscribers convert `sensor_msgs/Imu`, `NavSatFix`, `Image`
//! and `CompressedImage` at the edge and hand them over through bounded channels; one estimator loop
//! runs the same navigator and front end as a replay (real time: frames the front end cannot keep up
//! with are dropped and counted). It publishes `nav_msgs/Odometry` for every IMU sample, the window's
//! path, the landmarks and the world -> body transform, and writes the replay's output files, flushed
//! completely when the node is stopped (SIGINT).
use super::msgs::{geometry_msgs, nav_msgs, sensor_msgs, std_msgs, tf2_msgs};
use super::seq_gaps::SeqGaps;
use super::tcpros_in;
use crate::anomaly::{Anomalies, AnomalyKind};
use crate::config::{Config, Mode};
use crate::estimator::state::Node;
use crate::imu::NavState;
use crate::measurements::RawImu;
use crate::pipeline::camera_feed::{CameraFeed, CameraMsg, Pairing};
use crate::pipeline::error::RunError;
use crate::pipeline::session::{Session, SessionOptions};
use crate::pipeline::summary::Summary;
use crossbeam_channel::{bounded, Receiver};
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Readings buffered between the subscribers and the estimator (about 10 s of 200 Hz IMU).
const QUEUE: usize = 2048;
const CAMERA_QUEUE: usize = 4;
/// Poses kept in the published path.
const PATH_LENGTH: usize = 5000;

enum Input {
    /// With when the callback got it (the pose's lateness counts from then) and how many of its
    /// publisher's messages were lost before it (`seq_gaps`).
    Imu(RawImu, Instant, u32),
    Gnss(crate::io::ros_msgs::NavSatFix, u32),
    /// (cam1?, the image).
    Image(bool, CameraMsg),
}

fn stamp(t: &rosrust::Time) -> f64 {
    crate::time::from_sec_nsec(t.sec.into(), t.nsec.into())
}

fn ros_time(t: f64) -> rosrust::Time {
    let t = t.max(0.0);
    rosrust::Time { sec: t.floor() as u32, nsec: ((t - t.floor()) * 1e9).round().min(999_999_999.0) as u32 }
}

fn header(t: f64, frame: &str) -> std_msgs::Header {
    std_msgs::Header { seq: 0, stamp: ros_time(t), frame_id: frame.into() }
}

fn pose_msg(s: &NavState) -> geometry_msgs::Pose {
    let q = s.q_wb.quaternion();
    geometry_msgs::Pose {
        position: geometry_msgs::Point { x: s.p_wb.x, y: s.p_wb.y, z: s.p_wb.z },
        orientation: geometry_msgs::Quaternion { x: q.i, y: q.j, z: q.k, w: q.w },
    }
}

fn odometry(s: &NavState) -> nav_msgs::Odometry {
    // The twist is in the child (body) frame, as nav_msgs/Odometry defines it.
    let v_b = s.q_wb.inverse() * s.v_wb;
    let mut o = nav_msgs::Odometry { header: header(s.t, "world"), child_frame_id: "body".into(), ..Default::default() };
    o.pose.pose = pose_msg(s);
    o.twist.twist.linear = geometry_msgs::Vector3 { x: v_b.x, y: v_b.y, z: v_b.z };
    o
}

fn transform(s: &NavState) -> tf2_msgs::TFMessage {
    let q = s.q_wb.quaternion();
    let t = geometry_msgs::TransformStamped {
        header: header(s.t, "world"),
        child_frame_id: "body".into(),
        transform: geometry_msgs::Transform {
            translation: geometry_msgs::Vector3 { x: s.p_wb.x, y: s.p_wb.y, z: s.p_wb.z },
            rotation: geometry_msgs::Quaternion { x: q.i, y: q.j, z: q.k, w: q.w },
        },
    };
    tf2_msgs::TFMessage { transforms: vec![t] }
}

struct Publishers {
    odometry: rosrust::Publisher<nav_msgs::Odometry>,
    path: rosrust::Publisher<nav_msgs::Path>,
    landmarks: rosrust::Publisher<sensor_msgs::PointCloud>,
    tf: rosrust::Publisher<tf2_msgs::TFMessage>,
    path_msg: nav_msgs::Path,
}

impl Publishers {
    fn new() -> Result<Self, RunError> {
        let e = |e: rosrust::error::Error| RunError::Ros(format!("cannot advertise: {e}"));
        Ok(Self {
            odometry: rosrust::publish("~odometry", 1000).map_err(e)?,
            path: rosrust::publish("~path", 10).map_err(e)?,
            landmarks: rosrust::publish("~landmarks", 10).map_err(e)?,
            tf: rosrust::publish("/tf", 1000).map_err(e)?,
            path_msg: nav_msgs::Path { header: header(0.0, "world"), poses: Vec::new() },
        })
    }

    fn realtime(&mut self, s: &NavState) {
        // A subscriber that went away is not an error of the estimator.
        let _ = self.odometry.send(odometry(s));
        let _ = self.tf.send(transform(s));
    }

    fn nodes(&mut self, nodes: &[Node]) {
        if nodes.is_empty() {
            return;
        }
        for n in nodes {
            let s = n.nav();
            self.path_msg.poses.push(geometry_msgs::PoseStamped { header: header(s.t, "world"), pose: pose_msg(&s) });
        }
        let excess = self.path_msg.poses.len().saturating_sub(PATH_LENGTH);
        self.path_msg.poses.drain(..excess);
        self.path_msg.header.stamp = ros_time(nodes[nodes.len() - 1].t);
        let _ = self.path.send(self.path_msg.clone());
    }

    /// The landmarks that left the map since the last message (as VINS-Fusion's margin cloud:
    /// rviz accumulates them with a decay time); the whole map each time grew without bound.
    fn landmarks(&mut self, map_points: &[(u64, crate::geometry::Vec3)], t: f64) {
        if map_points.is_empty() {
            return;
        }
        let points = map_points.iter().map(|(_, p)| geometry_msgs::Point32 { x: p.x as f32, y: p.y as f32, z: p.z as f32 }).collect();
        let _ = self.landmarks.send(sensor_msgs::PointCloud { header: header(t, "world"), points, channels: Vec::new() });
    }
}

fn image_of(m: &sensor_msgs::Image) -> CameraMsg {
    let image =
        crate::vision::GrayImage::from_raw(m.width as usize, m.height as usize, m.step as usize, &m.encoding, m.is_bigendian != 0, &m.data)
            .map_err(|e| e.to_string());
    CameraMsg::mono(stamp(&m.header.stamp), image)
}

fn compressed_of(m: &sensor_msgs::CompressedImage) -> CameraMsg {
    CameraMsg::mono(stamp(&m.header.stamp), crate::vision::decode_compressed(&m.data).map_err(|e| e.to_string()))
}

/// Where an image topic's images stand beside the camera's other topic.
enum Source {
    /// The only topic of its camera.
    Only,
    /// The raw topic: sets the flag once an image came.
    Raw(Arc<AtomicBool>),
    /// `<topic>/compressed`: its images are taken while the flag is not set.
    CompressedUnlessRaw(Arc<AtomicBool>),
}

/// One image topic's subscriber: what it hands the estimator loop, and what it counts.
struct ImageIn {
    second: bool,
    source: Source,
    tx: crossbeam_channel::Sender<(bool, CameraMsg)>,
    dropped: Arc<AtomicUsize>,
    lost: Arc<AtomicUsize>,
    gaps: Mutex<SeqGaps>,
}

impl ImageIn {
    /// The image numbered `seq` from `publisher`: the numbers skipped before it are counted lost,
    /// and it is queued (converted only then), or dropped when the queue is full (real time).
    fn take(&self, publisher: &str, seq: u32, convert: impl FnOnce() -> CameraMsg) {
        match &self.source {
            Source::Only => {}
            Source::Raw(seen) => seen.store(true, Ordering::Relaxed),
            Source::CompressedUnlessRaw(seen) if seen.load(Ordering::Relaxed) => return,
            Source::CompressedUnlessRaw(_) => {}
        }
        let skipped = self.gaps.lock().map(|mut g| g.arrived(publisher, seq)).unwrap_or(0);
        self.lost.fetch_add(skipped as usize, Ordering::Relaxed);
        if self.tx.is_full() || self.tx.try_send((self.second, convert())).is_err() {
            self.dropped.fetch_add(1, Ordering::Relaxed);
        }
    }
}

fn ros_log(level: log::Level, text: &str, file: &str, line: u32) {
    use rosrust::msg::rosgraph_msgs::Log;
    let level = match level {
        log::Level::Error => Log::ERROR,
        log::Level::Warn => Log::WARN,
        log::Level::Info => Log::INFO,
        log::Level::Debug | log::Level::Trace => Log::DEBUG,
    };
    rosrust::log(level, text.to_string(), file, line);
}

/// Runs the node until ROS shuts it down (SIGINT, `rosnode kill`, the master gone).
pub fn run(cfg: &Config, out: &Path, mode: Mode) -> Result<Summary, RunError> {
    let wall = Instant::now();
    rosrust::try_init_with_options("icgvins", true)
        .map_err(|e| RunError::Ros(format!("cannot reach the ROS master (is roscore running, ROS_MASTER_URI set?): {e}")))?;
    // From here on the log goes to rosout (and the terminal, as rosrust prints it).
    crate::logging::route_to(ros_log);
    let (tx, rx) = bounded::<Input>(QUEUE);
    // (cam1?, message): a stereo pair's two topics share the queue and are paired by stamp.
    let (cam_tx, cam_rx) = bounded::<(bool, CameraMsg)>(CAMERA_QUEUE);
    let sub_err = |topic: &str| {
        let topic = topic.to_string();
        move |e: rosrust::error::Error| RunError::Ros(format!("cannot subscribe to {topic}: {e}"))
    };
    let own_sub_err = |topic: &str| {
        let topic = topic.to_string();
        move |e: String| RunError::Ros(format!("cannot subscribe to {topic}: {e}"))
    };
    let imu_tx = tx.clone();
    // Called from one reader thread per publisher: the lock is held only for the count.
    let imu_gaps = Mutex::new(SeqGaps::default());
    // IMU and GNSS through the node's own TCPROS reader (`tcpros_in`), which waits where rosrust's
    // subscriber would drop; the images through rosrust, dropped when the estimator is behind anyway.
    let _imu = tcpros_in::subscribe(&cfg.imu_topic, move |m: sensor_msgs::Imu, publisher: &str| {
        let lost = imu_gaps.lock().map(|mut g| g.arrived(publisher, m.header.seq)).unwrap_or(0);
        let (w, a) = (m.angular_velocity, m.linear_acceleration);
        let raw = RawImu::Rate {
            t: stamp(&m.header.stamp),
            gyro: crate::geometry::Vec3::new(w.x, w.y, w.z),
            accel: crate::geometry::Vec3::new(a.x, a.y, a.z),
        };
        let _ = imu_tx.send(Input::Imu(raw, Instant::now(), lost));
    })
    .map_err(own_sub_err(&cfg.imu_topic))?;
    let gnss_tx = tx.clone();
    let gnss_gaps = Mutex::new(SeqGaps::default());
    let _gnss = tcpros_in::subscribe(&cfg.gnss_topic, move |m: sensor_msgs::NavSatFix, publisher: &str| {
        let lost = gnss_gaps.lock().map(|mut g| g.arrived(publisher, m.header.seq)).unwrap_or(0);
        // Into the bag reader's message type, so that one conversion (ros_convert::gnss) serves both.
        let fix = crate::io::ros_msgs::NavSatFix {
            header: crate::io::ros_msgs::Header { seq: m.header.seq, stamp: stamp(&m.header.stamp), frame_id: m.header.frame_id },
            status: m.status.status,
            service: m.status.service,
            latitude: m.latitude,
            longitude: m.longitude,
            altitude: m.altitude,
            position_covariance: m.position_covariance,
            position_covariance_type: m.position_covariance_type,
        };
        let _ = gnss_tx.send(Input::Gnss(fix, lost));
    })
    .map_err(own_sub_err(&cfg.gnss_topic))?;
    drop(tx);
    let visual = mode != Mode::Gins;
    // Images the estimator was too far behind to take: dropped here, counted into summary.json.
    // Images rosrust's subscriber dropped before the callback (its connection queue full while
    // the process was starved of CPU): found from each topic's numbering, counted as `image_lost`.
    let (dropped, lost) = (Arc::new(AtomicUsize::new(0)), Arc::new(AtomicUsize::new(0)));
    let image_in = |second: bool, source: Source| ImageIn {
        second,
        source,
        tx: cam_tx.clone(),
        dropped: dropped.clone(),
        lost: lost.clone(),
        gaps: Mutex::new(SeqGaps::default()),
    };
    // A camera driver through image_transport publishes `<topic>/compressed` beside the raw topic
    // (when the plugin is installed, as it usually is): the compressed images are taken only
    // while no raw one has come, else every frame would come twice and be decoded for nothing.
    let raw_seen = Arc::new(AtomicBool::new(false));
    let (_img, _cimg) = if visual {
        let cam0 = image_in(false, Source::Raw(raw_seen.clone()));
        let img = rosrust::subscribe_with_ids(&cfg.image_topic, 2, move |m: sensor_msgs::Image, publisher: &str| {
            cam0.take(publisher, m.header.seq, || image_of(&m))
        })
        .map_err(sub_err(&cfg.image_topic))?;
        let compressed_topic = format!("{}/compressed", cfg.image_topic);
        let cam0c = image_in(false, Source::CompressedUnlessRaw(raw_seen.clone()));
        let cimg = rosrust::subscribe_with_ids(&compressed_topic, 2, move |m: sensor_msgs::CompressedImage, publisher: &str| {
            cam0c.take(publisher, m.header.seq, || compressed_of(&m))
        })
        .map_err(sub_err(&compressed_topic))?;
        (Some(img), Some(cimg))
    } else {
        (None, None)
    };
    let _img1 = match (visual, cfg.cam1.is_some()) {
        (true, true) => {
            let cam1 = image_in(true, Source::Only);
            let sub = rosrust::subscribe_with_ids(&cfg.image1_topic, 2, move |m: sensor_msgs::Image, publisher: &str| {
                cam1.take(publisher, m.header.seq, || image_of(&m))
            })
            .map_err(sub_err(&cfg.image1_topic))?;
            Some(sub)
        }
        _ => None,
    };
    drop(cam_tx);
    let mut pubs = Publishers::new()?;
    log::info!(
        "{} mode, listening on {} {} {}; writing to {}",
        mode.name(),
        cfg.imu_topic,
        cfg.gnss_topic,
        if visual { cfg.image_topic.as_str() } else { "(no camera)" },
        out.display()
    );
    let opts = SessionOptions { mode, live: true, out: out.to_path_buf() };
    let mut session = Session::new(cfg, opts, visual.then(CameraFeed::pushed), Anomalies::default(), wall)?;
    let pairing = (visual && cfg.cam1.is_some()).then(Pairing::default);
    estimate(&mut session, &rx, &cam_rx, pairing, &lost, &mut pubs)?;
    log::info!("shutting down; writing the outputs");
    session.count_dropped_frames(dropped.load(Ordering::Relaxed));
    let t = session.time();
    session.count_lost(AnomalyKind::ImageLost, lost.swap(0, Ordering::Relaxed) as u32, t);
    session.finish()
}

/// The estimator loop: readings from the subscribers into the session, what it produced out to the
/// publishers, until ROS shuts down or the subscribers are gone.
fn estimate(
    session: &mut Session,
    rx: &Receiver<Input>,
    cam_rx: &Receiver<(bool, CameraMsg)>,
    mut pairing: Option<Pairing>,
    lost_images: &AtomicUsize,
    pubs: &mut Publishers,
) -> Result<(), RunError> {
    let mut cam_rx = cam_rx.clone();
    while rosrust::is_ok() {
        let input = crossbeam_channel::select! {
            recv(rx) -> m => match m {
                Ok(i) => i,
                Err(_) => break,
            },
            recv(cam_rx) -> m => match m {
                Ok((second, img)) => Input::Image(second, img),
                Err(_) => {
                    // No camera (gins) or its subscribers are gone: a closed channel would be
                    // ready for ever.
                    cam_rx = crossbeam_channel::never();
                    continue;
                }
            },
            default(Duration::from_millis(100)) => continue,
        };
        match input {
            Input::Gnss(m, lost) => {
                session.count_received(0, 1);
                session.count_lost(AnomalyKind::GnssLost, lost, m.header.stamp);
                session.push_fix_with(|an| crate::io::ros_convert::gnss(&m, an));
            }
            Input::Imu(raw, at, lost) => {
                session.count_received(1, 0);
                session.count_lost(AnomalyKind::ImuLost, lost, raw.t());
                session.push_imu_arrived(&raw, at);
            }
            Input::Image(second, img) => {
                let lost = lost_images.swap(0, Ordering::Relaxed);
                session.count_lost(AnomalyKind::ImageLost, lost as u32, img.t);
                match pairing.as_mut() {
                    Some(p) => p.push(second, img.t, img.image).into_iter().for_each(|m| session.push_image(m)),
                    None => session.push_image(img),
                }
            }
        }
        let d = session.drain()?;
        for s in &d.states {
            pubs.realtime(s);
        }
        pubs.nodes(&d.nodes);
        pubs.landmarks(&d.map_points, session.time());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn image_in(queue: usize) -> (ImageIn, Receiver<(bool, CameraMsg)>) {
        let (tx, rx) = bounded(queue);
        (source_in(Source::Only, tx), rx)
    }

    fn source_in(source: Source, tx: crossbeam_channel::Sender<(bool, CameraMsg)>) -> ImageIn {
        let counts = (Arc::new(AtomicUsize::new(0)), Arc::new(AtomicUsize::new(0)));
        ImageIn { second: true, source, tx, dropped: counts.0, lost: counts.1, gaps: Mutex::new(SeqGaps::default()) }
    }

    #[test]
    fn compressed_images_are_taken_only_until_raw_ones_come() {
        let (tx, rx) = bounded(8);
        let seen = Arc::new(AtomicBool::new(false));
        let raw = source_in(Source::Raw(seen.clone()), tx.clone());
        let compressed = source_in(Source::CompressedUnlessRaw(seen), tx);
        let mut decoded = 0;
        compressed.take("/driver", 1, || {
            decoded += 1;
            msg(1.0)
        });
        raw.take("/driver", 1, || msg(1.0));
        raw.take("/driver", 2, || msg(2.0));
        // From here the compressed copies are not decoded, queued or counted (their numbering
        // skips, unseen, are not losses either).
        for seq in [2, 5] {
            compressed.take("/driver", seq, || {
                decoded += 1;
                msg(seq as f64)
            });
        }
        let queued: Vec<f64> = rx.try_iter().map(|(_, m)| m.t).collect();
        assert_eq!((queued, decoded), (vec![1.0, 1.0, 2.0], 1));
        assert_eq!((compressed.lost.load(Ordering::Relaxed), compressed.dropped.load(Ordering::Relaxed)), (0, 0));
    }

    fn msg(t: f64) -> CameraMsg {
        CameraMsg::mono(t, Err("not decoded in this test".into()))
    }

    #[test]
    fn images_missing_from_the_numbering_are_counted_lost_and_a_full_queue_drops() {
        let (cam, rx) = image_in(2);
        // 3 and 4 never came (rosrust dropped them); then the queue holds two and drops the rest.
        for seq in [1, 2, 5] {
            cam.take("/rosbag", seq, || msg(seq as f64));
            if seq < 5 {
                assert!(rx.try_recv().is_ok());
            }
        }
        assert_eq!((cam.lost.load(Ordering::Relaxed), cam.dropped.load(Ordering::Relaxed)), (2, 0));
        let mut converted = 0;
        cam.take("/rosbag", 6, || {
            converted += 1;
            msg(6.0)
        });
        cam.take("/rosbag", 7, || {
            converted += 1;
            msg(7.0)
        });
        // The queue (5, 6) was full for 7: dropped, and not converted.
        assert_eq!((cam.lost.load(Ordering::Relaxed), cam.dropped.load(Ordering::Relaxed), converted), (2, 1, 1));
        let queued: Vec<(bool, f64)> = rx.try_iter().map(|(second, m)| (second, m.t)).collect();
        assert_eq!(queued, vec![(true, 5.0), (true, 6.0)]);
    }
}
