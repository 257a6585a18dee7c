//! Damaged copies of a bag, one fault each, for the fault-injection suite (`icgvins faults`): what a
//! robot's recorder, sensors and disks do to data. Message faults (IMU gaps, time going backwards,
//! duplicated stamps, NaN/Inf readings, a camera blackout, corrupt, unsupported and wrongly sized
//! images, GNSS jumps, absurd covariances, a long GNSS outage) are written by decoding the messages,
//! changing them and writing a new bag; file faults (a truncated bag, a corrupt chunk, a damaged
//! header) change a copy of the bag's bytes. Every fault sits at a fixed share of the bag's
//! span so that the same bag always gives the same files; a seed chooses the corrupt bytes.
//!
//! The message faults' copies hold the four message types the system reads (`sensor_msgs/Imu`,
//! `NavSatFix`, `Image`, `CompressedImage`); other topics are left out and counted in the manifest.
use crate::io::bag::{BagMessage, BagReader, BagWriter};
use crate::io::ros_msgs::{self, CompressedImage, Image, Imu, MsgType, NavSatFix};
use crate::io::IoError;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// One fault: its name (the file is `<name>.bag`) and what it does.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fault {
    ImuGapShort,
    ImuGapLong,
    ImuTimeBackwards,
    ImuDuplicateStamps,
    ImuNonFinite,
    CameraBlackout,
    ImageCorrupt,
    ImageUnsupported,
    ImageWrongSize,
    GnssJumps,
    GnssBadStd,
    GnssOutage,
    Truncated,
    CorruptChunk,
    DamagedHeader,
}

/// Where the message faults start, as a share of the bag's span: late enough that the estimator is
/// initialized, early enough that it has to carry on after them.
const AT: f64 = 0.3;
pub const OUTAGE_S: f64 = 120.0;
/// How many messages the per-message faults touch.
const BURST: usize = 20;

impl Fault {
    pub const ALL: &'static [Fault] = &[
        Fault::ImuGapShort,
        Fault::ImuGapLong,
        Fault::ImuTimeBackwards,
        Fault::ImuDuplicateStamps,
        Fault::ImuNonFinite,
        Fault::CameraBlackout,
        Fault::ImageCorrupt,
        Fault::ImageUnsupported,
        Fault::ImageWrongSize,
        Fault::GnssJumps,
        Fault::GnssBadStd,
        Fault::GnssOutage,
        Fault::Truncated,
        Fault::CorruptChunk,
        Fault::DamagedHeader,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Fault::ImuGapShort => "imu_gap_0.5s",
            Fault::ImuGapLong => "imu_gap_5s",
            Fault::ImuTimeBackwards => "imu_time_backwards",
            Fault::ImuDuplicateStamps => "imu_duplicate_stamps",
            Fault::ImuNonFinite => "imu_nan_inf",
            Fault::CameraBlackout => "camera_blackout_10s",
            Fault::ImageCorrupt => "image_corrupt",
            Fault::ImageUnsupported => "image_unsupported",
            Fault::ImageWrongSize => "image_wrong_size",
            Fault::GnssJumps => "gnss_jump_50m",
            Fault::GnssBadStd => "gnss_bad_std",
            Fault::GnssOutage => "gnss_outage_120s",
            Fault::Truncated => "truncated",
            Fault::CorruptChunk => "corrupt_chunk",
            Fault::DamagedHeader => "damaged_header",
        }
    }

    pub fn from_name(name: &str) -> Option<Fault> {
        Fault::ALL.iter().copied().find(|f| f.name() == name)
    }

    /// One line for the manifest and the README's table.
    pub fn what(self) -> &'static str {
        match self {
            Fault::ImuGapShort => "no IMU message for 0.5 s",
            Fault::ImuGapLong => "no IMU message for 5 s",
            Fault::ImuTimeBackwards => "20 IMU stamps 1 s in the past (a sensor clock that jumped back and was corrected)",
            Fault::ImuDuplicateStamps => "every 50th IMU message written twice",
            Fault::ImuNonFinite => "10 IMU messages with NaN rates, then 10 with Inf accelerations",
            Fault::CameraBlackout => "no image for 10 s",
            Fault::ImageCorrupt => "20 images with their pixel data cut to half (compressed: bytes garbled)",
            Fault::ImageUnsupported => "20 images in an encoding no camera driver here sends (32FC1)",
            Fault::ImageWrongSize => "20 images at half the calibrated width and height",
            Fault::GnssJumps => "5 fixes 50 m north of the truth, claiming their usual std",
            Fault::GnssBadStd => "15 fixes with a zero, a NaN or a 1e10 m^2 covariance (5 each)",
            Fault::GnssOutage => "no fix for 120 s (to the end when the bag is shorter)",
            Fault::Truncated => "the file cut at 60 % of its length (a recorder killed, no index)",
            Fault::CorruptChunk => "4 KiB of random bytes over the records of a chunk in the middle of the file",
            Fault::DamagedHeader => "the bag header's index position overwritten by a random value",
        }
    }

    fn is_file_fault(self) -> bool {
        matches!(self, Fault::Truncated | Fault::CorruptChunk | Fault::DamagedHeader)
    }
}

