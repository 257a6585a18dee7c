//! The front end on rendered `robot` and `urban` sequences with the truth poses as INS priors:
//! tracking, track lengths and triangulated depths against the exact truth, and the landmarks kept
//! over the robot's speed bumps with and without INS aiding (the paper's Fig. 8).
use icgvins::pipeline::frontend_sim::{run, Variant, VariantReport};
use icgvins::sim::scenario::Scenario;

mod common;

fn print(r: &VariantReport) {
    println!(
        "{}: {} frames, {} keyframes, tracked/frame {:.1} of {:.1}, track length {:.1} keyframes, landmarks/keyframe min {} mean {:.1}, depth error median {:.2} % p90 {:.2} % over {} landmarks, {:.2} ms/frame median",
        r.name, r.frames, r.keyframes, r.tracked_per_frame_mean, r.features_per_frame_mean, r.mean_track_keyframes, r.landmarks_per_keyframe_min, r.landmarks_per_keyframe_mean, 100.0 * r.depth_rel_error_median, 100.0 * r.depth_rel_error_p90, r.landmarks, r.frontend_ms_median
    );
}

#[test]
fn robot_over_speed_bumps_keeps_landmarks_with_ins_aiding() {
    if common::data_file("euroc_v101/mav0/cam0/data").is_none() {
        return;
    }
    let s = Scenario::builtin("robot").unwrap();
    let variants = [
        Variant { name: "ins-aided".into(), ins_aided: true, max_features: 120 },
        Variant { name: "no-aiding".into(), ins_aided: false, max_features: 120 },
    ];
    // Camera time 12-52 s: moving from 13 s, the bumps at about 40-48 s.
    let r = run(&s, 1, 12.0, 52.0, 17.0, &variants).unwrap();
    r.iter().for_each(print);
    let bumps =
        |r: &VariantReport| r.landmarks_by_time.iter().filter(|(t, _)| (39.0..49.0).contains(t)).map(|(_, n)| *n).min().unwrap_or(0);
    println!("over the bumps: landmarks/keyframe min {} with aiding, {} without", bumps(&r[0]), bumps(&r[1]));
    let aided = &r[0];
    assert!(aided.keyframes > 50);
    assert!(aided.depth_rel_error_median < 0.02, "median depth error {:.2} %", 100.0 * aided.depth_rel_error_median);
    assert!(aided.landmarks_per_keyframe_min >= 20, "landmarks dropped to {}", aided.landmarks_per_keyframe_min);
    assert!(aided.tracked_per_frame_mean > 60.0);
}

#[test]
fn urban_depths_match_the_truth() {
    if common::data_file("euroc_v101/mav0/cam0/data").is_none() {
        return;
    }
    let s = Scenario::builtin("urban").unwrap();
    let r = run(&s, 1, 0.0, 40.0, 5.0, &[Variant { name: "urban".into(), ins_aided: true, max_features: 200 }]).unwrap();
    print(&r[0]);
    assert!(r[0].landmarks > 200);
    assert!(r[0].depth_rel_error_median < 0.02, "median depth error {:.2} %", 100.0 * r[0].depth_rel_error_median);
}
