//! Deterministic replay of recorded IMU and GNSS files: readings go to the navigator in time order,
//! one thread, so the same input always gives the same files.
use super::camera_feed::CameraFeed;
use super::outputs::Outputs;
use super::summary::{Stat, Summary};
use super::visual::VisualRunner;
use crate::anomaly::Anomalies;
use crate::config::Config;
use crate::estimator::navigator::{GeodeticFix, Navigator};
use crate::imu::sample::SensorToBody;
use crate::imu::sanitize::{ImuSanitizer, RawImu};
use crate::io::bag::BagReader;
use crate::io::{euroc, i2nav, ros_convert, ros_msgs};
use std::path::Path;
use std::time::Instant;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    Gvins,
    Vins,
    Gins,
}

impl Mode {
    pub fn name(&self) -> &'static str {
        match self {
            Mode::Gvins => "gvins",
            Mode::Vins => "vins",
            Mode::Gins => "gins",
        }
    }
}

/// EuRoC CSV (rates, comma separated, ns stamps) or i2Nav text (increments, white space).
pub fn read_imu_file(path: &Path, anomalies: &mut Anomalies) -> Result<Vec<RawImu>, String> {
    let text_start = {
        use std::io::Read;
        let mut f = crate::io::text::open(path)?;
        let mut buf = [0u8; 4096];
        let n = f.get_mut().read(&mut buf).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        String::from_utf8_lossy(&buf[..n]).into_owned()
    };
    let first = text_start.lines().map(str::trim).find(|l| !l.is_empty() && !l.starts_with('#') && !l.starts_with('%')).unwrap_or("");
    if first.contains(',') {
        euroc::read_imu(path, anomalies)
    } else {
        i2nav::read_imu(path, anomalies)
    }
}

pub fn run_files(cfg: &Config, imu_path: &Path, gnss_path: &Path, out: &Path, mode: Mode) -> Result<Summary, String> {
    if mode != Mode::Gins {
        return Err(format!("mode {} needs camera images, which come from a bag (--bag); with --imu/--gnss use --mode gins", mode.name()));
    }
    let wall = Instant::now();
    let mut anomalies = Anomalies::default();
    let imu = read_imu_file(imu_path, &mut anomalies)?;
    let mut gnss = i2nav::read_gnss(gnss_path, &mut anomalies)?;
    // In time order, as from a bag: a fix out of place (a damaged stamp) must not hold back the ones
    // after it.
    gnss.sort_by(|a, b| a.t.total_cmp(&b.t));
    if imu.is_empty() {
        return Err(format!("{}: no IMU data rows", imu_path.display()));
    }
    let counts = (imu.len() + anomalies.count("imu_malformed_line") as usize, gnss.len() + anomalies.count("gnss_malformed_line") as usize);
    replay(cfg, &imu, &gnss, counts, out, mode, anomalies, wall, None, false)
}

/// A bag: the config's IMU and GNSS topics (sensor_msgs/Imu, sensor_msgs/NavSatFix), and for vins and
/// gvins its image topic (sensor_msgs/Image or CompressedImage), streamed.
pub fn run_bag(cfg: &Config, bag: &Path, out: &Path, mode: Mode, realtime: bool) -> Result<Summary, String> {
    if mode != Mode::Gins {
        cfg.camera()?;
    }
    let wall = Instant::now();
    let mut anomalies = Anomalies::default();
    let (msgs, warning) = BagReader::read(bag, &[cfg.imu_topic.as_str(), cfg.gnss_topic.as_str()])?;
    if let Some(w) = warning {
        anomalies.record("bag_damaged", || w.clone());
    }
    let (mut imu, mut gnss) = (Vec::new(), Vec::new());
    let imu_msgs = msgs.iter().filter(|m| m.topic == cfg.imu_topic).count();
    let gnss_msgs = msgs.iter().filter(|m| m.topic == cfg.gnss_topic).count();
    for m in &msgs {
        if m.topic == cfg.imu_topic {
            match ros_msgs::Imu::deserialize(&m.data) {
                Ok(x) => imu.push(ros_convert::imu(&x)),
                Err(e) => anomalies.record("bag_bad_message", || format!("{} at {:.3}: {e}", m.topic, m.time)),
            }
        } else if m.topic == cfg.gnss_topic {
            match ros_msgs::NavSatFix::deserialize(&m.data) {
                Ok(x) => gnss.extend(ros_convert::gnss(&x, &mut anomalies)),
                Err(e) => anomalies.record("bag_bad_message", || format!("{} at {:.3}: {e}", m.topic, m.time)),
            }
        }
    }
    if imu.is_empty() {
        return Err(format!("{}: no sensor_msgs/Imu on {}", bag.display(), cfg.imu_topic));
    }
    // Replay in header-stamp order: the record times of a bag are when the recorder got them.
    imu.sort_by(|a, b| a.t().total_cmp(&b.t()));
    gnss.sort_by(|a, b| a.t.total_cmp(&b.t));
    let camera = (mode != Mode::Gins).then(|| CameraFeed::spawn(bag.to_path_buf(), cfg.image_topic.clone()));
    replay(cfg, &imu, &gnss, (imu_msgs, gnss_msgs), out, mode, anomalies, wall, camera, realtime)
}

