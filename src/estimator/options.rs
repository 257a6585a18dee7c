//! The estimator's options, per subsystem and in SI units (s, m, rad, m/s^2). `Config` (IC-GVINS's
//! field names and units: deg/h, mGal, deg) builds them once, at the boundary; nothing in the core
//! converts a unit.
use super::gnss_gate::GnssGateOptions;
use super::visual_map::VisualConfig;
use super::window::WindowConfig;
use crate::geo::Geodetic;
use crate::geometry::{Extrinsic, Vec3};
use crate::imu::ImuErrorModel;
use serde::{Deserialize, Serialize};

/// How the initialization finds the heading.
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum HeadingSource {
    /// Land vehicles: INS velocity against GNSS velocity once faster than `min_speed` (IC-GVINS).
    Velocity,
    /// Platforms that move sideways (MAV, handheld): 4-DoF alignment of INS and GNSS positions, done
    /// when the yaw std falls below `yaw_std` (seed 002, IV.C).
    Alignment,
    /// Without GNSS (indoors, a garage): camera and IMU start in a gravity-aligned frame at the end
    /// of the stationary period, yaw free; the fixes, when they come, give the 4-DoF frame transform
    /// into the world once its yaw std is below `yaw_std` (seed 002, IV.B-C). Needs the camera and
    /// `origin` (or a fix during the levelling).
    Vio,
}

/// How a start without GNSS finds the frame transform into the world (`gnss.frame_init`; seed
/// 002's Table II rows).
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum FrameInit {
    /// Fixed once its yaw std is below `init.yaw_std` (eq. 10-11); long dropouts re-aligned and the
    /// history solved again after them (`gnss.dropout_s`). Seed 002's "SVD crit. & LC".
    #[default]
    Criterion,
    /// The first fit over fixes further apart than three times their std, then estimated on by the
    /// window alone; no dropout handling. A baseline (GOMSF's).
    SvdOnce,
    /// As `svd_once`, and fitted again over all the fixes at every fix, the whole estimate moved by
    /// the change. A baseline.
    SvdAlways,
}

/// The GNSS-aided initialization (seed III.B), SI units.
#[derive(Clone, Debug, PartialEq)]
pub struct InitOptions {
    pub heading: HeadingSource,
    /// Zero-velocity detection over `zupt_window_s`: gyro (rad/s) and accelerometer (m/s^2) std below
    /// these.
    pub zupt_gyro_std: f64,
    pub zupt_accel_std: f64,
    pub zupt_window_s: f64,
    /// GNSS speed needed for the velocity heading, m/s.
    pub min_speed: f64,
    /// Yaw std at which the alignment is accepted, rad.
    pub yaw_std_rad: f64,
    /// Minimum travelled distance for the alignment, m.
    pub min_distance_m: f64,
    /// Without a stationary period this long after the first fix (s), level on the mean specific
    /// force instead (moving starts).
    pub static_timeout_s: f64,
    /// Prior std of the turn-on biases at the start: gyro rad/s, accelerometer m/s^2.
    pub gyro_bias_prior: f64,
    pub accel_bias_prior: f64,
}

/// The camera side of the window, when there is a camera: the visual map's thresholds, the
/// configured extrinsic and time offset (s) it starts from.
#[derive(Clone, Debug)]
pub struct VisualOptions {
    pub map: VisualConfig,
    pub extrinsic: Extrinsic,
    pub td_s: f64,
}

/// Long GNSS dropouts (`dropout`).
#[derive(Clone, Debug, PartialEq)]
pub struct DropoutOptions {
    /// No fix for this long (s), and none left in the window: a dropout (`gnss.dropout_s`).
    pub after_s: f64,
    /// The yaw std (rad) of the frame re-initialized on the fixes after it at which the second
    /// full-graph solve starts (`init.yaw_std`).
    pub yaw_std_rad: f64,
    /// ... over at least this much track (m; `init.min_distance`).
    pub min_track_m: f64,
}

/// Everything the `Navigator` needs.
#[derive(Clone, Debug)]
pub struct EstimatorOptions {
    pub noise: ImuErrorModel,
    /// Compensate the Earth rotation in the INS and the preintegration (IC-GVINS `iswithearth`).
    pub with_earth_rate: bool,
    /// GNSS antenna lever arm in the body frame, m.
    pub lever_b: Vec3,
    pub window: WindowConfig,
    /// A node is inserted after this long without one (s).
    pub node_max_interval_s: f64,
    pub gnss: GnssGateOptions,
    /// The world origin; the first valid fix when None.
    pub origin: Option<Geodetic>,
    pub init: InitOptions,
    pub visual: Option<VisualOptions>,
    /// vins mode: GNSS is used this long after the initialization (s), then no more.
    pub gnss_after_init_s: Option<f64>,
    /// A start without GNSS: how the frame transform is found.
    pub frame_init: FrameInit,
    /// Long GNSS dropouts: detected, aligned after, the history solved again (`dropout`).
    pub dropout: Option<DropoutOptions>,
    /// Live input: the INS goes on while the window solves and applies each outcome as soon as it
    /// is ready; a deterministic replay waits for it at the node that caused it.
    pub live: bool,
}
