// The property suite every registered solver must pass (STYLE.md): it recovers the pose on noiseless inlier
// data, returns a proper rotation, reports failure instead of a made-up pose, and is deterministic.
#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <new>
#include <random>
#include <set>

#include "experiments/metrics.h"
#include "experiments/register_all.h"
#include "solvers/lm_refine.h"
#include "solvers/opencv_pnp.h"
#include "solvers/ransac_epnp_tuned.h"
#include "solvers/registry.h"
#include "synth/generator.h"
#include "synth/rng.h"
#include "tests/accuracy_regression.h"
#include "tests/expect_error.h"
#include "tests/planar_problems.h"
#include "tests/registered_solvers.h"
#include "tests/test_problems.h"

namespace pnpbench {
namespace {

using testing::make_problem;
using testing::problem_for;

// Every registered solver (that ships its weights), and NAME+lm for each that takes point correspondences.
std::vector<std::string> registered_names() {
  register_all_solvers();
  std::vector<std::string> names = testing::makeable_solver_names();
  const size_t base_count = names.size();
  for (size_t i = 0; i < base_count; ++i) {
    try {
      if (testing::takes_points(names[i])) names.push_back(names[i] + "+lm");
    } catch (const std::exception&) {
      // The base solver's own tests report why it cannot be made.
    }
  }
  return names;
}

// The largest err3d a solver may show on noiseless inlier data: its entry's bound, and for a classical
// NAME+lm the refinement's own, 1e-6 (a least-squares fit to exact inliers is exact; measured ~1e-10). A
// learned base's +lm keeps the base's bound (its start may lie outside the refinement's basin).
double noiseless_bound(const std::string& name) {
  const SolverInfo& info = SolverRegistry::instance().info(name);
  return is_lm_name(name) && !info.learned ? 1e-6 : info.noiseless_err3d_bound;
}

// The planar solvers (ippe, ransac-ippe, ippe-square) see the planar (square) versions of the same problems
// (tests/planar_problems.h); their refusals of the others are tested in test_opencv_family.cc.
class SolverProperties : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    register_all_solvers();
    solver_ = SolverRegistry::instance().make(GetParam());
    for (CorrType t : {CorrType::kPoint, CorrType::kVector})
      if (solver_->accepts(t)) types_.push_back(t);
  }
  std::unique_ptr<Solver> solver_;
  std::vector<CorrType> types_;
};

TEST_P(SolverProperties, AcceptsSomeCorrespondenceTypeAndKnowsItsName) {
  EXPECT_FALSE(types_.empty());
  EXPECT_EQ(solver_->name(), GetParam());
}

// The suites' shortcut (tests/registered_solvers.h, takes_points) says what the made solver says.
TEST_P(SolverProperties, TakesPointsAgreesWithAccepts) {
  if (is_lm_name(GetParam())) GTEST_SKIP() << "NAME+lm is listed from NAME";
  EXPECT_EQ(testing::takes_points(GetParam()), solver_->accepts(CorrType::kPoint)) << GetParam();
}

TEST_P(SolverProperties, RecoversThePoseOnNoiselessInlierData) {
  const double bound = noiseless_bound(GetParam());
  for (CorrType type : types_) {
    for (uint64_t i = 0; i < 10; ++i) {
      const Problem p = problem_for(GetParam(), 0.0, 0.0, i, type);
      const Estimate e = timed_solve(*solver_, p);
      ASSERT_TRUE(e.success) << to_string(type) << " problem " << i << ": " << e.message;
      EXPECT_LT(pose_errors(p, e.pose()).err3d, bound) << to_string(type) << " problem " << i;
    }
  }
}

// At 8 px and 20 % outliers every solve that succeeds returns a rotation; most succeed (a solver that
// always failed passed this test once).
TEST_P(SolverProperties, ReturnsAProperRotation) {
  for (CorrType type : types_) {
    int successes = 0;
    for (uint64_t i = 0; i < 10; ++i) {
      const Estimate e = timed_solve(*solver_, problem_for(GetParam(), 8.0, 0.2, i, type));
      if (!e.success) continue;
      ++successes;
      EXPECT_LT((e.R.transpose() * e.R - Eigen::Matrix3d::Identity()).norm(), 1e-6);
      EXPECT_NEAR(e.R.determinant(), 1.0, 1e-6);
      EXPECT_TRUE(e.t.allFinite());
    }
    EXPECT_GE(successes, 9) << to_string(type) << ": of 10 problems at 8 px, 20 % outliers";
  }
}

TEST_P(SolverProperties, ReportsFailureInsteadOfAMadeUpPose) {
  for (CorrType type : types_) {
    Problem p = problem_for(GetParam(), 1.0, 0.1, 0, type);
    p.corrs[123].dy = std::numeric_limits<double>::quiet_NaN();
    Estimate e = timed_solve(*solver_, p);
    EXPECT_FALSE(e.success);
    EXPECT_NE(e.message.find("NaN"), std::string::npos) << e.message;

    Problem q = problem_for(GetParam(), 1.0, 0.1, 0, type);
    q.keypoints_obj.resize(3);
    q.cluster_begin.resize(4);
    q.corrs.resize(q.cluster_begin.back());
    q.is_outlier.resize(q.corrs.size());
    e = timed_solve(*solver_, q);
    EXPECT_FALSE(e.success);
    EXPECT_NE(e.message.find("at least 4 keypoints"), std::string::npos) << e.message;

    // The batched path gives the same guarantee, for the same reasons.
    const std::vector<Estimate> batch = solver_->solve_batch({&p, &q}, 2);
    ASSERT_EQ(batch.size(), 2u);
    EXPECT_FALSE(batch[0].success);
    EXPECT_NE(batch[0].message.find("NaN"), std::string::npos) << batch[0].message;
    EXPECT_FALSE(batch[1].success);
    EXPECT_EQ(batch[1].message, e.message);
  }
}

