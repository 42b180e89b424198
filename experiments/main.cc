// The pnpbench command line: a thin layer over the library. Every error ends in one line on stderr that
// names what is wrong, and a non-zero exit.
#include <CLI/CLI.hpp>
#include <opencv2/core.hpp>

#include <iostream>
#include <stdexcept>
#include <string>
#include <vector>

#include "experiments/compare.h"
#include "experiments/config.h"
#include "experiments/parts.h"
#include "experiments/problem_io.h"
#include "experiments/register_all.h"
#include "experiments/reproduce.h"
#include "experiments/summary.h"
#include "experiments/sweep.h"
#include "nets/cli.h"
#include "solvers/registry.h"
#include "synth/generator.h"

namespace pnpbench {
namespace {

struct SweepCli {
  std::string config, out, shard;
  int64_t samples = 0;  // 0: the config's
  int64_t seed = -1;    // -1: the config's
  int threads = 0;
  bool quiet = false;
};

void add_sweep_config_flags(CLI::App* cmd, SweepCli* cli) {
  cmd->add_option("--config", cli->config, "Sweep config (TOML)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--samples", cli->samples, "Problems per level (overrides the config)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--seed", cli->seed, "Seed (overrides the config)")->check(CLI::NonNegativeNumber);
}

SweepConfig load_config_from_cli(const SweepCli& cli) {
  SweepConfig config = load_sweep_config(cli.config);
  if (cli.samples > 0) config.samples = cli.samples;
  if (cli.seed >= 0) config.seed = static_cast<uint64_t>(cli.seed);
  return config;
}

void set_sweep_options_from_cli(const SweepCli& cli, SweepRunOptions* options) {
  options->threads = cli.threads;
  options->progress = !cli.quiet;
  if (!cli.shard.empty()) parse_shard(cli.shard, &options->shard_index, &options->shard_count);
}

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
         "Cauchy loss)\n    options: lm_loss lm_scale_px lm_iterations, and NAME's own\n";
  return 0;
}

int run_sweep_command(const SweepCli& cli) {
  const SweepConfig config = load_config_from_cli(cli);
  SweepRunOptions options;
  set_sweep_options_from_cli(cli, &options);
  const std::string out =
      cli.out.empty() ? config.name + (cli.shard.empty() ? ".csv" : ".part.csv") : cli.out;
  const SweepResults results = run_sweep(config, options);
  if (cli.shard.empty()) {
    write_summary_csv(results, out);
  } else {
    write_part_csv(results, out);
  }
  std::cerr << "wrote " << out << '\n';
  return 0;
}

int run_merge(const std::string& out, const std::vector<std::string>& parts) {
  write_summary_csv(merge_parts(parts), out);
  std::cerr << "wrote " << out << " from " << parts.size() << " parts\n";
  return 0;
}

int run_generate(const SweepCli& cli) {
  const SweepConfig config = load_config_from_cli(cli);
  std::vector<ProblemRecord> records;
  for (int l = 0; l < config.num_levels(); ++l) {
    for (int64_t i = 0; i < config.samples; ++i) {
      ProblemRecord r;
      r.id = l * config.samples + i;
      r.problem = generate_problem(config.level_options(l), config.seed, l, i);
      r.level = l;
      r.noise_px = config.noise_px(l);
      r.outlier_ratio = config.outlier_ratio(l);
      records.push_back(std::move(r));
    }
  }
  write_problems_csv(records, cli.out);
  std::cerr << "wrote " << records.size() << " problems to " << cli.out << '\n';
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

int run_solve(const std::string& solver_name, const std::string& in, const std::string& out,
              const std::vector<std::string>& option_flags, int threads) {
  const std::unique_ptr<Solver> solver =
      SolverRegistry::instance().make(solver_name, parse_option_flags(option_flags));
  const std::vector<ProblemRecord> records = read_problems_csv(in);
  std::vector<const Problem*> ptrs;
  for (const ProblemRecord& r : records) {
    if (!solver->accepts(r.problem.corr_type))
      throw std::invalid_argument(in + ": problem " + std::to_string(r.id) + " has " +
                                  to_string(r.problem.corr_type) + " correspondences, which solver '" +
                                  solver_name + "' does not accept");
    ptrs.push_back(&r.problem);
  }
  const std::vector<Estimate> estimates =
      solver->solve_batch(ptrs, threads > 0 ? threads : cv::getNumberOfCPUs());
  write_estimates_csv(records, solver_name, estimates, out);
  int failures = 0;
  for (const Estimate& e : estimates) failures += e.success ? 0 : 1;
  std::cerr << "wrote " << estimates.size() << " estimates (" << failures << " failures) to " << out << '\n';
  return 0;
}

int run_reproduce(const ReproduceOptions& options) {
  const ReproduceReport report = reproduce(options);
  std::cout << format_reproduce_report(report);
  return 0;
}

// Exit status: 0 no regression, 1 a regression, 2 a file that cannot be read or is not a summary CSV.
int run_compare(const std::string& baseline, const std::string& now, double tolerance) {
  CompareOptions options;
  options.tolerance = tolerance;
  CompareReport report;
  try {
    report = compare_summary_files(baseline, now, options);
  } catch (const std::runtime_error& e) {
    std::cerr << "pnpbench compare: error: " << e.what() << '\n';
    return 2;
  }
  std::cout << format_compare_report(report);
  return report.ok() ? 0 : 1;
}

int main_impl(int argc, char** argv) {
  register_all_solvers();
  // Sweeps parallelise over problems; OpenCV's own threads inside each solve would only compete.
  cv::setNumThreads(1);

  CLI::App app{
      "pnpbench: classical and learned PnP solvers on the synthetic protocol of Hu et al. (CVPR 2020)"};
  app.require_subcommand(1);

  app.add_subcommand("list", "List every registered solver with a one-line description");

  SweepCli sweep;
  CLI::App* sweep_cmd = app.add_subcommand("sweep", "Run a sweep config and write its summary CSV");
  add_sweep_config_flags(sweep_cmd, &sweep);
  sweep_cmd->add_option("--out", sweep.out, "Output CSV (default: NAME.csv, or NAME.part.csv with --shard)");
  sweep_cmd->add_option("--threads", sweep.threads, "Threads (default: all cores)")
      ->check(CLI::NonNegativeNumber);
  sweep_cmd->add_option("--shard", sweep.shard, "Run shard K of N (K/N) and write a part file for `merge`");
  sweep_cmd->add_flag("--quiet", sweep.quiet, "No progress line");

  std::string merge_out;
  std::vector<std::string> merge_parts_in;
  CLI::App* merge_cmd =
      app.add_subcommand("merge", "Join the part files of a sharded sweep into its summary CSV");
  merge_cmd->add_option("--out", merge_out, "Output CSV")->required();
  merge_cmd->add_option("parts", merge_parts_in, "Part files")->required()->check(CLI::ExistingFile);

  SweepCli gen;
  CLI::App* gen_cmd =
      app.add_subcommand("generate", "Write the problems of a sweep config to a problems CSV");
  add_sweep_config_flags(gen_cmd, &gen);
  gen_cmd->add_option("--out", gen.out, "Output problems CSV")->required();

  std::string solver_name, solve_in, solve_out;
  std::vector<std::string> solve_options;
  int solve_threads = 0;
  CLI::App* solve_cmd = app.add_subcommand("solve", "Solve every problem of a problems CSV with one solver");
  solve_cmd->add_option("--solver", solver_name, "Solver name (see `pnpbench list`)")->required();
  solve_cmd->add_option("--in", solve_in, "Problems CSV")->required()->check(CLI::ExistingFile);
  solve_cmd->add_option("--out", solve_out, "Estimates CSV")->required();
  solve_cmd->add_option("--option", solve_options, "Solver option KEY=VALUE (repeatable)");
  solve_cmd->add_option("--threads", solve_threads, "Threads (default: all cores)")
      ->check(CLI::NonNegativeNumber);

  ReproduceOptions repro;
  CLI::App* repro_cmd = app.add_subcommand(
      "reproduce",
      "Run every sweep of experiments/paper/ (the paper's synthetic figures), write OUT_DIR/NAME.csv, "
      "draw each as PNG and SVG; solvers that cannot be made here are left out and named");
  repro_cmd->add_flag("--quick", repro.quick,
                      "200 problems per level instead of 2000 at fewer levels (sigma = 0, 3, ..., 30 px; "
                      "r = 0, 0.1, ..., 0.5), into results/quick/paper/ (the main job)");
  repro_cmd->add_option("--out-dir", repro.out_dir,
                        "Output folder (default: results/paper, results/quick/paper)");
  repro_cmd->add_option("--configs", repro.config_dir, "Folder of sweep configs")->capture_default_str();
  repro_cmd
      ->add_option("--samples", repro.samples,
                   "Problems per level (default: the configs' 2000, 200 with --quick)")
      ->check(CLI::PositiveNumber);
  repro_cmd->add_option("--threads", repro.threads, "Threads (default: all cores)")
      ->check(CLI::NonNegativeNumber);
  repro_cmd->add_option("--python", repro.python, "Python with matplotlib for the plots")
      ->capture_default_str();
  repro_cmd->add_option("--cache", repro.cache_dir,
                        "Keep each figure's per-solver rows here and reuse those whose sweep is unchanged "
                        "(the learned solvers are never cached; clear it after changing a classical solver)");
  repro_cmd->add_option("--exclude", repro.exclude, "Leave this solver out of every figure (repeatable)");
  bool repro_no_plots = false, repro_quiet = false;
  repro_cmd->add_flag("--no-plots", repro_no_plots, "Write the CSVs only");
  repro_cmd->add_flag("--quiet", repro_quiet, "No progress lines");

  std::string compare_baseline, compare_new;
  double compare_tolerance = 0.05;
  CLI::App* compare_cmd = app.add_subcommand(
      "compare",
      "Print each solver and level of NEW that is worse than BASELINE (err3d mean or median up by more than "
      "the tolerance, relative; failure rate up by more than it, absolute; a row missing); "
      "exit 1 if any, 2 on an unreadable file");
  compare_cmd->add_option("baseline", compare_baseline, "Baseline summary CSV")->required();
  compare_cmd->add_option("new", compare_new, "New summary CSV")->required();
  compare_cmd->add_option("--tolerance", compare_tolerance, "Tolerance")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);

  // Each subcommand's callback runs its command; modules add their own subcommands the same way.
  int exit_code = 0;
  app.get_subcommand("list")->callback([&] { exit_code = run_list(); });
  sweep_cmd->callback([&] { exit_code = run_sweep_command(sweep); });
  merge_cmd->callback([&] { exit_code = run_merge(merge_out, merge_parts_in); });
  gen_cmd->callback([&] { exit_code = run_generate(gen); });
  solve_cmd->callback(
      [&] { exit_code = run_solve(solver_name, solve_in, solve_out, solve_options, solve_threads); });
  repro_cmd->callback([&] {
    repro.plots = !repro_no_plots;
    repro.progress = !repro_quiet;
    exit_code = run_reproduce(repro);
  });
  compare_cmd->callback([&] { exit_code = run_compare(compare_baseline, compare_new, compare_tolerance); });
  add_net_commands(app, &exit_code);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  return exit_code;
}

}  // namespace
}  // namespace pnpbench

int main(int argc, char** argv) {
  try {
    return pnpbench::main_impl(argc, argv);
  } catch (const std::exception& e) {
    std::cerr << "pnpbench: error: " << e.what() << '\n';
    return 1;
  }
}
