// `pnpbench reproduce` and `pnpbench compare`: the paper's figures from one command, and regression checks
// between two summary CSVs.
#include <cmath>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>

#include "experiments/cli/commands.h"
#include "experiments/compare.h"
#include "experiments/reproduce.h"

namespace pnpbench {
namespace {

struct ReproduceCli {
  ReproduceOptions options;
  bool no_plots = false, quiet = false;
};

int run_reproduce(ReproduceCli cli) {
  cli.options.plots = !cli.no_plots;
  cli.options.progress = !cli.quiet;
  const ReproduceReport report = reproduce(cli.options);
  std::cout << format_reproduce_report(report);
  return 0;
}

struct CompareCli {
  std::string baseline, now;
  double tolerance = 0.05;
};

// Exit status: 0 no regression, 1 a regression, 2 a file that cannot be read or is not a summary CSV.
int run_compare(const CompareCli& cli) {
  if (!std::isfinite(cli.tolerance) || cli.tolerance < 0) {
    std::cerr << "pnpbench compare: error: --tolerance must be a finite number >= 0, got "
              << plain_number(cli.tolerance) << '\n';
    return 2;
  }
  CompareOptions options;
  options.tolerance = cli.tolerance;
  CompareReport report;
  try {
    report = compare_summary_files(cli.baseline, cli.now, options);
  } catch (const std::runtime_error& e) {
    std::cerr << "pnpbench compare: error: " << e.what() << '\n';
    return 2;
  }
  std::cout << format_compare_report(report);
  return report.ok() ? 0 : 1;
}

}  // namespace

void add_report_commands(CLI::App& app, int* exit_code) {
  auto repro = std::make_shared<ReproduceCli>();
  ReproduceOptions& o = repro->options;
  CLI::App* repro_cmd = app.add_subcommand(
      "reproduce",
      "Run every sweep of experiments/paper/ (the paper's synthetic figures), write OUT_DIR/NAME.csv, "
      "draw each as PNG and SVG; solvers that cannot be made here are left out and named");
  repro_cmd->add_flag("--quick", o.quick,
                      "200 problems per level instead of 2000 at fewer levels (sigma = 0, 3, ..., 30 px; "
                      "r = 0, 0.1, ..., 0.5), into results/quick/paper/ (the main job)");
  repro_cmd->add_option("--out-dir", o.out_dir,
                        "Output folder (default: results/paper, results/quick/paper)");
  repro_cmd->add_option("--configs", o.config_dir, "Folder of sweep configs")->capture_default_str();
  repro_cmd
      ->add_option("--samples", o.samples,
                   "Problems per level (default: the configs' 2000, 200 with --quick)")
      ->check(integer_flag(1, kMaxSweepSamples));
  repro_cmd->add_option("--threads", o.threads, "Threads (default: all cores)")->check(threads_range(0));
  repro_cmd->add_option("--python", o.python, "Python with matplotlib for the plots")->capture_default_str();
  repro_cmd->add_option("--cache", o.cache_dir,
                        "Keep each figure's per-solver rows here and reuse those whose sweep is unchanged "
                        "(a learned solver's rows are keyed by its weights' digest too, a plugin's by its "
                        "file's; clear it after changing a built-in solver's code)");
  repro_cmd->add_option("--exclude", o.exclude, "Leave this solver out of every figure (repeatable)");
  repro_cmd->add_flag("--no-plots", repro->no_plots, "Write the CSVs only");
  repro_cmd->add_flag("--quiet", repro->quiet, "No progress lines");
  repro_cmd->callback([repro, exit_code] { *exit_code = run_reproduce(*repro); });

  auto compare = std::make_shared<CompareCli>();
  CLI::App* compare_cmd = app.add_subcommand(
      "compare",
      "Print each solver and level of NEW that is worse than BASELINE (err3d mean or median up by more than "
      "the tolerance, relative; failure rate up by more than it, absolute; a row missing); "
      "exit 1 if any, 2 on an unreadable file");
  compare_cmd->add_option("baseline", compare->baseline, "Baseline summary CSV")->required();
  compare_cmd->add_option("new", compare->now, "New summary CSV")->required();
  // Checked by run_compare, so that a bad value is exit 2 with a plain number (CLI11's NonNegativeNumber
  // printed its bound, DBL_MAX, in 309 digits).
  compare_cmd->add_option("--tolerance", compare->tolerance, "Tolerance (a finite number >= 0)")
      ->capture_default_str();
  compare_cmd->callback([compare, exit_code] { *exit_code = run_compare(*compare); });
}

}  // namespace pnpbench
