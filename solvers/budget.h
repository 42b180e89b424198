// One budget for every robust estimator (issue 37): the hypotheses it may draw, the confidence at which it
// may stop early and its inlier threshold, under the same three option names for every solver that samples
// pose hypotheses, so that a sweep's [budget] table (experiments/sweep.h) can set them all at once and a
// summary row can say what its solver ran with (the `params` column).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "solvers/solver.h"

namespace pnpbench {

class SolverRegistry;

struct Budget {
  int max_iterations = 1000;  // hypotheses drawn at most
  double confidence = 0.99;   // the estimator stops once it is this sure to have drawn an all-inlier sample
  double threshold_px = 8.0;  // inlier threshold (magsac: the largest noise scale), pixels
};

// The three option names, in the order budget_text writes them.
const std::vector<std::string>& budget_keys();

// Older names some solvers still accept for a budget option (`iterations` and `reprojection_px` of
// solvePnPRansac's wrappers, `reprojection_px` of opengv-p3p): each maps to its budget key.
struct BudgetAlias {
  const char* alias;
  const char* key;
};
const std::vector<BudgetAlias>& budget_aliases();

// The option keys a robust estimator declares: budget_keys(), then those of `aliases` (names from
// budget_aliases()) it accepts.
std::vector<std::string> budget_option_keys(const std::vector<std::string>& aliases = {});

// `params` with every alias renamed to its key. Throws std::invalid_argument "options 'iterations' and
// 'max_iterations' are one option ('iterations' is its older name): give one" when both are given.
SolverParams canonical_budget_params(const SolverParams& params);

// The budget `params` set over `defaults` (aliases accepted), each option range-checked under the name it was
// given by: max_iterations 1 to kMaxRansacIterations, confidence strictly inside (0, 1), threshold_px > 0 and
// at most kMaxThresholdPx. Throws std::invalid_argument naming the option.
Budget read_budget(const SolverParams& params, const Budget& defaults);

// "max_iterations=100;confidence=0.99;threshold_px=8": the keys in budget_keys() order, each number in the
// shortest form that reads back as the same double.
std::string budget_text(const Budget& budget);

// Where the budget of solver `name`, made with `params`, lives: `prefix` (empty, or a composite's prefix for
// its robust base's options, hybrid-lm's "ransac_"), the robust part's own options (`params` under that
// prefix, aliases included) and its defaults. Empty for a solver that samples no hypotheses. NAME+lm's is
// NAME's. Throws what SolverRegistry::info throws for an unknown solver.
struct BudgetTarget {
  std::string prefix;
  SolverParams own;
  Budget defaults;
};
std::optional<BudgetTarget> budget_target(const SolverRegistry& registry, const std::string& name,
                                          const SolverParams& params);

// The budget `name` runs with when made with `params`, or none for a solver without one.
std::optional<Budget> effective_budget(const SolverRegistry& registry, const std::string& name,
                                       const SolverParams& params);

}  // namespace pnpbench
