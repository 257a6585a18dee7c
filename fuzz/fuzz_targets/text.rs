//! The text readers: EuRoC IMU and ground truth, i2Nav (KF-GINS) IMU and GNSS, TUM, the IMU bias log,
//! the trajectory sniffer, the KAIST files, an EuRoC camera `sensor.yaml` and `covariance.txt`. The
//! first byte picks the reader.
#![no_main]
use icgvins::anomaly::Anomalies;
use icgvins::io::{covariance, euroc, i2nav, imu_err, kaist::files, read_trajectory, tum};
use libfuzzer_sys::fuzz_target;

#[path = "scratch.rs"]
mod scratch;

fuzz_target!(|data: &[u8]| {
    let Some((&which, rest)) = data.split_first() else { return };
    let path = scratch::file(rest, "txt");
    let an = &mut Anomalies::quiet();
    match which % 14 {
        0 => drop(euroc::read_imu(&path, an)),
        1 => drop(euroc::read_groundtruth(&path, an)),
        2 => drop(i2nav::read_imu(&path, an)),
        3 => drop(i2nav::read_gnss(&path, an)),
        4 => drop(tum::read(&path, an)),
        5 => drop(imu_err::read(&path)),
        6 => drop(read_trajectory(&path)),
        7 => drop(files::read_xsens(&path, an)),
        8 => drop(files::read_vrs(&path, an)),
        9 => drop(files::read_global_pose(&path, an)),
        10 => drop(files::read_stamps(&path, an)),
        11 => {
            let _ = files::read_extrinsic(&path);
            let _ = files::read_camera_info(&path);
        }
        12 => drop(euroc::read_camera_sensor(&path)),
        _ => drop(covariance::read(&path)),
    }
});
