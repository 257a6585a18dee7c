//! GNSS/INS on the real EuRoC V1_01 IMU (ADIS16448, 145 s) with GNSS simulated from its truth
//! (sigma 20 cm, 10 Hz): accuracy against the truth, GNSS outages, and bad input.
mod common;

use common::{bin, data_file, out_dir};
use icgvins::eval::{self, Alignment};
use std::path::{Path, PathBuf};
use std::process::Command;

const IMU: &str = "euroc_v101/mav0/imu0/data.csv";
const GNSS: &str = "euroc_v101/gnss_sim_sigma20cm_10hz.txt";
const TRUTH: &str = "euroc_v101/groundtruth.tum";

fn config() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("config/euroc.yaml")
}

fn run(imu: &Path, gnss: &Path, out: &Path) -> serde_json::Value {
    run_with(&config(), imu, gnss, out)
}

fn run_with(config: &Path, imu: &Path, gnss: &Path, out: &Path) -> serde_json::Value {
    let o = Command::new(bin())
        .args(["run", "--mode", "gins", "--config"])
        .arg(config)
        .arg("--imu")
        .arg(imu)
        .arg("--gnss")
        .arg(gnss)
        .arg("--out")
        .arg(out)
        .output()
        .expect("icgvins runs");
    assert!(o.status.success(), "run failed: {}", String::from_utf8_lossy(&o.stderr));
    println!("{}", String::from_utf8_lossy(&o.stdout));
    let s = std::fs::read_to_string(out.join("summary.json")).expect("summary.json");
    serde_json::from_str(&s).expect("summary.json parses")
}

fn metrics(truth: &Path, est: &Path) -> eval::Metrics {
    let gt = icgvins::io::read_trajectory(truth).unwrap();
    let e = icgvins::io::read_trajectory(est).unwrap();
    eval::evaluate(&gt, &e, Alignment::Se3).unwrap()
}

#[test]
fn gins_accuracy_on_real_imu() {
    let (Some(imu), Some(gnss), Some(truth)) = (data_file(IMU), data_file(GNSS), data_file(TRUTH)) else { return };
    let out = out_dir("euroc_gins");
    let s = run(&imu, &gnss, &out);
    let rt = metrics(&truth, &out.join("trajectory.tum"));
    let kf = metrics(&truth, &out.join("keyframes.tum"));
    println!(
        "trajectory.tum: ATE {:.4} m ARE {:.3} deg; keyframes.tum: ATE {:.4} m ARE {:.3} deg; init after {} s",
        rt.ate_m, rt.are_deg, kf.ate_m, kf.are_deg, s["init_time_s"]
    );
    assert_eq!(s["imu_samples"], 29120);
    assert_eq!(s["gnss_fixes"], 1448);
    assert!(s["init_time_s"].as_f64().is_some(), "initialization never completed");
    // Measured (deterministic, one real recording): 0.101 m, 0.054 m, 1.92 deg; bounds 10 % above.
    assert!(rt.ate_m <= 0.111, "real-time ATE {} m", rt.ate_m);
    assert!(kf.ate_m <= 0.060, "keyframe ATE {} m", kf.ate_m);
    assert!(rt.are_deg <= 2.1, "real-time ARE {} deg", rt.are_deg);
    // The real-time output covers everything after the initialization, at IMU rate.
    let init = s["init_time_s"].as_f64().unwrap();
    let expected = ((s["data_s"].as_f64().unwrap() - init) * 200.0) as i64;
    assert!(
        (s["realtime_poses"].as_i64().unwrap() - expected).abs() < 400,
        "{} real-time poses, expected ~{expected}",
        s["realtime_poses"]
    );
}

