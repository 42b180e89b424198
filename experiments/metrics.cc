#include "experiments/metrics.h"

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
  int64_t add = 0, rep = 0;
  for (const SampleResult& r : results) {
    ms += r.ms;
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
  return s;
}

}  // namespace pnpbench
