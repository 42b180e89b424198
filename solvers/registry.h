// Solvers by name. Each module registers its solvers in one function (register_classical_solvers here,
// register_net_solvers in nets/); register_all_solvers() in the app calls them all.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "solvers/solver.h"

namespace pnpbench {

struct SolverInfo {
  std::string name;
  std::string description;               // one line, for `pnpbench list`
  std::vector<std::string> option_keys;  // the SolverParams keys it reads
  std::function<std::unique_ptr<Solver>(const SolverParams&)> make;
  // The largest err3d (over the diameter) it may show on noiseless inlier data: ~0 for a geometric solver,
  // the accuracy it was trained to for a learned one. The shared property suite asserts it.
  double noiseless_err3d_bound = 1e-6;
};

class SolverRegistry {
 public:
  static SolverRegistry& instance();
  void add(SolverInfo info);  // throws on a duplicate name
  bool contains(const std::string& name) const;
  // Any registered NAME also exists as NAME+lm (solvers/lm_refine.h), whose lm_* options go to the
  // refinement. Throws std::invalid_argument naming the unknown solver (and the known ones) or the unknown
  // option.
  std::unique_ptr<Solver> make(const std::string& name, const SolverParams& params = {}) const;
  std::vector<SolverInfo> list() const;  // sorted by name

 private:
  std::vector<SolverInfo> infos_;
};

void register_classical_solvers(SolverRegistry& registry);
void register_pvnet_solvers(SolverRegistry& registry);

}  // namespace pnpbench
