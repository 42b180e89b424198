// Solvers: pnpbench.Estimate, pnpbench.PythonSolver (a Python function behind the Solver interface, run on
// the calling thread), solvers() and solve().
#include "python/module.h"

#include <pybind11/eval.h>

#include <opencv2/core.hpp>

#include <algorithm>
#include <chrono>
#include <climits>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "common/parse.h"
#include "experiments/solve.h"
#include "solvers/registry.h"

namespace pnpbench::python {

namespace {

std::mutex serial_mutex;
int serial_active = 0, serial_saved = 0;

}  // namespace

SerialOpenCv::SerialOpenCv() {
  std::lock_guard<std::mutex> lock(serial_mutex);
  if (serial_active++ == 0) {
    serial_saved = cv::getNumThreads();
    cv::setNumThreads(1);
  }
}

SerialOpenCv::~SerialOpenCv() {
  std::lock_guard<std::mutex> lock(serial_mutex);
  if (--serial_active == 0) cv::setNumThreads(serial_saved);
}

void CallerThread::run(const std::function<void()>& job) {
  std::unique_lock<std::mutex> lock(mutex_);
  changed_.wait(lock, [&] { return job_ == nullptr; });
  job_ = &job;
  finished_ = false;
  changed_.notify_all();
  changed_.wait(lock, [&] { return finished_; });
  job_ = nullptr;
  std::exception_ptr error = std::exchange(error_, nullptr);
  changed_.notify_all();
  if (error) std::rethrow_exception(error);
}

void CallerThread::worker_done() {
  std::lock_guard<std::mutex> lock(mutex_);
  worker_done_ = true;
  changed_.notify_all();
}

bool CallerThread::serve(std::atomic<bool>* stop) {
  bool interrupted = false;
  std::unique_lock<std::mutex> lock(mutex_);
  while (!worker_done_) {
    if (job_ != nullptr && !finished_) {
      const std::function<void()>* job = job_;
      lock.unlock();
      std::exception_ptr error;
      if (interrupted) {
        error = std::make_exception_ptr(PythonAbort());
      } else {
        try {
          (*job)();
        } catch (...) {
          error = std::current_exception();
        }
      }
      lock.lock();
      error_ = error;
      finished_ = true;
      changed_.notify_all();
    }
    if (!interrupted) {
      lock.unlock();
      {
        py::gil_scoped_acquire gil;
        if (PyErr_CheckSignals() != 0) {  // the handler raised (KeyboardInterrupt): kept for the caller
          interrupted = true;
          stop->store(true);
        }
      }
      lock.lock();
    }
    changed_.wait_for(lock, std::chrono::milliseconds(50),
                      [&] { return worker_done_ || (job_ != nullptr && !finished_); });
  }
  return !interrupted;
}

namespace {

// pnpbench.Estimate(...) from Python: a success when R and t are given (unless success says otherwise,
// which is an error), a failure without them.
PyEstimate make_estimate(const std::string& solver, const py::object& success, const py::object& R,
                         const py::object& t, const py::object& inliers, const py::object& ms, bool invalid,
                         const std::string& message) {
  PyEstimate out;
  out.solver = solver;
  Estimate& e = out.estimate;
  if (R.is_none() != t.is_none())
    throw py::value_error(std::string("Estimate: ") + (R.is_none() ? "t" : "R") + " is given without " +
                          (R.is_none() ? "R" : "t") + " (give both for a success, neither for a failure)");
  e.success = success.is_none() ? !R.is_none() : py::cast<bool>(success);
  if (e.success && R.is_none()) throw py::value_error("Estimate: success=True needs R and t");
  if (!e.success && !R.is_none())
    throw py::value_error("Estimate: a failure (success=False) has no pose: give R and t as None");
  if (e.success) {
    e.R = matrix3_arg(R, "Estimate R");
    e.t = vector3_arg(t, "Estimate t");
  }
  e.inliers = static_cast<int>(integer_arg(inliers, "Estimate inliers", -1, INT_MAX).value_or(-1));
  e.ms = number_arg(ms, "Estimate ms");
  e.invalid = invalid;
  e.message = message;
  return out;
}

PySolverSpec make_solver_spec(const py::object& fn, bool batch, const py::object& version) {
  if (!PyCallable_Check(fn.ptr()))
    throw py::type_error("PythonSolver: fn must be callable, got " + std::string(Py_TYPE(fn.ptr())->tp_name));
  PySolverSpec spec;
  spec.fn = fn;
  spec.batch = batch;
  if (!version.is_none()) {
    if (!PyUnicode_Check(version.ptr()))
      throw py::type_error("PythonSolver: version must be a string, got " +
                           std::string(py::str(py::repr(version))));
    spec.version = version.cast<std::string>();
    const std::string control = control_character_error(spec.version, "a version");
    if (!control.empty()) throw py::value_error("PythonSolver: version " + control);
    spec.tag = "version " + spec.version;
  } else {
    const std::string digest = py::module_::import("pnpbench").attr("_code_digest")(fn).cast<std::string>();
    spec.tag = digest.empty() ? "unversioned" : "code " + digest;
  }
  return spec;
}

std::string exception_text(const py::error_already_set& e) {
  return py::str(e.type().attr("__name__")).cast<std::string>() + ": " +
         py::str(e.value()).cast<std::string>();
}

// A Python function behind the Solver interface. It runs on the thread that called sweep() or solve() (a
// sweep's worker hands it there), one problem after another with the GIL held: Python code cannot run in
// parallel anyway, this way neither its poses nor its timing depend on the sweep's thread count, and Python's
// signal handlers (Ctrl-C) reach it.
class PythonSolver : public Solver {
 public:
  PythonSolver(std::string name, const PySolverSpec* spec, PyCallState* state)
      : name_(std::move(name)), spec_(spec), state_(state) {}
  std::string name() const override { return name_; }
  bool accepts(CorrType) const override { return true; }  // the function judges the problem itself
  Estimate solve(const Problem& problem) const override {
    return do_solve_batch({&problem}, 1, PoseValidity::kChecked).front();
  }

