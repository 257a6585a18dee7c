//! Drivers around the estimator: deterministic replay of recorded data, output files and the run
//! summary.
pub mod outputs;
pub mod replay;
pub mod summary;
