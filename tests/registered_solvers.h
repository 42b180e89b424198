// The registered solvers that the suites over every solver run.
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

#include "solvers/registry.h"

namespace pnpbench::testing {

// The registered solvers' names but those of learned solvers whose weights do not ship, which cannot be
// made without a `weights` option (net-generic until it is trained, issue 27; tests/test_nets.cc checks its
// refusal and runs it on weights of its own).
inline std::vector<std::string> makeable_solver_names() {
  std::vector<std::string> names;
  for (const SolverInfo& info : SolverRegistry::instance().list()) {
    if (info.learned) {
      try {
        SolverRegistry::instance().make(info.name);
      } catch (const std::invalid_argument& e) {
        if (std::string(e.what()).find(": no weights: ") != std::string::npos) continue;
      }
    }
    names.push_back(info.name);
  }
  return names;
}

}  // namespace pnpbench::testing
