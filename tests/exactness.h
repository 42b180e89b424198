// Helpers of the exactness tests of the refinement (test_lm_refine.cc, test_hybrid.cc): a noiseless problem
// with gross outliers in the setup of OpenCV's own solvePnPRansac test, an accurate rotation error, and the
// medians of a solver's errors over a set of problems.
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "experiments/metrics.h"
#include "experiments/register_all.h"
#include "solvers/registry.h"
#include "tests/test_problems.h"

namespace pnpbench::testing {

// A pose error at double rounding: 100 ulps of 1 (err3d is relative to the diameter, rotations in radians).
constexpr double kRounding = 100 * std::numeric_limits<double>::epsilon();

// A problem after OpenCV's own solvePnPRansac test (modules/calib3d/test/test_solvepnp_ransac.cpp), as issue
// 11 states it: 500 random 3D points, each its own cluster of one exact correspondence, every 20th (5 %)
// moved by up to 100 px in x and in y. Not the protocol's (synth/ has no such preset), so drawn here with a
// portable RNG: uniforms from the top 53 bits of std::mt19937_64, a fixed seed per index.
inline Problem opencv_like_problem(uint64_t index) {
  std::mt19937_64 rng(kTestSeed + 7919 * index);
  const auto uniform = [&rng](double lo, double hi) { return lo + (hi - lo) * ((rng() >> 11) * 0x1.0p-53); };
  Problem p;
  // Shoemake's uniform rotation; a translation that keeps the box [-1, 1]^3 in front of the camera.
  const double u1 = uniform(0, 1), u2 = uniform(0, 2 * EIGEN_PI), u3 = uniform(0, 2 * EIGEN_PI);
  const Eigen::Quaterniond q(std::sqrt(u1) * std::cos(u3), std::sqrt(1 - u1) * std::sin(u2),
                             std::sqrt(1 - u1) * std::cos(u2), std::sqrt(u1) * std::sin(u3));
  p.cam_from_obj.R = q.normalized().toRotationMatrix();
  p.cam_from_obj.t = Eigen::Vector3d(uniform(-1, 1), uniform(-1, 1), uniform(5, 10));
  p.diameter = 2 * std::sqrt(3.0);
  p.seed = index;
  p.cluster_begin.push_back(0);
  for (int i = 0; i < 500; ++i) {
    const Eigen::Vector3d X(uniform(-1, 1), uniform(-1, 1), uniform(-1, 1));
    const Eigen::Vector2d uv = p.camera.project(p.cam_from_obj.apply(X));
    Correspondence c;
    c.x = uv.x();
    c.y = uv.y();
    const bool outlier = i % 20 == 0;
    if (outlier) {
      c.dx = uniform(-100, 100);
      c.dy = uniform(-100, 100);
    }
    p.keypoints_obj.push_back(X);
    p.corrs.push_back(c);
    p.is_outlier.push_back(outlier);
    p.cluster_begin.push_back(static_cast<int>(p.corrs.size()));
  }
  return p;
}

// The rotation error in radians, accurate near zero (acos of the trace, as in metrics.cc, cannot resolve
// angles below about 2e-8 rad in double).
inline double rotation_error_rad(const Eigen::Matrix3d& truth, const Eigen::Matrix3d& estimate) {
  const Eigen::Quaterniond q(estimate * truth.transpose());
  return 2 * std::atan2(q.vec().norm(), std::abs(q.w()));
}

// The medians over a set of problems of a solver's rotation error (rad) and err3d, and its failures.
struct Medians {
  double rot_rad = 0, err3d = 0;
  int failures = 0;
};

// Solves every problem with solver `name` and prints the medians on one line.
inline Medians solve_all(const std::string& name, const SolverParams& params,
                         const std::vector<Problem>& problems) {
  register_all_solvers();
  const auto solver = SolverRegistry::instance().make(name, params);
  std::vector<double> rot, err3d;
  Medians m;
  for (const Problem& p : problems) {
    const Estimate e = timed_solve(*solver, p);
    if (!e.success) {
      ++m.failures;
      continue;
    }
    rot.push_back(rotation_error_rad(p.cam_from_obj.R, e.R));
    err3d.push_back(pose_errors(p, e.pose()).err3d);
  }
  m.rot_rad = quantile(rot, 0.5);
  m.err3d = quantile(err3d, 0.5);
  std::printf("%-40s median rotation error %.3g rad, median err3d %.3g, failures %d\n",
              (name + (params.values.empty()
                           ? ""
                           : " (" + params.values.begin()->first + "=" + params.values.begin()->second + ")"))
                  .c_str(),
              m.rot_rad, m.err3d, m.failures);
  return m;
}

inline SolverParams params(std::initializer_list<std::pair<const std::string, std::string>> kv) {
  return {kv};
}

inline std::vector<Problem> opencv_like_problems() {
  std::vector<Problem> problems;
  for (uint64_t i = 0; i < 100; ++i) problems.push_back(opencv_like_problem(i));
  return problems;
}

}  // namespace pnpbench::testing