/// What was written for one fault.
#[derive(Clone, Debug, Serialize)]
pub struct Written {
    pub fault: String,
    pub file: PathBuf,
    pub what: String,
    /// The first and the last message changed or left out, s since the bag's first message (file
    /// faults, and a fault that found nothing to change: none).
    pub window_s: Option<[f64; 2]>,
    /// Messages changed, added or left out (file faults: bytes changed or cut).
    pub changed: u64,
}

#[derive(Clone, Debug, Serialize)]
pub struct Manifest {
    pub source: PathBuf,
    pub seed: u64,
    pub span_s: f64,
    pub messages: u64,
    /// Messages of types the message faults' copies do not hold, left out of them.
    pub other_messages_left_out: u64,
    pub faults: Vec<Written>,
}

fn msg_type(name: &str) -> Option<&'static MsgType> {
    [&ros_msgs::IMU, &ros_msgs::NAVSATFIX, &ros_msgs::IMAGE, &ros_msgs::COMPRESSED_IMAGE].into_iter().find(|t| t.name == name)
}

/// The state of one message fault while the bag streams through.
struct MessageFault {
    fault: Fault,
    writer: BagWriter,
    window: [f64; 2],
    /// Messages of the fault's kind seen inside the window, and messages changed.
    seen: usize,
    changed: u64,
    /// Record times of the first and the last message changed.
    touched: Option<[f64; 2]>,
    imu_count: usize,
}

/// A message after a fault: none (left out), itself, or several.
type Out = Vec<(f64, Vec<u8>)>;

impl MessageFault {
    fn new(fault: Fault, dir: &Path, t0: f64, span: f64) -> Result<Self, IoError> {
        let writer = BagWriter::create(&dir.join(format!("{}.bag", fault.name())))?;
        let (at, len) = match fault {
            Fault::ImuGapShort => (AT, 0.5),
            Fault::ImuGapLong => (AT, 5.0),
            Fault::CameraBlackout => (AT, 10.0),
            Fault::GnssOutage => (AT, OUTAGE_S),
            // Bursts: from their start to the end; `BURST` says how many messages.
            _ => (AT, f64::INFINITY),
        };
        let a = t0 + at * span;
        // A window reaching the bag's end takes its last message too.
        let b = if a + len >= t0 + span { f64::INFINITY } else { a + len };
        Ok(Self { fault, writer, window: [a, b], seen: 0, changed: 0, touched: None, imu_count: 0 })
    }

    fn inside(&self, t: f64) -> bool {
        t >= self.window[0] && t < self.window[1]
    }

    /// The fault applied to one message; `None` when the message does not decode (kept as it is).
    fn apply(&mut self, m: &BagMessage) -> Option<Out> {
        let before = self.changed;
        let out = self.change(m);
        if self.changed > before {
            self.touched = Some(self.touched.map_or([m.time, m.time], |[a, _]| [a, m.time]));
        }
        out
    }