// Two solves of one problem are equal, and equal to its solve in a batch, bit for bit, for every solver: a
// network's pose does not depend on the batch it came in (nets/pose_net.h, infer). Most of the problems are
// solved, so that the comparison compares poses.
TEST_P(SolverProperties, IsDeterministicAndBatchEqualsSingle) {
  for (CorrType type : types_) {
    std::vector<Problem> problems;
    for (uint64_t i = 0; i < 6; ++i) problems.push_back(problem_for(GetParam(), 6.0, 0.3, i, type));
    std::vector<const Problem*> ptrs;
    for (const Problem& p : problems) ptrs.push_back(&p);
    const std::vector<Estimate> batch = solver_->solve_batch(ptrs, 2);
    ASSERT_EQ(batch.size(), problems.size());
    int successes = 0;
    std::string failure;
    for (size_t i = 0; i < problems.size(); ++i) {
      const Estimate a = timed_solve(*solver_, problems[i]), b = timed_solve(*solver_, problems[i]);
      ASSERT_EQ(a.success, b.success);
      ASSERT_EQ(a.success, batch[i].success);
      EXPECT_EQ(a.message, b.message);
      EXPECT_EQ(a.message, batch[i].message);
      if (!a.success) failure = a.message;
      if (!a.success) continue;
      ++successes;
      EXPECT_EQ(a.R, b.R);
      EXPECT_EQ(a.t, b.t);
      EXPECT_EQ(a.inliers, batch[i].inliers);
      EXPECT_EQ(a.R, batch[i].R) << "problem " << i;
      EXPECT_EQ(a.t, batch[i].t) << "problem " << i;
    }
    // SOLVEPNP_ITERATIVE on every correspondence is not robust: at 30 % outliers its LM from the DLT start
    // lands behind the camera on 2 of these 6 (an invalid pose, so a failure).
    const bool iterative = GetParam() == "iterative" || GetParam() == "iterative+lm";
    EXPECT_GE(successes, iterative ? 4 : 5)
        << to_string(type) << ": of 6 problems at 6 px, 30 % outliers (a failure: " << failure << ")";
  }
}

// The validity rule (docs/reference.md, "Pose validity"): on ordinary levels (0 to 10 px, no outliers) no
// solver's pose breaks it, so that those numbers are the same under raw and checked (a pose the rule accepts
// is never changed: tests/test_validity.cc) and unchanged by the rule.
TEST_P(SolverProperties, NoPoseIsInvalidOnOrdinaryLevels) {
  for (CorrType type : types_) {
    std::vector<Problem> problems;
    for (double noise : {0.0, 2.0, 5.0, 10.0})
      for (uint64_t i = 0; i < 10; ++i) problems.push_back(problem_for(GetParam(), noise, 0.0, i, type));
    std::vector<const Problem*> ptrs;
    for (const Problem& p : problems) ptrs.push_back(&p);
    const std::vector<Estimate> est = solver_->solve_batch(ptrs, 2, PoseValidity::kChecked);
    int successes = 0;
    for (size_t i = 0; i < problems.size(); ++i) {
      EXPECT_FALSE(est[i].invalid) << to_string(type) << " problem " << i << ": " << est[i].message;
      successes += est[i].success ? 1 : 0;
    }
    EXPECT_GE(successes, 36) << to_string(type) << ": most of 40 ordinary problems are solved";
  }
}

// A problem whose correspondences are all one point determines no pose: every solver fails on it, with
// the reason, in the single and in the batched path, and the problems beside it in a batch are unaffected.
TEST_P(SolverProperties, ADegenerateProblemIsAFailure) {
  for (CorrType type : types_) {
    Problem degenerate = problem_for(GetParam(), 1.0, 0.0, 3, type);
    for (Correspondence& c : degenerate.corrs) c = degenerate.corrs.front();
    const Problem ordinary = problem_for(GetParam(), 1.0, 0.0, 4, type);
    const Estimate e = timed_solve(*solver_, degenerate);
    EXPECT_FALSE(e.success);
    EXPECT_EQ(e.message.rfind("degenerate problem: ", 0), 0u) << e.message;
    const std::vector<Estimate> batch = solver_->solve_batch({&ordinary, &degenerate, &ordinary}, 2);
    ASSERT_EQ(batch.size(), 3u);
    EXPECT_EQ(batch[1].message, e.message);
    const Estimate alone = timed_solve(*solver_, ordinary);
    ASSERT_TRUE(alone.success) << alone.message;
    for (size_t i : {0, 2}) {
      ASSERT_TRUE(batch[i].success) << batch[i].message;
      if (SolverRegistry::instance().info(GetParam()).learned) {
        EXPECT_LT((batch[i].t - alone.t).norm(), 1e-5);
      } else {
        EXPECT_EQ(batch[i].R, alone.R);
        EXPECT_EQ(batch[i].t, alone.t);
      }
    }
  }
}

INSTANTIATE_TEST_SUITE_P(AllRegistered, SolverProperties, ::testing::ValuesIn(registered_names()),
                         [](const ::testing::TestParamInfo<std::string>& info) {
                           return testing::test_name(info.param);
                         });

