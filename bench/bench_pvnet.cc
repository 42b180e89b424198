// Time per problem of PVNet's voting (8 clusters x 200 cells, 512 hypotheses each: about 0.8 M cosine tests)
// and of the two PVNet solvers, on one thread, on the paper's protocol with vector correspondences.
// Quote the median of the repetitions: bench_pvnet --benchmark_repetitions=10
// --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>

#include "experiments/register_all.h"
#include "solvers/pvnet_voting.h"
#include "solvers/registry.h"
#include "synth/generator.h"

namespace pnpbench {
namespace {

std::vector<Problem> vector_problems(double noise_px, double outlier_ratio) {
  GeneratorOptions gen;
  gen.corr_type = CorrType::kVector;
  gen.noise_px = noise_px;
  gen.outlier_ratio = outlier_ratio;
  std::vector<Problem> problems;
  for (int i = 0; i < 64; ++i) problems.push_back(generate_problem(gen, 1234, 0, i));
  return problems;
}

// ratio_window < 0: the voted keypoints only (pvnet-voting); >= 0: with the covariances (pvnet-uncertainty).
void BM_Voting(benchmark::State& state, double noise_px, double outlier_ratio, double ratio_window) {
  const std::vector<Problem> problems = vector_problems(noise_px, outlier_ratio);
  const PvnetVotingOptions options;
  size_t i = 0;
  for (auto _ : state)
    benchmark::DoNotOptimize(vote_keypoints(problems[i++ % problems.size()], options, ratio_window));
  state.counters["cosine_tests"] = 8.0 * 200 * options.hypotheses;
  state.SetItemsProcessed(state.iterations());
}

void BM_Solver(benchmark::State& state, const std::string& name, double noise_px, double outlier_ratio) {
  register_all_solvers();
  cv::setNumThreads(1);
  const std::vector<Problem> problems = vector_problems(noise_px, outlier_ratio);
  const auto solver = SolverRegistry::instance().make(name);
  size_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(solver->solve(problems[i++ % problems.size()]));
  state.SetItemsProcessed(state.iterations());
}

BENCHMARK_CAPTURE(BM_Voting, keypoints_s5_r10, 5.0, 0.1, -1.0)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Voting, with_covariance_s5_r10, 5.0, 0.1, 0.1)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Voting, keypoints_s0_r0, 0.0, 0.0, -1.0)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Solver, pvnet_voting_s5_r10, std::string("pvnet-voting"), 5.0, 0.1)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Solver, pvnet_uncertainty_s5_r10, std::string("pvnet-uncertainty"), 5.0, 0.1)
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace pnpbench

BENCHMARK_MAIN();
