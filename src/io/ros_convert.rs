//! ROS messages to the estimator's inputs: `sensor_msgs/Imu` to rate readings and
//! `sensor_msgs/NavSatFix` to geodetic fixes (ENU covariance to NED std). Stamps are the headers'
//! (the sensors' clock); fixes without a solution are counted and skipped.
use super::navsatfix::std_ned;
use super::ros_msgs::{Imu, NavSatFix};
use crate::anomaly::{Anomalies, AnomalyKind};
use crate::geo::Geodetic;
use crate::geometry::Vec3;
use crate::io::IoError;
use crate::measurements::{GeodeticFix, RawImu};

pub fn imu(m: &Imu) -> RawImu {
    let (w, a) = (m.angular_velocity, m.linear_acceleration);
    RawImu::Rate { t: m.header.stamp, gyro: Vec3::new(w[0], w[1], w[2]), accel: Vec3::new(a[0], a[1], a[2]) }
}

/// NavSatFix status -1 means no fix.
pub fn gnss(m: &NavSatFix, anomalies: &mut Anomalies) -> Option<GeodeticFix> {
    if m.status < 0 {
        anomalies.record(AnomalyKind::GnssNoFix, || format!("NavSatFix at t={} has status {} (no fix); skipped", m.header.stamp, m.status));
        return None;
    }
    let Some(std) = std_ned(&m.position_covariance) else {
        anomalies
            .record(AnomalyKind::GnssBadCovariance, || format!("NavSatFix at t={} has an invalid covariance; skipped", m.header.stamp));
        return None;
    };
    Some(GeodeticFix { t: m.header.stamp, pos: Geodetic::from_degrees(m.latitude, m.longitude, m.altitude), std_ned: std })
}

/// A camera message (`sensor_msgs/Image` or `sensor_msgs/CompressedImage`) to its stamp and a grey
/// image; a message that cannot be decoded gives the reason.
pub fn image(msg_type: &str, data: &[u8]) -> Result<(f64, crate::vision::GrayImage), IoError> {
    use crate::vision::GrayImage;
    if msg_type.ends_with("CompressedImage") {
        let m = super::ros_msgs::CompressedImage::deserialize(data).map_err(IoError::decode)?;
        let img = crate::vision::decode_compressed(&m.data).map_err(IoError::decode)?;
        Ok((m.header.stamp, img))
    } else {
        let m = super::ros_msgs::Image::deserialize(data).map_err(IoError::decode)?;
        let img = GrayImage::from_raw(m.width as usize, m.height as usize, m.step as usize, &m.encoding, m.is_bigendian != 0, &m.data)
            .map_err(IoError::decode)?;
        Ok((m.header.stamp, img))
    }
}
