//! A MAV's heading on the EuRoC truth tracks (simulated ADIS16448, 20 cm / 10 Hz GNSS, `gins`): the
//! heading the initialization starts with is within 3x the yaw std it claims, and the heading over the
//! run stays near the truth (unaligned: the estimate and the truth share the world frame).
//!
//! Bounds are the figures measured with seed 1 and the spread of seeds 1-3 (docs/experiments.md,
//! "The heading of a MAV"): ARE V1_01 1.13 / 1.15 / 0.87 deg, MH_03 0.84 / 0.58 / 1.05 deg, V2_03
//! 0.73 / 0.85 / 0.48 deg; seed 1's figure plus the seeds' spread.
mod common;

use common::{bin, data_file, out_dir};
use icgvins::eval::{self, Alignment};
use icgvins::geometry::yaw_between;
use std::path::Path;
use std::process::Command;

#[test]
fn mav_heading_is_within_its_claimed_std_on_every_euroc_track() {
    // (track, unaligned ARE bound deg)
    let tracks = [
        ("trajectories/euroc_V1_01_easy.txt", 1.4),
        ("trajectories/euroc_MH_03_medium.txt", 1.3),
        ("trajectories/euroc_V2_03_difficult.txt", 1.1),
    ];
    let spec_text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("src/sim/scenarios/euroc.yaml")).unwrap();
    for (track, are_bound) in tracks {
        let Some(_) = data_file(track) else { continue };
        let name = Path::new(track).file_stem().unwrap().to_string_lossy().to_string();
        let out = out_dir(&format!("mav_heading_{name}"));
        let spec = out.join("spec.yaml");
        std::fs::write(&spec, spec_text.replace("file: euroc_v101/groundtruth.tum", &format!("file: {track}"))).unwrap();
        let o = Command::new(bin())
            .args(["sim", "--spec", spec.to_str().unwrap(), "--no-camera", "--seed", "1", "--out"])
            .arg(out.join("seq"))
            .env("ICGVINS_DATA", common::data_dir())
            .output()
            .unwrap();
        assert!(o.status.success(), "{name}: {}", String::from_utf8_lossy(&o.stderr));
        let seq = out.join("seq");
        let o = Command::new(bin())
            .args(["run", "--mode", "gins", "--config"])
            .arg(seq.join("config.yaml"))
            .arg("--bag")
            .arg(seq.join("sequence.bag"))
            .arg("--out")
            .arg(out.join("gins"))
            .output()
            .unwrap();
        assert!(o.status.success(), "{name}: {}", String::from_utf8_lossy(&o.stderr));
        let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("gins/summary.json")).unwrap()).unwrap();
        let claimed = summary["init_heading_std_deg"].as_f64().unwrap_or_else(|| panic!("{name}: never initialized: {summary}"));
        let gt = icgvins::io::read_trajectory(&seq.join("groundtruth.tum")).unwrap();
        let est = icgvins::io::read_trajectory(&out.join("gins/trajectory.tum")).unwrap();
        let first = est.first().unwrap();
        let truth = gt.iter().min_by(|a, b| (a.0 - first.0).abs().total_cmp(&(b.0 - first.0).abs())).unwrap();
        assert!((truth.0 - first.0).abs() < 0.01, "{name}: no truth at {}", first.0);
        let err = yaw_between(&truth.2, &first.2).to_degrees();
        let m = eval::evaluate(&gt, &est, Alignment::None).unwrap();
        println!(
            "{name}: init after {:.1} s, heading {err:+.2} deg claimed {claimed:.2} deg; ARE {:.2} deg, ATE {:.3} m",
            summary["init_time_s"], m.are_deg, m.ate_m
        );
        assert!(err.abs() <= 3.0 * claimed, "{name}: first heading {err:+.2} deg, claimed std {claimed:.2} deg");
        assert!(claimed <= 3.0, "{name}: claimed {claimed} deg: the fallback takes at most 3x the 1 deg criterion");
        assert!(m.are_deg <= are_bound, "{name}: ARE {} deg (bound {are_bound})", m.are_deg);
    }
}