    fn change(&mut self, m: &BagMessage) -> Option<Out> {
        let keep = || Some(vec![(m.time, m.data.clone())]);
        let inside = self.inside(m.time);
        match (self.fault, m.msg_type.as_str()) {
            (Fault::ImuGapShort | Fault::ImuGapLong, "sensor_msgs/Imu") if inside => {
                self.changed += 1;
                Some(vec![])
            }
            (Fault::CameraBlackout, "sensor_msgs/Image" | "sensor_msgs/CompressedImage") if inside => {
                self.changed += 1;
                Some(vec![])
            }
            (Fault::GnssOutage, "sensor_msgs/NavSatFix") if inside => {
                self.changed += 1;
                Some(vec![])
            }
            (Fault::ImuDuplicateStamps, "sensor_msgs/Imu") => {
                self.imu_count += 1;
                if inside && self.imu_count.is_multiple_of(50) {
                    self.changed += 1;
                    Some(vec![(m.time, m.data.clone()), (m.time, m.data.clone())])
                } else {
                    keep()
                }
            }
            (Fault::ImuTimeBackwards | Fault::ImuNonFinite, "sensor_msgs/Imu") if inside && self.seen < BURST => {
                let mut imu = Imu::deserialize(&m.data).ok()?;
                if self.fault == Fault::ImuTimeBackwards {
                    imu.header.stamp -= 1.0;
                } else if self.seen < BURST / 2 {
                    imu.angular_velocity = [f64::NAN; 3];
                } else {
                    imu.linear_acceleration[2] = f64::INFINITY;
                }
                self.seen += 1;
                self.changed += 1;
                Some(vec![(m.time, imu.serialize())])
            }
            (Fault::ImageCorrupt | Fault::ImageUnsupported | Fault::ImageWrongSize, ty)
                if inside && self.seen < BURST && ty.starts_with("sensor_msgs/") && ty.ends_with("Image") =>
            {
                let data = self.damage_image(ty, &m.data)?;
                self.seen += 1;
                self.changed += 1;
                Some(vec![(m.time, data)])
            }
            (Fault::GnssJumps | Fault::GnssBadStd, "sensor_msgs/NavSatFix") if inside => {
                let limit = if self.fault == Fault::GnssJumps { 5 } else { 15 };
                if self.seen >= limit {
                    return keep();
                }
                let mut fix = NavSatFix::deserialize(&m.data).ok()?;
                if self.fault == Fault::GnssJumps {
                    // 50 m north: a degree of latitude is 111 km to the precision that matters here.
                    fix.latitude += 50.0 / 111_132.0;
                } else {
                    let var = [0.0, f64::NAN, 1e10][self.seen % 3];
                    fix.position_covariance = [var, 0.0, 0.0, 0.0, var, 0.0, 0.0, 0.0, var];
                }
                self.seen += 1;
                self.changed += 1;
                Some(vec![(m.time, fix.serialize())])
            }
            _ => keep(),
        }
    }

    fn damage_image(&self, ty: &str, data: &[u8]) -> Option<Vec<u8>> {
        if ty == "sensor_msgs/CompressedImage" {
            let mut img = CompressedImage::deserialize(data).ok()?;
            match self.fault {
                Fault::ImageCorrupt => {
                    // Keep the format's magic bytes, garble the rest: a decoder must reject it.
                    for (i, b) in img.data.iter_mut().enumerate().skip(16) {
                        *b = (i as u8).wrapping_mul(151) ^ 0x5a;
                    }
                }
                Fault::ImageUnsupported => img.format = "32FC1; tiff compressed".into(),
                _ => img.data.truncate(img.data.len() / 2),
            }
            return Some(img.serialize());
        }
        let mut img = Image::deserialize(data).ok()?;
        match self.fault {
            Fault::ImageCorrupt => img.data.truncate(img.data.len() / 2),
            Fault::ImageUnsupported => {
                img.encoding = "32FC1".into();
                img.step = img.width.saturating_mul(4);
                img.data.resize((img.step as usize).saturating_mul(img.height as usize), 0);
            }
            _ => {
                // Every other pixel of every other row: the scene at half the size.
                let (w, h, step) = (img.width as usize, img.height as usize, img.step as usize);
                let bpp = step.checked_div(w).unwrap_or(1).max(1);
                let mut out = Vec::with_capacity(w / 2 * h / 2 * bpp);
                for r in (0..h - h % 2).step_by(2) {
                    for c in (0..w - w % 2).step_by(2) {
                        let i = r * step + c * bpp;
                        out.extend_from_slice(img.data.get(i..i + bpp)?);
                    }
                }
                img.width /= 2;
                img.height /= 2;
                img.step = img.width * bpp as u32;
                img.data = out;
            }
        }
        Some(img.serialize())
    }
}

