//! The simulator (issue 3, in progress): smooth trajectories and IMU synthesis consistent with the
//! project's INS model. Rendering, GNSS models, scenarios and bag output follow.
pub mod camera_sim;
pub mod error;
pub mod gnss_model;
pub mod imu_errors;
pub mod imu_synth;
pub mod motion;
pub mod noise;
pub mod render;
pub mod scenario;
pub mod sequence;
pub mod so3_spline;
pub mod spline;
pub mod texture;
pub mod track;
pub mod world;
