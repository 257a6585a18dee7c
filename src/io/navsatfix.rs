//! `sensor_msgs/NavSatFix` position covariance to north/east/down standard deviations. The message's
//! covariance is in ENU (row-major 3x3), so std north = sqrt(cov[4]), east = sqrt(cov[0]),
//! down = sqrt(cov[8]), as IC-GVINS reads it. Negative or non-finite entries give None.
use crate::geometry::Vec3;

pub fn std_ned(cov_enu: &[f64; 9]) -> Option<Vec3> {
    let (e, n, u) = (cov_enu[0], cov_enu[4], cov_enu[8]);
    if [e, n, u].iter().all(|v| v.is_finite() && *v >= 0.0) {
        Some(Vec3::new(n.sqrt(), e.sqrt(), u.sqrt()))
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn enu_covariance_maps_to_ned_std() {
        let cov = [0.04, 0.0, 0.0, 0.0, 0.09, 0.0, 0.0, 0.0, 0.25];
        assert_eq!(std_ned(&cov), Some(Vec3::new(0.3, 0.2, 0.5)));
        assert_eq!(std_ned(&[f64::NAN, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]), None);
    }
}
