//! Drivers around the estimator: deterministic replay of recorded data, output files and the run
//! summary.
pub mod camera_feed;
pub mod frontend_sim;
pub mod outputs;
pub mod progress;
pub mod replay;
pub mod summary;
pub mod visual;
