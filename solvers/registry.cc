#include "solvers/registry.h"

#include <algorithm>
#include <stdexcept>

namespace pnpbench {

SolverRegistry& SolverRegistry::instance() {
  static SolverRegistry registry;
  return registry;
}

void SolverRegistry::add(SolverInfo info) {
  if (contains(info.name)) throw std::logic_error("solver '" + info.name + "' registered twice");
  infos_.push_back(std::move(info));
}

bool SolverRegistry::contains(const std::string& name) const {
  return std::any_of(infos_.begin(), infos_.end(), [&](const SolverInfo& i) { return i.name == name; });
}

std::unique_ptr<Solver> SolverRegistry::make(const std::string& name, const SolverParams& params) const {
  auto it = std::find_if(infos_.begin(), infos_.end(), [&](const SolverInfo& i) { return i.name == name; });
  if (it == infos_.end()) {
    std::string known;
    for (const SolverInfo& i : list()) known += (known.empty() ? "" : ", ") + i.name;
    throw std::invalid_argument("unknown solver '" + name + "' (known: " + known + ")");
  }
  for (const auto& kv : params.values) {
    if (std::find(it->option_keys.begin(), it->option_keys.end(), kv.first) == it->option_keys.end()) {
      std::string keys;
      for (const std::string& k : it->option_keys) keys += (keys.empty() ? "" : ", ") + k;
      throw std::invalid_argument("solver '" + name + "' has no option '" + kv.first +
                                  "' (options: " + (keys.empty() ? "none" : keys) + ")");
    }
  }
  return it->make(params);
}

std::vector<SolverInfo> SolverRegistry::list() const {
  std::vector<SolverInfo> out = infos_;
  std::sort(out.begin(), out.end(), [](const SolverInfo& a, const SolverInfo& b) { return a.name < b.name; });
  return out;
}

}  // namespace pnpbench
