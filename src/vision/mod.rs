//! The visual side: camera models now; image adapters, detector, tracker, keyframes and
//! triangulation follow (issue 4).
pub mod camera;

pub use camera::{Camera, Distortion};
