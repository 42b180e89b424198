// The accuracy regression check shared by the solver tests: err3d_mean (over the diameter) of 200 problems
// at fixed (sigma, outlier ratio), seed kTestSeed, indices 1000..1199, against a bound written beside the
// value measured when it was set.
#pragma once

#include <gtest/gtest.h>

#include <cctype>
#include <ostream>
#include <string>

#include "experiments/metrics.h"
#include "experiments/register_all.h"
#include "solvers/registry.h"
#include "tests/test_problems.h"

namespace pnpbench::testing {

struct Regression {
  const char* solver;
  double noise_px, outlier_ratio, bound, measured;
  CorrType corr_type = CorrType::kPoint;
};

inline void PrintTo(const Regression& r, std::ostream* os) {
  *os << r.solver << " at sigma " << r.noise_px << " px, outlier ratio " << r.outlier_ratio;
}

inline void expect_err3d_mean_within_bound(const Regression& r) {
  register_all_solvers();
  if (!learned_solvers_built() && !SolverRegistry::instance().contains(r.solver))
    GTEST_SKIP() << r.solver << ": " << unregistered_solvers_note();
  const auto solver = SolverRegistry::instance().make(r.solver);
  std::vector<SampleResult> results;
  for (int i = 0; i < 200; ++i) {
    const Problem p = make_problem(r.noise_px, r.outlier_ratio, 1000 + i, r.corr_type);
    results.push_back(score(p, timed_solve(*solver, p), i, FailurePolicy::kExclude));
  }
  const LevelSummary s = summarize(results, FailurePolicy::kExclude);
  EXPECT_EQ(s.failures, 0);
  EXPECT_LT(s.err3d_mean, r.bound) << r.solver << " at sigma " << r.noise_px << ", r " << r.outlier_ratio
                                   << " (measured " << r.measured << " when the bound was set)";
}

// A GoogleTest parameter name from any text: non-alphanumerics become '_'.
inline std::string test_name(std::string s) {
  for (char& c : s)
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  return s;
}

inline std::string regression_test_name(const ::testing::TestParamInfo<Regression>& info) {
  return test_name(std::string(info.param.solver) + "_s" +
                   std::to_string(static_cast<int>(info.param.noise_px)) + "_r" +
                   std::to_string(static_cast<int>(info.param.outlier_ratio * 100)) +
                   (info.param.corr_type == CorrType::kVector ? "_vector" : ""));
}

}  // namespace pnpbench::testing
