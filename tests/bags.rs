//! ROS 1 bags: our writer's output read back by our reader and accepted by Debian's rosbag tools,
//! and the real bags of ../shared/data/bags decoded.
mod common;

use common::{data_file, out_dir};
use icgvins::io::bag::{BagMessage, BagReader, BagWriter};
use icgvins::io::ros_msgs::{self, Header, Imu, NavSatFix};
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

fn write_test_bag(path: &std::path::Path) {
    let mut w = BagWriter::create(path).unwrap();
    let imu = w.connection("/imu0", &ros_msgs::IMU);
    let gnss = w.connection("/gnss0", &ros_msgs::NAVSATFIX);
    for k in 0..2000u32 {
        let t = 1000.0 + k as f64 * 0.005;
        let m = Imu {
            header: Header { seq: k, stamp: t, frame_id: "imu".into() },
            orientation: [0.0, 0.0, 0.0, 1.0],
            orientation_covariance: [-1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            angular_velocity: [0.01 * k as f64, 0.0, 0.0],
            angular_velocity_covariance: [0.0; 9],
            linear_acceleration: [0.0, 0.0, 9.8],
            linear_acceleration_covariance: [0.0; 9],
        };
        w.write(imu, t, &m.serialize()).unwrap();
        if k % 200 == 0 {
            let f = NavSatFix {
                header: Header { seq: k / 200, stamp: t, frame_id: "gnss".into() },
                status: 2,
                service: 1,
                latitude: 30.5,
                longitude: 114.3,
                altitude: 20.0,
                position_covariance: [4e-4, 0.0, 0.0, 0.0, 4e-4, 0.0, 0.0, 0.0, 1.6e-3],
                position_covariance_type: 2,
            };
            w.write(gnss, t, &f.serialize()).unwrap();
        }
    }
    w.finish().unwrap();
}

#[test]
fn written_bags_read_back_and_repeat_byte_for_byte() {
    let out = out_dir("bag_roundtrip");
    let (a, b) = (out.join("a.bag"), out.join("b.bag"));
    write_test_bag(&a);
    write_test_bag(&b);
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap(), "same messages, same bytes");
    let (msgs, warn) = BagReader::read(&a, &[]).unwrap();
    assert!(warn.is_none());
    assert_eq!(msgs.iter().filter(|m| m.topic == "/imu0").count(), 2000);
    assert_eq!(msgs.iter().filter(|m| m.topic == "/gnss0").count(), 10);
    let last = msgs.iter().rfind(|m| m.topic == "/imu0").unwrap();
    let imu = Imu::deserialize(&last.data).unwrap();
    assert!((imu.header.stamp - (1000.0 + 1999.0 * 0.005)).abs() < 1e-9);
    assert!((imu.angular_velocity[0] - 19.99).abs() < 1e-12);
    // A truncated bag is a message, not a panic.
    let data = std::fs::read(&a).unwrap();
    let cut = out.join("cut.bag");
    std::fs::write(&cut, &data[..data.len() / 2]).unwrap();
    let (m, w) = BagReader::read(&cut, &[]).unwrap();
    assert!(
        w.is_some_and(|w| w.contains("an index past its end")) && !m.is_empty() && m.len() < 2010,
        "a cut bag reads its complete chunks, with a warning"
    );
    assert!(same_messages(&m, &msgs[..m.len()]), "what a cut bag gives is the start of the bag");
}

/// What a killed recorder leaves (`.bag.active`): the bag with `index_pos=0` in its header, as
/// `rosbag record` writes it first; `path` with `.active` appended.
fn without_index(path: &Path) -> PathBuf {
    let mut data = std::fs::read(path).unwrap();
    let at = data.windows(10).position(|w| w == b"index_pos=").unwrap() + 10;
    data[at..at + 8].copy_from_slice(&0u64.to_le_bytes());
    let active = PathBuf::from(format!("{}.active", path.display()));
    std::fs::write(&active, &data).unwrap();
    active
}

