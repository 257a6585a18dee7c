//! Scenario specs: a land vehicle's route as segments (stops, speed changes, straights, turns,
//! slopes, speed bumps), its IMU profile and its GNSS conditions. Built-in scenarios are specs too,
//! scaled to `--duration` by repeating their route.
use super::error::SimError;
use super::gnss_model::GnssModel;
use super::imu_errors::ImuErrorProfile;
use super::motion::{LandVehicle, Motion};
use super::spline::CubicBSpline;
use super::track::{self, Track};
use super::world::WorldStyle;
use crate::geometry::Vec3;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// A named profile (adis16465, mti300, adis16448, leador-a15) or the figures themselves.
    pub imu: ImuChoice,
    #[serde(default = "d_imu_rate")]
    pub imu_rate_hz: f64,
    /// Geodetic start `[lat deg, lon deg, h m]`.
    pub origin: [f64; 3],
    /// Initial heading, deg from north.
    #[serde(default)]
    pub heading_deg: f64,
    /// GNSS antenna in the body frame (FRD), m.
    #[serde(default)]
    pub lever_arm: [f64; 3],
    #[serde(default)]
    pub gnss: GnssModel,
    /// A land vehicle's route, written as one-key maps (`- straight: 200`); or give `track`.
    #[serde(default, with = "serde_yaml::with::singleton_map_recursive")]
    pub segments: Vec<Segment>,
    /// A real track to follow instead of `segments`.
    #[serde(default)]
    pub track: Option<Track>,
    /// Repeat the segments until the duration is reached.
    #[serde(default = "d_true")]
    pub repeat: bool,
    /// Default length of the sequence, s.
    #[serde(default = "d_duration")]
    pub duration: f64,
    /// A camera, rendered on /cam0; none: IMU and GNSS only.
    #[serde(default)]
    pub camera: Option<CameraSpec>,
    /// The second camera of a stereo pair, rendered on /cam1 from the same world at the same
    /// instants (a pair is triggered and exposed together: rate, resolution, td, noise, exposure and
    /// blackouts are `camera`'s); none: mono.
    #[serde(default)]
    pub camera1: Option<Camera1Spec>,
    /// How the world along a route looks (a track of poses gets a room around it).
    #[serde(default)]
    pub world: WorldStyle,
    /// How far the calibration written into config.yaml is from the simulated one.
    #[serde(default)]
    pub calibration_error: CalibrationError,
}

/// A user's calibration is never the truth: the camera extrinsic and intrinsics come from a
/// calibration tool (Kalibr on a good dataset: millimetres and a tenth of a degree, a few tenths of a
/// pixel), the antenna lever arm from a tape measure. config.yaml gets the simulated values
/// perturbed by these 1-sigma errors per axis, drawn from the seed (the sensor data do not change
/// with them).
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct CalibrationError {
    /// Camera-IMU translation, m, and rotation, deg.
    pub extrinsic_m: f64,
    pub extrinsic_deg: f64,
    /// GNSS antenna lever arm, m.
    pub lever_arm_m: f64,
    /// Camera focal lengths and principal point, px each.
    pub intrinsic_px: f64,
    /// Radial distortion k1 and k2, each.
    pub distortion: f64,
    /// A stereo pair's cam0-cam1 transform, m and deg: a stereo calibration (Kalibr) finds it far
    /// better than either camera's pose on the IMU. The second camera's pose on the IMU is cam0's
    /// measured pose times this measured transform.
    pub stereo_m: f64,
    pub stereo_deg: f64,
    /// cam1's intrinsics beyond the error it shares with cam0, px: a pair calibrated together is
    /// consistent along its epipolar lines (the real EuRoC pair by its own calibration: 0.07 px
    /// median), which two independent 0.5 px errors are not (1 px: most matches rejected).
    pub stereo_px: f64,
}

impl Default for CalibrationError {
    fn default() -> Self {
        // Intrinsics as a calibration tool reports them for a good dataset (Kalibr's 1-sigma: a few
        // tenths of a pixel, k1 / k2 to a few 1e-4): up to half a pixel at the image corners.
        // The pair's relative pose as a stereo calibration gives it: half a millimetre, 0.02 deg.
        Self {
            extrinsic_m: 0.005,
            extrinsic_deg: 0.1,
            lever_arm_m: 0.01,
            intrinsic_px: 0.5,
            distortion: 5e-4,
            stereo_m: 5e-4,
            stereo_deg: 0.02,
            stereo_px: 0.1,
        }
    }
}

