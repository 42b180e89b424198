// PVNet's uncertainty-driven PnP (Peng et al., "PVNet", CVPR 2019, section 3.2): RANSAC voting gives each
// keypoint a mean and a 2x2 covariance Sigma from its inlier-ratio-weighted hypotheses; P3P on the 4 most
// certain keypoints (and EPnP on all, see `start`) starts Levenberg-Marquardt (Ceres, angle-axis + t) on
// sum_k |Sigma_k^(-1/2) (pi(R X_k + t) - x_k)|^2. Assumes vector correspondences; drops failed keypoints.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "solvers/pvnet_voting.h"

namespace pnpbench {

struct PvnetUncertaintyOptions {
  PvnetVotingOptions voting;
  double ratio_window = 0.1;  // hypotheses more than this below the best inlier ratio get weight 0 (PVNet)
  // Added to Sigma before Sigma^(-1/2): exact keypoints have Sigma = 0, which PVNet answers with weight 0 for
  // that keypoint (the most certain one!); a floor keeps them the heaviest without dividing by zero.
  double min_variance_px2 = 0.01;
  int max_iterations = 100;  // Levenberg-Marquardt
  // Where Levenberg-Marquardt starts. "p3p": PVNet's P3P on the 4 most certain keypoints (EPnP on all when
  // P3P has no solution). "p3p+epnp": from that and from EPnP on all keypoints, keeping the lower final cost;
  // at high noise a P3P start on four noisy points sometimes leads LM to a far-away pose (vector noise sweep,
  // seed 2020, sigma 30 px: 2 problems in 2000 end at t_z = 32 and 1800 instead of 4.6 and 7.8, which lift
  // the level's mean error from 0.23 to 0.69).
  std::string start = "p3p+epnp";
  std::string check() const;
  static std::vector<std::string> keys();
  static PvnetUncertaintyOptions from_params(const SolverParams& params);
};

// The pose from voted keypoints with covariances (votes[k] for keypoints_obj[k]; invalid votes are skipped).
// Fails, with a message, when fewer than 4 keypoints are valid or the optimisation yields no usable pose.
Estimate uncertainty_pnp(const Camera& camera, const std::vector<Eigen::Vector3d>& keypoints_obj,
                         const std::vector<KeypointVote>& votes, const PvnetUncertaintyOptions& options);

std::unique_ptr<Solver> make_pvnet_uncertainty(const PvnetUncertaintyOptions& options);

}  // namespace pnpbench
