#include "solvers/lm_refine.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cfloat>
#include <chrono>
#include <cmath>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <stdexcept>

#include "solvers/opencv_pnp.h"

namespace pnpbench {

std::string LmRefineOptions::check() const {
  if (loss != "cauchy" && loss != "huber" && loss != "none") return "lm_loss must be cauchy, huber or none";
  if (!(scale_px > 0)) return "lm_scale_px must be > 0";
  if (max_iterations < 1) return "lm_iterations must be at least 1";
  if (final_step != "tukey" && final_step != "inliers" && final_step != "none")
    return "lm_final must be tukey, inliers or none";
  if (backend != "ceres" && backend != "opencv-lm" && backend != "opencv-vvs")
    return "lm_backend must be ceres, opencv-lm or opencv-vvs";
  return "";
}

LmRefineOptions LmRefineOptions::from_params(const SolverParams& params) {
  LmRefineOptions o;
  o.loss = params.get_string("lm_loss", o.loss);
  o.scale_px = params.get_double("lm_scale_px", o.scale_px, 0, kMaxThresholdPx);
  o.max_iterations = params.get_int("lm_iterations", o.max_iterations, 1, kMaxLmIterations);
  o.final_step = params.get_string("lm_final", o.final_step);
  o.backend = params.get_string("lm_backend", o.backend);
  // OpenCV's refiners minimise plain least squares with no final step: a loss or step asked of them would
  // be silently ignored.
  if (o.backend != "ceres")
    for (const char* key : {"lm_loss", "lm_final"})
      if (params.has(key))
        throw std::invalid_argument(std::string(key) + " is the Ceres refinement's; lm_backend " + o.backend +
                                    " has none (its options: lm_scale_px, lm_iterations)");
  const std::string err = o.check();
  if (!err.empty()) throw std::invalid_argument(err);
  return o;
}

namespace {

struct ReprojectionResidual {
  ReprojectionResidual(const Eigen::Vector3d& X, const Eigen::Vector2d& uv, const Camera& cam)
      : X_(X), uv_(uv), fx_(cam.fx), fy_(cam.fy), cx_(cam.cx), cy_(cam.cy) {}
  template <typename T>
  bool operator()(const T* const aa, const T* const t, T* residual) const {
    const T X[3] = {T(X_.x()), T(X_.y()), T(X_.z())};
    T p[3];
    ceres::AngleAxisRotatePoint(aa, X, p);
    p[0] += t[0];
    p[1] += t[1];
    p[2] += t[2];
    residual[0] = T(fx_) * p[0] / p[2] + T(cx_) - T(uv_.x());
    residual[1] = T(fy_) * p[1] / p[2] + T(cy_) - T(uv_.y());
    return true;
  }
  Eigen::Vector3d X_;
  Eigen::Vector2d uv_;
  double fx_, fy_, cx_, cy_;
};

class LmRefinedSolver final : public Solver {
 public:
  LmRefinedSolver(std::unique_ptr<Solver> base, const LmRefineOptions& options)
      : base_(std::move(base)), options_(options) {}
  std::string name() const override { return base_->name() + kLmSuffix; }
  bool accepts(CorrType type) const override { return type == CorrType::kPoint && base_->accepts(type); }
  bool refines_a_base() const override { return true; }
  Estimate solve(const Problem& problem) const override {
    return refine_pose_lm(problem, base_->solve(problem), options_);
  }

 protected:
  // The base solver keeps its batched path (a network's batched inference) and obeys the same validity
  // rule: under kChecked an invalid base pose is a failure, never refined. Refinement runs per problem.
  std::vector<Estimate> do_solve_batch(const std::vector<const Problem*>& problems, int threads,
                                       PoseValidity validity) const override {
    return do_refine_batch(problems, base_->solve_batch(problems, threads, validity), threads);
  }
  std::vector<Estimate> do_refine_batch(const std::vector<const Problem*>& problems,
                                        std::vector<Estimate> out, int threads) const override {
    const long n = static_cast<long>(problems.size());
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads > 0 ? threads : 1)
    for (long i = 0; i < n; ++i) {
      const auto start = std::chrono::steady_clock::now();
      const double base_ms = out[i].ms;
      try {
        out[i] = refine_pose_lm(*problems[i], out[i], options_);
      } catch (const std::exception& e) {
        out[i] = Estimate{};
        out[i].message = failure_message(e);
      }
      out[i].ms = base_ms +
                  std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    }
    return out;
  }

