// Sweeps: every solver of a config on the same problems at every level, summarised per solver and level.
// Problem i of level l is generate_problem(level_options(l), seed, l, i), so neither the thread count nor
// a split into shards can change a number; sums run in problem order for the same reason.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "experiments/config.h"
#include "experiments/metrics.h"
#include "synth/generator.h"

namespace pnpbench {

struct SweepRunOptions {
  int threads = 0;       // 0: all cores
  int shard_index = 1;   // K of --shard K/N, 1-based
  int shard_count = 1;   // N
  int64_t chunk = 256;   // problems generated and solved together (bounds memory; batch size for nets)
  bool progress = true;  // a progress line on stderr
  std::string check() const;
};

// Parses "K/N" (1 <= K <= N); throws std::invalid_argument with what is wrong.
void parse_shard(const std::string& text, int* index, int* count);

struct SweepResults {
  SweepConfig config;
  int shard_index = 1, shard_count = 1;
  // levels[l]: the generator options of level l (what the summary writes as the level).
  std::vector<GeneratorOptions> levels;
  // results[s][l]: the SampleResults of solver s at level l, sorted by problem index.
  std::vector<std::vector<std::vector<SampleResult>>> results;
  // notes[s][l]: what the tuning of solver s chose for level l (the solver_note column); often empty.
  std::vector<std::vector<std::string>> notes;
};

// Solver `name` of the config, with its options. Throws std::invalid_argument for an unknown solver or
// option, or a solver that does not accept the config's correspondence type.
std::unique_ptr<Solver> make_sweep_solver(const SweepConfig& config, const std::string& name);

// Throws what make_sweep_solver throws, for any solver of the config.
SweepResults run_sweep(const SweepConfig& config, const SweepRunOptions& options);

// The indices of level problems that shard K of N solves.
bool in_shard(int64_t index, int shard_index, int shard_count);

}  // namespace pnpbench
