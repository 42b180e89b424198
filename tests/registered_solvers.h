// The registered solvers that the suites over every solver run.
#pragma once

#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "solvers/registry.h"
#include "synth/scene.h"

namespace pnpbench::testing {

// The registered solvers' names but those of learned solvers whose weights do not ship, which cannot be
// made without a `weights` option (net-generic until it is trained, issue 27; tests/test_nets.cc checks its
// refusal and runs it on weights of its own). A network solver NAME ships weights when the models folder
// (PNPBENCH_MODELS_DIR, else results/models) holds NAME-point.pnw or NAME-vector.pnw (docs/training.md):
// only file names are looked at, since the suites list their parameters at each test process's start, where
// making or digesting every network cost about a second a process.
inline std::filesystem::path models_dir() {
  const char* env = std::getenv("PNPBENCH_MODELS_DIR");
  return env != nullptr && *env != '\0' ? std::filesystem::path(env)
                                        : std::filesystem::path(PNPBENCH_SOURCE_DIR) / "results/models";
}

inline std::vector<std::string> makeable_solver_names() {
  const std::filesystem::path dir = models_dir();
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

// Whether solver `name` takes point correspondences (and so has NAME+lm in the suites), for the suites'
// parameter lists, which every test process builds at its start: the learned solvers are not made for it
// (each loads its weights, about half a second a process in all). A network takes points when a point weight
// file of it ships (NAME-point.pnw, or NAME-SCENE-point.pnw for a named scene), hybrid-lm takes points only,
// and every other solver is made and asked. SolverProperties.TakesPointsAgreesWithAccepts checks the shortcut
// against accepts() for every solver.
inline bool takes_points(const std::string& name) {
  const SolverInfo& info = SolverRegistry::instance().info(name);
  if (info.learned && name.rfind("net-", 0) == 0) {
    const std::filesystem::path dir = models_dir();
    if (std::filesystem::exists(dir / (name + "-point.pnw"))) return true;
    for (const std::string& scene : scene_names())
      if (std::filesystem::exists(dir / (name + "-" + scene + "-point.pnw"))) return true;
    return false;
  }
  if (info.learned && name == "hybrid-lm") return true;
  return SolverRegistry::instance().make(name)->accepts(CorrType::kPoint);
}

}  // namespace pnpbench::testing
