//! Rotation and small-matrix helpers shared by every module.
pub mod rotation;
pub use rotation::*;
