//! The readers on real files: i2Nav RTK tracks (KF-GINS and OB_GINS formats) and EuRoC ASL truth.
mod common;

use common::data_file;
use icgvins::anomaly::Anomalies;
use icgvins::eval::{self, Alignment};
use icgvins::geo::LocalFrame;
use icgvins::io::i2nav;

#[test]
fn i2nav_rtk_tracks_read_as_1hz_vehicle_motion() {
    for (rel, rows) in [("i2nav/kf-gins_GNSS-RTK.txt", 3413), ("i2nav/ob-gins_GNSS_RTK.pos", 1616)] {
        let Some(path) = data_file(rel) else { return };
        let mut an = Anomalies::quiet();
        let fixes = i2nav::read_gnss(&path, &mut an).unwrap();
        assert_eq!(fixes.len(), rows, "{rel}");
        assert!(an.by_name().is_empty(), "{rel}: {:?}", an.by_name());
        let frame = LocalFrame::new(fixes[0].pos);
        let mut max_speed: f64 = 0.0;
        for w in fixes.windows(2) {
            let dt = w[1].t - w[0].t;
            assert!(dt > 0.0, "{rel}: time must increase");
            let d = (frame.to_world(&w[1].pos) - frame.to_world(&w[0].pos)).norm();
            max_speed = max_speed.max(d / dt);
        }
        let lat = fixes[0].pos.lat.to_degrees();
        println!("{rel}: {} fixes, first at lat {lat:.4}, fastest {max_speed:.1} m/s", fixes.len());
        assert!((30.0..31.0).contains(&lat), "{rel}: Wuhan latitude expected, got {lat}");
        assert!(max_speed < 40.0, "{rel}: implausible speed {max_speed} m/s");
        assert!(fixes.iter().all(|f| f.std_ned.min() > 0.0 && f.std_ned.max() < 10.0));
    }
}

#[test]
fn euroc_asl_truth_and_its_tum_copy_agree() {
    let (Some(csv), Some(tum)) = (data_file("euroc_v101/groundtruth.csv"), data_file("euroc_v101/groundtruth.tum")) else { return };
    let a = icgvins::io::read_trajectory(&csv).unwrap();
    let b = icgvins::io::read_trajectory(&tum).unwrap();
    let m = eval::evaluate(&a, &b, Alignment::None).unwrap();
    println!("EuRoC csv vs tum: {} pairs, ATE {:.2e} m, ARE {:.2e} deg", m.pairs, m.ate_m, m.are_deg);
    assert!(m.pairs > 2800);
    // The TUM copy rounds positions to micrometres and quaternions to 1e-6.
    assert!(m.ate_m < 1e-5 && m.are_deg < 1e-3, "{m:?}");
}