 protected:
  std::vector<Estimate> do_solve_batch(const std::vector<const Problem*>& problems, int,
                                       PoseValidity) const override {
    if (problems.empty()) return {};
    std::vector<Estimate> out;
    const std::function<void()> job = [&] {
      py::gil_scoped_acquire gil;
      try {
        out = solve_all(problems);
      } catch (py::error_already_set& e) {
        // Python failed around the function's call (a result whose len() or repr() raises): no Python error
        // may unwind where the GIL is released, so it ends the call as the caller's.
        state_->abort = e.value();
        throw PythonAbort();
      }
    };
    if (state_->caller)
      state_->caller->run(job);
    else
      job();
    return out;
  }

 private:
  // do_solve_batch with the GIL held.
  std::vector<Estimate> solve_all(const std::vector<const Problem*>& problems) const {
    std::vector<Estimate> out(problems.size());
    if (spec_->batch) {
      py::list batch;
      for (const Problem* p : problems) batch.append(as_python(*p));
      std::optional<py::object> returned;
      const auto start = std::chrono::steady_clock::now();
      std::string raised;
      try {
        returned = spec_->fn(batch);
      } catch (py::error_already_set& e) {
        raised = failure_of(e, problems.size());
      }
      const double ms = ms_since(start) / static_cast<double>(problems.size());
      if (returned) {
        if (!py::isinstance<py::sequence>(*returned) || py::isinstance<py::str>(*returned) ||
            py::len(*returned) != problems.size())
          abort_with("solver '" + name_ + "' (a batch PythonSolver) returned " + short_repr(*returned) +
                     " for a batch of " + std::to_string(problems.size()) +
                     " problems: it must return a list of as many results, each (R, t), None or an Estimate");
        const py::sequence seq = py::reinterpret_borrow<py::sequence>(*returned);
        for (size_t i = 0; i < problems.size(); ++i) out[i] = estimate_of(seq[i]);
      } else {
        for (Estimate& e : out) e.message = raised;
      }
      for (Estimate& e : out) e.ms = ms;
      return out;
    }
    for (size_t i = 0; i < problems.size(); ++i) {
      // A Ctrl-C that came between two calls ends the call now, not at the next line of Python the solver
      // runs.
      if (PyErr_CheckSignals() != 0) {
        state_->abort = py::error_already_set().value();
        throw PythonAbort();
      }
      py::object problem = as_python(*problems[i]);
      const auto start = std::chrono::steady_clock::now();
      py::object returned;
      std::string raised;
      try {
        returned = spec_->fn(problem);
      } catch (py::error_already_set& e) {
        raised = failure_of(e);
      }
      const double ms = ms_since(start);
      if (returned)
        out[i] = estimate_of(returned);
      else
        out[i].message = raised;
      out[i].ms = ms;
    }
    return out;
  }

