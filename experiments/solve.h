// The library side of `pnpbench generate` and `pnpbench solve`, shared by the CLI and the Python module
// (python/), so that both give the same problems and the same poses.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "experiments/problem_io.h"
#include "experiments/sweep.h"

namespace pnpbench {

// The most threads a caller may ask for (0: all cores): more would only oversubscribe, and at 10^5 the
// thread pools ran out of memory (a crash, issue 12). Above it a --threads flag (or a threads argument in
// Python) is an error, not clamped.
constexpr int kMaxThreads = 256;

// The problems of a sweep config as `pnpbench generate` writes them: level by level, problem i of level l
// is generate_problem(config.level(l), config.seed, l, i) with id l * samples + i and a level record that
// names the sweep (its preset, swept variable and seed).
std::vector<ProblemRecord> generate_problem_records(const SweepConfig& config);
// Problem `index` of level `level` of that list, alone (generate streams them into the file).
ProblemRecord generate_problem_record(const SweepConfig& config, int level, int64_t index);

// `solver` (registered as `name`) on every problem at once through Solver::solve_batch (the batched entry of
// the learned solvers; for the others timed_solve on `threads` threads, 0: all cores). Throws
// std::invalid_argument "LABEL has vector correspondences, which solver 'NAME' does not accept", with
// label(i) naming problem i. Make the solver first (SolverRegistry::make), so that an unknown solver or
// option is reported before any problem is read.
std::vector<Estimate> solve_problems(const Solver& solver, const std::string& name,
                                     const std::vector<const Problem*>& problems,
                                     const std::function<std::string(size_t)>& label, int threads,
                                     PoseValidity validity = PoseValidity::kChecked);

}  // namespace pnpbench
