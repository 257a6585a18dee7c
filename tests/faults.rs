//! The fault-injection suite: `icgvins faults` damages a rendered `robot` minute (seed 3; the Mako
//! camera at half its resolution so that the fifteen copies fit a CI disk), every copy is replayed in
//! gvins mode, and for each fault the outcome is asserted: the exit, the anomalies counted (exactly
//! those), the frames kept, and the real-time output's error against the exact truth in the fault's
//! span and after it. The bounds are the figures this suite measured (replay is deterministic) with
//! a quarter on top; the 3 min version of the table is `scripts/fault-table.sh`.
mod common;

use common::{bin, data_file, out_dir};
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

/// What one fault must give.
struct Expect {
    fault: &'static str,
    /// Every anomaly counted, exactly; a count of `None` is the manifest's number of messages changed.
    anomalies: &'static [(&'static str, Option<u64>)],
    /// Frames the front end got fewer than the undamaged run's.
    frames_lost: u64,
    /// Largest position error in the fault's span and 2 s after it, and over the rest of the run (m).
    max_in: f64,
    max_rest: f64,
    /// The real-time output is the undamaged run's, byte for byte.
    same_as_clean: bool,
}

const EXPECT: &[Expect] = &[
    Expect {
        fault: "imu_gap_0.5s",
        anomalies: &[("imu_gap", Some(1))],
        frames_lost: 0,
        max_in: 0.105,
        max_rest: 0.099,
        same_as_clean: false,
    },
    // Five seconds without a reading: bridged between the readings at its ends, the gap's nodes tied
    // by IMU factors as loose as five seconds of unmeasured motion can be (0.346 m at its worst).
    Expect { fault: "imu_gap_5s", anomalies: &[("imu_gap", Some(1))], frames_lost: 0, max_in: 0.43, max_rest: 0.099, same_as_clean: false },
    // Replay orders the IMU by header stamp: the 20 stamps a second back land on those of the
    // readings there (duplicates), and their own place is a bridged gap.
    Expect {
        fault: "imu_time_backwards",
        anomalies: &[("imu_duplicate", Some(20)), ("imu_gap", Some(1))],
        frames_lost: 0,
        max_in: 0.065,
        max_rest: 0.093,
        same_as_clean: false,
    },
    Expect {
        fault: "imu_duplicate_stamps",
        anomalies: &[("imu_duplicate", None)],
        frames_lost: 0,
        max_in: 0.09,
        max_rest: 0.09,
        same_as_clean: true,
    },
    Expect {
        fault: "imu_nan_inf",
        anomalies: &[("imu_non_finite", Some(20)), ("imu_gap", Some(1))],
        frames_lost: 0,
        max_in: 0.065,
        max_rest: 0.093,
        same_as_clean: false,
    },
    Expect {
        fault: "camera_blackout_10s",
        anomalies: &[("image_gap", Some(1))],
        frames_lost: 200,
        max_in: 0.098,
        max_rest: 0.099,
        same_as_clean: false,
    },
    // Twenty frames in a row undecodable: also a camera gap of just over a second.
    Expect {
        fault: "image_corrupt",
        anomalies: &[("image_undecodable", Some(20)), ("image_gap", Some(1))],
        frames_lost: 20,
        max_in: 0.065,
        max_rest: 0.089,
        same_as_clean: false,
    },
    Expect {
        fault: "image_unsupported",
        anomalies: &[("image_undecodable", Some(20)), ("image_gap", Some(1))],
        frames_lost: 20,
        max_in: 0.065,
        max_rest: 0.089,
        same_as_clean: false,
    },
    Expect {
        fault: "image_wrong_size",
        anomalies: &[("image_unusable", Some(20))],
        frames_lost: 20,
        max_in: 0.065,
        max_rest: 0.089,
        same_as_clean: false,
    },
    Expect {
        fault: "gnss_jump_50m",
        anomalies: &[("gnss_jump", Some(5))],
        frames_lost: 0,
        max_in: 0.11,
        max_rest: 0.089,
        same_as_clean: false,
    },
    // Fifteen fixes skipped: a 16 s dropout six seconds after the initialization, while the heading is
    // still uncertain; the first fix after it is aligned to.
    Expect {
        fault: "gnss_bad_std",
        anomalies: &[("gnss_zero_std", Some(5)), ("gnss_bad_covariance", Some(5)), ("gnss_std_above_threshold", Some(5))],
        frames_lost: 0,
        max_in: 0.33,
        max_rest: 0.087,
        same_as_clean: false,
    },
    // No fix from 18 s to the end: 42 s of VIO (1.01 m at 60 s, 1.4 % of the distance) six seconds
    // after the initialization, the biases not yet converged.
    Expect { fault: "gnss_outage_120s", anomalies: &[], frames_lost: 0, max_in: 1.27, max_rest: 0.08, same_as_clean: false },
    // Cut at 60 %: the first 36 s are replayed (the frames after the cut are lost).
    Expect {
        fault: "truncated",
        anomalies: &[("bag_damaged", Some(1))],
        frames_lost: 480,
        max_in: 0.065,
        max_rest: 0.09,
        same_as_clean: false,
    },
    // One chunk (768 KiB: three frames and 0.155 s of IMU) skipped. (With the old gap noise, a
    // constant unmeasured rate over the whole gap, the keyframe after it was solved 0.8 deg off and
    // the output restarted from it was 0.45 m off for 0.3 s: docs/experiments.md.)
    Expect {
        fault: "corrupt_chunk",
        anomalies: &[("bag_damaged", Some(1)), ("imu_gap", Some(1))],
        frames_lost: 3,
        max_in: 0.065,
        max_rest: 0.105,
        same_as_clean: false,
    },
    // Read in file order without the index: the same messages, the same output.
    Expect {
        fault: "damaged_header",
        anomalies: &[("bag_damaged", Some(1))],
        frames_lost: 0,
        max_in: 0.065,
        max_rest: 0.09,
        same_as_clean: true,
    },
];

