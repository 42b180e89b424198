// The one seam between problems and poses: every solver, classical or learned, implements Solver and is
// created by name through the registry (solvers/registry.h), so experiments never know which kind they run.
// A solver needs nothing but the problem: it is stateless (solve() is const and safe to call concurrently),
// and anything tuned per sweep level is the sweep's business (SolverInfo::tune in solvers/registry.h).
#pragma once

#include <Eigen/Core>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "synth/problem.h"

namespace pnpbench {

struct Estimate {
  bool success = false;  // false: no pose; R and t are then unset and must not be read
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();  // cam_from_obj
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  int inliers = -1;                     // consensus size where the method has one, else -1
  double ms = 0.0;                      // wall time of this solve (for a batch: its share of the batch)
  std::string message;                  // why it failed, when it did
  Pose pose() const { return {R, t}; }  // meaningful only when success
};

// Solver options as strings from a config table; each solver reads what it knows. The registry rejects
// keys a solver does not declare, so a typo is an error instead of a silent default.
struct SolverParams {
  std::map<std::string, std::string> values;
  bool has(const std::string& key) const { return values.count(key) > 0; }
  std::string get_string(const std::string& key, const std::string& fallback) const;
  double get_double(const std::string& key, double fallback) const;  // throws on a non-number
  int get_int(const std::string& key, int fallback) const;           // throws on a non-integer
};

class Solver {
 public:
  virtual ~Solver() = default;
  virtual std::string name() const = 0;
  virtual bool accepts(CorrType type) const = 0;
  // Must be thread-safe: sweeps call it from several threads on one instance.
  virtual Estimate solve(const Problem& problem) const = 0;
  // Batched entry point; the default solves the problems one by one on `threads` threads. A learned
  // solver overrides it for batched inference.
  virtual std::vector<Estimate> solve_batch(const std::vector<const Problem*>& problems, int threads) const;
};

// Validates the problem, times solve() and turns exceptions and non-finite poses into failures, so one bad
// problem never ends a sweep. Batched overrides of solve_batch must give the same guarantees.
Estimate timed_solve(const Solver& solver, const Problem& problem);

}  // namespace pnpbench
