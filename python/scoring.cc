// Scoring: summary rows as dicts, score() and score_rows().
#include "python/module.h"

#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "experiments/csv.h"
#include "experiments/metrics.h"
#include "experiments/score.h"
#include "experiments/summary.h"

namespace pnpbench::python {

py::dict row_dict(const SummaryRow& row) {
  py::dict d;
  for (const std::string& column : summary_columns()) {
    const std::string cell = row.cell(column);
    switch (summary_column_kind(column)) {
      case SummaryColumnKind::kText:
        d[column.c_str()] = cell;
        break;
      case SummaryColumnKind::kNumber:
        d[column.c_str()] = std::strtod(cell.c_str(), nullptr);
        break;
      case SummaryColumnKind::kInteger:  // an empty cell: a count not recorded (invalid, max_iterations)
        d[column.c_str()] = cell.empty() ? py::object(py::none()) : py::object(py::int_(py::str(cell)));
        break;
    }
  }
  return d;
}

namespace {

// The estimates of one solver for score/score_rows: Estimate objects, or (R, t) pairs and None. `solver`
// names the solver where the estimates do not (their own name must agree with it).
SolverEstimates estimates_arg(const py::handle& estimates, size_t n, const std::string& what,
                              std::optional<std::string> solver) {
  const py::list given(py::reinterpret_borrow<py::object>(estimates));
  if (given.size() != n)
    throw py::value_error("score: " + std::to_string(n) + " problems but " + std::to_string(given.size()) +
                          " estimates" + (what == "estimates" ? "" : " in " + what));
  SolverEstimates scored;
  std::optional<size_t> by;  // the first Estimate, which names the solver
  if (solver) scored.solver = *solver;
  for (size_t i = 0; i < given.size(); ++i) {
    const py::handle h = given[i];
    const std::string name = what + "[" + std::to_string(i) + "]";
    Estimate e;
    e.ms = std::numeric_limits<double>::quiet_NaN();  // a pose of the caller's: no timing
    if (py::isinstance<PyEstimate>(h)) {
      const PyEstimate& pe = h.cast<const PyEstimate&>();
      if (solver && pe.solver != *solver)
        throw py::value_error(name + " is by solver '" + pe.solver + "', not '" + *solver + "'");
      if (by && pe.solver != scored.solver)
        throw py::value_error(name + " is by solver '" + pe.solver + "' but " + what + "[" +
                              std::to_string(*by) + "] by '" + scored.solver +
                              "': score one solver at a time (or give score_rows a dict of them)");
      if (!by) by = i, scored.solver = pe.solver;
      e = pe.estimate;
    } else if (!h.is_none()) {
      const Pose pose = pose_arg(h, name);
      if (!pose.R.allFinite() || !pose.t.allFinite())
        throw py::value_error(name + " holds a NaN or infinite value (give None for a failure)");
      e.success = true;
      e.R = pose.R;
      e.t = pose.t;
    }
    scored.estimates.push_back(std::move(e));
  }
  return scored;
}

FailurePolicy failure_policy_arg(const std::string& text) {
  try {
    return parse_failure_policy(text);
  } catch (const std::invalid_argument& e) {
    throw py::value_error(e.what());
  }
}

std::optional<std::string> solver_name_arg(const py::object& solver) {
  if (solver.is_none()) return std::nullopt;
  if (!PyUnicode_Check(solver.ptr()))
    throw py::type_error("solver must be a string, got " + short_repr(solver));
  return solver.cast<std::string>();
}

std::string level_text(const ProblemRecord& r) {
  if (r.level < 0) return "no level record";
  return "level " + std::to_string(r.level) + " (noise_px " + format_number(r.noise_px) + ", outlier_ratio " +
         format_number(r.outlier_ratio) + ")";
}

py::dict py_score(const py::object& problems, const py::object& estimates, const std::string& failure_policy,
                  const py::object& solver) {
  const FailurePolicy policy = failure_policy_arg(failure_policy);
  py::list items;
  const std::vector<const PyProblem*> wrapped = problems_arg(problems, &items);
  const SolverEstimates scored =
      estimates_arg(estimates, wrapped.size(), "estimates", solver_name_arg(solver));
  std::vector<const ProblemRecord*> records;
  for (const PyProblem* p : wrapped) records.push_back(&p->record);
  // One row is one level: problems of several levels have no one noise_px or outlier_ratio.
  for (size_t i = 1; i < records.size(); ++i)
    if (records[i]->level != records[0]->level)
      throw py::value_error(label(i) + " is of " + level_text(*records[i]) + " but " + label(0) + " of " +
                            level_text(*records[0]) +
                            ": score gives the row of one level; score_rows gives a row per level");
  const std::vector<SummaryRow> rows = score_rows(records, {scored}, policy, ScoreGroups::kByLevel, label);
  return row_dict(rows.at(0));
}

py::list py_score_rows(const py::object& problems, const py::object& estimates,
                       const std::string& failure_policy, const py::object& solver) {
  const FailurePolicy policy = failure_policy_arg(failure_policy);
  py::list items;
  const std::vector<const PyProblem*> wrapped = problems_arg(problems, &items);
  std::vector<SolverEstimates> solvers;
  if (py::isinstance<py::dict>(estimates)) {
    if (!solver.is_none())
      throw py::value_error("score_rows: solver names the solver of one list of estimates, not of a dict");
    for (const auto& kv : py::reinterpret_borrow<py::dict>(estimates)) {
      const std::optional<std::string> name = solver_name_arg(py::reinterpret_borrow<py::object>(kv.first));
      solvers.push_back(estimates_arg(kv.second, wrapped.size(), "estimates['" + *name + "']", name));
    }
  } else {
    solvers.push_back(estimates_arg(estimates, wrapped.size(), "estimates", solver_name_arg(solver)));
  }
  std::vector<const ProblemRecord*> records;
  for (const PyProblem* p : wrapped) records.push_back(&p->record);
  py::list out;
  for (const SummaryRow& r : score_rows(records, solvers, policy, ScoreGroups::kByLevel, label))
    out.append(row_dict(r));
  return out;
}

}  // namespace

// score and score_rows.
void add_scoring(py::module_& m) {
  m.def("score", &py_score, py::arg("problems"), py::arg("estimates"), py::arg("failure_policy") = "exclude",
        py::arg("solver") = py::none(),
        "The summary row of one solver's estimates (Estimate objects, or (R, t) pairs from a solver of your "
        "own and None for a failure) on problems of one level (or none from files or configs) with ground "
        "truth: a dict of the summary CSV's columns, with the sweep's failure policy (exclude or "
        "fallback). solver: the row's solver name (default: the Estimates', else '').");
  m.def("score_rows", &py_score_rows, py::arg("problems"), py::arg("estimates"),
        py::arg("failure_policy") = "exclude", py::arg("solver") = py::none(),
        "The summary rows of `pnpbench score`: one per solver and level record (levels ascending, problems "
        "without one last), for one solver's estimates or a dict {solver: estimates}.");
}

}  // namespace pnpbench::python
