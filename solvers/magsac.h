// MAGSAC++: OpenCV's USAC framework (cv::solvePnPRansac with cv::UsacParams) with MAGSAC++ scoring and
// sigma-consensus local optimisation (Barath et al., "MAGSAC++, a fast, reliable and accurate robust
// estimator", CVPR 2020), P3P minimal solver, on all n x m point correspondences, with the settings
// cv::solvePnPRansac gives its flag USAC_MAGSAC at its defaults. Marginalises the inlier threshold up to
// `threshold_px`; deterministic (the generator's state is OpenCV's 0, or the problem's seed).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "solvers/budget.h"
#include "solvers/solver.h"

namespace pnpbench {

struct MagsacOptions {
  // The largest noise scale MAGSAC++ considers: solvePnPRansac's reprojectionError, as its iterationsCount
  // and confidence.
  double threshold_px = 8.0;
  int max_iterations = 100;
  double confidence = 0.99;
  // USAC_MAGSAC's sigma-consensus LO for a model other than a homography (not options).
  int lo_iterations = 10;
  int lo_sample_size = 50;
  std::string random_state = "opencv";  // opencv (0 for every problem, as the flag) | problem (its seed)
  std::string check() const;
  static std::vector<std::string> keys() {
    std::vector<std::string> keys = budget_option_keys();
    keys.push_back("random_state");
    return keys;
  }
  static MagsacOptions from_params(const SolverParams& params);
  Budget budget() const { return {max_iterations, confidence, threshold_px}; }
};

std::unique_ptr<Solver> make_magsac(const MagsacOptions& options);

}  // namespace pnpbench
