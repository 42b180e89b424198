// PVNet's RANSAC voting (Peng et al., "PVNet: Pixel-wise Voting Network for 6DoF Pose Estimation", 2019):
// per keypoint, the hypothesis most cells point at within acos(cosine_threshold), refit by least squares
// over its voters' lines; pvnet-voting then runs EPnP + Levenberg-Marquardt on the voted keypoints.
// Assumes vector correspondences: (dx, dy) a direction from the cell (any norm; (0, 0) = no direction).
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "solvers/registry.h"
#include "solvers/solver.h"

namespace pnpbench {

struct PvnetVotingOptions {
  int hypotheses = 512;            // per keypoint; each the intersection of two random cells' lines
  double cosine_threshold = 0.99;  // a cell votes when cos(its direction, hypothesis - cell) exceeds this
  // A winner supported by fewer than this fraction of its cluster's cells is no keypoint. PVNet has no such
  // test (0). Measured with seed 99, 300 problems per level: an all-outlier cluster still gives its best
  // hypothesis 10-29 % of the cells (median 17.5 %), while real keypoints at sigma 30 px and 10 % outliers
  // keep 23.5-93.5 %, and at sigma 30 px with 50 % outliers 14.5-56.5 %: no threshold separates them, so
  // pvnet-uncertainty's covariance (which grows to hundreds of px for random lines) is the defence.
  double min_inlier_ratio = 0.0;
  int min_inliers = 3;  // and at least this many voters, so that the refit has lines to meet
  std::string check() const;
  static std::vector<std::string> keys();
  static PvnetVotingOptions from_params(const SolverParams& params);
};

// The vote of one keypoint. When `valid` is false, point, mean and covariance are unset.
struct KeypointVote {
  bool valid = false;
  std::string message;                              // why it is not valid
  Eigen::Vector2d point = Eigen::Vector2d::Zero();  // winner refit over its voters' lines, px
  int cells = 0;                                    // cells of the cluster with a direction
  int inliers = 0;                                  // voters of the winner
  double inlier_ratio = 0;                          // inliers / cells
  // With the distribution requested (PVNet's estimate_voting_distribution_with_mean): the covariance of the
  // hypotheses about `point`, each weighted by its inlier ratio, zero weight more than `ratio_window` below
  // the best one.
  Eigen::Matrix2d covariance = Eigen::Matrix2d::Zero();
};

// Votes every keypoint of `problem`. Keypoint k draws its hypotheses from derive_seed(problem.seed, ., k),
// so the result is a function of the problem and the options. ratio_window < 0: no covariance.
std::vector<KeypointVote> vote_keypoints(const Problem& problem, const PvnetVotingOptions& options,
                                         double ratio_window = -1);

std::unique_ptr<Solver> make_pvnet_voting(const PvnetVotingOptions& options);

// Registers pvnet-voting and pvnet-uncertainty.
void register_pvnet_solvers(SolverRegistry& registry);

}  // namespace pnpbench
