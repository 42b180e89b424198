// `pnpbench sweep`, `merge` and `generate`: a sweep config's summary CSV (or a shard's part file), the join
// of part files, and the config's problems as a problems CSV.
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "experiments/cli/commands.h"
#include "experiments/config.h"
#include "experiments/parts.h"
#include "experiments/problem_io.h"
#include "experiments/summary.h"
#include "experiments/sweep.h"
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
    const GeneratorOptions level = config.level(l);
    for (int64_t i = 0; i < config.samples; ++i) {
      ProblemRecord r;
      r.id = l * config.samples + i;
      r.problem = generate_problem(level, config.seed, l, i);
      r.level = l;
      r.noise_px = level.noise_px;
      r.outlier_ratio = level.outlier_ratio;
      records.push_back(std::move(r));
    }
  }
  write_problems_csv(records, cli.out);
  std::cerr << "wrote " << records.size() << " problems to " << cli.out << '\n';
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
  sweep_cmd->callback([sweep, exit_code] { *exit_code = run_sweep_command(*sweep); });

  auto merge_out = std::make_shared<std::string>();
  auto merge_in = std::make_shared<std::vector<std::string>>();
  CLI::App* merge_cmd =
      app.add_subcommand("merge", "Join the part files of a sharded sweep into its summary CSV");
  merge_cmd->add_option("--out", *merge_out, "Output CSV")->required();
  merge_cmd->add_option("parts", *merge_in, "Part files")->required()->check(CLI::ExistingFile);
  merge_cmd->callback([merge_out, merge_in, exit_code] { *exit_code = run_merge(*merge_out, *merge_in); });

  auto gen = std::make_shared<SweepCli>();
  CLI::App* gen_cmd =
      app.add_subcommand("generate", "Write the problems of a sweep config to a problems CSV");
  add_sweep_config_flags(gen_cmd, gen.get());
  gen_cmd->add_option("--out", gen->out, "Output problems CSV")->required();
  gen_cmd->callback([gen, exit_code] { *exit_code = run_generate(*gen); });
}

}  // namespace pnpbench