 private:
  std::unique_ptr<Solver> base_;
  LmRefineOptions options_;
};

}  // namespace

namespace {

// The final step's cut-off over the residuals' scale: Tukey's biweight at 4.685 sigma (95 % efficiency
// under Gaussian noise), the inlier polish at 3 sigma (a 2D Gaussian residual exceeds it with
// probability exp(-4.5) = 1.1 %).
constexpr double kTukeyK = 4.685;
constexpr double kInlierK = 3.0;
// sigma is estimated from the q-quantile of the residual norms, which holds while fewer than 1 - q of them
// are outliers; a 2D Gaussian residual's norm is Rayleigh, whose q-quantile is sigma sqrt(-2 ln(1 - q)).
constexpr double kScaleQuantile = 0.25;

std::unique_ptr<ceres::LossFunction> make_loss(const std::string& loss, double scale_px) {
  if (loss == "cauchy") return std::make_unique<ceres::CauchyLoss>(scale_px);
  if (loss == "huber") return std::make_unique<ceres::HuberLoss>(scale_px);
  return nullptr;
}

// Reprojection error vectors (px) of every correspondence at a pose, cluster-major; a keypoint at or behind
// the camera gives infinite ones.
std::vector<Eigen::Vector2d> reprojection_errors(const Problem& problem, const Pose& pose) {
  std::vector<Eigen::Vector2d> out;
  out.reserve(problem.corrs.size());
  const double inf = std::numeric_limits<double>::infinity();
  for (int k = 0; k < problem.num_keypoints(); ++k) {
    const Eigen::Vector3d p = pose.apply(problem.keypoints_obj[k]);
    const bool in_front = p.z() > 0;
    const Eigen::Vector2d uv = in_front ? problem.camera.project(p) : Eigen::Vector2d(inf, inf);
    for (int j = 0; j < problem.cluster_size(k); ++j) {
      const Correspondence& c = problem.corr(k, j);
      out.push_back(in_front ? Eigen::Vector2d(uv.x() - c.x - c.dx, uv.y() - c.y - c.dy)
                             : Eigen::Vector2d(inf, inf));
    }
  }
  return out;
}

// Minimises sum rho(||r_i||^2) over the correspondences with use[i] (all when use is empty) from the pose in
// rotation (angle-axis) and translation; false with the reason when Ceres gives no usable solution. `tight`:
// converge to double rounding instead of Ceres's default tolerances (parameter steps of 1e-8 relative), so
// that exact inliers give an exact pose.
bool solve_lm(const Problem& problem, const std::vector<bool>& use, ceres::LossFunction* loss, int iterations,
              bool tight, double rotation[3], double translation[3], std::string* why) {
  ceres::Problem::Options problem_options;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem lsq(problem_options);
  size_t i = 0;
  for (int k = 0; k < problem.num_keypoints(); ++k) {
    for (int j = 0; j < problem.cluster_size(k); ++j, ++i) {
      if (!use.empty() && !use[i]) continue;
      const Correspondence& c = problem.corr(k, j);
      auto* cost = new ceres::AutoDiffCostFunction<ReprojectionResidual, 2, 3, 3>(
          new ReprojectionResidual(problem.keypoints_obj[k], {c.x + c.dx, c.y + c.dy}, problem.camera));
      lsq.AddResidualBlock(cost, loss, rotation, translation);
    }
  }
  ceres::Solver::Options solver_options;
  solver_options.linear_solver_type = ceres::DENSE_QR;
  solver_options.max_num_iterations = iterations;
  if (tight) {
    solver_options.function_tolerance = 1e-15;
    solver_options.gradient_tolerance = 1e-16;
    solver_options.parameter_tolerance = 1e-15;
  }
  solver_options.num_threads = 1;
  solver_options.logging_type = ceres::SILENT;
  solver_options.minimizer_progress_to_stdout = false;
  ceres::Solver::Summary summary;
  ceres::Solve(solver_options, &lsq, &summary);
  if (!summary.IsSolutionUsable()) *why = summary.message;
  return summary.IsSolutionUsable();
}

Pose pose_of(const double rotation[3], const double translation[3]) {
  const Eigen::Vector3d r(rotation[0], rotation[1], rotation[2]);
  Pose pose;
  pose.R = r.norm() > 0 ? Eigen::AngleAxisd(r.norm(), r.normalized()).toRotationMatrix()
                        : Eigen::Matrix3d::Identity();
  pose.t = Eigen::Vector3d(translation[0], translation[1], translation[2]);
  return pose;
}

// The final step's cut-off c = max(scale_px, k sigma) for the reprojection errors at the robust solution.
double final_cutoff(const std::vector<Eigen::Vector2d>& errors, double scale_px, double k) {
  std::vector<double> norms;
  norms.reserve(errors.size());
  for (const Eigen::Vector2d& e : errors) norms.push_back(e.allFinite() ? e.norm() : 1e300);
  if (norms.empty()) return scale_px;
  const size_t q = static_cast<size_t>(kScaleQuantile * static_cast<double>(norms.size() - 1));
  std::nth_element(norms.begin(), norms.begin() + q, norms.end());
  const double sigma = norms[q] / std::sqrt(-2.0 * std::log(1.0 - kScaleQuantile));
  return std::max(scale_px, k * sigma);
}

}  // namespace

