// The registered solvers that the suites over every solver run.
#pragma once

#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "solvers/registry.h"

namespace pnpbench::testing {

// The registered solvers' names but those of learned solvers whose weights do not ship, which cannot be
// made without a `weights` option (net-generic until it is trained, issue 27; tests/test_nets.cc checks its
// refusal and runs it on weights of its own). A network solver NAME ships weights when the models folder
// (PNPBENCH_MODELS_DIR, else results/models) holds NAME-point.pnw or NAME-vector.pnw (docs/training.md):
// only file names are looked at, since the suites list their parameters at each test process's start, where
// making or digesting every network cost about a second a process.
inline std::vector<std::string> makeable_solver_names() {
  const char* env = std::getenv("PNPBENCH_MODELS_DIR");
  const std::filesystem::path dir = env != nullptr && *env != '\0'
                                        ? std::filesystem::path(env)
                                        : std::filesystem::path(PNPBENCH_SOURCE_DIR) / "results/models";
  std::vector<std::string> names;
  for (const SolverInfo& info : SolverRegistry::instance().list()) {
    const bool network = info.learned && info.name.rfind("net-", 0) == 0;
    if (network && !std::filesystem::exists(dir / (info.name + "-point.pnw")) &&
        !std::filesystem::exists(dir / (info.name + "-vector.pnw")))
      continue;
    names.push_back(info.name);
  }
  return names;
}

}  // namespace pnpbench::testing
