// Robust Levenberg-Marquardt refinement as a composable stage: `NAME+lm` runs solver NAME, then minimises
// sum_i rho(||pi(R X_i + t) - (x_i + dx_i, y_i + dy_i)||^2) over all correspondences (Ceres; angle-axis
// and translation), with rho a Cauchy or Huber loss of scale `lm_scale_px`. Point correspondences only; it
// starts from the base solver's pose and never runs without one.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "solvers/solver.h"

namespace pnpbench {

struct LmRefineOptions {
  std::string loss = "cauchy";  // cauchy | huber | none
  double scale_px = 4.0;        // the loss's scale, pixels
  int max_iterations = 50;
  std::string check() const;
  static std::vector<std::string> keys() { return {"lm_loss", "lm_scale_px", "lm_iterations"}; }
  static LmRefineOptions from_params(const SolverParams& params);
};

constexpr const char* kLmSuffix = "+lm";

// The refined pose, or a failure when `initial` is one or the optimisation gives no usable solution.
Estimate refine_pose_lm(const Problem& problem, const Estimate& initial, const LmRefineOptions& options);

std::unique_ptr<Solver> make_lm_refined(std::unique_ptr<Solver> base, const LmRefineOptions& options);

}  // namespace pnpbench
