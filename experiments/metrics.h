// The metrics of docs/protocol.md, per estimate and aggregated over a sweep level.
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "solvers/solver.h"
#include "synth/problem.h"

namespace pnpbench {

struct PoseErrors {
  double err3d = 0;      // mean over keypoints of ||R^ p + t^ - (R p + t)||, over the diameter (the paper's)
  double err2d_px = 0;   // mean reprojection error of the keypoints, px
  double rot_deg = 0;    // geodesic rotation error
  double trans_pct = 0;  // ||t^ - t|| / ||t||, in %
};

PoseErrors pose_errors(const Problem& problem, const Pose& estimate);

// The planar ambiguity (docs/reference.md, "The summary CSV", `flipped`). When the problem's keypoints are
// coplanar (a planar target: their covariance's smallest eigenvalue at most 1e-12 of its largest), sets
// *mirror to the second pose that explains the truth's noise-free projections almost as well, and returns
// true; else returns false. With c the keypoints' centroid, n their plane's unit normal (object frame) and
// v the unit line of sight to the centroid under the truth (R, t) (camera frame), the mirror rotation is
// R' = (I - 2 v v^T) R (I - 2 n n^T): the plane's normal rotated by 180 degrees about the line of sight, its
// in-plane directions reflected in the plane normal to the line of sight, which leaves the target's image
// unchanged to first order about c (the two solutions of IPPE, Collins and Bartoli 2014). Its translation t'
// is the least-squares solution of the truth's normalised projections x_k under R' (the linear equations
// x_k × (R' X_k + t') = 0 of its first two rows, as IPPE computes it). A target facing the camera
// (n parallel to v) has R' = R.
bool planar_mirror_pose(const Problem& problem, Pose* mirror);

// How a failed solve enters the aggregates. kExclude: left out of every error statistic, counted in
// `failures`, and a miss for ADD-0.1d and REP-5px. kFallback: the reference implementation's substitute
// pose R = I, t = (0, 0, 1) is scored like any estimate (still counted in `failures`).
enum class FailurePolicy { kExclude, kFallback };
FailurePolicy parse_failure_policy(const std::string& s);
std::string to_string(FailurePolicy policy);
Pose fallback_pose();

// One solve of one problem, as a shard file stores it.
struct SampleResult {
  int64_t index = 0;
  bool success = false;
  bool invalid = false;  // the solver's pose broke the validity rule (Estimate::invalid)
  PoseErrors errors;     // of the estimate, or of the fallback pose under kFallback; unset otherwise
  int inliers = -1;
  double ms = 0;
  // Repeatability: mean pairwise pose distance (mean keypoint 3D distance over the diameter) between the
  // repeats' estimates; NaN without repeats or with fewer than two successful repeats.
  double spread = std::numeric_limits<double>::quiet_NaN();
  // A solved problem of a planar target: 1 when the estimate is nearer (pose_distance) its mirror pose
  // (planar_mirror_pose) than the truth, else 0; -1 for a failure, a problem without ground truth or a
  // target that is not planar.
  int flipped = -1;
};

SampleResult score(const Problem& problem, const Estimate& estimate, int64_t index, FailurePolicy policy);

struct LevelSummary {
  int64_t samples = 0, failures = 0;
  int64_t invalid = 0;  // poses that broke the validity rule: failures under kChecked, successes under kRaw
  double err3d_mean = 0, err3d_median = 0, err3d_q25 = 0, err3d_q75 = 0;
  double err2d_mean_px = 0, err2d_median_px = 0, rot_deg_median = 0, trans_pct_median = 0;
  double add_01d = 0, rep_5px = 0, ms_per_solve = 0;
  double repeat_spread = 0;  // mean of the finite per-problem spreads; NaN when there is none
  // The fraction of the solved problems that are flipped (SampleResult::flipped); NaN when none was judged
  // (not a planar target, or nothing solved).
  double flipped = 0;

  // Accuracy against time (issue 37): the median wall time per solve, over every solve of the level (failures
  // included, as ms_per_solve); NaN without problems.
  double ms_median = 0;
};

// `results` must be sorted by index; the sums run in that order so that the numbers do not depend on how
// the work was split. Statistics with no contributing sample are NaN.
LevelSummary summarize(const std::vector<SampleResult>& results, FailurePolicy policy);

// Linear-interpolation quantile (the default of numpy and R type 7) of unsorted values; NaN when empty.
double quantile(std::vector<double> values, double q);

}  // namespace pnpbench
