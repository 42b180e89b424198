// `pnpbench list`, `solve` and `score`: the registry's solvers, one solver on a problems CSV, and the poses
// of any solver (an estimates CSV) scored into a summary CSV.
#include <iostream>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "common/file_io.h"
#include "common/parse.h"
#include "experiments/cli/commands.h"
#include "experiments/problem_io.h"
#include "experiments/register_all.h"
#include "experiments/score.h"
#include "experiments/solve.h"
#include "experiments/summary.h"
#include "solvers/budget.h"
#include "solvers/registry.h"

namespace pnpbench {
namespace {

int run_list() {
  for (const SolverInfo& info : SolverRegistry::instance().list()) {
    std::cout << info.name << "\n    " << info.description << '\n';
    if (!info.plugin.empty()) std::cout << "    from plugin " << info.plugin << '\n';
    if (!info.option_keys.empty()) {
      std::cout << "    options:";
      for (const std::string& k : info.option_keys) std::cout << ' ' << k;
      std::cout << '\n';
    }
    // Every robust estimator's defaults in the one form of the summary's params column.
    if (info.budget) {
      std::cout << "    budget defaults: " << budget_text(*info.budget) << '\n';
    } else if (info.budget_base) {
      const auto [prefix, base] = info.budget_base({});
      const std::optional<Budget> b = effective_budget(SolverRegistry::instance(), info.name, {});
      if (b)
        std::cout << "    budget defaults: " << budget_text(*b) << " (its " << base << " base's, options "
                  << prefix << "KEY)\n";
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
      throw std::invalid_argument("--option must be KEY=VALUE, got " + quoted_excerpt(kv));
    params.values[kv.substr(0, eq)] = kv.substr(eq + 1);
  }
  return params;
}

struct SolveCli {
  std::string solver, in, out;
  std::vector<std::string> options;
  int threads = 0;
  std::string pose_validity = "checked";
};

int run_solve(const SolveCli& cli) {
  check_output_path(cli.out, "--out");
  refuse_output_over_input(cli.out, "--out", cli.in, "--in");
  const SolverParams params = parse_option_flags(cli.options);
  refuse_output_over_option_files(cli.out, "--out", cli.solver, params);
  const std::unique_ptr<Solver> solver = SolverRegistry::instance().make(cli.solver, params);
  const std::vector<ProblemRecord> records = read_problems_csv(cli.in);
  std::vector<const Problem*> ptrs;
  for (const ProblemRecord& r : records) ptrs.push_back(&r.problem);
  const std::vector<Estimate> estimates = solve_problems(
      *solver, cli.solver, ptrs,
      [&](size_t i) { return cli.in + ": problem " + std::to_string(records[i].id); }, cli.threads,
      parse_pose_validity(cli.pose_validity));
  write_estimates_csv(records, cli.solver, estimates, cli.out);
  int failures = 0, invalid = 0;
  for (const Estimate& e : estimates) {
    failures += e.success ? 0 : 1;
    invalid += e.invalid ? 1 : 0;
  }
  std::cerr << "wrote " << estimates.size() << " estimates (" << failures << " failures, " << invalid
            << " invalid poses) to " << cli.out << '\n';
  return 0;
}

struct ScoreCli {
  std::string problems, estimates, out, failure_policy = "exclude";
};

int run_score(const ScoreCli& cli) {
  check_output_path(cli.out, "--out");
  refuse_output_over_input(cli.out, "--out", cli.problems, "--problems");
  refuse_output_over_input(cli.out, "--out", cli.estimates, "--estimates");
  const std::vector<SummaryRow> rows =
      score_files(cli.problems, cli.estimates, parse_failure_policy(cli.failure_policy));
  write_summary_csv(rows, cli.out);
  std::cerr << "wrote " << rows.size() << " rows to " << cli.out << '\n';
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
  add_pose_validity_flag(solve, &cli->pose_validity, "checked");
  solve->callback([cli, exit_code] { *exit_code = run_solve(*cli); });

  auto score = std::make_shared<ScoreCli>();
  CLI::App* score_cmd = app.add_subcommand(
      "score", "Score an estimates CSV (any solver's poses) against its problems CSV into a summary CSV");
  score_cmd->add_option("--problems", score->problems, "Problems CSV (with ground truth)")
      ->required()
      ->check(CLI::ExistingFile);
  score_cmd
      ->add_option("--estimates", score->estimates,
                   "Estimates CSV (the format `solve` writes); for several solvers, their files concatenated "
                   "(cat a.csv b.csv > ab.csv: each may keep its header)")
      ->required()
      ->check(CLI::ExistingFile);
  score_cmd->add_option("--out", score->out, "Summary CSV: a row per solver and level record")->required();
  score_cmd->add_option(
      "--failure-policy", score->failure_policy,
      "How a failure enters the numbers: exclude (default) or fallback, as in a sweep config");
  score_cmd->callback([score, exit_code] { *exit_code = run_score(*score); });
}

}  // namespace pnpbench
