//! icgvins: an INS-centric GNSS-visual-inertial navigation system (IC-GVINS, Niu et al. 2023) in Rust.
//!
//! The estimator core (`geo`, `imu`, `estimator`, `solver`) sees only plain types; file formats live in
//! `io`, threads and replay in `pipeline`.
pub mod anomaly;
pub mod estimator;
pub mod geo;
pub mod geometry;
pub mod imu;
pub mod solver;
