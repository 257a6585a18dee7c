//! Replay of recorded data: a bag (IMU, GNSS and camera topics) or IMU and GNSS files, pushed into a
//! `Session` in time order. Deterministic by default (the same input always gives the same files);
//! `--realtime` paces the IMU at the data's rate and lets the front end drop frames.
use super::camera_feed::CameraFeed;
use super::error::RunError;
use super::progress::Progress;
use super::session::{Session, SessionOptions};
use super::summary::Summary;
use crate::anomaly::{Anomalies, AnomalyKind};
use crate::config::{Config, Mode};
use crate::io::bag::BagReader;
use crate::io::{euroc, i2nav, ros_convert, ros_msgs, IoError};
use crate::measurements::{GeodeticFix, RawImu};
use std::path::Path;
use std::time::Instant;

/// EuRoC CSV (rates, comma separated, ns stamps) or i2Nav text (increments, white space).
pub fn read_imu_file(path: &Path, anomalies: &mut Anomalies) -> Result<Vec<RawImu>, RunError> {
    let text_start = {
        use std::io::Read;
        let mut f = crate::io::text::open(path)?;
        let mut buf = [0u8; 4096];
        let n = f.get_mut().read(&mut buf).map_err(|e| IoError::read(path, e))?;
        String::from_utf8_lossy(&buf[..n]).into_owned()
    };
    let first = text_start.lines().map(str::trim).find(|l| !l.is_empty() && !l.starts_with('#') && !l.starts_with('%')).unwrap_or("");
    Ok(if first.contains(',') { euroc::read_imu(path, anomalies)? } else { i2nav::read_imu(path, anomalies)? })
}

/// IMU and GNSS text files (gins only: there is no camera).
pub fn run_files(cfg: &Config, imu_path: &Path, gnss_path: &Path, out: &Path, mode: Mode) -> Result<Summary, RunError> {
    if mode != Mode::Gins {
        return Err(RunError::Input(format!(
            "mode {} needs camera images, which come from a bag (--bag); with --imu/--gnss use --mode gins",
            mode.name()
        )));
    }
    let wall = Instant::now();
    let mut anomalies = Anomalies::default();
    let imu = read_imu_file(imu_path, &mut anomalies)?;
    let gnss = i2nav::read_gnss(gnss_path, &mut anomalies)?;
    if imu.is_empty() {
        return Err(IoError::content(imu_path, "no IMU data rows").into());
    }
    let received = (
        imu.len() + anomalies.count(AnomalyKind::ImuMalformedLine) as usize,
        gnss.len() + anomalies.count(AnomalyKind::GnssMalformedLine) as usize,
    );
    let session = Session::new(cfg, SessionOptions { mode, live: false, out: out.to_path_buf() }, None, anomalies, wall)?;
    replay(session, &imu, gnss, received, false)
}

/// An IMU or GNSS message of a bag, decoded.
enum BagItem {
    Imu(RawImu),
    Fix(Box<ros_msgs::NavSatFix>),
    Bad { is_gnss: bool, why: String },
}

