// A PnP problem as pnpbench passes it between stages: camera, ground truth, keypoints and the
// correspondence clusters (one cluster of candidates per keypoint, in keypoint order).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

namespace pnpbench {

enum class CorrType { kPoint, kVector };
enum class Preset { kPaper, kReference };

std::string to_string(CorrType type);
std::string to_string(Preset preset);
// Throw std::invalid_argument with a message naming the accepted values.
CorrType parse_corr_type(const std::string& s);
Preset parse_preset(const std::string& s);

struct Camera {
  double fx = 800.0, fy = 800.0, cx = 320.0, cy = 240.0;
  int width = 640, height = 480;
  Eigen::Matrix3d K() const;
  Eigen::Vector2d project(const Eigen::Vector3d& x_cam) const;
};

// x_cam = R * x_obj + t.
struct Pose {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  Eigen::Vector3d apply(const Eigen::Vector3d& x_obj) const { return R * x_obj + t; }
};

// (x, y) is a cell in the image. Point mode: (x + dx, y + dy) is the predicted keypoint location.
// Vector mode: (dx, dy) is the unit direction from the cell towards the keypoint.
struct Correspondence {
  double x = 0, y = 0, dx = 0, dy = 0;
};

struct Problem {
  Camera camera;
  CorrType corr_type = CorrType::kPoint;
  Pose cam_from_obj;  // ground truth; meaningless when has_ground_truth is false
  bool has_ground_truth = true;
  std::vector<Eigen::Vector3d> keypoints_obj;  // n keypoints, the cluster order
  // Flat storage, cluster-major: cluster k holds corrs[cluster_begin[k] .. cluster_begin[k + 1]).
  std::vector<Correspondence> corrs;
  std::vector<int> cluster_begin;   // n + 1 offsets
  std::vector<uint8_t> is_outlier;  // per correspondence; analysis only, never read by a solver
  // Optional permutation of 0 .. corrs.size() - 1: the order in which solvers that take one flat list of
  // correspondences (RANSAC) see them. Empty: cluster-major. Repeatability sweeps shuffle it.
  std::vector<int> flat_order;
  double diameter = 2.0;
  // The name of the scene the problem was drawn from (synth/scene.h; a problems file's level record gives
  // it), empty when unknown (a hand-built problem). Analysis only: learned solvers serve a problem with a
  // network of its scene only (nets/net_format.h, NetContract).
  std::string scene;
  uint64_t seed = 0;     // derived seed of this problem, for solvers that draw random numbers
  int mask_redraws = 0;  // poses rejected because the visible mask held fewer than m cells

  int num_keypoints() const { return static_cast<int>(keypoints_obj.size()); }
  int cluster_size(int k) const { return cluster_begin[k + 1] - cluster_begin[k]; }
  const Correspondence& corr(int k, int j) const { return corrs[cluster_begin[k] + j]; }
  // Mean distance of the keypoints under two poses, over the diameter: err3d when one of them is the truth.
  double pose_distance(const Pose& a, const Pose& b) const;
  // Empty string when the problem is well formed, else a description of the first defect
  // (too few keypoints, inconsistent offsets, NaN or infinite values, ...).
  std::string validate() const;
};

// Where a pose is a rotation: |R^T R - I| and |det R - 1| within this, for a ground truth (a problems file's
// numbers are exact; a hand-made file's may be rounded) as for an estimate (solvers/pose_validity.h).
constexpr double kRotationTolerance = 1e-6;
// Empty when the problem's ground-truth pose is a rotation (to kRotationTolerance) with every keypoint in
// front of the camera, else what is wrong, naming the pose as `what` ("the pose record"): a pose that is no
// pose of a camera seeing the object would score plausible numbers against nothing.
std::string ground_truth_error(const Problem& p, const std::string& what);

}  // namespace pnpbench
