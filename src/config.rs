//! The estimator configuration: YAML with named fields, the paper's defaults, and the IC-GVINS field
//! names (`gvins.yaml`) accepted as they are, so an existing IC-GVINS config works. Unknown fields are
//! rejected with a one-line error that names them.
use crate::estimator::gnss_gate::GnssGateOptions;
use crate::estimator::gnss_outliers::GnssTest;
pub use crate::estimator::options::HeadingSource;
use crate::estimator::options::{DropoutOptions, EstimatorOptions, FrameInit, InitOptions, VisualOptions};
use crate::estimator::visual_map::VisualConfig;
use crate::estimator::window::WindowConfig;
use crate::frontend::FrontendOptions;
use crate::geo::Geodetic;
use crate::geometry::Vec3;
use crate::imu::error_model::{IcGvinsImuModel, ImuErrorModel, KalibrImuModel};
use serde::{Deserialize, Serialize};
use std::path::Path;

pub mod calibration;

/// What is wrong with a config, in one line that names the field.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("cannot read config {}: {source}", path.display())]
    Read { path: std::path::PathBuf, source: std::io::Error },
    /// The YAML does not parse into `Config` (an unknown or misspelt field, a wrong type): serde's
    /// message, on one line.
    #[error("{0}")]
    Syntax(String),
    #[error("field `{field}` {why}")]
    Field { field: String, why: String },
    /// Fields that only make sense together (one IMU model, a camera section for vins and gvins).
    #[error("{0}")]
    Combination(&'static str),
    /// The camera model rejected a section (the message names `cam0` or `cam1`).
    #[error("{0}")]
    Camera(String),
    #[error("config {}: {inner}", path.display())]
    InFile { path: std::path::PathBuf, inner: Box<ConfigError> },
}

fn field(field: impl Into<String>, why: impl Into<String>) -> ConfigError {
    ConfigError::Field { field: field.into(), why: why.into() }
}

/// The fastest IMU a config may name (Hz): MEMS units sample at up to a few kHz.
const MAX_IMU_RATE_HZ: f64 = 10_000.0;

/// A pair's two calibrated time shifts further apart than this (s) are logged.
const TD_PAIR_WARN_S: f64 = 1e-3;

/// Chi-square threshold (2 dof, 95 %) for reprojection factors after the first step (IC-GVINS).
const REPROJECTION_CHI2: f64 = 5.991;
/// Observation and landmark culling thresholds of III.D.5, px.
const MAX_OBS_ERR_PX: f64 = 4.5;
const MAX_MEAN_ERR_PX: f64 = 1.5;

/// What a run uses: camera, IMU and GNSS (gvins); GNSS only to initialize (vins); no camera (gins).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    Gvins,
    Vins,
    Gins,
}