fn run(config: &Path, bag: &Path, out: &Path) -> (std::process::Output, Value) {
    let o = common::run_gvins(config, bag, out);
    let s = std::fs::read_to_string(out.join("summary.json")).map(|t| serde_json::from_str(&t).unwrap()).unwrap_or(Value::Null);
    (o, s)
}

/// (seconds since the truth's start, position error) of each real-time pose.
fn errors(gt: &Path, est: &Path) -> Vec<(f64, f64)> {
    let gt = icgvins::io::read_trajectory(gt).unwrap();
    let est = icgvins::io::read_trajectory(est).unwrap();
    icgvins::eval::associate(&gt, &est, 0.003).into_iter().map(|(i, j)| (gt[i].0 - gt[0].0, (est[j].1 - gt[i].1).norm())).collect()
}

#[test]
fn every_fault_gives_its_counted_skip_and_a_bounded_error() {
    if data_file("euroc_v101/mav0/cam0/data").is_none() {
        return;
    }
    let dir = out_dir("faults");
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("src/sim/scenarios/robot.yaml")).unwrap();
    let mut spec: serde_yaml::Value = serde_yaml::from_str(&text).unwrap();
    spec["camera"]["resolution"] = serde_yaml::from_str("[640, 512]").unwrap();
    spec["camera"]["intrinsic"] = serde_yaml::from_str("[393.58, 393.695, 320.0, 256.0]").unwrap();
    std::fs::write(dir.join("spec.yaml"), serde_yaml::to_string(&spec).unwrap()).unwrap();
    let seq = dir.join("seq");
    let o = Command::new(bin())
        .args(["sim", "--spec"])
        .arg(dir.join("spec.yaml"))
        .args(["--duration", "60", "--seed", "3", "--out"])
        .arg(&seq)
        .env("ICGVINS_DATA", common::data_dir())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o =
        Command::new(bin()).args(["faults", "--bag"]).arg(seq.join("sequence.bag")).arg("--out").arg(dir.join("faults")).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let manifest: Value = serde_json::from_str(&std::fs::read_to_string(dir.join("faults/faults.json")).unwrap()).unwrap();
    let listed: Vec<&str> = manifest["faults"].as_array().unwrap().iter().map(|f| f["fault"].as_str().unwrap()).collect();
    assert_eq!(listed, EXPECT.iter().map(|e| e.fault).collect::<Vec<_>>(), "every fault is written and expected");

    let (config, gt) = (seq.join("config.yaml"), seq.join("groundtruth.tum"));
    let (o, clean) = run(&config, &seq.join("sequence.bag"), &dir.join("run/clean"));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let clean_traj = std::fs::read(dir.join("run/clean/trajectory.tum")).unwrap();
    let clean_max = errors(&gt, &dir.join("run/clean/trajectory.tum")).iter().map(|e| e.1).fold(0.0, f64::max);
    println!("undamaged: max error {clean_max:.3} m, {} frames", clean["frames"]);
    let mut failures = Vec::new();
    for (e, m) in EXPECT.iter().zip(manifest["faults"].as_array().unwrap()) {
        let bag = Path::new(m["file"].as_str().unwrap()).to_path_buf();
        let out = dir.join("run").join(e.fault);
        let (o, s) = run(&config, &bag, &out);
        let _ = std::fs::remove_file(&bag);
        let stderr = String::from_utf8_lossy(&o.stderr);
        if !o.status.success() {
            failures.push(format!("{}: exit {:?}: {}", e.fault, o.status.code(), stderr.lines().last().unwrap_or("")));
            continue;
        }
        let changed = m["changed"].as_u64().unwrap();
        let want: BTreeMap<String, u64> = e.anomalies.iter().map(|(k, n)| (k.to_string(), n.unwrap_or(changed))).collect();
        let got: BTreeMap<String, u64> =
            s["anomalies"].as_object().unwrap().iter().map(|(k, v)| (k.clone(), v.as_u64().unwrap())).collect();
        let lost = clean["frames"].as_u64().unwrap() - s["frames"].as_u64().unwrap();
        // The span changed (file faults: the run from the fault's share of the bag on).
        let span = m["window_s"].as_array().map(|w| (w[0].as_f64().unwrap(), w[1].as_f64().unwrap())).unwrap_or((18.0, 18.0));
        let err = errors(&gt, &out.join("trajectory.tum"));
        let max_of = |f: &dyn Fn(f64) -> bool| err.iter().filter(|x| f(x.0)).map(|x| x.1).fold(0.0, f64::max);
        let max_in = max_of(&|t| t >= span.0 && t < span.1 + 2.0);
        let max_rest = max_of(&|t| t < span.0 || t >= span.1 + 2.0);
        let warnings = stderr.lines().filter(|l| l.starts_with("warning:")).count();
        println!(
            "{:<22} anomalies {:?}, {} frames lost, max error {:.3} m in [{:.1}, {:.1}+2) s, {:.3} m elsewhere; {} warning lines",
            e.fault, got, lost, max_in, span.0, span.1, max_rest, warnings
        );
        if got != want {
            failures.push(format!("{}: anomalies {got:?}, expected {want:?}", e.fault));
        }
        if lost != e.frames_lost {
            failures.push(format!("{}: {lost} frames lost, expected {}", e.fault, e.frames_lost));
        }
        if max_in > e.max_in || max_rest > e.max_rest {
            failures.push(format!("{}: max error {max_in:.3} / {max_rest:.3} m, bounds {} / {}", e.fault, e.max_in, e.max_rest));
        }
        let same = std::fs::read(out.join("trajectory.tum")).unwrap() == clean_traj;
        if same != e.same_as_clean {
            failures.push(format!("{}: output the undamaged run's: {same}, expected {}", e.fault, e.same_as_clean));
        }
        // A fault is told in a handful of lines (each kind's first few, then only counted), not one per message.
        if warnings > 5 * want.len().max(1) {
            failures.push(format!("{}: {warnings} warning lines", e.fault));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
