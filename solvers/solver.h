// The one seam between problems and poses: every solver, classical or learned, implements Solver and is
// created by name through the registry (solvers/registry.h), so experiments never know which kind they run.
// A solver needs nothing but the problem: it is stateless (solve() is const and safe to call concurrently),
// and anything tuned per sweep level is the sweep's business (SolverInfo::tune in solvers/registry.h).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <exception>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "solvers/pose_validity.h"
#include "synth/problem.h"

namespace pnpbench {

struct Estimate {
  bool success = false;  // false: no pose; R and t are then unset and must not be read
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();  // cam_from_obj
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  int inliers = -1;     // consensus size where the method has one, else -1
  double ms = 0.0;      // wall time of this solve (for a batch: its share of the batch)
  std::string message;  // why it failed, when it did; why the pose is invalid, when it is
  // The pose the solver returned broke the validity rule (pose_validity.h): a failure under
  // PoseValidity::kChecked, kept as a success under kRaw. A solver that makes a new pose from another's
  // estimate (+lm) judges it afresh.
  bool invalid = false;
  // What a composite solver did on this problem (hybrid-lm: "kept NAME", "NAME failed"): a sweep counts each
  // tag per level, and the summary's solver_note gives each tag's share of the level's problems, so that a
  // base that never contributes shows in the numbers' own file.
  std::vector<std::string> tags;
  // Pose hypotheses a robust estimator drew, where it reports them (opengv-p3p), else -1.
  int hypotheses = -1;
  Pose pose() const { return {R, t}; }  // meaningful only when success
};

// Solver options as strings from a config table; each solver reads what it knows. The registry rejects
// keys a solver does not declare, so a typo is an error instead of a silent default. Every number has a
// range, so that an option that would take absurd memory or time (hypotheses = 2000000000) is refused when
// the solver is made, not problem by problem: the getters throw std::invalid_argument "solver option 'KEY'
// VALUE is out of range (allowed: MIN to MAX)" or "... is not a number / an integer".
struct SolverParams {
  std::map<std::string, std::string> values;
  bool has(const std::string& key) const { return values.count(key) > 0; }
  std::string get_string(const std::string& key, const std::string& fallback) const;
  double get_double(const std::string& key, double fallback, double min, double max) const;
  int get_int(const std::string& key, int fallback, int min, int max) const;
};

// The ranges of the solver options shared by several solvers (each solver's from_params gives the rest).
constexpr int kMaxRansacIterations = 1000000;  // RANSAC iterations: seconds per problem at the top
constexpr double kMaxThresholdPx = 10000;      // inlier thresholds and loss scales, pixels
constexpr int kMaxLmIterations = 10000;        // Levenberg-Marquardt iterations

class PluginSolver;

class Solver {
 public:
  virtual ~Solver() = default;
  virtual std::string name() const = 0;
  virtual bool accepts(CorrType type) const = 0;
  // The solver's own answer, unjudged. Must be thread-safe: sweeps call it from several threads on one
  // instance.
  virtual Estimate solve(const Problem& problem) const = 0;
  // The entry point of sweeps and `solve`: every estimate obeys the validity rule (`validity`), whatever
  // do_solve_batch returns. Under kChecked a degenerate problem fails without reaching the solver and a pose
  // that breaks the rule is a failure marked invalid; under kRaw such a pose is kept, marked invalid.
  std::vector<Estimate> solve_batch(const std::vector<const Problem*>& problems, int threads,
                                    PoseValidity validity = PoseValidity::kChecked) const;
  // A solver built on another's poses (NAME+lm, refines_a_base()): solve_batch with the base's estimates of
  // the same problems given, `base[i]` the base's solve_batch of problems[i] under the same validity, so that
  // a sweep that runs the base as well does not compute them again. The same estimates as solve_batch (a base
  // is a function of its problem), but the time: a base's time is the one given. Throws std::logic_error for
  // a solver without a base, or base.size() != problems.size().
  std::vector<Estimate> solve_batch_from_base(const std::vector<const Problem*>& problems,
                                              const std::vector<Estimate>& base, int threads,
                                              PoseValidity validity = PoseValidity::kChecked) const;
  virtual bool refines_a_base() const { return false; }
  // One line for stderr when a sweep level's tag counts (Estimate::tags, `counts` over `problems` problems)
  // show the solver running other than as configured (hybrid-lm: a base that failed every problem), so
  // that the user hears of it before reading the summary; empty when all is well.
  virtual std::string level_warning(const std::map<std::string, int64_t>& counts, int64_t problems) const;

 protected:
  // The batched solve itself, one estimate per problem. The default solves the problems one by one on
  // `threads` threads, validating each and turning exceptions into failures, so one bad problem never ends
  // a sweep; an exception that is not a std::exception (`throw 42`) is no failure of a problem but a broken
  // solver, and ends the batch with std::runtime_error "solver 'NAME' threw an exception that is not a
  // std::exception"; a learned solver overrides it for batched inference, and a composite one passes
  // `validity` on to its bases' solve_batch. An override must give the same guarantees; solve_batch judges
  // the poses.
  virtual std::vector<Estimate> do_solve_batch(const std::vector<const Problem*>& problems, int threads,
                                               PoseValidity validity) const;
  // refines_a_base(): what do_solve_batch does after its base's solve_batch, from those estimates.
  virtual std::vector<Estimate> do_refine_batch(const std::vector<const Problem*>& problems,
                                                std::vector<Estimate> base, int threads) const;

 private:
  // The host's guard around a plugin's solver (solvers/plugin.cc) forwards the protected calls too.
  friend class PluginSolver;
  template <typename Solve>
  std::vector<Estimate> judged_batch(const std::vector<const Problem*>& problems, int threads,
                                     PoseValidity validity, Solve solve_todo) const;
};

// One problem through solve_batch: the same estimate as its batched path.
Estimate timed_solve(const Solver& solver, const Problem& problem,
                     PoseValidity validity = PoseValidity::kChecked);

// The validity rule applied to `estimate`, a solve of `problem` (solve_batch applies it to every estimate;
// a composite solver applies it to its candidates): a success whose pose breaks the rule becomes invalid,
// and under kChecked a failure. An estimate already judged invalid is left as it is.
void apply_pose_validity(const Problem& problem, PoseValidity validity, Estimate* estimate);

// The failure message of an exception caught in a solve: its what(), but words for std::bad_alloc (whose
// what() is "std::bad_alloc").
std::string failure_message(const std::exception& e);

}  // namespace pnpbench