/// `output_covariance` writes the newest window node and its marginal covariance after each solve
/// without touching the estimate (the same trajectory to the byte), one row per solve, and `icgvins
/// nees` reads them back against the truth.
#[test]
fn the_covariance_output_leaves_the_estimate_alone() {
    let (Some(imu), Some(gnss), Some(truth)) = (data_file(IMU), data_file(GNSS), data_file(TRUTH)) else { return };
    let out = out_dir("euroc_covariance");
    let cfg = out.join("covariance.yaml");
    std::fs::write(&cfg, std::fs::read_to_string(config()).unwrap() + "\noutput_covariance: true\n").unwrap();
    let (plain, with) = (out.join("plain"), out.join("with"));
    run(&imu, &gnss, &plain);
    let s = run_with(&cfg, &imu, &gnss, &with);
    assert!(!plain.join("covariance.txt").exists(), "off by default");
    let traj = |d: &Path| std::fs::read(d.join("trajectory.tum")).unwrap();
    assert!(traj(&plain) == traj(&with), "the covariance output changed the estimate");
    let rows = icgvins::io::covariance::read(&with.join("covariance.txt")).unwrap();
    // One row per solve: a node at each 10 Hz fix after the initialization (the batch's nodes
    // before it had no solve of their own).
    let nodes = s["keyframes"].as_u64().unwrap() as usize;
    let after_init = s["data_s"].as_f64().unwrap() - s["init_time_s"].as_f64().unwrap();
    println!("{} covariance rows for {nodes} nodes, {after_init:.1} s after the initialization", rows.len());
    assert!(rows.len() as f64 >= 0.9 * 10.0 * after_init && rows.len() <= nodes, "{} rows for {nodes} nodes", rows.len());
    assert!(rows.iter().all(|r| r.cov_p_w.symmetric_eigenvalues().min() > 0.0 && r.cov_att_w.symmetric_eigenvalues().min() > 0.0));
    let gt = icgvins::io::read_trajectory(&truth).unwrap();
    let nees = eval::nees::run_nees(&gt, &rows, 1).unwrap();
    let rep = eval::nees::average(&[nees], 1.0).unwrap();
    // The EuRoC truth is in the motion-capture frame, not the world's: no NEES figure here (the
    // simulated sequences share their truth's frame: scripts/nees.sh); the rows match it in time.
    assert!(rep.bins as f64 >= 0.9 * (s["data_s"].as_f64().unwrap() - s["init_time_s"].as_f64().unwrap()) - 2.0, "{} bins", rep.bins);
    // The command line: a table and a plot; two truths for one run is a one-line error.
    let cov = with.join("covariance.txt");
    let o = Command::new(bin())
        .args(["nees", "--gt"])
        .arg(&truth)
        .arg("--cov")
        .arg(&cov)
        .arg("--plot")
        .arg(out.join("nees.svg"))
        .output()
        .unwrap();
    assert!(o.status.success() && String::from_utf8_lossy(&o.stdout).contains("yaw"), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(std::fs::read_to_string(out.join("nees.svg")).unwrap().contains("<polyline"));
    let o = Command::new(bin()).args(["nees", "--gt"]).arg(&truth).arg(&truth).arg("--cov").arg(&cov).arg(&cov).arg(&cov).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("--gt") && err.trim().lines().count() == 1, "{err}");
}

/// Position errors after aligning on the poses outside `gaps` (seconds from the first IMU sample).
fn errors_outside_aligned(truth: &Path, est: &Path, t0: f64, gaps: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let gt = icgvins::io::read_trajectory(truth).unwrap();
    let e = icgvins::io::read_trajectory(est).unwrap();
    let pairs = eval::associate(&gt, &e, eval::MAX_DIFF_S);
    let inside = |t: f64| gaps.iter().any(|(a, b)| t - t0 >= *a && t - t0 < *b);
    let (src, dst): (Vec<_>, Vec<_>) = pairs.iter().filter(|(i, _)| !inside(gt[*i].0)).map(|&(i, j)| (e[j].1, gt[i].1)).unzip();
    let (r, t) = eval::align::umeyama_se3(&src, &dst).unwrap();
    pairs.iter().map(|&(i, j)| (gt[i].0 - t0, (gt[i].1 - (r * e[j].1 + t)).norm())).collect()
}

#[test]
fn gins_survives_gnss_outages() {
    let (Some(imu), Some(gnss), Some(truth)) = (data_file(IMU), data_file(GNSS), data_file(TRUTH)) else { return };
    let out = out_dir("euroc_outage");
    let t0 = 1_403_715_273.262_143;
    // After the initialization (50.7 s: the batch's heading on this slow take-off).
    let gaps = [(60.0, 90.0), (100.0, 130.0)];
    let text = std::fs::read_to_string(&gnss).unwrap();
    let kept: String = text
        .lines()
        .filter(|l| {
            l.starts_with('#')
                || l.split_whitespace()
                    .next()
                    .and_then(|t| t.parse::<f64>().ok())
                    .map(|t| !gaps.iter().any(|(a, b)| t - t0 >= *a && t - t0 < *b))
                    .unwrap_or(true)
        })
        .map(|l| format!("{l}\n"))
        .collect();
    let cut = out.join("gnss_outages.txt");
    std::fs::write(&cut, kept).unwrap();
    run(&imu, &cut, &out);
    let err = errors_outside_aligned(&truth, &out.join("trajectory.tum"), t0, &gaps);
    for (a, b) in gaps {
        let inside: Vec<f64> = err.iter().filter(|(t, _)| *t >= a && *t < b).map(|x| x.1).collect();
        let rmse = (inside.iter().map(|x| x * x).sum::<f64>() / inside.len() as f64).sqrt();
        let max = inside.iter().copied().fold(0.0, f64::max);
        let after: f64 = err.iter().filter(|(t, _)| *t >= b + 5.0 && *t < b + 10.0).map(|x| x.1).fold(0.0, f64::max);
        println!("outage [{a}, {b}) s: RMSE {rmse:.2} m, max {max:.2} m; max error 5-10 s after it {after:.3} m");
        assert!(rmse <= 10.0, "RMSE inside the outage {rmse} m (at most 10 m with this MEMS IMU)");
        assert!(after < 0.3, "not back under 0.3 m within 5 s of the outage's end: {after} m");
    }
}

