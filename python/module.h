// What the files of the Python module share (python/*.cc, one per topic: args, problems, solvers, sweeps,
// scoring, files; pnpbench_module.cc puts them together): the objects Python holds, the Python solvers' call
// state, and the conversions of arguments every topic takes.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "experiments/problem_io.h"
#include "experiments/summary.h"
#include "experiments/sweep.h"
#include "solvers/solver.h"

namespace py = pybind11;

namespace pnpbench::python {

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

// ----- the objects Python holds ----------------------------------------------------------------------------

// A problem as Python holds it: the record, with the id and level record where it came from a file or a
// sweep config.
struct PyProblem {
  ProblemRecord record;
  bool has_id = false;  // false: made from arrays
};

// What a solver written in Python receives (pnpbench.SolverInput): a problem without its ground truth (no
// pose, no outlier flags, no level record), so that a solver reads only what a real one would have
// (docs/adding_a_solver.md, "The contract"); the scoring side keeps the truth in the sweep's own copy.
struct PySolverInput {
  Problem problem;

  static PySolverInput of(const Problem& p) {
    PySolverInput in{p};
    in.problem.cam_from_obj = Pose{};
    in.problem.has_ground_truth = false;
    in.problem.is_outlier.clear();
    in.problem.mask_redraws = 0;
    return in;
  }
};

inline const Problem& problem_of(const PyProblem& p) { return p.record.problem; }
inline const Problem& problem_of(const PySolverInput& p) { return p.problem; }

struct PyEstimate {
  std::string solver;
  Estimate estimate;
};

// pnpbench.PythonSolver: a Python function as a solver of sweeps and solve(). `tag` is what tells versions
// apart in a sweep's fingerprint (and so in its part files): "version V" for a version the caller gave,
// else "code DIGEST" of the function's bytecode and constants (module helper _code_digest), or "unversioned"
// for a callable without code of its own (a builtin, a functools.partial).
struct PySolverSpec {
  py::object fn;
  bool batch = false;
  std::string version;
  std::string tag;
};

// ----- Python solvers in a C++ call (solvers.cc) -----------------------------------------------------------

// Thrown through the C++ call (sweep or solve) when PyCallState::abort is set; it holds no Python object, so
// that it may unwind where the GIL is released.
struct PythonAbort : std::runtime_error {
  PythonAbort() : std::runtime_error("a Python solver ended the call") {}
};

// The thread that called sweep() (Python's main thread, where signals are handled), lent to the sweep's
// worker thread to run Python solvers on: a Ctrl-C then raises KeyboardInterrupt inside the solver, even one
// that never returns, and between two calls the caller checks for signals every 50 ms.
class CallerThread {
 public:
  // On the worker: runs `job` on the caller's thread, waits for it and throws what it threw; after a signal
  // ended the call, throws PythonAbort without running it.
  void run(const std::function<void()>& job);
  // On the worker, as its last act.
  void worker_done();
  // On the caller's thread, the GIL released: runs the worker's jobs until worker_done, checking for signals
  // between them. Returns false when a signal handler raised (its exception is set, for the caller to throw
  // once the worker has ended), having set *stop for the worker.
  bool serve(std::atomic<bool>* stop);

 private:
  std::mutex mutex_;
  std::condition_variable changed_;
  const std::function<void()>* job_ = nullptr;
  bool finished_ = false, worker_done_ = false;
  std::exception_ptr error_;
};

// What Python solvers left for the caller of the C++ call they ran in: an exception that must end the call
// rather than fail one problem (KeyboardInterrupt, SystemExit, a return value that breaks the contract), and
// the count and first message of the exceptions that failed problems. Read and written with the GIL held.
struct PyCallState {
  py::object abort;  // the exception to raise once the call returns
  int64_t raised = 0;
  std::string first_raise;  // "SOLVER: TYPE: MESSAGE"
  // Where the solvers run: the caller's thread, lent by a sweep; null in solve(), which runs them on the
  // caller's thread itself.
  CallerThread* caller = nullptr;
};

// The Python solvers of a call, from its solvers={NAME: fn or PythonSolver} argument, in the dict's order.
struct PySolvers {
  std::vector<std::string> names;
  std::vector<py::object> specs;          // PythonSolver objects: they keep the specs alive
  std::vector<const PySolverSpec*> spec;  // theirs, read without the GIL
  PyCallState state;

