//! The estimator core: factors, the sliding window with marginalization, GNSS outlier handling and the
//! GNSS-aided initialization, driven by the INS-centric `Navigator`. No ROS, OpenCV or file types here.
pub mod dropout;
pub mod factors;
pub mod gnss_gate;
pub mod gnss_outliers;
pub mod history;
pub mod init_batch;
pub mod initialization;
pub mod joining;
pub mod marginalization;
pub mod navigator;
pub mod optimizer;
pub mod options;
pub mod output;
pub mod state;
pub mod stationary;
pub mod visual_map;
pub mod window;
pub mod world_move;
