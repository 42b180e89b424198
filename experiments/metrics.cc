#include "experiments/metrics.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <utility>

namespace pnpbench {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
}  // namespace

PoseErrors pose_errors(const Problem& problem, const Pose& est, double behind_camera_px) {
  const Pose& gt = problem.cam_from_obj;
  PoseErrors e;
  const int n = problem.num_keypoints();
  for (const Eigen::Vector3d& X : problem.keypoints_obj) {
    const Eigen::Vector3d a = est.apply(X), b = gt.apply(X);
    e.err3d += (a - b).norm();
    e.err2d_px +=
        a.z() > 0 ? (problem.camera.project(a) - problem.camera.project(b)).norm() : behind_camera_px;
  }
  e.err3d /= n * problem.diameter;
  e.err2d_px /= n;
  const double c = std::clamp(((est.R.transpose() * gt.R).trace() - 1.0) / 2.0, -1.0, 1.0);
  e.rot_deg = std::acos(c) * 180.0 / 3.14159265358979323846;
  e.trans = (est.t - gt.t).norm();
  e.trans_pct = 100.0 * e.trans / gt.t.norm();
  return e;
}

double behind_camera_penalty_px(const Camera& camera) {
  return std::hypot(static_cast<double>(camera.width), static_cast<double>(camera.height));
}

namespace {

void build_tree(std::vector<Eigen::Vector3d>::iterator lo, std::vector<Eigen::Vector3d>::iterator hi,
                int axis) {
  if (hi - lo <= 1) return;
  const auto mid = lo + (hi - lo) / 2;
  std::nth_element(lo, mid, hi,
                   [axis](const Eigen::Vector3d& a, const Eigen::Vector3d& b) { return a[axis] < b[axis]; });
  build_tree(lo, mid, (axis + 1) % 3);
  build_tree(mid + 1, hi, (axis + 1) % 3);
}

void search_tree(const Eigen::Vector3d* lo, const Eigen::Vector3d* hi, int axis, const Eigen::Vector3d& q,
                 double* best) {
  if (hi <= lo) return;
  const Eigen::Vector3d* mid = lo + (hi - lo) / 2;
  *best = std::min(*best, (q - *mid).squaredNorm());
  const double side = q[axis] - (*mid)[axis];
  const int next = (axis + 1) % 3;
  search_tree(side < 0 ? lo : mid + 1, side < 0 ? mid : hi, next, q, best);
  if (side * side < *best) search_tree(side < 0 ? mid + 1 : lo, side < 0 ? hi : mid, next, q, best);
}

}  // namespace

ObjectSurface::ObjectSurface(std::vector<Eigen::Vector3d> points)
    : points_(std::move(points)), tree_(points_) {
  build_tree(tree_.begin(), tree_.end(), 0);
}

double ObjectSurface::nearest_distance(const Eigen::Vector3d& q) const {
  double best = kInf;
  search_tree(tree_.data(), tree_.data() + tree_.size(), 0, q, &best);
  return std::sqrt(best);
}

