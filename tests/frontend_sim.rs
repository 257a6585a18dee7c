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
        Variant { name: "ins-aided".into(), ins_aided: true, max_features: 120, fb_levels: None },
        Variant { name: "no-aiding".into(), ins_aided: false, max_features: 120, fb_levels: None },
    ];
    // Camera time 12-52 s: moving from 13 s, the bumps at about 40-48 s.
    let (r, _) = run(&s, 1, 12.0, 52.0, 17.0, &variants, None).unwrap();
    r.iter().for_each(print);
    let bumps =
        |r: &VariantReport| r.landmarks_by_time.iter().filter(|(t, _)| (39.0..49.0).contains(t)).map(|(_, n)| *n).min().unwrap_or(0);
    println!("over the bumps: landmarks/keyframe min {} with aiding, {} without", bumps(&r[0]), bumps(&r[1]));
    // Measured (seed 1, deterministic): aided 216 keyframes, 88.3 tracked per frame, depth error
    // median 1.78 %, at least 34 landmarks per keyframe over the bumps; without aiding 22 there. The
    // bounds are those figures less 10 %; the paper's claim is the difference.
    let (aided, plain) = (&r[0], &r[1]);
    assert!(aided.keyframes >= 195, "{} keyframes", aided.keyframes);
    assert!(aided.depth_rel_error_median < 0.02, "median depth error {:.2} %", 100.0 * aided.depth_rel_error_median);
    assert!(aided.landmarks_per_keyframe_min >= 30, "landmarks dropped to {}", aided.landmarks_per_keyframe_min);
    assert!(aided.tracked_per_frame_mean > 80.0, "{} tracked per frame", aided.tracked_per_frame_mean);
    assert!(bumps(aided) >= 30, "aided: {} landmarks per keyframe over the bumps", bumps(aided));
    assert!(bumps(aided) >= bumps(plain) + 8, "aiding keeps landmarks over the bumps: {} against {}", bumps(aided), bumps(plain));
    assert!(plain.depth_rel_error_median < 0.02, "no aiding: median depth error {:.2} %", 100.0 * plain.depth_rel_error_median);
}

#[test]
fn urban_depths_match_the_truth() {
    if common::data_file("euroc_v101/mav0/cam0/data").is_none() {
        return;
    }
    let s = Scenario::builtin("urban").unwrap();
    let (r, _) =
        run(&s, 1, 0.0, 40.0, 5.0, &[Variant { name: "urban".into(), ins_aided: true, max_features: 200, fb_levels: None }], None).unwrap();
    print(&r[0]);
    // Measured: 2726 landmarks, depth error median 1.24 %; bounds 10 % and 0.25 points off.
    assert!(r[0].landmarks > 2450, "{} landmarks", r[0].landmarks);
    assert!(r[0].depth_rel_error_median < 0.015, "median depth error {:.2} %", 100.0 * r[0].depth_rel_error_median);
}
