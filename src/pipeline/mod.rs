//! Drivers around the estimator: deterministic replay of recorded data, output files and the run
//! summary.
pub mod frontend_sim;
pub mod outputs;
pub mod replay;
pub mod summary;
