// Planar test problems for the solvers that only solve planar targets (ippe, ransac-ippe, ippe-square),
// built by hand from the paper scene's problems (synth/ has no planar preset here): the same pose, camera,
// cells, noise and outliers, with the keypoints moved onto the object's plane z = 0 and every prediction
// (x + dx, y + dy) moved by its keypoint's image displacement, so that the noise and outliers stay what
// the generator drew.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <string>
#include <vector>

#include "tests/test_problems.h"

namespace pnpbench::testing {

// Problem `p` with keypoint k moved to `to[k]` (to.size() == the number of kept keypoints; clusters of the
// keypoints beyond are dropped).
inline Problem with_keypoints(Problem p, const std::vector<Eigen::Vector3d>& to) {
  const int n = static_cast<int>(to.size());
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector2d shift = p.camera.project(p.cam_from_obj.apply(to[k])) -
                                  p.camera.project(p.cam_from_obj.apply(p.keypoints_obj[k]));
    for (int i = p.cluster_begin[k]; i < p.cluster_begin[k + 1]; ++i) {
      p.corrs[i].dx += shift.x();
      p.corrs[i].dy += shift.y();
    }
  }
  p.keypoints_obj = to;
  p.cluster_begin.resize(n + 1);
  p.corrs.resize(p.cluster_begin.back());
  p.is_outlier.resize(p.corrs.size());
  p.flat_order.clear();
  return p;
}

// The paper scene's 8 keypoints moved onto z = 0, to a regular octagon of radius sqrt(2) (the cube's
// extent in x and y): coplanar, and no three collinear (points of a circle), so that a minimal sample of
// distinct keypoints is never degenerate.
inline Problem planar_version(const Problem& p) {
  std::vector<Eigen::Vector3d> to;
  const int n = p.num_keypoints();
  for (int k = 0; k < n; ++k) {
    const double a = EIGEN_PI * (2.0 * k + 1) / n;
    to.emplace_back(std::sqrt(2.0) * std::cos(a), std::sqrt(2.0) * std::sin(a), 0.0);
  }
  return with_keypoints(p, to);
}

// A textured plane: every correspondence of `p`'s planar version its own keypoint, spread over a disc of
// radius 0.3 around its cluster's (a sunflower pattern), as many distinct coplanar points as
// correspondences. ransac-ippe needs them: OpenCV draws its hypotheses with EPnP on 5 points, which
// degenerates on coplanar points with repeats (8 keypoints, 200 candidates each: docs/solvers.md).
inline Problem planar_points_version(const Problem& p) {
  Problem q = planar_version(p);
  std::vector<Eigen::Vector3d> kps;
  std::vector<int> begin = {0};
  for (int k = 0; k < q.num_keypoints(); ++k) {
    const int m = q.cluster_size(k);
    for (int j = 0; j < m; ++j) {
      const double r = 0.3 * std::sqrt((j + 0.5) / m), a = 2.399963229728653 * j;
      const Eigen::Vector3d X = q.keypoints_obj[k] + Eigen::Vector3d(r * std::cos(a), r * std::sin(a), 0);
      const Eigen::Vector2d shift = q.camera.project(q.cam_from_obj.apply(X)) -
                                    q.camera.project(q.cam_from_obj.apply(q.keypoints_obj[k]));
      Correspondence& c = q.corrs[q.cluster_begin[k] + j];
      c.dx += shift.x();
      c.dy += shift.y();
      kps.push_back(X);
      begin.push_back(static_cast<int>(kps.size()));
    }
  }
  q.keypoints_obj = kps;
  q.cluster_begin = begin;
  return q;
}

// The first 4 keypoints of a paper-scene problem moved to the corners of a square of side 2 in OpenCV's
// IPPE_SQUARE order: (-1, 1, 0), (1, 1, 0), (1, -1, 0), (-1, -1, 0).
inline Problem square_version(const Problem& p) {
  Problem q = with_keypoints(p, {{-1, 1, 0}, {1, 1, 0}, {1, -1, 0}, {-1, -1, 0}});
  q.diameter = 2 * std::sqrt(2.0);
  return q;
}

// The solvers that refuse non-planar problems (and NAME+lm of each).
inline bool is_planar_solver(std::string name) {
  if (name.size() > 3 && name.compare(name.size() - 3, 3, "+lm") == 0) name.resize(name.size() - 3);
  return name == "ippe" || name == "ransac-ippe" || name == "ippe-square";
}

inline bool is_square_solver(std::string name) { return name.rfind("ippe-square", 0) == 0; }

// make_problem for solver `name`: the planar version for a planar solver, the square one for ippe-square,
// the textured plane for ransac-ippe.
inline Problem problem_for(const std::string& name, double noise_px, double outlier_ratio, uint64_t index = 0,
                           CorrType type = CorrType::kPoint, Preset preset = Preset::kPaper) {
  const Problem p = make_problem(noise_px, outlier_ratio, index, type, preset);
  if (is_square_solver(name)) return square_version(p);
  if (name.rfind("ransac-ippe", 0) == 0) return planar_points_version(p);
  if (is_planar_solver(name)) return planar_version(p);
  return p;
}

}  // namespace pnpbench::testing