namespace {

// OpenCV's refiners on the correspondences within c = max(scale_px, 3 sigma) of the start pose.
Estimate refine_pose_opencv(const Problem& problem, const Estimate& initial, const LmRefineOptions& options) {
  const std::vector<Eigen::Vector2d> errors = reprojection_errors(problem, initial.pose());
  const double c = final_cutoff(errors, options.scale_px, kInlierK);
  std::vector<cv::Point3d> obj;
  std::vector<cv::Point2d> img;
  size_t i = 0;
  for (int k = 0; k < problem.num_keypoints(); ++k) {
    const Eigen::Vector3d& X = problem.keypoints_obj[k];
    for (int j = 0; j < problem.cluster_size(k); ++j, ++i) {
      if (!(errors[i].allFinite() && errors[i].norm() < c)) continue;
      const Correspondence& corr = problem.corr(k, j);
      obj.emplace_back(X.x(), X.y(), X.z());
      img.emplace_back(corr.x + corr.dx, corr.y + corr.dy);
    }
  }
  Estimate est = initial;
  // Fewer than 3 inliers cannot fix a pose (and OpenCV asserts 3): keep the start, as the Ceres step does.
  if (obj.size() < 3) return est;
  const Eigen::AngleAxisd aa(initial.R);
  const Eigen::Vector3d r = aa.angle() * aa.axis();
  cv::Mat rvec = (cv::Mat_<double>(3, 1) << r.x(), r.y(), r.z());
  cv::Mat tvec = (cv::Mat_<double>(3, 1) << initial.t.x(), initial.t.y(), initial.t.z());
  // OpenCV's default criteria (EPS + COUNT) with lm_iterations as the count and epsilon DBL_EPSILON: the
  // default FLT_EPSILON stops solvePnPRefineLM short of exact (3e-8 of the diameter from RANSAC's start on
  // exact inliers, tests/test_opencv_family.cc).
  const cv::TermCriteria criteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, options.max_iterations,
                                  DBL_EPSILON);
  try {
    if (options.backend == "opencv-vvs")
      cv::solvePnPRefineVVS(obj, img, camera_matrix(problem.camera), cv::noArray(), rvec, tvec, criteria);
    else
      cv::solvePnPRefineLM(obj, img, camera_matrix(problem.camera), cv::noArray(), rvec, tvec, criteria);
  } catch (const cv::Exception& e) {
    est = Estimate{};
    est.message = std::string("OpenCV refinement (") + options.backend + ") failed: " + e.what();
    return est;
  }
  const Estimate refined = estimate_from_rvec(rvec, tvec);
  est.R = refined.R;
  est.t = refined.t;
  est.invalid = false;  // a new pose: solve_batch judges it afresh
  est.message.clear();
  return est;
}

}  // namespace

