//! Sensor errors added to error-free increments: white noise (ARW/VRW), bias instability as a
//! first-order Gauss-Markov process, a turn-on bias, scale-factor errors and optional vibration.
//! Profiles use the datasheet/Allan figures of the IMUs of the paper's datasets and of EuRoC.
use super::noise::{GaussMarkov, Noise};
use crate::geometry::Vec3;
use crate::imu::error_model::{DEG, HOUR, MGAL};
use crate::imu::ImuSample;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ImuErrorProfile {
    /// deg/sqrt(h)
    pub arw: f64,
    /// m/s/sqrt(h)
    pub vrw: f64,
    /// Bias instability (GM std), deg/h and mGal, with its correlation time in hours.
    pub gb_std: f64,
    pub ab_std: f64,
    pub corr_time_h: f64,
    /// Turn-on bias std: deg/h and mGal (constant over a run).
    pub gb_turn_on: f64,
    pub ab_turn_on: f64,
    /// Scale-factor error std, ppm.
    pub scale_ppm: f64,
    /// Vibration: specific-force and angular-rate std (m/s^2, rad/s) of a sinusoid at `vib_hz`.
    #[serde(default)]
    pub vib_accel: f64,
    #[serde(default)]
    pub vib_gyro: f64,
    #[serde(default = "default_vib_hz")]
    pub vib_hz: f64,
    /// A given turn-on bias instead of a random one of `gb_turn_on` / `ab_turn_on`: deg/h and mg per
    /// axis (a sensor known to start far off, e.g. 13 mg on x: 0.75 deg of tilt after levelling).
    #[serde(default)]
    pub gyro_turn_on_dph: Option<[f64; 3]>,
    #[serde(default)]
    pub accel_turn_on_mg: Option<[f64; 3]>,
    /// The measurement range: +- deg/s and +- g per axis (datasheet). A motion beyond it is an
    /// error of the scenario, not something to clip.
    #[serde(default = "default_range_dps")]
    pub range_dps: f64,
    #[serde(default = "default_range_g")]
    pub range_g: f64,
}

/// 1 mg of standard gravity, m/s^2.
const MILLI_G: f64 = crate::geo::gravity::G0 * 1e-3;

fn default_vib_hz() -> f64 {
    37.0
}
/// Without a datasheet range: what a MEMS unit reads at the most (the sanitizer's glitch bounds).
fn default_range_dps() -> f64 {
    2000.0
}
fn default_range_g() -> f64 {
    50.0
}

impl ImuErrorProfile {
    /// A named profile: adis16465 (i2Nav robot), mti300 (KAIST), adis16448 (EuRoC), leador-a15 (KF-GINS).
    pub fn named(name: &str) -> Option<Self> {
        let p = |arw, vrw, gb_std, ab_std, corr_time_h, gb_turn_on, ab_turn_on, scale_ppm, (range_dps, range_g)| ImuErrorProfile {
            arw,
            vrw,
            gb_std,
            ab_std,
            corr_time_h,
            gb_turn_on,
            ab_turn_on,
            scale_ppm,
            vib_accel: 0.0,
            vib_gyro: 0.0,
            vib_hz: default_vib_hz(),
            gyro_turn_on_dph: None,
            accel_turn_on_mg: None,
            range_dps,
            range_g,
        };
        Some(match name {
            // i2Nav's tuned figures (awesome-gins-datasets); ADI datasheet turn-on ranges.
            // Ranges: ADIS16465-2 +-500 deg/s, +-8 g.
            "adis16465" => p(0.1, 0.1, 25.0, 200.0, 1.0, 100.0, 2000.0, 500.0, (500.0, 8.0)),
            // Xsens MTi-300: 10 deg/h in-run, 0.01 deg/s/sqrt(Hz), 60 ug/sqrt(Hz).
            // +-450 deg/s, +-20 g (MTi-300 standard ranges).
            "mti300" => p(0.6, 0.035, 10.0, 150.0, 1.0, 200.0, 3000.0, 1000.0, (450.0, 20.0)),
            // EuRoC's ADIS16448 (sensor.yaml densities; 14.5 deg/h, 0.25 mg instability).
            // +-1000 deg/s, +-18 g (ADIS16448 datasheet).
            "adis16448" => p(0.58, 0.12, 14.5, 250.0, 1.0, 500.0, 5000.0, 1000.0, (1000.0, 18.0)),
            // KF-GINS's Leador-A15 (navigation-grade FOG/quartz).
            // +-400 deg/s, +-20 g.
            "leador-a15" => p(0.003, 0.03, 0.027, 15.0, 4.0, 0.05, 50.0, 300.0, (400.0, 20.0)),
            _ => return None,
        })
    }

