#include "solvers/registry.h"

#include "solvers/lm_refine.h"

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

namespace {
bool ends_with_lm(const std::string& name) {
  const std::string suffix = kLmSuffix;
  return name.size() > suffix.size() && name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0;
}
}  // namespace

bool SolverRegistry::contains(const std::string& name) const {
  if (ends_with_lm(name)) return contains(name.substr(0, name.size() - std::string(kLmSuffix).size()));
  return std::any_of(infos_.begin(), infos_.end(), [&](const SolverInfo& i) { return i.name == name; });
}

std::unique_ptr<Solver> SolverRegistry::make(const std::string& name, const SolverParams& params) const {
  if (ends_with_lm(name)) {
    // NAME+lm: the lm_* options configure the refinement, the rest go to the base solver.
    const std::string base = name.substr(0, name.size() - std::string(kLmSuffix).size());
    SolverParams base_params, lm_params;
    const std::vector<std::string> lm_keys = LmRefineOptions::keys();
    for (const auto& kv : params.values)
      (std::find(lm_keys.begin(), lm_keys.end(), kv.first) != lm_keys.end() ? lm_params : base_params)
          .values.insert(kv);
    std::unique_ptr<Solver> solver = make(base, base_params);
    if (!solver->accepts(CorrType::kPoint))
      throw std::invalid_argument("solver '" + name + "': +lm refines reprojection errors, and '" + base +
                                  "' takes no point correspondences");
    return make_lm_refined(std::move(solver), LmRefineOptions::from_params(lm_params));
  }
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