/// A bag: the config's IMU and GNSS topics (sensor_msgs/Imu, sensor_msgs/NavSatFix), and for vins and
/// gvins its image topic (sensor_msgs/Image or CompressedImage), streamed.
pub fn run_bag(cfg: &Config, bag: &Path, out: &Path, mode: Mode, realtime: bool) -> Result<Summary, RunError> {
    if mode != Mode::Gins {
        cfg.camera()?;
    }
    let wall = Instant::now();
    let mut anomalies = Anomalies::default();
    // Decoded while the bag streams, not held as raw messages: an hour of 200 Hz IMU is 720 000
    // of them, 0.4 GB for the whole run. Then in record-time order (a stable sort of the chunk
    // order, as `BagReader::read` gives it), so that the anomalies come in the order they did.
    let mut items: Vec<(f64, BagItem)> = Vec::new();
    let topics = [cfg.imu_topic.as_str(), cfg.gnss_topic.as_str()];
    let warning = BagReader::stream(bag, &topics, |m| {
        let item = if m.topic == cfg.imu_topic {
            match ros_msgs::Imu::deserialize(&m.data) {
                Ok(x) => BagItem::Imu(ros_convert::imu(&x)),
                Err(e) => BagItem::Bad { is_gnss: false, why: format!("{} at {:.3}: {e}", m.topic, m.time) },
            }
        } else {
            match ros_msgs::NavSatFix::deserialize(&m.data) {
                Ok(x) => BagItem::Fix(Box::new(x)),
                Err(e) => BagItem::Bad { is_gnss: true, why: format!("{} at {:.3}: {e}", m.topic, m.time) },
            }
        };
        items.push((m.time, item));
        true
    })?;
    items.sort_by(|a, b| a.0.total_cmp(&b.0));
    if let Some(w) = warning {
        anomalies.record(AnomalyKind::BagDamaged, || w.clone());
    }
    let (mut imu, mut gnss) = (Vec::new(), Vec::new());
    let mut received = (0, 0);
    for (_, item) in items {
        match item {
            BagItem::Imu(x) => {
                received.0 += 1;
                imu.push(x);
            }
            BagItem::Fix(x) => {
                received.1 += 1;
                gnss.extend(ros_convert::gnss(&x, &mut anomalies));
            }
            BagItem::Bad { is_gnss, why } => {
                if is_gnss {
                    received.1 += 1;
                } else {
                    received.0 += 1;
                }
                anomalies.record(AnomalyKind::BagBadMessage, || why.clone());
            }
        }
    }
    if imu.is_empty() {
        return Err(IoError::content(bag, format!("no sensor_msgs/Imu on {}", cfg.imu_topic)).into());
    }
    // Replay in header-stamp order: the record times of a bag are when the recorder got them.
    imu.sort_by(|a, b| a.t().total_cmp(&b.t()));
    let camera = (mode != Mode::Gins).then(|| {
        CameraFeed::spawn(bag.to_path_buf(), cfg.image_topic.clone(), cfg.cam1.as_ref().map(|_| cfg.image1_topic.clone()), realtime)
    });
    let session = Session::new(cfg, SessionOptions { mode, live: realtime, out: out.to_path_buf() }, camera, anomalies, wall)?;
    replay(session, &imu, gnss, received, realtime)
}

/// Pushes time-ordered readings into the session and finishes it; `received` are the IMU and GNSS
/// messages (rows) read, including those that were skipped.
fn replay(
    mut session: Session,
    imu: &[RawImu],
    gnss: Vec<GeodeticFix>,
    received: (usize, usize),
    realtime: bool,
) -> Result<Summary, RunError> {
    let session_out = session.out_dir().to_path_buf();
    session.count_received(received.0, received.1);
    // In time order, as from a bag: a fix out of place (a damaged stamp) must not hold back the ones
    // after it.
    session.hold_fixes(gnss);
    let t0 = imu.iter().map(|r| r.t()).find(|t| t.is_finite()).unwrap_or(0.0);
    let t_end = imu.iter().rev().map(|r| r.t()).find(|t| t.is_finite()).unwrap_or(t0);
    let pace = Instant::now();
    let mut progress = Progress::new(t0, t_end);
    let mut interrupted = false;
    for raw in imu {
        if super::stop::stop_requested() {
            log::warn!("interrupted at t={:.3}; finishing the outputs", raw.t());
            // The fixes after this time were not reached because of the stop, not lost.
            session.drop_held_fixes();
            interrupted = true;
            break;
        }
        if realtime {
            // At the data's pace: the sample arrives when the wall clock reaches its time (in
            // short sleeps, so that Ctrl-C in a long gap of the data is heard), and its pose's
            // lateness counts from then, even when the loop itself is behind.
            let due = raw.t() - t0;
            let at = if due.is_finite() && due > 0.0 { pace + std::time::Duration::from_secs_f64(due) } else { pace };
            loop {
                let ahead = at.saturating_duration_since(Instant::now());
                if ahead.is_zero() || super::stop::stop_requested() {
                    break;
                }
                std::thread::sleep(ahead.min(std::time::Duration::from_millis(100)));
            }
            session.push_imu_arrived(raw, at);
        } else {
            session.push_imu(raw);
        }
        session.drain()?;
        progress.update(raw.t(), session.keyframes_written());
    }
    progress.finish();
    let mut summary = session.finish()?;
    if interrupted {
        // summary.json says so, and the caller exits non-zero: the files are complete but the data
        // is not.
        summary.interrupted = true;
        summary.write(&session_out)?;
    }
    Ok(summary)
}
