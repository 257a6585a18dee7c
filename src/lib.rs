//! icgvins: an INS-centric GNSS-visual-inertial navigation system (IC-GVINS, Niu et al. 2023) in Rust.
//!
//! The estimator core (`geo`, `imu`, `estimator`, `solver`) sees only plain types; file formats live in
//! `io`, threads and replay in `pipeline`.
pub mod anomaly;
pub mod config;
pub mod estimator;
pub mod eval;
pub mod frontend;
pub mod geo;
pub mod geometry;
pub mod imu;
pub mod io;
pub mod logging;
pub mod measurements;
pub mod pipeline;
pub mod ros;
pub mod sim;
pub mod solver;
pub mod time;
pub mod vision;
