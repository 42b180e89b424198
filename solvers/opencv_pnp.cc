#include "solvers/opencv_pnp.h"

#include <opencv2/calib3d.hpp>
#include <stdexcept>

namespace pnpbench {

std::string OpenCvRansacOptions::check() const {
  if (iterations < 1) return "iterations must be at least 1";
  if (!(reprojection_px > 0)) return "reprojection_px must be > 0";
  if (!(confidence > 0 && confidence < 1)) return "confidence must lie in (0, 1)";
  return "";
}

OpenCvRansacOptions OpenCvRansacOptions::from_params(const SolverParams& params) {
  OpenCvRansacOptions o;
  const Budget b = read_budget(params, o.budget());
  o.iterations = b.max_iterations;
  o.reprojection_px = b.threshold_px;
  o.confidence = b.confidence;
  const std::string err = o.check();
  if (!err.empty()) throw std::invalid_argument(err);
  return o;
}

void point_pairs(const Problem& problem, std::vector<cv::Point3d>* obj, std::vector<cv::Point2d>* img) {
  obj->clear();
  img->clear();
  const int total = static_cast<int>(problem.corrs.size());
  obj->reserve(total);
  img->reserve(total);
  std::vector<int> cluster_of(total);
  for (int k = 0; k < problem.num_keypoints(); ++k)
    for (int i = problem.cluster_begin[k]; i < problem.cluster_begin[k + 1]; ++i) cluster_of[i] = k;
  for (int f = 0; f < total; ++f) {
    const int i = problem.flat_order.empty() ? f : problem.flat_order[f];
    const Eigen::Vector3d& X = problem.keypoints_obj[cluster_of[i]];
    const Correspondence& c = problem.corrs[i];
    obj->emplace_back(X.x(), X.y(), X.z());
    img->emplace_back(c.x + c.dx, c.y + c.dy);
  }
}

cv::Mat camera_matrix(const Camera& camera) {
  return (cv::Mat_<double>(3, 3) << camera.fx, 0, camera.cx, 0, camera.fy, camera.cy, 0, 0, 1);
}

Estimate estimate_from_rvec(const cv::Mat& rvec, const cv::Mat& tvec) {
  Estimate est;
  cv::Mat R;
  cv::Rodrigues(rvec, R);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) est.R(r, c) = R.at<double>(r, c);
    est.t[r] = tvec.at<double>(r);
  }
  est.success = true;
  return est;
}

Estimate opencv_ransac_pnp(const Problem& problem, int flag, const OpenCvRansacOptions& options) {
  if (problem.corr_type != CorrType::kPoint) throw std::invalid_argument("needs point correspondences");
  std::vector<cv::Point3d> obj;
  std::vector<cv::Point2d> img;
  point_pairs(problem, &obj, &img);
  cv::Mat rvec, tvec;
  std::vector<int> inliers;
  const bool ok = cv::solvePnPRansac(obj, img, camera_matrix(problem.camera), cv::noArray(), rvec, tvec,
                                     false, options.iterations, static_cast<float>(options.reprojection_px),
                                     options.confidence, inliers, flag);
  if (!ok || rvec.empty() || tvec.empty()) {
    Estimate est;
    est.message = "solvePnPRansac found no model";
    return est;
  }
  Estimate est = estimate_from_rvec(rvec, tvec);
  est.inliers = static_cast<int>(inliers.size());
  return est;
}

}  // namespace pnpbench
