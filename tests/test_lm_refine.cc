// NAME+lm's final step (solvers/lm_refine.h): the refinement is exact where its start is (noiseless problems
// with gross outliers, OpenCV's own solvePnPRansac test setup and the protocol's), and its options are
// checked.
#include <gtest/gtest.h>

#include <algorithm>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

#include "solvers/lm_refine.h"
#include "tests/exactness.h"

namespace pnpbench {
namespace {

using testing::kRounding;
using testing::make_problem;
using testing::Medians;
using testing::opencv_like_problems;
using testing::params;
using testing::solve_all;

TEST(LmFinalStep, ExactOnNoiselessProblemsWithGrossOutliers) {
  const std::vector<Problem> problems = opencv_like_problems();
  // Medians over the 100 problems, measured at commit "+lm final step" (rotation rad, err3d):
  // ransac-epnp 8.29e-9, 7.65e-9; lm_final=none (the refinement before the step) 4.71e-5, 3.80e-5;
  // tukey 2.62e-13, 8.38e-13; inliers (the default) 2.29e-16, 2.82e-16.
  const Medians ransac = solve_all("ransac-epnp", {}, problems);
  const Medians before = solve_all("ransac-epnp+lm", params({{"lm_final", "none"}}), problems);
  const Medians tukey = solve_all("ransac-epnp+lm", params({{"lm_final", "tukey"}}), problems);
  const Medians lm = solve_all("ransac-epnp+lm", {}, problems);
  for (const Medians* m : {&ransac, &before, &tukey, &lm}) EXPECT_EQ(m->failures, 0);
  // RANSAC's exactness (metrics.cc's acos of the trace reads its rotation error as 0).
  EXPECT_LT(ransac.rot_rad, 1.04e-8);
  EXPECT_LT(ransac.err3d, 9.6e-9);
  EXPECT_GT(before.rot_rad, 1e-6) << "without the final step the Cauchy loss still feels the outliers";
  EXPECT_LT(tukey.rot_rad, 3.3e-13);
  EXPECT_LT(tukey.err3d, 1.05e-12);
  EXPECT_LT(lm.rot_rad, kRounding);
  EXPECT_LT(lm.err3d, kRounding);
}

TEST(LmFinalStep, ExactOnNoiselessProtocolProblemsWithOutliers) {
  // Paper preset, sigma = 0, 10 % outliers, from RANSAC's start and the network's. Medians measured at commit
  // "+lm final step": ransac-epnp rotation 2.76e-8 rad, err3d 5.77e-8; ransac-epnp+lm 3.08e-16, 6.20e-16;
  // net-grouped+lm 3.25e-16, 5.61e-16.
  std::vector<Problem> problems;
  for (uint64_t i = 0; i < 40; ++i) problems.push_back(make_problem(0.0, 0.1, 2000 + i));
  const Medians ransac = solve_all("ransac-epnp", {}, problems);
  for (const char* name : {"ransac-epnp+lm", "net-grouped+lm"}) {
    const Medians m = solve_all(name, {}, problems);
    EXPECT_EQ(m.failures, 0) << name;
    EXPECT_LT(m.rot_rad, std::max(ransac.rot_rad, kRounding)) << name;
    EXPECT_LT(m.err3d, kRounding) << name;
  }
}

TEST(LmFinalStep, BadOptionsGiveAClearError) {
  register_all_solvers();
  for (const auto& [key, value, part] : {std::tuple<std::string, std::string, std::string>{
                                             "lm_final", "median", "lm_final must be tukey, inliers or none"},
                                         {"lm_scale_px", "0", "lm_scale_px must be > 0"},
                                         {"lm_iterations", "0",
                                          "solver 'ransac-epnp+lm': solver option 'lm_iterations' 0 is out "
                                          "of range (allowed: 1 to 10000)"}}) {
    try {
      SolverRegistry::instance().make("ransac-epnp+lm", params({{key, value}}));
      ADD_FAILURE() << key << " = " << value << ": no error";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
    }
  }
}

// solve_batch_from_base: NAME+lm given NAME's estimates gives what it gives computing them itself (the time
// aside), and uses what it is given: a base failure stays a failure, a base pose elsewhere is refined from.
TEST(LmRefine, SolveBatchFromBaseRefinesTheGivenEstimates) {
  register_all_solvers();
  const auto base = SolverRegistry::instance().make("ransac-epnp");
  const auto lm = SolverRegistry::instance().make("ransac-epnp+lm");
  ASSERT_TRUE(lm->refines_a_base());
  EXPECT_FALSE(base->refines_a_base());
  std::vector<Problem> set;
  for (uint64_t i = 0; i < 6; ++i) set.push_back(make_problem(4.0, 0.2, i));
  std::vector<const Problem*> ptrs;
  for (const Problem& p : set) ptrs.push_back(&p);
  std::vector<Estimate> given = base->solve_batch(ptrs, 2);
  const std::vector<Estimate> itself = lm->solve_batch(ptrs, 1),
                              from = lm->solve_batch_from_base(ptrs, given, 2);
  for (size_t i = 0; i < set.size(); ++i) {
    ASSERT_EQ(itself[i].success, from[i].success) << i;
    EXPECT_EQ(itself[i].R, from[i].R) << i;
    EXPECT_EQ(itself[i].t, from[i].t) << i;
  }
  given[0] = Estimate{};
  given[0].message = "a base failure";
  const std::vector<Estimate> failed = lm->solve_batch_from_base(ptrs, given, 1);
  EXPECT_FALSE(failed[0].success);
  EXPECT_TRUE(failed[1].success);
  EXPECT_THROW(base->solve_batch_from_base(ptrs, given, 1), std::logic_error);
  given.pop_back();
  EXPECT_THROW(lm->solve_batch_from_base(ptrs, given, 1), std::logic_error);
}

}  // namespace
}  // namespace pnpbench