/// The first and last record times of the bag's messages, and how many there are.
fn span_of(bag: &Path) -> Result<(f64, f64, u64), IoError> {
    let (mut t0, mut t1, mut n) = (f64::INFINITY, f64::NEG_INFINITY, 0u64);
    let warning = BagReader::stream(bag, &[], |m| {
        t0 = t0.min(m.time);
        t1 = t1.max(m.time);
        n += 1;
        true
    })?;
    if let Some(w) = warning {
        log::warn!("{}: {w}", bag.display());
    }
    if n == 0 {
        return Err(IoError::content(bag, "the bag holds no message"));
    }
    Ok((t0, t1, n))
}

/// Writes `<fault>.bag` for each of `faults` (every fault when empty) and `faults.json` into `out`.
pub fn write_faults(bag: &Path, out: &Path, faults: &[Fault], seed: u64) -> Result<Manifest, IoError> {
    std::fs::create_dir_all(out).map_err(|e| IoError::create(out, e))?;
    let faults: Vec<Fault> = if faults.is_empty() { Fault::ALL.to_vec() } else { faults.to_vec() };
    let (t0, t1, total) = span_of(bag)?;
    let span = t1 - t0;
    let mut msg_faults = Vec::new();
    for f in faults.iter().filter(|f| !f.is_file_fault()) {
        msg_faults.push(MessageFault::new(*f, out, t0, span)?);
    }
    let mut other = 0u64;
    let mut failed: Option<IoError> = None;
    // The readers hand over chunk order; a bag recorded by several processes can interleave, and the
    // writer keeps whatever order it is given, so the copies stay in the source's order.
    let warning = if msg_faults.is_empty() {
        None
    } else {
        BagReader::stream(bag, &[], |m| {
            let Some(ty) = msg_type(&m.msg_type) else {
                other += 1;
                return true;
            };
            let mut step = || -> Result<(), IoError> {
                for f in msg_faults.iter_mut() {
                    let outs = f.apply(&m).unwrap_or_else(|| vec![(m.time, m.data.clone())]);
                    let c = f.writer.connection(&m.topic, ty);
                    for (t, d) in outs {
                        f.writer.write(c, t, &d)?;
                    }
                }
                Ok(())
            };
            match step() {
                Ok(()) => true,
                Err(e) => {
                    failed = Some(e);
                    false
                }
            }
        })?
    };
    if let Some(e) = failed {
        return Err(e);
    }
    if let Some(w) = warning {
        log::warn!("{}: {w}", bag.display());
    }
    if other > 0 {
        log::warn!("{other} messages of other types than IMU, NavSatFix and images left out of the copies");
    }
    let mut written = Vec::new();
    let rel = |w: [f64; 2]| [w[0] - t0, w[1] - t0];
    for f in msg_faults {
        let (fault, touched, changed) = (f.fault, f.touched, f.changed);
        f.writer.finish()?;
        let file = out.join(format!("{}.bag", fault.name()));
        written.push(Written { fault: fault.name().into(), file, what: fault.what().into(), window_s: touched.map(rel), changed });
    }
    for f in faults.iter().copied().filter(|f| f.is_file_fault()) {
        let file = out.join(format!("{}.bag", f.name()));
        let changed = damage_file(f, bag, &file, seed)?;
        written.push(Written { fault: f.name().into(), file, what: f.what().into(), window_s: None, changed });
    }
    // The manifest lists the faults in the catalogue's order.
    written.sort_by_key(|w| Fault::from_name(&w.fault).and_then(|f| Fault::ALL.iter().position(|g| *g == f)));
    let manifest =
        Manifest { source: bag.to_path_buf(), seed, span_s: span, messages: total, other_messages_left_out: other, faults: written };
    let json = serde_json::to_string_pretty(&manifest).map_err(|e| IoError::content(out, e))?;
    let path = out.join("faults.json");
    std::fs::write(&path, json + "\n").map_err(|e| IoError::write(&path, e))?;
    Ok(manifest)
}

