#include "experiments/solve.h"

#include <omp.h>

#include <stdexcept>

#include "synth/generator.h"

namespace pnpbench {

ProblemRecord generate_problem_record(const SweepConfig& config, int level, int64_t index) {
  // A level record holds noise_px and outlier_ratio: `score` could not tell these sweeps' levels apart.
  if (config.axis.variable == SweepVariable::kMaxIterations ||
      config.axis.variable == SweepVariable::kClusterSize)
    throw std::invalid_argument(
        "a problems file's level records hold noise_px and outlier_ratio only: a sweep "
        "over " +
        to_string(config.axis.variable) + " cannot be written as one (run `sweep`)");
  const GeneratorOptions options = config.level(level);
  ProblemRecord r;
  r.id = level * config.samples + index;
  r.problem = generate_problem(options, config.seed, level, index);
  r.level = level;
  r.noise_px = options.noise_px;
  r.outlier_ratio = options.outlier_ratio;
  r.preset = options.scene.name;
  r.swept = to_string(config.axis.variable);
  r.seed = config.seed;
  return r;
}

std::vector<ProblemRecord> generate_problem_records(const SweepConfig& config) {
  std::vector<ProblemRecord> records;
  for (int l = 0; l < config.num_levels(); ++l)
    for (int64_t i = 0; i < config.samples; ++i) records.push_back(generate_problem_record(config, l, i));
  return records;
}

std::vector<Estimate> solve_problems(const Solver& solver, const std::string& name,
                                     const std::vector<const Problem*>& problems,
                                     const std::function<std::string(size_t)>& label, int threads,
                                     PoseValidity validity) {
  for (size_t i = 0; i < problems.size(); ++i)
    if (!solver.accepts(problems[i]->corr_type))
      throw std::invalid_argument(label(i) + " has " + to_string(problems[i]->corr_type) +
                                  " correspondences, which solver '" + name + "' does not accept");
  std::vector<Estimate> estimates =
      solver.solve_batch(problems, threads > 0 ? threads : omp_get_num_procs(), validity);
  if (estimates.size() != problems.size())
    throw std::logic_error("solver '" + name + "' returned the wrong number of estimates");
  return estimates;
}

}  // namespace pnpbench
