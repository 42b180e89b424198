// RANSAC-EPnP with its iteration count and inlier threshold tuned per sweep level: before each level it
// solves a separate tuning set (same generator options, other seeds) with every (iterations, threshold)
// of a grid and keeps the pair of lowest mean err3d (a failure scoring one diameter). The best that tuning
// can give the paper's baseline; the chosen pair is the sweep CSV's solver_note. Point correspondences.
// Outside a sweep (no level known) it runs with OpenCV's defaults and says so in its note.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "solvers/solver.h"

namespace pnpbench {

struct RansacTuningOptions {
  int tuning_samples = 100;
  std::vector<int> iterations = {100, 300, 1000};
  std::vector<double> thresholds_px = {1, 2, 4, 8, 16};
  std::string check() const;
  static std::vector<std::string> keys() { return {"tuning_samples"}; }
  static RansacTuningOptions from_params(const SolverParams& params);
};

std::unique_ptr<Solver> make_ransac_epnp_tuned(const RansacTuningOptions& options);

}  // namespace pnpbench