/// A file fault on a copy of the bag; returns the bytes changed or cut. The copy is patched in
/// place, never read whole (a camera bag is gigabytes).
fn damage_file(fault: Fault, bag: &Path, out: &Path, seed: u64) -> Result<u64, IoError> {
    use std::io::{Read, Seek, SeekFrom, Write};
    std::fs::copy(bag, out).map_err(|e| IoError::create(out, e))?;
    let mut f = std::fs::OpenOptions::new().read(true).write(true).open(out).map_err(|e| IoError::open(out, e))?;
    let len = f.metadata().map_err(|e| IoError::read(out, e))?.len();
    let mut noise = crate::sim::noise::Noise::new(seed);
    // Up to `n` bytes from `at`.
    let read_at = |f: &mut std::fs::File, at: u64, n: u64| -> Result<Vec<u8>, IoError> {
        let mut buf = Vec::new();
        f.seek(SeekFrom::Start(at)).map_err(|e| IoError::read(out, e))?;
        f.take(n).read_to_end(&mut buf).map_err(|e| IoError::read(out, e))?;
        Ok(buf)
    };
    let (at, patch) = match fault {
        Fault::Truncated => {
            let keep = len * 6 / 10;
            f.set_len(keep).map_err(|e| IoError::write(out, e))?;
            return Ok(len - keep);
        }
        Fault::CorruptChunk => {
            // At the records of the first chunk after the middle of the file: random bytes inside
            // pixel data would go unseen (a bag has no checksums), these break the chunk's structure.
            // A chunk is 768 KiB and one message; 8 MiB past the middle holds a chunk's header.
            let key = b"op=\x05";
            let mid = len / 2;
            let window = read_at(&mut f, mid, 8 << 20)?;
            let at = window.windows(key.len()).position(|w| w == key).map(|p| mid + p as u64 + 64).unwrap_or(mid);
            let n = 4096.min(len.saturating_sub(at));
            (at, (0..n).map(|_| noise.uniform(0.0, 256.0) as u8).collect::<Vec<u8>>())
        }
        _ => {
            // The bag header's fields follow the 13-byte magic and the header length.
            let key = b"index_pos=";
            let head = read_at(&mut f, 0, 4096 + key.len() as u64)?;
            let pos =
                head.windows(key.len()).position(|w| w == key).ok_or_else(|| IoError::content(bag, "no index_pos in the bag header"))?;
            let value = (noise.uniform(0.0, 1.0) * u64::MAX as f64) as u64;
            ((pos + key.len()) as u64, value.to_le_bytes().to_vec())
        }
    };
    f.seek(SeekFrom::Start(at)).map_err(|e| IoError::write(out, e))?;
    f.write_all(&patch).map_err(|e| IoError::write(out, e))?;
    Ok(patch.len() as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small_bag(path: &Path) {
        let mut w = BagWriter::create(path).unwrap();
        let imu = w.connection("/imu0", &ros_msgs::IMU);
        let gnss = w.connection("/gnss0", &ros_msgs::NAVSATFIX);
        let cam = w.connection("/cam0", &ros_msgs::IMAGE);
        for i in 0..2000 {
            let t = 100.0 + i as f64 * 0.005;
            w.write(imu, t, &Imu::rates(i, t, [0.0; 3], [0.0, 0.0, 9.8]).serialize()).unwrap();
            if i % 100 == 0 {
                let fix = NavSatFix {
                    header: ros_msgs::Header { seq: i, stamp: t, frame_id: "gnss".into() },
                    status: 0,
                    service: 1,
                    latitude: 30.0,
                    longitude: 114.0,
                    altitude: 20.0,
                    position_covariance: [0.01, 0.0, 0.0, 0.0, 0.01, 0.0, 0.0, 0.0, 0.01],
                    position_covariance_type: 2,
                };
                w.write(gnss, t, &fix.serialize()).unwrap();
            }
            if i % 10 == 0 {
                w.write(cam, t, &Image::mono8(i, t, "cam", 8, 6, vec![7; 48]).serialize()).unwrap();
            }
        }
        w.finish().unwrap();
    }

    fn messages(path: &Path) -> (Vec<BagMessage>, Option<String>) {
        BagReader::read(path, &[]).unwrap()
    }

    #[test]
    fn each_fault_changes_what_it_says_and_nothing_else() {
        let dir = std::env::temp_dir().join(format!("icgvins_faults_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let src = dir.join("src.bag");
        small_bag(&src);
        let m = write_faults(&src, &dir.join("out"), &[], 7).unwrap();
        assert_eq!(m.faults.len(), Fault::ALL.len());
        let (orig, _) = messages(&src);
        let count = |ms: &[BagMessage], ty: &str| ms.iter().filter(|m| m.msg_type == ty).count();
        let by = |name: &str| m.faults.iter().find(|w| w.fault == name).unwrap().clone();
        // The span is 9.995 s; the faults start at 3.0 s.
        let gap = by("imu_gap_0.5s");
        let (g, _) = messages(&gap.file);
        assert_eq!(gap.changed, 100);
        let w = gap.window_s.unwrap();
        assert!((w[0] - 3.0).abs() < 1e-6 && (w[1] - 3.495).abs() < 1e-6, "{w:?}");
        assert_eq!(count(&g, "sensor_msgs/Imu"), 1900);
        assert_eq!(count(&g, "sensor_msgs/Image"), 200);
        let (d, _) = messages(&by("imu_duplicate_stamps").file);
        assert_eq!(count(&d, "sensor_msgs/Imu") as u64, 2000 + by("imu_duplicate_stamps").changed);
        let (b, _) = messages(&by("imu_time_backwards").file);
        let stamps: Vec<f64> =
            b.iter().filter(|m| m.msg_type == "sensor_msgs/Imu").map(|m| Imu::deserialize(&m.data).unwrap().header.stamp).collect();
        assert_eq!(stamps.windows(2).filter(|w| w[1] < w[0]).count(), 1, "one jump back");
        let (n, _) = messages(&by("imu_nan_inf").file);
        let bad = n.iter().filter(|m| m.msg_type == "sensor_msgs/Imu").filter(|m| {
            let i = Imu::deserialize(&m.data).unwrap();
            !i.angular_velocity.iter().chain(&i.linear_acceleration).all(|x| x.is_finite())
        });
        assert_eq!(bad.count(), 20);
        let (w, _) = messages(&by("image_wrong_size").file);
        let small = w.iter().filter(|m| m.msg_type == "sensor_msgs/Image").filter(|m| Image::deserialize(&m.data).unwrap().width == 4);
        assert_eq!(small.count(), 20);
        let (s, _) = messages(&by("gnss_bad_std").file);
        assert_eq!(count(&s, "sensor_msgs/NavSatFix"), 20, "kept, with their covariance changed");
        let (o, _) = messages(&by("gnss_outage_120s").file);
        assert_eq!(count(&o, "sensor_msgs/NavSatFix"), 6, "the fixes before 3 s (2 Hz): the outage runs to the end");
        let o = by("gnss_outage_120s").window_s.unwrap();
        assert!((o[0] - 3.0).abs() < 1e-6 && (o[1] - 9.5).abs() < 1e-6, "{o:?}");
        // File faults: the truncated and the damaged-header copies still read (without their index).
        let (t, warning) = messages(&by("truncated").file);
        assert!(!t.is_empty() && t.len() < orig.len() && warning.is_some());
        let (h, warning) = messages(&by("damaged_header").file);
        assert_eq!(h.len(), orig.len());
        assert!(warning.unwrap().contains("index_pos"));
        // A damaged chunk is read past or stops the reading with an error, never a panic.
        let _ = BagReader::read(&by("corrupt_chunk").file, &[]);
        // The same source and seed give the same bytes.
        let again = write_faults(&src, &dir.join("again"), &[Fault::CorruptChunk, Fault::ImageCorrupt], 7).unwrap();
        for w in &again.faults {
            assert_eq!(std::fs::read(&w.file).unwrap(), std::fs::read(&by(&w.fault).file).unwrap(), "{}", w.fault);
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
