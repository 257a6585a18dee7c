//! What the sensors give and what the stages tell each other, one floor below every stage: the raw
//! IMU reading and the GNSS fix as received (before sanitizing), the front end's features and new
//! landmarks, and the window's verdicts that go back to the front end. Plain types: no ROS, OpenCV
//! or file type.
use crate::geo::Geodetic;
use crate::geometry::{Vec2, Vec3};
use std::collections::BTreeSet;

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RawImu {
    /// Angular rate (rad/s) and specific force (m/s^2) sampled at `t`.
    Rate { t: f64, gyro: Vec3, accel: Vec3 },
    /// Angle (rad) and velocity (m/s) increments over the interval ending at `t`.
    Increment { t: f64, dtheta: Vec3, dvel: Vec3 },
}

impl RawImu {
    pub fn t(&self) -> f64 {
        match self {
            RawImu::Rate { t, .. } | RawImu::Increment { t, .. } => *t,
        }
    }
}

/// A GNSS-RTK fix as received: geodetic position and std along north, east, down (m).
#[derive(Clone, Copy, Debug)]
pub struct GeodeticFix {
    pub t: f64,
    pub pos: Geodetic,
    pub std_ned: Vec3,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FrameKind {
    Keyframe,
    Observation,
    /// Tracked only; not given to the window.
    Tracking,
}

/// A feature as the window sees it: undistorted normalized coordinates and their velocity (per s,
/// for the time-offset term of the reprojection factor).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Observation {
    pub id: u64,
    pub px: Vec2,
    pub uv: Vec2,
    pub velocity: Vec2,
    /// cam1's normalized coordinates of the feature in the same exposure (a stereo match).
    pub uv1: Option<Vec2>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NewLandmark {
    pub id: u64,
    pub p_w: Vec3,
    /// First observing keyframe, the feature's coordinates there, and its depth in it.
    pub anchor: u64,
    pub anchor_uv: Vec2,
    pub depth: f64,
}

/// What the window tells the front end after a frame: landmarks culled as outliers, landmarks
/// marginalized (their tracks go on under new ids), and the refined positions of the rest.
#[derive(Clone, Debug, Default)]
pub struct FrameFeedback {
    pub removed: BTreeSet<u64>,
    pub retired: BTreeSet<u64>,
    pub points: Vec<(u64, Vec3)>,
}
