#include "solvers/pvnet_uncertainty.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <limits>
#include <numeric>
#include <opencv2/calib3d.hpp>
#include <stdexcept>

#include "solvers/opencv_pnp.h"

namespace pnpbench {
namespace {

// Residual W (pi(R(aa) X + t) - x), W = Sigma^(-1/2) symmetric.
struct MahalanobisReprojection {
  MahalanobisReprojection(const Camera& camera, const Eigen::Vector3d& X, const Eigen::Vector2d& x,
                          const Eigen::Matrix2d& W)
      : camera_(camera), X_(X), x_(x), W_(W) {}

  template <typename T>
  bool operator()(const T* angle_axis, const T* t, T* residual) const {
    const T X[3] = {T(X_.x()), T(X_.y()), T(X_.z())};
    T p[3];
    ceres::AngleAxisRotatePoint(angle_axis, X, p);
    p[0] += t[0];
    p[1] += t[1];
    p[2] += t[2];
    if (!(p[2] > T(0))) return false;  // no projection: Ceres rejects the step
    const T u = T(camera_.fx) * p[0] / p[2] + T(camera_.cx) - T(x_.x());
    const T v = T(camera_.fy) * p[1] / p[2] + T(camera_.cy) - T(x_.y());
    residual[0] = T(W_(0, 0)) * u + T(W_(0, 1)) * v;
    residual[1] = T(W_(1, 0)) * u + T(W_(1, 1)) * v;
    return true;
  }

  Camera camera_;
  Eigen::Vector3d X_;
  Eigen::Vector2d x_;
  Eigen::Matrix2d W_;
};

bool in_front(const Estimate& est, const std::vector<Eigen::Vector3d>& keypoints_obj) {
  for (const Eigen::Vector3d& X : keypoints_obj)
    if (!((est.R * X + est.t).z() > 0)) return false;
  return true;
}

class PvnetUncertaintySolver final : public Solver {
 public:
  explicit PvnetUncertaintySolver(const PvnetUncertaintyOptions& options) : options_(options) {}
  std::string name() const override { return "pvnet-uncertainty"; }
  bool accepts(CorrType type) const override { return type == CorrType::kVector; }
  Estimate solve(const Problem& problem) const override {
    if (problem.corr_type != CorrType::kVector) throw std::invalid_argument("needs vector correspondences");
    return uncertainty_pnp(problem.camera, problem.keypoints_obj,
                           vote_keypoints(problem, options_.voting, options_.ratio_window), options_);
  }

