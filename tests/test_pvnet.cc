// PVNet's voting and its two solvers: exact at sigma = 0, covariances that follow the noise, Mahalanobis
// weighting that matters, and degenerate clusters that end in failed keypoints or failures, never in NaN.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "experiments/metrics.h"
#include "experiments/register_all.h"
#include "solvers/pvnet_uncertainty.h"
#include "solvers/pvnet_voting.h"
#include "solvers/registry.h"
#include "synth/rng.h"
#include "tests/accuracy_regression.h"
#include "tests/expect_error.h"
#include "tests/test_problems.h"

namespace pnpbench {
namespace {

using testing::make_problem;

Problem vector_problem(double noise_px, double outlier_ratio, uint64_t index) {
  return make_problem(noise_px, outlier_ratio, index, CorrType::kVector);
}

Eigen::Vector2d true_projection(const Problem& p, int k) {
  return p.camera.project(p.cam_from_obj.apply(p.keypoints_obj[k]));
}

double err3d(const Problem& p, const Estimate& e) { return pose_errors(p, e.pose()).err3d; }

void expect_proper_pose(const Estimate& e) {
  EXPECT_TRUE(e.R.allFinite());
  EXPECT_TRUE(e.t.allFinite());
  EXPECT_LT((e.R.transpose() * e.R - Eigen::Matrix3d::Identity()).norm(), 1e-9);
  EXPECT_NEAR(e.R.determinant(), 1.0, 1e-9);
}

std::unique_ptr<Solver> make(const std::string& name, const SolverParams& params = {}) {
  register_all_solvers();
  return SolverRegistry::instance().make(name, params);
}

// Rotates every direction of cluster k by a Gaussian angle of `sigma_deg` degrees: a noisier cluster.
void perturb_cluster(Problem* p, int k, double sigma_deg, uint64_t seed) {
  Rng rng(seed);
  for (int j = 0; j < p->cluster_size(k); ++j) {
    Correspondence& c = p->corrs[p->cluster_begin[k] + j];
    const double a = sigma_deg * 3.14159265358979323846 / 180.0 * rng.normal();
    const double dx = std::cos(a) * c.dx - std::sin(a) * c.dy, dy = std::sin(a) * c.dx + std::cos(a) * c.dy;
    c.dx = dx;
    c.dy = dy;
  }
}

TEST(PvnetVoting, VotedKeypointsAreTheTrueProjectionsAtZeroNoise) {
  for (uint64_t i = 0; i < 10; ++i) {
    const Problem p = vector_problem(0.0, 0.0, i);
    for (double window : {-1.0, 0.1}) {
      const std::vector<KeypointVote> votes = vote_keypoints(p, PvnetVotingOptions{}, window);
      ASSERT_EQ(votes.size(), 8u);
      for (int k = 0; k < 8; ++k) {
        ASSERT_TRUE(votes[k].valid) << votes[k].message;
        EXPECT_LT((votes[k].point - true_projection(p, k)).norm(), 1e-6)
            << "problem " << i << " keypoint " << k;
        EXPECT_EQ(votes[k].inliers, 200) << "every exact line votes for the keypoint";
        if (window >= 0) {
          EXPECT_LT(votes[k].covariance.norm(), 1e-10);
        }
      }
    }
  }
}

TEST(PvnetVoting, BothSolversRecoverThePoseAtZeroNoise) {
  for (const char* name : {"pvnet-voting", "pvnet-uncertainty"}) {
    const auto solver = make(name);
    EXPECT_TRUE(solver->accepts(CorrType::kVector));
    EXPECT_FALSE(solver->accepts(CorrType::kPoint));
    for (uint64_t i = 0; i < 10; ++i) {
      const Problem p = vector_problem(0.0, 0.0, i);
      const Estimate e = timed_solve(*solver, p);
      ASSERT_TRUE(e.success) << name << ": " << e.message;
      expect_proper_pose(e);
      EXPECT_LT(err3d(p, e), 1e-8) << name << " problem " << i;
      EXPECT_EQ(e.inliers, 1600);
    }
  }
}

TEST(PvnetVoting, CovarianceGrowsWithTheNoise) {
  double previous = -1;
  for (double sigma : {0.5, 2.0, 8.0, 20.0}) {
    std::vector<double> spreads;
    for (uint64_t i = 0; i < 20; ++i) {
      for (const KeypointVote& v : vote_keypoints(vector_problem(sigma, 0.0, i), PvnetVotingOptions{}, 0.1)) {
        ASSERT_TRUE(v.valid) << v.message;
        EXPECT_GE(v.covariance.eigenvalues().real().minCoeff(), -1e-9)
            << "a covariance is positive semidefinite";
        spreads.push_back(std::sqrt(v.covariance.trace()));
      }
    }
    // The median, since far intersections of near-parallel lines give a heavy tail.
    const double median = quantile(spreads, 0.5);
    EXPECT_GT(median, previous) << "sigma " << sigma;
    previous = median;
  }
}

TEST(PvnetVoting, IsDeterministicAndDrawsFromTheProblemSeed) {
  Problem p = vector_problem(5.0, 0.2, 1);
  const std::vector<KeypointVote> a = vote_keypoints(p, PvnetVotingOptions{}, 0.1);
  const std::vector<KeypointVote> b = vote_keypoints(p, PvnetVotingOptions{}, 0.1);
  p.seed ^= 1;
  const std::vector<KeypointVote> c = vote_keypoints(p, PvnetVotingOptions{}, 0.1);
  int differ = 0;
  for (int k = 0; k < 8; ++k) {
    EXPECT_EQ(a[k].point, b[k].point);
    EXPECT_EQ(a[k].covariance, b[k].covariance);
    differ += a[k].covariance != c[k].covariance;
  }
  EXPECT_GT(differ, 0) << "another seed draws other hypotheses";
}

TEST(PvnetUncertainty, MahalanobisWeightingDownweightsANoisyCluster) {
  // Keypoint 2's directions get 15 degrees of extra angular noise; its covariance must grow, and the weighted
  // estimate must leave the unweighted one (same votes, equal covariances) and beat it on average.
  const PvnetUncertaintyOptions options;
  constexpr int kNoisy = 2;
  double err_weighted = 0, err_equal = 0;
  int larger = 0;
  for (uint64_t i = 0; i < 30; ++i) {
    Problem p = vector_problem(1.0, 0.0, 100 + i);
    perturb_cluster(&p, kNoisy, 15.0, 7 + i);
    const std::vector<KeypointVote> votes = vote_keypoints(p, options.voting, options.ratio_window);
    double max_other = 0;
    for (int k = 0; k < 8; ++k)
      if (k != kNoisy) max_other = std::max(max_other, votes[k].covariance.trace());
    larger += votes[kNoisy].covariance.trace() > max_other;

    std::vector<KeypointVote> equal = votes;
    for (KeypointVote& v : equal) v.covariance = Eigen::Matrix2d::Identity();
    const Estimate w = uncertainty_pnp(p.camera, p.keypoints_obj, votes, options);
    const Estimate e = uncertainty_pnp(p.camera, p.keypoints_obj, equal, options);
    ASSERT_TRUE(w.success && e.success) << w.message << e.message;
    EXPECT_GT((w.t - e.t).norm() + (w.R - e.R).norm(), 1e-6)
        << "problem " << i << ": the weighting changed nothing";
    err_weighted += err3d(p, w);
    err_equal += err3d(p, e);
  }
  EXPECT_GE(larger, 28) << "of 30, the noisy keypoint has the largest covariance";
  EXPECT_LT(err_weighted, 0.5 * err_equal);  // measured 0.061 against 1.83 (sums over the 30 problems)
}

TEST(PvnetUncertainty, SingularAndUnusableCovariances) {
  const Problem p = vector_problem(2.0, 0.0, 5);
  const PvnetUncertaintyOptions options;
  std::vector<KeypointVote> votes = vote_keypoints(p, options.voting, options.ratio_window);
  const Estimate reference = uncertainty_pnp(p.camera, p.keypoints_obj, votes, options);
  ASSERT_TRUE(reference.success);

  votes[0].covariance = Eigen::Matrix2d::Zero();  // singular: the floor makes it heaviest
  votes[1].covariance << 400, 0, 0, 0;            // rank one
  votes[2].covariance.setConstant(std::numeric_limits<double>::quiet_NaN());  // unusable: left out
  votes[3].covariance << 1, 2, 2, -50;                                        // not a covariance: left out
  const Estimate e = uncertainty_pnp(p.camera, p.keypoints_obj, votes, options);
  ASSERT_TRUE(e.success) << e.message;
  expect_proper_pose(e);
  EXPECT_LT(err3d(p, e), 0.05);

  for (int k = 2; k < 8; ++k) votes[k].covariance.setConstant(std::numeric_limits<double>::quiet_NaN());
  const Estimate f = uncertainty_pnp(p.camera, p.keypoints_obj, votes, options);
  EXPECT_FALSE(f.success);
  EXPECT_NE(f.message.find("2 keypoints voted, PnP needs 4"), std::string::npos) << f.message;
}

class PvnetDegenerate : public ::testing::TestWithParam<std::string> {};

TEST_P(PvnetDegenerate, ParallelZeroAndEmptyClustersAreFailedKeypoints) {
  const auto solver = make(GetParam());
  Problem p = vector_problem(1.0, 0.0, 11);
  for (int j = 0; j < p.cluster_size(1); ++j)
    p.corrs[p.cluster_begin[1] + j].dx = 1, p.corrs[p.cluster_begin[1] + j].dy = 0;
  for (int j = 0; j < p.cluster_size(4); ++j)
    p.corrs[p.cluster_begin[4] + j].dx = 0, p.corrs[p.cluster_begin[4] + j].dy = 0;
  // Cluster 6 keeps one cell only.
  p.corrs.erase(p.corrs.begin() + p.cluster_begin[6] + 1, p.corrs.begin() + p.cluster_begin[7]);
  p.is_outlier.resize(p.corrs.size());
  p.cluster_begin[7] = p.cluster_begin[6] + 1;
  p.cluster_begin[8] = static_cast<int>(p.corrs.size());
  ASSERT_EQ(p.validate(), "");

  const std::vector<KeypointVote> votes = vote_keypoints(p, PvnetVotingOptions{}, 0.1);
  EXPECT_FALSE(votes[1].valid);
  EXPECT_NE(votes[1].message.find("parallel"), std::string::npos) << votes[1].message;
  EXPECT_FALSE(votes[4].valid);
  EXPECT_EQ(votes[4].cells, 0);
  EXPECT_FALSE(votes[6].valid);
  EXPECT_NE(votes[6].message.find("fewer than 2 cells"), std::string::npos) << votes[6].message;

  const Estimate e = timed_solve(*solver, p);
  ASSERT_TRUE(e.success) << e.message;
  expect_proper_pose(e);
  EXPECT_LT(err3d(p, e), 0.02) << "five good keypoints still fix the pose";

  // An empty cluster (which validate() refuses) reaches solve() directly without harm.
  Problem q = vector_problem(1.0, 0.0, 12);
  q.corrs.erase(q.corrs.begin() + q.cluster_begin[3], q.corrs.begin() + q.cluster_begin[4]);
  for (int k = 4; k <= 8; ++k) q.cluster_begin[k] -= 200;
  q.is_outlier.resize(q.corrs.size());
  EXPECT_FALSE(timed_solve(*solver, q).success);
  const Estimate direct = solver->solve(q);
  ASSERT_TRUE(direct.success) << direct.message;
  EXPECT_LT(err3d(q, direct), 0.02);
}

TEST_P(PvnetDegenerate, TooFewVotedKeypointsIsAFailure) {
  const auto solver = make(GetParam());
  Problem p = vector_problem(1.0, 0.0, 13);
  for (int k = 0; k < 5; ++k)
    for (int j = 0; j < p.cluster_size(k); ++j)
      p.corrs[p.cluster_begin[k] + j].dx = 0, p.corrs[p.cluster_begin[k] + j].dy = 1;
  const Estimate e = timed_solve(*solver, p);
  EXPECT_FALSE(e.success);
  EXPECT_NE(e.message.find("3 keypoints voted, PnP needs 4"), std::string::npos) << e.message;
}

TEST_P(PvnetDegenerate, AllOutlierClusterGivesAFinitePose) {
  const auto solver = make(GetParam());
  for (uint64_t i = 0; i < 10; ++i) {
    Problem p = vector_problem(1.0, 0.0, 20 + i);
    Rng rng(i);
    for (int j = 0; j < p.cluster_size(5); ++j) {
      const double a = rng.uniform(0, 2 * 3.14159265358979323846);
      p.corrs[p.cluster_begin[5] + j].dx = std::cos(a);
      p.corrs[p.cluster_begin[5] + j].dy = std::sin(a);
    }
    const Estimate e = timed_solve(*solver, p);
    if (e.success) {
      expect_proper_pose(e);
    } else {
      EXPECT_FALSE(e.message.empty());
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Solvers, PvnetDegenerate, ::testing::Values("pvnet-voting", "pvnet-uncertainty"),
                         [](const ::testing::TestParamInfo<std::string>& info) {
                           return info.param == "pvnet-voting" ? std::string("voting")
                                                               : std::string("uncertainty");
                         });

TEST(PvnetUncertainty, DownweightsAnAllOutlierCluster) {
  // Random lines meet everywhere: the hypotheses near the best spread over hundreds of px, so the keypoint
  // weighs least and the weighted pose beats the unweighted pvnet-voting one.
  const auto voting = make("pvnet-voting"), uncertainty = make("pvnet-uncertainty");
  double err_voting = 0, err_uncertainty = 0;
  for (uint64_t i = 0; i < 20; ++i) {
    Problem p = vector_problem(1.0, 0.0, 40 + i);
    Rng rng(100 + i);
    for (int j = 0; j < p.cluster_size(5); ++j) {
      const double a = rng.uniform(0, 2 * 3.14159265358979323846);
      p.corrs[p.cluster_begin[5] + j].dx = std::cos(a);
      p.corrs[p.cluster_begin[5] + j].dy = std::sin(a);
    }
    const std::vector<KeypointVote> votes = vote_keypoints(p, PvnetVotingOptions{}, 0.1);
    for (int k = 0; k < 8; ++k)
      if (k != 5) {
        EXPECT_GT(votes[5].covariance.trace(), votes[k].covariance.trace()) << "problem " << i;
      }
    const Estimate a = timed_solve(*voting, p), b = timed_solve(*uncertainty, p);
    ASSERT_TRUE(a.success && b.success) << a.message << b.message;
    err_voting += err3d(p, a);
    err_uncertainty += err3d(p, b);
  }
  EXPECT_LT(err_uncertainty, 0.5 * err_voting);
}

TEST(PvnetVoting, MinInlierRatioTurnsWeakWinnersIntoFailedKeypoints) {
  PvnetVotingOptions strict;
  strict.min_inlier_ratio = 0.95;  // above what 30 % outliers leave
  const std::vector<KeypointVote> votes = vote_keypoints(vector_problem(1.0, 0.3, 2), strict);
  for (const KeypointVote& v : votes) {
    EXPECT_FALSE(v.valid);
    EXPECT_NE(v.message.find("too few to be a keypoint"), std::string::npos) << v.message;
  }
}

TEST(PvnetVoting, MinInlierRatioDropsAnAllOutlierClusterFromThePnP) {
  // Random lines give the best hypothesis at most 29 % of the cells (pvnet_voting.h); at sigma = 1 px without
  // outliers real keypoints keep nearly all. A threshold between the two turns the cluster into a failed
  // keypoint, and the other seven fix the pose.
  SolverParams params;
  params.values["min_inlier_ratio"] = "0.4";
  const auto solver = make("pvnet-voting", params), plain = make("pvnet-voting");
  double err_strict = 0, err_plain = 0;
  for (uint64_t i = 0; i < 10; ++i) {
    Problem p = vector_problem(1.0, 0.0, 60 + i);
    Rng rng(200 + i);
    for (int j = 0; j < p.cluster_size(5); ++j) {
      const double a = rng.uniform(0, 2 * 3.14159265358979323846);
      p.corrs[p.cluster_begin[5] + j].dx = std::cos(a);
      p.corrs[p.cluster_begin[5] + j].dy = std::sin(a);
    }
    PvnetVotingOptions strict;
    strict.min_inlier_ratio = 0.4;
    const std::vector<KeypointVote> votes = vote_keypoints(p, strict);
    EXPECT_FALSE(votes[5].valid);
    for (int k = 0; k < 8; ++k) {
      if (k != 5) {
        EXPECT_TRUE(votes[k].valid) << votes[k].message;
      }
    }
    const Estimate a = timed_solve(*solver, p), b = timed_solve(*plain, p);
    ASSERT_TRUE(a.success && b.success) << a.message << b.message;
    err_strict += err3d(p, a);
    err_plain += err3d(p, b);
  }
  EXPECT_LT(err_strict, 0.5 * err_plain);
}

TEST(PvnetOptions, RejectsBadValuesAndUnknownKeys) {
  auto error_of = [](const std::string& name, const SolverParams& params) {
    return testing::error_of<std::invalid_argument>([&] { make(name, params); });
  };
  SolverParams p;
  p.values["hypotheses"] = "0";
  EXPECT_EQ(error_of("pvnet-voting", p),
            "solver 'pvnet-voting': solver option 'hypotheses' 0 is out of range (allowed: 1 to 100000)");
  p.values["hypotheses"] = "64";
  EXPECT_NO_THROW(make("pvnet-voting", p));
  p.values["cosine_threshold"] = "1.5";
  EXPECT_EQ(error_of("pvnet-voting", p),
            "solver 'pvnet-voting': solver option 'cosine_threshold' 1.5 is out of range (allowed: 0 to 1)");
  SolverParams u;
  u.values["min_variance_px2"] = "0";
  EXPECT_EQ(error_of("pvnet-uncertainty", u),
            "solver 'pvnet-uncertainty': min_variance_px2 must be a finite value > 0");
  u.values["min_variance_px2"] = "0.5";
  u.values["ratio_window"] = "0.2";
  u.values["max_iterations"] = "20";
  EXPECT_NO_THROW(make("pvnet-uncertainty", u));
  u.values["start"] = "p3p";
  EXPECT_NO_THROW(make("pvnet-uncertainty", u));
  u.values["start"] = "epnp";
  EXPECT_EQ(error_of("pvnet-uncertainty", u),
            "solver 'pvnet-uncertainty': start must be 'p3p' or 'p3p+epnp', got 'epnp'");
  SolverParams typo;
  typo.values["hypothesis"] = "100";
  EXPECT_EQ(error_of("pvnet-uncertainty", typo)
                .rfind("solver 'pvnet-uncertainty' has no option 'hypothesis' (options: ", 0),
            0u)
      << error_of("pvnet-uncertainty", typo);
  PvnetVotingOptions o;
  o.min_inliers = 1;
  EXPECT_NE(o.check().find("min_inliers"), std::string::npos);
}

// Accuracy regression (tests/accuracy_regression.h): vector problems, each bound at most 1.25x the value
// measured, written beside it with its commit (at sigma 0, where the error is rounding, 1e-9); the levels of
// issue 15, (0, 0) and (15 px, 30 %), on 40 problems.
using testing::Regression;

class PvnetAccuracy : public ::testing::TestWithParam<Regression> {};

TEST_P(PvnetAccuracy, Err3dMeanWithinBound) { testing::expect_err3d_mean_within_bound(GetParam()); }

INSTANTIATE_TEST_SUITE_P(
    Levels, PvnetAccuracy,
    ::testing::Values(Regression{"pvnet-voting", 0, 0, 1e-9, 1.146e-14, CorrType::kVector,
                                 testing::kQuickSamples},  // measured 1.146e-14 at 7d94af0
                      Regression{"pvnet-uncertainty", 0, 0, 1e-9, 5.921e-15, CorrType::kVector,
                                 testing::kQuickSamples},  // measured 5.921e-15 at 7d94af0
                      Regression{"pvnet-voting", 5, 0.1, 0.0288, 0.02304,
                                 CorrType::kVector},  // measured 0.02304 at 7d94af0
                      Regression{"pvnet-uncertainty", 5, 0.1, 0.027, 0.02184,
                                 CorrType::kVector},  // measured 0.02184 at 7d94af0
                      Regression{"pvnet-voting", 20, 0.1, 0.225, 0.18015,
                                 CorrType::kVector},  // measured 0.18015 at 7d94af0
                      Regression{"pvnet-uncertainty", 20, 0.1, 0.198, 0.15850,
                                 CorrType::kVector},  // measured 0.15850 at 7d94af0
                      Regression{"pvnet-voting", 5, 0.4, 0.042, 0.03362,
                                 CorrType::kVector},  // measured 0.03362 at 7d94af0
                      Regression{"pvnet-uncertainty", 5, 0.4, 0.038, 0.03045,
                                 CorrType::kVector},  // measured 0.03045 at 7d94af0
                      Regression{"pvnet-voting", 15, 0.3, 0.164, 0.1312, CorrType::kVector,
                                 testing::kQuickSamples},  // measured 0.1312 at 7d94af0
                      Regression{"pvnet-uncertainty", 15, 0.3, 0.153, 0.1228, CorrType::kVector,
                                 testing::kQuickSamples}  // measured 0.1228 at 7d94af0
                      ),
    testing::regression_test_name);

}  // namespace
}  // namespace pnpbench
