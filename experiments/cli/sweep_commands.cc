// `pnpbench sweep`, `merge`, `join` and `generate`: a sweep config's summary CSV (or a shard's part file),
// the join of part files or of summary CSVs of some solvers each, and the config's problems as a problems
// CSV.
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "common/file_io.h"
#include "common/parse.h"
#include "experiments/cli/commands.h"
#include "experiments/config.h"
#include "experiments/parts.h"
#include "experiments/problem_io.h"
#include "experiments/solve.h"
#include "experiments/summary.h"
#include "experiments/sweep.h"

namespace pnpbench {
namespace {

struct SweepCli {
  std::string config, out, shard, errors;
  int64_t samples = 0;  // 0: the config's
  uint64_t seed = 0;
  bool seed_given = false;
  int threads = 0;
  bool quiet = false;
  std::string pose_validity;      // empty: the config's
  std::vector<std::string> only;  // --solver: these of the config's solvers; empty: all
};

void add_sweep_config_flags(CLI::App* cmd, SweepCli* cli) {
  cmd->add_option("--config", cli->config, "Sweep config (TOML)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--samples", cli->samples, "Problems per level (overrides the config)")
      ->check(integer_flag(1, kMaxSweepSamples));
  cmd->add_option_function<std::string>(
         "--seed",
         [cli](const std::string& text) {
           cli->seed = parse_unsigned(text, "--seed");
           cli->seed_given = true;
         },
         "Seed (overrides the config)")
      ->check(unsigned_flag());
}

SweepConfig load_config_from_cli(const SweepCli& cli) {
  SweepConfig config = load_sweep_config(cli.config);
  if (cli.samples > 0) config.samples = cli.samples;
  if (cli.seed_given) config.seed = cli.seed;
  if (!cli.pose_validity.empty()) config.pose_validity = parse_pose_validity(cli.pose_validity);
  const std::string err = config.check();
  if (!err.empty()) throw std::invalid_argument(cli.config + " with the command-line overrides: " + err);
  if (!cli.only.empty()) {
    try {
      config = with_only_solvers(config, cli.only);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument("--solver: " + std::string(e.what()));
    }
  }
  return config;
}

// A problems file is about this many bytes per correspondence (a corr line at full precision), and
// generate refuses to write more than kMaxProblemsFileBytes.
constexpr double kBytesPerCorrespondence = 60;
constexpr double kMaxProblemsFileBytes = 20e9;

void set_sweep_options_from_cli(const SweepCli& cli, SweepRunOptions* options) {
  options->threads = cli.threads;
  options->progress = !cli.quiet;
  if (!cli.shard.empty()) parse_shard(cli.shard, &options->shard_index, &options->shard_count);
}

void write_errors_if_asked(const SweepResults& results, const std::string& path) {
  if (path.empty()) return;
  write_file_atomically(path, errors_csv_text(results));
  std::cerr << "wrote " << path << '\n';
}

int run_sweep_command(const SweepCli& cli) {
  const SweepConfig config = load_config_from_cli(cli);
  SweepRunOptions options;
  set_sweep_options_from_cli(cli, &options);
  const std::string out =
      cli.out.empty() ? config.name + (cli.shard.empty() ? ".csv" : ".part.csv") : cli.out;
  check_output_path(out, "--out");
  refuse_output_over_input(out, "--out", cli.config, "--config");
  refuse_output_over_config_files(out, "--out", config);
  if (!cli.errors.empty()) {
    check_output_path(cli.errors, "--errors");
    refuse_output_over_config_files(cli.errors, "--errors", config);
    if (!cli.shard.empty())
      throw std::invalid_argument("--errors needs every problem: with --shard, give it to `merge` instead");
    refuse_output_over_input(cli.errors, "--errors", cli.config, "--config");
    refuse_shared_outputs({{"--out", out}, {"--errors", cli.errors}});
  }
  const SweepResults results = run_sweep(config, options);
  if (cli.shard.empty()) {
    write_summary_csv(results, out);
  } else {
    write_part_csv(results, out);
  }
  std::cerr << "wrote " << out << '\n';
  write_errors_if_asked(results, cli.errors);
  return 0;
}

int run_merge(const std::string& out, const std::string& errors, const std::vector<std::string>& parts) {
  check_output_path(out, "--out");
  if (!errors.empty()) check_output_path(errors, "--errors");
  for (const std::string& part : parts) {
    refuse_output_over_input(out, "--out", part, "part");
    if (!errors.empty()) refuse_output_over_input(errors, "--errors", part, "part");
  }
  refuse_shared_outputs({{"--out", out}, {"--errors", errors}});
  const SweepResults results = merge_parts(parts);
  write_summary_csv(results, out);
  std::cerr << "wrote " << out << " from " << parts.size() << " parts\n";
  write_errors_if_asked(results, errors);
  return 0;
}

int run_join(const std::string& config_path, const std::string& out, const std::vector<std::string>& inputs) {
  check_output_path(out, "--out");
  refuse_output_over_input(out, "--out", config_path, "--config");
  std::vector<SummaryTable> tables;
  for (const std::string& input : inputs) tables.push_back(read_summary_csv(input));
  const std::vector<SummaryRow> rows = join_summaries(load_sweep_config(config_path), tables);
  // Written after every file is read: --out may be one of the inputs (a sweep's CSV with some solvers
  // redone).
  write_summary_csv(rows, out);
  std::cerr << "wrote " << out << " from " << inputs.size() << " files\n";
  return 0;
}

int run_generate(const SweepCli& cli) {
  const SweepConfig config = load_config_from_cli(cli);
  check_output_path(cli.out, "--out");
  refuse_output_over_input(cli.out, "--out", cli.config, "--config");
  refuse_output_over_config_files(cli.out, "--out", config);
  const int64_t problems = config.samples * config.num_levels();
  const double bytes = static_cast<double>(problems) * config.base.scene.keypoints.size() *
                       config.base.cluster_size * kBytesPerCorrespondence;
  if (bytes > kMaxProblemsFileBytes)
    throw std::invalid_argument(
        "generate: " + std::to_string(problems) + " problems of " + std::to_string(config.base.cluster_size) +
        " correspondences per keypoint would make a problems file of about " + plain_number(bytes / 1e9) +
        " GB, more than the " + plain_number(kMaxProblemsFileBytes / 1e9) +
        " GB generate writes; ask for fewer (--samples)");
  // Problem by problem into the file: memory stays that of one problem whatever the count.
  ProblemsWriter out(cli.out);
  for (int l = 0; l < config.num_levels(); ++l) {
    for (int64_t i = 0; i < config.samples; ++i) out.add(generate_problem_record(config, l, i));
  }
  out.commit();
  std::cerr << "wrote " << problems << " problems to " << cli.out << '\n';
  return 0;
}

}  // namespace

void add_sweep_commands(CLI::App& app, int* exit_code) {
  auto sweep = std::make_shared<SweepCli>();
  CLI::App* sweep_cmd = app.add_subcommand("sweep", "Run a sweep config and write its summary CSV");
  add_sweep_config_flags(sweep_cmd, sweep.get());
  sweep_cmd->add_option("--out", sweep->out, "Output CSV (default: NAME.csv, or NAME.part.csv with --shard)");
  sweep_cmd->add_option("--threads", sweep->threads, "Threads (default: all cores)")->check(threads_range(0));
  sweep_cmd->add_option("--shard", sweep->shard, "Run shard K of N (K/N) and write a part file for `merge`");
  sweep_cmd->add_flag("--quiet", sweep->quiet, "No progress line");
  sweep_cmd->add_option("--errors", sweep->errors,
                        "Also write the per-problem errors CSV (not with --shard)");
  add_pose_validity_flag(sweep_cmd, &sweep->pose_validity, "the config's pose_validity, else checked");
  sweep_cmd->add_option("--solver", sweep->only,
                        "Run only this one of the config's solvers (repeatable; its rows are those of the "
                        "whole sweep, for `join`)");
  sweep_cmd->callback([sweep, exit_code] { *exit_code = run_sweep_command(*sweep); });

  auto merge_out = std::make_shared<std::string>();
  auto merge_errors = std::make_shared<std::string>();
  auto merge_in = std::make_shared<std::vector<std::string>>();
  CLI::App* merge_cmd =
      app.add_subcommand("merge", "Join the part files of a sharded sweep into its summary CSV");
  merge_cmd->add_option("--out", *merge_out, "Output CSV")->required();
  merge_cmd->add_option("--errors", *merge_errors, "Also write the per-problem errors CSV");
  merge_cmd->add_option("parts", *merge_in, "Part files")->required()->check(CLI::ExistingFile);
  merge_cmd->callback([merge_out, merge_errors, merge_in, exit_code] {
    *exit_code = run_merge(*merge_out, *merge_errors, *merge_in);
  });

  auto join_config = std::make_shared<std::string>();
  auto join_out = std::make_shared<std::string>();
  auto join_in = std::make_shared<std::vector<std::string>>();
  CLI::App* join_cmd = app.add_subcommand(
      "join",
      "Join summary CSVs of one sweep config, each of some of its solvers (sweep --solver), into its summary "
      "CSV: each solver's rows from the last file that has it, checked against the config's levels");
  join_cmd->add_option("--config", *join_config, "The sweep config")->required()->check(CLI::ExistingFile);
  join_cmd->add_option("--out", *join_out, "Output CSV (may be one of the inputs)")->required();
  join_cmd->add_option("summaries", *join_in, "Summary CSVs")->required()->check(CLI::ExistingFile);
  join_cmd->callback([join_config, join_out, join_in, exit_code] {
    *exit_code = run_join(*join_config, *join_out, *join_in);
  });

  auto gen = std::make_shared<SweepCli>();
  CLI::App* gen_cmd =
      app.add_subcommand("generate", "Write the problems of a sweep config to a problems CSV");
  add_sweep_config_flags(gen_cmd, gen.get());
  gen_cmd->add_option("--out", gen->out, "Output problems CSV")->required();
  gen_cmd->callback([gen, exit_code] { *exit_code = run_generate(*gen); });
}

}  // namespace pnpbench
