// OpenGV absolute pose: RANSAC over Kneip's P3P ("A novel parametrization of the perspective-three-point
// problem", CVPR 2011) on bearing vectors, then OpenGV's non-linear optimisation on the inliers
// (Kneip and Furgale, "OpenGV: a unified and generalized approach to real-time calibrated geometric vision",
// ICRA 2014). Point correspondences; the threshold is in pixels, turned into OpenGV's angular 1 - cos.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "solvers/budget.h"
#include "solvers/solver.h"

namespace pnpbench {

struct OpenGvP3pOptions {
  double reprojection_px = 8.0;
  // Hypotheses drawn, exactly: OpenGV's loop draws one more than its own max_iterations_, which is set to
  // this less one. 1001, the hypotheses it drew when pnpbench passed 1000 to OpenGV, so that results made
  // then stand; at least 2, since OpenGV's loop cannot stop after one.
  int max_iterations = 1001;
  double confidence = 0.99;
  bool refine = true;  // non-linear optimisation over the inliers
  std::string check() const;
  static std::vector<std::string> keys() {
    std::vector<std::string> keys = budget_option_keys({"reprojection_px"});
    keys.push_back("refine");
    return keys;
  }
  Budget budget() const { return {max_iterations, confidence, reprojection_px}; }
  static OpenGvP3pOptions from_params(const SolverParams& params);
};

std::unique_ptr<Solver> make_opengv_p3p(const OpenGvP3pOptions& options);

}  // namespace pnpbench
