// hybrid-lm (nets/hybrid_lm.h): as exact as its bases where they are exact, the choice between its two
// refined candidates (each base made grossly wrong in turn), the other base when one fails, accuracy bounds
// at fixed levels, and errors for bad options.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <map>

#include "experiments/config.h"
#include "experiments/parts.h"
#include "experiments/summary.h"
#include "experiments/sweep.h"
#include "nets/hybrid_lm.h"
#include "solvers/lm_refine.h"
#include "tests/exactness.h"

namespace pnpbench {
namespace {

using testing::kRounding;
using testing::make_problem;
using testing::Medians;
using testing::opencv_like_problem;
using testing::opencv_like_problems;
using testing::params;
using testing::solve_all;

TEST(HybridLm, ExactOnNoiselessProblemsWithGrossOutliers) {
  // Medians measured at commit "hybrid-lm" (rotation rad, err3d). OpenCV's setup, where net-grouped refuses
  // the 500-keypoint problems and hybrid-lm refines RANSAC's pose alone: 2.29e-16, 2.82e-16 (ransac-epnp
  // 8.29e-9, 7.65e-9). The protocol at sigma = 0, 10 % outliers, two candidates: 3.15e-16, 6.03e-16
  // (ransac-epnp 2.76e-8, 5.77e-8).
  std::vector<Problem> protocol;
  for (uint64_t i = 0; i < 40; ++i) protocol.push_back(make_problem(0.0, 0.1, 2000 + i));
  for (const std::vector<Problem>& problems : {opencv_like_problems(), protocol}) {
    const Medians ransac = solve_all("ransac-epnp", {}, problems);
    const Medians hybrid = solve_all("hybrid-lm", {}, problems);
    EXPECT_EQ(hybrid.failures, 0);
    EXPECT_LT(hybrid.rot_rad, std::min(ransac.rot_rad, 1e-9));
    EXPECT_LT(hybrid.rot_rad, kRounding);
    EXPECT_LT(hybrid.err3d, kRounding);
  }
}

double err3d(const Problem& p, const Estimate& e) { return e.success ? pose_errors(p, e.pose()).err3d : 1.0; }

// The cells of a problem mirrored in the image with every predicted point x + dx, y + dy kept: the
// geometry RANSAC and the refinement see is unchanged, the network's input (cell and offset) is not.
Problem with_mirrored_cells(Problem p) {
  for (Correspondence& c : p.corrs) {
    const double u = c.x + c.dx, v = c.y + c.dy;
    c.x = p.camera.width - 1 - c.x;
    c.y = p.camera.height - 1 - c.y;
    c.dx = u - c.x;
    c.dy = v - c.y;
  }
  return p;
}

// Solves each problem with hybrid-lm (`options`) and with the solvers `good` and `bad` (each NAME+lm): `good`
// must be accurate and hybrid-lm must give its pose. Returns on how many `bad` is grossly wrong (err3d >
// 0.1).
int gross_errors_of_the_other(const SolverParams& options, const std::string& good,
                              const SolverParams& good_options, const std::string& bad,
                              const SolverParams& bad_options, const std::vector<Problem>& problems) {
  register_all_solvers();
  const SolverRegistry& registry = SolverRegistry::instance();
  const auto hybrid = registry.make("hybrid-lm", options), g = registry.make(good, good_options),
             b = registry.make(bad, bad_options);
  int gross = 0;
  for (size_t i = 0; i < problems.size(); ++i) {
    const Problem& p = problems[i];
    const Estimate h = timed_solve(*hybrid, p), eg = timed_solve(*g, p), eb = timed_solve(*b, p);
    EXPECT_TRUE(h.success && eg.success) << h.message << eg.message;
    if (!h.success || !eg.success) continue;
    EXPECT_LT(err3d(p, eg), 0.01) << good << ", problem " << i;
    if (err3d(p, eb) > 0.1) ++gross;
    // Where `bad` starts near enough, both candidates refine to the same minimum.
    EXPECT_LT(p.pose_distance(h.pose(), eg.pose()), 1e-9) << "problem " << i;
  }
  std::printf("%s grossly wrong on %d of %zu\n", bad.c_str(), gross, problems.size());
  return gross;
}

TEST(HybridLm, TakesTheRansacPoseWhereTheNetworkIsGrosslyWrong) {
  std::vector<Problem> problems;
  for (uint64_t i = 0; i < 20; ++i) problems.push_back(with_mirrored_cells(make_problem(2.0, 0.1, 3000 + i)));
  // Measured at commit "hybrid-lm": the network's refined pose was grossly wrong on 6 of these 20 (with the
  // cells collapsed to one corner instead: 3 of 20; given the next cluster's cells: 0 of 20); the network of
  // issue 23 is on 3 of them (7 of the first 40, but on two of those its refined pose and refined RANSAC's
  // are different minima 3e-5 apart, and hybrid-lm takes the network's: a check of 20 is a clean one).
  EXPECT_GE(gross_errors_of_the_other({}, "ransac-epnp+lm", {}, "net-grouped+lm", {}, problems), 2);
}

TEST(HybridLm, TakesTheNetworkPoseWhereRansacIsGrosslyWrong) {
  // A RANSAC of one iteration at 40 % outliers is grossly wrong most of the time.
  std::vector<Problem> problems;
  for (uint64_t i = 0; i < 10; ++i) problems.push_back(make_problem(2.0, 0.4, 4000 + i));
  // Measured at commit "hybrid-lm": RANSAC's refined pose is grossly wrong on 8 of these 10.
  EXPECT_GE(gross_errors_of_the_other(params({{"ransac_iterations", "1"}}), "net-grouped+lm", {},
                                      "ransac-epnp+lm", params({{"iterations", "1"}}), problems),
            6);
}

TEST(HybridLm, RefinesTheOtherBaseWhenOneFails) {
  register_all_solvers();
  // net-grouped refuses a problem whose clusters are not the preset's 8 keypoints; RANSAC takes it.
  const Problem p = opencv_like_problem(0);
  const Estimate h = timed_solve(*SolverRegistry::instance().make("hybrid-lm"), p);
  ASSERT_TRUE(h.success) << h.message;
  EXPECT_LT(pose_errors(p, h.pose()).err3d, kRounding);
  // The refusing base is named with its reason even though the other's pose is kept, and the tags say so.
  EXPECT_NE(h.message.find("hybrid-lm: kept ransac-epnp's pose; net-grouped failed: "), std::string::npos)
      << h.message;
  const Estimate alone = timed_solve(*SolverRegistry::instance().make("net-grouped"), p);
  ASSERT_FALSE(alone.success);
  ASSERT_FALSE(alone.message.empty());
  EXPECT_NE(h.message.find(alone.message), std::string::npos) << h.message << " | " << alone.message;
  EXPECT_EQ(h.tags, (std::vector<std::string>{"kept ransac-epnp", "net-grouped failed"}));
  // Both fail: the message names both reasons.
  Problem q = make_problem(1.0, 0.1, 0);
  q.corrs[5].dx = std::numeric_limits<double>::quiet_NaN();
  const Estimate f = SolverRegistry::instance().make("hybrid-lm")->solve_batch({&q}, 1).front();
  EXPECT_FALSE(f.success);
  EXPECT_NE(f.message.find("both bases failed"), std::string::npos) << f.message;
  EXPECT_NE(f.message.find("ransac-epnp"), std::string::npos) << f.message;
  EXPECT_NE(f.message.find("net-grouped"), std::string::npos) << f.message;
}

// A scene of one's own (a box with 10 keypoints): net-grouped, trained on the paper's 8, refuses every
// problem. The sweep says so on stderr with the cure, and solver_note gives each base's share: RANSAC's
// pose kept on every solved problem, the network's on none.
TEST(HybridLm, ASweepSaysWhenABaseRefusesEveryProblem) {
  register_all_solvers();
  const SweepConfig config = parse_sweep_config(R"(
name = "refused"
seed = 5
samples = 12
cluster_size = 20
solvers = ["hybrid-lm", "ransac-epnp+lm"]
[scene]
name = "box10"
[scene.object]
shape = "box"
half_extents = [1.0, 0.5, 0.25]
[scene.keypoints]
law = "farthest_point"
count = 10
seed = 1
[sweep]
variable = "noise_px"
values = [2]
outlier_ratio = 0.1
)",
                                                "refused.toml");
  SweepRunOptions quiet;
  quiet.progress = false;
  ::testing::internal::CaptureStderr();
  const SweepResults r = run_sweep(config, quiet);
  const std::string err = ::testing::internal::GetCapturedStderr();
  EXPECT_NE(err.find("[sweep refused] level 1 (noise_px=2, outlier_ratio=0.1), solver 'hybrid-lm': "
                     "hybrid-lm: its base net-grouped failed all 12 problems: every pose is ransac-epnp's, "
                     "refined"),
            std::string::npos)
      << err;
  EXPECT_NE(err.find("net_solver = net-generic"), std::string::npos) << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;  // ransac-epnp+lm has nothing to say
  int solved = 0;
  for (const SampleResult& x : r.results[0][0]) solved += x.success;
  ASSERT_GT(solved, 6);
  const std::map<std::string, int64_t> expected = {{"kept ransac-epnp", solved}, {"net-grouped failed", 12}};
  EXPECT_EQ(r.tags[0][0], expected);
  EXPECT_TRUE(r.tags[1][0].empty());
  const std::vector<SummaryRow> rows = summary_rows(r);
  char kept[64];
  std::snprintf(kept, sizeof kept, "kept ransac-epnp=%.4g%%;net-grouped failed=100%%", 100.0 * solved / 12);
  EXPECT_EQ(rows[0].solver_note, kept);
  EXPECT_EQ(rows[1].solver_note, "");
  // The counts survive a part file and sum over shards.
  std::vector<std::string> parts;
  for (int k = 1; k <= 2; ++k) {
    SweepRunOptions shard = quiet;
    shard.shard_index = k;
    shard.shard_count = 2;
    ::testing::internal::CaptureStderr();
    const SweepResults part = run_sweep(config, shard);
    ::testing::internal::GetCapturedStderr();
    parts.push_back(::testing::TempDir() + "hybrid_tags_" + std::to_string(k) + ".csv");
    write_part_csv(part, parts.back());
  }
  EXPECT_EQ(summary_rows(merge_parts(parts))[0].solver_note, kept);
}

// A warning only for a base that failed every problem of the level; two bases of one name are told apart.
TEST(HybridLm, WarnsOnlyOfABaseThatFailedEveryProblem) {
  register_all_solvers();
  const auto hybrid = SolverRegistry::instance().make("hybrid-lm");
  EXPECT_EQ(hybrid->level_warning({{"kept ransac-epnp", 3}, {"net-grouped failed", 3}}, 4), "");
  EXPECT_EQ(hybrid->level_warning({{"kept net-grouped", 4}}, 4), "");
  const std::string w = hybrid->level_warning({{"ransac-epnp failed", 4}, {"kept net-grouped", 4}}, 4);
  EXPECT_NE(w.find("its base ransac-epnp failed all 4 problems: every pose is net-grouped's, refined"),
            std::string::npos)
      << w;
  EXPECT_NE(w.find("ransac_* options"), std::string::npos) << w;
  // Two bases of one name are told apart by their option.
  const auto twins = SolverRegistry::instance().make("hybrid-lm", params({{"net_solver", "ransac-epnp"}}));
  const Estimate e = timed_solve(*twins, make_problem(1.0, 0.1, 7));
  ASSERT_TRUE(e.success) << e.message;
  ASSERT_EQ(e.tags.size(), 1u);
  EXPECT_EQ(e.tags[0], "kept ransac-epnp (ransac_solver)");  // a tie keeps the RANSAC one
}

TEST(HybridLm, BadOptionsGiveAClearError) {
  register_all_solvers();
  const auto message = [](const std::string& name, const SolverParams& p) -> std::string {
    try {
      SolverRegistry::instance().make(name, p);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "no error";
  };
  const auto expect = [&](const std::string& name, const SolverParams& p, const std::string& part) {
    const std::string m = message(name, p);
    EXPECT_NE(m.find(part), std::string::npos) << name << ": " << m;
  };
  expect("hybrid-lm", params({{"lm_final", "median"}}), "lm_final must be tukey, inliers or none");
  expect("ransac-epnp+lm", params({{"lm_final", "median"}}), "lm_final must be tukey, inliers or none");
  expect("hybrid-lm", params({{"lm_scale_px", "-1"}}),
         "solver 'hybrid-lm': solver option 'lm_scale_px' -1 is out of range (allowed: 0 to 10000)");
  expect("hybrid-lm", params({{"lm_scale_px", "0"}}), "lm_scale_px must be > 0");
  expect("hybrid-lm", params({{"weights", "x.pnw"}}), "has no option 'weights'");
  expect("hybrid-lm", params({{"net_solver", "no-such-solver"}}), "unknown solver 'no-such-solver'");
  expect("hybrid-lm", params({{"ransac_solver", "ransac-epnp+lm"}}), "is refined already");
  expect("hybrid-lm", params({{"net_solver", "hybrid-lm"}}), "is refined already");
  expect("hybrid-lm", params({{"ransac_solver", "pvnet-voting"}}), "takes no point correspondences");
  // A key the chosen base does not have: the base's own error, with the option's prefix named.
  expect("hybrid-lm", params({{"ransac_weights", "x.pnw"}}), "solver 'ransac-epnp' has no option 'weights'");
  expect("hybrid-lm", params({{"ransac_iterations", "0"}}), "ransac_solver");
  expect("hybrid-lm", params({{"net_weights", "/no/such/file.pnw"}}), "net_solver");
  // The options reach their base: a net-grouped base with another network's weights is refused.
  expect("hybrid-lm",
         params({{"net_weights", PNPBENCH_SOURCE_DIR "/results/models/net-ungrouped-point.pnw"}}),
         "needs a grouped one");
}

}  // namespace
}  // namespace pnpbench
