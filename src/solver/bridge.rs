//! The cxx declaration of the Ceres bridge (C++ half in `ffi/ceres_bridge.{h,cc}`).
//! Only `solver::problem` uses it; everything else sees the safe `Problem` wrapper.

use super::factor::RustCost;
use super::manifold::{pose_minus, pose_plus};

#[cxx::bridge(namespace = "icgvins")]
pub(crate) mod ffi {
    /// Ceres solver settings (a subset; `linear_solver` is `LinearSolver as i32`).
    #[derive(Clone, Debug)]
    pub struct SolverOptions {
        pub max_iterations: i32,
        pub max_time_s: f64,
        pub linear_solver: i32,
        pub num_threads: i32,
        pub function_tolerance: f64,
        pub gradient_tolerance: f64,
        pub parameter_tolerance: f64,
        pub initial_trust_region_radius: f64,
    }

    /// What a solve reports back.
    #[derive(Clone, Debug)]
    pub struct SolveSummary {
        pub initial_cost: f64,
        pub final_cost: f64,
        pub iterations: i32,
        pub usable: bool,
        pub time_s: f64,
        pub report: String,
    }

    extern "Rust" {
        type RustCost;
        fn evaluate(self: &RustCost, params: &[f64], residuals: &mut [f64], jacobians: &mut [f64], wanted: &[u8]) -> bool;
        fn pose_plus(x: &[f64], delta: &[f64], out: &mut [f64]) -> bool;
        fn pose_minus(y: &[f64], x: &[f64], out: &mut [f64]) -> bool;
    }

    unsafe extern "C++" {
        include!("icgvins/ffi/ceres_bridge.h");
        type Problem;
        fn new_problem() -> UniquePtr<Problem>;
        /// # Safety
        /// `values` must point to `size` doubles that outlive the problem and do not move.
        unsafe fn add_parameter_block(self: Pin<&mut Problem>, values: *mut f64, size: i32, manifold: i32) -> i32;
        fn set_constant(self: Pin<&mut Problem>, block: i32);
        fn add_residual_block(
            self: Pin<&mut Problem>,
            cost: Box<RustCost>,
            num_residuals: i32,
            blocks: &[i32],
            loss: i32,
            loss_scale: f64,
        ) -> i32;
        fn solve(self: Pin<&mut Problem>, options: &SolverOptions) -> SolveSummary;
        fn evaluate_residual_block(self: &Problem, residual: i32, residuals: &mut [f64]) -> bool;
        fn num_residual_blocks(self: &Problem) -> i32;
    }
}

// The C++ problem is only touched from the thread that owns the Rust wrapper; Ceres' own worker
// threads call back into Rust factors, which are Send + Sync.
unsafe impl Send for ffi::Problem {}
