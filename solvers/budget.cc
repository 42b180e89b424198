#include "solvers/budget.h"

#include <algorithm>
#include <charconv>
#include <stdexcept>

#include "solvers/lm_refine.h"
#include "solvers/registry.h"

namespace pnpbench {
namespace {

// The shortest text that reads back as `v`, so that the params column says exactly what ran.
std::string shortest(double v) {
  char buf[64];
  const auto result = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, result.ptr);
}

// The key of `params` that gives budget option `key`: the key itself or one of its aliases (at most one of
// them: canonical_budget_params refuses both), or empty.
std::string given_as(const SolverParams& params, const std::string& key) {
  if (params.has(key)) return key;
  for (const BudgetAlias& a : budget_aliases())
    if (a.key == key && params.has(a.alias)) return a.alias;
  return "";
}

}  // namespace

const std::vector<std::string>& budget_keys() {
  static const std::vector<std::string> kKeys = {"max_iterations", "confidence", "threshold_px"};
  return kKeys;
}

const std::vector<BudgetAlias>& budget_aliases() {
  static const std::vector<BudgetAlias> kAliases = {{"iterations", "max_iterations"},
                                                    {"reprojection_px", "threshold_px"}};
  return kAliases;
}

std::vector<std::string> budget_option_keys(const std::vector<std::string>& aliases) {
  std::vector<std::string> keys = budget_keys();
  for (const std::string& a : aliases) {
    const bool known = std::any_of(budget_aliases().begin(), budget_aliases().end(),
                                   [&](const BudgetAlias& b) { return a == b.alias; });
    if (!known) throw std::logic_error("'" + a + "' is no alias of a budget option");
    keys.push_back(a);
  }
  return keys;
}

SolverParams canonical_budget_params(const SolverParams& params) {
  SolverParams out = params;
  for (const BudgetAlias& a : budget_aliases()) {
    const auto it = out.values.find(a.alias);
    if (it == out.values.end()) continue;
    if (out.has(a.key))
      throw std::invalid_argument(std::string("options '") + a.alias + "' and '" + a.key +
                                  "' are one option ('" + a.alias + "' is its older name): give one");
    out.values[a.key] = it->second;
    out.values.erase(a.alias);
  }
  return out;
}

Budget read_budget(const SolverParams& params, const Budget& defaults) {
  canonical_budget_params(params);  // refuses an alias given beside its key
  Budget b = defaults;
  const std::string iterations = given_as(params, "max_iterations");
  if (!iterations.empty())
    b.max_iterations = params.get_int(iterations, b.max_iterations, 1, kMaxRansacIterations);
  const std::string confidence = given_as(params, "confidence");
  if (!confidence.empty()) {
    b.confidence = params.get_double(confidence, b.confidence, 0, 1);
    if (!(b.confidence > 0 && b.confidence < 1)) throw std::invalid_argument("confidence must lie in (0, 1)");
  }
  const std::string threshold = given_as(params, "threshold_px");
  if (!threshold.empty()) {
    b.threshold_px = params.get_double(threshold, b.threshold_px, 0, kMaxThresholdPx);
    if (!(b.threshold_px > 0)) throw std::invalid_argument(threshold + " must be > 0");
  }
  return b;
}

std::string budget_text(const Budget& budget) {
  return "max_iterations=" + std::to_string(budget.max_iterations) +
         ";confidence=" + shortest(budget.confidence) + ";threshold_px=" + shortest(budget.threshold_px);
}

std::optional<BudgetTarget> budget_target(const SolverRegistry& registry, const std::string& name,
                                          const SolverParams& params) {
  if (is_lm_name(name)) {
    SolverParams base, lm;
    split_lm_params(params, &base, &lm);
    return budget_target(registry, lm_base_name(name), base);
  }
  const SolverInfo& info = registry.info(name);
  if (info.budget) return BudgetTarget{"", params, *info.budget};
  if (!info.budget_base) return std::nullopt;
  const auto [prefix, base_name] = info.budget_base(params);
  SolverParams base;
  for (const auto& [key, value] : params.values)
    if (key.compare(0, prefix.size(), prefix) == 0) base.values[key.substr(prefix.size())] = value;
  std::optional<BudgetTarget> target = budget_target(registry, base_name, base);
  if (target) target->prefix = prefix + target->prefix;
  return target;
}

std::optional<Budget> effective_budget(const SolverRegistry& registry, const std::string& name,
                                       const SolverParams& params) {
  const std::optional<BudgetTarget> target = budget_target(registry, name, params);
  if (!target) return std::nullopt;
  return read_budget(target->own, target->defaults);
}

}  // namespace pnpbench
