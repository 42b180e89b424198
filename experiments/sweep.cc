#include "experiments/sweep.h"

#include <omp.h>

#include <unistd.h>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>

#include "common/parse.h"
#include "experiments/csv.h"
#include "solvers/budget.h"
#include "solvers/lm_refine.h"
#include "solvers/registry.h"
#include "synth/generator.h"
#include "synth/rng.h"
#include "synth/scene.h"

namespace pnpbench {
namespace {

using Clock = std::chrono::steady_clock;

// Writes at most one line every two seconds (or rewrites one line on a terminal).
class Progress {
 public:
  Progress(bool enabled, std::string name, int64_t total)
      : enabled_(enabled), name_(std::move(name)), total_(total), start_(Clock::now()), last_(start_) {
    tty_ = isatty(STDERR_FILENO);
  }
  void update(int level, int levels, const std::string& level_text, int64_t level_done, int64_t level_total,
              int64_t done, bool force) {
    if (!enabled_) return;
    const auto now = Clock::now();
    if (!force && std::chrono::duration<double>(now - last_).count() < 2.0) return;
    last_ = now;
    const double elapsed = std::chrono::duration<double>(now - start_).count();
    const double rate = elapsed > 0 ? done / elapsed : 0;
    const double eta = rate > 0 ? (total_ - done) / rate : NAN;
    char buf[320];
    std::snprintf(buf, sizeof buf, "[sweep %s] level %d/%d (%s): %lld/%lld problems, %.0f problems/s, ETA %s",
                  name_.c_str(), level + 1, levels, level_text.c_str(), static_cast<long long>(level_done),
                  static_cast<long long>(level_total), rate, format_duration(eta).c_str());
    if (tty_)
      std::cerr << '\r' << buf << "\033[K" << std::flush;
    else
      std::cerr << buf << '\n';
  }
  // A line that must be seen whether or not progress is shown; on a terminal it takes the progress line's
  // place, which the next update writes again below it.
  void say(const std::string& line) const {
    if (enabled_ && tty_)
      std::cerr << '\r' << line << "\033[K\n";
    else
      std::cerr << line << '\n';
  }
  void finish() {
    if (!enabled_) return;
    const double elapsed = std::chrono::duration<double>(Clock::now() - start_).count();
    if (tty_) std::cerr << '\n';
    std::cerr << "[sweep " << name_ << "] done: " << total_ << " problems in " << format_duration(elapsed)
              << '\n';
  }

