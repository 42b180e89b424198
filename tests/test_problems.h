// The shared synthetic-problem helper of the tests: every test problem comes from synth/, with a fixed seed.
#pragma once

#include <Eigen/Dense>

#include "synth/generator.h"

namespace pnpbench::testing {

constexpr uint64_t kTestSeed = 20200613;

inline Problem make_problem(double noise_px, double outlier_ratio, uint64_t index = 0,
                            CorrType type = CorrType::kPoint, Preset preset = Preset::kPaper, int m = 200) {
  GeneratorOptions o;
  o.preset = preset;
  o.corr_type = type;
  o.noise_px = noise_px;
  o.outlier_ratio = outlier_ratio;
  o.cluster_size = m;
  return generate_problem(o, kTestSeed, 0, index);
}

}  // namespace pnpbench::testing