/// A camera in IC-GVINS's `cam0` terms: `P_b = R_bc P_c + t_bc`, `t_imu = t_cam + td`.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CameraSpec {
    pub rate_hz: f64,
    pub resolution: [u32; 2],
    pub intrinsic: [f64; 4],
    pub distortion: Vec<f64>,
    pub q_b_c: [f64; 4],
    pub t_b_c: [f64; 3],
    #[serde(default)]
    pub td_b_c: f64,
    /// A directory of PNG photographs to texture the world with (relative to ICGVINS_DATA), mixed
    /// with procedural detail; procedural only when absent.
    #[serde(default)]
    pub textures: Option<String>,
    /// Sensor noise, grey levels.
    #[serde(default = "d_noise")]
    pub noise_std: f64,
    /// Exposure drifts by +-`exposure_swing` over `exposure_period` s (auto-exposure at work).
    #[serde(default = "d_swing")]
    pub exposure_swing: f64,
    #[serde(default = "d_period")]
    pub exposure_period: f64,
    /// The feature budget written into config.yaml (the paper: 120 for the robot, 200 for KAIST).
    #[serde(default = "d_features")]
    pub max_features: usize,
    /// Time spans `[t0, t1)` s from the start when the lens is covered (a tunnel without lights, a
    /// hand over the camera): frames still come, black but for the sensor's noise.
    #[serde(default)]
    pub blackouts: Vec<[f64; 2]>,
}

/// What a stereo pair's second camera has of its own: its lens and where it sits.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Camera1Spec {
    pub intrinsic: [f64; 4],
    pub distortion: Vec<f64>,
    pub q_b_c: [f64; 4],
    pub t_b_c: [f64; 3],
}

impl Camera1Spec {
    /// A rig's second camera `baseline_m` to the right of `cam0` (along its x axis), toed in by a
    /// fraction of a degree and with its own principal point, as two units of one model on one bar
    /// are (the VI-Sensor's pair: 0.82 deg between the optical axes, principal points 13 px apart).
    fn beside(cam0: &CameraSpec, baseline_m: f64) -> Self {
        let q_bc0 = crate::geometry::quat_from_xyzw(&cam0.q_b_c);
        // 0.5 deg about the camera's y axis and 0.2 deg about its x axis.
        let q_c0c1 = crate::geometry::Quat::from_scaled_axis(Vec3::new(0.2f64.to_radians(), 0.5f64.to_radians(), 0.0));
        let q = q_bc0 * q_c0c1;
        let t = Vec3::from(cam0.t_b_c) + q_bc0 * Vec3::new(baseline_m, 0.0, 0.0);
        let k = cam0.intrinsic;
        Self {
            intrinsic: [k[0], k[1], k[2] + 6.0, k[3] - 4.0],
            distortion: cam0.distortion.clone(),
            q_b_c: [q.i, q.j, q.k, q.w],
            t_b_c: [t.x, t.y, t.z],
        }
    }

    /// The VI-Sensor's cam1 (EuRoC `mav0/cam1/sensor.yaml`: T_BS as q_b_c / t_b_c).
    fn vi_sensor() -> Self {
        Self {
            intrinsic: [457.587, 456.134, 379.999, 255.238],
            distortion: vec![-0.28368365, 0.07451284, -0.00010473, -3.5559070e-05],
            q_b_c: [-0.00255, 0.01532, 0.70249, 0.71153],
            t_b_c: [-0.0198435579556, 0.0453689425024, 0.00786212447038],
        }
    }
}

fn d_features() -> usize {
    150
}

fn d_noise() -> f64 {
    2.0
}
fn d_swing() -> f64 {
    0.2
}
fn d_period() -> f64 {
    25.0
}

#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(untagged)]
pub enum ImuChoice {
    Named(String),
    Profile(ImuErrorProfile),
}