 private:
  bool enabled_, tty_ = false;
  std::string name_;
  int64_t total_;
  Clock::time_point start_, last_;
};

constexpr uint64_t kTuningSalt = 0x74756e696e67ULL;  // tuning problems never coincide with test problems

// Repeatability: solve `repeats - 1` shuffled copies of every problem and set each result's spread.
void add_repeat_spreads(const Solver& solver, const std::vector<Problem>& problems,
                        const std::vector<Estimate>& first, int repeats, int threads, PoseValidity validity,
                        std::vector<SampleResult>* results) {
  const size_t n = problems.size();
  std::vector<Problem> copies;
  copies.reserve(n * (repeats - 1));
  for (size_t i = 0; i < n; ++i)
    for (int r = 1; r < repeats; ++r)
      copies.push_back(shuffled_copy(problems[i], derive_seed(problems[i].seed, r)));
  std::vector<const Problem*> ptrs;
  for (const Problem& p : copies) ptrs.push_back(&p);
  const std::vector<Estimate> est = solver.solve_batch(ptrs, threads, validity);
  for (size_t i = 0; i < n; ++i) {
    std::vector<Pose> poses;
    auto add = [&](const Estimate& e) {
      if (e.success) poses.push_back(e.pose());
    };
    add(first[i]);
    for (int r = 1; r < repeats; ++r) add(est[i * (repeats - 1) + (r - 1)]);
    if (poses.size() < 2) continue;
    double sum = 0;
    int pairs = 0;
    for (size_t a = 0; a < poses.size(); ++a)
      for (size_t b = a + 1; b < poses.size(); ++b, ++pairs)
        sum += problems[i].pose_distance(poses[a], poses[b]);
    (*results)[results->size() - n + i].spread = sum / pairs;
  }
}

}  // namespace

const std::vector<std::pair<std::string, SweepVariable>>& sweep_variables() {
  static const std::vector<std::pair<std::string, SweepVariable>> kVariables = {
      {"noise_px", SweepVariable::kNoise},
      {"outlier_ratio", SweepVariable::kOutliers},
      {"max_iterations", SweepVariable::kMaxIterations},
      {"cluster_size", SweepVariable::kClusterSize}};
  return kVariables;
}

std::string to_string(SweepVariable variable) {
  for (const auto& [name, v] : sweep_variables())
    if (v == variable) return name;
  throw std::logic_error("no such sweep variable");
}

std::string SweepConfig::check() const {
  if (solvers.empty()) return "solvers must name at least one solver";
  if (samples < 1 || samples > kMaxSweepSamples)
    return integer_range_message("samples", std::to_string(samples), 1, kMaxSweepSamples) + ": " +
           kTooManySamples;
  if (repeats < 1 || repeats > kMaxSweepRepeats)
    return integer_range_message("repeats", std::to_string(repeats), 1, kMaxSweepRepeats);
  if (base.cluster_size < 1 || base.cluster_size > kMaxSweepClusterSize)
    return integer_range_message("cluster_size", std::to_string(base.cluster_size), 1, kMaxSweepClusterSize);
  if (axis.values.empty()) return "sweep.values must hold at least one level";
  if (axis.variable == SweepVariable::kMaxIterations || axis.variable == SweepVariable::kClusterSize) {
    const int64_t most =
        axis.variable == SweepVariable::kMaxIterations ? kMaxRansacIterations : kMaxSweepClusterSize;
    for (double v : axis.values)
      if (!(v >= 1 && v <= static_cast<double>(most) && v == std::floor(v)))
        return "sweep.values: " + to_string(axis.variable) + " level " + format_exact(v) +
               " is not an integer from 1 to " + std::to_string(most);
  }
  // samples <= 10^7, and levels and solvers are bounded by the file's size: no overflow in the product.
  const double results = static_cast<double>(samples) * num_levels() * static_cast<double>(solvers.size());
  if (results > static_cast<double>(kMaxSweepResults))
    return std::to_string(samples) + " samples x " + std::to_string(num_levels()) + " levels x " +
           std::to_string(solvers.size()) + " solvers = " + plain_number(results) + " results, more than " +
           std::to_string(kMaxSweepResults) +
           ": the sweep keeps every result in memory (72 bytes each); run fewer samples, levels or solvers";
  for (int l = 0; l < num_levels(); ++l) {
    const std::string err = level(l).check();
    if (!err.empty()) return "level " + std::to_string(l) + ": " + err;
  }
  // The summary CSV keys its rows by the level as printed there; two levels that print equal (or read back
  // equal: -0 and 0) make a file that `compare` refuses for its duplicate rows.
  std::map<double, int> printed;
  for (int l = 0; l < num_levels(); ++l) {
    const double v = axis.values[l];
    const std::string cell = format_number(v, kSummaryDigits);
    const auto [it, fresh] = printed.emplace(parse_real(cell, "level"), l);
    if (fresh) continue;
    const double w = axis.values[it->second];
    return "sweep.values " + format_exact(w) + " (level " + std::to_string(it->second) + ") and " +
           format_exact(v) + " (level " + std::to_string(l) +
           ") are one level in the summary CSV, which keeps " + std::to_string(kSummaryDigits) +
           " significant digits (" + format_number(w, kSummaryDigits) + " and " + cell +
           "): give levels that differ in those digits";
  }
  std::set<std::string> seen;
  for (const std::string& s : solvers)
    if (!seen.insert(s).second) return "solver '" + s + "' is listed twice";
  for (const auto& kv : solver_options)
    if (!seen.count(kv.first)) return "solver_options names '" + kv.first + "', which is not in solvers";
  for (const auto& [label, solver] : solver_of) {
    if (!seen.count(label)) return "solver label '" + label + "' is not in solvers";
    if (solver == label) return "solver label '" + label + "' is its own solver: a plain entry";
    // NAME+lm names a refinement: a label that reads as one must be one.
    if (is_lm_name(label) && !is_lm_name(solver))
      return "solver label '" + label + "' ends in +lm but runs '" + solver + "', which is no refinement";
  }
  return "";
}

GeneratorOptions SweepConfig::level(int l) const {
  GeneratorOptions o = base;
  const double v = axis.values.at(l);
  switch (axis.variable) {
    case SweepVariable::kNoise:
      o.noise_px = v;
      break;
    case SweepVariable::kOutliers:
      o.outlier_ratio = v;
      break;
    case SweepVariable::kMaxIterations:
      break;
    case SweepVariable::kClusterSize:
      o.cluster_size = static_cast<int>(v);
      break;
  }
  return o;
}

int SweepConfig::problem_level(int l) const { return axis.variable == SweepVariable::kMaxIterations ? 0 : l; }

SolverParams SweepConfig::level_params(const std::string& solver, int l) const {
  SolverParams params = solver_params(solver);
  const bool swept = axis.variable == SweepVariable::kMaxIterations;
  const SolverRegistry& registry = SolverRegistry::instance();
  const std::string& registered = solver_name(solver);
  if ((budget.values.empty() && !swept) || !registry.contains(registered)) return params;
  const std::optional<BudgetTarget> target = budget_target(registry, registered, params);
  if (!target) return params;  // no robust estimator: the budget is none of its business
  SolverParams own;
  try {
    own = canonical_budget_params(target->own);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument("solver " + quoted_excerpt(solver) + ": " + e.what());
  }
  SolverParams declared = budget;
  if (swept) {
    if (own.has("max_iterations"))
      throw std::invalid_argument("solver " + quoted_excerpt(solver) +
                                  ": max_iterations is the swept variable: give it in sweep.values only, not "
                                  "in the solver's options");
    declared.values["max_iterations"] = std::to_string(static_cast<int64_t>(axis.values.at(l)));
  }
  for (const auto& [key, value] : declared.values)
    if (!own.has(key)) params.values[target->prefix + key] = value;
  return params;
}

std::string SweepConfig::level_budget_text(size_t s, int l) const {
  const std::string& name = solvers.at(s);
  const SolverRegistry& registry = SolverRegistry::instance();
  if (!registry.contains(solver_name(name))) return "";
  try {
    const std::optional<Budget> b = effective_budget(registry, solver_name(name), level_params(name, l));
    return b ? budget_text(*b) : "";
  } catch (const std::invalid_argument&) {
    // Options that cannot make the solver: run_sweep refuses them before any row exists.
    return "";
  }
}

int64_t SweepConfig::level_max_iterations(int l) const {
  if (axis.variable == SweepVariable::kMaxIterations) return static_cast<int64_t>(axis.values.at(l));
  if (budget.has("max_iterations"))
    return parse_integer(budget.values.at("max_iterations"), "budget.max_iterations", 1,
                         kMaxRansacIterations);
  return -1;
}

double SweepConfig::fixed_value() const {
  return axis.variable == SweepVariable::kNoise ? base.outlier_ratio : base.noise_px;
}

SolverParams SweepConfig::solver_params(const std::string& solver) const {
  const auto it = solver_options.find(solver);
  return it == solver_options.end() ? SolverParams{} : it->second;
}

const std::string& SweepConfig::solver_name(const std::string& label) const {
  const auto it = solver_of.find(label);
  return it == solver_of.end() ? label : it->second;
}

std::string SweepConfig::fingerprint() const {
  std::ostringstream os;
  os.precision(17);
  os << base.scene.canonical() << '|' << to_string(base.corr_type) << '|' << base.cluster_size << '|'
     << samples << '|' << seed << '|' << to_string(failure_policy) << '|' << static_cast<int>(axis.variable)
     << '|' << fixed_value();
  // Appended only where a config has them, so that every earlier config keeps its fingerprint.
  if (axis.variable == SweepVariable::kMaxIterations || axis.variable == SweepVariable::kClusterSize)
    os << '|' << base.outlier_ratio;
  if (!budget.values.empty()) {
    os << "|budget";
    for (const auto& kv : budget.values) os << ';' << kv.first << '=' << kv.second;
  }
  if (repeats != 1) os << "|repeats=" << repeats;
  if (pose_validity != PoseValidity::kChecked) os << "|pose_validity=" << to_string(pose_validity);
  for (double v : axis.values) os << '|' << v;
  for (const std::string& s : solvers) {
    os << '|' << s;
    // Plain entries print as before labels existed, so that older parts keep their fingerprints.
    if (solver_of.count(s)) os << "@=" << solver_of.at(s);
    for (const auto& kv : solver_params(s).values) os << ';' << kv.first << '=' << kv.second;
  }
  uint64_t h = 0x243f6a8885a308d3ULL;
  for (char c : os.str()) h = mix64(h ^ static_cast<unsigned char>(c));
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

std::string SweepRunOptions::check() const {
  if (threads < 0) return "threads must be >= 0 (0: all cores)";
  if (shard_count < 1 || shard_index < 1 || shard_index > shard_count)
    return "shard must be K/N with 1 <= K <= N";
  if (chunk < 1) return "chunk must be >= 1";
  return "";
}

bool in_shard(int64_t index, int shard_index, int shard_count) {
  return index % shard_count == shard_index - 1;
}

std::unique_ptr<Solver> make_sweep_solver(const SweepConfig& config, const std::string& name, int level) {
  std::unique_ptr<Solver> solver =
      SolverRegistry::instance().make(config.solver_name(name), config.level_params(name, level));
  if (!solver->accepts(config.base.corr_type))
    throw std::invalid_argument("solver '" + name + "' does not accept " + to_string(config.base.corr_type) +
                                " correspondences");
  return solver;
}

std::vector<int> refined_bases(const SweepConfig& config, const SweepRunOptions& options, int level) {
  std::vector<int> base(config.solvers.size(), -1);
  for (size_t s = 0; s < config.solvers.size(); ++s) {
    const std::string& label = config.solvers[s];
    const std::string& name = config.solver_name(label);
    if (!is_lm_name(name) || options.extra_solvers.count(label)) continue;
    const std::string of = lm_base_name(name);
    SolverParams base_params, lm_params;
    split_lm_params(config.level_params(label, level), &base_params, &lm_params);
    for (size_t b = 0; b < s; ++b) {
      const std::string& other = config.solvers[b];
      if (config.solver_name(other) != of || options.extra_solvers.count(other)) continue;
      if (base_params.values != config.level_params(other, level).values) continue;
      base[s] = static_cast<int>(b);
      break;
    }
  }
  return base;
}

SweepResults run_sweep(const SweepConfig& config, const SweepRunOptions& options) {
  const std::string err = options.check();
  if (!err.empty()) throw std::invalid_argument(err);
  const std::string cerr_ = config.check();
  if (!cerr_.empty()) throw std::invalid_argument(cerr_);
  const int threads = options.threads > 0 ? options.threads : omp_get_num_procs();

  const SolverRegistry& registry = SolverRegistry::instance();
  std::vector<std::unique_ptr<Solver>> solvers;
  for (const std::string& name : config.solvers) {
    const auto extra = options.extra_solvers.find(name);
    if (extra == options.extra_solvers.end()) {
      solvers.push_back(make_sweep_solver(config, name));
      // Every level's budget is checked before the first problem is solved.
      for (int l = 1; l < config.num_levels(); ++l)
        if (config.level_params(name, l).values != config.level_params(name, 0).values)
          make_sweep_solver(config, name, l);
      continue;
    }
    solvers.push_back(extra->second(config.solver_params(name)));
    if (!solvers.back()->accepts(config.base.corr_type))
      throw std::invalid_argument("solver '" + name + "' does not accept " +
                                  to_string(config.base.corr_type) + " correspondences");
  }

  SweepResults out;
  out.config = config;
  out.shard_index = options.shard_index;
  out.shard_count = options.shard_count;
  out.results.assign(solvers.size(), std::vector<std::vector<SampleResult>>(config.num_levels()));
  out.notes.assign(solvers.size(), std::vector<std::string>(config.num_levels()));
  out.params.assign(solvers.size(), std::vector<std::string>(config.num_levels()));
  for (size_t s = 0; s < solvers.size(); ++s)
    for (int l = 0; l < config.num_levels(); ++l) out.params[s][l] = config.level_budget_text(s, l);
  out.tags.assign(solvers.size(), std::vector<std::map<std::string, int64_t>>(config.num_levels()));
  // A run's extra solvers (Python ones) are not in the registry: their version is their `python` option,
  // which the config and so the fingerprint carry already.
  for (const std::string& name : config.solvers)
    out.digests.push_back(
        options.extra_solvers.count(name)
            ? std::string()
            : registry.weights_digest(config.solver_name(name), config.solver_params(name)));
  for (int level = 0; level < config.num_levels(); ++level) out.levels.push_back(config.level(level));

  std::vector<int64_t> indices;
  for (int64_t i = 0; i < config.samples; ++i)
    if (in_shard(i, options.shard_index, options.shard_count)) indices.push_back(i);
  const int64_t per_level = static_cast<int64_t>(indices.size());
  Progress progress(options.progress, config.name.empty() ? "sweep" : config.name,
                    per_level * config.num_levels());

  int64_t done = 0;
  const auto check_stop = [&] {
    if (options.stop && options.stop->load()) throw SweepInterrupted();
  };
  for (int level = 0; level < config.num_levels(); ++level) {
    const GeneratorOptions& gen = out.levels[level];
    const ObjectSurface surface(surface_points(gen.scene.object));
    const int problem_level = config.problem_level(level);
    const std::vector<int> refines = refined_bases(config, options, level);
    // A swept budget: a robust estimator is made anew for each level, with that level's max_iterations.
    if (level > 0 && config.axis.variable == SweepVariable::kMaxIterations)
      for (size_t s = 0; s < solvers.size(); ++s)
        if (!options.extra_solvers.count(config.solvers[s]) &&
            config.level_params(config.solvers[s], level).values !=
                config.level_params(config.solvers[s], level - 1).values)
          solvers[s] = make_sweep_solver(config, config.solvers[s], level);
    // A solver that tunes per level (ransac-epnp-tuned) is replaced, for this level, by the plain solver
    // its tuning chose; the others solve every level as made.
    std::vector<std::unique_ptr<Solver>> tuned(solvers.size());
    for (size_t s = 0; s < solvers.size(); ++s) {
      if (options.extra_solvers.count(config.solvers[s])) continue;
      const SolverInfo& info = registry.info(config.solver_name(config.solvers[s]));
      if (!info.tune || info.name != config.solver_name(config.solvers[s])) continue;  // NAME+lm is not tuned
      const LevelTuning tuning = info.tune(config.solver_params(config.solvers[s]), gen,
                                           derive_seed(config.seed ^ kTuningSalt, problem_level), threads);
      tuned[s] = registry.make(tuning.solver, tuning.params);
      out.notes[s][level] = tuning.note;
    }
    auto level_solver = [&](size_t s) -> const Solver& { return tuned[s] ? *tuned[s] : *solvers[s]; };
    std::string level_text = "noise_px=" + format_number(gen.noise_px, 6) +
                             ", outlier_ratio=" + format_number(gen.outlier_ratio, 6);
    if (config.axis.variable == SweepVariable::kMaxIterations ||
        config.axis.variable == SweepVariable::kClusterSize)
      level_text +=
          ", " + to_string(config.axis.variable) + "=" + format_number(config.axis.values[level], 9);
    for (int64_t begin = 0; begin < per_level; begin += options.chunk) {
      const int64_t end = std::min(per_level, begin + options.chunk);
      check_stop();
      std::vector<Problem> problems(end - begin);
      std::string gen_error;
#pragma omp parallel for schedule(dynamic, 4) num_threads(threads)
      for (int64_t i = begin; i < end; ++i) {
        try {
          problems[i - begin] = generate_problem(gen, config.seed, problem_level, indices[i]);
        } catch (const std::exception& e) {
#pragma omp critical
          if (gen_error.empty()) gen_error = e.what();
        }
      }
      if (!gen_error.empty()) throw std::runtime_error(gen_error);  // "generator: ..." already
      std::vector<const Problem*> ptrs;
      for (const Problem& p : problems) ptrs.push_back(&p);
      std::vector<std::vector<Estimate>> chunk(solvers.size());
      for (size_t s = 0; s < solvers.size(); ++s) {
        check_stop();
        const int b = refines[s];
        if (b >= 0 && !tuned[b] && level_solver(s).refines_a_base())
          chunk[s] = level_solver(s).solve_batch_from_base(ptrs, chunk[b], threads, config.pose_validity);
        else
          chunk[s] = level_solver(s).solve_batch(ptrs, threads, config.pose_validity);
        const std::vector<Estimate>& est = chunk[s];
        if (est.size() != ptrs.size())
          throw std::logic_error("solver '" + config.solvers[s] + "' returned the wrong number of estimates");
        // ADD-S searches kSurfacePoints nearest points a problem; each result depends on its problem alone.
        std::vector<SampleResult> scored(est.size());
#pragma omp parallel for schedule(static) num_threads(threads)
        for (int64_t i = 0; i < static_cast<int64_t>(est.size()); ++i)
          scored[i] = score(problems[i], est[i], indices[begin + i], config.failure_policy, surface);
        out.results[s][level].insert(out.results[s][level].end(), scored.begin(), scored.end());
        for (const Estimate& e : est)
          for (const std::string& tag : e.tags) ++out.tags[s][level][tag];
        if (config.repeats > 1)
          add_repeat_spreads(level_solver(s), problems, est, config.repeats, threads, config.pose_validity,
                             &out.results[s][level]);
      }
      done += end - begin;
      progress.update(level, config.num_levels(), level_text, end, per_level, done, end == per_level);
    }
    // A solver that ran other than as configured says so now, not only in the summary's solver_note.
    for (size_t s = 0; s < solvers.size(); ++s) {
      const std::string warning = level_solver(s).level_warning(out.tags[s][level], per_level);
      if (!warning.empty())
        progress.say("[sweep " + (config.name.empty() ? std::string("sweep") : config.name) + "] level " +
                     std::to_string(level + 1) + " (" + level_text + "), solver '" + config.solvers[s] +
                     "': " + warning);
    }
  }
  progress.finish();
  return out;
}

}  // namespace pnpbench
