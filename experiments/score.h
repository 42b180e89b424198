// Scoring poses that did not come from a sweep (`pnpbench score`, pnpbench.score in Python): the same
// metrics, failure policy and summary rows as a sweep (metrics.h, summary_rows), so that the estimates
// `pnpbench solve` writes for a `generate`d file give that sweep's rows, timing aside.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "experiments/metrics.h"
#include "experiments/problem_io.h"
#include "experiments/summary.h"

namespace pnpbench {

// The poses one solver gave: estimates[i] is that of problem i.
struct SolverEstimates {
  std::string solver;
  std::vector<Estimate> estimates;
};

enum class ScoreGroups {
  kByLevel,  // a row per level record (ascending), then one for the problems without one
  kAll,      // one row over all the problems
};

// A summary row per solver (in order) and group. A row takes corr_type from its problems, and the level,
// preset, swept variable and seed from their level records where those name them: the level's noise_px and
// outlier_ratio (NaN for problems without a level record, or a kAll group of several levels), the sweep's
// preset (empty where not named), swept (empty where not named: readers then infer it) and seed (0).
// Throws std::invalid_argument naming problem i by label(i) for a problem without ground truth, a group
// that mixes correspondence types, or a level whose problems disagree on its values.
std::vector<SummaryRow> score_rows(const std::vector<const ProblemRecord*>& problems,
                                   const std::vector<SolverEstimates>& solvers, FailurePolicy policy,
                                   ScoreGroups groups, const std::function<std::string(size_t)>& label);

// `pnpbench score`: the estimates of every solver in the estimates file (in order of first appearance),
// each of which must give exactly one estimate of every problem of the problems file, scored by level.
// Throws std::runtime_error naming the file (and line) for a missing, doubled or unknown problem.
std::vector<SummaryRow> score_files(const std::string& problems_path, const std::string& estimates_path,
                                    FailurePolicy policy);

}  // namespace pnpbench