#[test]
fn bad_input_is_counted_not_fatal() {
    let (Some(imu), Some(gnss), Some(truth)) = (data_file(IMU), data_file(GNSS), data_file(TRUTH)) else { return };
    let out = out_dir("euroc_bad_input");
    // IMU: NaN rows, two stamps swapped (time going backwards), and a 2 s hole at 60 s.
    let lines: Vec<String> = std::fs::read_to_string(&imu).unwrap().lines().map(str::to_string).collect();
    let mut bad = Vec::new();
    for (k, l) in lines.iter().enumerate() {
        if (12000..12400).contains(&k) {
            continue;
        }
        if k % 5000 == 17 {
            let f: Vec<&str> = l.split(',').collect();
            bad.push(format!("{},nan,{},{},{},{},{}", f[0], f[2], f[3], f[4], f[5], f[6]));
            continue;
        }
        bad.push(l.clone());
    }
    bad.swap(20001, 20002);
    bad.insert(9000, "this is not a number".into());
    // A stamp thrown 1e6 s ahead (a damaged message): bridging it would take 2e8 samples.
    let f: Vec<&str> = lines[25000].split(',').collect();
    let far = f[0].parse::<u64>().unwrap() + 1_000_000_000_000_000;
    bad.insert(25000, std::iter::once(far.to_string()).chain(f[1..].iter().map(|x| x.to_string())).collect::<Vec<_>>().join(","));
    let bad_imu = out.join("imu_bad.csv");
    std::fs::write(&bad_imu, bad.join("\n") + "\n").unwrap();
    // GNSS: zero-std rows and a 100 m jump.
    let mut g: Vec<String> = std::fs::read_to_string(&gnss).unwrap().lines().map(str::to_string).collect();
    for k in [300, 301, 302] {
        let mut f: Vec<String> = g[k].split_whitespace().map(str::to_string).collect();
        f[4] = "0.000".into();
        g[k] = f.join(" ");
    }
    let mut f: Vec<String> = g[700].split_whitespace().map(str::to_string).collect();
    let lat: f64 = f[1].parse().unwrap();
    f[1] = format!("{:.10}", lat + 100.0 / 111_200.0);
    g[700] = f.join(" ");
    // A fix stamped 1e6 s ahead: it is never reached, and the run says so.
    let mut f: Vec<String> = g[900].split_whitespace().map(str::to_string).collect();
    f[0] = format!("{:.3}", f[0].parse::<f64>().unwrap() + 1e6);
    g.insert(900, f.join(" "));
    let bad_gnss = out.join("gnss_bad.txt");
    std::fs::write(&bad_gnss, g.join("\n") + "\n").unwrap();

    let s = run(&bad_imu, &bad_gnss, &out);
    let an = &s["anomalies"];
    println!("anomalies: {an}");
    for kind in [
        "imu_non_finite",
        "imu_time_backwards",
        "imu_gap",
        "imu_malformed_line",
        "imu_time_jump",
        "gnss_zero_std",
        "gnss_jump",
        "gnss_after_imu_end",
    ] {
        assert!(an[kind].as_u64().unwrap_or(0) >= 1, "{kind} not counted: {an}");
    }
    let m = metrics(&truth, &out.join("trajectory.tum"));
    println!("with bad input: ATE {:.3} m ARE {:.2} deg", m.ate_m, m.are_deg);
    // Bridged gaps carry the uncertainty of unmeasured motion and jumps are reweighted, so the run
    // stays close to the clean one (0.12 m): a 2 s IMU hole in flight costs decimetres, not kilometres.
    assert!(m.ate_m.is_finite() && m.ate_m < 0.5, "bad input spoiled the run: ATE {} m", m.ate_m);
}

#[test]
fn wrong_config_and_missing_files_give_one_line_errors() {
    let out = out_dir("cli_errors");
    let cfg = out.join("bad.yaml");
    let text = std::fs::read_to_string(config()).unwrap().replace("gnssthreshold", "gnss_treshold");
    std::fs::write(&cfg, text).unwrap();
    let run = |cfg: &Path, imu: &str| {
        Command::new(bin())
            .args(["run", "--config"])
            .arg(cfg)
            .args(["--imu", imu, "--gnss", "/nonexistent/gnss.txt", "--out"])
            .arg(&out)
            .output()
            .unwrap()
    };
    let o = run(&cfg, "/nonexistent/imu.csv");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(err.contains("gnss_treshold") && err.trim().lines().count() == 1, "{err}");
    let o = run(&config(), "/nonexistent/imu.csv");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(err.contains("/nonexistent/imu.csv") && err.trim().lines().count() == 1, "{err}");
}
