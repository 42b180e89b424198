#include "experiments/register_all.h"

#include <mutex>

#include "nets/net_solvers.h"
#include "solvers/registry.h"

namespace pnpbench {

void register_all_solvers() {
  static std::once_flag once;
  std::call_once(once, [] {
    SolverRegistry& registry = SolverRegistry::instance();
    register_classical_solvers(registry);
    register_net_solvers(registry);
    register_pvnet_solvers(registry);
  });
}

}  // namespace pnpbench