 private:
  PvnetUncertaintyOptions options_;
};

}  // namespace

std::string PvnetUncertaintyOptions::check() const {
  const std::string err = voting.check();
  if (!err.empty()) return err;
  if (!(ratio_window >= 0 && ratio_window <= 1)) return "ratio_window must lie in [0, 1]";
  if (!(min_variance_px2 > 0) || !std::isfinite(min_variance_px2))
    return "min_variance_px2 must be a finite value > 0";
  if (max_iterations < 0) return "max_iterations must be >= 0";
  if (start != "p3p" && start != "p3p+epnp") return "start must be 'p3p' or 'p3p+epnp', got '" + start + "'";
  return "";
}

std::vector<std::string> PvnetUncertaintyOptions::keys() {
  std::vector<std::string> k = PvnetVotingOptions::keys();
  for (const char* key : {"ratio_window", "min_variance_px2", "max_iterations", "start"}) k.push_back(key);
  return k;
}

PvnetUncertaintyOptions PvnetUncertaintyOptions::from_params(const SolverParams& params) {
  PvnetUncertaintyOptions o;
  o.voting = PvnetVotingOptions::from_params(params);
  o.ratio_window = params.get_double("ratio_window", o.ratio_window, 0, 1);
  o.min_variance_px2 = params.get_double("min_variance_px2", o.min_variance_px2, 0, 1e6);
  o.max_iterations = params.get_int("max_iterations", o.max_iterations, 0, kMaxLmIterations);
  o.start = params.get_string("start", o.start);
  const std::string err = o.check();
  if (!err.empty()) throw std::invalid_argument(err);
  return o;
}

Estimate uncertainty_pnp(const Camera& camera, const std::vector<Eigen::Vector3d>& keypoints_obj,
                         const std::vector<KeypointVote>& votes, const PvnetUncertaintyOptions& options) {
  const std::string err = options.check();
  if (!err.empty()) throw std::invalid_argument("pvnet uncertainty: " + err);
  if (votes.size() != keypoints_obj.size()) throw std::invalid_argument("one vote per keypoint expected");

  // W_k = (Sigma_k + floor I)^(-1/2); certainty = trace W_k (PVNet ranks by the sum of W's first row).
  struct Weighted {
    int k;
    Eigen::Matrix2d W;
    double certainty;
  };
  std::vector<Weighted> kps;
  Estimate fail;
  int inliers = 0;
  for (size_t k = 0; k < votes.size(); ++k) {
    const KeypointVote& v = votes[k];
    if (!v.valid) {
      if (fail.message.empty()) fail.message = v.message;
      continue;
    }
    const Eigen::Matrix2d S = 0.5 * (v.covariance + v.covariance.transpose()) +
                              options.min_variance_px2 * Eigen::Matrix2d::Identity();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig;
    eig.computeDirect(S);
    const Eigen::Vector2d lambda = eig.eigenvalues();
    if (!S.allFinite() || !v.point.allFinite() || !(lambda.minCoeff() > 0)) {
      if (fail.message.empty()) fail.message = "keypoint " + std::to_string(k) + ": covariance is not usable";
      continue;
    }
    const Eigen::Matrix2d W =
        eig.eigenvectors() * lambda.cwiseSqrt().cwiseInverse().asDiagonal() * eig.eigenvectors().transpose();
    kps.push_back({static_cast<int>(k), W, W.trace()});
    inliers += v.inliers;
  }
  if (kps.size() < 4) {
    fail.message = std::to_string(kps.size()) + " keypoints voted, PnP needs 4 (" + fail.message + ")";
    return fail;
  }

  std::vector<cv::Point3d> obj;
  std::vector<cv::Point2d> img;
  auto add = [&](const Weighted& w) {
    const Eigen::Vector3d& X = keypoints_obj[w.k];
    obj.emplace_back(X.x(), X.y(), X.z());
    img.emplace_back(votes[w.k].point.x(), votes[w.k].point.y());
  };
  const cv::Mat K = camera_matrix(camera);
  std::vector<std::pair<cv::Mat, cv::Mat>> starts;
  std::vector<Weighted> ranked = kps;
  std::stable_sort(ranked.begin(), ranked.end(),
                   [](const Weighted& a, const Weighted& b) { return a.certainty > b.certainty; });
  for (int i = 0; i < 4; ++i) add(ranked[i]);
  cv::Mat rvec, tvec;
  const bool p3p_ok =
      cv::solvePnP(obj, img, K, cv::noArray(), rvec, tvec, false, cv::SOLVEPNP_P3P) && !rvec.empty();
  if (p3p_ok) starts.emplace_back(rvec.clone(), tvec.clone());
  // P3P finds no real solution on badly voted points; EPnP on every keypoint still gives a start.
  if (!p3p_ok || options.start == "p3p+epnp") {
    obj.clear();
    img.clear();
    for (const Weighted& w : kps) add(w);
    if (cv::solvePnP(obj, img, K, cv::noArray(), rvec, tvec, false, cv::SOLVEPNP_EPNP) && !rvec.empty())
      starts.emplace_back(rvec.clone(), tvec.clone());
  }
  if (starts.empty()) {
    fail.message = "P3P and EPnP on the voted keypoints failed";
    return fail;
  }

  ceres::Solver::Options solver_options;
  solver_options.minimizer_type = ceres::TRUST_REGION;
  solver_options.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  solver_options.linear_solver_type = ceres::DENSE_QR;
  solver_options.max_num_iterations = options.max_iterations;
  solver_options.num_threads = 1;
  solver_options.logging_type = ceres::SILENT;
  solver_options.minimizer_progress_to_stdout = false;
  Estimate best;
  double best_cost = std::numeric_limits<double>::infinity();
  for (const auto& start : starts) {
    // A start with a keypoint behind the camera has no residual to begin from.
    if (!in_front(estimate_from_rvec(start.first, start.second), keypoints_obj)) {
      fail.message = "the PnP start puts keypoints behind the camera";
      continue;
    }
    double aa[3], t[3];
    for (int i = 0; i < 3; ++i) {
      aa[i] = start.first.at<double>(i);
      t[i] = start.second.at<double>(i);
    }
    ceres::Problem ceres_problem;
    for (const Weighted& w : kps) {
      ceres_problem.AddResidualBlock(
          new ceres::AutoDiffCostFunction<MahalanobisReprojection, 2, 3, 3>(
              new MahalanobisReprojection(camera, keypoints_obj[w.k], votes[w.k].point, w.W)),
          nullptr, aa, t);
    }
    ceres::Solver::Summary summary;
    ceres::Solve(solver_options, &ceres_problem, &summary);
    if (!summary.IsSolutionUsable()) {
      fail.message = "Levenberg-Marquardt gave no usable solution: " + summary.message;
      continue;
    }
    Estimate est = estimate_from_rvec(cv::Mat(3, 1, CV_64F, aa), cv::Mat(3, 1, CV_64F, t));
    if (!est.R.allFinite() || !est.t.allFinite() || !in_front(est, keypoints_obj)) {
      fail.message = "the refined pose is not finite or puts keypoints behind the camera";
      continue;
    }
    if (summary.final_cost < best_cost) {
      best_cost = summary.final_cost;
      best = est;
    }
  }
  if (!best.success) return fail;
  best.inliers = inliers;
  return best;
}

std::unique_ptr<Solver> make_pvnet_uncertainty(const PvnetUncertaintyOptions& options) {
  const std::string err = options.check();
  if (!err.empty()) throw std::invalid_argument(err);
  return std::make_unique<PvnetUncertaintySolver>(options);
}

}  // namespace pnpbench
