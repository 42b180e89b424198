#include "solvers/ransac_epnp_tuned.h"

#include <opencv2/calib3d.hpp>
#include <sstream>
#include <stdexcept>

#include "solvers/opencv_pnp.h"

namespace pnpbench {

std::string RansacTuningOptions::check() const {
  if (tuning_samples < 1) return "tuning_samples must be at least 1";
  if (iterations.empty() || thresholds_px.empty()) return "the tuning grid is empty";
  return "";
}

RansacTuningOptions RansacTuningOptions::from_params(const SolverParams& params) {
  RansacTuningOptions o;
  // Every tuning problem is held in memory and solved 15 times per level.
  o.tuning_samples = params.get_int("tuning_samples", o.tuning_samples, 1, 10000);
  const std::string err = o.check();
  if (!err.empty()) throw std::invalid_argument(err);
  return o;
}

namespace {

double err3d(const Problem& p, const Estimate& e) {
  return e.success ? p.pose_distance(e.pose(), p.cam_from_obj) : 1.0;
}

class RansacEpnpTunedSolver final : public Solver {
 public:
  std::string name() const override { return "ransac-epnp-tuned"; }
  bool accepts(CorrType type) const override { return type == CorrType::kPoint; }
  Estimate solve(const Problem& problem) const override {
    return opencv_ransac_pnp(problem, cv::SOLVEPNP_EPNP, OpenCvRansacOptions{});
  }
};

}  // namespace

std::unique_ptr<Solver> make_ransac_epnp_tuned(const RansacTuningOptions&) {
  return std::make_unique<RansacEpnpTunedSolver>();
}

LevelTuning tune_ransac_epnp(const RansacTuningOptions& options, const GeneratorOptions& level,
                             uint64_t tuning_seed, int threads) {
  std::vector<Problem> tuning(options.tuning_samples);
  for (int i = 0; i < options.tuning_samples; ++i) tuning[i] = generate_problem(level, tuning_seed, 0, i);
  OpenCvRansacOptions chosen;
  double best = 0;
  bool first = true;
  for (int iterations : options.iterations) {
    for (double threshold : options.thresholds_px) {
      OpenCvRansacOptions o;
      o.iterations = iterations;
      o.reprojection_px = threshold;
      std::vector<double> errors(tuning.size());
      const long n = static_cast<long>(tuning.size());
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads > 0 ? threads : 1)
      for (long i = 0; i < n; ++i) {
        Estimate e;
        try {
          e = opencv_ransac_pnp(tuning[i], cv::SOLVEPNP_EPNP, o);
        } catch (const std::exception&) {
          e.success = false;
        }
        errors[i] = err3d(tuning[i], e);
      }
      double mean = 0;
      for (double v : errors) mean += v;  // in problem order: the choice does not depend on threads
      mean /= static_cast<double>(errors.size());
      if (first || mean < best) {
        best = mean;
        chosen = o;
        first = false;
      }
    }
  }
  LevelTuning out;
  out.solver = "ransac-epnp";
  out.params.values["iterations"] = std::to_string(chosen.iterations);
  std::ostringstream threshold;
  threshold.precision(17);  // round-trips: the level is solved with exactly the threshold tuned
  threshold << chosen.reprojection_px;
  out.params.values["reprojection_px"] = threshold.str();
  std::ostringstream note;
  note << "iterations=" << chosen.iterations << ";reprojection_px=" << chosen.reprojection_px;
  out.note = note.str();
  return out;
}

}  // namespace pnpbench
