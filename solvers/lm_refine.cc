#include "solvers/lm_refine.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Geometry>
#include <chrono>
#include <stdexcept>

namespace pnpbench {

std::string LmRefineOptions::check() const {
  if (loss != "cauchy" && loss != "huber" && loss != "none") return "lm_loss must be cauchy, huber or none";
  if (!(scale_px > 0)) return "lm_scale_px must be > 0";
  if (max_iterations < 1) return "lm_iterations must be at least 1";
  return "";
}

LmRefineOptions LmRefineOptions::from_params(const SolverParams& params) {
  LmRefineOptions o;
  o.loss = params.get_string("lm_loss", o.loss);
  o.scale_px = params.get_double("lm_scale_px", o.scale_px);
  o.max_iterations = params.get_int("lm_iterations", o.max_iterations);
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
  Estimate solve(const Problem& problem) const override {
    return refine_pose_lm(problem, base_->solve(problem), options_);
  }
  // The base solver keeps its batched path (a network's batched inference); refinement runs per problem.
  std::vector<Estimate> solve_batch(const std::vector<const Problem*>& problems, int threads) const override {
    std::vector<Estimate> out = base_->solve_batch(problems, threads);
    const long n = static_cast<long>(problems.size());
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads > 0 ? threads : 1)
    for (long i = 0; i < n; ++i) {
      const auto start = std::chrono::steady_clock::now();
      const double base_ms = out[i].ms;
      try {
        out[i] = refine_pose_lm(*problems[i], out[i], options_);
      } catch (const std::exception& e) {
        out[i] = Estimate{};
        out[i].message = e.what();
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

Estimate refine_pose_lm(const Problem& problem, const Estimate& initial, const LmRefineOptions& options) {
  if (!initial.success) return initial;
  if (problem.corr_type != CorrType::kPoint) throw std::invalid_argument("+lm needs point correspondences");
  Eigen::AngleAxisd aa(initial.R);
  double rotation[3], translation[3];
  for (int i = 0; i < 3; ++i) {
    rotation[i] = aa.angle() * aa.axis()[i];
    translation[i] = initial.t[i];
  }
  ceres::Problem::Options problem_options;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem lsq(problem_options);
  std::unique_ptr<ceres::LossFunction> loss;
  if (options.loss == "cauchy") loss = std::make_unique<ceres::CauchyLoss>(options.scale_px);
  if (options.loss == "huber") loss = std::make_unique<ceres::HuberLoss>(options.scale_px);
  for (int k = 0; k < problem.num_keypoints(); ++k) {
    for (int j = 0; j < problem.cluster_size(k); ++j) {
      const Correspondence& c = problem.corr(k, j);
      auto* cost = new ceres::AutoDiffCostFunction<ReprojectionResidual, 2, 3, 3>(
          new ReprojectionResidual(problem.keypoints_obj[k], {c.x + c.dx, c.y + c.dy}, problem.camera));
      lsq.AddResidualBlock(cost, loss.get(), rotation, translation);
    }
  }
  ceres::Solver::Options solver_options;
  solver_options.linear_solver_type = ceres::DENSE_QR;
  solver_options.max_num_iterations = options.max_iterations;
  solver_options.num_threads = 1;
  solver_options.logging_type = ceres::SILENT;
  solver_options.minimizer_progress_to_stdout = false;
  ceres::Solver::Summary summary;
  ceres::Solve(solver_options, &lsq, &summary);
  Estimate est = initial;
  if (!summary.IsSolutionUsable()) {
    est = Estimate{};
    est.message = "LM refinement gave no usable solution: " + summary.message;
    return est;
  }
  const Eigen::Vector3d r(rotation[0], rotation[1], rotation[2]);
  est.R = r.norm() > 0 ? Eigen::AngleAxisd(r.norm(), r.normalized()).toRotationMatrix()
                       : Eigen::Matrix3d::Identity();
  est.t = Eigen::Vector3d(translation[0], translation[1], translation[2]);
  return est;
}

std::unique_ptr<Solver> make_lm_refined(std::unique_ptr<Solver> base, const LmRefineOptions& options) {
  return std::make_unique<LmRefinedSolver>(std::move(base), options);
}

}  // namespace pnpbench