  static double ms_since(std::chrono::steady_clock::time_point start) {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  }

  static py::object as_python(const Problem& p) { return py::cast(PySolverInput::of(p)); }

  // The failure message of an exception the function raised; one that is no Exception (KeyboardInterrupt,
  // SystemExit) ends the call instead.
  // `problems`: how many problems the raising call held (a batch fails all of them), so that the warning
  // counts problems, not calls.
  std::string failure_of(py::error_already_set& e, size_t problems = 1) const {
    if (!e.matches(PyExc_Exception)) {
      state_->abort = e.value();
      throw PythonAbort();
    }
    const std::string text = exception_text(e);
    if (state_->raised == 0) state_->first_raise = name_ + ": " + text;
    state_->raised += static_cast<int64_t>(problems);
    return text;
  }

  [[noreturn]] void abort_with(const std::string& message) const {
    state_->abort =
        py::reinterpret_steal<py::object>(PyObject_CallFunction(PyExc_ValueError, "s", message.c_str()));
    throw PythonAbort();
  }

  // The estimate of what the function returned for one problem.
  Estimate estimate_of(const py::handle& r) const {
    Estimate e;
    if (r.is_none()) {
      e.message = "the Python solver returned None";
      return e;
    }
    if (py::isinstance<PyEstimate>(r)) {
      e = r.cast<const PyEstimate&>().estimate;
      e.invalid = false;  // the sweep judges the pose afresh
      return e;
    }
    if (py::isinstance<py::sequence>(r) && !py::isinstance<py::str>(r) && py::len(r) == 2) {
      try {
        const Pose pose = pose_arg(r, "its pose");
        e.success = true;
        e.R = pose.R;
        e.t = pose.t;
        return e;
      } catch (const py::value_error& bad) {
        abort_with("solver '" + name_ + "' (a PythonSolver) returned " + short_repr(r) + ": " + bad.what());
      }
    }
    abort_with("solver '" + name_ + "' (a PythonSolver) returned " + short_repr(r) +
               ": it must return (R, t) (R of shape (3, 3), t of shape (3,)), None for a failure, or a "
               "pnpbench.Estimate");
  }