impl Mode {
    pub fn name(&self) -> &'static str {
        match self {
            Mode::Gvins => "gvins",
            Mode::Vins => "vins",
            Mode::Gins => "gins",
        }
    }
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    // ---- IC-GVINS fields ----
    /// The ROS node's output directory when `--out` is not given; `run` always takes `--out`.
    #[serde(default)]
    pub outputpath: String,
    /// Accepted for compatibility: `--out` names the directory itself.
    #[serde(default)]
    pub is_make_outputdir: bool,
    /// vins mode: GNSS is used this long after the initialization (s), then no more. The
    /// initialization itself ends when the heading is known (see `init`), not after a fixed length.
    #[serde(default = "d_initlength")]
    pub initlength: f64,
    /// IMU sample rate, Hz.
    #[serde(default = "d_imudatarate")]
    pub imudatarate: f64,
    /// Compensate the Earth rotation in the INS and the preintegration.
    #[serde(default = "d_true")]
    pub iswithearth: bool,
    /// GNSS antenna lever arm in the body (IMU) frame, m.
    #[serde(default)]
    pub antlever: [f64; 3],
    /// IMU noise in IC-GVINS units; or give `imu_noise_kalibr`.
    #[serde(default)]
    pub imumodel: Option<IcGvinsImuModel>,
    /// Stop using GNSS after `gnssoutagetime` (seconds on the sensor clock).
    #[serde(default)]
    pub isusegnssoutage: bool,
    #[serde(default)]
    pub gnssoutagetime: f64,
    /// Fixes whose largest std exceeds this (m) are not used.
    #[serde(default = "d_gnssthreshold")]
    pub gnssthreshold: f64,
    /// Accepted for compatibility and not used (no viewer).
    #[serde(default)]
    pub is_use_visualization: bool,
    // IC-GVINS's visual fields: abrupt-illumination check, keyframe parallax (px), observation-frame
    // interval (s), feature count, reprojection std (px), window size and iterations, extrinsic and
    // time-offset estimation.
    #[serde(default)]
    pub track_check_histogram: bool,
    #[serde(default = "d_min_parallax")]
    pub track_min_parallax: f64,
    #[serde(default = "d_max_interval")]
    pub track_max_interval: f64,
    #[serde(default = "d_max_features")]
    pub track_max_features: usize,
    #[serde(default = "d_reproj_std")]
    pub reprojection_error_std: f64,
    #[serde(default = "d_window")]
    pub optimize_windows_size: usize,
    #[serde(default = "d_iterations")]
    pub optimize_num_iterations: usize,
    #[serde(default = "d_true")]
    pub optimize_estimate_extrinsic: bool,
    #[serde(default = "d_true")]
    pub optimize_estimate_td: bool,
    /// The reprojection noise from the window's residuals (their robust scale after each solve)
    /// instead of `reprojection_error_std`, never below `reprojection_error_floor` (px).
    #[serde(default)]
    pub reprojection_error_online: bool,
    #[serde(default = "d_reprojection_floor")]
    pub reprojection_error_floor: f64,
    /// A stereo pair's cam0-cam1 transform estimated in the window under its calibration prior
    /// (`calibration_std.stereo_m` / `stereo_deg`); false holds it as configured.
    #[serde(default = "d_true")]
    pub optimize_estimate_stereo: bool,
    #[serde(default)]
    pub cam0: Option<CameraConfig>,
    /// The second camera of a stereo pair (the same fields as `cam0`; its `td_b_c` is cam0's: a
    /// stereo pair is exposed together: another value is an error). Its images on `image1_topic`
    /// are paired with cam0's by stamp; each keyframe's features are matched into it and the
    /// window gets cam1's factors, the cam0-cam1 transform starting from this calibration
    /// (estimated under `calibration_std.stereo_*` unless `optimize_estimate_stereo` is false).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cam1: Option<CameraConfig>,
    /// The cameras from calibration files instead of `cam0` / `cam1` sections: one Kalibr
    /// `camchain-imucam.yaml` (its cam0, and cam1 when it has one) or one or two EuRoC
    /// `sensor.yaml` (cam0, then cam1); relative paths from the config file's directory. Read when
    /// the config loads, into `cam0` / `cam1` (`imu_to_body` applied: the files give the camera in
    /// the IMU sensor's frame).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub camera_calibration: Vec<String>,

    // ---- icgvins-rs fields ----
    /// IMU noise as Kalibr densities (EuRoC `sensor.yaml`), instead of `imumodel`.
    #[serde(default)]
    pub imu_noise_kalibr: Option<KalibrImuModel>,
    /// `R_bs`, row-major: rotates IMU sensor axes into the body frame (identity: body = sensor).
    #[serde(default = "d_identity")]
    pub imu_to_body: [f64; 9],
    /// World origin `[lat deg, lon deg, h m]`; the first valid GNSS fix when absent.
    #[serde(default)]
    pub origin: Option<[f64; 3]>,
    #[serde(default)]
    pub init: InitConfig,
    #[serde(default)]
    pub gnss: GnssConfig,
    /// The paper's strict visual outlier culling (false: VINS-Mono's, the IC-VINS-O ablation).
    #[serde(default = "d_true")]
    pub strict_culling: bool,
    /// Uncertainty of the `cam0` calibration (the prior of the online estimation).
    #[serde(default)]
    pub calibration_std: CalibrationStd,
    /// Front-end thresholds IC-GVINS hard-codes (grid, separation, LK, triangulation, depth range).
    #[serde(default)]
    pub frontend: crate::frontend::FrontendConfig,
    /// Keep every node that leaves the window and optimize the whole history once more at the end
    /// (`history.tum`: seed 002's final trajectory estimates).
    #[serde(default = "d_true")]
    pub history: bool,
    /// Write `covariance.txt`: after each window solve, the newest node's estimate and its marginal
    /// covariance (position, velocity, world-frame attitude), for consistency checks against truth
    /// (`icgvins nees`). Costs a marginalization of the whole window per solve.
    #[serde(default)]
    pub output_covariance: bool,
    /// A node is inserted after this long without one (s), so GNSS outages do not make one long
    /// preintegration.
    #[serde(default = "d_node_interval")]
    pub node_max_interval: f64,
    /// Topics (IC-GVINS takes them as the ROS parameters ~imu_topic, ~gnss_topic, ~image_topic).
    #[serde(default = "d_imu_topic")]
    pub imu_topic: String,
    #[serde(default = "d_gnss_topic")]
    pub gnss_topic: String,
    #[serde(default = "d_image_topic")]
    pub image_topic: String,
    /// The second camera's images (with `cam1`).
    #[serde(default = "d_image1_topic")]
    pub image1_topic: String,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CameraConfig {
    pub intrinsic: Vec<f64>,
    pub distortion: Vec<f64>,
    pub resolution: [u32; 2],
    pub q_b_c: [f64; 4],
    pub t_b_c: [f64; 3],
    #[serde(default)]
    pub td_b_c: f64,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct InitConfig {
    pub heading: HeadingSource,
    /// Zero-velocity detection over `zupt_window` s: gyro and accelerometer std below these.
    pub zupt_gyro_std: f64,
    pub zupt_accel_std: f64,
    pub zupt_window: f64,
    /// GNSS speed needed for the velocity heading, m/s.
    pub min_speed: f64,
    /// Yaw std (deg) at which the alignment is accepted.
    pub yaw_std_deg: f64,
    /// Minimum travelled distance for the alignment, m.
    pub min_distance: f64,
    /// Without a stationary period this long after the first fix (s), level on the mean specific
    /// force instead (moving starts).
    pub static_timeout: f64,
    /// Prior std of the biases at the start, deg/h and mGal (IC-GVINS hard-codes 7200 and 20000): a
    /// turn-on bias is far larger than the in-run `imumodel` figures. The gyro bias of a static start
    /// is measured by the zero-velocity detection instead.
    pub gyro_bias_prior: f64,
    pub accel_bias_prior: f64,
}

impl Default for InitConfig {
    fn default() -> Self {
        Self {
            heading: HeadingSource::Velocity,
            zupt_gyro_std: 0.002,
            zupt_accel_std: 0.1,
            zupt_window: 1.0,
            min_speed: 0.5,
            yaw_std_deg: 1.0,
            min_distance: 1.0,
            static_timeout: 10.0,
            gyro_bias_prior: 7200.0,
            accel_bias_prior: 20000.0,
        }
    }
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct CalibrationStd {
    pub extrinsic_m: f64,
    pub extrinsic_deg: f64,
    pub td_s: f64,
    /// A stereo pair's cam0-cam1 transform, m and deg.
    pub stereo_m: f64,
    pub stereo_deg: f64,
}

impl Default for CalibrationStd {
    /// What a Kalibr camera-IMU calibration typically leaves: below a centimetre and a few tenths of a
    /// degree; the time offset a few ms. (5 cm / 1 deg let a converged window move the translation of
    /// a planar vehicle's camera, which its motion hardly observes, by 3-4 cm: `robot` 0.29 / 0.42 m
    /// against 0.09 / 0.24 m on seeds 1 / 2.)
    /// A stereo calibration (Kalibr on a good dataset) finds the pair's own transform to a fraction
    /// of a millimetre and a few hundredths of a degree: twice that as its prior.
    fn default() -> Self {
        Self { extrinsic_m: 0.01, extrinsic_deg: 0.2, td_s: 0.01, stereo_m: 0.001, stereo_deg: 0.05 }
    }
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct GnssConfig {
    /// Chi-square threshold of the outlier test (3 dof, 95 %).
    pub chi2: f64,
    /// A fix this far (m) from the INS prediction with a std claiming far better is a jump.
    pub jump_threshold: f64,
    /// A jump within this many seconds of the last fix that agreed with the prediction enters
    /// down-weighted to the chi-square threshold (the window would otherwise follow it before the
    /// test could see it); later than that the prediction itself may have drifted (an outage), and
    /// the fix enters as it is.
    pub jump_window_s: f64,
    /// Spans `[t0, t1]` (s from the first IMU sample) whose fixes are ignored: one bag serves every
    /// dropout pattern (seed 002's Table II).
    pub outages: Vec<[f64; 2]>,
    /// No fix for this long (s) and none left in the window: a dropout. The first fixes after it
    /// move the estimate onto them and start a full-graph solve of the history (seed 002 IV.D);
    /// 0 turns it off. Needs `history`.
    pub dropout_s: f64,
    /// A start without GNSS (`init.heading: vio`): `criterion` (default) fixes the frame transform
    /// by its yaw std and re-aligns after dropouts; `svd_once` / `svd_always` are seed 002's
    /// Table II baselines.
    pub frame_init: FrameInit,
}

impl Default for GnssConfig {
    fn default() -> Self {
        Self {
            chi2: 7.815,
            jump_threshold: 10.0,
            jump_window_s: 5.0,
            outages: Vec::new(),
            dropout_s: 10.0,
            frame_init: FrameInit::Criterion,
        }
    }
}

fn d_true() -> bool {
    true
}
fn d_initlength() -> f64 {
    5.0
}
fn d_imudatarate() -> f64 {
    200.0
}
fn d_gnssthreshold() -> f64 {
    20.0
}
fn d_min_parallax() -> f64 {
    20.0
}
fn d_max_interval() -> f64 {
    0.5
}
fn d_max_features() -> usize {
    200
}
fn d_reproj_std() -> f64 {
    1.5
}
fn d_window() -> usize {
    10
}
fn d_iterations() -> usize {
    20
}
/// Corners tracked by KLT on real images are good to a few tenths of a pixel.
fn d_reprojection_floor() -> f64 {
    0.3
}
fn d_identity() -> [f64; 9] {
    [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
}
fn d_node_interval() -> f64 {
    1.0
}
fn d_imu_topic() -> String {
    "/imu0".into()
}
fn d_gnss_topic() -> String {
    "/gnss0".into()
}
/// A camera section's numbers, checked where the config is read (`name`: `cam0` or `cam1`).
fn check_camera(name: &str, cam: &CameraConfig) -> Result<(), ConfigError> {
    if cam.intrinsic.len() < 4 || !cam.intrinsic[..4].iter().all(|v| *v > 0.0 && v.is_finite()) {
        return Err(field(format!("{name}.intrinsic"), format!("must be 4 positive numbers [fx fy cx cy], got {:?}", cam.intrinsic)));
    }
    if cam.resolution.contains(&0) {
        return Err(field(format!("{name}.resolution"), format!("must be positive, got {:?}", cam.resolution)));
    }
    if !(cam.distortion.iter().all(|v| v.is_finite()) && cam.td_b_c.is_finite()) {
        return Err(field(format!("{name}.distortion"), format!("and `{name}.td_b_c` must be finite")));
    }
    Ok(())
}

/// The camera model and body-camera extrinsic of a camera section, or a one-line error.
pub(crate) fn camera_of(name: &str, c: &CameraConfig) -> Result<(crate::vision::Camera, crate::geometry::Extrinsic), ConfigError> {
    let cam = crate::vision::Camera::pinhole_radtan(c.resolution, &c.intrinsic, &c.distortion)
        .map_err(|e| ConfigError::Camera(format!("{name}: {e}")))?;
    let norm = c.q_b_c.iter().map(|x| x * x).sum::<f64>().sqrt();
    if !((norm - 1.0).abs() <= 1e-3) || !c.t_b_c.iter().all(|x| x.is_finite()) {
        return Err(field(
            format!("{name}.q_b_c"),
            format!("must be a unit quaternion [x y z w] (norm {norm:.4}) and `{name}.t_b_c` finite"),
        ));
    }
    Ok((cam, crate::geometry::Extrinsic { q_bc: crate::geometry::quat_from_xyzw(&c.q_b_c), t_bc: crate::geometry::Vec3::from(c.t_b_c) }))
}

fn d_image_topic() -> String {
    "/cam0".into()
}
fn d_image1_topic() -> String {
    "/cam1".into()
}

impl Default for Config {
    /// Every field at its default (IC-GVINS's, or the paper's); no IMU model, so not a valid config
    /// by itself: the simulator and the KAIST converter fill it in.
    fn default() -> Self {
        // Every field has a serde default, so the empty mapping always parses.
        serde_yaml::from_str("{}").unwrap_or_else(|e| unreachable!("a field of Config lacks a default: {e}"))
    }
}

impl Config {
    /// What a simulated or converted sequence ships with: its IMU rate (Hz), antenna lever arm (m) and
    /// IMU model, with the Earth rotation on, IC-GVINS's 20 m GNSS threshold, 10-node window, 20
    /// iterations and topics `/imu0`, `/gnss0`, `/cam0`.
    pub fn for_sequence(imudatarate: f64, antlever: [f64; 3], imumodel: IcGvinsImuModel) -> Self {
        Config {
            imudatarate,
            iswithearth: true,
            antlever,
            imumodel: Some(imumodel),
            gnssthreshold: 20.0,
            optimize_windows_size: 10,
            optimize_num_iterations: 20,
            imu_topic: "/imu0".into(),
            gnss_topic: "/gnss0".into(),
            image_topic: "/cam0".into(),
            image1_topic: d_image1_topic(),
            ..Config::default()
        }
    }

    /// The config as YAML, every field written, after a comment `header`; what `from_yaml` reads
    /// back to the same config.
    pub fn to_yaml(&self, header: &str) -> Result<String, ConfigError> {
        self.validate()?;
        let body = serde_yaml::to_string(self).map_err(|e| ConfigError::Syntax(e.to_string()))?;
        Ok(format!("{header}{body}"))
    }

    /// A config from YAML text; `camera_calibration` files are taken from the working directory.
    pub fn from_yaml(text: &str) -> Result<Self, ConfigError> {
        Self::from_yaml_in(text, Path::new("."))
    }

    /// A config file; its `camera_calibration` files are taken from beside it.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|e| ConfigError::Read { path: path.to_path_buf(), source: e })?;
        let base = path.parent().unwrap_or(Path::new("."));
        Self::from_yaml_in(&text, base).map_err(|e| ConfigError::InFile { path: path.to_path_buf(), inner: Box::new(e) })
    }

    fn from_yaml_in(text: &str, base: &Path) -> Result<Self, ConfigError> {
        let mut cfg: Config = serde_yaml::from_str(text).map_err(|e| ConfigError::Syntax(e.to_string().replace('\n', " ")))?;
        cfg.read_camera_calibration(base)?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Fills `cam0` / `cam1` from the `camera_calibration` files (then cleared, so a written config
    /// carries the sections themselves and loads anywhere).
    fn read_camera_calibration(&mut self, base: &Path) -> Result<(), ConfigError> {
        if self.camera_calibration.is_empty() {
            return Ok(());
        }
        if self.cam0.is_some() || self.cam1.is_some() {
            return Err(ConfigError::Combination(
                "give the cameras as `cam0` / `cam1` sections or as `camera_calibration` files, not both",
            ));
        }
        let mut cams = Vec::new();
        for name in &self.camera_calibration {
            let path = base.join(name);
            let text = calibration::read_file(&path).map_err(|e| field("camera_calibration", format!("{}: {e}", path.display())))?;
            cams.extend(calibration::parse(&text).map_err(|e| field("camera_calibration", format!("{}: {e}", path.display())))?);
        }
        if cams.len() > 2 {
            return Err(field(
                "camera_calibration",
                format!("gives {} cameras: a pair at most (one camchain, or two sensor.yaml)", cams.len()),
            ));
        }
        let r_bs = crate::geometry::Mat3::from_row_slice(&self.imu_to_body);
        let mut sections = cams.iter().map(|c| c.section(&r_bs));
        self.cam0 = sections.next();
        if let (Some(c0), Some(mut c1)) = (&self.cam0, sections.next()) {
            // One exposure for the pair: Kalibr fits a shift per camera, equal to its noise on a
            // synchronized pair; a larger difference is worth a look, not a second offset.
            if (c1.td_b_c - c0.td_b_c).abs() > TD_PAIR_WARN_S {
                log::warn!(
                    "camera_calibration: cam1's time shift {:.4} s is not cam0's {:.4} s; the pair uses cam0's",
                    c1.td_b_c,
                    c0.td_b_c
                );
            }
            c1.td_b_c = c0.td_b_c;
            self.cam1 = Some(c1);
        }
        self.camera_calibration.clear();
        Ok(())
    }

    fn validate(&self) -> Result<(), ConfigError> {
        let positive = |name: &'static str, v: f64| {
            if v > 0.0 && v.is_finite() {
                Ok(())
            } else {
                Err(field(name, format!("must be positive, got {v}")))
            }
        };
        positive("imudatarate", self.imudatarate)?;
        // The sanitizer bridges gaps at this rate: a rate far above any IMU's would ask it for
        // millions of samples per gap.
        if self.imudatarate > MAX_IMU_RATE_HZ {
            return Err(field("imudatarate", format!("must be at most {MAX_IMU_RATE_HZ} Hz, got {}", self.imudatarate)));
        }
        positive("gnssthreshold", self.gnssthreshold)?;
        // The reprojection factors are whitened by it: zero would be an infinite weight.
        positive("reprojection_error_std", self.reprojection_error_std)?;
        positive("reprojection_error_floor", self.reprojection_error_floor)?;
        positive("node_max_interval", self.node_max_interval)?;
        positive("init.zupt_window", self.init.zupt_window)?;
        positive("gnss.chi2", self.gnss.chi2)?;
        if !(self.gnss.dropout_s >= 0.0 && self.gnss.dropout_s.is_finite()) {
            return Err(field("gnss.dropout_s", format!("must be finite and not negative (0: off), got {}", self.gnss.dropout_s)));
        }
        for span in &self.gnss.outages {
            if !(span[0].is_finite() && span[1].is_finite() && span[0] < span[1]) {
                return Err(field("gnss.outages", format!("has {span:?}: not a span [t0, t1] with t0 < t1")));
            }
        }
        // 0 leaves the in-run `imumodel` figure; a negative or NaN prior would do so silently.
        for (name, v) in [("init.gyro_bias_prior", self.init.gyro_bias_prior), ("init.accel_bias_prior", self.init.accel_bias_prior)] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(field(name, format!("must be finite and not negative, got {v}")));
            }
        }
        // OpenCV asserts on a window under 3 px; a pyramid past ~6 levels is a few pixels wide at the
        // top for any camera; the backward check searches at most the forward's levels.
        let f = &self.frontend;
        if !(3..=101).contains(&f.lk_window) {
            return Err(field("frontend.lk_window", format!("must be 3..101 px, got {}", f.lk_window)));
        }
        if !(0..=6).contains(&f.lk_levels) {
            return Err(field("frontend.lk_levels", format!("must be 0..6, got {}", f.lk_levels)));
        }
        if let Some(b) = f.fb_levels.filter(|b| !(0..=f.lk_levels).contains(b)) {
            return Err(field("frontend.fb_levels", format!("must be 0..frontend.lk_levels ({}), got {b}", f.lk_levels)));
        }
        if self.optimize_windows_size < 2 {
            return Err(field("optimize_windows_size", format!("must be at least 2, got {}", self.optimize_windows_size)));
        }
        match (&self.imumodel, &self.imu_noise_kalibr) {
            (None, None) => return Err(ConfigError::Combination("one of the fields `imumodel` or `imu_noise_kalibr` is required")),
            (Some(_), Some(_)) => return Err(ConfigError::Combination("give only one of the fields `imumodel` and `imu_noise_kalibr`")),
            // A zero noise makes a factor's information infinite; a zero correlation time divides by it.
            (Some(m), None) => {
                for (name, v) in [
                    ("imumodel.arw", m.arw),
                    ("imumodel.vrw", m.vrw),
                    ("imumodel.gbstd", m.gbstd),
                    ("imumodel.abstd", m.abstd),
                    ("imumodel.corrtime", m.corrtime),
                ] {
                    positive(name, v)?;
                }
            }
            (None, Some(k)) => {
                for (name, v) in [
                    ("imu_noise_kalibr.gyroscope_noise_density", k.gyroscope_noise_density),
                    ("imu_noise_kalibr.gyroscope_random_walk", k.gyroscope_random_walk),
                    ("imu_noise_kalibr.accelerometer_noise_density", k.accelerometer_noise_density),
                    ("imu_noise_kalibr.accelerometer_random_walk", k.accelerometer_random_walk),
                    ("imu_noise_kalibr.gyroscope_bias_std", k.gyroscope_bias_std),
                    ("imu_noise_kalibr.accelerometer_bias_std", k.accelerometer_bias_std),
                ] {
                    positive(name, v)?;
                }
            }
        }
        if !self.antlever.iter().all(|v| v.is_finite()) {
            return Err(field("antlever", format!("must be finite, got {:?}", self.antlever)));
        }
        if let Some(o) = self.origin {
            if !(o.iter().all(|v| v.is_finite()) && o[0].abs() <= 90.0 && o[1].abs() <= 180.0) {
                return Err(field("origin", format!("must be [lat deg, lon deg, h m] with |lat| <= 90, |lon| <= 180, got {o:?}")));
            }
        }
        let c = &self.calibration_std;
        for (name, v) in [
            ("calibration_std.extrinsic_m", c.extrinsic_m),
            ("calibration_std.extrinsic_deg", c.extrinsic_deg),
            ("calibration_std.td_s", c.td_s),
            ("calibration_std.stereo_m", c.stereo_m),
            ("calibration_std.stereo_deg", c.stereo_deg),
        ] {
            positive(name, v)?;
        }
        if let Some(cam) = &self.cam0 {
            check_camera("cam0", cam)?;
        }
        if let Some(cam) = &self.cam1 {
            if self.cam0.is_none() {
                return Err(field("cam1", "needs a `cam0` (the pair's first camera)"));
            }
            check_camera("cam1", cam)?;
            // One exposure: a second offset would be silently unused.
            if self.cam0.as_ref().is_some_and(|c0| c0.td_b_c != cam.td_b_c) {
                return Err(field("cam1.td_b_c", "must be cam0's (a stereo pair is exposed together)"));
            }
        }
        let r = nalgebra::Matrix3::from_row_slice(&self.imu_to_body);
        if ((r.transpose() * r) - nalgebra::Matrix3::identity()).amax() > 1e-6 || (r.determinant() - 1.0).abs() > 1e-6 {
            return Err(field("imu_to_body", "must be a rotation matrix (row-major, orthonormal, det +1)"));
        }
        Ok(())
    }

    /// The camera of `cam0`, or a one-line error.
    pub fn camera(&self) -> Result<(crate::vision::Camera, crate::geometry::Extrinsic), ConfigError> {
        let c = self.cam0.as_ref().ok_or(ConfigError::Combination("the config has no `cam0` section (needed for vins and gvins modes)"))?;
        camera_of("cam0", c)
    }

    /// The second camera of the pair (`cam1`), if configured, or a one-line error.
    pub fn camera1(&self) -> Result<Option<(crate::vision::Camera, crate::geometry::Extrinsic)>, ConfigError> {
        self.cam1.as_ref().map(|c| camera_of("cam1", c)).transpose()
    }

    /// The front end's options (pixels, seconds, metres as configured).
    pub fn frontend_options(&self) -> FrontendOptions {
        FrontendOptions {
            max_features: self.track_max_features,
            keyframe_parallax: self.track_min_parallax,
            max_interval: self.track_max_interval,
            check_histogram: self.track_check_histogram,
            cfg: self.frontend.clone(),
        }
    }

    /// The initialization's options in SI units (deg/h, mGal and deg converted here).
    pub fn init_options(&self) -> InitOptions {
        let c = &self.init;
        InitOptions {
            heading: c.heading,
            zupt_gyro_std: c.zupt_gyro_std,
            zupt_accel_std: c.zupt_accel_std,
            zupt_window_s: c.zupt_window,
            min_speed: c.min_speed,
            yaw_std_rad: c.yaw_std_deg.to_radians(),
            min_distance_m: c.min_distance,
            static_timeout_s: c.static_timeout,
            gyro_bias_prior: c.gyro_bias_prior.to_radians() / 3600.0,
            accel_bias_prior: c.accel_bias_prior * 1e-5,
        }
    }

    /// The window's reprojection thresholds with the camera's focal length (px) and `cam0`'s
    /// calibration uncertainty.
    pub fn visual_map_config(&self, focal_px: f64) -> VisualConfig {
        VisualConfig {
            focal_px,
            sigma_px: self.reprojection_error_std,
            depth_range: (self.frontend.min_depth, self.frontend.max_depth),
            strict_culling: self.strict_culling,
            chi2: REPROJECTION_CHI2,
            max_obs_err_px: MAX_OBS_ERR_PX,
            max_mean_err_px: MAX_MEAN_ERR_PX,
            huber: 1.0,
            estimate_extrinsic: self.optimize_estimate_extrinsic,
            estimate_td: self.optimize_estimate_td,
            extrinsic_std: (self.calibration_std.extrinsic_m, self.calibration_std.extrinsic_deg.to_radians()),
            td_std: self.calibration_std.td_s,
            cam1: self.stereo_transform(),
            estimate_stereo: self.optimize_estimate_stereo,
            stereo_std: (self.calibration_std.stereo_m, self.calibration_std.stereo_deg.to_radians()),
            noise_floor_px: self.reprojection_error_online.then_some(self.reprojection_error_floor),
        }
    }

    /// cam0 in cam1 (`x_c1 = r_10 x_c0 + t_10`) from the two cameras' extrinsics, with a `cam1`.
    fn stereo_transform(&self) -> Option<(crate::geometry::Mat3, Vec3)> {
        let (_, ex0) = self.camera().ok()?;
        let (_, ex1) = self.camera1().ok()??;
        Some(ex0.in_camera(&ex1))
    }

    /// Everything the estimator needs for a run in `mode`; `live` for input at the data's pace.
    pub fn estimator_options(&self, mode: Mode, live: bool) -> Result<EstimatorOptions, ConfigError> {
        let lever_b = Vec3::from(self.antlever);
        if mode == Mode::Gins && self.init.heading == HeadingSource::Vio {
            return Err(field("init.heading", "is vio: a start without GNSS needs the camera (mode gvins or vins)"));
        }
        let visual = match mode {
            Mode::Gins => None,
            Mode::Gvins | Mode::Vins => {
                let (camera, extrinsic) = self.camera()?;
                let td_s = self.cam0.as_ref().map(|c| c.td_b_c).unwrap_or(0.0);
                Some(VisualOptions { map: self.visual_map_config(camera.fx), extrinsic, td_s })
            }
        };
        Ok(EstimatorOptions {
            noise: self.imu_error_model(),
            with_earth_rate: self.iswithearth,
            lever_b,
            window: WindowConfig {
                size: self.optimize_windows_size,
                lever_arm: lever_b,
                iterations: self.optimize_num_iterations,
                gnss_test: GnssTest { chi2: self.gnss.chi2 },
                keep_history: self.history,
                marginals: self.output_covariance,
            },
            node_max_interval_s: self.node_max_interval,
            gnss: GnssGateOptions {
                max_std_m: self.gnssthreshold,
                jump_m: self.gnss.jump_threshold,
                jump_window_s: self.gnss.jump_window_s,
                chi2: self.gnss.chi2,
                use_until_s: self.isusegnssoutage.then_some(self.gnssoutagetime),
                outages: self.gnss.outages.iter().map(|s| (s[0], s[1])).collect(),
            },
            origin: self.origin.map(|o| Geodetic::from_degrees(o[0], o[1], o[2])),
            init: self.init_options(),
            visual,
            gnss_after_init_s: (mode == Mode::Vins).then_some(self.initlength),
            frame_init: self.gnss.frame_init,
            // Seed 002's baselines have no loop closure after a dropout.
            dropout: (self.history
                && self.gnss.dropout_s > 0.0
                && (self.init.heading != HeadingSource::Vio || self.gnss.frame_init == FrameInit::Criterion))
                .then(|| DropoutOptions {
                    after_s: self.gnss.dropout_s,
                    yaw_std_rad: self.init.yaw_std_deg.to_radians(),
                    min_track_m: self.init.min_distance,
                }),
            live,
        })
    }

    pub fn imu_error_model(&self) -> ImuErrorModel {
        match (&self.imumodel, &self.imu_noise_kalibr) {
            (Some(m), _) => ImuErrorModel::from_ic_gvins(m),
            (None, Some(k)) => ImuErrorModel::from_kalibr(k),
            (None, None) => unreachable!("validated"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const IC_GVINS: &str = "outputpath: \"\"\nis_make_outputdir: true\ninitlength: 1\nimudatarate: 200\niswithearth: true\nantlever: [-0.37, 0.008, 0.353]\nimumodel:\n    arw: 0.1\n    vrw: 0.1\n    gbstd: 50.0\n    abstd: 50.0\n    corrtime: 1.0\nisusegnssoutage: false\ngnssoutagetime: 0\ngnssthreshold: 20\nis_use_visualization: true\ntrack_check_histogram: false\ntrack_min_parallax: 20\ntrack_max_interval: 0.5\ntrack_max_features: 200\nreprojection_error_std: 1.5\noptimize_windows_size: 10\noptimize_num_iterations: 20\noptimize_estimate_extrinsic: true\noptimize_estimate_td: true\ncam0:\n    intrinsic: [787.16, 787.39, 664.40, 519.51]\n    distortion: [-0.0917, 0.0813, 0.00017, 0.00016]\n    resolution: [1278, 1022]\n    q_b_c: [0.497766, 0.502679, 0.501396, 0.498141]\n    t_b_c: [0.074, -0.030, 0.128]\n    td_b_c: 0.0\n";

    #[test]
    fn every_shipped_config_loads_with_its_camera() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("config");
        let mut n = 0;
        for e in std::fs::read_dir(&dir).unwrap() {
            let path = e.unwrap().path();
            if path.extension().map(|x| x == "yaml").unwrap_or(false) {
                let cfg = Config::load(&path).unwrap_or_else(|e| panic!("{e}"));
                if cfg.cam0.is_some() {
                    cfg.camera().unwrap_or_else(|e| panic!("{}: {e}", path.display()));
                }
                n += 1;
            }
        }
        assert!(n >= 4, "{n} configs");
    }

    #[test]
    fn a_written_config_reads_back_the_same() {
        let c = Config::from_yaml(IC_GVINS).unwrap();
        let text = c.to_yaml("# header\n").unwrap();
        assert!(text.starts_with("# header\nimudatarate") || text.starts_with("# header\noutputpath"), "{text}");
        let again = Config::from_yaml(&text).unwrap();
        assert_eq!(again.to_yaml("# header\n").unwrap(), text);
        assert_eq!((again.antlever, again.cam0.as_ref().map(|c| c.q_b_c)), (c.antlever, c.cam0.as_ref().map(|c| c.q_b_c)));
        // Not valid without an IMU model: no config is written that would not load.
        assert!(Config::default().to_yaml("").unwrap_err().to_string().contains("imumodel"));
    }

    #[test]
    fn an_ic_gvins_config_loads() {
        let c = Config::from_yaml(IC_GVINS).unwrap();
        assert_eq!(c.optimize_windows_size, 10);
        assert_eq!(c.antlever, [-0.37, 0.008, 0.353]);
        assert!(c.cam0.is_some());
    }

    /// The dropout switch and the start without GNSS: a bad span, or vio without the camera, is one
    /// line naming the field.
    #[test]
    fn outages_and_a_vio_start_are_checked() {
        for bad in ["[[5, 1]]", "[[.nan, 3]]"] {
            let e = Config::from_yaml(&format!("{IC_GVINS}gnss:\n    outages: {bad}\n")).unwrap_err().to_string();
            assert!(e.contains("gnss.outages") && !e.contains('\n'), "{bad}: {e}");
        }
        let ok = Config::from_yaml(&format!("{IC_GVINS}gnss:\n    outages: [[1, 5], [8, 9]]\n")).unwrap();
        assert_eq!(ok.gnss.outages, vec![[1.0, 5.0], [8.0, 9.0]]);
        let vio = Config::from_yaml(&format!("{IC_GVINS}init:\n    heading: vio\n")).unwrap();
        let e = vio.estimator_options(Mode::Gins, false).unwrap_err().to_string();
        assert!(e.contains("init.heading") && !e.contains('\n'), "{e}");
        assert!(vio.estimator_options(Mode::Gvins, false).is_ok());
    }

    /// Dropout handling: on by default (with the history), off with `dropout_s: 0`, with
    /// `history: false`, and for the Table II baselines of a start without GNSS; bad values are one
    /// line naming the field.
    #[test]
    fn dropout_handling_follows_its_switches() {
        let on = |extra: &str| {
            let c = Config::from_yaml(&format!("{IC_GVINS}{extra}")).unwrap();
            c.estimator_options(Mode::Gvins, false).unwrap().dropout.map(|d| d.after_s)
        };
        assert_eq!(on(""), Some(10.0));
        assert_eq!(on("gnss:\n    dropout_s: 4\n"), Some(4.0));
        assert_eq!(on("gnss:\n    dropout_s: 0\n"), None);
        assert_eq!(on("history: false\n"), None);
        assert_eq!(on("init:\n    heading: vio\ngnss:\n    frame_init: svd_once\n"), None);
        assert_eq!(on("init:\n    heading: vio\ngnss:\n    frame_init: criterion\n"), Some(10.0));
        for (bad, name) in [("dropout_s: -1", "gnss.dropout_s"), ("dropout_s: .inf", "gnss.dropout_s")] {
            let e = Config::from_yaml(&format!("{IC_GVINS}gnss:\n    {bad}\n")).unwrap_err().to_string();
            assert!(e.contains(name) && !e.contains('\n'), "{bad}: {e}");
        }
        let e = Config::from_yaml(&format!("{IC_GVINS}gnss:\n    frame_init: svd\n")).unwrap_err().to_string();
        assert!(e.contains("frame_init") && !e.contains('\n'), "{e}");
    }

    #[test]
    fn a_wrong_field_is_named_on_one_line() {
        let e = Config::from_yaml(&IC_GVINS.replace("gnssthreshold", "gnss_threshold")).unwrap_err().to_string();
        assert!(e.contains("gnss_threshold") && !e.contains('\n'), "{e}");
        let e = Config::from_yaml(&IC_GVINS.replace("arw: 0.1", "arw: fast")).unwrap_err().to_string();
        assert!(e.contains("arw") || e.contains("imumodel"), "{e}");
        let e = Config::from_yaml(&IC_GVINS.replace("imudatarate: 200", "imudatarate: -5")).unwrap_err().to_string();
        assert!(e.contains("imudatarate"), "{e}");
        for (from, to, name) in [
            ("arw: 0.1", "arw: 0", "imumodel.arw"),
            ("corrtime: 1.0", "corrtime: 0", "imumodel.corrtime"),
            ("antlever: [-0.37, 0.008, 0.353]", "antlever: [.nan, 0, 0]", "antlever"),
            ("intrinsic: [787.16, 787.39, 664.40, 519.51]", "intrinsic: [0, 787.39, 664.40, 519.51]", "cam0.intrinsic"),
            ("resolution: [1278, 1022]", "resolution: [0, 1022]", "cam0.resolution"),
            ("imudatarate: 200", "imudatarate: 1e9", "imudatarate"),
            ("reprojection_error_std: 1.5", "reprojection_error_std: 0", "reprojection_error_std"),
        ] {
            assert!(IC_GVINS.contains(from), "{from}");
            let e = Config::from_yaml(&IC_GVINS.replace(from, to)).unwrap_err().to_string();
            assert!(e.contains(name) && !e.contains('\n'), "{to}: {e}");
        }
        for (extra, name) in [
            ("origin: [91, 8, 400]\n", "origin"),
            ("origin: [.nan, 8, 400]\n", "origin"),
            ("calibration_std: {extrinsic_m: 0}\n", "calibration_std.extrinsic_m"),
            ("frontend: {lk_window: 1}\n", "frontend.lk_window"),
            ("frontend: {lk_levels: -1}\n", "frontend.lk_levels"),
            ("frontend: {lk_levels: 2, fb_levels: 3}\n", "frontend.fb_levels"),
            ("cam1: {intrinsic: [0, 1, 1, 1], distortion: [0, 0, 0, 0], resolution: [752, 480], q_b_c: [0, 0, 0, 1], t_b_c: [0, 0, 0]}\n", "cam1.intrinsic"),
            ("cam1: {intrinsic: [1, 1, 1, 1], distortion: [.nan, 0, 0, 0], resolution: [752, 480], q_b_c: [0, 0, 0, 1], t_b_c: [0, 0, 0]}\n", "cam1.distortion"),
            ("cam1: {intrinsic: [1, 1, 1, 1], distortion: [0, 0, 0, 0], resolution: [752, 480], q_b_c: [0, 0, 0, 1], t_b_c: [0, 0, 0], tdd: 0}\n", "tdd"),
            ("cam1: {intrinsic: [1, 1, 1, 1], distortion: [0, 0, 0, 0], resolution: [752, 480], q_b_c: [0, 0, 0, 1], t_b_c: [0, 0, 0], td_b_c: 0.01}\n", "cam1.td_b_c"),
        ] {
            let e = Config::from_yaml(&format!("{IC_GVINS}{extra}")).unwrap_err().to_string();
            assert!(e.contains(name) && !e.contains('\n'), "{extra}: {e}");
        }
        let no_cam0 = IC_GVINS.split("cam0:").next().unwrap_or_default();
        let e = Config::from_yaml(&format!("{no_cam0}cam1: {{intrinsic: [1, 1, 1, 1], distortion: [0, 0, 0, 0], resolution: [752, 480], q_b_c: [0, 0, 0, 1], t_b_c: [0, 0, 0]}}\n"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("cam1") && e.contains("cam0") && !e.contains('\n'), "{e}");
        // A quaternion that is not one is found where the camera is built.
        let c = Config::from_yaml(&format!("{IC_GVINS}cam1: {{intrinsic: [1, 1, 1, 1], distortion: [0, 0, 0, 0], resolution: [752, 480], q_b_c: [0, 0, 1, 1], t_b_c: [0, 0, 0]}}\n")).unwrap();
        let e = c.camera1().unwrap_err().to_string();
        assert!(e.contains("cam1.q_b_c") && !e.contains('\n'), "{e}");
        for bad in ["-1", ".nan"] {
            let e = Config::from_yaml(&format!("{IC_GVINS}init:\n  accel_bias_prior: {bad}\n")).unwrap_err().to_string();
            assert!(e.contains("init.accel_bias_prior") && !e.contains('\n'), "{e}");
        }
    }

    /// A pair from calibration files beside the config (the real EuRoC V1_01 `sensor.yaml` pair):
    /// the same cameras as the files read directly; the loaded config carries the sections and
    /// writes them; a missing file or a second source of cameras is one line.
    #[test]
    fn a_camera_pair_loads_from_its_calibration_files() {
        let data = std::path::PathBuf::from(
            std::env::var("ICGVINS_DATA").unwrap_or_else(|_| concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data").into()),
        );
        let mav0 = data.join("euroc_v101/mav0");
        if !mav0.exists() {
            assert!(std::env::var("CI").as_deref() != Ok("true"), "{} is missing", mav0.display());
            return;
        }
        let dir = std::env::temp_dir().join(format!("icgvins-calib-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("cam1")).unwrap();
        let no_cam = IC_GVINS.split("cam0:").next().unwrap_or_default();
        let cam1 = mav0.join("cam1/sensor.yaml");
        std::fs::copy(mav0.join("cam0/sensor.yaml"), dir.join("left.yaml")).unwrap();
        // One relative to the config, one absolute.
        let text = format!("{no_cam}camera_calibration: [left.yaml, {}]\n", cam1.display());
        std::fs::write(dir.join("c.yaml"), &text).unwrap();
        let cfg = Config::load(&dir.join("c.yaml")).unwrap_or_else(|e| panic!("{e}"));
        let (cam0, ex0) = cfg.camera().unwrap();
        let (cam1_model, ex1) = cfg.camera1().unwrap().unwrap();
        let direct = |p: &Path| {
            let cams = calibration::parse(&std::fs::read_to_string(p).unwrap()).unwrap();
            camera_of("cam", &cams[0].section(&crate::geometry::Mat3::identity())).unwrap()
        };
        let (direct0, direct1) = (direct(&mav0.join("cam0/sensor.yaml")), direct(&cam1));
        assert_eq!((cam0, cam1_model), (direct0.0, direct1.0));
        for (a, b) in [(ex0, direct0.1), (ex1, direct1.1)] {
            assert!(a.q_bc.angle_to(&b.q_bc) < 1e-12 && (a.t_bc - b.t_bc).norm() < 1e-15);
        }
        assert!(cfg.camera_calibration.is_empty());
        let written = cfg.to_yaml("").unwrap();
        assert!(!written.contains("camera_calibration") && written.contains("cam1:"));
        assert_eq!(Config::from_yaml(&written).unwrap().cam1.map(|c| c.t_b_c), cfg.cam1.map(|c| c.t_b_c));
        for (bad, says) in [
            (format!("{no_cam}camera_calibration: [nothere.yaml]\n"), "nothere.yaml"),
            (format!("{IC_GVINS}camera_calibration: [left.yaml]\n"), "not both"),
            (format!("{no_cam}camera_calibration: [left.yaml, left.yaml, left.yaml]\n"), "3 cameras"),
            // A device is not read (it would never end).
            (format!("{no_cam}camera_calibration: [/dev/zero]\n"), "regular file"),
        ] {
            std::fs::write(dir.join("c.yaml"), &bad).unwrap();
            let e = Config::load(&dir.join("c.yaml")).unwrap_err().to_string();
            assert!(e.contains(says) && !e.contains('\n'), "{e}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
