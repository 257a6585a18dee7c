//! The real Husky bag (consumer IMU at 30 Hz with +y up, 0.9 m GPS at 2.5 Hz, bz2 chunks) end to end in
//! gins mode through `run --bag`: every message counted, and the output against the fixes within the
//! fixes' own reported uncertainty.
mod common;

use common::{bin, data_file, out_dir};
use icgvins::geo::{Geodetic, LocalFrame};
use icgvins::io::bag::BagReader;
use icgvins::io::ros_msgs::NavSatFix;
use std::path::Path;
use std::process::Command;

#[test]
fn husky_gins_follows_its_gps() {
    let Some(bag) = data_file("bags/robot_localization_test1_husky_imu_gps_odom.bag") else { return };
    let out = out_dir("husky");
    let cfg = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/husky.yaml");
    let o = Command::new(bin())
        .args(["run", "--mode", "gins", "--config"])
        .arg(&cfg)
        .arg("--bag")
        .arg(&bag)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["imu_samples"], 11865, "every Imu message counted");
    assert_eq!(s["gnss_fixes"], 989, "every NavSatFix message counted");
    let o = &s["origin"];
    let frame = LocalFrame::new(Geodetic::from_degrees(o[0].as_f64().unwrap(), o[1].as_f64().unwrap(), o[2].as_f64().unwrap()));
    let est = icgvins::io::read_trajectory(&out.join("trajectory.tum")).unwrap();
    let (msgs, _) = BagReader::read(&bag, &["/fix"]).unwrap();
    let (mut e2, mut var, mut n) = (0.0, 0.0, 0.0);
    for m in &msgs {
        let f = NavSatFix::deserialize(&m.data).unwrap();
        let t = f.header.stamp;
        let k = est.partition_point(|p| p.0 < t);
        let Some(p) = est.get(k).filter(|p| (p.0 - t).abs() < 0.05) else { continue };
        let z = frame.to_world(&Geodetic::from_degrees(f.latitude, f.longitude, f.altitude));
        // Horizontal: the GPS height of this receiver wanders by metres.
        e2 += (p.1 - z).xy().norm_squared();
        var += f.position_covariance[0] + f.position_covariance[4];
        n += 1.0;
    }
    let rms = (e2 / n).sqrt();
    let reported = (var / n).sqrt();
    println!("husky: {n} fixes compared, horizontal RMS against them {rms:.3} m, their reported horizontal std {reported:.3} m");
    assert!(n > 900.0);
    assert!(rms <= reported, "RMS {rms} m exceeds the fixes' reported {reported} m");
}
