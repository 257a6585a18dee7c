//! The live node against Debian's real ROS 1 tools: roscore on a private port, `icgvins ros`
//! started, `rosbag play` of a simulated sequence, the odometry recorded by `rostopic echo`; then
//! SIGINT, after which every output file is complete. The live estimate must be within 2x of the
//! deterministic replay's accuracy on the same bag, and the odometry at the IMU rate. `roslaunch`
//! starts the node from launch/icgvins.launch with launch/ (the ROS package) on ROS_PACKAGE_PATH.
mod common;

use common::{bin, out_dir, RosMaster};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

fn ate(gt: &Path, est: &Path) -> f64 {
    let gt = icgvins::io::read_trajectory(gt).unwrap();
    let est = icgvins::io::read_trajectory(est).unwrap();
    icgvins::eval::evaluate(&gt, &est, icgvins::eval::Alignment::None).unwrap().ate_m
}

/// The ROS tests run one at a time: a live node sharing two cores with another would measure the
/// machine, not the node.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn sigint(child: &std::process::Child) {
    let _ = Command::new("kill").args(["-INT", &child.id().to_string()]).status();
}

fn wait_for(child: &mut std::process::Child, secs: u64) -> Option<std::process::ExitStatus> {
    for _ in 0..secs * 10 {
        if let Ok(Some(s)) = child.try_wait() {
            return Some(s);
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    let _ = child.kill();
    None
}

/// Simulates a sequence (seed 2) into `dir` and replays it deterministically in `mode`: the config, the
/// bag and the replay's ATE.
fn sim_and_replay(dir: &Path, sim_args: &[&str], mode: &str) -> (std::path::PathBuf, std::path::PathBuf, f64) {
    sim_and_replay_with(dir, sim_args, mode, |c| c)
}

/// The same with the simulated config edited (its text) before the replay.
fn sim_and_replay_with(
    dir: &Path,
    sim_args: &[&str],
    mode: &str,
    edit: impl FnOnce(String) -> String,
) -> (std::path::PathBuf, std::path::PathBuf, f64) {
    let o = Command::new(bin())
        .arg("sim")
        .args(sim_args)
        .args(["--seed", "2", "--out"])
        .arg(dir)
        .env("ICGVINS_DATA", common::data_dir())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (cfg, bag) = (dir.join("config.yaml"), dir.join("sequence.bag"));
    let text = std::fs::read_to_string(&cfg).unwrap();
    std::fs::write(&cfg, edit(text)).unwrap();
    let o = Command::new(bin())
        .args(["run", "--mode", mode, "--config"])
        .arg(&cfg)
        .arg("--bag")
        .arg(&bag)
        .arg("--out")
        .arg(dir.join("replay"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let replay_ate = ate(&dir.join("groundtruth.tum"), &dir.join("replay/trajectory.tum"));
    (cfg, bag, replay_ate)
}

/// Starts a master and `icgvins ros`, plays the bag into it, stops the node with SIGINT once it has
/// published the pose of the last IMU sample and checks it stopped cleanly; returns the number of
/// odometry messages `rostopic echo` recorded (when `echo`).
///
/// `deaf`: (topic, type) of publishers registered with the master before the node starts whose
/// slave API accepts connections and never answers (a hung driver); the data then starts after
/// the node's time limit on a publisher's handshake has passed.
fn play_live(cfg: &Path, bag: &Path, mode: &str, live: &Path, port: u16, echo: bool, deaf: &[(&str, &str)]) -> usize {
    let master = RosMaster::start(port);
    let env = master.env.clone();
    let master_uri = &env.iter().find(|(k, _)| k == "ROS_MASTER_URI").unwrap().1;
    deaf.iter().for_each(|(topic, msg_type)| register_deaf_publisher(master_uri, topic, msg_type));
    // A process on the master, its output to `stdout` (and its stderr kept when `stderr`).
    let spawn = |program: &Path, args: &[&std::ffi::OsStr], stdout: Stdio, stderr: bool| {
        Command::new(program)
            .args(args)
            .envs(env.clone())
            .stdin(Stdio::null())
            .stdout(stdout)
            .stderr(if stderr { Stdio::piped() } else { Stdio::null() })
            .spawn()
            .unwrap()
    };
    let os = |a: &'static str| std::ffi::OsStr::new(a);
    let args = [os("ros"), os("--mode"), std::ffi::OsStr::new(mode), os("--config"), cfg.as_os_str(), os("--out"), live.as_os_str()];
    let mut node = spawn(&bin(), &args, Stdio::null(), true);
    let odom_path = live.with_extension("odometry.csv");
    let rostopic = Path::new("rostopic");
    let mut recorder = echo.then(|| {
        let odom_csv = std::fs::File::create(&odom_path).unwrap();
        spawn(rostopic, &[os("echo"), os("-p"), os("/icgvins/odometry")], odom_csv.into(), false)
    });
    // The node, the recorder and the end-of-data waiter (below) are registered with the master before
    // the data starts: the node has advertised its odometry (it subscribes first), the others are
    // listed as its subscribers.
    let ros = |args: &[&str]| {
        Command::new(args[0])
            .args(&args[1..])
            .envs(env.clone())
            .stdin(Stdio::null())
            .output()
            .map(|o| String::from_utf8_lossy(&o.stdout).to_string())
    };
    // The end of the data: the node has published the pose of the bag's last IMU sample (the truth
    // ends with it). Messages of one topic come in order, so by then every IMU message was taken in;
    // waiting on this instead of a fixed time after `rosbag play` returns.
    let gt = icgvins::io::read_trajectory(&bag.with_file_name("groundtruth.tum")).unwrap();
    let t_end = gt.last().unwrap().0 - 0.002;
    let filter = format!("m.header.stamp.to_sec() >= {t_end:.6}");
    let waiter_args = [os("echo"), os("-n"), os("1"), os("--filter"), std::ffi::OsStr::new(&filter), os("/icgvins/odometry")];
    let mut last_pose = spawn(rostopic, &waiter_args, Stdio::null(), false);
    let subscribers = 1 + echo as usize;
    let registered = (0..300).any(|_| {
        let up = ros(&["rostopic", "list"]).map(|l| l.contains("/icgvins/odometry")).unwrap_or(false);
        let heard = ros(&["rostopic", "info", "/icgvins/odometry"])
            .map(|i| i.split("Subscribers:").nth(1).is_some_and(|s| s.matches("* /").count() >= subscribers))
            .unwrap_or(false);
        up && heard || {
            std::thread::sleep(Duration::from_millis(100));
            false
        }
    });
    assert!(registered, "the node and its {subscribers} subscribers did not register within 30 s");
    // `--delay`: after advertising each topic rosbag waits for its subscribers to connect; without
    // it the first IMU message can go out before the node's connection is up (8000 of 8001 seen).
    // `--queue`: the player's outgoing queue per subscriber (100 messages, 0.5 s of IMU, by
    // default) drops its oldest when the link falls behind; the node's reader waits rather than
    // drops (`ros::tcpros_in`), so a slow node must not lose what this queue can hold.
    // The node's `HANDSHAKE` (5 s) on a deaf publisher, before it tries the bag's.
    let delay = if deaf.is_empty() { "--delay=1" } else { "--delay=8" };
    let play = Command::new("rosbag")
        .args(["play", "-q", delay, "--queue=10000"])
        .arg(bag)
        .envs(env.clone())
        .stdin(Stdio::null())
        .output()
        .unwrap();
    assert!(play.status.success(), "{}", String::from_utf8_lossy(&play.stderr));
    let reached = wait_for(&mut last_pose, 60).map(|s| s.success()).unwrap_or(false);
    sigint(&node);
    let status = wait_for(&mut node, 20);
    if let Some(r) = recorder.as_mut() {
        sigint(r);
        wait_for(r, 10);
    }
    let mut err = String::new();
    use std::io::Read;
    let _ = node.stderr.take().map(|mut e| e.read_to_string(&mut err));
    drop(master);
    assert!(reached, "no odometry at the last IMU sample's time {t_end:.3} within 60 s of the bag's end\n{err}");
    assert!(status.map(|s| s.success()).unwrap_or(false), "the node did not stop cleanly on SIGINT: {status:?}\n{err}");
    if echo {
        std::fs::read_to_string(&odom_path).unwrap().lines().skip(1).count()
    } else {
        0
    }
}

/// Registers a publisher of `topic` whose slave API accepts connections and never answers them.
fn register_deaf_publisher(master_uri: &str, topic: &str, msg_type: &str) {
    use icgvins::ros::xmlrpc_call::{call, Value};
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let api = format!("http://127.0.0.1:{}/", listener.local_addr().unwrap().port());
    std::thread::spawn(move || {
        // Held open, never read: the caller waits for an answer that does not come.
        let held: Vec<_> = listener.incoming().collect();
        drop(held);
    });
    let caller = format!("/deaf_driver{}", topic.replace('/', "_"));
    let params = [Value::Str(caller), Value::Str(topic.into()), Value::Str(msg_type.into()), Value::Str(api)];
    let reply = call(master_uri, "registerPublisher", &params, Duration::from_secs(5)).unwrap();
    assert!(matches!(&reply, Value::Array(r) if r.first() == Some(&Value::Int(1))), "{reply:?}");
}

#[test]
fn live_node_follows_rosbag_play_and_shuts_down_cleanly() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    if !common::tool_available("roscore", "--help") {
        return;
    }
    let dir = out_dir("ros_live");
    let (cfg, bag, replay_ate) = sim_and_replay(&dir, &["--scenario", "robot", "--duration", "40", "--no-camera"], "gins");

    let live = dir.join("live");
    // Beside the bag's IMU and GNSS publishers, one of each that never answers (a hung driver): the
    // node gives up on it after its time limit and takes the bag's.
    let deaf = [("/imu0", "sensor_msgs/Imu"), ("/gnss0", "sensor_msgs/NavSatFix")];
    let odom_n = play_live(&cfg, &bag, "gins", &live, 11500 + (std::process::id() % 400) as u16, true, &deaf);

    // Every output file is complete: the summary counts every message of the bag, and none was
    // lost on the way (rosrust's subscriber lost 3 to 23 IMU messages in a run like this).
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(live.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["imu_samples"].as_u64(), Some(40 * 200 + 1), "{s}");
    assert_eq!(s["gnss_fixes"].as_u64(), Some(41), "{s}");
    assert!(s["anomalies"].get("imu_lost").is_none() && s["anomalies"].get("imu_gap").is_none(), "{s}");
    let traj = std::fs::read_to_string(live.join("trajectory.tum")).unwrap();
    assert!(traj.ends_with('\n'));
    let poses = traj.lines().filter(|l| !l.starts_with('#')).count();
    let live_ate = ate(&dir.join("groundtruth.tum"), &live.join("trajectory.tum"));
    // Odometry at the IMU rate: one message per real-time pose.
    println!("replay ATE {replay_ate:.4} m, live ATE {live_ate:.4} m; {poses} real-time poses, {odom_n} odometry messages");
    assert!(live_ate <= 2.0 * replay_ate.max(0.01), "live ATE {live_ate} vs replay {replay_ate}");
    assert!(odom_n as f64 >= 0.95 * poses as f64 && poses > 5000, "{odom_n} odometry messages for {poses} poses");
}

/// The whole real-time pipeline live: camera images through ROS into the front end and the window,
/// with a 12 s GNSS dropout (`gnss.outages`) whose return is aligned and solved over the full graph
/// on its own thread while the node publishes.
#[test]
fn live_gvins_node_tracks_the_camera_through_ros() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    if !common::tool_available("roscore", "--help") || common::data_file("euroc_v101/mav0/cam0/data").is_none() {
        return;
    }
    let dir = out_dir("ros_live_gvins");
    let dropout = |c: String| {
        assert!(c.contains("outages: []"), "the simulated config has no outages line");
        c.replace("outages: []", "outages: [[12.0, 24.0]]")
    };
    let (cfg, bag, replay_ate) = sim_and_replay_with(&dir, &["--scenario", "urban", "--duration", "30"], "gvins", dropout);
    let live = dir.join("live");
    play_live(&cfg, &bag, "gvins", &live, 11900 + (std::process::id() % 40) as u16, false, &[]);
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(live.join("summary.json")).unwrap()).unwrap();
    let live_ate = ate(&dir.join("groundtruth.tum"), &live.join("trajectory.tum"));
    println!("urban 30 s gvins: replay ATE {replay_ate:.4} m, live ATE {live_ate:.4} m; live summary {s}");
    // 10 Hz for 30 s: every image is accounted for (a frame the front end could not keep up with
    // is counted as dropped, one rosrust dropped before the node saw it as lost), keyframes carry
    // landmarks.
    let lost = s["anomalies"]["image_lost"].as_u64().unwrap_or(0);
    let frames = s["frames"].as_u64().unwrap() + s["dropped_frames"].as_u64().unwrap() + lost;
    assert!(frames >= 295, "{s}");
    assert!(s["keyframes"].as_u64().unwrap() > 100 && s["landmarks_per_keyframe"]["mean"].as_f64().unwrap() > 20.0, "{s}");
    // Accuracy is asserted on the gins live test above (within 2x of the replay, every run). With the
    // camera the live result depends on when each frame's verdicts arrive: measured 0.057-0.14 m over
    // repeated runs against 0.045 m replayed without the dropout, 0.88 m against 0.68 m with it (12 s
    // of VIO in a car at speed); so it is printed here, not asserted.
    assert!(live_ate.is_finite() && s["realtime_poses"].as_u64().unwrap() > 2000, "{s}");
    // The dropout's return, live: aligned, and the full-graph solve's result taken (it ran beside
    // the INS thread; `output_latency_ms` says whether the output paused, printed above).
    assert_eq!(s["dropouts"]["aligned"], 1, "{s}");
    assert!(s["dropouts"]["full_solves"].as_u64().unwrap_or(0) >= 1, "{s}");
    assert!(s["output_latency_ms"]["max"].as_f64().is_some(), "{s}");
}

/// A stereo pair through ROS: the node subscribes `image1_topic` beside `image_topic` and pairs the
/// two by stamp (15 s of `robot-stereo`: 10 s standing, keyframes every half second, then moving).
#[test]
fn live_stereo_node_pairs_the_two_cameras() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    if !common::tool_available("roscore", "--help") || common::data_file("euroc_v101/mav0/cam0/data").is_none() {
        return;
    }
    let dir = out_dir("ros_live_stereo");
    common::simulate(&["--scenario", "robot-stereo", "--duration", "15", "--seed", "2"], &dir);
    let (cfg, bag) = (dir.join("config.yaml"), dir.join("sequence.bag"));
    let live = dir.join("live");
    play_live(&cfg, &bag, "vins", &live, 11940 + (std::process::id() % 40) as u16, false, &[]);
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(live.join("summary.json")).unwrap()).unwrap();
    let csv = std::fs::read_to_string(live.join("frontend.csv")).unwrap();
    let keyframes: Vec<Vec<String>> =
        csv.lines().skip(1).map(|l| l.split(',').map(String::from).collect()).filter(|r: &Vec<String>| r[1] == "keyframe").collect();
    let matched = keyframes.iter().map(|r| r[11].parse::<f64>().unwrap()).sum::<f64>() / keyframes.len().max(1) as f64;
    println!("robot-stereo 15 s live: {} keyframes, {matched:.1} features per keyframe in cam1; summary {s}", keyframes.len());
    // 301 pairs at 20 Hz; an image the node could not queue is counted as dropped, one rosrust
    // dropped before the node saw it as lost, and its partner then goes alone (counted as
    // unpaired), nothing else.
    let dropped = s["dropped_frames"].as_u64().unwrap();
    let lost = s["anomalies"]["image_lost"].as_u64().unwrap_or(0);
    let frames = s["frames"].as_u64().unwrap() + dropped + lost;
    let unpaired = s["anomalies"]["stereo_unpaired"].as_u64().unwrap_or(0);
    assert!(frames >= 290, "{s}");
    assert!(unpaired <= 2 * (dropped + lost), "{s}");
    // The keyframes come in the 5 s of motion, as often as the frames the front end takes: 27-29
    // with no frame dropped; 20-21 with 44-80 of the 300 dropped (both cores kept busy, or a CI
    // host slowed to a third). At least 10, so that the mean is over the motion's keyframes
    // however fast the host; the first keyframe has no features yet to match.
    assert!(keyframes.len() >= 10 && matched >= 60.0, "{} keyframes, {matched} matched", keyframes.len());
}

