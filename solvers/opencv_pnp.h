// Shared plumbing for the OpenCV calib3d solvers: a problem's (3D keypoint, x + dx, y + dy) pairs, and
// RANSAC-PnP exactly as the paper's baseline calls it (docs/protocol.md, "The classical baselines").
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "solvers/budget.h"
#include "solvers/solver.h"

namespace pnpbench {

struct OpenCvRansacOptions {
  int iterations = 100;  // solvePnPRansac's defaults
  double reprojection_px = 8.0;
  double confidence = 0.99;
  std::string check() const;
  // The budget options (solvers/budget.h), with their older names `iterations` and `reprojection_px`.
  static std::vector<std::string> keys() { return budget_option_keys({"iterations", "reprojection_px"}); }
  static OpenCvRansacOptions from_params(const SolverParams& params);
  Budget budget() const { return {iterations, confidence, reprojection_px}; }
};

// All point correspondences of a problem, flattened in cluster order.
void point_pairs(const Problem& problem, std::vector<cv::Point3d>* obj, std::vector<cv::Point2d>* img);
cv::Mat camera_matrix(const Camera& camera);
// rvec, tvec (CV_64F) to an Estimate with success = true.
Estimate estimate_from_rvec(const cv::Mat& rvec, const cv::Mat& tvec);
// cv::solvePnPRansac on every correspondence with the given flag (cv::SOLVEPNP_EPNP, cv::SOLVEPNP_P3P, ...).
Estimate opencv_ransac_pnp(const Problem& problem, int flag, const OpenCvRansacOptions& options);

}  // namespace pnpbench