SurfaceErrors surface_errors(const Problem& problem, const Pose& est, const ObjectSurface& surface) {
  SurfaceErrors e;
  if (surface.empty()) return e;
  const Pose& gt = problem.cam_from_obj;
  // In the truth's object frame the estimate moves x to R^T (R^ x + t^ - t): the distances are the same
  // and the true points are the surface points themselves.
  const Eigen::Matrix3d R = gt.R.transpose() * est.R;
  const Eigen::Vector3d t = gt.R.transpose() * (est.t - gt.t);
  double add = 0, adds = 0;
  for (const Eigen::Vector3d& x : surface.points()) {
    const Eigen::Vector3d y = R * x + t;
    add += (y - x).norm();
    adds += surface.nearest_distance(y);
  }
  const double scale = static_cast<double>(surface.points().size()) * problem.diameter;
  e.add = add / scale;
  e.adds = adds / scale;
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

SampleResult score(const Problem& problem, const Estimate& estimate, int64_t index, FailurePolicy policy,
                   const ObjectSurface& surface) {
  SampleResult r;
  r.index = index;
  r.success = estimate.success;
  r.invalid = estimate.invalid;
  r.inliers = estimate.inliers;
  r.ms = estimate.ms;
  if (estimate.success) {
    const Pose est = estimate.pose();
    r.errors = pose_errors(problem, est);
    Pose mirror;
    if (problem.has_ground_truth) {
      if (planar_mirror_pose(problem, &mirror)) {
        const double to_mirror = problem.pose_distance(est, mirror);
        r.flipped = to_mirror < kFlipBound && to_mirror < r.errors.err3d ? 1 : 0;
      }
      r.gross = r.errors.err3d >= kGrossBound && r.flipped != 1 ? 1 : 0;
      r.surface = surface_errors(problem, est, surface);
    }
  } else {
    // Infinitely wrong where the object is known: a miss under either policy, as in add_01d.
    if (!surface.empty()) r.surface = {kInf, kInf};
    if (policy == FailurePolicy::kFallback)
      r.errors = pose_errors(problem, fallback_pose(), behind_camera_penalty_px(problem.camera));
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
  std::vector<double> e3, e2, rot, trans, trans_abs;
  double sum3 = 0, sum2 = 0, ms = 0, spread = 0, sum_rot = 0, sum_trans = 0, sum_trans_pct = 0;
  int64_t spreads = 0;
  int64_t add = 0, rep = 0, judged = 0, flipped = 0, solved = 0, gross = 0;
  bool gross_known = true, trans_known = true, surface_known = true;
  int64_t add_surf = 0, adds_surf = 0;
  double add_auc = 0, adds_auc = 0;
  // A surface error's share of the area under its accuracy curve A(tau), tau from 0 to kAddThreshold,
  // over kAddThreshold: the exact integral of the step 1[e < tau].
  const auto auc = [](double e) { return std::max(0.0, 1.0 - e / kAddThreshold); };
  for (const SampleResult& r : results) {
    ms += r.ms;
    if (r.success && r.flipped >= 0) {
      ++judged;
      flipped += r.flipped;
    }
    if (r.success) {
      ++solved;
      if (r.gross < 0) gross_known = false;
      gross += std::max(r.gross, 0);
    }
    if (std::isnan(r.surface.add) || std::isnan(r.surface.adds)) surface_known = false;
    if (surface_known && r.success) {
      add_surf += r.surface.add < kAddThreshold ? 1 : 0;
      adds_surf += r.surface.adds < kAddThreshold ? 1 : 0;
      add_auc += auc(r.surface.add);
      adds_auc += auc(r.surface.adds);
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
    trans_abs.push_back(r.errors.trans);
    if (std::isnan(r.errors.trans)) trans_known = false;
    sum3 += r.errors.err3d;
    sum2 += r.errors.err2d_px;
    sum_rot += r.errors.rot_deg;
    sum_trans += r.errors.trans;
    sum_trans_pct += r.errors.trans_pct;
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
  s.flipped = judged && gross_known ? static_cast<double>(flipped) / static_cast<double>(judged) : kNaN;
  s.gross = solved && gross_known ? static_cast<double>(gross) / static_cast<double>(solved) : kNaN;
  s.rot_deg_mean = rot.empty() ? kNaN : sum_rot / k;
  s.rot_deg_p90 = quantile(rot, 0.9);
  s.trans_mean = trans_known && !trans_abs.empty() ? sum_trans / k : kNaN;
  s.trans_median = trans_known ? quantile(trans_abs, 0.5) : kNaN;
  s.trans_p90 = trans_known ? quantile(trans_abs, 0.9) : kNaN;
  s.trans_pct_mean = trans.empty() ? kNaN : sum_trans_pct / k;
  s.trans_pct_p90 = quantile(trans, 0.9);
  const bool surface = s.samples && surface_known;
  s.add_surf_01d = surface ? static_cast<double>(add_surf) / n : kNaN;
  s.adds_surf_01d = surface ? static_cast<double>(adds_surf) / n : kNaN;
  s.add_surf_auc = surface ? add_auc / n : kNaN;
  s.adds_surf_auc = surface ? adds_auc / n : kNaN;

  std::vector<double> times;
  times.reserve(results.size());
  for (const SampleResult& r : results) times.push_back(r.ms);
  s.ms_median = quantile(std::move(times), 0.5);
  return s;
}

}  // namespace pnpbench
