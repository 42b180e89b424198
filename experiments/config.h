// A sweep as a TOML file describes it (see experiments/noise_sweep.toml and the README).
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "experiments/metrics.h"
#include "solvers/solver.h"
#include "synth/generator.h"

namespace pnpbench {

enum class SweepVariable { kNoise, kOutliers };
// "noise_px" or "outlier_ratio": the GeneratorOptions field and summary column each names.
std::string to_string(SweepVariable variable);

struct SweepConfig {
  std::string name;  // defaults to the file's stem
  Preset preset = Preset::kPaper;
  CorrType corr_type = CorrType::kPoint;
  int cluster_size = 200;
  int64_t samples = 2000;  // per level
  uint64_t seed = 0;       // required in the file
  FailurePolicy failure_policy = FailurePolicy::kExclude;
  std::vector<std::string> solvers;
  std::map<std::string, SolverParams> solver_options;  // [solver_options."name"] tables
  SweepVariable variable = SweepVariable::kNoise;
  std::vector<double> values;  // the swept levels
  double fixed_value = 0;      // the other variable
  int repeats = 1;             // solves per problem, shuffled (repeatability: the repeat_spread column)
  std::string toml_text;       // the file as read, so that shard files can carry it to `merge`
  std::string check() const;
  int num_levels() const { return static_cast<int>(values.size()); }
  // Generator options of level `level`.
  GeneratorOptions level_options(int level) const;
  double noise_px(int level) const { return variable == SweepVariable::kNoise ? values[level] : fixed_value; }
  double outlier_ratio(int level) const {
    return variable == SweepVariable::kOutliers ? values[level] : fixed_value;
  }
  // A stable digest of everything that determines the numbers (not samples-per-shard, threads or timing).
  std::string fingerprint() const;
  // The [solver_options."name"] table of `solver`, or no options.
  SolverParams solver_params(const std::string& solver) const;
};

// Throws std::runtime_error with "FILE: what is wrong" (parse errors with line and column, missing or
// unknown keys, values of the wrong type or out of range).
SweepConfig load_sweep_config(const std::string& path);
SweepConfig parse_sweep_config(const std::string& toml_text, const std::string& source_name);

}  // namespace pnpbench