fn same_messages(a: &[BagMessage], b: &[BagMessage]) -> bool {
    a.len() == b.len()
        && a.iter().zip(b).all(|(a, b)| a.topic == b.topic && a.msg_type == b.msg_type && a.time == b.time && a.data == b.data)
}

/// A recorder that is killed leaves no index: the bag reads record by record, every message as from
/// the indexed bag.
#[test]
fn a_bag_without_its_index_reads_in_file_order() {
    let out = out_dir("bag_active");
    let path = out.join("a.bag");
    write_test_bag(&path);
    let (indexed, _) = BagReader::read(&path, &[]).unwrap();
    let active = without_index(&path);
    let (m, w) = BagReader::read(&active, &[]).unwrap();
    assert!(w.is_some_and(|w| w.contains("no index")));
    assert!(same_messages(&m, &indexed), "{} messages against {}", m.len(), indexed.len());
    let (gnss, _) = BagReader::read(&active, &["/gnss0"]).unwrap();
    assert_eq!(gnss.len(), 10);
}

/// The same for bags recorded compressed (`rosbag record --lz4 / --bz2`; made here with Debian's
/// `rosbag compress`): their chunks decompress in the fallback too.
#[test]
fn a_compressed_bag_without_its_index_reads_too() {
    if !common::tool_available("rosbag", "help") {
        return;
    }
    let out = out_dir("bag_active_compressed");
    let plain = out.join("plain.bag");
    write_test_bag(&plain);
    let (indexed, _) = BagReader::read(&plain, &[]).unwrap();
    for kind in ["lz4", "bz2"] {
        let path = out.join(format!("{kind}.bag"));
        std::fs::copy(&plain, &path).unwrap();
        let o = Command::new("rosbag").args(["compress", "-q", &format!("--{kind}")]).arg(&path).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let data = std::fs::read(&path).unwrap();
        assert!(data.windows(kind.len() + 12).any(|w| w == format!("compression={kind}").as_bytes()), "{kind}: rosbag compressed it");
        let (m, w) = BagReader::read(&without_index(&path), &[]).unwrap();
        assert!(w.is_some_and(|w| w.contains("no index") && !w.contains("unknown")), "{kind}");
        assert!(same_messages(&m, &indexed), "{kind}: {} messages against {}", m.len(), indexed.len());
    }
}

#[test]
fn debian_rosbag_accepts_our_bags() {
    if !common::tool_available("rosbag", "help") {
        return;
    }
    let out = out_dir("bag_rosbag_tools");
    let bag = out.join("t.bag");
    write_test_bag(&bag);
    let info = Command::new("rosbag").arg("info").arg(&bag).output().unwrap();
    let text = String::from_utf8_lossy(&info.stdout);
    println!("{text}");
    assert!(info.status.success(), "{}", String::from_utf8_lossy(&info.stderr));
    assert!(text.contains("/imu0") && text.contains("2000 msgs") && text.contains("sensor_msgs/Imu"), "{text}");
    assert!(text.contains("/gnss0") && text.contains("10 msgs"), "{text}");
    let check = Command::new("rosbag").arg("check").arg(&bag).output().unwrap();
    let text = String::from_utf8_lossy(&check.stdout);
    assert!(
        check.status.success() && text.contains("Bag file does not need any migrations"),
        "{text} {}",
        String::from_utf8_lossy(&check.stderr)
    );
}

#[test]
fn real_husky_bag_decodes_every_imu_and_fix() {
    let Some(path) = data_file("bags/robot_localization_test1_husky_imu_gps_odom.bag") else { return };
    let (msgs, warn) = BagReader::read(&path, &["/imu/data", "/fix"]).unwrap();
    assert!(warn.is_none(), "{warn:?}");
    let imus: Vec<Imu> = msgs.iter().filter(|m| m.topic == "/imu/data").map(|m| Imu::deserialize(&m.data).unwrap()).collect();
    let fixes: Vec<NavSatFix> = msgs.iter().filter(|m| m.topic == "/fix").map(|m| NavSatFix::deserialize(&m.data).unwrap()).collect();
    println!("husky: {} Imu, {} NavSatFix", imus.len(), fixes.len());
    assert!(msgs.iter().filter(|m| m.topic == "/imu/data").all(|m| m.msg_type == "sensor_msgs/Imu"));
    // 395 s at 30 Hz and 2.5 Hz.
    assert!(imus.len() > 11_000 && fixes.len() > 900, "{} {}", imus.len(), fixes.len());
    // The IMU reads gravity on +y (frame imu_link).
    let mean_y: f64 = imus.iter().map(|m| m.linear_acceleration[1]).sum::<f64>() / imus.len() as f64;
    assert!(mean_y > 9.0, "gravity on +y expected, mean a_y {mean_y}");
    assert!(fixes.iter().all(|f| f.latitude.is_finite() && f.position_covariance[0] >= 0.0));
}

