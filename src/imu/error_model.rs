//! IMU error model in SI units, built from either IC-GVINS units or Kalibr noise densities.
//! Biases are first-order Gauss-Markov processes (a random walk when the correlation time is infinite);
//! what the estimator needs is the white-noise density and the bias driving-noise density.
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuErrorModel {
    /// Angle random walk, rad/sqrt(s) (= gyro noise density rad/s/sqrt(Hz)).
    pub arw: f64,
    /// Velocity random walk, m/s/sqrt(s).
    pub vrw: f64,
    /// Gyro bias driving noise density, rad/s/sqrt(s).
    pub gb_rw: f64,
    /// Accelerometer bias driving noise density, m/s^2/sqrt(s).
    pub ab_rw: f64,
    /// Gyro bias standard deviation (stationary GM), rad/s; used for initial bias priors.
    pub gb_std: f64,
    /// Accelerometer bias standard deviation, m/s^2.
    pub ab_std: f64,
}

/// IC-GVINS `imumodel` block: arw deg/sqrt(h), vrw m/s/sqrt(h), gbstd deg/h, abstd mGal, corrtime h.
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct IcGvinsImuModel {
    pub arw: f64,
    pub vrw: f64,
    pub gbstd: f64,
    pub abstd: f64,
    pub corrtime: f64,
}

/// Kalibr / EuRoC `sensor.yaml` densities (continuous time, SI).
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct KalibrImuModel {
    pub gyroscope_noise_density: f64,
    pub gyroscope_random_walk: f64,
    pub accelerometer_noise_density: f64,
    pub accelerometer_random_walk: f64,
    /// Bias standard deviation for the initial prior, rad/s (Kalibr has none; default 0.01 rad/s).
    #[serde(default = "default_gyro_bias_std")]
    pub gyroscope_bias_std: f64,
    /// m/s^2 (default 0.2 m/s^2, about 20 mg).
    #[serde(default = "default_accel_bias_std")]
    pub accelerometer_bias_std: f64,
}

fn default_gyro_bias_std() -> f64 {
    0.01
}
fn default_accel_bias_std() -> f64 {
    0.2
}

pub const DEG: f64 = std::f64::consts::PI / 180.0;
pub const HOUR: f64 = 3600.0;
pub const MGAL: f64 = 1e-5;

impl ImuErrorModel {
    pub fn from_ic_gvins(m: &IcGvinsImuModel) -> Self {
        let t = m.corrtime * HOUR;
        let gb_std = m.gbstd * DEG / HOUR;
        let ab_std = m.abstd * MGAL;
        Self {
            arw: m.arw * DEG / HOUR.sqrt(),
            vrw: m.vrw / HOUR.sqrt(),
            // Stationary GM: driving density sqrt(2 sigma^2 / T).
            gb_rw: (2.0 * gb_std * gb_std / t).sqrt(),
            ab_rw: (2.0 * ab_std * ab_std / t).sqrt(),
            gb_std,
            ab_std,
        }
    }

    pub fn from_kalibr(m: &KalibrImuModel) -> Self {
        Self {
            arw: m.gyroscope_noise_density,
            vrw: m.accelerometer_noise_density,
            gb_rw: m.gyroscope_random_walk,
            ab_rw: m.accelerometer_random_walk,
            gb_std: m.gyroscope_bias_std,
            ab_std: m.accelerometer_bias_std,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ic_gvins_units_convert() {
        let m = ImuErrorModel::from_ic_gvins(&IcGvinsImuModel { arw: 0.1, vrw: 0.1, gbstd: 50.0, abstd: 50.0, corrtime: 1.0 });
        assert!((m.arw - 0.1 * DEG / 60.0).abs() < 1e-15);
        assert!((m.vrw - 0.1 / 60.0).abs() < 1e-15);
        assert!((m.gb_std - 50.0 * DEG / 3600.0).abs() < 1e-15);
        assert!((m.ab_std - 5e-4).abs() < 1e-15);
        assert!((m.gb_rw.powi(2) * 3600.0 - 2.0 * m.gb_std.powi(2)).abs() < 1e-18);
    }
}
