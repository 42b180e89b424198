// The rest of OpenCV 4.6's calib3d PnP family as solvers, each named after what it runs (docs/solvers.md):
//   - on all correspondences, no robust estimator (like epnp-all): `iterative` (SOLVEPNP_ITERATIVE: DLT
//     start then Levenberg-Marquardt), `sqpnp` (SOLVEPNP_SQPNP, globally optimal), `ippe` (SOLVEPNP_IPPE,
//     coplanar keypoints only) and `ippe-square` (SOLVEPNP_IPPE_SQUARE, the 4 corners of a square in
//     any order (passed in OpenCV's), on one point per keypoint: its cluster's mean or median);
//   - cv::solvePnPRansac with each further flag it accepts (`ransac-ap3p`, `ransac-sqpnp`,
//     `ransac-iterative`, `ransac-ippe`). OpenCV 4.6 draws the hypotheses of every flag but P3P and AP3P
//     with EPnP on 5 points and refits the consensus set with the flag (P3P and AP3P: 4-point samples,
//     EPnP refit); IPPE_SQUARE cannot refit more than 4 points and is left out;
//   - OpenCV's USAC framework (cv::solvePnPRansac with cv::UsacParams, P3P minimal solver) with the settings
//     that cv::solvePnPRansac gives its flags USAC_DEFAULT, USAC_PARALLEL, USAC_FAST and USAC_ACCURATE
//     (`usac-default`, ...) at its default iterationsCount, reprojectionError and confidence, beside
//     `magsac` (USAC_MAGSAC). They go through UsacParams so that every setting is an option; where a flag's
//     setting cannot be had through UsacParams the effective one is used (the flags cut the iterative LO to
//     0 iterations for PnP: inner LO), and where OpenCV's setting would break determinism (the parallel
//     search, the FLANN neighbourhood graph of randomised trees) pnpbench's differs, as an option.
// A solver that cannot solve a problem (IPPE on non-coplanar keypoints, IPPE_SQUARE on anything but a
// square's corners) fails it with the reason and never returns a pose.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "solvers/opencv_pnp.h"
#include "solvers/registry.h"
#include "solvers/solver.h"

namespace pnpbench {

// Keypoints farther than this (over the diameter, RMS) from their best-fitting plane are not coplanar for
// `ippe`, and corners farther than this (over the side) from a square's are not its corners for
// `ippe-square`: a planar target's keypoints are coplanar to rounding.
constexpr double kPlanarTolerance = 1e-6;

// Empty when IPPE can solve `problem` (coplanar keypoints), else why not.
std::string ippe_refusal(const Problem& problem);
// Empty when IPPE_SQUARE can solve `problem` (exactly 4 keypoints at (-s/2, s/2, 0), (s/2, s/2, 0),
// (s/2, -s/2, 0), (-s/2, -s/2, 0) for some s > 0, in any order), else why not. When it can, `order` gets
// the keypoint at each of those corners, in OpenCV's order.
std::string ippe_square_order(const Problem& problem, std::array<int, 4>* order);

// cv::solvePnP with `flag` on all correspondences (`iterative`, `sqpnp`, `ippe`).
std::unique_ptr<Solver> make_opencv_pnp_all(const std::string& name, int flag);

struct IppeSquareOptions {
  std::string cluster_point = "median";  // median | mean: each keypoint's one image point from its cluster
  std::string check() const;
  static std::vector<std::string> keys() { return {"cluster_point"}; }
  static IppeSquareOptions from_params(const SolverParams& params);
};
std::unique_ptr<Solver> make_ippe_square(const IppeSquareOptions& options);

// cv::solvePnPRansac with `flag` (the options and defaults of ransac-epnp).
std::unique_ptr<Solver> make_opencv_ransac(const std::string& name, int flag,
                                           const OpenCvRansacOptions& options);

// USAC's generator state: "opencv" is OpenCV's 0 for every problem (what the flags use), "problem" the
// problem's seed (independent draws across problems). Either is deterministic.
constexpr const char* kUsacStateOpenCv = "opencv";
constexpr const char* kUsacStateProblem = "problem";

// cv::UsacParams, by option: a preset's settings are the defaults (usac_preset_options).
struct UsacOptions {
  double threshold_px = 8.0;  // solvePnPRansac's reprojectionError, iterationsCount and confidence
  int max_iterations = 100;
  double confidence = 0.99;
  std::string sampler = "uniform";  // uniform | prosac | napsac | progressive-napsac
  std::string score = "msac";       // ransac | msac | magsac | lmeds
  std::string lo = "inner";         // none | inner | inner-iter | gc | sigma
  int lo_iterations = 15;
  int lo_sample_size = 16;
  bool parallel = false;
  std::string random_state = kUsacStateOpenCv;  // opencv | problem
  // The neighbourhood graph of graph-cut LO and the NAPSAC samplers: grid (deterministic) | flann-knn
  // (OpenCV's for PnP: FLANN's 2 nearest neighbours, randomised trees that no seed controls).
  std::string neighbors = "grid";
  std::string check() const;
  static std::vector<std::string> keys() {
    std::vector<std::string> keys = budget_option_keys();
    for (const char* k : {"sampler", "score", "lo", "lo_iterations", "lo_sample_size", "parallel",
                          "random_state", "neighbors"})
      keys.push_back(k);
    return keys;
  }
  Budget budget() const { return {max_iterations, confidence, threshold_px}; }
  // `preset` (usac-default, usac-parallel, usac-fast, usac-accurate) gives the defaults; `params` the rest.
  static UsacOptions from_params(const std::string& preset, const SolverParams& params);
};
// UsacParams::randomGeneratorState for `problem` under random_state `option` (kUsacStateOpenCv: 0).
int usac_random_state(const std::string& option, const Problem& problem);

// The defaults of a preset: what OpenCV 4.6's cv::solvePnPRansac runs for its flag (solvepnp.cpp's
// defaults, usac/ransac_solvers.cpp's setParameters), but for parallel and neighbors (docs/solvers.md).
UsacOptions usac_preset_options(const std::string& preset);
std::unique_ptr<Solver> make_usac(const std::string& name, const UsacOptions& options);

// Registers every solver above (called by register_classical_solvers).
void register_opencv_family(SolverRegistry& registry);

}  // namespace pnpbench
