// `pnpbench train` and `pnpbench bench-nets`: the learned solvers' training and their speed. Built only with
// PNPBENCH_WITH_TORCH (it links nets/).
#include <algorithm>
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "common/file_io.h"
#include "experiments/cli/commands.h"
#include "nets/local_mlp.h"
#include "nets/net_solvers.h"
#include "nets/train.h"
#include "nets/train_kernels.h"

namespace pnpbench {
namespace {

struct TrainCli {
  std::string config, out, log, checkpoint;
  int64_t samples = 0;
  int64_t stop_after = 0;
  int threads = 0;
  bool resume = false, overwrite = false, quiet = false;
};

void set_train_config_from_cli(const TrainCli& cli, TrainConfig* config) {
  if (cli.samples > 0) config->samples = cli.samples;
  if (!cli.out.empty()) {
    config->out = cli.out;
    if (cli.checkpoint.empty()) config->checkpoint = cli.out + ".ckpt";
  }
  if (!cli.log.empty()) config->log = cli.log;
  if (!cli.checkpoint.empty()) config->checkpoint = cli.checkpoint;
  if (cli.threads > 0) config->threads = cli.threads;
  const std::string err = config->check();
  if (!err.empty()) throw std::invalid_argument(cli.config + " with the command-line overrides: " + err);
}

int run_train(const TrainCli& cli) {
  TrainConfig config = load_train_config(cli.config);
  set_train_config_from_cli(cli, &config);
  for (const auto& [path, what] : {std::pair<const std::string&, const char*>{config.out, "out"},
                                   {config.log, "log"},
                                   {config.checkpoint, "checkpoint"}})
    if (!path.empty()) check_output_path(path, what);
  refuse_output_over_input(config.out, "out", cli.config, "--config");
  refuse_output_over_input(config.log, "log", cli.config, "--config");
  refuse_output_over_input(config.checkpoint, "checkpoint", cli.config, "--config");
  TrainRunOptions options;
  options.resume = cli.resume;
  options.overwrite = cli.overwrite;
  options.stop_after = cli.stop_after;
  options.progress = !cli.quiet;
  const TrainSummary s = train(config, options);
  if (!s.finished)
    std::cerr << config.name << ": stopped at step " << s.steps << "; continue with --resume (checkpoint "
              << config.checkpoint << ")\n";
  return 0;
}

// bench-nets' sizes are bounded so that a typo cannot ask for hours or gigabytes.
constexpr int kMaxBenchSteps = 100000, kMaxBenchRepeats = 1000, kMaxBenchProblems = 1000000;
// The batch-1 latency is timed on the first problems of the set, one call each: enough for its quantiles.
constexpr int kLatencyProblems = 500;

struct BenchCli {
  int threads = 2, train_steps = 10, repeats = 5, problems = 2048;
  std::string arch = "grouped";
};

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

int run_bench(const BenchCli& cli) {
  const NetArch arch = parse_net_arch(cli.arch);
  std::printf("bench-nets: %s network, %d LibTorch threads, %u hardware threads\n", to_string(arch).c_str(),
              cli.threads, std::thread::hardware_concurrency());
  TrainConfig config;
  config.name = "bench";
  config.arch = arch;
  config.samples = 1;
  config.seed = 1;
  config.threads = cli.threads;
  config.out = config.log = config.checkpoint = "unused";
  double kernels_median = 0;
  for (const TrainPath path : {TrainPath::kKernels, TrainPath::kLibTorch}) {
    const bool libtorch = path == TrainPath::kLibTorch;
    std::string report;
    const std::vector<double> train = bench_training(config, path, 3, cli.train_steps, cli.repeats, &report);
    const std::string isa = train_kernels_isa();
    const std::string kernel = libtorch          ? "libtorch: autograd and torch::optim::Adam"
                               : isa == "avx512" ? "kernels: pnpbench's own, AVX-512"
                               : isa == "avx2"   ? "kernels: pnpbench's own, AVX2 + FMA (no AVX-512)"
                                                 : "kernels: pnpbench's own, portable (no AVX2)";
    std::printf(
        "training (%s): median %.0f samples/s (batch 32, m = 200, 1600 correspondences; %d repeats of %d "
        "steps; min %.0f, max %.0f)\n  %s\n",
        kernel.c_str(), median(train), cli.repeats, cli.train_steps,
        *std::min_element(train.begin(), train.end()), *std::max_element(train.begin(), train.end()),
        report.c_str());
    if (!libtorch) kernels_median = median(train);
    if (libtorch)
      std::printf("training: kernels / libtorch = %.2f (medians of this run)\n",
                  kernels_median / median(train));
  }
  for (const Precision precision : {Precision::kFp32, Precision::kBf16}) {
    const std::vector<double> inf =
        bench_inference(arch, CorrType::kPoint, cli.problems, cli.threads, cli.repeats, precision);
    const char* kernel = LocalMlp::kernel_name(precision);
    std::printf(
        "inference (precision %s): median %.0f problems/s (1600 correspondences each, batches of 256, %d "
        "problems per repeat, %d repeats; min %.0f, max %.0f)\n",
        kernel, median(inf), cli.problems, cli.repeats, *std::min_element(inf.begin(), inf.end()),
        *std::max_element(inf.begin(), inf.end()));
    // What one image at a time waits: a batch of one, against the share of a batch above.
    std::vector<double> ms = bench_latency(arch, CorrType::kPoint, std::min(cli.problems, kLatencyProblems),
                                           cli.threads, precision);
    std::sort(ms.begin(), ms.end());
    std::printf(
        "latency at batch 1 (precision %s): median %.3f ms a problem (%zu problems one at a time; p10 %.3f, "
        "p90 %.3f ms), against %.3f ms a problem's share of the batched run above\n",
        kernel, median(ms), ms.size(), ms[ms.size() / 10], ms[(ms.size() * 9) / 10], 1000.0 / median(inf));
  }

  return 0;
}

}  // namespace

void add_train_commands(CLI::App& app, int* exit_code) {
  auto train_cli = std::make_shared<TrainCli>();
  CLI::App* train = app.add_subcommand("train", "Train a learned solver's network on online synthetic data");
  train->add_option("--config", train_cli->config, "Training config (TOML)")
      ->required()
      ->check(CLI::ExistingFile);
  train->add_option("--samples", train_cli->samples, "Sample budget (overrides the config)")
      ->check(integer_flag(1, INT64_MAX));
  train->add_option("--out", train_cli->out, "Weight file (overrides the config; checkpoint: OUT.ckpt)");
  train->add_option("--log", train_cli->log, "CSV log (overrides the config)");
  train->add_option("--checkpoint", train_cli->checkpoint, "Checkpoint file (overrides the config)");
  train->add_option("--threads", train_cli->threads, "LibTorch threads (overrides the config)")
      ->check(threads_range(1));
  CLI::Option* resume = train->add_flag("--resume", train_cli->resume, "Continue from the checkpoint");
  train
      ->add_flag("--overwrite", train_cli->overwrite,
                 "Start over although a checkpoint exists (replacing it and the log)")
      ->excludes(resume);
  train->add_option("--stop-after", train_cli->stop_after, "Stop after this many steps, with a checkpoint")
      ->check(integer_flag(1, INT64_MAX));
  train->add_flag("--quiet", train_cli->quiet, "No progress lines");
  train->callback([train_cli, exit_code] { *exit_code = run_train(*train_cli); });

  auto bench_cli = std::make_shared<BenchCli>();
  CLI::App* bench = app.add_subcommand(
      "bench-nets", "Training samples/s, batched inference problems/s and the latency at batch 1");
  bench->add_option("--threads", bench_cli->threads, "LibTorch threads")->check(threads_range(1));
  bench->add_option("--train-steps", bench_cli->train_steps, "Training steps per repeat")
      ->check(integer_flag(1, kMaxBenchSteps));
  bench->add_option("--repeats", bench_cli->repeats, "Repeats (the median is reported)")
      ->check(integer_flag(1, kMaxBenchRepeats));
  bench->add_option("--problems", bench_cli->problems, "Problems per inference repeat")
      ->check(integer_flag(1, kMaxBenchProblems));
  bench->add_option("--arch", bench_cli->arch, "grouped, ungrouped, ungrouped-wide or generic");
  bench->callback([bench_cli, exit_code] { *exit_code = run_bench(*bench_cli); });
}

}  // namespace pnpbench
