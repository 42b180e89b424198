#include "solvers/solver.h"

#include <chrono>
#include <stdexcept>

namespace pnpbench {

std::string SolverParams::get_string(const std::string& key, const std::string& fallback) const {
  auto it = values.find(key);
  return it == values.end() ? fallback : it->second;
}

double SolverParams::get_double(const std::string& key, double fallback) const {
  auto it = values.find(key);
  if (it == values.end()) return fallback;
  size_t used = 0;
  double v = 0;
  try {
    v = std::stod(it->second, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != it->second.size())
    throw std::invalid_argument("solver option '" + key + "' must be a number, got '" + it->second + "'");
  return v;
}

int SolverParams::get_int(const std::string& key, int fallback) const {
  if (!has(key)) return fallback;
  const double v = get_double(key, fallback);
  if (v != static_cast<int>(v))
    throw std::invalid_argument("solver option '" + key + "' must be an integer, got '" + values.at(key) +
                                "'");
  return static_cast<int>(v);
}

Estimate timed_solve(const Solver& solver, const Problem& problem) {
  const auto start = std::chrono::steady_clock::now();
  Estimate est;
  try {
    const std::string defect = problem.validate();
    if (!defect.empty()) throw std::invalid_argument("invalid problem: " + defect);
    est = solver.solve(problem);
    if (est.success && (!est.R.allFinite() || !est.t.allFinite())) {
      est = Estimate{};
      est.message = "solver returned a non-finite pose";
    }
  } catch (const std::exception& e) {
    est = Estimate{};
    est.message = e.what();
  }
  est.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return est;
}

std::vector<Estimate> Solver::solve_batch(const std::vector<const Problem*>& problems, int threads) const {
  std::vector<Estimate> out(problems.size());
  const long n = static_cast<long>(problems.size());
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads > 0 ? threads : 1)
  for (long i = 0; i < n; ++i) out[i] = timed_solve(*this, *problems[i]);
  return out;
}

}  // namespace pnpbench
