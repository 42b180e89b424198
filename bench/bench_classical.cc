// Time per solve of the classical solvers on the paper's protocol (one thread, 1600 correspondences).
#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>

#include "experiments/register_all.h"
#include "solvers/registry.h"
#include "synth/generator.h"

namespace pnpbench {
namespace {

void BM_Solver(benchmark::State& state, const std::string& name, double noise_px, double outlier_ratio) {
  register_all_solvers();
  cv::setNumThreads(1);
  GeneratorOptions gen;
  gen.noise_px = noise_px;
  gen.outlier_ratio = outlier_ratio;
  std::vector<Problem> problems;
  for (int i = 0; i < 64; ++i) problems.push_back(generate_problem(gen, 1234, 0, i));
  const auto solver = SolverRegistry::instance().make(name);
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(solver->solve(problems[i++ % problems.size()]));
  }
  state.SetItemsProcessed(state.iterations());
}

BENCHMARK_CAPTURE(BM_Solver, ransac_epnp_s5_r10, std::string("ransac-epnp"), 5.0, 0.1)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Solver, ransac_p3p_s5_r10, std::string("ransac-p3p"), 5.0, 0.1)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Solver, epnp_all_s5_r10, std::string("epnp-all"), 5.0, 0.1)
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace pnpbench

BENCHMARK_MAIN();
