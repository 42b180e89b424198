// OpenCV's PnP family (solvers/opencv_family.h) and the refinement's OpenCV backends (lm_backend): the
// planar solvers refuse what they cannot solve, with the reason; bad options are refused when a solver is
// made; every robust solver is exact on noiseless problems with gross outliers and every all-correspondence
// solver on their outlier-free version; each lm_backend refines, to the accuracy measured beside its bound.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <opencv2/calib3d.hpp>
#include "experiments/metrics.h"
#include "experiments/register_all.h"

#include "solvers/magsac.h"
#include "solvers/opencv_family.h"
#include "solvers/opencv_pnp.h"
#include "solvers/registry.h"
#include "tests/accuracy_regression.h"
#include "tests/exactness.h"
#include "tests/expect_error.h"
#include "tests/planar_problems.h"

namespace pnpbench {
namespace {

using testing::make_problem;
using testing::opencv_like_problems;
using testing::params;
using testing::planar_version;
using testing::square_version;
using testing::with_keypoints;

std::unique_ptr<Solver> make(const std::string& name, const SolverParams& p = {}) {
  register_all_solvers();
  return SolverRegistry::instance().make(name, p);
}

TEST(OpenCvFamily, IppeRefusesNonCoplanarKeypoints) {
  const Problem cube = make_problem(1.0, 0.0, 0);
  for (const char* name : {"ippe", "ransac-ippe", "ippe+lm", "ransac-ippe+lm"}) {
    const Estimate e = timed_solve(*make(name), cube);
    EXPECT_FALSE(e.success) << name;
    EXPECT_EQ(e.message,
              "IPPE needs coplanar keypoints: these lie 0.5 of the diameter (RMS) from their "
              "best-fitting plane")
        << name;
    // The same keypoints sheared onto a plane are solved.
    const Estimate planar = timed_solve(*make(name), planar_version(cube));
    EXPECT_TRUE(planar.success) << name << ": " << planar.message;
  }
  // Off the plane by 1e-3 of the diameter is not coplanar; by 1e-9 it is (rounding of a planar target).
  for (double dz : {2e-3, 2e-9}) {
    std::vector<Eigen::Vector3d> kps = planar_version(cube).keypoints_obj;
    kps[0].z() += dz;
    const Estimate e = timed_solve(*make("ippe"), with_keypoints(planar_version(cube), kps));
    EXPECT_EQ(e.success, dz < 1e-6) << dz << ": " << e.message;
  }
}

TEST(OpenCvFamily, IppeSquareRefusesAnythingButASquaresCorners) {
  const Problem p = make_problem(1.0, 0.0, 0);
  const auto message = [](const Problem& q) {
    const Estimate e = timed_solve(*make("ippe-square"), q);
    EXPECT_FALSE(e.success);
    return e.message;
  };
  const std::string square =
      "IPPE_SQUARE needs the 4 corners of a square, (-s/2, s/2, 0), (s/2, s/2, 0), (s/2, -s/2, 0), (-s/2, "
      "-s/2, "
      "0) in any order";
  EXPECT_EQ(message(p), "IPPE_SQUARE needs exactly" + square.substr(std::string("IPPE_SQUARE needs").size()) +
                            ", got 8 keypoints");
  EXPECT_EQ(message(planar_version(p)), "IPPE_SQUARE needs exactly" +
                                            square.substr(std::string("IPPE_SQUARE needs").size()) +
                                            ", got 8 keypoints");
  // A rectangle, a square off the plane z = 0, a corner twice, no side.
  EXPECT_EQ(message(with_keypoints(p, {{-1, 0.5, 0}, {1, 0.5, 0}, {1, -0.5, 0}, {-1, -0.5, 0}})),
            square + ": keypoint 0 is (-1, 0.5, 0), 0.25 of the side from the nearest corner (-1, 1, 0)");
  EXPECT_EQ(message(with_keypoints(p, {{-1, 1, 1}, {1, 1, 1}, {1, -1, 1}, {-1, -1, 1}})),
            square + ": keypoint 0 is (-1, 1, 1), 0.5 of the side from the nearest corner (-1, 1, 0)");
  EXPECT_EQ(message(with_keypoints(p, {{-1, 1, 0}, {1, 1, 0}, {1, -1, 0}, {1, -1, 0}})),
            square + ": keypoints 2 and 3 are the same corner (1, -1, 0)");
  EXPECT_EQ(message(with_keypoints(p, {{0, 1, 0}, {1, 1, 0}, {1, -1, 0}, {-1, -1, 0}})),
            square + ": keypoint 0 has x = 0 (s/2 is |x| of keypoint 0)");
  // The corners in OpenCV's order, in another (2 and 3 swapped) and in the planar preset's (counterclockwise
  // from (-s/2, -s/2)): the same object, so the same pose.
  const Estimate e = timed_solve(*make("ippe-square"), square_version(p));
  ASSERT_TRUE(e.success) << e.message;
  for (const std::vector<Eigen::Vector3d>& corners :
       std::vector<std::vector<Eigen::Vector3d>>{{{-1, 1, 0}, {1, 1, 0}, {-1, -1, 0}, {1, -1, 0}},
                                                 {{-1, -1, 0}, {1, -1, 0}, {1, 1, 0}, {-1, 1, 0}}}) {
    const Problem q = with_keypoints(p, corners);
    const Estimate f = timed_solve(*make("ippe-square"), q);
    ASSERT_TRUE(f.success) << f.message;
    EXPECT_LT(pose_errors(q, f.pose()).err3d, 0.05) << corners[0].transpose();
  }
}

TEST(OpenCvFamily, BadOptionsAreRefusedWhenMade) {
  const auto error_of = [](const std::string& name, const SolverParams& p) {
    return testing::error_of<std::invalid_argument>([&] { make(name, p); });
  };
  EXPECT_EQ(error_of("ippe-square", params({{"cluster_point", "centroid"}})),
            "solver 'ippe-square': cluster_point must be mean or median");
  EXPECT_EQ(error_of("usac-default", params({{"sampler", "random"}})),
            "solver 'usac-default': sampler must be uniform, prosac, napsac or progressive-napsac");
  EXPECT_EQ(error_of("usac-accurate", params({{"score", "sum"}})),
            "solver 'usac-accurate': score must be ransac, msac, magsac or lmeds");
  EXPECT_EQ(error_of("usac-fast", params({{"lo", "graph"}})),
            "solver 'usac-fast': lo must be none, inner, inner-iter, gc or sigma");
  EXPECT_EQ(error_of("usac-parallel", params({{"parallel", "yes"}})),
            "solver 'usac-parallel': parallel must be true or false");
  EXPECT_EQ(error_of("usac-default", params({{"lo_sample_size", "3"}})),
            "solver 'usac-default': solver option 'lo_sample_size' 3 is out of range (allowed: 4 to 10000)");
  EXPECT_EQ(error_of("ransac-sqpnp", params({{"confidence", "1"}})),
            "solver 'ransac-sqpnp': confidence must lie in (0, 1)");
  EXPECT_EQ(error_of("sqpnp", params({{"iterations", "5"}})),
            "solver 'sqpnp' has no option 'iterations' (options: none)");
  EXPECT_EQ(error_of("ransac-epnp+lm", params({{"lm_backend", "gauss-newton"}})),
            "solver 'ransac-epnp+lm': lm_backend must be ceres, opencv-lm or opencv-vvs");
  EXPECT_EQ(error_of("ransac-epnp+lm", params({{"lm_backend", "opencv-lm"}, {"lm_loss", "huber"}})),
            "solver 'ransac-epnp+lm': lm_loss is the Ceres refinement's; lm_backend opencv-lm has none (its "
            "options: lm_scale_px, lm_iterations)");
  EXPECT_EQ(
      error_of("ransac-epnp+lm", params({{"lm_backend", "opencv-vvs"}, {"lm_final", "none"}})),
      "solver 'ransac-epnp+lm': lm_final is the Ceres refinement's; lm_backend opencv-vvs has none (its "
      "options: lm_scale_px, lm_iterations)");
}

// The largest err3d over a set of problems, with the failures.
struct Worst {
  double err3d = 0;
  int failures = 0;
};

Worst worst_err3d(const std::string& name, const std::vector<Problem>& problems, const SolverParams& p = {}) {
  const auto solver = make(name, p);
  Worst w;
  for (const Problem& q : problems) {
    const Estimate e = timed_solve(*solver, q);
    if (!e.success) {
      ++w.failures;
      continue;
    }
    w.err3d = std::max(w.err3d, pose_errors(q, e.pose()).err3d);
  }
  std::printf("%-28s %s largest err3d %.3g, failures %d\n", name.c_str(),
              p.values.empty() ? "" : p.values.begin()->second.c_str(), w.err3d, w.failures);
  return w;
}

std::vector<Problem> without_outliers(std::vector<Problem> problems) {
  for (Problem& p : problems)
    for (size_t i = 0; i < p.corrs.size(); ++i)
      if (p.is_outlier[i]) p.corrs[i].dx = p.corrs[i].dy = 0, p.is_outlier[i] = 0;
  return problems;
}

std::vector<Problem> planar(std::vector<Problem> problems) {
  for (Problem& p : problems) {
    std::vector<Eigen::Vector3d> kps = p.keypoints_obj;
    for (Eigen::Vector3d& X : kps) X.z() = 0;
    p = with_keypoints(p, kps);
  }
  return problems;
}

// Those of OpenCV's solvePnPRansac test problems whose every outlier is gross: moved by more than twice
// the 8 px threshold (1 in 8 of them has an outlier within 8 px, which joins the consensus and moves the
// refit: the largest err3d of all 100 is ~8e-4).
std::vector<Problem> gross_outlier_problems() {
  std::vector<Problem> out;
  for (const Problem& p : opencv_like_problems()) {
    bool gross = true;
    for (size_t i = 0; i < p.corrs.size(); ++i)
      if (p.is_outlier[i] && std::hypot(p.corrs[i].dx, p.corrs[i].dy) <= 16) gross = false;
    if (gross) out.push_back(p);
  }
  return out;
}

// Issue 26: on OpenCV's own solvePnPRansac test setup (500 points, 5 % moved by up to 100 px, all of them
// gross; its planar version for ransac-ippe) OpenCV's RANSAC solvers are exact to 1e-6 of the diameter on
// every problem and every all-correspondence solver on the outlier-free version. USAC finds the whole
// inlier set every time but its final polish stops short of exact (largest err3d of the 67 problems,
// measured at 9e50fd3: usac-* 7.93e-5, magsac 8.31e-5; medians 6.9e-7 and 1.1e-6), and its
// +lm is exact. ransac-ippe is exact on all but one (its 100 EPnP hypotheses on coplanar points found a
// consensus of 248 of 475 there, err3d 1.95e-3).
TEST(OpenCvFamily, ExactOnNoiselessProblemsWithGrossOutliers) {
  const std::vector<Problem> problems = gross_outlier_problems();
  ASSERT_EQ(problems.size(), 67u);
  for (const char* name : {"ransac-epnp", "ransac-p3p", "ransac-ap3p", "ransac-sqpnp", "ransac-iterative"}) {
    const Worst w = worst_err3d(name, problems);
    EXPECT_EQ(w.failures, 0) << name;
    EXPECT_LT(w.err3d, 1e-6) << name;
  }
  for (const std::string name : {"magsac", "usac-default", "usac-parallel", "usac-fast", "usac-accurate"}) {
    const auto solver = make(name);
    for (const Problem& p : problems) {
      const Estimate e = timed_solve(*solver, p);
      ASSERT_TRUE(e.success) << name << ": " << e.message;
      EXPECT_EQ(e.inliers, 475) << name << ": the consensus is every inlier";
    }
    const Worst w = worst_err3d(name, problems);
    // At OpenCV's USAC_MAGSAC settings magsac's polish stops shortest: its largest err3d of the 67 is
    // 1.54e-4 in clang's build (scripts/sanitize.sh), below 1.04e-4 in GCC's; usac-* 6.4e-5 in both.
    EXPECT_LT(w.err3d, 2e-4) << name;
    const Worst lm = worst_err3d(name + "+lm", problems);
    EXPECT_EQ(lm.failures, 0) << name;
    EXPECT_LT(lm.err3d, 1e-9) << name << "+lm";
  }
  const std::vector<Problem> flat = planar(problems);
  const auto ransac_ippe = make("ransac-ippe");
  std::vector<double> errs;
  for (const Problem& p : flat) {
    const Estimate e = timed_solve(*ransac_ippe, p);
    ASSERT_TRUE(e.success) << e.message;
    errs.push_back(pose_errors(p, e.pose()).err3d);
  }
  EXPECT_LE(std::count_if(errs.begin(), errs.end(), [](double v) { return v >= 1e-6; }), 1);

  const std::vector<Problem> clean = without_outliers(problems);
  for (const char* name : {"epnp-all", "iterative", "sqpnp"}) {
    const Worst w = worst_err3d(name, clean);
    EXPECT_EQ(w.failures, 0) << name;
    EXPECT_LT(w.err3d, 1e-6) << name;
  }
  const Worst ippe = worst_err3d("ippe", planar(clean));
  EXPECT_EQ(ippe.failures, 0);
  EXPECT_LT(ippe.err3d, 1e-6);
  // Not robust: the outliers move them (the exactness above is the outliers' absence, not a loose test).
  EXPECT_GT(worst_err3d("sqpnp", problems).err3d, 1e-3);
  EXPECT_GT(worst_err3d("ippe", flat).err3d, 1e-3);

  // ippe-square: the square version of noiseless scene problems (the corners' clusters, every cell exact).
  std::vector<Problem> squares;
  for (uint64_t i = 0; i < 20; ++i) squares.push_back(square_version(make_problem(0.0, 0.0, 3000 + i)));
  for (const char* point : {"mean", "median"}) {
    const Worst w = worst_err3d("ippe-square", squares, params({{"cluster_point", point}}));
    EXPECT_EQ(w.failures, 0) << point;
    EXPECT_LT(w.err3d, 1e-6) << point;
  }
}

// With random_state = problem USAC draws from the problem's seed (UsacParams::randomGeneratorState): the
// same correspondences under another seed are other draws, so at 40 % outliers some pose differs; under the
// same seed every pose is the same. By default (OpenCV's state 0) the seed changes nothing.
TEST(OpenCvFamily, UsacIsSeededByTheProblemWhenAsked) {
  for (const char* name : {"usac-default", "usac-parallel", "usac-fast", "usac-accurate", "magsac"}) {
    const auto seeded = make(name, params({{"random_state", "problem"}})), shipped = make(name);
    int differ = 0;
    for (uint64_t i = 0; i < 5; ++i) {
      const Problem p = make_problem(10.0, 0.4, 5000 + i);
      Problem q = p;
      q.seed ^= 0x9e3779b97f4a7c15ULL;
      const Estimate a = timed_solve(*seeded, p), b = timed_solve(*seeded, q), c = timed_solve(*seeded, p);
      ASSERT_TRUE(a.success && b.success && c.success) << name;
      EXPECT_EQ(a.t, c.t) << name;
      differ += a.t != b.t ? 1 : 0;
      const Estimate d = timed_solve(*shipped, p), e = timed_solve(*shipped, q);
      ASSERT_TRUE(d.success && e.success) << name;
      EXPECT_EQ(d.t, e.t) << name << ": the default state is 0 whatever the problem's seed";
    }
    EXPECT_GE(differ, 1) << name << ": another seed changed no pose";
  }
  EXPECT_EQ(testing::error_of<std::invalid_argument>([] {
              make("usac-fast", params({{"random_state", "7"}}));
            }),
            "solver 'usac-fast': random_state must be opencv or problem, got '7'");
  EXPECT_EQ(testing::error_of<std::invalid_argument>([] {
              make("magsac", params({{"random_state", "0"}}));
            }),
            "solver 'magsac': random_state must be opencv or problem, got '0'");
  EXPECT_EQ(testing::error_of<std::invalid_argument>([] {
              make("usac-accurate", params({{"neighbors", "knn"}}));
            }),
            "solver 'usac-accurate': neighbors must be grid or flann-knn, got 'knn'");
}

// Issue 37: magsac and usac-* default to what cv::solvePnPRansac runs for the matching USAC_* flag at its own
// defaults (iterationsCount 100, reprojectionError 8, confidence 0.99), as read in OpenCV 4.6's
// usac/ransac_solvers.cpp (setParameters and ModelImpl) and tabled in docs/solvers.md; pnpbench differs only
// where OpenCV's setting is not deterministic (usac-parallel's parallel search, usac-accurate's FLANN graph).
TEST(OpenCvFamily, UsacDefaultsAreOpenCvsForEachFlag) {
  const struct {
    const char* name;
    const char* lo;
    int lo_iterations, lo_sample_size;
  } presets[] = {{"usac-default", "inner", 15, 16},  // INNER_AND_ITER_LO, its iterative part cut to 0 for PnP
                 {"usac-parallel", "inner", 15, 16},
                 {"usac-fast", "inner", 5, 16},  // INNER_AND_ITER_LO, 5 iterations, iterative part cut to 0
                 {"usac-accurate", "gc", 15, 20}};  // 25 LO iterations, cut to 15 for PnP
  for (const auto& x : presets) {
    const UsacOptions o = UsacOptions::from_params(x.name, {});
    EXPECT_EQ(o.threshold_px, 8.0) << x.name;
    EXPECT_EQ(o.max_iterations, 100) << x.name;
    EXPECT_EQ(o.confidence, 0.99) << x.name;
    EXPECT_EQ(o.sampler, "uniform") << x.name;
    EXPECT_EQ(o.score, "msac") << x.name;
    EXPECT_EQ(o.lo, x.lo) << x.name;
    EXPECT_EQ(o.lo_iterations, x.lo_iterations) << x.name;
    EXPECT_EQ(o.lo_sample_size, x.lo_sample_size) << x.name;
    EXPECT_EQ(o.random_state, "opencv") << x.name;
    EXPECT_FALSE(o.parallel) << x.name << ": OpenCV's USAC_PARALLEL is parallel; pnpbench only when asked";
    EXPECT_EQ(o.neighbors, "grid") << x.name << ": OpenCV's is flann-knn; pnpbench's only when asked";
  }
  const MagsacOptions m = MagsacOptions::from_params({});
  EXPECT_EQ(m.threshold_px, 8.0);
  EXPECT_EQ(m.max_iterations, 100);
  EXPECT_EQ(m.confidence, 0.99);
  EXPECT_EQ(m.lo_iterations, 10);
  EXPECT_EQ(m.lo_sample_size, 50);
  EXPECT_EQ(m.random_state, "opencv");
}

// And the check that those settings are the flags' own: where no setting differs (no parallel search, no
// neighbourhood graph) the defaults give cv::solvePnPRansac's pose with the flag itself at its defaults.
TEST(OpenCvFamily, UsacDefaultsGiveTheFlagsOwnPoses) {
  const struct {
    const char* name;
    int flag;
  } flags[] = {{"usac-default", cv::USAC_DEFAULT}, {"usac-fast", cv::USAC_FAST}, {"magsac", cv::USAC_MAGSAC}};
  for (const auto& f : flags) {
    const auto solver = make(f.name);
    for (uint64_t i = 0; i < 8; ++i) {
      const Problem p = make_problem(5.0, i % 2 ? 0.5 : 0.1, 6000 + i);
      std::vector<cv::Point3d> obj;
      std::vector<cv::Point2d> img;
      point_pairs(p, &obj, &img);
      cv::Mat rvec, tvec;
      std::vector<int> inliers;
      ASSERT_TRUE(cv::solvePnPRansac(obj, img, camera_matrix(p.camera), cv::noArray(), rvec, tvec, false, 100,
                                     8.0f, 0.99, inliers, f.flag))
          << f.name;
      rvec.convertTo(rvec, CV_64F);
      tvec.convertTo(tvec, CV_64F);
      const Estimate opencv = estimate_from_rvec(rvec, tvec);
      const Estimate ours = timed_solve(*solver, p);
      ASSERT_TRUE(ours.success) << f.name << ": " << ours.message;
      EXPECT_LT(p.pose_distance(ours.pose(), opencv.pose()), 1e-12) << f.name << ", problem " << i;
      EXPECT_EQ(ours.inliers, static_cast<int>(inliers.size())) << f.name << ", problem " << i;
    }
  }
}

// Each lm_backend is exact where its start is, on the same problems: the consensus at the start pose holds
// only inliers, and a least-squares fit to exact inliers is exact.
TEST(LmBackend, EachBackendIsExactOnNoiselessProblemsWithGrossOutliers) {
  const std::vector<Problem> problems = gross_outlier_problems();
  for (const char* backend : {"ceres", "opencv-lm", "opencv-vvs"}) {
    const Worst w = worst_err3d("ransac-epnp+lm", problems, params({{"lm_backend", backend}}));
    EXPECT_EQ(w.failures, 0) << backend;
    EXPECT_LT(w.err3d, 1e-9) << backend;
  }
}

// ceres is the default and unchanged: naming it gives the default's poses bit for bit; the OpenCV backends
// give other poses (they run), from the same start.
TEST(LmBackend, CeresIsTheDefaultAndTheOthersRefineOtherwise) {
  const auto plain = make("ransac-epnp+lm");
  const auto ceres = make("ransac-epnp+lm", params({{"lm_backend", "ceres"}}));
  const auto lm = make("ransac-epnp+lm", params({{"lm_backend", "opencv-lm"}}));
  const auto vvs = make("ransac-epnp+lm", params({{"lm_backend", "opencv-vvs"}}));
  const auto start = make("ransac-epnp");
  for (uint64_t i = 0; i < 5; ++i) {
    const Problem p = make_problem(5.0, 0.1, 4000 + i);
    const Estimate a = timed_solve(*plain, p), b = timed_solve(*ceres, p), c = timed_solve(*lm, p),
                   d = timed_solve(*vvs, p), s = timed_solve(*start, p);
    ASSERT_TRUE(a.success && b.success && c.success && d.success && s.success);
    EXPECT_EQ(a.R, b.R);
    EXPECT_EQ(a.t, b.t);
    EXPECT_NE(a.t, c.t);
    EXPECT_NE(a.t, d.t);
    EXPECT_NE(c.t, s.t) << "opencv-lm moved the start";
    EXPECT_NE(d.t, s.t) << "opencv-vvs moved the start";
  }
}

// Accuracy of each backend from ransac-epnp's start at two levels, 40 problems each (indices 1000..1039 as
// the regression bounds): each bound at most 1.25x the value measured at 9e50fd3, beside it. OpenCV's two
// refiners reach the same least-squares minimum on the same consensus (0.5 % and 3.5 % above Ceres's).
struct BackendLevel {
  const char* backend;
  double noise_px, outlier_ratio, bound, measured;
};

class LmBackendAccuracy : public ::testing::TestWithParam<BackendLevel> {};

TEST_P(LmBackendAccuracy, Err3dMeanWithinBound) {
  const BackendLevel& b = GetParam();
  const auto solver = make("ransac-epnp+lm", params({{"lm_backend", b.backend}}));
  std::vector<SampleResult> results;
  for (int i = 0; i < testing::kQuickSamples; ++i) {
    const Problem p = make_problem(b.noise_px, b.outlier_ratio, 1000 + i);
    results.push_back(score(p, timed_solve(*solver, p), i, FailurePolicy::kExclude));
  }
  const LevelSummary s = summarize(results, FailurePolicy::kExclude);
  std::printf("measured err3d_mean %.5g: ransac-epnp+lm lm_backend=%s at sigma %g, r %g (bound %g)\n",
              s.err3d_mean, b.backend, b.noise_px, b.outlier_ratio, b.bound);
  EXPECT_EQ(s.failures, 0);
  EXPECT_LT(s.err3d_mean, b.bound) << "measured " << b.measured << " when the bound was set";
}

INSTANTIATE_TEST_SUITE_P(Backends, LmBackendAccuracy,
                         ::testing::Values(BackendLevel{"ceres", 5, 0.1, 0.00287, 0.002299},
                                           BackendLevel{"ceres", 15, 0.3, 0.00959, 0.007677},
                                           BackendLevel{"opencv-lm", 5, 0.1, 0.00289, 0.002312},
                                           BackendLevel{"opencv-lm", 15, 0.3, 0.00992, 0.007943},
                                           BackendLevel{"opencv-vvs", 5, 0.1, 0.00289, 0.002312},
                                           BackendLevel{"opencv-vvs", 15, 0.3, 0.00992, 0.007943}),
                         [](const ::testing::TestParamInfo<BackendLevel>& info) {
                           return testing::test_name(
                               std::string(info.param.backend) + "_s" +
                               std::to_string(static_cast<int>(info.param.noise_px)) + "_r" +
                               std::to_string(static_cast<int>(info.param.outlier_ratio * 100)));
                         });

}  // namespace
}  // namespace pnpbench