#[test]
fn roslaunch_starts_the_node_with_a_config() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    if !common::tool_available("roslaunch", "--help") {
        return;
    }
    let dir = out_dir("ros_launch");
    let master = RosMaster::start(11950 + (std::process::id() % 40) as u16);
    let mut env = master.env.clone();
    let repo = env!("CARGO_MANIFEST_DIR");
    env.push(("ROS_PACKAGE_PATH".into(), format!("{repo}/launch:/usr/share")));
    let cfg = Path::new(repo).join("config/husky.yaml");
    let out = dir.join("out");
    let mut launch = Command::new("roslaunch")
        .args(["icgvins", "icgvins.launch"])
        .arg(format!("config:={}", cfg.display()))
        .arg(format!("out:={}", out.display()))
        .arg("mode:=gins")
        .envs(env.clone())
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let up = (0..100).any(|_| {
        std::thread::sleep(Duration::from_millis(200));
        Command::new("rostopic")
            .arg("list")
            .envs(env.clone())
            .output()
            .map(|o| String::from_utf8_lossy(&o.stdout).contains("/icgvins/odometry"))
            .unwrap_or(false)
    });
    sigint(&launch);
    wait_for(&mut launch, 20);
    drop(master);
    assert!(up, "roslaunch did not start /icgvins");
    assert!(out.join("summary.json").exists(), "the node wrote no summary on shutdown");
}
