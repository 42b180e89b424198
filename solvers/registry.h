// Solvers by name. Each module registers its solvers in one function (register_classical_solvers here,
// register_net_solvers in nets/); register_all_solvers() in the app calls them all.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "solvers/budget.h"
#include "solvers/solver.h"
#include "synth/generator.h"

namespace pnpbench {

// What a per-level tuning chose: the plain solver a sweep level is solved with (a registered name and its
// options) and a note for the summary's solver_note column.
struct LevelTuning {
  std::string solver;
  SolverParams params;
  std::string note;
};

struct SolverInfo {
  std::string name;
  std::string description;               // one line, for `pnpbench list`
  std::vector<std::string> option_keys;  // the SolverParams keys it reads
  std::function<std::unique_ptr<Solver>(const SolverParams&)> make;
  // The largest err3d (over the diameter) it may show on noiseless inlier data: ~0 for a geometric solver,
  // the accuracy it was trained to for a learned one. The shared property suite asserts it.
  double noiseless_err3d_bound = 1e-6;
  // A learned solver: its poses depend on weight files as well as on the problem and its options.
  bool learned = false;
  // Learned solvers: a digest of the weight files make(params) loads (empty when there are none), so that
  // `reproduce --cache` keys a learned solver's rows by its weights as well as by the sweep.
  std::function<std::string(const SolverParams&)> weights_digest = nullptr;
  // Optional per-level tuning, run by a sweep before each level (solvers themselves are stateless): from the
  // solver's options, the level's generator options, a seed for tuning problems distinct from the level's,
  // and a thread count, the plain solver that solves the level. Without it the sweep uses make(params).
  std::function<LevelTuning(const SolverParams&, const GeneratorOptions&, uint64_t tuning_seed, int threads)>
      tune = nullptr;
  // Set by the plugin loader for a plugin's solver (solvers/plugin.h), left empty by everyone else: the
  // plugin ("PATH (version V)", for `pnpbench list` and messages) and a digest of its shared library, which
  // SolverRegistry::weights_digest adds to the solver's digest. (Initialised, so that the brace-initialised
  // entries of the built-in solvers need not name them.)
  std::string plugin = "";
  std::string plugin_digest = "";
  // A robust estimator, one that samples pose hypotheses: its default budget (solvers/budget.h). It declares
  // budget_option_keys() and reads them with read_budget, and a sweep's [budget] table sets them. Unset for
  // every other solver, which a [budget] table leaves alone.
  std::optional<Budget> budget = std::nullopt;
  // A composite whose robust estimator is one of its bases (hybrid-lm): from its options, the prefix of that
  // base's options among its own and the base's name. Unset otherwise.
  std::function<std::pair<std::string, std::string>(const SolverParams&)> budget_base = nullptr;
};

// `info` as a robust estimator's entry, with its default budget (SolverInfo::budget).
inline SolverInfo robust_estimator(SolverInfo info, const Budget& defaults) {
  info.budget = defaults;
  return info;
}

class PluginLoader;

class SolverRegistry {
 public:
  static SolverRegistry& instance();
  void add(SolverInfo info);  // throws on a duplicate name
  bool contains(const std::string& name) const;
  // Any registered NAME also exists as NAME+lm (solvers/lm_refine.h), whose lm_* options go to the
  // refinement. Throws std::invalid_argument naming the unknown solver (and the known ones), the unknown
  // option, or the solver and an option out of its range ("solver 'pvnet-voting': solver option
  // 'hypotheses' 2000000000 is out of range (allowed: 1 to 100000)").
  std::unique_ptr<Solver> make(const std::string& name, const SolverParams& params = {}) const;
  // The entry of `name`; for NAME+lm, NAME's (the hybrid is learned when NAME is). Throws like make().
  const SolverInfo& info(const std::string& name) const;
  // The digest of what, besides the problem and its options, the poses of `name` made with `params` depend
  // on (for NAME+lm: NAME's, from its options): a learned solver's weight files (SolverInfo::weights_digest)
  // and a plugin's shared library (SolverInfo::plugin_digest). Empty for a built-in classical solver. Part
  // files carry it per solver (merge refuses parts whose digests differ), and `reproduce --cache` keys rows
  // by it.
  std::string weights_digest(const std::string& name, const SolverParams& params) const;
  std::vector<SolverInfo> list() const;  // sorted by name

 private:
  friend class PluginLoader;  // adds a plugin's solvers all or nothing (solvers/plugin.cc)
  std::unique_ptr<Solver> make_unchecked(const std::string& name, const SolverParams& params) const;
  std::vector<SolverInfo> infos_;
};

// A digest (16 hex digits) of the bytes of `paths`, in order, for SolverInfo::weights_digest; throws
// std::runtime_error for a file that cannot be read.
std::string file_digest(const std::vector<std::string>& paths);

void register_classical_solvers(SolverRegistry& registry);
void register_pvnet_solvers(SolverRegistry& registry);

}  // namespace pnpbench
