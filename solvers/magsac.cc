#include "solvers/magsac.h"

#include <opencv2/calib3d.hpp>
#include <stdexcept>

#include "solvers/opencv_family.h"
#include "solvers/opencv_pnp.h"

namespace pnpbench {

std::string MagsacOptions::check() const {
  if (!(threshold_px > 0)) return "threshold_px must be > 0";
  if (max_iterations < 1) return "max_iterations must be at least 1";
  if (!(confidence > 0 && confidence < 1)) return "confidence must lie in (0, 1)";
  if (random_state != kUsacStateOpenCv && random_state != kUsacStateProblem)
    return "random_state must be opencv or problem, got '" + random_state + "'";
  return "";
}

MagsacOptions MagsacOptions::from_params(const SolverParams& params) {
  MagsacOptions o;
  const Budget b = read_budget(params, o.budget());
  o.threshold_px = b.threshold_px;
  o.max_iterations = b.max_iterations;
  o.confidence = b.confidence;
  o.random_state = params.get_string("random_state", o.random_state);
  const std::string err = o.check();
  if (!err.empty()) throw std::invalid_argument(err);
  return o;
}

namespace {

class MagsacSolver final : public Solver {
 public:
  explicit MagsacSolver(const MagsacOptions& options) : options_(options) {}
  std::string name() const override { return "magsac"; }
  bool accepts(CorrType type) const override { return type == CorrType::kPoint; }
  Estimate solve(const Problem& problem) const override {
    std::vector<cv::Point3d> obj;
    std::vector<cv::Point2d> img;
    point_pairs(problem, &obj, &img);
    cv::UsacParams params;
    params.confidence = options_.confidence;
    params.isParallel = false;
    params.loIterations = options_.lo_iterations;
    params.loMethod = cv::LOCAL_OPTIM_SIGMA;
    params.loSampleSize = options_.lo_sample_size;
    params.maxIterations = options_.max_iterations;
    params.neighborsSearch = cv::NEIGH_GRID;  // read only by graph-cut LO and NAPSAC: not here
    params.randomGeneratorState = usac_random_state(options_.random_state, problem);
    params.sampler = cv::SAMPLING_UNIFORM;
    params.score = cv::SCORE_METHOD_MAGSAC;
    params.threshold = options_.threshold_px;
    cv::Mat K = camera_matrix(problem.camera);  // USAC may write to it: a fresh copy per solve
    cv::Mat rvec, tvec, inliers;
    bool ok = false;
    try {
      ok = cv::solvePnPRansac(obj, img, K, cv::noArray(), rvec, tvec, inliers, params);
    } catch (const cv::Exception& e) {
      Estimate est;
      est.message = std::string("USAC: ") + e.what();
      return est;
    }
    if (!ok || rvec.empty() || tvec.empty()) {
      Estimate est;
      est.message = "MAGSAC++ found no model";
      return est;
    }
    rvec.convertTo(rvec, CV_64F);
    tvec.convertTo(tvec, CV_64F);
    Estimate est = estimate_from_rvec(rvec, tvec);
    est.inliers = static_cast<int>(inliers.total());
    return est;
  }

 private:
  MagsacOptions options_;
};

}  // namespace

std::unique_ptr<Solver> make_magsac(const MagsacOptions& options) {
  return std::make_unique<MagsacSolver>(options);
}

}  // namespace pnpbench
