#include "solvers/pose_validity.h"

#include <Eigen/LU>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <vector>

namespace pnpbench {
namespace {

std::string short_number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

// The rows of `points` less their mean, with its singular values: s(0) / sqrt(rows) is the RMS distance
// from the mean, s(1) / sqrt(rows) the RMS distance from the best-fitting line (the SVD, not the
// covariance's eigenvalues, so that a distance of 1e-9 of the spread is not lost to rounding).
template <int Dim>
Eigen::Matrix<double, Dim, 1> rms_singular_values(Eigen::Matrix<double, Eigen::Dynamic, Dim> points,
                                                  Eigen::Matrix<double, Dim, Dim>* axes) {
  points.rowwise() -= points.colwise().mean();
  Eigen::JacobiSVD<Eigen::Matrix<double, Eigen::Dynamic, Dim>> svd(points, Eigen::ComputeFullV);
  if (axes) *axes = svd.matrixV();
  return svd.singularValues() / std::sqrt(static_cast<double>(points.rows()));
}

std::string image_degeneracy(const Problem& problem) {
  const double tol = kCoincidentRel * std::max(problem.camera.width, problem.camera.height);
  const bool vector = problem.corr_type == CorrType::kVector;
  Eigen::Matrix<double, Eigen::Dynamic, 2> points(problem.corrs.size(), 2);
  for (size_t i = 0; i < problem.corrs.size(); ++i) {
    const Correspondence& c = problem.corrs[i];
    points.row(i) = vector ? Eigen::RowVector2d(c.x, c.y) : Eigen::RowVector2d(c.x + c.dx, c.y + c.dy);
  }
  const char* what = vector ? "the cells of all correspondences" : "the predicted image points";
  Eigen::Matrix2d axes;
  const Eigen::Vector2d s = rms_singular_values<2>(points, &axes);
  // Vector mode: rays from one cell all meet there, so coincident cells place every keypoint at one point.
  if (s(0) <= tol) return std::string(what) + " coincide (RMS spread " + short_number(s(0)) + " px)";
  if (s(1) > kCollinearRel * s(0)) return "";
  if (!vector)
    return std::string(what) + " lie on one line (RMS distance " + short_number(s(1)) + " px from it, " +
           short_number(s(1) / s(0)) + " of their spread)";
  // Collinear cells still locate keypoints off their line unless every direction runs along it.
  const Eigen::Vector2d along = axes.col(0);
  for (const Correspondence& c : problem.corrs)
    if (std::abs(along.x() * c.dy - along.y() * c.dx) > kCollinearRel * std::hypot(c.dx, c.dy)) return "";
  return std::string(what) + " lie on one line and every direction runs along it";
}

std::string object_degeneracy(const Problem& problem) {
  const double tol = kCoincidentRel * problem.diameter;
  Eigen::Matrix<double, Eigen::Dynamic, 3> points(problem.num_keypoints(), 3);
  for (int k = 0; k < problem.num_keypoints(); ++k) points.row(k) = problem.keypoints_obj[k].transpose();
  const Eigen::Vector3d s = rms_singular_values<3>(points, nullptr);
  if (s(0) <= tol) return "the keypoints coincide (RMS spread " + short_number(s(0)) + ")";
  if (s(1) <= kCollinearRel * s(0))
    return "the keypoints lie on one line (RMS distance " + short_number(s(1)) + " from it, " +
           short_number(s(1) / s(0)) + " of their spread)";
  return "";
}

}  // namespace

PoseValidity parse_pose_validity(const std::string& s) {
  if (s == "checked") return PoseValidity::kChecked;
  if (s == "raw") return PoseValidity::kRaw;
  throw std::invalid_argument("pose_validity must be \"checked\" or \"raw\", got \"" + s + "\"");
}

std::string to_string(PoseValidity validity) {
  return validity == PoseValidity::kChecked ? "checked" : "raw";
}

std::string degenerate_problem_reason(const Problem& problem) {
  const std::string image = image_degeneracy(problem);
  return image.empty() ? object_degeneracy(problem) : image;
}

std::string invalid_pose_reason(const Problem& problem, const Pose& pose) {
  if (!pose.R.allFinite() || !pose.t.allFinite()) return "the pose is not finite";
  const double orthogonality =
      (pose.R.transpose() * pose.R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (orthogonality > kRotationTolerance)
    return "R is not a rotation (largest |R^T R - I| entry " + short_number(orthogonality) + ")";
  if (!(pose.R.determinant() > 0))
    return "R is a reflection (det " + short_number(pose.R.determinant()) + ")";
  int behind = 0, first_behind = -1;
  double depth_max = 0;
  for (int k = 0; k < problem.num_keypoints(); ++k) {
    const double depth = pose.apply(problem.keypoints_obj[k]).z();
    if (!(depth > 0) && behind++ == 0) first_behind = k;
    depth_max = std::max(depth_max, depth);
  }
  if (behind > 0)
    return std::to_string(behind) + " of " + std::to_string(problem.num_keypoints()) +
           " keypoints at or behind the camera (keypoint " + std::to_string(first_behind) + " at depth " +
           short_number(pose.apply(problem.keypoints_obj[first_behind]).z()) + ")";
  const double size_px = std::max(problem.camera.fx, problem.camera.fy) * problem.diameter / depth_max;
  if (!(size_px >= kMinProjectedSizePx))
    return "the object would be " + short_number(size_px) + " px across at depth " + short_number(depth_max) +
           " (the rule asks for " + short_number(kMinProjectedSizePx) + " px)";
  return "";
}

}  // namespace pnpbench