#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Segment {
    /// Stand still, s.
    Stop(f64),
    /// Change speed linearly to `to` m/s over `time` s.
    Speed { to: f64, time: f64 },
    /// Go straight, m.
    Straight(f64),
    /// Turn by `angle` deg (positive to the right) on a circle of `radius` m.
    Turn { angle: f64, radius: f64 },
    /// Climb (or descend, negative) at `grade` percent over `length` m.
    Slope { grade: f64, length: f64 },
    /// Speed bumps (or potholes, negative height): `count` of `height` m and 0.5 m long, `spacing` m apart.
    Bumps { count: usize, height: f64, spacing: f64 },
}

fn d_imu_rate() -> f64 {
    200.0
}
fn d_true() -> bool {
    true
}
fn d_duration() -> f64 {
    300.0
}

/// Control points of the path every `CTRL_DT` s: the B-spline through them is C2 and follows the
/// route to within centimetres at these speeds.
const CTRL_DT: f64 = 0.1;
const STEP: f64 = 0.01;
const BUMP_LENGTH: f64 = 0.5;

impl Scenario {
    pub fn builtin(name: &str) -> Option<Self> {
        if let Some(mono) = name.strip_suffix("-stereo") {
            // The mono scenario (same seed, same motion, same cam0) with the pair's second camera:
            // the VI-Sensor's own, a 12 cm bar on the robot, KAIST's 47 cm pair on the car.
            let mut s = Self::builtin(mono)?;
            let cam0 = s.camera.as_ref()?;
            s.camera1 = Some(match mono {
                "euroc" => Camera1Spec::vi_sensor(),
                "robot" => Camera1Spec::beside(cam0, 0.12),
                "urban" => Camera1Spec::beside(cam0, 0.47),
                _ => return None,
            });
            return Some(s);
        }
        let text = match name {
            "urban" => include_str!("scenarios/urban.yaml"),
            "robot" => include_str!("scenarios/robot.yaml"),
            "robot-hard" => include_str!("scenarios/robot_hard.yaml"),
            "euroc" => include_str!("scenarios/euroc.yaml"),
            _ => return None,
        };
        Self::from_yaml(text).ok()
    }

