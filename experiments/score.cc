#include "experiments/score.h"

#include "solvers/pose_validity.h"
#include "solvers/solver.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <stdexcept>

#include "experiments/csv.h"
#include "synth/scene.h"

namespace pnpbench {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The problems of one row, and what their level records say of it.
struct Group {
  std::vector<size_t> members;  // indices into the problems, in their order
  GeneratorOptions level;       // corr_type, noise_px and outlier_ratio of the row
  std::string preset, swept;
  uint64_t seed = 0;
};

// An estimate judged as a sweep judges a solve under pose_validity "checked" (docs/reference.md, "Pose
// validity"): a pose given for a degenerate problem, or one that breaks the rule, is a failure counted as
// invalid. A failure stays one (invalid where the file says so: `solve` failed an invalid pose).
Estimate judged(const Problem& problem, Estimate e) {
  if (!e.success) return e;
  e.invalid = false;
  const std::string degenerate = degenerate_problem_reason(problem);
  if (!degenerate.empty()) {
    Estimate failure;
    failure.ms = e.ms;
    failure.message = "degenerate problem: " + degenerate;
    return failure;
  }
  apply_pose_validity(problem, PoseValidity::kChecked, &e);
  return e;
}

bool same_number(double a, double b) { return a == b || (std::isnan(a) && std::isnan(b)); }

// The surface points of a problem's object. A problems file names its scene only (the level record's
// preset); a named scene's object is known, and it is the problem's when its keypoints and diameter are
// that scene's. Any other problem (a [scene] table's, a hand-made one) has no known surface: empty.
class Surfaces {
 public:
  const ObjectSurface& of(const Problem& p) {
    static const ObjectSurface kNone;
    const std::vector<std::string> names = scene_names();
    if (std::find(names.begin(), names.end(), p.scene) == names.end()) return kNone;
    auto it = scenes_.find(p.scene);
    if (it == scenes_.end()) {
      const Scene scene = named_scene(p.scene);
      it = scenes_.emplace(p.scene, Entry{scene, ObjectSurface(surface_points(scene.object))}).first;
    }
    const Scene& scene = it->second.scene;
    return scene.keypoints == p.keypoints_obj && scene.diameter() == p.diameter ? it->second.points : kNone;
  }

 private:
  struct Entry {
    Scene scene;
    ObjectSurface points;
  };
  std::map<std::string, Entry> scenes_;
};

}  // namespace

std::vector<SummaryRow> score_rows(const std::vector<const ProblemRecord*>& problems,
                                   const std::vector<SolverEstimates>& solvers, FailurePolicy policy,
                                   ScoreGroups groups, const std::function<std::string(size_t)>& label) {
  if (problems.empty()) throw std::invalid_argument("no problems to score");
  for (const SolverEstimates& s : solvers)
    if (s.estimates.size() != problems.size())
      throw std::invalid_argument("solver '" + s.solver + "' gives " + std::to_string(s.estimates.size()) +
                                  " estimates for " + std::to_string(problems.size()) + " problems");

  // Group key: the level record's LEVEL (-1: none, kept last); kAll puts everything in one.
  std::map<int, Group> by_level;
  for (size_t i = 0; i < problems.size(); ++i) {
    const ProblemRecord& r = *problems[i];
    if (!r.problem.has_ground_truth)
      throw std::invalid_argument(label(i) + " has no ground-truth pose (pose record): scoring needs one");
    const int key =
        groups == ScoreGroups::kAll ? 0 : (r.level >= 0 ? r.level : std::numeric_limits<int>::max());
    const auto [it, first] = by_level.try_emplace(key);
    Group& g = it->second;
    const double noise = r.level >= 0 ? r.noise_px : kNaN, outliers = r.level >= 0 ? r.outlier_ratio : kNaN;
    if (first) {
      g.level.corr_type = r.problem.corr_type;
      g.level.noise_px = noise;
      g.level.outlier_ratio = outliers;
      g.preset = r.preset;
      g.swept = r.swept;
      g.seed = r.seed;
    } else {
      const ProblemRecord& r0 = *problems[g.members.front()];
      if (r.problem.corr_type != g.level.corr_type)
        throw std::invalid_argument(label(i) + " has " + to_string(r.problem.corr_type) +
                                    " correspondences, but " + label(g.members.front()) +
                                    " (scored in the same row) has " + to_string(g.level.corr_type));
      const bool same = same_number(noise, g.level.noise_px) &&
                        same_number(outliers, g.level.outlier_ratio) && r.preset == g.preset &&
                        r.swept == g.swept && r.seed == g.seed;
      if (!same && groups == ScoreGroups::kByLevel && r.level >= 0)
        throw std::invalid_argument(
            label(i) + ": level " + std::to_string(r.level) + " is (noise_px " + format_number(noise) +
            ", outlier_ratio " + format_number(outliers) + ", preset '" + r.preset + "', swept '" + r.swept +
            "', seed " + std::to_string(r.seed) + ") but " + label(g.members.front()) + " gave (" +
            format_number(r0.noise_px) + ", " + format_number(r0.outlier_ratio) + ", '" + r0.preset + "', '" +
            r0.swept + "', " + std::to_string(r0.seed) + ")");
      // One row over several levels or sweeps: what they do not share is unknown.
      if (!same_number(noise, g.level.noise_px)) g.level.noise_px = kNaN;
      if (!same_number(outliers, g.level.outlier_ratio)) g.level.outlier_ratio = kNaN;
      if (r.preset != g.preset) g.preset.clear();
      if (r.swept != g.swept) g.swept.clear();
      if (r.seed != g.seed) g.seed = 0;
    }
    g.members.push_back(i);
  }

  // The rows as a sweep's: SweepResults with a level per group, through summary_rows.
  SweepResults results;
  std::set<std::string> swept, seeds;
  for (const auto& kv : by_level) {
    results.levels.push_back(kv.second.level);
    swept.insert(kv.second.swept);
    seeds.insert(std::to_string(kv.second.seed));
  }
  SweepConfig& c = results.config;
  c.failure_policy = policy;
  c.axis.variable = swept.size() == 1 && *swept.begin() == "outlier_ratio" ? SweepVariable::kOutliers
                                                                           : SweepVariable::kNoise;
  c.seed = seeds.size() == 1 ? by_level.begin()->second.seed : 0;
  Surfaces surfaces;
  for (const SolverEstimates& s : solvers) {
    c.solvers.push_back(s.solver);
    std::vector<std::vector<SampleResult>> per_level;
    for (const auto& kv : by_level) {
      std::vector<SampleResult> level;
      for (size_t j = 0; j < kv.second.members.size(); ++j) {
        const size_t i = kv.second.members[j];
        const Problem& p = problems[i]->problem;
        level.push_back(score(p, judged(p, s.estimates[i]), static_cast<int64_t>(j), policy, surfaces.of(p)));
      }
      per_level.push_back(std::move(level));
    }
    results.results.push_back(std::move(per_level));
  }
  std::vector<SummaryRow> rows = summary_rows(results);
  // What GeneratorOptions cannot carry: a preset or swept variable that the level records do not name.
  // Nor the options the poses were made with (no params), and a cluster size only where the group's problems
  // share one.
  std::vector<int64_t> cluster_sizes;
  for (const auto& kv : by_level) {
    std::set<int> sizes;
    for (const size_t i : kv.second.members)
      for (int k = 0; k < problems[i]->problem.num_keypoints(); ++k)
        sizes.insert(problems[i]->problem.cluster_size(k));
    cluster_sizes.push_back(sizes.size() == 1 ? *sizes.begin() : -1);
  }
  for (size_t s = 0; s < solvers.size(); ++s) {
    size_t l = 0;
    for (const auto& kv : by_level) {
      SummaryRow& row = rows[s * by_level.size() + l];
      row.preset = kv.second.preset;
      row.swept = swept.size() == 1 ? *swept.begin() : "";
      row.params.clear();
      row.cluster_size = cluster_sizes[l++];
    }
  }
  return rows;
}

