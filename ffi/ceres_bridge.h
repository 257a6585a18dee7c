// C++ half of the Ceres bridge. Ceres owns the problem structure and the solver; every residual, Jacobian
// and manifold operation is computed by Rust (src/solver), reached through the cxx callbacks declared in
// src/solver/bridge.rs. Jacobians cross the bridge with respect to each block's tangent space; the pose
// manifold's PlusJacobian is [I; 0], so Ceres' product J_ambient * PlusJacobian is that tangent Jacobian.
#pragma once
#include <cstdint>
#include <memory>
#include <vector>

#include "rust/cxx.h"

namespace ceres {
class Problem;
}

namespace icgvins {

struct RustCost;
struct SolverOptions;
struct SolveSummary;

class Problem {
 public:
  Problem();
  ~Problem();
  // manifold: 0 = Euclidean, 1 = pose [p(3), q(4)] with a 6-dof tangent.
  int32_t add_parameter_block(double* values, int32_t size, int32_t manifold);
  void set_constant(int32_t block);
  // loss: 0 = none, 1 = Huber(scale), 2 = Cauchy(scale).
  int32_t add_residual_block(rust::Box<RustCost> cost, int32_t num_residuals,
                             rust::Slice<const int32_t> blocks, int32_t loss, double loss_scale);
  SolveSummary solve(const SolverOptions& options);
  // Residuals of one block at the current parameter values, without the loss function.
  bool evaluate_residual_block(int32_t residual, rust::Slice<double> residuals) const;
  int32_t num_residual_blocks() const;

 private:
  std::unique_ptr<ceres::Problem> problem_;
  std::vector<double*> blocks_;
  std::vector<int> ambient_;
  std::vector<int> tangent_;
  std::vector<void*> residual_ids_;
};

std::unique_ptr<Problem> new_problem();

}  // namespace icgvins
