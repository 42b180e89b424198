// MAGSAC++: OpenCV's USAC framework (cv::solvePnPRansac with cv::UsacParams) with MAGSAC++ scoring and
// sigma-consensus local optimisation (Barath et al., "MAGSAC++, a fast, reliable and accurate robust
// estimator", CVPR 2020), P3P minimal solver, on all n x m point correspondences.
// Marginalises the inlier threshold up to `threshold_px`; seeded from the problem, so deterministic.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "solvers/budget.h"
#include "solvers/solver.h"

namespace pnpbench {

struct MagsacOptions {
  double threshold_px = 8.0;  // the largest noise scale MAGSAC++ considers (the paper baseline's 8 px)
  int max_iterations = 1000;
  double confidence = 0.99;
  std::string check() const;
  static std::vector<std::string> keys() { return budget_option_keys(); }
  static MagsacOptions from_params(const SolverParams& params);
  Budget budget() const { return {max_iterations, confidence, threshold_px}; }
};

std::unique_ptr<Solver> make_magsac(const MagsacOptions& options);

}  // namespace pnpbench