/// Debian's `rosbag play` delivers a simulated sequence to a subscriber (roscore on a private port).
#[test]
fn rosbag_play_delivers_a_simulated_sequence() {
    if !common::tool_available("roscore", "--help") {
        return;
    }
    let out = out_dir("bag_play");
    let sim = Command::new(common::bin())
        .args(["sim", "--scenario", "robot", "--duration", "3", "--out"])
        .arg(&out)
        .env("ICGVINS_DATA", common::data_dir())
        .output()
        .unwrap();
    assert!(sim.status.success(), "{}", String::from_utf8_lossy(&sim.stderr));
    let port = 11000 + (std::process::id() % 500) as u16;
    let master = common::RosMaster::start(port);
    let env = master.env.clone();
    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/ros/count_messages.py");
    let result = subscriber_counts(&script, &env, &out.join("sequence.bag"));
    drop(master);
    let counts = result.expect("the subscriber reported");
    println!("subscriber: {counts}");
    // 3 s of robot: 200 Hz IMU, 20 Hz camera, 1 Hz GNSS; everything the bag holds arrives.
    assert_eq!(counts, "/imu0=601 /gnss0=4 /cam0=61");
}

/// The last line of the counting subscriber after `rosbag play` of `bag` (it prints `ready` first).
fn subscriber_counts(script: &std::path::Path, env: &[(String, String)], bag: &std::path::Path) -> Option<String> {
    let mut sub = Command::new("/usr/bin/python3")
        .arg(script)
        .arg("25")
        .envs(env.iter().cloned())
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(sub.stdout.take().unwrap()).lines();
    // `ready` comes once its subscriptions are registered with the master; rosbag's `--delay` then
    // waits after advertising each topic for the subscriber to connect (no fixed sleep).
    assert_eq!(lines.next().and_then(|l| l.ok()).as_deref(), Some("ready"));
    let play = Command::new("rosbag")
        .args(["play", "-q", "--delay=1", "--queue=10000"])
        .arg(bag)
        .envs(env.iter().cloned())
        .stdin(Stdio::null())
        .output()
        .unwrap();
    assert!(play.status.success(), "{}", String::from_utf8_lossy(&play.stderr));
    let last = lines.map_while(Result::ok).last();
    let _ = sub.wait();
    last
}

/// A header whose `index_pos` points into the header itself (or past the end) is read record by
/// record, as a bag without its index: the rosbag crate would slice backwards and panic.
#[test]
fn a_damaged_index_position_reads_in_file_order() {
    let dir = out_dir("bag_bad_index_pos");
    let good = dir.join("good.bag");
    write_test_bag(&good);
    let data = std::fs::read(&good).unwrap();
    let at = data.windows(10).position(|w| w == b"index_pos=").unwrap() + 10;
    for pos in [14u64, 100, data.len() as u64, u64::MAX] {
        let mut bad = data.clone();
        bad[at..at + 8].copy_from_slice(&pos.to_le_bytes());
        let path = dir.join(format!("index_{pos}.bag"));
        std::fs::write(&path, &bad).unwrap();
        let (msgs, warn) = BagReader::read(&path, &[]).unwrap();
        // The warning says what is wrong with the header.
        assert!(warn.as_ref().is_some_and(|w| w.contains(&format!("index_pos {pos}"))), "index_pos {pos}: {warn:?}");
        assert_eq!(msgs.len(), 2010, "index_pos {pos}");
    }
}
