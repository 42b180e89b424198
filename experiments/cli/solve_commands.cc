// `pnpbench list` and `pnpbench solve`: the registry's solvers, and one solver on a problems CSV.
#include <opencv2/core.hpp>

#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "experiments/cli/commands.h"
#include "experiments/problem_io.h"
#include "experiments/register_all.h"
#include "solvers/registry.h"

namespace pnpbench {
namespace {

int run_list() {
  for (const SolverInfo& info : SolverRegistry::instance().list()) {
    std::cout << info.name << "\n    " << info.description << '\n';
    if (!info.option_keys.empty()) {
      std::cout << "    options:";
      for (const std::string& k : info.option_keys) std::cout << ' ' << k;
      std::cout << '\n';
    }
  }
  std::cout
      << "NAME+lm\n    any solver above that takes point correspondences, then robust LM refinement (Ceres, "
         "Cauchy loss, then lm_final: least squares on its inliers)\n    options: lm_loss lm_scale_px "
         "lm_iterations lm_final (inliers | tukey | none), and NAME's own\n";
  const std::string note = unregistered_solvers_note();
  if (!note.empty()) std::cout << note << '\n';
  return 0;
}

SolverParams parse_option_flags(const std::vector<std::string>& options) {
  SolverParams params;
  for (const std::string& kv : options) {
    const size_t eq = kv.find('=');
    if (eq == std::string::npos || eq == 0)
      throw std::invalid_argument("--option must be KEY=VALUE, got '" + kv + "'");
    params.values[kv.substr(0, eq)] = kv.substr(eq + 1);
  }
  return params;
}

struct SolveCli {
  std::string solver, in, out;
  std::vector<std::string> options;
  int threads = 0;
};

int run_solve(const SolveCli& cli) {
  const std::unique_ptr<Solver> solver =
      SolverRegistry::instance().make(cli.solver, parse_option_flags(cli.options));
  const std::vector<ProblemRecord> records = read_problems_csv(cli.in);
  std::vector<const Problem*> ptrs;
  for (const ProblemRecord& r : records) {
    if (!solver->accepts(r.problem.corr_type))
      throw std::invalid_argument(cli.in + ": problem " + std::to_string(r.id) + " has " +
                                  to_string(r.problem.corr_type) + " correspondences, which solver '" +
                                  cli.solver + "' does not accept");
    ptrs.push_back(&r.problem);
  }
  const std::vector<Estimate> estimates =
      solver->solve_batch(ptrs, cli.threads > 0 ? cli.threads : cv::getNumberOfCPUs());
  write_estimates_csv(records, cli.solver, estimates, cli.out);
  int failures = 0;
  for (const Estimate& e : estimates) failures += e.success ? 0 : 1;
  std::cerr << "wrote " << estimates.size() << " estimates (" << failures << " failures) to " << cli.out
            << '\n';
  return 0;
}

}  // namespace

void add_solve_commands(CLI::App& app, int* exit_code) {
  app.add_subcommand("list", "List every registered solver with a one-line description")
      ->callback([exit_code] { *exit_code = run_list(); });

  auto cli = std::make_shared<SolveCli>();
  CLI::App* solve = app.add_subcommand("solve", "Solve every problem of a problems CSV with one solver");
  solve->add_option("--solver", cli->solver, "Solver name (see `pnpbench list`)")->required();
  solve->add_option("--in", cli->in, "Problems CSV")->required()->check(CLI::ExistingFile);
  solve->add_option("--out", cli->out, "Estimates CSV")->required();
  solve->add_option("--option", cli->options, "Solver option KEY=VALUE (repeatable)");
  solve->add_option("--threads", cli->threads, "Threads (default: all cores)")->check(threads_range(0));
  solve->callback([cli, exit_code] { *exit_code = run_solve(*cli); });
}

}  // namespace pnpbench