std::vector<SummaryRow> score_files(const std::string& problems_path, const std::string& estimates_path,
                                    FailurePolicy policy) {
  const std::vector<ProblemRecord> records = read_problems_csv(problems_path);
  const std::vector<EstimateRecord> rows = read_estimates_csv(estimates_path);
  std::map<long long, size_t> index;
  for (size_t i = 0; i < records.size(); ++i) index[records[i].id] = i;

  std::vector<SolverEstimates> solvers;
  std::map<std::string, size_t> solver_index;
  std::vector<std::vector<int>> lines;  // per solver and problem: the estimate's line, 0 while none
  for (const EstimateRecord& e : rows) {
    const auto p = index.find(e.problem);
    if (p == index.end())
      throw std::runtime_error(estimates_path + ":" + std::to_string(e.line) + ": problem " +
                               std::to_string(e.problem) + " is not in " + problems_path);
    const auto [s, added] = solver_index.try_emplace(e.solver, solvers.size());
    if (added) {
      solvers.push_back({e.solver, std::vector<Estimate>(records.size())});
      lines.emplace_back(records.size(), 0);
    }
    int& line = lines[s->second][p->second];
    if (line != 0)
      throw std::runtime_error(estimates_path + ":" + std::to_string(e.line) +
                               ": a second estimate of problem " + std::to_string(e.problem) +
                               " by solver '" + e.solver + "' (the first is on line " + std::to_string(line) +
                               ")");
    line = e.line;
    solvers[s->second].estimates[p->second] = e.estimate;
  }
  for (size_t s = 0; s < solvers.size(); ++s) {
    size_t missing = 0, first = 0;
    for (size_t i = 0; i < records.size(); ++i)
      if (lines[s][i] == 0 && missing++ == 0) first = i;
    if (missing > 0)
      throw std::runtime_error(estimates_path + ": solver '" + solvers[s].solver +
                               "' has no estimate of problem " + std::to_string(records[first].id) + " of " +
                               problems_path +
                               (missing > 1 ? " (nor of " + std::to_string(missing - 1) + " more)" : ""));
  }
  std::vector<const ProblemRecord*> ptrs;
  for (const ProblemRecord& r : records) ptrs.push_back(&r);
  try {
    return score_rows(ptrs, solvers, policy, ScoreGroups::kByLevel,
                      [&](size_t i) { return problems_path + ": problem " + std::to_string(records[i].id); });
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(e.what());
  }
}

}  // namespace pnpbench