    pub const BUILTINS: [&'static str; 7] = ["urban", "robot", "robot-hard", "euroc", "euroc-stereo", "robot-stereo", "urban-stereo"];

    /// The spec as `--spec` reads it back (the sequence's `scenario.yaml`): a built-in scenario made
    /// editable, e.g. to hold one calibration error at zero on the same sensor data.
    pub fn to_yaml(&self) -> Result<String, SimError> {
        Ok(serde_yaml::to_string(self).map_err(|e| e.to_string())?)
    }

    pub fn from_yaml(text: &str) -> Result<Self, SimError> {
        let s: Scenario = serde_yaml::from_str(text).map_err(|e| e.to_string().replace('\n', " "))?;
        s.validate()?;
        Ok(s)
    }

    fn validate(&self) -> Result<(), SimError> {
        self.imu_profile()?;
        match (self.segments.is_empty(), &self.track) {
            (true, None) => return Err(SimError::Spec("give the field `segments` (a route) or `track` (a real track)".into())),
            (false, Some(_)) => return Err(SimError::Spec("give only one of the fields `segments` and `track`".into())),
            _ => {}
        }
        if !(self.imu_rate_hz > 0.0) {
            return Err(format!("field `imu_rate_hz` must be positive, got {}", self.imu_rate_hz).into());
        }
        for s in &self.segments {
            let bad = match s {
                Segment::Stop(t) => *t < 0.0,
                Segment::Speed { to, time } => *to < 0.0 || *time <= 0.0,
                Segment::Straight(l) => *l < 0.0,
                Segment::Turn { radius, .. } => *radius <= 0.0,
                Segment::Slope { length, .. } => *length < 0.0,
                Segment::Bumps { spacing, .. } => *spacing <= BUMP_LENGTH,
            };
            if bad {
                return Err(format!("segment {s:?} has a negative or zero length, time or radius").into());
            }
        }
        if let Some(c1) = &self.camera1 {
            if self.camera.is_none() {
                return Err(SimError::Spec("field `camera1` needs a `camera` (the pair's first camera)".into()));
            }
            let q = c1.q_b_c.iter().map(|x| x * x).sum::<f64>().sqrt();
            if !((q - 1.0).abs() <= 1e-3) || !c1.t_b_c.iter().chain(&c1.intrinsic).chain(&c1.distortion).all(|v| v.is_finite()) {
                return Err(format!("field `camera1` must have a unit `q_b_c` (norm {q:.4}) and finite numbers").into());
            }
        }
        let e = &self.calibration_error;
        if ![e.extrinsic_m, e.extrinsic_deg, e.lever_arm_m, e.intrinsic_px, e.distortion, e.stereo_m, e.stereo_deg, e.stereo_px]
            .iter()
            .all(|v| v.is_finite() && *v >= 0.0)
        {
            return Err(format!("field `calibration_error` must hold finite non-negative std devs, got {e:?}").into());
        }
        Ok(())
    }

    pub fn imu_profile(&self) -> Result<ImuErrorProfile, SimError> {
        match &self.imu {
            ImuChoice::Named(n) => ImuErrorProfile::named(n)
                .ok_or_else(|| format!("unknown IMU profile `{n}` (known: {})", ImuErrorProfile::NAMES.join(", ")).into()),
            ImuChoice::Profile(p) => Ok(p.clone()),
        }
    }

    /// The motion over `duration` s (the spec's own when None; a track gives what it has).
    pub fn motion(&self, duration: Option<f64>) -> Result<Box<dyn Motion>, SimError> {
        if let Some(t) = &self.track {
            return track::motion(t);
        }
        Ok(Box::new(self.route_motion(duration)?))
    }

    fn route_motion(&self, duration: Option<f64>) -> Result<LandVehicle, SimError> {
        let duration = duration.unwrap_or(self.duration);
        if !(duration > 1.0) {
            return Err(format!("duration must be over 1 s, got {duration}").into());
        }
        let mut route = Route {
            p: Vec3::zeros(),
            heading: self.heading_deg.to_radians(),
            speed: 0.0,
            t: 0.0,
            points: vec![Vec3::zeros()],
            next_ctrl: CTRL_DT,
            bump_z: 0.0,
        };
        'outer: loop {
            for seg in &self.segments {
                route.run(seg);
                if route.t >= duration + 1.0 {
                    break 'outer;
                }
            }
            if !self.repeat {
                break;
            }
            if route.speed == 0.0 && !self.segments.iter().any(|s| matches!(s, Segment::Speed { to, .. } if *to > 0.0)) {
                break;
            }
        }
        // Pad with standstill/continuation so the spline covers the start and the end.
        let first = route.points[0];
        let mut ctrl = vec![first, first];
        ctrl.extend(route.points.iter().copied());
        let last = *ctrl.last().unwrap_or(&first);
        ctrl.push(last);
        let path = CubicBSpline::new(-CTRL_DT, CTRL_DT, ctrl).ok_or("the route is too short")?;
        Ok(LandVehicle::new(path, self.heading_deg.to_radians()))
    }
}

struct Route {
    p: Vec3,
    heading: f64,
    speed: f64,
    t: f64,
    points: Vec<Vec3>,
    next_ctrl: f64,
    bump_z: f64,
}

impl Route {
    /// Advances by STEP at the current speed, turn rate (rad/m) and grade, with a vertical offset.
    fn step(&mut self, turn_per_m: f64, grade: f64, bump_z: f64) {
        let ds = self.speed * STEP;
        self.heading += turn_per_m * ds;
        self.p += Vec3::new(self.heading.cos() * ds, self.heading.sin() * ds, -grade * ds);
        self.bump_z = bump_z;
        self.t += STEP;
        if self.t >= self.next_ctrl - 1e-9 {
            self.points.push(self.p + Vec3::new(0.0, 0.0, -self.bump_z));
            self.next_ctrl += CTRL_DT;
        }
    }

    fn distance(&mut self, length: f64, turn_per_m: f64, grade: f64, bumps: Option<(usize, f64, f64)>) {
        let mut s = 0.0;
        // A vehicle cannot cover distance at standstill: creep at 0.5 m/s if asked to.
        if self.speed < 0.5 {
            self.speed = 0.5;
        }
        while s < length {
            let z = match bumps {
                Some((_, h, spacing)) => {
                    let u = s % spacing;
                    if u < BUMP_LENGTH {
                        h * (std::f64::consts::PI * u / BUMP_LENGTH).sin().powi(2)
                    } else {
                        0.0
                    }
                }
                None => 0.0,
            };
            self.step(turn_per_m, grade, z);
            s += self.speed * STEP;
        }
    }

