#include "experiments/metrics.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace pnpbench {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
}

PoseErrors pose_errors(const Problem& problem, const Pose& est) {
  const Pose& gt = problem.cam_from_obj;
  PoseErrors e;
  const int n = problem.num_keypoints();
  for (const Eigen::Vector3d& X : problem.keypoints_obj) {
    const Eigen::Vector3d a = est.apply(X), b = gt.apply(X);
    e.err3d += (a - b).norm();
    // A keypoint behind the camera has no projection; its 2D error is infinite.
    e.err2d_px += a.z() > 0 ? (problem.camera.project(a) - problem.camera.project(b)).norm()
                            : std::numeric_limits<double>::infinity();
  }
  e.err3d /= n * problem.diameter;
  e.err2d_px /= n;
  const double c = std::clamp(((est.R.transpose() * gt.R).trace() - 1.0) / 2.0, -1.0, 1.0);
  e.rot_deg = std::acos(c) * 180.0 / 3.14159265358979323846;
  e.trans_pct = 100.0 * (est.t - gt.t).norm() / gt.t.norm();
  return e;
}

bool planar_mirror_pose(const Problem& problem, Pose* mirror) {
  const int n = problem.num_keypoints();
  if (n < 3) return false;
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& X : problem.keypoints_obj) c += X;
  c /= n;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3d& X : problem.keypoints_obj) cov += (X - c) * (X - c).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);  // eigenvalues ascending
  const Eigen::Vector3d ev = eig.eigenvalues();
  // Collinear points have no plane; points off any plane have no mirror pose.
  if (!(ev(2) > 0) || !(ev(1) > 1e-12 * ev(2)) || ev(0) > 1e-12 * ev(2)) return false;
  const Eigen::Vector3d normal = eig.eigenvectors().col(0).normalized();
  const Pose& gt = problem.cam_from_obj;
  const Eigen::Vector3d centre = gt.apply(c);
  if (!(centre.z() > 0)) return false;
  const Eigen::Vector3d v = centre.normalized();
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  mirror->R = (I - 2 * v * v.transpose()) * gt.R * (I - 2 * normal * normal.transpose());
  // t' minimises sum_k |A_k (R' X_k + t')|^2, A_k = [1 0 -u_k; 0 1 -w_k], (u_k, w_k) the truth's normalised
  // projection of X_k.
  Eigen::Matrix3d AtA = Eigen::Matrix3d::Zero();
  Eigen::Vector3d Atb = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& X : problem.keypoints_obj) {
    const Eigen::Vector3d p = gt.apply(X);
    Eigen::Matrix<double, 2, 3> A;
    A << 1, 0, -p.x() / p.z(), 0, 1, -p.y() / p.z();
    AtA += A.transpose() * A;
    Atb -= A.transpose() * (A * (mirror->R * X));
  }
  mirror->t = AtA.ldlt().solve(Atb);
  return mirror->t.allFinite();
}

FailurePolicy parse_failure_policy(const std::string& s) {
  if (s == "exclude") return FailurePolicy::kExclude;
  if (s == "fallback") return FailurePolicy::kFallback;
  throw std::invalid_argument("unknown failure_policy '" + s + "' (expected 'exclude' or 'fallback')");
}

std::string to_string(FailurePolicy policy) {
  return policy == FailurePolicy::kExclude ? "exclude" : "fallback";
}

Pose fallback_pose() {
  Pose p;
  p.t = Eigen::Vector3d(0, 0, 1);
  return p;
}

SampleResult score(const Problem& problem, const Estimate& estimate, int64_t index, FailurePolicy policy) {
  SampleResult r;
  r.index = index;
  r.success = estimate.success;
  r.invalid = estimate.invalid;
  r.inliers = estimate.inliers;
  r.ms = estimate.ms;
  if (estimate.success) {
    r.errors = pose_errors(problem, estimate.pose());
    Pose mirror;
    if (problem.has_ground_truth && planar_mirror_pose(problem, &mirror)) {
      const Pose est = estimate.pose();
      r.flipped =
          problem.pose_distance(est, mirror) < problem.pose_distance(est, problem.cam_from_obj) ? 1 : 0;
    }
  } else if (policy == FailurePolicy::kFallback) {
    r.errors = pose_errors(problem, fallback_pose());
  }
  return r;
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return kNaN;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos));
  const size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

LevelSummary summarize(const std::vector<SampleResult>& results, FailurePolicy policy) {
  LevelSummary s;
  s.samples = static_cast<int64_t>(results.size());
  std::vector<double> e3, e2, rot, trans;
  double sum3 = 0, sum2 = 0, ms = 0, spread = 0;
  int64_t spreads = 0;
  int64_t add = 0, rep = 0, judged = 0, flipped = 0;
  for (const SampleResult& r : results) {
    ms += r.ms;
    if (r.success && r.flipped >= 0) {
      ++judged;
      flipped += r.flipped;
    }
    if (std::isfinite(r.spread)) {
      spread += r.spread;
      ++spreads;
    }
    if (!r.success) ++s.failures;
    if (r.invalid) ++s.invalid;
    if (!r.success && policy == FailurePolicy::kExclude) continue;
    e3.push_back(r.errors.err3d);
    e2.push_back(r.errors.err2d_px);
    rot.push_back(r.errors.rot_deg);
    trans.push_back(r.errors.trans_pct);
    sum3 += r.errors.err3d;
    sum2 += r.errors.err2d_px;
    if (r.success && r.errors.err3d < 0.1) ++add;
    if (r.success && r.errors.err2d_px < 5.0) ++rep;
  }
  const double k = static_cast<double>(e3.size());
  s.err3d_mean = e3.empty() ? kNaN : sum3 / k;
  s.err2d_mean_px = e2.empty() ? kNaN : sum2 / k;
  s.err3d_median = quantile(e3, 0.5);
  s.err3d_q25 = quantile(e3, 0.25);
  s.err3d_q75 = quantile(e3, 0.75);
  s.err2d_median_px = quantile(e2, 0.5);
  s.rot_deg_median = quantile(rot, 0.5);
  s.trans_pct_median = quantile(trans, 0.5);
  const double n = static_cast<double>(s.samples);
  s.add_01d = s.samples ? static_cast<double>(add) / n : kNaN;
  s.rep_5px = s.samples ? static_cast<double>(rep) / n : kNaN;
  s.ms_per_solve = s.samples ? ms / n : kNaN;
  s.repeat_spread = spreads ? spread / static_cast<double>(spreads) : kNaN;
  s.flipped = judged ? static_cast<double>(flipped) / static_cast<double>(judged) : kNaN;

  std::vector<double> times;
  times.reserve(results.size());
  for (const SampleResult& r : results) times.push_back(r.ms);
  s.ms_median = quantile(std::move(times), 0.5);
  return s;
}

}  // namespace pnpbench
