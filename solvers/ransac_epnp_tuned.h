// RANSAC-EPnP with its iteration count and inlier threshold tuned per sweep level: before each level the
// sweep calls tune_ransac_epnp, which solves a separate tuning set (same generator options, the tuning
// stream's seeds) with the (iterations, threshold) pairs of a grid and keeps OpenCV's default pair unless
// another beats it on those problems by more than a paired margin (the rule below, docs/solvers.md); the
// level is then solved by plain ransac-epnp with the chosen pair. The chosen pair and what decided it are
// the sweep CSV's solver_note. Point correspondences. Outside a sweep (no level known) the solver runs with
// OpenCV's defaults.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "solvers/opencv_pnp.h"
#include "solvers/registry.h"
#include "synth/generator.h"

namespace pnpbench {

// The grid: the thresholds of `thresholds_px` not below the smallest of `threshold_sigmas` times the level's
// noise_px (below it most inliers are dropped) and those multiples of noise_px (several sigma: where the
// inliers lie), each with the iteration counts of `iterations` in ascending order, raised only while the
// failures and gross errors fall and never past the first count without any (the counts beyond cost time
// and cannot win on the first key of the rule); and OpenCV's default pair, whatever its threshold.
struct RansacTuningOptions {
  int tuning_samples = 500;
  std::vector<int> iterations = {100, 300, 1000, 3000, 10000};
  std::vector<double> thresholds_px = {1, 2, 4, 8, 16};
  std::vector<double> threshold_sigmas = {1.5, 2, 3, 4, 6};
  std::string check() const;
  static std::vector<std::string> keys() { return {"tuning_samples"}; }
  static RansacTuningOptions from_params(const SolverParams& params);
};

// An estimate is a gross error when its err3d exceeds this fraction of the diameter (the `flipped`/`gross`
// bound of the summary): the tuning never prefers more of them, nor more failures.
constexpr double kTuningGrossErr3d = 0.1;

// How a tuning candidate did on the tuning problems, for the rule below.
struct TuningScore {
  int bad = 0;              // failures and gross errors
  double trimmed = 0;       // 10 % trimmed mean (each end) of err3d, a failure scoring 1 diameter
  std::vector<double> err;  // per problem: err3d capped at 1 diameter, a failure 1
};

// The rule. Candidates rank by (bad, trimmed), lower first; the best-ranked candidate that beats the
// default `d` by the paired margin replaces it: `c` has no more bad problems than `d`, is no worse on the
// problems good for both (mean err3d there not above d's), and is better beyond chance: significantly fewer
// bad problems (of those bad for exactly one of the two, c's share below one half by more than two standard
// errors), or a mean err3d on the problems good for both (at least 20 of them) lower by more than two paired
// standard errors.
bool beats_default(const TuningScore& c, const TuningScore& d);

// Whether OpenCV's solvePnPRansac with EPnP, run with `options` and returning `inliers` of
// `correspondences`, stopped before its iteration cap: then the same problem with a higher cap gives the
// same estimate, which spares the tuning most solves at its higher counts.
bool ransac_stopped_early(const OpenCvRansacOptions& options, int inliers, int correspondences);

// RANSAC-EPnP with OpenCV's defaults, named ransac-epnp-tuned (what it is when no level is known).
std::unique_ptr<Solver> make_ransac_epnp_tuned(const RansacTuningOptions& options);

// The tuning for `level`: solver "ransac-epnp" with the chosen iterations and reprojection_px, and the
// note "iterations=I;reprojection_px=T;bad=B/N;default_bad=D/N". tuning_seed picks the tuning problems; the
// choice does not depend on `threads`.
LevelTuning tune_ransac_epnp(const RansacTuningOptions& options, const GeneratorOptions& level,
                             uint64_t tuning_seed, int threads);

}  // namespace pnpbench