/// Runs the navigator over time-ordered readings and writes the outputs.
/// `counts` are the IMU and GNSS messages (rows) received, including those that were skipped.
#[allow(clippy::too_many_arguments)]
pub fn replay(
    cfg: &Config,
    imu: &[RawImu],
    gnss: &[GeodeticFix],
    counts: (usize, usize),
    out: &Path,
    mode: Mode,
    anomalies: Anomalies,
    wall: Instant,
    camera: Option<CameraFeed>,
    realtime: bool,
) -> Result<Summary, String> {
    let mut outputs = Outputs::create(out)?;
    let r_bs = SensorToBody(nalgebra::Matrix3::from_row_slice(&cfg.imu_to_body));
    let mut sanitizer = ImuSanitizer::new(r_bs, cfg.imudatarate);
    let mut nav = Navigator::new(cfg, anomalies);
    nav.set_live(realtime);
    if mode == Mode::Vins {
        nav.gnss_only_for_init(cfg.initlength);
    }
    let mut vis = match camera {
        Some(c) => Some(VisualRunner::new(cfg, c, &mut nav, realtime)?),
        None => None,
    };
    let mut gi = 0;
    // The last clean sample's time (a damaged last stamp, skipped, is not the IMU's end).
    let mut t_clean_end = None;
    let mut last_status = String::new();
    let t0 = imu.iter().map(|r| r.t()).find(|t| t.is_finite()).unwrap_or(0.0);
    let pace = Instant::now();
    let t_end = imu.iter().rev().map(|r| r.t()).find(|t| t.is_finite()).unwrap_or(t0);
    let mut progress = super::progress::Progress::new(t0, t_end);
    for raw in imu {
        if realtime {
            // At the data's pace: wait until the wall clock reaches this sample's time.
            let ahead = (raw.t() - t0) - pace.elapsed().as_secs_f64();
            if ahead > 0.0 && ahead.is_finite() {
                std::thread::sleep(std::time::Duration::from_secs_f64(ahead.min(1.0)));
            }
        }
        // Fixes up to each clean sample's time: a damaged IMU stamp far ahead (skipped by the
        // sanitizer) must not release every later fix at once.
        for s in sanitizer.push(raw, &mut nav.anomalies) {
            t_clean_end = Some(s.t);
            while gi < gnss.len() && gnss[gi].t <= s.t {
                nav.feed_gnss(&gnss[gi]);
                gi += 1;
            }
            match vis.as_mut() {
                Some(v) => v.feed_imu(&mut nav, &s),
                None => nav.feed_imu(&s),
            }
        }
        if !nav.initialized() && nav.init_status() != last_status {
            last_status = nav.init_status().to_string();
        }
        drain(&mut nav, &mut outputs)?;
        progress.update(raw.t(), outputs.keyframe_count);
    }
    progress.finish();
    // Fixes stamped well after the IMU ended are never reached: say so rather than lose them.
    for f in gnss[gi..].iter().filter(|f| t_clean_end.is_some_and(|e: f64| f.t > e + 1.0)) {
        nav.anomalies.record("gnss_after_imu_end", || {
            format!("GNSS fix at t={} comes after the IMU data ended (a damaged stamp or a shorter IMU log); unused", f.t)
        });
    }
    let (frames, frontend_ms, dropped) = finish_run(&mut nav, vis, &mut outputs, out)?;
    if !nav.initialized() {
        eprintln!("warning: the initialization did not complete: {last_status}");
    }
    let t_first = imu.iter().map(|r| r.t()).find(|t| t.is_finite()).unwrap_or(0.0);
    let t_last = imu.iter().rev().map(|r| r.t()).find(|t| t.is_finite()).unwrap_or(0.0);
    let summary = Summary::of_run(
        &nav,
        &outputs,
        mode.name(),
        counts,
        (frames, frontend_ms, dropped),
        wall.elapsed().as_secs_f64(),
        t_last - t_first,
    );
    summary.write(out)?;
    Ok(summary)
}

/// Ends a run: the last frame, the window's last nodes, every file flushed; the front end's counts
/// (frames, time per frame, dropped frames).
pub(crate) fn finish_run(
    nav: &mut Navigator,
    vis: Option<VisualRunner>,
    outputs: &mut Outputs,
    out: &Path,
) -> Result<(usize, Stat, usize), String> {
    let mut stats = (0, Stat::default(), 0);
    let visual = vis.is_some();
    if let Some(mut v) = vis {
        if let Some(w) = v.finish(nav)? {
            nav.anomalies.record("bag_damaged", || w.clone());
        }
        v.write_log(&out.join("frontend.csv"))?;
        stats = (v.frames, Stat::of(&v.frontend_ms), v.dropped);
    }
    nav.finish();
    drain(nav, outputs)?;
    outputs.flush()?;
    if visual {
        Outputs::visual(out, &nav.calibration, &nav.map_points)?;
    }
    Ok(stats)
}

pub(crate) fn drain(nav: &mut Navigator, outputs: &mut Outputs) -> Result<(), String> {
    drain_with(nav, outputs, |_| {}).map(|_| ())
}

/// Writes what the navigator produced (real-time states, final nodes), handing each state to a
/// listener too, and returns the nodes (the ROS node publishes them).
pub(crate) fn drain_with(
    nav: &mut Navigator,
    outputs: &mut Outputs,
    mut on_state: impl FnMut(&crate::imu::NavState),
) -> Result<Vec<crate::estimator::state::Node>, String> {
    if let Some(frame) = nav.frame().cloned() {
        for s in nav.realtime.drain(..) {
            outputs.realtime(&frame, &s)?;
            on_state(&s);
        }
    }
    let nodes: Vec<_> = nav.finished.drain(..).collect();
    for n in &nodes {
        outputs.keyframe(n)?;
    }
    Ok(nodes)
}
