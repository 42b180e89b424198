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
  double trans = 0;      // ||t^ - t||, in the scene's units
};

// `behind_camera_px` is what a keypoint that the pose puts at depth <= 0 adds to err2d_px: it has no
// projection. Infinite by default, so that a raw pose behind the camera shows as such; score() gives the
// fallback pose behind_camera_penalty_px instead, so that a fallback level's means and medians stay finite.
PoseErrors pose_errors(const Problem& problem, const Pose& estimate,
                       double behind_camera_px = std::numeric_limits<double>::infinity());
// The image's diagonal, sqrt(width^2 + height^2) px: a keypoint nowhere in the image counts as far off as
// one can be while still in it.
double behind_camera_penalty_px(const Camera& camera);

// Points of an object's surface (synth/scene.h, surface_points), with a k-d tree of them for ADD-S's
// nearest-point searches. Default-constructed: the object is unknown.
class ObjectSurface {
 public:
  ObjectSurface() = default;
  explicit ObjectSurface(std::vector<Eigen::Vector3d> points);
  bool empty() const { return points_.empty(); }
  const std::vector<Eigen::Vector3d>& points() const { return points_; }
  // The smallest distance from q to a point, exactly as a scan of them would give it.
  double nearest_distance(const Eigen::Vector3d& q) const;

 private:
  std::vector<Eigen::Vector3d> points_;  // as given: the order the sums run in
  std::vector<Eigen::Vector3d> tree_;    // an implicit k-d tree: a range's middle splits it on axis depth % 3
};

// ADD and ADD-S (Hinterstoisser et al. 2012) on the points of the object's surface, over the diameter d:
// with (R, t) the truth and (R^, t^) the estimate, add = mean_x ||R^ x + t^ - (R x + t)|| / d and
// adds = mean_x min_y ||R^ x + t^ - (R y + t)|| / d, x and y over the points. NaN, both, when `surface` is
// empty.
struct SurfaceErrors {
  double add = std::numeric_limits<double>::quiet_NaN();
  double adds = std::numeric_limits<double>::quiet_NaN();
};
SurfaceErrors surface_errors(const Problem& problem, const Pose& estimate, const ObjectSurface& surface);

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

// A solved estimate of a planar target is flipped when its mean keypoint distance to the mirror pose, over
// the diameter, is below kFlipBound (an ADD-0.1d hit of the mirror pose) and below its err3d. It is gross
// when its err3d is at least kGrossBound (an ADD-0.1d miss) and it is not flipped, for every scene.
constexpr double kFlipBound = 0.1;
constexpr double kGrossBound = 0.1;
// The accuracy threshold of add_01d and the ADD(-S) columns, and the upper end of the ADD(-S) AUC, over the
// diameter.
constexpr double kAddThreshold = 0.1;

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
  // A solved problem of a planar target: 1 when the estimate is flipped (kFlipBound), else 0; -1 for a
  // failure, a problem without ground truth, a target that is not planar, or a part of before this rule.
  int flipped = -1;
  // A solved problem: 1 when the estimate is gross (kGrossBound), else 0; -1 for a failure, a problem
  // without ground truth, or a part of before the column (unknown).
  int gross = -1;
  // A solved problem's surface_errors; infinite for a failure (a miss under either policy, as in add_01d);
  // NaN where the object is unknown (no surface, no ground truth, a part of before the columns).
  SurfaceErrors surface;
};

// `surface`: the problem's object's, empty where the object is unknown.
SampleResult score(const Problem& problem, const Estimate& estimate, int64_t index, FailurePolicy policy,
                   const ObjectSurface& surface = ObjectSurface());

struct LevelSummary {
  int64_t samples = 0, failures = 0;
  int64_t invalid = 0;  // poses that broke the validity rule: failures under kChecked, successes under kRaw
  double err3d_mean = 0, err3d_median = 0, err3d_q25 = 0, err3d_q75 = 0;
  double err2d_mean_px = 0, err2d_median_px = 0, rot_deg_median = 0, trans_pct_median = 0;
  double add_01d = 0, rep_5px = 0, ms_per_solve = 0;
  double repeat_spread = 0;  // mean of the finite per-problem spreads; NaN when there is none
  // The fraction of the solved problems that are flipped (SampleResult::flipped); NaN when none was judged
  // (not a planar target, or nothing solved) or when a solved problem's gross is unknown.
  double flipped = 0;
  // The standard metrics beside err3d (docs/reference.md, "The summary CSV"). gross: the fraction of the
  // solved problems that are gross, NaN when nothing was solved or one's is unknown. The rotation and
  // translation statistics run over the problems the error statistics take (the policy's), NaN where a
  // value is unknown (a part of before trans). The ADD(-S) accuracies and AUCs run over all samples, a
  // failure a miss as in add_01d; NaN where a problem's surface errors are unknown.
  double gross = 0;
  double rot_deg_mean = 0, rot_deg_p90 = 0;
  double trans_mean = 0, trans_median = 0, trans_p90 = 0;
  double trans_pct_mean = 0, trans_pct_p90 = 0;
  double add_surf_01d = 0, adds_surf_01d = 0, add_surf_auc = 0, adds_surf_auc = 0;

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
