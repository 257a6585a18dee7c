//! One IMU sample as the estimator sees it: angle and velocity increments over `(t - dt, t]`, already
//! rotated into the body frame. Adapters convert rates (`sensor_msgs/Imu`, EuRoC) or increments
//! (i2Nav) into this.
use crate::geometry::{Mat3, Vec3};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuSample {
    /// End of the interval, seconds on the sensor clock.
    pub t: f64,
    /// Interval length, s.
    pub dt: f64,
    /// Angle increment, rad (body frame).
    pub dtheta: Vec3,
    /// Velocity increment, m/s (body frame).
    pub dvel: Vec3,
    /// Length (s) of the data gap this sample bridges with interpolated rates; 0 for a measured sample. The
    /// preintegration gives bridged samples the uncertainty of motion nobody measured.
    pub gap: f64,
}

impl ImuSample {
    pub fn new(t: f64, dt: f64, dtheta: Vec3, dvel: Vec3) -> Self {
        Self { t, dt, dtheta, dvel, gap: 0.0 }
    }

    /// The part of this sample over `(t - dt, t_split]`, assuming constant rates within the interval.
    pub fn head(&self, t_split: f64) -> ImuSample {
        let frac = ((t_split - (self.t - self.dt)) / self.dt).clamp(0.0, 1.0);
        ImuSample { t: t_split, dt: self.dt * frac, dtheta: self.dtheta * frac, dvel: self.dvel * frac, gap: self.gap }
    }

    /// The part of this sample over `(t_split, t]`.
    pub fn tail(&self, t_split: f64) -> ImuSample {
        let frac = ((self.t - t_split) / self.dt).clamp(0.0, 1.0);
        ImuSample { t: self.t, dt: self.dt * frac, dtheta: self.dtheta * frac, dvel: self.dvel * frac, gap: self.gap }
    }

    pub fn gyro_rate(&self) -> Vec3 {
        self.dtheta / self.dt
    }

    pub fn specific_force(&self) -> Vec3 {
        self.dvel / self.dt
    }
}

/// Sensor axes to body axes (`R_bs`, any convention the user's IMU has) applied to a raw reading.
#[derive(Clone, Copy, Debug)]
pub struct SensorToBody(pub Mat3);

impl SensorToBody {
    pub fn apply(&self, v: &Vec3) -> Vec3 {
        self.0 * v
    }
}
