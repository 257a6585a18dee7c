//! icgvins: an INS-centric GNSS-visual-inertial navigation system (IC-GVINS, Niu et al. 2023) in Rust.
//!
//! The estimator core (`geo`, `imu`, `estimator`, `solver`) sees only plain types; file formats live in
//! `io`, threads and replay in `pipeline`.
// `!(x > 0.0)` is how a NaN is rejected in the same comparison as a bad value; the lint's
// `partial_cmp` form hides that.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
pub mod anomaly;
pub mod config;
pub mod estimator;
pub mod eval;
pub mod faults;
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
pub mod thread_priority;
pub mod time;
pub mod vision;
