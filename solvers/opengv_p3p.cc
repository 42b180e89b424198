#include "solvers/opengv_p3p.h"

#include <Eigen/Dense>
#include <cmath>
#include <opengv/absolute_pose/CentralAbsoluteAdapter.hpp>
#include <opengv/absolute_pose/methods.hpp>
#include <opengv/sac/Ransac.hpp>
#include <opengv/sac_problems/absolute_pose/AbsolutePoseSacProblem.hpp>
#include <stdexcept>

#include "solvers/opencv_pnp.h"

namespace pnpbench {

std::string OpenGvP3pOptions::check() const {
  if (!(reprojection_px > 0)) return "reprojection_px must be > 0";
  if (max_iterations < 2)
    return "max_iterations must be at least 2 (OpenGV's loop cannot stop after one hypothesis)";
  if (!(confidence > 0 && confidence < 1)) return "confidence must lie in (0, 1)";
  return "";
}

OpenGvP3pOptions OpenGvP3pOptions::from_params(const SolverParams& params) {
  OpenGvP3pOptions o;
  const Budget b = read_budget(params, o.budget());
  o.reprojection_px = b.threshold_px;
  o.max_iterations = b.max_iterations;
  o.confidence = b.confidence;
  const std::string refine = params.get_string("refine", "true");
  if (refine != "true" && refine != "false") throw std::invalid_argument("refine must be true or false");
  o.refine = refine == "true";
  const std::string err = o.check();
  if (!err.empty()) throw std::invalid_argument(err);
  return o;
}

namespace {

using SacProblem = opengv::sac_problems::absolute_pose::AbsolutePoseSacProblem;

// OpenGV seeds its sampler with a constant or the clock; reseed it from the problem for determinism that
// still varies between problems.
class SeededSacProblem : public SacProblem {
 public:
  SeededSacProblem(opengv::absolute_pose::CentralAbsoluteAdapter& adapter, uint64_t seed)
      : SacProblem(adapter, SacProblem::KNEIP, false) {
    rng_alg_.seed(static_cast<unsigned>(seed ^ (seed >> 32)));
    rng_gen_.reset(new std::function<int()>(std::bind(*rng_dist_, rng_alg_)));
  }
};

class OpenGvP3pSolver final : public Solver {
 public:
  explicit OpenGvP3pSolver(const OpenGvP3pOptions& options) : options_(options) {}
  std::string name() const override { return "opengv-p3p"; }
  bool accepts(CorrType type) const override { return type == CorrType::kPoint; }
  Estimate solve(const Problem& problem) const override {
    const Camera& cam = problem.camera;
    // The same flat list (and order) as the OpenCV solvers see, as bearing vectors.
    std::vector<cv::Point3d> obj;
    std::vector<cv::Point2d> img;
    point_pairs(problem, &obj, &img);
    opengv::bearingVectors_t bearings;
    opengv::points_t points;
    bearings.reserve(obj.size());
    points.reserve(obj.size());
    for (size_t i = 0; i < obj.size(); ++i) {
      bearings.push_back(
          Eigen::Vector3d((img[i].x - cam.cx) / cam.fx, (img[i].y - cam.cy) / cam.fy, 1.0).normalized());
      points.emplace_back(obj[i].x, obj[i].y, obj[i].z);
    }
    opengv::absolute_pose::CentralAbsoluteAdapter adapter(bearings, points);
    auto sac_problem = std::make_shared<SeededSacProblem>(adapter, problem.seed);
    opengv::sac::Ransac<SacProblem> ransac;
    ransac.sac_model_ = sac_problem;
    ransac.threshold_ = 1.0 - std::cos(std::atan(options_.reprojection_px / cam.fx));
    ransac.max_iterations_ = options_.max_iterations - 1;  // OpenGV's loop breaks once it drew one more
    ransac.probability_ = options_.confidence;
    Estimate est;
    const bool found = ransac.computeModel();
    est.hypotheses = ransac.iterations_;
    if (!found || ransac.inliers_.size() < 4) {
      est.message = "OpenGV RANSAC found no model with 4 inliers";
      return est;
    }
    opengv::transformation_t world_from_cam = ransac.model_coefficients_;
    if (options_.refine) {
      adapter.sett(world_from_cam.col(3));
      adapter.setR(world_from_cam.block<3, 3>(0, 0));
      world_from_cam = opengv::absolute_pose::optimize_nonlinear(adapter, ransac.inliers_);
    }
    // OpenGV returns the camera in the object frame: x_obj = R x_cam + t.
    const Eigen::Matrix3d R = world_from_cam.block<3, 3>(0, 0);
    const Eigen::Vector3d t = world_from_cam.col(3);
    est.R = R.transpose();
    est.t = -R.transpose() * t;
    est.inliers = static_cast<int>(ransac.inliers_.size());
    est.success = est.R.allFinite() && est.t.allFinite();
    if (!est.success) est.message = "OpenGV returned a non-finite pose";
    return est;
  }

 private:
  OpenGvP3pOptions options_;
};

}  // namespace

std::unique_ptr<Solver> make_opengv_p3p(const OpenGvP3pOptions& options) {
  return std::make_unique<OpenGvP3pSolver>(options);
}

}  // namespace pnpbench
