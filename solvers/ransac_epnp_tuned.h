// RANSAC-EPnP with its iteration count and inlier threshold tuned per sweep level: before each level the
// sweep calls tune_ransac_epnp, which solves a separate tuning set (same generator options, other seeds) with
// every (iterations, threshold) of a grid and keeps the pair of lowest mean err3d (a failure scoring one
// diameter); the level is then solved by plain ransac-epnp with that pair. The best that tuning can give
// the paper's baseline; the chosen pair is the sweep CSV's solver_note. Point correspondences. Outside a
// sweep (no level known) the solver runs with OpenCV's defaults.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "solvers/registry.h"
#include "synth/generator.h"

namespace pnpbench {

struct RansacTuningOptions {
  int tuning_samples = 100;
  std::vector<int> iterations = {100, 300, 1000};
  std::vector<double> thresholds_px = {1, 2, 4, 8, 16};
  std::string check() const;
  static std::vector<std::string> keys() { return {"tuning_samples"}; }
  static RansacTuningOptions from_params(const SolverParams& params);
};

// RANSAC-EPnP with OpenCV's defaults, named ransac-epnp-tuned (what it is when no level is known).
std::unique_ptr<Solver> make_ransac_epnp_tuned(const RansacTuningOptions& options);

// The tuning for `level`: solver "ransac-epnp" with the chosen iterations and reprojection_px, and the
// note "iterations=I;reprojection_px=T". tuning_seed picks the tuning problems; the choice does not depend
// on `threads`.
LevelTuning tune_ransac_epnp(const RansacTuningOptions& options, const GeneratorOptions& level,
                             uint64_t tuning_seed, int threads);

}  // namespace pnpbench