TEST(Registry, RejectsUnknownSolversAndOptions) {
  register_all_solvers();
  try {
    SolverRegistry::instance().make("no-such-solver");
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("unknown solver 'no-such-solver'"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("ransac-epnp"), std::string::npos) << "lists the known solvers";
  }
  auto make_error = [](const std::string& key, const std::string& value) {
    SolverParams p;
    p.values[key] = value;
    return testing::error_of<std::invalid_argument>(
        [&] { SolverRegistry::instance().make("ransac-epnp", p); });
  };
  EXPECT_EQ(
      make_error("iteratons", "5"),
      "solver 'ransac-epnp' has no option 'iteratons' (options: max_iterations, confidence, threshold_px, "
      "iterations, reprojection_px)");
  EXPECT_EQ(make_error("iterations", "many"),
            "solver 'ransac-epnp': solver option 'iterations' 'many' is not an integer");
  EXPECT_EQ(make_error("iterations", "0"),
            "solver 'ransac-epnp': solver option 'iterations' 0 is out of range (allowed: 1 to 1000000)");
}

// Issue 12: an option that would take absurd memory or time (pvnet-voting hypotheses = 2000000000 failed
// every problem with "std::bad_alloc") is refused when the solver is made, naming solver, key and range.
TEST(Registry, EveryNumericOptionHasARangeCheckedWhenMade) {
  register_all_solvers();
  const SolverRegistry& registry = SolverRegistry::instance();
  auto error_of = [&](const std::string& solver, const std::string& key, const std::string& value) {
    SolverParams p;
    p.values[key] = value;
    try {
      registry.make(solver, p);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(
      error_of("pvnet-voting", "hypotheses", "2000000000"),
      "solver 'pvnet-voting': solver option 'hypotheses' 2000000000 is out of range (allowed: 1 to 100000)");
  EXPECT_EQ(error_of("ransac-epnp+lm", "lm_iterations", "1e9"),
            "solver 'ransac-epnp+lm': solver option 'lm_iterations' '1e9' is not an integer");
  // Every numeric key of every solver: 2 * 10^9 is beyond each range (the string-valued keys say why not
  // otherwise). hybrid-lm passes its net_KEY and ransac_KEY to its bases, which check them (below).
  const std::set<std::string> text_keys = {
      "refine",  "start", "lm_loss", "lm_final", "lm_backend",   "weights",   "precision",
      "sampler", "score", "lo",      "parallel", "random_state", "neighbors", "cluster_point"};
  int checked = 0;
  for (const SolverInfo& info : registry.list()) {
    const std::string& solver = info.name;
    if (solver == "hybrid-lm") continue;
    for (const std::string& key : info.option_keys) {
      if (text_keys.count(key)) continue;
      // hybrid-lm's net_solver / ransac_solver name solvers, and its net_KEY / ransac_KEY options are its
      // bases' keys, checked above under their own solver's name.
      if (key.rfind("net_", 0) == 0 || key.rfind("ransac_", 0) == 0) continue;
      const std::string e = error_of(solver, key, "2000000000");
      EXPECT_EQ(e.rfind("solver '" + solver + "': solver option '" + key +
                            "' 2000000000 is out of range (allowed: ",
                        0),
                0u)
          << e;
      ++checked;
    }
  }
  for (const std::string& key : LmRefineOptions::keys()) {
    if (text_keys.count(key)) continue;
    EXPECT_NE(error_of("epnp-all+lm", key, "2000000000").find("is out of range"), std::string::npos) << key;
    ++checked;
  }
  EXPECT_GE(checked, 20);
  if (registry.contains("hybrid-lm")) {
    EXPECT_NE(error_of("hybrid-lm", "ransac_iterations", "2000000000")
                  .find("solver option 'iterations' 2000000000 is out of range (allowed: 1 to 1000000)"),
              std::string::npos);
  }
}

// A per-problem failure never reads "std::bad_alloc".
TEST(TimedSolve, OutOfMemoryIsSaidInWords) {
  class Hungry final : public Solver {
   public:
    std::string name() const override { return "hungry"; }
    bool accepts(CorrType) const override { return true; }
    Estimate solve(const Problem&) const override { throw std::bad_alloc(); }
  };
  const Estimate e = timed_solve(Hungry(), testing::make_problem(0, 0));
  EXPECT_FALSE(e.success);
  EXPECT_EQ(e.message, "out of memory while solving this problem");
  EXPECT_EQ(failure_message(std::bad_alloc()), "out of memory while solving this problem");
  EXPECT_EQ(failure_message(std::runtime_error("why")), "why");
}

// Accuracy regression bounds (tests/accuracy_regression.h), for every classical solver and its +lm at
// (0, 0), (5 px, 10 %) and (15 px, 30 %) at least (epnp-all, not robust, without outliers): each bound at
// most 1.25x the value measured, written beside it with its commit; values at rounding (+lm, epnp-all at
// sigma 0, measured ~1e-15) are bounded at 1e-9. ransac-epnp-tuned is tuned per level first, as a sweep
// does (on kTuningSamples problems, too few for its rule to leave OpenCV's default pair: these are the
// default's numbers, TunedRansacSlow below tests the tuning); ransac-epnp-tuned+lm is not tuned, as in a
// sweep.
using testing::Regression;

class AccuracyRegression : public ::testing::TestWithParam<Regression> {};

TEST_P(AccuracyRegression, Err3dMeanWithinBound) { testing::expect_err3d_mean_within_bound(GetParam()); }

// The paper's baselines and the strong classical solvers, 200 problems each.
INSTANTIATE_TEST_SUITE_P(
    Baselines, AccuracyRegression,
    ::testing::Values(Regression{"ransac-epnp", 0, 0, 7.61e-08, 6.09e-08},  // measured 6.089e-08 at 7d94af0
                      Regression{"ransac-p3p", 0, 0, 7.61e-08, 6.09e-08},   // measured 6.089e-08 at 7d94af0
                      Regression{"ransac-epnp", 5, 0.1, 0.0141, 0.0113},    // measured 0.01133 at 7d94af0
                      Regression{"ransac-p3p", 5, 0.1, 0.0204, 0.0163},     // measured 0.01635 at 7d94af0
                      Regression{"ransac-epnp", 15, 0.1, 0.0748, 0.0599},   // measured 0.05992 at 7d94af0
                      Regression{"ransac-p3p", 15, 0.1, 0.103, 0.0824},     // measured 0.08242 at 7d94af0
                      Regression{"ransac-epnp", 5, 0.3, 0.018, 0.0144},     // measured 0.01445 at 7d94af0
                      Regression{"magsac", 5, 0.1, 0.0126, 0.0101},         // measured 0.01012 at 98d873a
                      Regression{"opengv-p3p", 5, 0.1, 0.0203, 0.0163},     // measured 0.01631 at 7d94af0
                      Regression{"ransac-epnp+lm", 5, 0.1, 0.00259, 0.00208},  // measured 0.002079 at 7d94af0
                      Regression{"ransac-epnp+lm", 15, 0.3, 0.00967, 0.00774},  // measured 0.00774 at 7d94af0
                      Regression{"ransac-p3p", 5, 0.3, 0.0226, 0.0181}          // measured 0.01815 at 7d94af0
                      ),
    testing::regression_test_name);

// Issue 15: every solver at every level above, 40 problems each (about a second).
INSTANTIATE_TEST_SUITE_P(
    EverySolver, AccuracyRegression,
    ::testing::Values(Regression{"ransac-epnp", 15, 0.3, 0.0871, 0.0698, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.06975 at 7d94af0
                      Regression{"ransac-p3p", 15, 0.3, 0.129, 0.103, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.1033 at 7d94af0
                      Regression{"magsac", 0, 0, 6.73e-06, 5.39e-06, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 5.385e-06 at 98d873a
                      Regression{"magsac", 15, 0.3, 0.0814, 0.0651, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.06515 at 98d873a
                      Regression{"opengv-p3p", 0, 0, 2.44e-08, 1.96e-08, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 1.959e-08 at 7d94af0
                      Regression{"opengv-p3p", 15, 0.3, 0.0649, 0.052, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.05197 at 7d94af0
                      Regression{"ransac-epnp-tuned", 0, 0, 6.81e-08, 5.45e-08, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 5.453e-08 at 7d94af0
                      Regression{"ransac-epnp-tuned", 5, 0.1, 0.0165, 0.0132, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.01317 (issue 37)
                      Regression{"ransac-epnp-tuned", 15, 0.3, 0.0872, 0.0698, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.06975 (issue 37)
                      Regression{"ransac-epnp+lm", 0, 0, 1e-09, 1.06e-15, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 1.063e-15 at 7d94af0
                      Regression{"ransac-p3p+lm", 0, 0, 1e-09, 1.06e-15, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 1.063e-15 at 7d94af0
                      Regression{"ransac-p3p+lm", 5, 0.1, 0.00287, 0.0023, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.002299 at 7d94af0
                      Regression{"ransac-p3p+lm", 15, 0.3, 0.00958, 0.00767, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.007672 at 7d94af0
                      Regression{"magsac+lm", 0, 0, 1e-09, 7.33e-16, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 7.326e-16 at 7d94af0
                      Regression{"magsac+lm", 5, 0.1, 0.00288, 0.0023, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.002304 at 7d94af0
                      Regression{"magsac+lm", 15, 0.3, 0.00958, 0.00767, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.007668 at 7d94af0
                      Regression{"ransac-epnp-tuned+lm", 0, 0, 1e-09, 1.06e-15, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 1.063e-15 at 7d94af0
                      Regression{"ransac-epnp-tuned+lm", 5, 0.1, 0.00287, 0.0023, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.002299 at 7d94af0
                      Regression{"ransac-epnp-tuned+lm", 15, 0.3, 0.00959, 0.00768, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.007677 at 7d94af0
                      Regression{"opengv-p3p+lm", 0, 0, 1e-09, 1.09e-15, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 1.085e-15 at 7d94af0
                      Regression{"opengv-p3p+lm", 5, 0.1, 0.00287, 0.0023, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.002303 at 7d94af0
                      Regression{"opengv-p3p+lm", 15, 0.3, 0.00958, 0.00767, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.00767 at 7d94af0
                      Regression{"epnp-all", 0, 0, 1e-09, 9.39e-14, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 9.387e-14 at 7d94af0
                      Regression{"epnp-all", 5, 0, 0.00255, 0.00204, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.002044 at 7d94af0
                      Regression{"epnp-all", 15, 0, 0.00817, 0.00654, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.006541 at 7d94af0
                      Regression{"epnp-all+lm", 0, 0, 1e-09, 6.44e-16, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 6.443e-16 at 7d94af0
                      Regression{"epnp-all+lm", 5, 0, 0.00274, 0.0022, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.002199 at 7d94af0
                      Regression{"epnp-all+lm", 15, 0, 0.00844, 0.00675, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.006755 at 7d94af0
                      Regression{"epnp-all+lm", 5, 0.1, 0.00287, 0.0023, CorrType::kPoint,
                                 testing::kQuickSamples}  // measured 0.002302 at 7d94af0
                      ),
    testing::regression_test_name);

// Issue 26: OpenCV's PnP family and its +lm, 40 problems each, at (0, 0), (5 px, 10 %) and (15 px, 30 %) for
// the robust solvers (ransac-ippe at (15 px, 10 %): at 30 % it fails 1 of the 40) and (0, 0), (5 px, 0),
// (15 px, 0) for the all-correspondence ones (their +lm also at (5 px, 10 %), but iterative+lm, whose base
// fails 1 of those 40); each bound at most 1.25x the value measured (1e-9 at rounding). The planar solvers
// run on the planar versions of the same problems (tests/planar_problems.h).
INSTANTIATE_TEST_SUITE_P(
    Family, AccuracyRegression,
    ::testing::Values(Regression{"ransac-ap3p", 0, 0, 6.81e-08, 5.45e-08, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 5.453e-08 at 9e50fd3
                      Regression{"ransac-ap3p", 5, 0.1, 0.0204, 0.0164, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.01639 at 9e50fd3
                      Regression{"ransac-ap3p", 15, 0.3, 0.133, 0.107, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.1069 at 9e50fd3
                      Regression{"ransac-ap3p+lm", 0, 0, 1e-09, 1.06e-15, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 1.063e-15 at 9e50fd3
                      Regression{"ransac-ap3p+lm", 5, 0.1, 0.00288, 0.0023, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.002305 at 9e50fd3
                      Regression{"ransac-ap3p+lm", 15, 0.3, 0.00959, 0.00767, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.007672 at 9e50fd3
                      Regression{"ransac-sqpnp", 0, 0, 1.3e-07, 1.05e-07, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 1.046e-07 at 9e50fd3
                      Regression{"ransac-sqpnp", 5, 0.1, 0.0169, 0.0136, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.01358 at 9e50fd3
                      Regression{"ransac-sqpnp", 15, 0.3, 0.0877, 0.0702, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.07019 at 9e50fd3
                      Regression{"ransac-sqpnp+lm", 0, 0, 1e-09, 1.16e-15, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 1.158e-15 at 9e50fd3
                      Regression{"ransac-sqpnp+lm", 5, 0.1, 0.00287, 0.0023, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.002299 at 9e50fd3
                      Regression{"ransac-sqpnp+lm", 15, 0.3, 0.00961, 0.00769, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.007689 at 9e50fd3
                      Regression{"ransac-iterative", 0, 0, 5.31e-08, 4.25e-08, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 4.248e-08 at 9e50fd3
                      Regression{"ransac-iterative", 5, 0.1, 0.0162, 0.013, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.01302 at 9e50fd3
                      Regression{"ransac-iterative", 15, 0.3, 0.0879, 0.0703, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.07032 at 9e50fd3
                      Regression{"ransac-iterative+lm", 0, 0, 1e-09, 1.17e-15, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 1.171e-15 at 9e50fd3
                      Regression{"ransac-iterative+lm", 5, 0.1, 0.00287, 0.0023, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.002299 at 9e50fd3
                      Regression{"ransac-iterative+lm", 15, 0.3, 0.00959, 0.00768, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.007677 at 9e50fd3
                      Regression{"ransac-ippe", 0, 0, 4.33e-08, 3.46e-08, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 3.464e-08 at 9e50fd3
                      Regression{"ransac-ippe", 5, 0.1, 0.292, 0.234, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.2343 at 9e50fd3
                      Regression{"ransac-ippe", 15, 0.1, 0.48, 0.385, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.3847 at 9e50fd3
                      Regression{"ransac-ippe+lm", 0, 0, 1e-09, 7.45e-16, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 7.455e-16 at 9e50fd3
                      Regression{"ransac-ippe+lm", 5, 0.1, 0.187, 0.15, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.1503 at 9e50fd3
                      Regression{"ransac-ippe+lm", 15, 0.1, 0.293, 0.235, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.2345 at 9e50fd3
                      Regression{"usac-default", 0, 0, 6.73e-06, 5.39e-06, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 5.385e-06 at 98d873a
                      Regression{"usac-default", 5, 0.1, 0.015, 0.012, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.01199 at 98d873a
                      Regression{"usac-default", 15, 0.3, 0.0971, 0.0777, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.07766 at 98d873a
                      Regression{"usac-default+lm", 0, 0, 1e-09, 7.33e-16, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 7.326e-16 at 9e50fd3
                      Regression{"usac-default+lm", 5, 0.1, 0.00288, 0.00231, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.002306 at 9e50fd3
                      Regression{"usac-default+lm", 15, 0.3, 0.00959, 0.00767, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.007672 at 9e50fd3
                      Regression{"usac-parallel", 0, 0, 6.73e-06, 5.39e-06, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 5.385e-06 at 98d873a
                      Regression{"usac-parallel", 5, 0.1, 0.015, 0.012, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.01199 at 98d873a
                      Regression{"usac-parallel", 15, 0.3, 0.0971, 0.0777, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.07766 at 98d873a
                      Regression{"usac-parallel+lm", 0, 0, 1e-09, 7.33e-16, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 7.326e-16 at 9e50fd3
                      Regression{"usac-parallel+lm", 5, 0.1, 0.00288, 0.00231, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.002306 at 9e50fd3
                      Regression{"usac-parallel+lm", 15, 0.3, 0.00959, 0.00767, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.007672 at 9e50fd3
                      Regression{"usac-fast", 0, 0, 6.73e-06, 5.39e-06, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 5.385e-06 at 98d873a
                      Regression{"usac-fast", 5, 0.1, 0.015, 0.012, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.01199 at 98d873a
                      Regression{"usac-fast", 15, 0.3, 0.0971, 0.0777, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.07766 at 98d873a
                      Regression{"usac-fast+lm", 0, 0, 1e-09, 7.33e-16, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 7.326e-16 at 9e50fd3
                      Regression{"usac-fast+lm", 5, 0.1, 0.00288, 0.00231, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.002306 at 9e50fd3
                      Regression{"usac-fast+lm", 15, 0.3, 0.00959, 0.00767, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.007672 at 9e50fd3
                      Regression{"usac-accurate", 0, 0, 6.73e-06, 5.39e-06, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 5.385e-06 at 98d873a
                      Regression{"usac-accurate", 5, 0.1, 0.015, 0.012, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.01199 at 98d873a
                      Regression{"usac-accurate", 15, 0.3, 0.0971, 0.0777, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.07766 at 98d873a
                      Regression{"usac-accurate+lm", 0, 0, 1e-09, 7.33e-16, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 7.326e-16 at 9e50fd3
                      Regression{"usac-accurate+lm", 5, 0.1, 0.00288, 0.00231, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.002306 at 9e50fd3
                      Regression{"usac-accurate+lm", 15, 0.3, 0.00958, 0.00767, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.007668 at 9e50fd3
                      Regression{"iterative", 0, 0, 1e-09, 1.03e-15, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 1.032e-15 at 9e50fd3
                      Regression{"iterative", 5, 0, 0.00268, 0.00215, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.002149 at 9e50fd3
                      Regression{"iterative", 15, 0, 0.00806, 0.00645, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.006448 at 9e50fd3
                      Regression{"iterative+lm", 0, 0, 1e-09, 5.7e-16, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 5.704e-16 at 9e50fd3
                      Regression{"iterative+lm", 5, 0, 0.00274, 0.0022, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.002196 at 9e50fd3
                      Regression{"iterative+lm", 15, 0, 0.00842, 0.00674, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.006737 at 9e50fd3
                      Regression{"sqpnp", 0, 0, 1e-09, 8.6e-13, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 8.604e-13 at 9e50fd3
                      Regression{"sqpnp", 5, 0, 0.006, 0.0048, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.004803 at 9e50fd3
                      Regression{"sqpnp", 15, 0, 0.0495, 0.0396, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.03963 at 9e50fd3
                      Regression{"sqpnp+lm", 0, 0, 1e-09, 7.41e-16, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 7.412e-16 at 9e50fd3
                      Regression{"sqpnp+lm", 5, 0, 0.00275, 0.0022, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.0022 at 9e50fd3
                      Regression{"sqpnp+lm", 15, 0, 0.00836, 0.00669, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.006688 at 9e50fd3
                      Regression{"sqpnp+lm", 5, 0.1, 0.00288, 0.00231, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.002309 at 9e50fd3
                      Regression{"ippe", 0, 0, 1e-09, 2.18e-13, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 2.178e-13 at 9e50fd3
                      Regression{"ippe", 5, 0, 0.0086, 0.00689, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.006887 at 9e50fd3
                      Regression{"ippe", 15, 0, 0.076, 0.0608, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.06081 at 9e50fd3
                      Regression{"ippe+lm", 0, 0, 1e-09, 7.21e-16, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 7.213e-16 at 9e50fd3
                      Regression{"ippe+lm", 5, 0, 0.00316, 0.00253, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.002532 at 9e50fd3
                      Regression{"ippe+lm", 15, 0, 0.00955, 0.00764, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.00764 at 9e50fd3
                      Regression{"ippe+lm", 5, 0.1, 0.0482, 0.0386, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.03862 at 9e50fd3
                      Regression{"ippe-square", 0, 0, 1e-09, 5.53e-15, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 5.532e-15 at 9e50fd3
                      Regression{"ippe-square", 5, 0, 0.00487, 0.0039, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.003897 at 9e50fd3
                      Regression{"ippe-square", 15, 0, 0.0145, 0.0116, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.01162 at 9e50fd3
                      Regression{"ippe-square+lm", 0, 0, 1e-09, 5.43e-16, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 5.431e-16 at 9e50fd3
                      Regression{"ippe-square+lm", 5, 0, 0.00344, 0.00276, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.002759 at 9e50fd3
                      Regression{"ippe-square+lm", 15, 0, 0.0103, 0.00831, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.008313 at 9e50fd3
                      Regression{"ippe-square+lm", 5, 0.1, 0.00342, 0.00274, CorrType::kPoint,
                                 testing::kQuickSamples},  // measured 0.002737 at 9e50fd3
                      Regression{"ippe-square", 5, 0.1, 0.00715, 0.00573, CorrType::kPoint,
                                 testing::kQuickSamples}  // measured 0.005726 at 9e50fd3
                      ),
    testing::regression_test_name);

// The shipped networks (results/models/*.pnw): a retrained or damaged weight file, or a change to the
// inference path, that loses accuracy fails here. Each bound is at most 1.25x the value measured with the
// weights it guards (the test prints it: "measured err3d_mean ..."): the networks of issue 23, trained on the
// disjoint training stream (net-grouped at 6 000 000 samples, point and vector, and on the reference preset;
// the two ablations at 1 280 000 each), measured at the commit that shipped them. A network's +lm at 5 px
// carries the rare problem where the network errs grossly and LM goes further off (net-grouped on test
// problem 1074: 1.33 diameters, refined 38.4; the networks it replaced did the same on other problems), so
// those bounds are far above the refined median (net-grouped+lm's ~100x); hybrid-lm, which weighs refined
// RANSAC's pose against it, is not.
INSTANTIATE_TEST_SUITE_P(
    ShippedNetworks, AccuracyRegression,
    ::testing::Values(
        Regression{"net-grouped", 5, 0.1, 0.081, 0.064842},
        Regression{"net-grouped", 20, 0.1, 0.0974, 0.077931},
        Regression{"net-grouped", 5, 0.1, 0.0959, 0.076728, CorrType::kVector},
        Regression{"net-ungrouped", 5, 0.1, 0.171, 0.13751},
        Regression{"net-ungrouped-wide", 5, 0.1, 0.136, 0.10886},
        Regression{"net-grouped+lm", 5, 0.1, 0.242, 0.19414},
        Regression{"hybrid-lm", 0, 0.1, 3.19e-07, 2.5599e-07},
        Regression{"hybrid-lm", 5, 0.1, 0.0026, 0.0020825},
        Regression{"hybrid-lm", 15, 0.3, 0.00968, 0.0077484},
        Regression{"hybrid-lm", 25, 0.1, 0.0131, 0.01049},
        Regression{"hybrid-lm", 5, 0.5, 0.00396, 0.0031751},
        // Issue 15: every learned solver and its +lm at a second level.
        Regression{"net-grouped", 0, 0, 0.0599, 0.047943},
        Regression{"net-grouped", 15, 0.3, 0.105, 0.084255},
        Regression{"net-ungrouped", 15, 0.3, 0.221, 0.17741},
        Regression{"net-ungrouped-wide", 15, 0.3, 0.187, 0.15028},
        Regression{"net-grouped+lm", 15, 0.3, 0.00967, 0.0077426},
        Regression{"net-ungrouped+lm", 5, 0.1, 0.0105, 0.0084517},
        Regression{"net-ungrouped-wide+lm", 5, 0.1, 0.0026, 0.0020808},
        Regression{"hybrid-lm+lm", 5, 0.1, 0.00259, 0.0020785},
        // Issue 23: the reference preset's network.
        Regression{"net-grouped", 5, 0.1, 0.0371, 0.029702, CorrType::kPoint, 200, Preset::kReference},
        Regression{"net-grouped", 20, 0.1, 0.0751, 0.060109, CorrType::kPoint, 200, Preset::kReference},
        // Issue 27: the generic network (results/models/net-generic-point.pnw,
        // 6 000 000 samples of random scenes), on two scenes it never saw.
        Regression{"net-generic", 0, 0, 0.216, 0.17291}, Regression{"net-generic", 5, 0.1, 0.452, 0.36169},
        Regression{"net-generic", 20, 0.1, 0.435, 0.34868},
        Regression{"net-generic", 15, 0.3, 0.725, 0.58021},
        Regression{"net-generic+lm", 5, 0.1, 0.0186, 0.014897},
        Regression{"net-generic+lm", 15, 0.3, 0.0178, 0.014304},
        Regression{"net-generic", 5, 0.1, 0.134, 0.1076, CorrType::kPoint, 200, Preset::kReference},
        Regression{"net-generic", 20, 0.1, 0.169, 0.13546, CorrType::kPoint, 200, Preset::kReference}),
    testing::regression_test_name);

}  // namespace
}  // namespace pnpbench

namespace pnpbench {
namespace {

// err3d per problem, NaN where the solve failed.
std::vector<double> err3d_or_nan(const Solver& solver, const std::vector<Problem>& problems) {
  std::vector<const Problem*> ptrs;
  for (const Problem& p : problems) ptrs.push_back(&p);
  const std::vector<Estimate> est = solver.solve_batch(ptrs, 2);
  std::vector<double> out;
  for (size_t i = 0; i < problems.size(); ++i)
    out.push_back(est[i].success ? pose_errors(problems[i], est[i].pose()).err3d
                                 : std::numeric_limits<double>::quiet_NaN());
  return out;
}

// plots/paired.py's rule for mean(A)/mean(B) on the problems both solve: a 95 % percentile bootstrap
// interval, the problems resampled with replacement, the same resample for both.
struct PairedRatio {
  double ratio = NAN, lo = NAN, hi = NAN;
  int paired = 0;
};

PairedRatio paired_mean_ratio(const std::vector<double>& a, const std::vector<double>& b) {
  std::vector<double> x, y;
  for (size_t i = 0; i < a.size(); ++i)
    if (!std::isnan(a[i]) && !std::isnan(b[i])) x.push_back(a[i]), y.push_back(b[i]);
  PairedRatio r;
  r.paired = static_cast<int>(x.size());
  if (x.empty()) return r;
  const auto ratio_of = [&](const std::vector<size_t>& idx) {
    double sa = 0, sb = 0;
    for (size_t i : idx) sa += x[i], sb += y[i];
    return sa / sb;
  };
  std::vector<size_t> all(x.size());
  for (size_t i = 0; i < all.size(); ++i) all[i] = i;
  r.ratio = ratio_of(all);
  std::mt19937_64 rng(2020);
  std::uniform_int_distribution<size_t> pick(0, x.size() - 1);
  std::vector<double> ratios;
  std::vector<size_t> idx(x.size());
  for (int k = 0; k < 2000; ++k) {
    for (size_t& i : idx) i = pick(rng);
    ratios.push_back(ratio_of(idx));
  }
  std::sort(ratios.begin(), ratios.end());
  r.lo = ratios[static_cast<size_t>(0.025 * (ratios.size() - 1))];
  r.hi = ratios[static_cast<size_t>(0.975 * (ratios.size() - 1))];
  return r;
}

// The rule (solvers/ransac_epnp_tuned.h): the default is kept unless a candidate beats it by a paired margin,
// and never for more bad problems.
TEST(TunedRansac, TheDefaultIsKeptUnlessBeatenByAPairedMargin) {
  const auto score = [](const std::vector<double>& err) {
    TuningScore s;
    s.err = err;
    for (double v : err) s.bad += v > kTuningGrossErr3d;
    return s;
  };
  // 100 problems, the default's errors 0.010 to 0.0199, bad on the last `bad` of them.
  const auto errors = [](double scale, int bad) {
    std::vector<double> e;
    for (int i = 0; i < 100; ++i) e.push_back(i >= 100 - bad ? 1.0 : scale * (0.01 + 1e-4 * i));
    return e;
  };
  const TuningScore d = score(errors(1.0, 10));
  EXPECT_FALSE(beats_default(d, d));
  EXPECT_TRUE(beats_default(score(errors(1.0, 0)), d));    // 10 fewer bad, none more: beyond chance
  EXPECT_FALSE(beats_default(score(errors(1.0, 8)), d));   // 2 fewer: within chance
  EXPECT_FALSE(beats_default(score(errors(1.01, 0)), d));  // fewer bad, but worse where both are good
  EXPECT_FALSE(beats_default(score(errors(0.9, 11)), d));  // better errors, one bad more
  EXPECT_TRUE(beats_default(score(errors(0.9, 10)), d));   // every good error 10 % lower
  // Better on half the problems, worse on the other half, lower on the whole by less than the margin.
  std::vector<double> mixed = errors(1.0, 10);
  for (int i = 0; i < 90; ++i) mixed[i] *= i % 2 ? 1.05 : 0.949;
  EXPECT_FALSE(beats_default(score(mixed), d));
}

// The tuning's saving (ransac_stopped_early): where solvePnPRansac stopped before its cap, a higher cap gives
// the same pose; where it did not, it may differ.
TEST(TunedRansac, ARunThatStoppedBeforeItsCapIsTheRunOfAnyHigherCap) {
  GeneratorOptions level;
  level.noise_px = 5;
  level.cluster_size = 50;
  OpenCvRansacOptions low, high;
  high.iterations = 300;
  int early = 0, capped = 0, changed = 0;
  for (uint64_t i = 0; i < 40; ++i) {
    level.outlier_ratio = i % 2 ? 0.5 : 0.1;  // mostly capped at 100 iterations, and mostly not
    const Problem p = generate_problem(level, 41, 0, i);
    const Estimate a = opencv_ransac_pnp(p, cv::SOLVEPNP_EPNP, low),
                   b = opencv_ransac_pnp(p, cv::SOLVEPNP_EPNP, high);
    ASSERT_TRUE(a.success && b.success);
    if (ransac_stopped_early(low, a.inliers, static_cast<int>(p.corrs.size()))) {
      ++early;
      EXPECT_EQ(a.R, b.R) << "problem " << i;
      EXPECT_EQ(a.t, b.t) << "problem " << i;
      EXPECT_EQ(a.inliers, b.inliers) << "problem " << i;
    } else {
      ++capped;
      changed += a.t != b.t;
    }
  }
  std::printf("stopped early %d, capped %d (of which the higher cap changed %d)\n", early, capped, changed);
  EXPECT_GT(early, 5);
  EXPECT_GT(changed, 0);
}

// Evaluation problems per level: enough for the paired interval to see a tuned choice a few percent worse.
constexpr uint64_t kTunedEvaluationSamples = 300;

// Issue 37: ransac-epnp-tuned, tuned as a sweep tunes it (the tuning stream, its default 500 problems), is
// no worse than ransac-epnp at fixed levels on evaluation problems: its mean err3d on the problems both solve
// is not above the default's by the paired interval, and it does not fail significantly more often (of the
// problems exactly one of them fails, the tuned one's share not above one half by more than two standard
// errors).
TEST(TunedRansacSlow, NoWorseThanItsDefaultOnEvaluationProblems) {
  register_all_solvers();
  const SolverRegistry& registry = SolverRegistry::instance();
  const auto fallback = registry.make("ransac-epnp");
  const struct { double noise_px, outlier_ratio; } levels[] = {{5, 0.1}, {5, 0.5}, {20, 0.1}};
  for (const auto& lv : levels) {
    GeneratorOptions level;
    level.noise_px = lv.noise_px;
    level.outlier_ratio = lv.outlier_ratio;
    // 50 candidates a keypoint, not the protocol's 200: a quarter of the time a RANSAC iteration costs, the
    // tuning's grid and rule unchanged.
    level.cluster_size = 50;
    const auto start = std::chrono::steady_clock::now();
    const LevelTuning tuning = registry.info("ransac-epnp-tuned").tune({}, level, derive_seed(37, 1), 2);
    SCOPED_TRACE(tuning.note);
    std::printf("%g px, %g outliers: %s (tuned in %.1f s)\n", lv.noise_px, lv.outlier_ratio,
                tuning.note.c_str(),
                std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    std::fflush(stdout);
    const auto tuned = registry.make(tuning.solver, tuning.params);
    std::vector<Problem> problems;
    for (uint64_t i = 0; i < kTunedEvaluationSamples; ++i)
      problems.push_back(generate_problem(level, 37, 0, i));
    const std::vector<double> t = err3d_or_nan(*tuned, problems), d = err3d_or_nan(*fallback, problems);
    int only_t = 0, only_d = 0;
    for (size_t i = 0; i < t.size(); ++i) {
      only_t += std::isnan(t[i]) && !std::isnan(d[i]);
      only_d += std::isnan(d[i]) && !std::isnan(t[i]);
    }
    EXPECT_LE(only_t - only_d, 2 * std::sqrt(static_cast<double>(only_t + only_d)))
        << "the tuned one fails on " << only_t << " the default solves, the default on " << only_d;
    const PairedRatio r = paired_mean_ratio(t, d);
    ASSERT_GT(r.paired, static_cast<int>(kTunedEvaluationSamples) / 2);
    std::printf("  failures only tuned %d, only default %d; mean err3d ratio %.4f [%.4f, %.4f] on %d\n",
                only_t, only_d, r.ratio, r.lo, r.hi, r.paired);
    std::fflush(stdout);
    EXPECT_LE(r.lo, 1.0) << "tuned/default mean err3d " << r.ratio << ", 95 % interval [" << r.lo << ", "
                         << r.hi << "]";
  }
}

}  // namespace
}  // namespace pnpbench
