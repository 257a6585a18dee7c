//! The Rust side of the Ceres bridge: factors (residuals with tangent-space Jacobians), the pose
//! manifold, and a safe `Problem` that owns its parameter blocks.
mod bridge;
pub mod factor;
pub mod manifold;
pub mod problem;

pub use factor::{linearize, BlockKind, Factor, Linearization};
pub use problem::{BlockId, LinearSolver, Loss, Problem, ResidualId, SolveSummary, SolverOptions};
