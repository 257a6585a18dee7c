//! A start without GNSS (issue 17, seed 002 IV.B-C): a MAV on the EuRoC V1_01 track takes off with no
//! fix for its first 60 s (`gnss.outages`, the scenario). Camera and IMU start at the end of
//! the rest, in a frame with the yaw free; the fixes first fit the 4-DoF transform into the world in
//! closed form, then (below 5 deg) it is a variable of the window with the fixes through it, fixed
//! once the window's yaw std is below 1 deg, and the whole estimate moves into the world frame.
//! Against the same bag with every fix: the heading after the transform, the history from the
//! transform on.
//!
//! Figures here (seed 1, 90 s, 60 s off): output 3.4 s after the start (the take-off), the transform
//! fixed 12.0 s after the first fix (the bound: 20 s), yaw error there -0.33 deg (claimed
//! 1.0), history.tum from the transform on 0.0319 m against 0.0358 m with every fix. The full-length
//! runs are in docs/experiments.md ("A start without GNSS").
mod common;

use common::{bin, data_file, out_dir};
use icgvins::eval::{self, Alignment};
use icgvins::geometry::yaw_between;
use std::path::Path;
use std::process::Command;

fn run(seq: &Path, config: &Path, out: &Path) -> serde_json::Value {
    let o = Command::new(bin())
        .args(["run", "--mode", "gvins", "--config"])
        .arg(config)
        .arg("--bag")
        .arg(seq.join("sequence.bag"))
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

/// ATE of `out/history.tum` over the truth from time `from_t` (sensor clock) on.
fn history_ate(seq: &Path, out: &Path, from_t: f64) -> f64 {
    let mut gt = icgvins::io::read_trajectory(&seq.join("groundtruth.tum")).unwrap();
    gt.retain(|p| p.0 >= from_t);
    let est = icgvins::io::read_trajectory(&out.join("history.tum")).unwrap();
    eval::evaluate(&gt, &est, Alignment::None).unwrap().ate_m
}

#[test]
fn a_mav_starts_without_gnss_and_moves_into_the_gnss_frame() {
    if data_file("euroc_v101/groundtruth.tum").is_none() || data_file("euroc_v101/mav0/cam0/data").is_none() {
        return;
    }
    let dir = out_dir("gnss_free_start");
    let seq = dir.join("seq");
    let o = Command::new(bin())
        .args(["sim", "--scenario", "euroc", "--duration", "90", "--seed", "1", "--out"])
        .arg(&seq)
        .env("ICGVINS_DATA", common::data_dir())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut cfg = icgvins::config::Config::load(&seq.join("config.yaml")).unwrap();
    let full = run(&seq, &seq.join("config.yaml"), &dir.join("full"));
    cfg.init.heading = icgvins::config::HeadingSource::Vio;
    cfg.gnss.outages = vec![[0.0, 60.0]];
    std::fs::write(dir.join("vio.yaml"), cfg.to_yaml("").unwrap()).unwrap();
    let s = run(&seq, &dir.join("vio.yaml"), &dir.join("vio"));

    // Output from the take-off (the rest ends 3.4 s in), not from the first fix at 30 s.
    let init = s["init_time_s"].as_f64().unwrap();
    assert!(init < 5.0, "output starts {init} s into the data");
    // The transform: the first fit and the one that fixed it.
    let tgw = std::fs::read_to_string(dir.join("vio/tgw.txt")).unwrap();
    let rows: Vec<Vec<&str>> = tgw.lines().filter(|l| !l.starts_with('#')).map(|l| l.split_whitespace().collect()).collect();
    let first_t: f64 = rows.first().expect("no fit in tgw.txt")[0].parse().unwrap();
    let fixed = rows.iter().find(|r| r[7] == "fixed").expect("the transform was never fixed");
    let (fixed_t, fixed_std): (f64, f64) = (fixed[0].parse().unwrap(), fixed[5].parse().unwrap());
    println!("vio start: output after {init:.2} s, first fit at {first_t:.2}, fixed at {fixed_t:.2} with yaw std {fixed_std:.2} deg");
    assert!(fixed_t - first_t <= 20.0, "fixed {} s after the first fix", fixed_t - first_t);
    assert!(fixed_std <= 1.0 + 1e-3);
    // The heading right after the move into the world frame.
    let gt = icgvins::io::read_trajectory(&seq.join("groundtruth.tum")).unwrap();
    let est = icgvins::io::read_trajectory(&dir.join("vio/trajectory.tum")).unwrap();
    let after = est.iter().find(|p| p.0 >= fixed_t).expect("no output after the transform");
    let truth = gt.iter().min_by(|a, b| (a.0 - after.0).abs().total_cmp(&(b.0 - after.0).abs())).unwrap();
    let yaw_err = yaw_between(&truth.2, &after.2).to_degrees();
    println!("yaw error after the transform {yaw_err:+.2} deg");
    assert!(yaw_err.abs() <= 2.0, "yaw error {yaw_err} deg after the transform");
    assert_eq!(s["init_heading_std_deg"].as_f64().map(|x| (x - fixed_std).abs() < 0.01), Some(true), "{s}");
    // Where both used fixes (from the transform on: the fixes before it only fit the transform),
    // the history is as good as with every fix.
    let (kept, with_all) = (history_ate(&seq, &dir.join("vio"), fixed_t), history_ate(&seq, &dir.join("full"), fixed_t));
    println!("history.tum from the transform on: {kept:.4} m, with every fix {with_all:.4} m");
    assert!(kept <= 1.2 * with_all, "history {kept} m against {with_all} m with every fix");
    assert!(full["history"]["usable"].as_bool() == Some(true) && s["history"]["usable"].as_bool() == Some(true));

    // Indoors with no `origin` configured: nowhere on the Earth until the first fix (60 s in). The
    // start frame's gravity is the specific force measured at rest (its vertical accelerometer bias
    // zero by construction) and the normal gravity replaces it when the estimate moves into the
    // world; the world's origin is the first fix, so the history is compared in the truth's frame
    // (the first fix of the sequence at 0 s). Measured: output from 3.4 s, gvins.nav from the
    // first fix (60.1 s), fixed 12.0 s after it 0.01 deg off, history.tum from the transform on
    // 0.0388 m against 0.0319 m with the origin configured (1.22x).
    let mut no_origin = cfg.clone();
    let gt_origin = no_origin.origin.take().expect("the simulated config has an origin");
    std::fs::write(dir.join("no_origin.yaml"), no_origin.to_yaml("").unwrap()).unwrap();
    let n = run(&seq, &dir.join("no_origin.yaml"), &dir.join("no_origin"));
    assert!(n["init_time_s"].as_f64().unwrap() < 5.0, "{n}");
    let nav = std::fs::read_to_string(dir.join("no_origin/gvins.nav")).unwrap();
    let first_nav_t: f64 =
        nav.lines().next().and_then(|l| l.split_whitespace().nth(1)).and_then(|t| t.parse().ok()).expect("gvins.nav is empty");
    let t0 = gt.first().unwrap().0;
    assert!(first_nav_t - t0 >= 60.0, "gvins.nav starts {} s in, before the first fix", first_nav_t - t0);
    let o: Vec<f64> = n["origin"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    let to_truth = icgvins::geo::LocalFrame::new(icgvins::geo::Geodetic::from_degrees(gt_origin[0], gt_origin[1], gt_origin[2]))
        .to_world(&icgvins::geo::Geodetic::from_degrees(o[0], o[1], o[2]));
    assert!(to_truth.norm() > 0.5, "the origin is the first fix after the outage, not the sequence's first: {to_truth:?}");
    let mut est = icgvins::io::read_trajectory(&dir.join("no_origin/history.tum")).unwrap();
    for p in est.iter_mut() {
        p.1 += to_truth;
    }
    let tgw = std::fs::read_to_string(dir.join("no_origin/tgw.txt")).unwrap();
    let fixed_n: f64 = tgw
        .lines()
        .find(|l| l.ends_with(" fixed"))
        .and_then(|l| l.split_whitespace().next())
        .and_then(|t| t.parse().ok())
        .expect("no origin: the transform was never fixed");
    assert!(fixed_n - first_t <= 20.0, "no origin: fixed {} s after the first fix", fixed_n - first_t);
    let est_n = icgvins::io::read_trajectory(&dir.join("no_origin/trajectory.tum")).unwrap();
    let after = est_n.iter().find(|p| p.0 >= fixed_n).expect("no output after the transform");
    let truth = gt.iter().min_by(|a, b| (a.0 - after.0).abs().total_cmp(&(b.0 - after.0).abs())).unwrap();
    let yaw_err_n = yaw_between(&truth.2, &after.2).to_degrees();
    assert!(yaw_err_n.abs() <= 2.0, "no origin: yaw error {yaw_err_n} deg after the transform");
    let fixed_t = fixed_t.max(fixed_n);
    let mut gt_from = gt.clone();
    gt_from.retain(|p| p.0 >= fixed_t);
    let no_origin_ate = eval::evaluate(&gt_from, &est, Alignment::None).unwrap().ate_m;
    let with_origin = history_ate(&seq, &dir.join("vio"), fixed_t);
    println!("no origin: gvins.nav from {:.2} s, fixed at {fixed_n:.2}, yaw error {yaw_err_n:+.2} deg, history.tum from the transform on {no_origin_ate:.4} m (origin configured {with_origin:.4} m)", first_nav_t - t0);
    // Seeds 1 / 2 / 3 (this is 1): 1.21 / 1.16 / 1.09x since the square-root marginalization,
    // which took the run with the origin from 0.0386 / 0.0258 / 0.0272 m to 0.0322 / 0.0228 /
    // 0.0255 m and left this one where it was (0.0380 / 0.0244 / 0.0278 -> 0.0389 / 0.0264 /
    // 0.0279 m).
    assert!(no_origin_ate <= 1.25 * with_origin, "no origin: history {no_origin_ate} m against {with_origin} m");

    // GNSS for 8 s of flight only (60-68 s): the transform does not reach its criterion (1.47 deg
    // at the last fix); at the end the history moves into the world frame by the window's last
    // estimate (counted), so history.tum is in the world frame (in the start frame it is metres
    // off): measured 0.0922 m against 0.0257 m with every fix (3.59x; 0.0827 against 0.0243 m,
    // 3.4x, with the Schur-complement marginalization before the square-root one; the version that
    // fitted the transform in closed form until fixed: 0.097 m against 0.027 m on the full 145 s
    // with the same 8 s of GNSS, 3.6x).
    cfg.gnss.outages = vec![[0.0, 60.0], [68.0, 91.0]];
    std::fs::write(dir.join("short.yaml"), cfg.to_yaml("").unwrap()).unwrap();
    let short = run(&seq, &dir.join("short.yaml"), &dir.join("short"));
    let (kept, with_all) = (history_ate(&seq, &dir.join("short"), 0.0), history_ate(&seq, &dir.join("full"), 0.0));
    println!("8 s of GNSS: {}; history.tum {kept:.4} m, with every fix {with_all:.4} m", short["anomalies"]);
    assert_eq!(short["anomalies"]["frame_not_fixed"].as_u64(), Some(1), "{short}");
    assert!(kept <= 3.8 * with_all, "history.tum {kept} m after the fallback, {with_all} m with every fix");
}
