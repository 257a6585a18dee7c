//! Rotation and small-matrix helpers shared by every module, and camera poses from body poses.
pub mod pose;
pub mod rotation;
pub use pose::{CameraPose, Extrinsic};
pub use rotation::*;

/// Pixel or normalized image coordinates.
pub type Vec2 = nalgebra::Vector2<f64>;
