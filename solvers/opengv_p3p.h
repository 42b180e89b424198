// OpenGV absolute pose: RANSAC over Kneip's P3P ("A novel parametrization of the perspective-three-point
// problem", CVPR 2011) on bearing vectors, then OpenGV's non-linear optimisation on the inliers
// (Kneip and Furgale, "OpenGV: a unified and generalized approach to real-time calibrated geometric vision",
// ICRA 2014). Point correspondences; the threshold is in pixels, turned into OpenGV's angular 1 - cos.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "solvers/solver.h"

namespace pnpbench {

struct OpenGvP3pOptions {
  double reprojection_px = 8.0;
  int max_iterations = 1000;
  double confidence = 0.99;
  bool refine = true;  // non-linear optimisation over the inliers
  std::string check() const;
  static std::vector<std::string> keys() {
    return {"reprojection_px", "max_iterations", "confidence", "refine"};
  }
  static OpenGvP3pOptions from_params(const SolverParams& params);
};

std::unique_ptr<Solver> make_opengv_p3p(const OpenGvP3pOptions& options);

}  // namespace pnpbench
