// Robust Levenberg-Marquardt refinement as a composable stage: `NAME+lm` runs solver NAME, then minimises
// sum_i rho(||pi(R X_i + t) - (x_i + dx_i, y_i + dy_i)||^2) over all correspondences (Ceres; angle-axis
// and translation), with rho a Cauchy or Huber loss of scale `lm_scale_px`, then a final step that removes
// what influence the outliers keep under that loss (`lm_final`), so that a start on exact inliers stays
// exact. Point correspondences only; it starts from the base solver's pose and never runs without one.
// `lm_backend` picks who refines: ceres (the above, the default), or OpenCV's own cv::solvePnPRefineLM
// (opencv-lm) or cv::solvePnPRefineVVS (opencv-vvs, virtual visual servoing), which minimise plain least
// squares: they refine on the correspondences within the final step's cut-off c = max(lm_scale_px, 3 sigma)
// of the start pose (sigma estimated as below), for lm_iterations iterations; lm_loss and lm_final are
// Ceres's and refused with them.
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
  // After the robust solve: "tukey" re-solves with Tukey's biweight (redescending: zero influence beyond c),
  // "inliers" re-solves by least squares on the correspondences within c, "none" stops. c = max(scale_px,
  // k sigma), sigma the residuals' scale estimated robustly at the robust solution (lm_refine.cc).
  std::string final_step = "inliers";
  std::string backend = "ceres";  // ceres | opencv-lm | opencv-vvs
  std::string check() const;
  static std::vector<std::string> keys() {
    return {"lm_loss", "lm_scale_px", "lm_iterations", "lm_final", "lm_backend"};
  }
  static LmRefineOptions from_params(const SolverParams& params);
};

constexpr const char* kLmSuffix = "+lm";

// NAME+lm's name and options: whether `name` ends in kLmSuffix (and has a NAME before it), NAME itself, and
// its options split into the lm_* ones (the refinement's) and the rest (NAME's).
bool is_lm_name(const std::string& name);
std::string lm_base_name(const std::string& name);
void split_lm_params(const SolverParams& params, SolverParams* base, SolverParams* lm);

// The refined pose, or a failure when `initial` is one or the optimisation gives no usable solution.
Estimate refine_pose_lm(const Problem& problem, const Estimate& initial, const LmRefineOptions& options);

// The refinement's robust cost of `pose`: sum over all correspondences of rho(squared reprojection error)
// with the loss and scale of `options` (a keypoint behind the camera costs infinity). hybrid-lm compares
// its candidates by it.
double lm_robust_cost(const Problem& problem, const Pose& pose, const LmRefineOptions& options);

std::unique_ptr<Solver> make_lm_refined(std::unique_ptr<Solver> base, const LmRefineOptions& options);

}  // namespace pnpbench
