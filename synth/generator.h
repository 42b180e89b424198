// The synthetic protocol of Hu et al., "Single-Stage 6D Object Pose Estimation" (CVPR 2020), and of its
// reference implementation (docs/protocol.md), on any scene (synth/scene.h): an object and its keypoints in
// front of a camera, clusters of m cell-to-keypoint correspondences with noise and outliers.
#pragma once

#include <cstdint>
#include <string>

#include "synth/problem.h"
#include "synth/rng.h"
#include "synth/scene.h"

namespace pnpbench {

struct GeneratorOptions {
  Scene scene = named_scene("paper");
  CorrType corr_type = CorrType::kPoint;
  int cluster_size = 200;      // m, candidates per keypoint
  double noise_px = 0.0;       // sigma of the Gaussian noise on dx, dy
  double outlier_ratio = 0.0;  // fraction of all n * m correspondences made outliers
  int max_redraws = 10000;     // mask cells: give up (throw) after this many rejected poses
  // Empty when valid, else what is wrong.
  std::string check() const;
};

// The cells of a mask grid of `stride` on a width x height image (centres at stride * i + stride / 2 inside
// it): the most distinct cells a problem with mask cells can have.
int64_t grid_cell_count(int width, int height, int stride);

// The keypoints and diameter of a preset's scene: the box corners of the unit sphere (paper) or of the cube
// of half-size 0.5 (reference), in the fixed keypoint order.
std::vector<Eigen::Vector3d> preset_keypoints(Preset preset);
double preset_diameter(Preset preset);

// The 64-bit part of the generator seed of problem `index` of level `level` in `stream` (synth/rng.h):
// derive_seed(seed, level, index) for kEvaluation (as ever: every committed sweep is drawn so); for the
// other streams the stream is mixed in as well, through the top bits of the level, which no sweep level
// reaches (a sweep has at most kMaxLevels levels), so that with a shared config seed even the 64-bit parts
// of the streams differ.
uint64_t problem_seed(uint64_t seed, Stream stream, uint64_t level, uint64_t index);
constexpr uint64_t kMaxLevels = uint64_t{1} << 32;

// Problem `index` of level `level` in `stream`: a pure function of its arguments.
Problem generate_problem(const GeneratorOptions& options, uint64_t seed, uint64_t level, uint64_t index,
                         Stream stream = Stream::kEvaluation);

// The same problem with its correspondences in another order, for repeatability: the candidates of each
// cluster shuffled (the cluster order kept), a shuffled flat_order, and a new solver seed.
Problem shuffled_copy(const Problem& problem, uint64_t seed);

}  // namespace pnpbench
