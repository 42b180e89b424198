// The accuracy regression check shared by the solver tests: err3d_mean (over the diameter) of 200 problems
// (or Regression::samples) at fixed (sigma, outlier ratio), seed kTestSeed, indices 1000..1199, against a
// bound written beside the value measured when it was set. A solver that tunes per level (ransac-epnp-tuned)
// is tuned first, as a sweep does, on kTuningSamples problems of the level drawn from another seed. The
// planar solvers (ippe, ransac-ippe, ippe-square) are measured on the planar versions of the same problems.
#pragma once

#include <gtest/gtest.h>

#include <cctype>
#include <cstdio>
#include <ostream>
#include <string>

#include "experiments/metrics.h"
#include "experiments/register_all.h"
#include "solvers/registry.h"
#include "tests/planar_problems.h"
#include "tests/test_problems.h"

namespace pnpbench::testing {

struct Regression {
  const char* solver;
  double noise_px, outlier_ratio, bound, measured;
  CorrType corr_type = CorrType::kPoint;
  int samples = 200;  // problems 1000 .. 1000 + samples - 1
  Preset preset = Preset::kPaper;
};

// The bounds added for issue 15 (every solver at a few levels) use 40 problems, to keep each test near a
// second.
constexpr int kQuickSamples = 40;

inline void PrintTo(const Regression& r, std::ostream* os) {
  *os << r.solver << " at sigma " << r.noise_px << " px, outlier ratio " << r.outlier_ratio << ", preset "
      << to_string(r.preset);
}

constexpr int kTuningSamples = 2;
constexpr uint64_t kTuningSeed = kTestSeed ^ 0x74756e696e67ULL;

// Solver `name` with default options as a sweep solves `level` with it: tuned first if it tunes per level
// (NAME+lm is not tuned, as in a sweep).
inline std::unique_ptr<Solver> make_level_solver(const std::string& name, const GeneratorOptions& level) {
  const SolverRegistry& registry = SolverRegistry::instance();
  const SolverInfo& info = registry.info(name);
  if (!info.tune || info.name != name) return registry.make(name);
  SolverParams params;
  params.values["tuning_samples"] = std::to_string(kTuningSamples);
  const LevelTuning tuning = info.tune(params, level, kTuningSeed, 1);
  return registry.make(tuning.solver, tuning.params);
}

inline void expect_err3d_mean_within_bound(const Regression& r) {
  register_all_solvers();
  if (!learned_solvers_built() && !SolverRegistry::instance().contains(r.solver))
    GTEST_SKIP() << r.solver << ": " << unregistered_solvers_note();
  const auto solver =
      make_level_solver(r.solver, problem_options(r.noise_px, r.outlier_ratio, r.corr_type, r.preset));
  std::vector<SampleResult> results;
  for (int i = 0; i < r.samples; ++i) {
    // A planar solver's problems are the planar (or square) version of the scene's (planar_problems.h).
    const Problem p = problem_for(r.solver, r.noise_px, r.outlier_ratio, 1000 + i, r.corr_type, r.preset);
    results.push_back(score(p, timed_solve(*solver, p), i, FailurePolicy::kExclude));
  }
  const LevelSummary s = summarize(results, FailurePolicy::kExclude);
  // The value a bound is set from (at most 1.25x it), printed so that a retraining can re-measure them all.
  std::printf("measured err3d_mean %.5g: %s at sigma %g, r %g, preset %s, %s, %d problems (bound %g)\n",
              s.err3d_mean, r.solver, r.noise_px, r.outlier_ratio, to_string(r.preset).c_str(),
              to_string(r.corr_type).c_str(), r.samples, r.bound);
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
                   (info.param.corr_type == CorrType::kVector ? "_vector" : "") +
                   (info.param.preset == Preset::kPaper ? "" : "_" + to_string(info.param.preset)));
}

}  // namespace pnpbench::testing
