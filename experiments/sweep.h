// The sweep engine: every solver of a config on the same problems at every level. Problem i of level l is
// generate_problem(config.level(l), seed, config.problem_level(l), i), so neither the thread count nor a
// split into shards can change a number; sums run in problem order for the same reason. The engine takes and
// returns data only: configs come from experiments/config.h, the files it feeds from summary.h and parts.h.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "experiments/metrics.h"
#include "solvers/solver.h"
#include "synth/generator.h"

namespace pnpbench {

// The data's noise or outlier ratio, the robust estimators' budget (solvers/budget.h) or the correspondences
// per keypoint.
enum class SweepVariable { kNoise, kOutliers, kMaxIterations, kClusterSize };
// "noise_px", "outlier_ratio", "max_iterations" or "cluster_size": the config key and summary column each
// names.
std::string to_string(SweepVariable variable);
// Every variable with its name, in the enum's order.
const std::vector<std::pair<std::string, SweepVariable>>& sweep_variables();

// The swept axis: which variable varies, and its levels (integers for max_iterations and cluster_size).
struct SweepAxis {
  SweepVariable variable = SweepVariable::kNoise;
  std::vector<double> values;
};

// What a sweep may ask for; beyond it the config is refused up front (docs/reference.md, "Scoring your own
// poses, errors, outputs and limits"), since a sweep keeps every problem's result in memory (72 bytes each)
// and generates problems in chunks of 256.
constexpr int64_t kMaxSweepSamples = 10'000'000;   // per level
constexpr int64_t kMaxSweepResults = 100'000'000;  // samples x levels x solvers: about 7 GB of results
constexpr int64_t kMaxSweepClusterSize = 10'000;   // m: a chunk then holds 256 x 8 x m correspondences
constexpr int64_t kMaxSweepRepeats = 100;
constexpr const char* kTooManySamples = "more problems per level would need too much memory and time";

struct SweepConfig {
  std::string name;  // the file's stem when the file names none
  // The protocol (preset, corr_type, cluster_size) and the fixed value of the variable not swept.
  GeneratorOptions base;
  SweepAxis axis;
  int64_t samples = 2000;  // per level
  uint64_t seed = 0;       // required in the file
  FailurePolicy failure_policy = FailurePolicy::kExclude;
  // What a pose that breaks the validity rule counts as (solvers/pose_validity.h): a failure, or under kRaw
  // a success as the reference implementation has it; the `invalid` column counts them either way.
  PoseValidity pose_validity = PoseValidity::kChecked;
  // The solvers' entries, in config order: each is the solver's `solver` value in the CSVs, its label. A
  // plain entry's label is its registered name; a labelled one ({label = "hybrid-lm@magsac", solver =
  // "hybrid-lm", ...}) runs the registered `solver_of[label]`, so that one sweep may hold a solver twice with
  // other options.
  std::vector<std::string> solvers;
  std::map<std::string, SolverParams> solver_options;  // by label: [solver_options."name"] or the entry's
  std::map<std::string, std::string> solver_of;        // label -> registered solver, where they differ
  // The [budget] table: max_iterations, confidence and threshold_px, as option values, for every robust
  // estimator of the sweep (solvers/budget.h, SolverInfo::budget); a key that a solver's own
  // [solver_options] table gives (or its older name) is the solver's. Empty: each solver's own defaults.
  SolverParams budget;
  int repeats = 1;        // solves per problem, shuffled (repeatability: the repeat_spread column)
  std::string toml_text;  // the file as read, so that part files can carry it to `merge`
  std::string check() const;
  int num_levels() const { return static_cast<int>(axis.values.size()); }
  // The generator options of level l: the base with the swept variable at axis.values[l] (max_iterations:
  // the base itself).
  GeneratorOptions level(int l) const;
  // The level whose problems level l solves: l, but 0 at every level of a max_iterations sweep, whose levels
  // differ in the solvers' budget only and so solve the same problems.
  int problem_level(int l) const;
  // The options solver `solver` runs with at level l: its [solver_options] table, and where it takes a
  // budget the [budget] table's keys it does not set itself and the swept max_iterations. Throws
  // std::invalid_argument when its own options set the swept max_iterations, or give an option and its
  // older name.
  SolverParams level_params(const std::string& solver, int l) const;
  // The `params` column of solver s at level l: budget_text of the budget it runs with; empty for a solver
  // without one (and one the registry does not hold).
  std::string level_budget_text(size_t s, int l) const;
  // The `max_iterations` column at level l: the swept value, else the [budget] table's; -1 where neither.
  int64_t level_max_iterations(int l) const;
  // The value of the noise or outlier ratio that is not swept (noise_px when neither is).
  double fixed_value() const;
  // A stable digest of everything that determines the numbers (not samples-per-shard, threads or timing).
  std::string fingerprint() const;
  // The options of the entry labelled `solver`, or no options.
  SolverParams solver_params(const std::string& solver) const;
  // The registered solver that the entry labelled `label` runs (the label itself for a plain entry).
  const std::string& solver_name(const std::string& label) const;
};

struct SweepRunOptions {
  int threads = 0;       // 0: all cores
  int shard_index = 1;   // K of --shard K/N, 1-based
  int shard_count = 1;   // N
  int64_t chunk = 256;   // problems generated and solved together (bounds memory; batch size for nets)
  bool progress = true;  // a progress line on stderr
  // Solvers the registry does not hold (the Python module's solvers of Python functions): a name of
  // config.solvers found here is made by its function, from the config's options for it, instead of by the
  // registry, and is never tuned per level. The caller keeps the names apart from the registry's.
  std::map<std::string, std::function<std::unique_ptr<Solver>(const SolverParams&)>> extra_solvers;
  // Set by another thread to stop the sweep (the Python module's Ctrl-C): checked before each chunk's
  // generation and each solver's batch, it ends run_sweep with SweepInterrupted.
  const std::atomic<bool>* stop = nullptr;
  std::string check() const;
};

struct SweepInterrupted : std::runtime_error {
  SweepInterrupted() : std::runtime_error("sweep interrupted") {}
};

struct SweepResults {
  SweepConfig config;
  int shard_index = 1, shard_count = 1;
  // levels[l]: the generator options of level l (what the summary writes as the level).
  std::vector<GeneratorOptions> levels;
  // results[s][l]: the SampleResults of solver s at level l, sorted by problem index.
  std::vector<std::vector<std::vector<SampleResult>>> results;
  // notes[s][l]: what the tuning of solver s chose for level l (the solver_note column); often empty.
  std::vector<std::vector<std::string>> notes;
  // params[s][l]: the budget solver s ran level l with (SweepConfig::level_budget_text, the summary's
  // `params`), fixed when the sweep runs, so that `merge` needs neither the solver nor today's defaults;
  // empty where it has none, or in results of parts written before it.
  std::vector<std::vector<std::string>> params;
  // tags[s][l]: on how many of level l's problems solver s's estimate carried each tag (Estimate::tags);
  // summed over shards by merge, given as shares in the solver_note column.
  std::vector<std::vector<std::map<std::string, int64_t>>> tags;
  // digests[s]: SolverRegistry::weights_digest of solver s (its weight files, its plugin's build), empty for
  // a built-in classical solver; part files carry them so that merge never joins shards of two builds.
  std::vector<std::string> digests;
};

// Solver `name` of the config, with its options at `level` (SweepConfig::level_params). Throws
// std::invalid_argument for an unknown solver or option, or a solver that does not accept the config's
// correspondence type.
std::unique_ptr<Solver> make_sweep_solver(const SweepConfig& config, const std::string& name, int level = 0);

// For each solver of the config, the index of the entry whose estimates it refines in the sweep, or -1: an
// entry that runs NAME+lm refines the first entry before it that runs NAME with NAME+lm's options but its
// lm_* ones, whatever either's label (a run's extra solvers excepted).
std::vector<int> refined_bases(const SweepConfig& config, const SweepRunOptions& options, int level = 0);

// Throws what make_sweep_solver throws, for any solver of the config.
SweepResults run_sweep(const SweepConfig& config, const SweepRunOptions& options);

// The indices of level problems that shard K of N solves.
bool in_shard(int64_t index, int shard_index, int shard_count);

}  // namespace pnpbench