  // Solver i (callable without the GIL: the solver takes it when it solves).
  std::unique_ptr<Solver> make(size_t i);
  // Raises what a solver left: the exception that ended the call (after a PythonAbort).
  [[noreturn]] void raise_abort() {
    PyErr_SetObject(reinterpret_cast<PyObject*>(Py_TYPE(state.abort.ptr())), state.abort.ptr());
    throw py::error_already_set();
  }
};

PySolvers python_solvers_arg(const py::object& obj);
// After a sweep: a warning for the problems that Python solvers failed by raising, whose messages the
// summary cannot hold (solve() keeps them in each Estimate's message).
void warn_raised(const PyCallState& state);

// Solves run in parallel over problems, and OpenCV's own threads inside each would only compete: the CLI
// sets OpenCV to one thread in main(). The module shares its process with the caller's code (and maybe its
// cv2), so it does so only while it solves.
class SerialOpenCv {
 public:
  SerialOpenCv();
  ~SerialOpenCv();
  SerialOpenCv(const SerialOpenCv&) = delete;
  SerialOpenCv& operator=(const SerialOpenCv&) = delete;
};

// ----- arguments and results (args.cc) ---------------------------------------------------------------------

std::string shape_text(const py::array& a);
Array number_array(const py::handle& obj, const std::string& name);
// An integer argument in [min, max], or nullopt for None. Python ints of any size and numpy integers.
std::optional<int64_t> integer_arg(const py::handle& obj, const std::string& name, int64_t min, int64_t max);
// An unsigned 64-bit integer argument (a problem's seed: the generator's use the full range).
uint64_t unsigned_arg(const py::handle& obj, const std::string& name);
// A flag: True or False only (pybind11's bool would take None, or 2, for one of them).
bool bool_arg(const py::handle& obj, const std::string& name);
double number_arg(const py::handle& obj, const std::string& name);
Eigen::Matrix3d matrix3_arg(const py::handle& obj, const std::string& name);
Eigen::Vector3d vector3_arg(const py::handle& obj, const std::string& name);
// (R, t) from a pair.
Pose pose_arg(const py::handle& obj, const std::string& name);
int threads_arg(const py::handle& obj);
// Keyword arguments as the options a sweep config's [solver_options] table would give (config.cc).
SolverParams solver_options_arg(const py::kwargs& options);
// A path argument: a str or an os.PathLike (pathlib.Path), or nullopt for None.
std::optional<std::string> path_arg(const py::handle& obj, const std::string& name);
// repr(obj), cut to 80 characters, for messages; never raises.
std::string short_repr(const py::handle& obj);

py::array_t<double> to_numpy(const Eigen::Matrix3d& m);
py::array_t<double> to_numpy(const Eigen::Vector3d& x);
py::object pose_object(const Pose& pose);

// Refuses any creation of the class's objects but a call of the class, which runs __init__ (args.cc).
void guard_creation(const py::handle& cls);

// ----- the topics ------------------------------------------------------------------------------------------

// problems.cc: the problems of a problems argument (a list or any iterable), kept alive by `items`, and
// their labels in messages ("problems[3]"). solve() takes SolverInput objects too.
std::vector<const PyProblem*> problems_arg(const py::handle& obj, py::list* items);
std::vector<const Problem*> solvable_problems_arg(const py::handle& obj, py::list* items);
std::string label(size_t i);

// sweeps.cc: a config argument: a dict (the TOML file as a dict: {"seed": 1, "solvers": [...], "sweep":
// {...}, "scene": {...}}), or a path or shipped config's name. `file`, where given, gets the config file's
// path (empty for a dict): an input that no output may replace.
SweepConfig config_arg(const py::handle& given, const py::handle& samples, const py::handle& seed,
                       std::string* file = nullptr);

// scoring.cc: a summary row as a dict: its columns in order, typed as the CSV's cells read back (numbers at
// the summary's precision, so that the dict equals the CSV `pnpbench sweep` writes).
py::dict row_dict(const SummaryRow& row);

// files.cc: an output of a call (its path and the argument that names it), and what the CLI refuses before
// a run writes, with the same messages: an output that cannot be written, one that is an input (the config
// file, a file a solver option names) by any spelling or link, and two outputs that are one file.
struct Output {
  std::string path, what;
};
void check_outputs(const std::vector<Output>& outputs, const SweepConfig& config,
                   const std::string& config_file);

// Each topic's classes and functions, added to the module.
void add_problems(py::module_& m);
void add_solvers(py::module_& m);
void add_scoring(py::module_& m);
void add_sweeps(py::module_& m);
void add_files(py::module_& m);

}  // namespace pnpbench::python
