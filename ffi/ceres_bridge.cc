#include "icgvins/ffi/ceres_bridge.h"

#include <ceres/ceres.h>

#include "icgvins/src/solver/bridge.rs.h"

namespace icgvins {
namespace {

constexpr int kManifoldPose = 1;

// Pose [p, q(x y z w)] with the plus defined in Rust (right perturbation of q).
class PoseManifold final : public ceres::Manifold {
 public:
  int AmbientSize() const override { return 7; }
  int TangentSize() const override { return 6; }
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override {
    return pose_plus(rust::Slice<const double>(x, 7), rust::Slice<const double>(delta, 6),
                     rust::Slice<double>(x_plus_delta, 7));
  }
  bool PlusJacobian(const double* x, double* jacobian) const override {
    std::fill(jacobian, jacobian + 42, 0.0);
    for (int i = 0; i < 6; ++i) jacobian[i * 6 + i] = 1.0;
    return true;
  }
  bool Minus(const double* y, const double* x, double* y_minus_x) const override {
    return pose_minus(rust::Slice<const double>(y, 7), rust::Slice<const double>(x, 7),
                      rust::Slice<double>(y_minus_x, 6));
  }
  bool MinusJacobian(const double* x, double* jacobian) const override {
    std::fill(jacobian, jacobian + 42, 0.0);
    for (int i = 0; i < 6; ++i) jacobian[i * 7 + i] = 1.0;
    return true;
  }
};

// A cost whose residuals and tangent-space Jacobians come from a Rust factor.
class BridgeCost final : public ceres::CostFunction {
 public:
  BridgeCost(rust::Box<RustCost> cost, int num_residuals, std::vector<int> ambient,
             std::vector<int> tangent)
      : cost_(std::move(cost)), ambient_(std::move(ambient)), tangent_(std::move(tangent)) {
    set_num_residuals(num_residuals);
    for (int a : ambient_) mutable_parameter_block_sizes()->push_back(a);
    for (int a : ambient_) param_total_ += a;
    for (int t : tangent_) tangent_total_ += t;
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    // Scratch space per thread: Ceres may evaluate residual blocks in parallel.
    thread_local std::vector<double> params;
    thread_local std::vector<double> jac;
    thread_local std::vector<uint8_t> wanted;
    const int nres = num_residuals();
    const size_t nblocks = ambient_.size();
    params.resize(param_total_);
    wanted.assign(nblocks, 0);
    size_t off = 0;
    for (size_t b = 0; b < nblocks; ++b) {
      std::copy(parameters[b], parameters[b] + ambient_[b], params.begin() + off);
      off += ambient_[b];
      wanted[b] = (jacobians != nullptr && jacobians[b] != nullptr) ? 1 : 0;
    }
    jac.assign(jacobians != nullptr ? static_cast<size_t>(nres) * tangent_total_ : 0, 0.0);
    const bool ok = cost_->evaluate(rust::Slice<const double>(params.data(), params.size()),
                                    rust::Slice<double>(residuals, nres),
                                    rust::Slice<double>(jac.data(), jac.size()),
                                    rust::Slice<const uint8_t>(wanted.data(), wanted.size()));
    if (!ok || jacobians == nullptr) return ok;
    size_t joff = 0;
    for (size_t b = 0; b < nblocks; ++b) {
      const int a = ambient_[b], t = tangent_[b];
      if (jacobians[b] != nullptr) {
        for (int r = 0; r < nres; ++r) {
          for (int c = 0; c < a; ++c) {
            jacobians[b][r * a + c] = c < t ? jac[joff + r * t + c] : 0.0;
          }
        }
      }
      joff += static_cast<size_t>(nres) * t;
    }
    return true;
  }