  std::string name_;
  const PySolverSpec* spec_;
  PyCallState* state_;
};

}  // namespace

std::unique_ptr<Solver> PySolvers::make(size_t i) {
  return std::make_unique<PythonSolver>(names[i], spec[i], &state);
}

PySolvers python_solvers_arg(const py::object& obj) {
  PySolvers out;
  if (obj.is_none()) return out;
  if (!py::isinstance<py::dict>(obj))
    throw py::type_error("solvers must be a dict {name: function or pnpbench.PythonSolver}, got " +
                         std::string(Py_TYPE(obj.ptr())->tp_name));
  for (const auto& kv : py::reinterpret_borrow<py::dict>(obj)) {
    if (!PyUnicode_Check(kv.first.ptr()))
      throw py::type_error("solvers: a solver's name must be a string, got " + short_repr(kv.first));
    const std::string name = kv.first.cast<std::string>();
    if (name.empty()) throw py::value_error("solvers: a Python solver needs a name, got ''");
    // The registry's names (and their NAME+lm) belong to the built-in solvers: the rows of two solvers
    // under one name could not be told apart.
    if (SolverRegistry::instance().contains(name))
      throw py::value_error("solvers: " + quoted_excerpt(name) +
                            " is the name of a built-in solver (pnpbench.solvers()): give the Python solver "
                            "another name");
    py::object spec = py::reinterpret_borrow<py::object>(kv.second);
    if (!py::isinstance<PySolverSpec>(spec)) spec = py::cast(make_solver_spec(spec, false, py::none()));
    out.names.push_back(name);
    out.specs.push_back(spec);
    out.spec.push_back(&spec.cast<const PySolverSpec&>());
  }
  return out;
}

void warn_raised(const PyCallState& state) {
  if (state.raised == 0) return;
  const std::string text = "Python solvers raised on " + std::to_string(state.raised) +
                           " problem(s), counted as failures; the first: " + state.first_raise;
  if (PyErr_WarnEx(PyExc_RuntimeWarning, text.c_str(), 1) < 0) throw py::error_already_set();  // -W error
}

namespace {

py::list py_solve(const std::string& name, const py::object& problems, const py::object& threads,
                  const py::object& solvers, const py::kwargs& options) {
  const SolverParams params = solver_options_arg(options);
  PySolvers python = python_solvers_arg(solvers);
  const auto mine = std::find(python.names.begin(), python.names.end(), name);
  if (mine != python.names.end() && !params.values.empty())
    throw py::value_error("solver '" + name + "' is a Python solver, which takes no options (got '" +
                          params.values.begin()->first + "')");
  const int n_threads = threads_arg(threads);
  py::list items;
  const std::vector<const Problem*> ptrs = solvable_problems_arg(problems, &items);
  std::vector<Estimate> estimates;
  try {
    py::gil_scoped_release release;
    SerialOpenCv serial;
    const std::unique_ptr<Solver> solver = mine != python.names.end()
                                               ? python.make(mine - python.names.begin())
                                               : SolverRegistry::instance().make(name, params);
    estimates = solve_problems(*solver, name, ptrs, label, n_threads);
  } catch (const PythonAbort&) {
    python.raise_abort();
  }
  py::list out;
  for (Estimate& e : estimates) out.append(PyEstimate{name, std::move(e)});
  return out;
}

// The digest of a function's code for PythonSolver's default version: its bytecode, names and constants,
// nested functions' code included; not the functions it calls, nor its globals or closure's values. A
// frozenset's items are sorted: their order changes with string hashing from run to run.
const char* const kCodeDigest = R"(
def _code_digest(fn):
    import hashlib
    code = getattr(fn, "__code__", None)
    if code is None:
        code = getattr(getattr(type(fn), "__call__", None), "__code__", None)
    if code is None:
        return ""
    h = hashlib.sha256()
    def add(c):
        h.update(c.co_code)
        h.update(repr(c.co_names).encode())
        for k in c.co_consts:
            if hasattr(k, "co_code"):
                add(k)
            elif isinstance(k, frozenset):
                h.update(repr(sorted(map(repr, k))).encode())
            else:
                h.update(repr(k).encode())
    add(code)
    return h.hexdigest()[:16]
)";

}  // namespace

