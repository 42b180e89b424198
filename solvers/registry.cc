#include "solvers/registry.h"

#include "solvers/lm_refine.h"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <stdexcept>

#include "common/parse.h"
#include "synth/rng.h"

namespace pnpbench {

SolverRegistry& SolverRegistry::instance() {
  static SolverRegistry registry;
  return registry;
}

void SolverRegistry::add(SolverInfo info) {
  if (contains(info.name)) {
    const std::string& first = this->info(info.name).plugin;
    throw std::logic_error(
        "solver '" + info.name + "' registered twice (" +
        (first.empty() ? "pnpbench has a solver of that name" : "first by plugin " + first) + ")");
  }
  infos_.push_back(std::move(info));
}

bool SolverRegistry::contains(const std::string& name) const {
  if (is_lm_name(name)) return contains(lm_base_name(name));
  return std::any_of(infos_.begin(), infos_.end(), [&](const SolverInfo& i) { return i.name == name; });
}

std::unique_ptr<Solver> SolverRegistry::make(const std::string& name, const SolverParams& params) const {
  try {
    return make_unchecked(name, params);
  } catch (const std::invalid_argument& e) {
    // An option's own message ("solver option 'hypotheses' ... out of range") names the solver here once.
    const std::string what = e.what();
    if (what.rfind("solver '", 0) == 0 || what.rfind("unknown solver", 0) == 0) throw;
    throw std::invalid_argument("solver " + quoted_excerpt(name) + ": " + what);
  }
}

std::unique_ptr<Solver> SolverRegistry::make_unchecked(const std::string& name,
                                                       const SolverParams& params) const {
  if (is_lm_name(name)) {
    const std::string base = lm_base_name(name);
    SolverParams base_params, lm_params;
    split_lm_params(params, &base_params, &lm_params);
    std::unique_ptr<Solver> solver = make_unchecked(base, base_params);
    if (!solver->accepts(CorrType::kPoint))
      throw std::invalid_argument("solver '" + name + "': +lm refines reprojection errors, and '" + base +
                                  "' takes no point correspondences");
    return make_lm_refined(std::move(solver), LmRefineOptions::from_params(lm_params));
  }
  const SolverInfo* it = &info(name);
  for (const auto& kv : params.values) {
    if (std::find(it->option_keys.begin(), it->option_keys.end(), kv.first) == it->option_keys.end()) {
      std::string keys;
      for (const std::string& k : it->option_keys) keys += (keys.empty() ? "" : ", ") + k;
      throw std::invalid_argument("solver '" + name + "' has no option " + quoted_excerpt(kv.first) +
                                  " (options: " + (keys.empty() ? "none" : keys) + ")");
    }
  }
  return it->make(params);
}

const SolverInfo& SolverRegistry::info(const std::string& name) const {
  if (is_lm_name(name)) return info(lm_base_name(name));
  auto it = std::find_if(infos_.begin(), infos_.end(), [&](const SolverInfo& i) { return i.name == name; });
  if (it == infos_.end()) {
    std::string known;
    for (const SolverInfo& i : list()) known += (known.empty() ? "" : ", ") + i.name;
    throw std::invalid_argument("unknown solver " + quoted_excerpt(name) + " (known: " + known + ")");
  }
  return *it;
}

std::string SolverRegistry::weights_digest(const std::string& name, const SolverParams& params) const {
  SolverParams base_params = params, lm_params;
  if (is_lm_name(name)) {
    base_params = {};
    split_lm_params(params, &base_params, &lm_params);
  }
  const SolverInfo& entry = info(name);
  const std::string weights = entry.weights_digest ? entry.weights_digest(base_params) : "";
  if (entry.plugin_digest.empty()) return weights;
  return weights + (weights.empty() ? "" : "-") + "plugin" + entry.plugin_digest;
}

std::string file_digest(const std::vector<std::string>& paths) {
  uint64_t h = 0x243f6a8885a308d3ULL;
  for (const std::string& path : paths) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw std::runtime_error(path + ": cannot open to digest");
    for (auto it = std::istreambuf_iterator<char>(in); it != std::istreambuf_iterator<char>(); ++it)
      h = mix64(h ^ static_cast<unsigned char>(*it));
    h = mix64(h ^ 0xff);  // a file boundary, so that moving bytes between files changes the digest
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

std::vector<SolverInfo> SolverRegistry::list() const {
  std::vector<SolverInfo> out = infos_;
  std::sort(out.begin(), out.end(), [](const SolverInfo& a, const SolverInfo& b) { return a.name < b.name; });
  return out;
}

}  // namespace pnpbench