    fn run(&mut self, seg: &Segment) {
        match *seg {
            Segment::Stop(t) => {
                if self.speed > 0.0 {
                    // Brake at a comfortable 1.5 m/s^2 rather than stop dead.
                    self.run(&Segment::Speed { to: 0.0, time: self.speed / 1.5 });
                }
                self.speed = 0.0;
                let end = self.t + t;
                while self.t < end {
                    self.step(0.0, 0.0, 0.0);
                }
            }
            Segment::Speed { to, time } => {
                let (v0, end) = (self.speed, self.t + time);
                let t0 = self.t;
                while self.t < end {
                    self.speed = v0 + (to - v0) * ((self.t - t0) / time).min(1.0);
                    self.step(0.0, 0.0, 0.0);
                }
                self.speed = to;
            }
            Segment::Straight(l) => self.distance(l, 0.0, 0.0, None),
            Segment::Turn { angle, radius } => self.distance(angle.abs().to_radians() * radius, angle.signum() / radius, 0.0, None),
            Segment::Slope { grade, length } => self.distance(length, 0.0, grade / 100.0, None),
            Segment::Bumps { count, height, spacing } => self.distance(count as f64 * spacing, 0.0, 0.0, Some((count, height, spacing))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtins_parse_and_scale_to_the_duration() {
        for name in ["urban", "robot"] {
            let s = Scenario::builtin(name).unwrap_or_else(|| panic!("{name} parses"));
            s.validate().unwrap();
            let m = s.motion(Some(60.0)).unwrap();
            assert!(m.end() - m.start() >= 60.0, "{name}: {}", m.end());
        }
    }

    #[test]
    fn every_builtin_reads_back_from_its_own_yaml() {
        for name in Scenario::BUILTINS {
            let s = Scenario::builtin(name).unwrap_or_else(|| panic!("{name} parses"));
            let text = s.to_yaml().unwrap();
            assert_eq!(Scenario::from_yaml(&text).unwrap_or_else(|e| panic!("{name}: {e}\n{text}")), s, "{name}");
        }
    }

    #[test]
    fn a_malformed_spec_names_what_is_wrong() {
        let e = Scenario::from_yaml("imu: adis16465\norigin: [30, 114, 20]\nsegments: [{straigt: 10}]\n").unwrap_err().to_string();
        assert!(e.contains("straigt") && !e.contains('\n'), "{e}");
        let e = Scenario::from_yaml("imu: nosuchimu\norigin: [30, 114, 20]\nsegments: [{straight: 10}]\n").unwrap_err().to_string();
        assert!(e.contains("nosuchimu"), "{e}");
    }

    #[test]
    fn a_bad_calibration_error_is_a_one_line_error() {
        let base = "imu: adis16465\norigin: [30, 114, 20]\nsegments: [{straight: 30}]\n";
        assert!(Scenario::from_yaml(base).is_ok());
        for bad in ["{lever_arm_m: -0.01}", "{extrinsic_deg: .nan}", "{extrinsic_m: .inf}", "{intrinsic_px: -1}", "{distortion: .nan}"] {
            let e = Scenario::from_yaml(&format!("{base}calibration_error: {bad}\n")).unwrap_err().to_string();
            assert!(e.contains("calibration_error") && !e.contains('\n'), "{e}");
        }
    }

    #[test]
    fn a_turn_turns_by_its_angle_at_its_speed() {
        let s = Scenario::from_yaml("imu: adis16465\norigin: [30, 114, 20]\nrepeat: false\nduration: 30\nsegments: [{stop: 2}, {speed: {to: 10, time: 4}}, {straight: 30}, {turn: {angle: 90, radius: 30}}, {straight: 30}]\n").unwrap();
        let m = s.motion(None).unwrap();
        let (_, v, _, q) = m.state(m.end() - 0.5);
        let yaw = crate::geometry::euler_zyx(&q).z.to_degrees();
        assert!((yaw - 90.0).abs() < 1.0, "heading {yaw}");
        assert!((v.norm() - 10.0).abs() < 0.1, "speed {}", v.norm());
        let (_, v0, _, _) = m.state(1.0);
        assert!(v0.norm() < 1e-9, "at rest first");
    }
}