 private:
  rust::Box<RustCost> cost_;
  std::vector<int> ambient_;
  std::vector<int> tangent_;
  int param_total_ = 0;
  int tangent_total_ = 0;
};

ceres::LinearSolverType linear_solver(int32_t kind) {
  switch (kind) {
    case 0: return ceres::DENSE_QR;
    case 1: return ceres::DENSE_NORMAL_CHOLESKY;
    case 2: return ceres::DENSE_SCHUR;
    case 3: return ceres::SPARSE_NORMAL_CHOLESKY;
    default: return ceres::SPARSE_SCHUR;
  }
}

}  // namespace

Problem::Problem() {
  ceres::Problem::Options options;
  options.enable_fast_removal = false;
  problem_ = std::make_unique<ceres::Problem>(options);
}

Problem::~Problem() = default;

int32_t Problem::add_parameter_block(double* values, int32_t size, int32_t manifold) {
  if (manifold == kManifoldPose) {
    problem_->AddParameterBlock(values, size, new PoseManifold());
    tangent_.push_back(6);
  } else {
    problem_->AddParameterBlock(values, size);
    tangent_.push_back(size);
  }
  blocks_.push_back(values);
  ambient_.push_back(size);
  return static_cast<int32_t>(blocks_.size() - 1);
}

void Problem::set_constant(int32_t block) { problem_->SetParameterBlockConstant(blocks_.at(block)); }


int32_t Problem::add_residual_block(rust::Box<RustCost> cost, int32_t num_residuals,
                                    rust::Slice<const int32_t> blocks, int32_t loss,
                                    double loss_scale) {
  std::vector<double*> ptrs;
  std::vector<int> ambient, tangent;
  for (int32_t b : blocks) {
    ptrs.push_back(blocks_.at(b));
    ambient.push_back(ambient_.at(b));
    tangent.push_back(tangent_.at(b));
  }
  ceres::LossFunction* loss_fn = nullptr;
  if (loss == 1) loss_fn = new ceres::HuberLoss(loss_scale);
  if (loss == 2) loss_fn = new ceres::CauchyLoss(loss_scale);
  auto* cost_fn = new BridgeCost(std::move(cost), num_residuals, ambient, tangent);
  ceres::ResidualBlockId id = problem_->AddResidualBlock(cost_fn, loss_fn, ptrs);
  residual_ids_.push_back(id);
  return static_cast<int32_t>(residual_ids_.size() - 1);
}

SolveSummary Problem::solve(const SolverOptions& options) {
  ceres::Solver::Options o;
  o.linear_solver_type = linear_solver(options.linear_solver);
  o.max_num_iterations = options.max_iterations;
  o.max_solver_time_in_seconds = options.max_time_s;
  o.num_threads = options.num_threads;
  o.function_tolerance = options.function_tolerance;
  o.gradient_tolerance = options.gradient_tolerance;
  o.parameter_tolerance = options.parameter_tolerance;
  o.initial_trust_region_radius = options.initial_trust_region_radius;
  o.minimizer_progress_to_stdout = false;
  o.logging_type = ceres::SILENT;
  ceres::Solver::Summary s;
  ceres::Solve(o, problem_.get(), &s);
  SolveSummary out;
  out.initial_cost = s.initial_cost;
  out.final_cost = s.final_cost;
  out.iterations = static_cast<int32_t>(s.iterations.size());
  out.usable = s.IsSolutionUsable();
  out.time_s = s.total_time_in_seconds;
  out.report = rust::String(s.BriefReport());
  return out;
}

bool Problem::evaluate_residual_block(int32_t residual, rust::Slice<double> residuals) const {
  auto id = static_cast<ceres::ResidualBlockId>(residual_ids_.at(residual));
  double cost = 0.0;
  return problem_->EvaluateResidualBlock(id, false, &cost, residuals.data(), nullptr);
}

int32_t Problem::num_residual_blocks() const { return problem_->NumResidualBlocks(); }

std::unique_ptr<Problem> new_problem() { return std::make_unique<Problem>(); }

}  // namespace icgvins
