//! Drivers around the estimator: the `Session` (one run, fed by a replay or the ROS node), the
//! replay of recorded data, the camera side's threads, output files and the run summary.
pub mod camera_feed;
pub mod error;
pub mod frontend_sim;
pub mod latency;
pub mod memory;
pub mod outputs;
pub mod progress;
pub mod replay;
pub mod session;
pub mod stop;
pub mod summary;
pub mod visual;
