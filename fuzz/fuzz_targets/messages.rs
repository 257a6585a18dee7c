//! The ROS message decoders and the image conversion (raw and PNG/JPEG compressed) on any bytes.
#![no_main]
use icgvins::io::{ros_convert, ros_msgs};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(m) = ros_msgs::Imu::deserialize(data) {
        let _ = ros_convert::imu(&m);
    }
    if let Ok(m) = ros_msgs::NavSatFix::deserialize(data) {
        let _ = ros_convert::gnss(&m, &mut icgvins::anomaly::Anomalies::quiet());
    }
    let _ = ros_msgs::Image::deserialize(data);
    let _ = ros_msgs::CompressedImage::deserialize(data);
    for ty in ["sensor_msgs/Image", "sensor_msgs/CompressedImage"] {
        let _ = ros_convert::image(ty, data);
    }
});
