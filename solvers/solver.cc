#include "solvers/solver.h"

#include "common/parse.h"

#include <atomic>
#include <chrono>
#include <new>
#include <stdexcept>

namespace pnpbench {

std::string SolverParams::get_string(const std::string& key, const std::string& fallback) const {
  auto it = values.find(key);
  return it == values.end() ? fallback : it->second;
}

double SolverParams::get_double(const std::string& key, double fallback, double min, double max) const {
  auto it = values.find(key);
  if (it == values.end()) return fallback;
  return parse_real(it->second, "solver option '" + key + "'", min, max);
}

int SolverParams::get_int(const std::string& key, int fallback, int min, int max) const {
  auto it = values.find(key);
  if (it == values.end()) return fallback;
  return static_cast<int>(parse_integer(it->second, "solver option '" + key + "'", min, max));
}

std::string failure_message(const std::exception& e) {
  if (dynamic_cast<const std::bad_alloc*>(&e)) return "out of memory while solving this problem";
  return e.what();
}

namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

}  // namespace

void apply_pose_validity(const Problem& problem, PoseValidity validity, Estimate* estimate) {
  if (!estimate->success || estimate->invalid) return;
  const std::string why = invalid_pose_reason(problem, estimate->pose());
  if (why.empty()) return;
  estimate->invalid = true;
  // Raw keeps what the solver returned, as the reference implementation does, but never a non-finite pose.
  if (validity == PoseValidity::kRaw && estimate->R.allFinite() && estimate->t.allFinite()) {
    estimate->message = "invalid pose (kept: pose_validity raw): " + why;
    return;
  }
  Estimate failure;
  failure.invalid = true;
  failure.ms = estimate->ms;
  failure.message = "invalid pose: " + why;
  *estimate = failure;
}

std::string Solver::level_warning(const std::map<std::string, int64_t>&, int64_t) const { return ""; }

Estimate timed_solve(const Solver& solver, const Problem& problem, PoseValidity validity) {
  return solver.solve_batch({&problem}, 1, validity).front();
}

template <typename Solve>
std::vector<Estimate> Solver::judged_batch(const std::vector<const Problem*>& problems, int threads,
                                           PoseValidity validity, Solve solve_todo) const {
  const long n = static_cast<long>(problems.size());
  std::vector<Estimate> out(problems.size());
  // Degenerate problems fail here, before the solver; malformed ones go on to do_solve_batch, which says so.
  std::vector<char> degenerate(problems.size(), 0);
  if (validity == PoseValidity::kChecked) {
#pragma omp parallel for schedule(dynamic, 16) num_threads(threads > 0 ? threads : 1)
    for (long i = 0; i < n; ++i) {
      const auto start = Clock::now();
      if (!problems[i]->validate().empty()) continue;
      const std::string why = degenerate_problem_reason(*problems[i]);
      if (why.empty()) continue;
      degenerate[i] = 1;
      out[i].message = "degenerate problem: " + why;
      out[i].ms = ms_since(start);
    }
  }
  std::vector<const Problem*> todo;
  std::vector<size_t> where;
  for (size_t i = 0; i < problems.size(); ++i) {
    if (degenerate[i]) continue;
    todo.push_back(problems[i]);
    where.push_back(i);
  }
  std::vector<Estimate> solved = solve_todo(todo, where);
  if (solved.size() != todo.size())
    throw std::logic_error("solver '" + name() + "' returned " + std::to_string(solved.size()) +
                           " estimates for " + std::to_string(todo.size()) + " problems");
  for (size_t j = 0; j < todo.size(); ++j) {
    apply_pose_validity(*todo[j], validity, &solved[j]);
    out[where[j]] = std::move(solved[j]);
  }
  return out;
}

std::vector<Estimate> Solver::solve_batch(const std::vector<const Problem*>& problems, int threads,
                                          PoseValidity validity) const {
  return judged_batch(problems, threads, validity,
                      [&](const std::vector<const Problem*>& todo, const std::vector<size_t>&) {
                        return do_solve_batch(todo, threads, validity);
                      });
}

std::vector<Estimate> Solver::solve_batch_from_base(const std::vector<const Problem*>& problems,
                                                    const std::vector<Estimate>& base, int threads,
                                                    PoseValidity validity) const {
  if (!refines_a_base()) throw std::logic_error("solver '" + name() + "' refines no base");
  if (base.size() != problems.size())
    throw std::logic_error("solver '" + name() + "': " + std::to_string(base.size()) +
                           " base estimates for " + std::to_string(problems.size()) + " problems");
  return judged_batch(problems, threads, validity,
                      [&](const std::vector<const Problem*>& todo, const std::vector<size_t>& where) {
                        std::vector<Estimate> given;
                        given.reserve(todo.size());
                        for (size_t i : where) given.push_back(base[i]);
                        return do_refine_batch(todo, std::move(given), threads);
                      });
}

std::vector<Estimate> Solver::do_refine_batch(const std::vector<const Problem*>&, std::vector<Estimate>,
                                              int) const {
  throw std::logic_error("solver '" + name() + "' refines no base");
}

std::vector<Estimate> Solver::do_solve_batch(const std::vector<const Problem*>& problems, int threads,
                                             PoseValidity) const {
  std::vector<Estimate> out(problems.size());
  const long n = static_cast<long>(problems.size());
  // Caught here, not let out of the parallel region, where it would reach std::terminate.
  std::atomic<bool> foreign_exception{false};
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads > 0 ? threads : 1)
  for (long i = 0; i < n; ++i) {
    const auto start = Clock::now();
    Estimate& est = out[i];
    try {
      const std::string defect = problems[i]->validate();
      if (!defect.empty()) throw std::invalid_argument("invalid problem: " + defect);
      est = solve(*problems[i]);
    } catch (const std::exception& e) {
      est = Estimate{};
      est.message = failure_message(e);
    } catch (...) {
      foreign_exception = true;
    }
    est.ms = ms_since(start);
  }
  if (foreign_exception)
    throw std::runtime_error("solver '" + name() +
                             "' threw an exception that is not a std::exception (a solver reports a failed "
                             "problem with a std::exception)");
  return out;
}

}  // namespace pnpbench
