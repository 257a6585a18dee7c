//! The bag reader (indexed through the rosbag crate, or our chunk walker when the index is missing or
//! damaged) and the decoders of what it hands out: any bytes give messages or an error, never a
//! panic, a hang or an allocation the file cannot back.
#![no_main]
use icgvins::io::bag::BagReader;
use icgvins::io::{ros_convert, ros_msgs};
use libfuzzer_sys::fuzz_target;

#[path = "scratch.rs"]
mod scratch;

fuzz_target!(|data: &[u8]| {
    let path = scratch::file(data, "bag");
    if let Ok((msgs, _)) = BagReader::read(&path, &[]) {
        for m in &msgs {
            let _ = ros_msgs::Imu::deserialize(&m.data);
            let _ = ros_msgs::NavSatFix::deserialize(&m.data);
            let _ = ros_convert::image(&m.msg_type, &m.data);
        }
    }
});
