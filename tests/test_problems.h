// The shared synthetic-problem helper of the tests: every test problem comes from synth/, with a fixed seed.
#pragma once

#include <Eigen/Dense>

#include "synth/generator.h"

namespace pnpbench::testing {

constexpr uint64_t kTestSeed = 20200613;

// The generator options of the test problems at (noise_px, outlier_ratio).
inline GeneratorOptions problem_options(double noise_px, double outlier_ratio,
                                        CorrType type = CorrType::kPoint, Preset preset = Preset::kPaper,
                                        int m = 200) {
  GeneratorOptions o;
  o.scene = preset_scene(preset);
  o.corr_type = type;
  o.noise_px = noise_px;
  o.outlier_ratio = outlier_ratio;
  o.cluster_size = m;
  return o;
}

inline Problem make_problem(double noise_px, double outlier_ratio, uint64_t index = 0,
                            CorrType type = CorrType::kPoint, Preset preset = Preset::kPaper, int m = 200) {
  return generate_problem(problem_options(noise_px, outlier_ratio, type, preset, m), kTestSeed, 0, index);
}

}  // namespace pnpbench::testing
