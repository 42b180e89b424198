// The synthetic protocol of Hu et al., "Single-Stage 6D Object Pose Estimation" (CVPR 2020), and of its
// reference implementation (PROTOCOL.md): a sphere (or cube) in front of a 640 x 480, f = 800 camera,
// 8 bounding-box keypoints, clusters of m cell-to-keypoint correspondences with noise and outliers.
#pragma once

#include <cstdint>
#include <string>

#include "synth/problem.h"

namespace pnpbench {

struct GeneratorOptions {
  Preset preset = Preset::kPaper;
  CorrType corr_type = CorrType::kPoint;
  int cluster_size = 200;      // m, candidates per keypoint
  double noise_px = 0.0;       // sigma of the Gaussian noise on dx, dy
  double outlier_ratio = 0.0;  // fraction of all n * m correspondences made outliers
  int grid_stride = 8;         // paper preset: cell centres at stride * i + stride / 2
  int max_redraws = 10000;     // paper preset: give up (throw) after this many rejected poses
  // Empty when valid, else what is wrong.
  std::string check() const;
};

// The keypoints and diameter of a preset: the box corners of the unit sphere (paper) or of the unit cube
// (reference), in the fixed keypoint order.
std::vector<Eigen::Vector3d> preset_keypoints(Preset preset);
double preset_diameter(Preset preset);

// Problem `index` of sweep level `level`: a pure function of its arguments.
Problem generate_problem(const GeneratorOptions& options, uint64_t seed, uint64_t level, uint64_t index);

// The same problem with its correspondences in another order, for repeatability: the candidates of each
// cluster shuffled (the cluster order kept), a shuffled flat_order, and a new solver seed.
Problem shuffled_copy(const Problem& problem, uint64_t seed);

}  // namespace pnpbench