    pub const NAMES: [&'static str; 4] = ["adis16465", "mti300", "adis16448", "leador-a15"];
}

/// Applies a profile to a stream of error-free samples; the true biases are reported for the truth.
pub struct ImuCorruptor {
    profile: ImuErrorProfile,
    noise: Noise,
    gyro_bias: GaussMarkov,
    accel_bias: GaussMarkov,
    gyro_turn_on: Vec3,
    accel_turn_on: Vec3,
    gyro_scale: Vec3,
    accel_scale: Vec3,
    vib_phase: [f64; 6],
}

impl ImuCorruptor {
    pub fn new(profile: ImuErrorProfile, seed: u64) -> Self {
        let mut noise = Noise::new(seed);
        let tau = profile.corr_time_h * HOUR;
        let gyro_bias = GaussMarkov::new(profile.gb_std * DEG / HOUR, tau, &mut noise);
        let accel_bias = GaussMarkov::new(profile.ab_std * MGAL, tau, &mut noise);
        // Drawn either way, so that a given bias leaves the rest of the error stream as it was.
        let gyro_turn_on = noise.gauss3(profile.gb_turn_on * DEG / HOUR);
        let accel_turn_on = noise.gauss3(profile.ab_turn_on * MGAL);
        let gyro_turn_on = profile.gyro_turn_on_dph.map(|b| Vec3::from(b) * DEG / HOUR).unwrap_or(gyro_turn_on);
        let accel_turn_on = profile.accel_turn_on_mg.map(|b| Vec3::from(b) * MILLI_G).unwrap_or(accel_turn_on);
        let gyro_scale = noise.gauss3(profile.scale_ppm * 1e-6);
        let accel_scale = noise.gauss3(profile.scale_ppm * 1e-6);
        let mut vib_phase = [0.0; 6];
        for v in vib_phase.iter_mut() {
            *v = noise.uniform(0.0, std::f64::consts::TAU);
        }
        Self { profile, noise, gyro_bias, accel_bias, gyro_turn_on, accel_turn_on, gyro_scale, accel_scale, vib_phase }
    }

    /// Current total biases (gyro rad/s, accel m/s^2).
    pub fn biases(&self) -> (Vec3, Vec3) {
        (self.gyro_bias.value + self.gyro_turn_on, self.accel_bias.value + self.accel_turn_on)
    }

    /// Instantaneous rates at `t` (what `sensor_msgs/Imu` carries), `dt` after the previous sample:
    /// white noise of density arw/vrw, so that integrating the samples gives the profile's random walks.
    pub fn corrupt_rates(&mut self, t: f64, dt: f64, w: &Vec3, f: &Vec3) -> (Vec3, Vec3) {
        self.gyro_bias.step(dt, &mut self.noise);
        self.accel_bias.step(dt, &mut self.noise);
        let (bg, ba) = self.biases();
        let arw = self.profile.arw * DEG / HOUR.sqrt();
        let vrw = self.profile.vrw / HOUR.sqrt();
        let om = std::f64::consts::TAU * self.profile.vib_hz;
        let p = self.vib_phase;
        let vib = |amp: f64, phase: f64| amp * (om * t + phase).sin();
        let vg = Vec3::new(vib(self.profile.vib_gyro, p[0]), vib(self.profile.vib_gyro, p[1]), vib(self.profile.vib_gyro, p[2]));
        let va = Vec3::new(vib(self.profile.vib_accel, p[3]), vib(self.profile.vib_accel, p[4]), vib(self.profile.vib_accel, p[5]));
        let wm = w.component_mul(&(Vec3::repeat(1.0) + self.gyro_scale)) + bg + self.noise.gauss3(arw / dt.sqrt()) + vg;
        let fm = f.component_mul(&(Vec3::repeat(1.0) + self.accel_scale)) + ba + self.noise.gauss3(vrw / dt.sqrt()) + va;
        (wm, fm)
    }

    pub fn corrupt(&mut self, s: &ImuSample) -> ImuSample {
        let dt = s.dt;
        self.gyro_bias.step(dt, &mut self.noise);
        self.accel_bias.step(dt, &mut self.noise);
        let (bg, ba) = self.biases();
        let arw = self.profile.arw * DEG / HOUR.sqrt();
        let vrw = self.profile.vrw / HOUR.sqrt();
        // Vibration: a sinusoid per axis, integrated exactly over the interval.
        let w = std::f64::consts::TAU * self.profile.vib_hz;
        let vib = |amp: f64, phase: f64| amp * ((w * (s.t - dt) + phase).cos() - (w * s.t + phase).cos()) / w;
        let p = self.vib_phase;
        let vg = Vec3::new(vib(self.profile.vib_gyro, p[0]), vib(self.profile.vib_gyro, p[1]), vib(self.profile.vib_gyro, p[2]));
        let va = Vec3::new(vib(self.profile.vib_accel, p[3]), vib(self.profile.vib_accel, p[4]), vib(self.profile.vib_accel, p[5]));
        let dtheta = s.dtheta.component_mul(&(Vec3::repeat(1.0) + self.gyro_scale)) + bg * dt + self.noise.gauss3(arw * dt.sqrt()) + vg;
        let dvel = s.dvel.component_mul(&(Vec3::repeat(1.0) + self.accel_scale)) + ba * dt + self.noise.gauss3(vrw * dt.sqrt()) + va;
        ImuSample { dtheta, dvel, ..*s }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn white_noise_matches_the_profile_and_seeds_repeat() {
        let mut prof = ImuErrorProfile::named("adis16465").unwrap();
        prof.gb_std = 0.0;
        prof.ab_std = 0.0;
        prof.gb_turn_on = 0.0;
        prof.ab_turn_on = 0.0;
        let mut c = ImuCorruptor::new(prof.clone(), 1);
        let s = ImuSample::new(0.005, 0.005, Vec3::zeros(), Vec3::zeros());
        let n = 100_000;
        let var: f64 = (0..n).map(|_| c.corrupt(&s).dtheta.x.powi(2)).sum::<f64>() / n as f64;
        let arw = (var / 0.005).sqrt() / (DEG / HOUR.sqrt());
        assert!((arw - prof.arw).abs() < 0.01 * prof.arw + 0.005, "{arw}");
        let mut a = ImuCorruptor::new(prof.clone(), 9);
        let mut b = ImuCorruptor::new(prof, 9);
        assert!((0..50).all(|_| a.corrupt(&s) == b.corrupt(&s)));
    }
}
