#include "synth/problem.h"

#include <Eigen/LU>
#include <cmath>
#include <stdexcept>

#include "common/parse.h"

namespace pnpbench {

std::string to_string(CorrType type) { return type == CorrType::kPoint ? "point" : "vector"; }
std::string to_string(Preset preset) { return preset == Preset::kPaper ? "paper" : "reference"; }

CorrType parse_corr_type(const std::string& s) {
  if (s == "point") return CorrType::kPoint;
  if (s == "vector") return CorrType::kVector;
  throw std::invalid_argument("unknown correspondence type '" + s + "' (expected 'point' or 'vector')");
}

Preset parse_preset(const std::string& s) {
  if (s == "paper") return Preset::kPaper;
  if (s == "reference") return Preset::kReference;
  throw std::invalid_argument("unknown preset '" + s + "' (expected 'paper' or 'reference')");
}

Eigen::Matrix3d Camera::K() const {
  Eigen::Matrix3d K;
  K << fx, 0, cx, 0, fy, cy, 0, 0, 1;
  return K;
}

Eigen::Vector2d Camera::project(const Eigen::Vector3d& x_cam) const {
  return {fx * x_cam.x() / x_cam.z() + cx, fy * x_cam.y() / x_cam.z() + cy};
}

double Problem::pose_distance(const Pose& a, const Pose& b) const {
  double d = 0;
  for (const Eigen::Vector3d& X : keypoints_obj) d += (a.apply(X) - b.apply(X)).norm();
  return d / (num_keypoints() * diameter);
}

std::string Problem::validate() const {
  const int n = num_keypoints();
  if (n < 4) return "a problem needs at least 4 keypoints, this one has " + std::to_string(n);
  if (static_cast<int>(cluster_begin.size()) != n + 1 || cluster_begin.front() != 0 ||
      cluster_begin.back() != static_cast<int>(corrs.size()))
    return "cluster offsets do not match the correspondences";
  for (int k = 0; k < n; ++k) {
    if (cluster_size(k) < 1) return "cluster " + std::to_string(k) + " is empty";
    if (!keypoints_obj[k].allFinite()) return "keypoint " + std::to_string(k) + " is not finite";
  }
  if (!is_outlier.empty() && is_outlier.size() != corrs.size()) return "outlier flags do not match";
  if (!flat_order.empty()) {
    if (flat_order.size() != corrs.size()) return "flat_order is not a permutation of the correspondences";
    std::vector<char> seen(corrs.size(), 0);
    for (int i : flat_order) {
      if (i < 0 || i >= static_cast<int>(corrs.size()) || seen[i]) return "flat_order is not a permutation";
      seen[i] = 1;
    }
  }
  for (size_t i = 0; i < corrs.size(); ++i) {
    const Correspondence& c = corrs[i];
    if (!std::isfinite(c.x) || !std::isfinite(c.y) || !std::isfinite(c.dx) || !std::isfinite(c.dy))
      return "correspondence " + std::to_string(i) + " holds a NaN or infinite value";
  }
  if (!(camera.fx > 0) || !(camera.fy > 0) || !std::isfinite(camera.fx) || !std::isfinite(camera.fy) ||
      !std::isfinite(camera.cx) || !std::isfinite(camera.cy) || camera.width <= 0 || camera.height <= 0)
    return "camera intrinsics are invalid (fx, fy must be finite and > 0, image size positive)";
  if (!(diameter > 0) || !std::isfinite(diameter)) return "object diameter must be positive";
  if (has_ground_truth && (!cam_from_obj.R.allFinite() || !cam_from_obj.t.allFinite()))
    return "ground-truth pose is not finite";
  return "";
}

std::string ground_truth_error(const Problem& p, const std::string& what) {
  const Eigen::Matrix3d& R = p.cam_from_obj.R;
  const double off = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (!(off <= kRotationTolerance) || !(std::abs(R.determinant() - 1) <= kRotationTolerance))
    return what + "'s R is not a rotation (|R^T R - I| = " + plain_number(off) +
           ", det R = " + plain_number(R.determinant()) + ")";
  for (int k = 0; k < p.num_keypoints(); ++k) {
    const double z = (R * p.keypoints_obj[k] + p.cam_from_obj.t).z();
    if (!(z > 0))
      return what + " puts keypoint " + std::to_string(k) +
             " at or behind the camera (z = " + plain_number(z) + ")";
  }
  return "";
}

}  // namespace pnpbench