// Estimate and PythonSolver, solvers(), solve(), and the helper that digests a function's code.
void add_solvers(py::module_& m) {
  py::class_<PyEstimate>(m, "Estimate",
                         "One solve: success, R and t (None on a failure), inliers (-1: none), ms, invalid "
                         "(a pose that broke the validity rule, README \"Pose validity\"), message.")
      .def(py::init(&make_estimate), py::kw_only(), py::arg("solver") = "", py::arg("success") = py::none(),
           py::arg("R") = py::none(), py::arg("t") = py::none(), py::arg("inliers") = -1,
           py::arg("ms") = std::numeric_limits<double>::quiet_NaN(), py::arg("invalid") = false,
           py::arg("message") = "",
           "An estimate of one's own, by keyword: R (3, 3) and t (3,) for a success (success defaults to "
           "whether they are given), none for a failure; ms defaults to NaN (no timing).")
      .def_property_readonly("solver", [](const PyEstimate& e) { return e.solver; })
      .def_property_readonly("success", [](const PyEstimate& e) { return e.estimate.success; })
      .def_property_readonly("R",
                             [](const PyEstimate& e) -> py::object {
                               return e.estimate.success ? py::object(to_numpy(e.estimate.R)) : py::none();
                             })
      .def_property_readonly("t",
                             [](const PyEstimate& e) -> py::object {
                               return e.estimate.success ? py::object(to_numpy(e.estimate.t)) : py::none();
                             })
      .def_property_readonly("pose",
                             [](const PyEstimate& e) -> py::object {
                               return e.estimate.success ? pose_object(e.estimate.pose()) : py::none();
                             })
      .def_property_readonly("inliers", [](const PyEstimate& e) { return e.estimate.inliers; })
      .def_property_readonly("ms", [](const PyEstimate& e) { return e.estimate.ms; })
      .def_property_readonly("invalid", [](const PyEstimate& e) { return e.estimate.invalid; })
      .def_property_readonly("message", [](const PyEstimate& e) { return e.estimate.message; })
      .def("__repr__", [](const PyEstimate& e) {
        return "<pnpbench.Estimate " + e.solver +
               (e.estimate.success ? " success" : " failure: " + e.estimate.message) + ">";
      });

  py::class_<PySolverSpec>(m, "PythonSolver",
                           "A Python function as a solver of sweep(solvers=...) and solve(solvers=...) "
                           "(docs/adding_a_solver.md, \"From Python\").")
      .def(py::init(&make_solver_spec), py::arg("fn"), py::arg("batch") = false,
           py::arg("version") = py::none(),
           "fn(problem) returns (R, t) (x_cam = R x_obj + t), None for a failure, or an Estimate; with "
           "batch=True fn(list of problems) returns a list of those. An exception fails the problem (the "
           "batch) with its message. version: a string that names this version of fn in the sweep's "
           "fingerprint (default: a digest of fn's code).")
      .def_property_readonly("fn", [](const PySolverSpec& s) { return s.fn; })
      .def_property_readonly("batch", [](const PySolverSpec& s) { return s.batch; })
      .def_property_readonly(
          "version", [](const PySolverSpec& s) { return s.tag; },
          "What tells versions of fn apart in the fingerprint: 'version V', 'code DIGEST' "
          "or 'unversioned'.")
      .def("__repr__", [](const PySolverSpec& s) {
        return "<pnpbench.PythonSolver " + std::string(py::str(py::repr(s.fn))) + (s.batch ? " batch" : "") +
               " " + s.tag + ">";
      });
  m.def(
      "solvers",
      [] {
        std::vector<std::string> names;
        for (const SolverInfo& info : SolverRegistry::instance().list()) names.push_back(info.name);
        return names;
      },
      "The registered solvers' names, as `pnpbench list` shows them (any of them also as NAME+lm).");
  m.def("solve", &py_solve, py::arg("name"), py::arg("problems"), py::arg("threads") = py::none(),
        py::arg("solvers") = py::none(),
        "Solver NAME on every problem (batched for the learned solvers) with options KEY=VALUE as keyword "
        "arguments: a list of Estimate, the poses of `pnpbench solve`. threads: 0 or None, all cores. "
        "solvers: {name: function or PythonSolver}, where NAME may be found too.");
  py::exec(kCodeDigest, m.attr("__dict__"));
}

}  // namespace pnpbench::python
