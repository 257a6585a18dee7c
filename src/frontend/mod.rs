//! The INS-aided visual front end of IC-VINS (seed III.C): detection on a grid, INS-aided KLT,
//! keyframe selection, triangulation from INS poses. The logic here sees only `GrayImage`, `Vec2`
//! and the `vision::ops::ImageOps` trait; OpenCV stays in `vision::opencv_ops`.
pub mod config;
pub mod grid;
pub mod keyframe;
pub mod stereo;
pub mod tracker;
pub mod triangulation;

pub use config::{FrontendConfig, FrontendOptions};
pub use tracker::{FrameOutput, FrameStats, Frontend, LateDetection};
