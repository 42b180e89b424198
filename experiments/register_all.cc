#include "experiments/register_all.h"

#include <mutex>

#include "solvers/registry.h"
#if PNPBENCH_WITH_TORCH
#include "nets/net_solvers.h"
#endif

namespace pnpbench {

void register_all_solvers() {
  static std::once_flag once;
  std::call_once(once, [] {
    SolverRegistry& registry = SolverRegistry::instance();
    register_classical_solvers(registry);
#if PNPBENCH_WITH_TORCH
    register_net_solvers(registry);
#endif
    register_pvnet_solvers(registry);
  });
}

bool learned_solvers_built() { return PNPBENCH_WITH_TORCH; }

std::string unregistered_solvers_note() {
  if (learned_solvers_built()) return "";
  return "not in this build: the learned solvers net-grouped, net-ungrouped and net-ungrouped-wide (and "
         "their "
         "+lm hybrids); it was configured with -DPNPBENCH_WITH_TORCH=OFF, without LibTorch";
}

}  // namespace pnpbench