bool is_lm_name(const std::string& name) {
  const std::string suffix = kLmSuffix;
  return name.size() > suffix.size() && name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0;
}

std::string lm_base_name(const std::string& name) {
  return name.substr(0, name.size() - std::string(kLmSuffix).size());
}

void split_lm_params(const SolverParams& params, SolverParams* base, SolverParams* lm) {
  const std::vector<std::string> lm_keys = LmRefineOptions::keys();
  for (const auto& kv : params.values)
    (std::find(lm_keys.begin(), lm_keys.end(), kv.first) != lm_keys.end() ? *lm : *base).values.insert(kv);
}

Estimate refine_pose_lm(const Problem& problem, const Estimate& initial, const LmRefineOptions& options) {
  if (!initial.success) return initial;
  if (problem.corr_type != CorrType::kPoint) throw std::invalid_argument("+lm needs point correspondences");
  if (options.backend != "ceres") return refine_pose_opencv(problem, initial, options);
  Eigen::AngleAxisd aa(initial.R);
  double rotation[3], translation[3];
  for (int i = 0; i < 3; ++i) {
    rotation[i] = aa.angle() * aa.axis()[i];
    translation[i] = initial.t[i];
  }
  Estimate est = initial;
  std::string why;
  const std::unique_ptr<ceres::LossFunction> loss = make_loss(options.loss, options.scale_px);
  bool usable = solve_lm(problem, {}, loss.get(), options.max_iterations, false, rotation, translation, &why);
  if (usable && options.final_step == "tukey") {
    const double c =
        final_cutoff(reprojection_errors(problem, pose_of(rotation, translation)), options.scale_px, kTukeyK);
    ceres::TukeyLoss tukey(c);
    usable = solve_lm(problem, {}, &tukey, options.max_iterations, true, rotation, translation, &why);
  } else if (usable && options.final_step == "inliers") {
    const std::vector<Eigen::Vector2d> errors = reprojection_errors(problem, pose_of(rotation, translation));
    const double c = final_cutoff(errors, options.scale_px, kInlierK);
    std::vector<bool> use(errors.size());
    for (size_t i = 0; i < errors.size(); ++i) use[i] = errors[i].allFinite() && errors[i].norm() < c;
    // Fewer than 3 inliers cannot fix a pose: keep the robust solution.
    if (std::count(use.begin(), use.end(), true) >= 3)
      usable = solve_lm(problem, use, nullptr, options.max_iterations, true, rotation, translation, &why);
  }
  if (!usable) {
    est = Estimate{};
    est.message = "LM refinement gave no usable solution: " + why;
    return est;
  }
  const Pose pose = pose_of(rotation, translation);
  est.R = pose.R;
  est.t = pose.t;
  est.invalid = false;  // a new pose: solve_batch judges it afresh
  est.message.clear();
  return est;
}

double lm_robust_cost(const Problem& problem, const Pose& pose, const LmRefineOptions& options) {
  const std::unique_ptr<ceres::LossFunction> loss = make_loss(options.loss, options.scale_px);
  double cost = 0;
  for (const Eigen::Vector2d& e : reprojection_errors(problem, pose)) {
    const double s = e.squaredNorm();
    if (!std::isfinite(s)) return std::numeric_limits<double>::infinity();
    double rho[3] = {s, 1, 0};
    if (loss) loss->Evaluate(s, rho);
    cost += rho[0];
  }
  return cost;
}

std::unique_ptr<Solver> make_lm_refined(std::unique_ptr<Solver> base, const LmRefineOptions& options) {
  return std::make_unique<LmRefinedSolver>(std::move(base), options);
}

}  // namespace pnpbench
