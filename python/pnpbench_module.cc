// pnpbench for Python: problems from numpy arrays, problems files or sweep configs, every registered
// solver, the metrics and the sweep engine, through the library calls the CLI makes (experiments/solve.h,
// score.h, sweep.h, summary.h), so that both give the same poses and the same rows. Errors raise ValueError
// (bad arguments, unknown solvers or options, with the CLI's messages) or RuntimeError (unreadable or
// malformed files: "PATH:LINE: ..."). The GIL is released while problems are generated, solved or swept,
// and taken back by solvers written in Python (PythonSolver, docs/adding_a_solver.md, "From Python") while
// they run.
#include <pybind11/eval.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <opencv2/core.hpp>

#include <dlfcn.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <climits>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "common/parse.h"
#include "experiments/config.h"
#include "experiments/csv.h"
#include "experiments/parts.h"
#include "experiments/problem_io.h"
#include "experiments/register_all.h"
#include "experiments/score.h"
#include "experiments/solve.h"
#include "experiments/summary.h"
#include "experiments/sweep.h"
#include "solvers/registry.h"

namespace py = pybind11;

namespace pnpbench {
namespace {

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

// A problem as Python holds it: the record, with the id and level record where it came from a file or a
// sweep config.
struct PyProblem {
  ProblemRecord record;
  bool has_id = false;  // false: made from arrays
};

struct PyEstimate {
  std::string solver;
  Estimate estimate;
};

// ----- arguments ------------------------------------------------------------------------------------------

std::string shape_text(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) s += (i ? ", " : "") + std::to_string(a.shape(i));
  return s + (a.ndim() == 1 ? ",)" : ")");
}

Array number_array(const py::handle& obj, const std::string& name) {
  Array a = Array::ensure(obj);
  if (!a) throw py::value_error(name + " must be an array of numbers");
  return a;
}

// An integer argument in [min, max], or nullopt for None. Python ints of any size and numpy integers.
std::optional<int64_t> integer_arg(const py::handle& obj, const std::string& name, int64_t min, int64_t max) {
  if (obj.is_none()) return std::nullopt;
  if (PyBool_Check(obj.ptr()) || !PyIndex_Check(obj.ptr()))
    throw py::value_error(name + " must be an integer, got " + std::string(py::str(py::repr(obj))));
  const py::int_ v = py::reinterpret_steal<py::int_>(PyNumber_Index(obj.ptr()));
  if (!v) throw py::error_already_set();
  int overflow = 0;
  const long long x = PyLong_AsLongLongAndOverflow(v.ptr(), &overflow);
  if (overflow != 0 || x < min || x > max)
    throw py::value_error(name + " " + std::string(py::repr(v)) + " is out of range (allowed: " +
                          std::to_string(min) + " to " + std::to_string(max) + ")");
  return x;
}

// An unsigned 64-bit integer argument (a problem's seed: the generator's use the full range).
uint64_t unsigned_arg(const py::handle& obj, const std::string& name) {
  if (PyBool_Check(obj.ptr()) || !PyIndex_Check(obj.ptr()))
    throw py::value_error(name + " must be an integer, got " + std::string(py::str(py::repr(obj))));
  const py::int_ v = py::reinterpret_steal<py::int_>(PyNumber_Index(obj.ptr()));
  if (!v) throw py::error_already_set();
  const unsigned long long x = PyLong_AsUnsignedLongLong(v.ptr());
  if (PyErr_Occurred()) {
    PyErr_Clear();
    throw py::value_error(name + " " + std::string(py::repr(v)) +
                          " is out of range (allowed: 0 to 18446744073709551615)");
  }
  return x;
}

double number_arg(const py::handle& obj, const std::string& name) {
  if (PyBool_Check(obj.ptr()) || !PyNumber_Check(obj.ptr()) || PyComplex_Check(obj.ptr()))
    throw py::value_error(name + " must be a number, got " + std::string(py::str(py::repr(obj))));
  return py::float_(py::reinterpret_borrow<py::object>(obj)).cast<double>();
}

Eigen::Matrix3d matrix3_arg(const py::handle& obj, const std::string& name) {
  const Array a = number_array(obj, name);
  if (a.ndim() != 2 || a.shape(0) != 3 || a.shape(1) != 3)
    throw py::value_error(name + " must have shape (3, 3), got " + shape_text(a));
  Eigen::Matrix3d m;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) m(i, j) = a.at(i, j);
  return m;
}

Eigen::Vector3d vector3_arg(const py::handle& obj, const std::string& name) {
  const Array a = number_array(obj, name);
  if (a.size() != 3 || !(a.ndim() == 1 || (a.ndim() == 2 && a.shape(1) == 1)))
    throw py::value_error(name + " must have shape (3,), got " + shape_text(a));
  return Eigen::Vector3d(a.data()[0], a.data()[1], a.data()[2]);
}

// (R, t) from a pair.
Pose pose_arg(const py::handle& obj, const std::string& name) {
  if (!py::isinstance<py::sequence>(obj) || py::isinstance<py::str>(obj) || py::len(obj) != 2)
    throw py::value_error(name + " must be a pair (R, t): R of shape (3, 3), t of shape (3,)");
  const py::sequence pair = py::reinterpret_borrow<py::sequence>(obj);
  return {matrix3_arg(pair[0], name + " R"), vector3_arg(pair[1], name + " t")};
}

const char* const kCameraKeys[] = {"fx", "fy", "cx", "cy", "width", "height"};

Camera camera_arg(const py::handle& obj) {
  Camera c;
  if (obj.is_none()) return c;
  std::vector<py::object> values;
  if (py::isinstance<py::dict>(obj)) {
    const py::dict d = py::reinterpret_borrow<py::dict>(obj);
    for (const auto& kv : d) {
      const std::string key = py::str(kv.first);
      if (std::find(std::begin(kCameraKeys), std::end(kCameraKeys), key) == std::end(kCameraKeys))
        throw py::value_error("camera has no key '" + key + "' (its keys: fx, fy, cx, cy, width, height)");
    }
    for (const char* key : kCameraKeys) {
      if (!d.contains(key)) throw py::value_error(std::string("camera is missing '") + key + "'");
      values.push_back(d[key]);
    }
  } else if (py::isinstance<py::sequence>(obj) && !py::isinstance<py::str>(obj) && py::len(obj) == 6) {
    for (const py::handle v : py::reinterpret_borrow<py::sequence>(obj))
      values.push_back(py::reinterpret_borrow<py::object>(v));
  } else {
    throw py::value_error("camera must be a dict or a tuple (fx, fy, cx, cy, width, height)");
  }
  c.fx = number_arg(values[0], "camera fx");
  c.fy = number_arg(values[1], "camera fy");
  c.cx = number_arg(values[2], "camera cx");
  c.cy = number_arg(values[3], "camera cy");
  c.width = static_cast<int>(*integer_arg(values[4], "camera width", 1, INT_MAX));
  c.height = static_cast<int>(*integer_arg(values[5], "camera height", 1, INT_MAX));
  return c;
}

// Clusters of 2-vectors: an (n, m, 2) array, or a sequence of n arrays (m_k, 2) for clusters of different
// sizes. Each cluster flat: x0, y0, x1, y1, ...
std::vector<std::vector<double>> clusters_arg(const py::handle& obj, const std::string& name, size_t n) {
  std::vector<std::vector<double>> out;
  if (const Array a = Array::ensure(obj); a && a.ndim() == 3) {
    if (static_cast<size_t>(a.shape(0)) != n || a.shape(2) != 2)
      throw py::value_error(name + " must have shape (n, m, 2) with n = " + std::to_string(n) +
                            " keypoints, got " + shape_text(a));
    const size_t m = static_cast<size_t>(a.shape(1));
    for (size_t k = 0; k < n; ++k) out.emplace_back(a.data() + 2 * m * k, a.data() + 2 * m * (k + 1));
    return out;
  }
  if (!py::isinstance<py::sequence>(obj) || py::isinstance<py::str>(obj))
    throw py::value_error(name +
                          " must be an array of shape (n, m, 2) or a list of n arrays of shape (m_k, 2)");
  const py::sequence seq = py::reinterpret_borrow<py::sequence>(obj);
  if (seq.size() != n)
    throw py::value_error(name + " must hold n = " + std::to_string(n) +
                          " clusters (one per keypoint), got " + std::to_string(seq.size()));
  for (size_t k = 0; k < n; ++k) {
    const std::string item = name + "[" + std::to_string(k) + "]";
    const Array c = number_array(seq[k], item);
    if (c.ndim() != 2 || c.shape(1) != 2)
      throw py::value_error(item + " must have shape (m, 2), got " + shape_text(c));
    out.emplace_back(c.data(), c.data() + c.size());
  }
  return out;
}

PyProblem make_problem(const py::object& keypoints, const py::object& cells, const py::object& offsets,
                       const std::string& corr_type, const py::object& camera, const py::object& pose,
                       double diameter, const py::object& seed) {
  Problem p;
  try {
    p.corr_type = parse_corr_type(corr_type);
  } catch (const std::invalid_argument& e) {
    throw py::value_error(e.what());
  }
  const Array kp = number_array(keypoints, "keypoints");
  if (kp.ndim() != 2 || kp.shape(1) != 3)
    throw py::value_error("keypoints must have shape (n, 3), got " + shape_text(kp));
  const size_t n = static_cast<size_t>(kp.shape(0));
  for (size_t k = 0; k < n; ++k) p.keypoints_obj.emplace_back(kp.at(k, 0), kp.at(k, 1), kp.at(k, 2));
  const auto cell = clusters_arg(cells, "cells", n), offset = clusters_arg(offsets, "offsets", n);
  p.cluster_begin.push_back(0);
  for (size_t k = 0; k < n; ++k) {
    if (cell[k].size() != offset[k].size())
      throw py::value_error("cluster " + std::to_string(k) + " has " + std::to_string(cell[k].size() / 2) +
                            " cells but " + std::to_string(offset[k].size() / 2) + " offsets");
    if (p.corrs.size() + cell[k].size() / 2 > static_cast<size_t>(INT_MAX))
      throw py::value_error("too many correspondences (more than " + std::to_string(INT_MAX) + ")");
    for (size_t j = 0; j < cell[k].size(); j += 2)
      p.corrs.push_back({cell[k][j], cell[k][j + 1], offset[k][j], offset[k][j + 1]});
    p.cluster_begin.push_back(static_cast<int>(p.corrs.size()));
  }
  p.camera = camera_arg(camera);
  p.has_ground_truth = !pose.is_none();
  if (p.has_ground_truth) p.cam_from_obj = pose_arg(pose, "pose");
  p.diameter = diameter;
  p.seed = unsigned_arg(seed, "seed");
  std::string defect = p.validate();
  if (defect.empty() && p.has_ground_truth) defect = ground_truth_error(p, "the pose");
  if (!defect.empty()) throw py::value_error("invalid problem: " + defect);
  PyProblem out;
  out.record.problem = std::move(p);
  return out;
}

// The items of a list (or any iterable) of problems, kept alive by `items`.
std::vector<const PyProblem*> problems_arg(const py::handle& obj, py::list* items) {
  *items = py::list(py::reinterpret_borrow<py::object>(obj));
  std::vector<const PyProblem*> out;
  for (size_t i = 0; i < items->size(); ++i) {
    const py::handle h = (*items)[i];
    if (!py::isinstance<PyProblem>(h))
      throw py::type_error("problems[" + std::to_string(i) + "] is not a pnpbench.Problem but " +
                           std::string(Py_TYPE(h.ptr())->tp_name));
    out.push_back(&h.cast<const PyProblem&>());
  }
  return out;
}

std::string label(size_t i) { return "problems[" + std::to_string(i) + "]"; }

int threads_arg(const py::handle& obj) {
  return static_cast<int>(integer_arg(obj, "threads", 0, kMaxThreads).value_or(0));
}

// A keyword argument as the string a sweep config's [solver_options] table would give (config.cc).
std::string option_text(const std::string& key, const py::handle& v) {
  if (PyBool_Check(v.ptr())) return v.ptr() == Py_True ? "true" : "false";
  if (PyUnicode_Check(v.ptr())) return v.cast<std::string>();
  if (PyIndex_Check(v.ptr())) return py::str(py::reinterpret_steal<py::object>(PyNumber_Index(v.ptr())));
  if (PyFloat_Check(v.ptr())) {
    std::ostringstream os;
    os.precision(17);
    os << v.cast<double>();
    return os.str();
  }
  throw py::value_error("solver option '" + key + "' must be a string, number or boolean, got " +
                        std::string(py::str(py::repr(v))));
}

std::string short_repr(const py::handle& obj);
std::string config_path(const std::string& given);

// A Python value of a config dict as a TOML value (inline tables and arrays), so that a dict goes through
// the one reader of config files (experiments/config.h) and means what the same TOML file means.
std::string toml_value(const py::handle& v, const std::string& key) {
  if (py::isinstance<py::bool_>(v)) return v.cast<bool>() ? "true" : "false";
  if (py::isinstance<py::int_>(v)) return std::string(py::str(v));
  if (py::isinstance<py::float_>(v)) {
    const double d = v.cast<double>();
    if (std::isnan(d)) return "nan";  // toml_number keeps a NaN's sign
    return toml_number(d);
  }
  if (py::isinstance<py::str>(v)) {
    std::string out = "\"";
    for (unsigned char c : v.cast<std::string>()) {
      if (c == '"' || c == '\\') {
        out += '\\';
        out += static_cast<char>(c);
      } else if (c < 0x20 || c == 0x7f) {
        char buf[8];
        std::snprintf(buf, sizeof buf, "\\u%04x", c);
        out += buf;
      } else {
        out += static_cast<char>(c);
      }
    }
    return out + "\"";
  }
  if (py::isinstance<py::dict>(v)) {
    std::string out = "{";
    bool first = true;
    for (const auto& kv : py::reinterpret_borrow<py::dict>(v)) {
      if (!py::isinstance<py::str>(kv.first))
        throw py::type_error("config dict: key " + short_repr(kv.first) + " in '" + key +
                             "' is not a string");
      const std::string k = kv.first.cast<std::string>();
      out += (first ? " " : ", ") + toml_value(kv.first, key) + " = " + toml_value(kv.second, key + "." + k);
      first = false;
    }
    return out + (first ? "}" : " }");
  }
  if (py::isinstance<py::list>(v) || py::isinstance<py::tuple>(v)) {
    std::string out = "[";
    bool first = true;
    for (const py::handle& e : v) {
      out += (first ? "" : ", ") + toml_value(e, key);
      first = false;
    }
    return out + "]";
  }
  throw py::type_error("config dict: '" + key + "' must be a str, int, float, bool, list or dict, got " +
                       short_repr(v));
}

// The config dict as the text of a TOML file: one top-level `KEY = VALUE` line per key.
std::string config_dict_toml(const py::dict& config) {
  std::string text;
  for (const auto& kv : config) {
    if (!py::isinstance<py::str>(kv.first))
      throw py::type_error("config dict: key " + short_repr(kv.first) + " is not a string");
    const std::string k = kv.first.cast<std::string>();
    text += toml_value(kv.first, k) + " = " + toml_value(kv.second, k) + "\n";
  }
  return text;
}

// A config argument: a dict (the TOML file as a dict: {"seed": 1, "solvers": [...], "sweep": {...},
// "scene": {...}}), or a path or shipped config's name (config_path).
SweepConfig config_arg(const py::handle& given, const py::handle& samples, const py::handle& seed) {
  // The CLI's limit (--samples, a config's `samples`) and its message.
  const auto n = integer_arg(samples, "samples", 1, kMaxSweepSamples);
  const auto s = integer_arg(seed, "seed", 0, std::numeric_limits<int64_t>::max());
  SweepConfig config;
  if (py::isinstance<py::dict>(given)) {
    const std::string text = config_dict_toml(py::reinterpret_borrow<py::dict>(given));
    py::gil_scoped_release release;
    config = parse_sweep_config(text, "the config dict");
    if (config.name.empty()) config.name = "config";
  } else {
    if (!py::isinstance<py::str>(given))
      throw py::type_error("config must be a dict or a path (str), got " + short_repr(given));
    const std::string path = config_path(given.cast<std::string>());
    py::gil_scoped_release release;
    config = load_sweep_config(path);
  }
  if (n) config.samples = *n;
  if (s) config.seed = static_cast<uint64_t>(*s);
  return config;
}

// Solves run in parallel over problems, and OpenCV's own threads inside each would only compete: the CLI
// sets OpenCV to one thread in main(). The module shares its process with the caller's code (and maybe its
// cv2), so it does so only while it solves.
class SerialOpenCv {
 public:
  SerialOpenCv() {
    std::lock_guard<std::mutex> lock(mutex_);
    if (active_++ == 0) {
      saved_ = cv::getNumThreads();
      cv::setNumThreads(1);
    }
  }
  ~SerialOpenCv() {
    std::lock_guard<std::mutex> lock(mutex_);
    if (--active_ == 0) cv::setNumThreads(saved_);
  }
  SerialOpenCv(const SerialOpenCv&) = delete;
  SerialOpenCv& operator=(const SerialOpenCv&) = delete;

 private:
  static inline std::mutex mutex_;
  static inline int active_ = 0, saved_ = 0;
};

// ----- results ---------------------------------------------------------------------------------------------

py::array_t<double> to_numpy(const Eigen::Matrix3d& m) {
  py::array_t<double> a({3, 3});
  auto v = a.mutable_unchecked<2>();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) v(i, j) = m(i, j);
  return a;
}

py::array_t<double> to_numpy(const Eigen::Vector3d& x) {
  py::array_t<double> a(3);
  for (int i = 0; i < 3; ++i) a.mutable_at(i) = x[i];
  return a;
}

py::object pose_object(const Pose& pose) { return py::make_tuple(to_numpy(pose.R), to_numpy(pose.t)); }

// The cells (what = 0) or offsets (1) of the clusters: an (n, m, 2) array when all have m, else a list.
py::object clusters_object(const Problem& p, int what) {
  const int n = p.num_keypoints();
  bool uniform = true;
  for (int k = 1; k < n; ++k) uniform = uniform && p.cluster_size(k) == p.cluster_size(0);
  auto value = [&](int i, int c) {
    const Correspondence& q = p.corrs[i];
    return what == 0 ? (c == 0 ? q.x : q.y) : (c == 0 ? q.dx : q.dy);
  };
  if (uniform && n > 0) {
    const int m = p.cluster_size(0);
    py::array_t<double> a({n, m, 2});
    auto v = a.mutable_unchecked<3>();
    for (int k = 0; k < n; ++k)
      for (int j = 0; j < m; ++j)
        for (int c = 0; c < 2; ++c) v(k, j, c) = value(p.cluster_begin[k] + j, c);
    return std::move(a);
  }
  py::list out;
  for (int k = 0; k < n; ++k) {
    py::array_t<double> a({p.cluster_size(k), 2});
    auto v = a.mutable_unchecked<2>();
    for (int j = 0; j < p.cluster_size(k); ++j)
      for (int c = 0; c < 2; ++c) v(j, c) = value(p.cluster_begin[k] + j, c);
    out.append(std::move(a));
  }
  return std::move(out);
}

// A summary row as a dict: its columns in order, typed as the CSV's cells read back (numbers at the
// summary's precision, so that the dict equals the CSV `pnpbench sweep` writes).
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

py::list problem_list(std::vector<ProblemRecord> records) {
  py::list out;
  for (ProblemRecord& r : records) out.append(PyProblem{std::move(r), true});
  return out;
}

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

// ----- solvers written in Python
// -----------------------------------------------------------------------------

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

// What Python solvers left for the caller of the C++ call they ran in: an exception that must end the call
// rather than fail one problem (KeyboardInterrupt, SystemExit, a return value that breaks the contract), and
// the count and first message of the exceptions that failed problems. Read and written with the GIL held.
struct PyCallState {
  py::object abort;  // the exception to raise once the call returns
  int64_t raised = 0;
  std::string first_raise;  // "SOLVER: TYPE: MESSAGE"
};

// Thrown through the C++ call (sweep or solve) when PyCallState::abort is set; it holds no Python object, so
// that it may unwind where the GIL is released.
struct PythonAbort : std::runtime_error {
  PythonAbort() : std::runtime_error("a Python solver ended the call") {}
};

std::string exception_text(const py::error_already_set& e) {
  return py::str(e.type().attr("__name__")).cast<std::string>() + ": " +
         py::str(e.value()).cast<std::string>();
}

std::string short_repr(const py::handle& obj) {
  std::string r;
  try {
    r = py::str(py::repr(obj));
  } catch (py::error_already_set&) {
    return std::string("<a ") + Py_TYPE(obj.ptr())->tp_name + " whose repr() raised>";
  }
  return r.size() > 80 ? r.substr(0, 77) + "..." : r;
}

// A Python function behind the Solver interface. It runs on the thread that calls solve_batch (the caller of
// the sweep, which released the GIL), one problem after another with the GIL held: Python code cannot run
// in parallel anyway, and this way neither its poses nor its timing depend on the sweep's thread count.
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
    py::gil_scoped_acquire gil;
    try {
      return solve_all(problems);
    } catch (py::error_already_set& e) {
      // Python failed around the function's call (a result whose len() or repr() raises): no Python error
      // may unwind where the GIL is released, so it ends the call as the caller's.
      state_->abort = e.value();
      throw PythonAbort();
    }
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
        raised = failure_of(e);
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

  static py::object as_python(const Problem& p) {
    PyProblem wrapped;
    wrapped.record.problem = p;
    return py::cast(std::move(wrapped));
  }

  // The failure message of an exception the function raised; one that is no Exception (KeyboardInterrupt,
  // SystemExit) ends the call instead.
  std::string failure_of(py::error_already_set& e) const {
    if (!e.matches(PyExc_Exception)) {
      state_->abort = e.value();
      throw PythonAbort();
    }
    const std::string text = exception_text(e);
    if (state_->raised++ == 0) state_->first_raise = name_ + ": " + text;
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

// The Python solvers of a call, from its solvers={NAME: fn or PythonSolver} argument, in the dict's order.
struct PySolvers {
  std::vector<std::string> names;
  std::vector<py::object> specs;          // PythonSolver objects: they keep the specs alive
  std::vector<const PySolverSpec*> spec;  // theirs, read without the GIL
  PyCallState state;

  // Solver i (callable without the GIL: the solver takes it when it solves).
  std::unique_ptr<Solver> make(size_t i) { return std::make_unique<PythonSolver>(names[i], spec[i], &state); }
  // Raises what a solver left: the exception that ended the call (after a PythonAbort).
  [[noreturn]] void raise_abort() {
    PyErr_SetObject(reinterpret_cast<PyObject*>(Py_TYPE(state.abort.ptr())), state.abort.ptr());
    throw py::error_already_set();
  }
};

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

// After a sweep: a warning for the problems that Python solvers failed by raising, whose messages the
// summary cannot hold (solve() keeps them in each Estimate's message).
void warn_raised(const PyCallState& state) {
  if (state.raised == 0) return;
  const std::string text = "Python solvers raised on " + std::to_string(state.raised) +
                           " problem(s), counted as failures; the first: " + state.first_raise;
  if (PyErr_WarnEx(PyExc_RuntimeWarning, text.c_str(), 1) < 0) throw py::error_already_set();  // -W error
}

// ----- sweep configs by name
// ----------------------------------------------------------------------------------

// Where the shipped sweep configs (experiments/*.toml) are: PREFIX/share/pnpbench/experiments beside an
// installed module (PREFIX/lib/pythonX.Y/site-packages, cmake/PnpbenchInstall.cmake), then the source tree
// the module was built from.
std::vector<std::string> config_dirs() {
  std::vector<std::string> dirs;
  Dl_info info;
  if (dladdr(reinterpret_cast<void*>(&config_dirs), &info) != 0 && info.dli_fname != nullptr) {
    std::error_code ec;
    std::filesystem::path dir = std::filesystem::absolute(info.dli_fname, ec).parent_path();
    for (int up = 0; up < 4 && dir.has_parent_path(); ++up, dir = dir.parent_path()) {
      const std::filesystem::path shipped = dir / "share/pnpbench/experiments";
      if (std::filesystem::is_directory(shipped, ec)) {
        dirs.push_back(shipped.string());
        break;
      }
    }
  }
  dirs.push_back(std::string(PNPBENCH_SOURCE_DIR) + "/experiments");
  return dirs;
}

// A config argument: a path (a file that exists, or a name ending in .toml, relative to the working
// directory), or the name of a shipped config, "noiseless" or "paper/ransac_noise" for
// experiments/paper/ransac_noise.toml, found wherever the working directory is.
std::string config_path(const std::string& given) {
  std::error_code ec;
  const std::string suffix = ".toml";
  const bool toml_name = given.size() >= suffix.size() &&
                         given.compare(given.size() - suffix.size(), suffix.size(), suffix) == 0;
  if (toml_name || given.empty() || std::filesystem::is_regular_file(given, ec)) return given;
  const std::vector<std::string> dirs = config_dirs();
  for (const std::string& dir : dirs)
    if (std::filesystem::is_regular_file(dir + "/" + given + suffix, ec)) return dir + "/" + given + suffix;
  std::string looked;
  for (const std::string& dir : dirs) looked += (looked.empty() ? "" : ", ") + dir;
  throw std::runtime_error(given + ": no such config file, nor a shipped config of that name (" + given +
                           ".toml in " + looked + ")");
}

// ----- the functions
// -----------------------------------------------------------------------------------------

SolverParams solver_options_arg(const py::kwargs& options) {
  SolverParams params;
  for (const auto& kv : options) {
    const std::string key = py::str(kv.first);
    params.values[key] = option_text(key, kv.second);
  }
  return params;
}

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
  const std::vector<const PyProblem*> wrapped = problems_arg(problems, &items);
  std::vector<const Problem*> ptrs;
  for (const PyProblem* p : wrapped) ptrs.push_back(&p->record.problem);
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

py::list py_sweep(const py::object& config_name, const py::object& samples, const py::object& threads,
                  const py::object& seed, const py::object& solvers, const py::object& shard,
                  const py::object& part) {
  SweepConfig config = config_arg(config_name, samples, seed);
  SweepRunOptions options;
  options.threads = threads_arg(threads);
  options.progress = false;
  if (!shard.is_none()) {
    if (!py::isinstance<py::tuple>(shard) || py::len(shard) != 2)
      throw py::value_error("shard must be a pair (K, N), 1 <= K <= N, got " + short_repr(shard));
    const py::tuple kn = py::reinterpret_borrow<py::tuple>(shard);
    options.shard_count = static_cast<int>(*integer_arg(kn[1], "shard N", 1, INT_MAX));
    options.shard_index = static_cast<int>(*integer_arg(kn[0], "shard K", 1, options.shard_count));
  }
  std::optional<std::string> part_path;
  if (!part.is_none()) part_path = py::str(part).cast<std::string>();
  if (!shard.is_none() && !part_path)
    throw py::value_error("shard needs part=PATH: a shard's results are a part file for pnpbench.merge");
  PySolvers python = python_solvers_arg(solvers);
  if (!python.names.empty()) {
    std::vector<std::pair<std::string, SolverParams>> added;
    for (size_t i = 0; i < python.names.size(); ++i) {
      SolverParams tag;
      tag.values["python"] = python.spec[i]->tag;
      added.emplace_back(python.names[i], tag);
      options.extra_solvers[python.names[i]] = [&python, i](const SolverParams&) { return python.make(i); };
    }
    config = with_added_solvers(config, added);
  }
  std::vector<SummaryRow> rows;
  // The sweep runs on a worker thread while this one (Python's main thread, where its signal handlers run)
  // checks for signals every 50 ms: Ctrl-C stops the sweep at its next chunk or solver batch and raises
  // KeyboardInterrupt, with no part file written.
  std::atomic<bool> stop{false}, done{false};
  options.stop = &stop;
  // Chunks of 32 problems (the CLI's are 256): a chunk of a slow solver's batch is what Ctrl-C waits for at
  // most, and the numbers do not depend on the chunk (tests/test_sweep.cc).
  options.chunk = 32;
  std::exception_ptr failure;
  bool interrupted = false;
  {
    py::gil_scoped_release release;
    std::thread worker([&] {
      try {
        SerialOpenCv serial;
        const SweepResults results = run_sweep(config, options);
        if (part_path) write_part_csv(results, *part_path);
        rows = summary_rows(results);
      } catch (...) {
        failure = std::current_exception();
      }
      done = true;
    });
    while (!done) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      if (done || interrupted) continue;
      py::gil_scoped_acquire acquire;
      if (PyErr_CheckSignals() != 0) {  // the handler raised (KeyboardInterrupt): stop, keep the error
        interrupted = true;
        stop = true;
      }
    }
    worker.join();
  }
  if (interrupted) throw py::error_already_set();
  try {
    if (failure) std::rethrow_exception(failure);
  } catch (const PythonAbort&) {
    python.raise_abort();
  }
  warn_raised(python.state);
  py::list out;
  for (const SummaryRow& r : rows) out.append(row_dict(r));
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

// Every object the module exposes is valid from its creation (issue 28): `pnpbench.Problem.__new__(Problem)`
// (or copy.copy, or a subclass that skips __init__) made an instance whose C++ value was never constructed,
// and reading it crashed the interpreter. The classes' tp_new refuses any creation but the one a call of the
// class makes (pybind11's metaclass __call__, which then runs __init__ and checks it ran): the metaclass's
// call marks the type it creates, and tp_new consumes the mark.
thread_local PyTypeObject* g_called_type = nullptr;
ternaryfunc g_meta_call = nullptr;
std::vector<std::pair<PyTypeObject*, newfunc>> g_guarded_new;

PyObject* marking_meta_call(PyObject* type, PyObject* args, PyObject* kwargs) {
  PyTypeObject* const saved = g_called_type;
  g_called_type = reinterpret_cast<PyTypeObject*>(type);
  PyObject* result = g_meta_call(type, args, kwargs);
  g_called_type = saved;
  return result;
}

PyObject* guarded_new(PyTypeObject* subtype, PyObject* args, PyObject* kwargs) {
  if (g_called_type != subtype) {
    PyErr_Format(
        PyExc_TypeError,
        "%s objects are made by calling the class (%s(...)); __new__ alone would leave one without its "
        "value",
        subtype->tp_name, subtype->tp_name);
    return nullptr;
  }
  g_called_type = nullptr;
  for (PyTypeObject* t = subtype; t; t = t->tp_base)
    for (const auto& [type, base_new] : g_guarded_new)
      if (type == t) return base_new(subtype, args, kwargs);
  PyErr_SetString(PyExc_SystemError, "pnpbench: no tp_new for this type");
  return nullptr;
}

void guard_creation(const py::handle& cls) {
  auto* type = reinterpret_cast<PyTypeObject*>(cls.ptr());
  PyTypeObject* meta = Py_TYPE(cls.ptr());
  if (meta->tp_call != marking_meta_call) {
    g_meta_call = meta->tp_call;
    meta->tp_call = marking_meta_call;
  }
  g_guarded_new.emplace_back(type, type->tp_new);
  type->tp_new = guarded_new;
}

}  // namespace

}  // namespace pnpbench

PYBIND11_MODULE(pnpbench, m) {
  using namespace pnpbench;
  register_all_solvers();
  m.doc() =
      "pnpbench: classical and learned PnP solvers on the synthetic protocol of Hu et al. (CVPR 2020), the "
      "library of the pnpbench command line (README, \"Python\").";
  m.attr("__version__") = PNPBENCH_VERSION;

  py::class_<PyProblem>(m, "Problem",
                        "A PnP problem: n keypoints (object frame) and one cluster of cell-to-keypoint "
                        "correspondences per keypoint, in keypoint order.")
      .def(py::init(&make_problem), py::arg("keypoints"), py::arg("cells"), py::arg("offsets"),
           py::arg("corr_type") = "point", py::arg("camera") = py::none(), py::arg("pose") = py::none(),
           py::arg("diameter") = 2.0, py::arg("seed") = 0,
           "keypoints (n, 3); cells and offsets (n, m, 2), or lists of n arrays (m_k, 2): point mode, cell "
           "(x, y) predicts the keypoint at (x + dx, y + dy); vector mode, (dx, dy) is the unit direction "
           "towards it. camera: dict or tuple (fx, fy, cx, cy, width, height), default the protocol's "
           "(800, 800, 320, 240, 640, 480). pose: ground truth (R, t), x_cam = R x_obj + t, needed by score. "
           "diameter: the object's, err3d's unit (default 2, the paper's unit sphere). seed: for solvers "
           "that draw random numbers.")
      .def_property_readonly("keypoints",
                             [](const PyProblem& p) {
                               const Problem& q = p.record.problem;
                               py::array_t<double> a({q.num_keypoints(), 3});
                               auto v = a.mutable_unchecked<2>();
                               for (int k = 0; k < q.num_keypoints(); ++k)
                                 for (int c = 0; c < 3; ++c) v(k, c) = q.keypoints_obj[k][c];
                               return a;
                             })
      .def_property_readonly("cells", [](const PyProblem& p) { return clusters_object(p.record.problem, 0); })
      .def_property_readonly("offsets",
                             [](const PyProblem& p) { return clusters_object(p.record.problem, 1); })
      .def_property_readonly("corr_type",
                             [](const PyProblem& p) { return to_string(p.record.problem.corr_type); })
      .def_property_readonly("camera",
                             [](const PyProblem& p) {
                               const Camera& c = p.record.problem.camera;
                               py::dict d;
                               d["fx"] = c.fx;
                               d["fy"] = c.fy;
                               d["cx"] = c.cx;
                               d["cy"] = c.cy;
                               d["width"] = c.width;
                               d["height"] = c.height;
                               return d;
                             })
      .def_property_readonly("pose",
                             [](const PyProblem& p) -> py::object {
                               const Problem& q = p.record.problem;
                               return q.has_ground_truth ? pose_object(q.cam_from_obj) : py::none();
                             })
      .def_property_readonly("diameter", [](const PyProblem& p) { return p.record.problem.diameter; })
      .def_property_readonly("seed", [](const PyProblem& p) { return p.record.problem.seed; })
      .def_property_readonly("id",
                             [](const PyProblem& p) -> py::object {
                               return p.has_id ? py::object(py::int_(p.record.id)) : py::none();
                             })
      .def_property_readonly(
          "level",
          [](const PyProblem& p) -> py::object {
            const ProblemRecord& r = p.record;
            if (r.level < 0) return py::none();
            py::dict d;
            d["level"] = r.level;
            d["noise_px"] = r.noise_px;
            d["outlier_ratio"] = r.outlier_ratio;
            if (!r.preset.empty()) {
              d["preset"] = r.preset;
              d["swept"] = r.swept;
              d["seed"] = r.seed;
            }
            return std::move(d);
          },
          "The level record: level, noise_px, outlier_ratio (and the sweep's preset, swept and seed), or "
          "None")
      .def("__repr__", [](const PyProblem& p) {
        const Problem& q = p.record.problem;
        return "<pnpbench.Problem " + (p.has_id ? std::to_string(p.record.id) + " " : std::string()) +
               "n=" + std::to_string(q.num_keypoints()) +
               " correspondences=" + std::to_string(q.corrs.size()) + " " + to_string(q.corr_type) +
               (q.has_ground_truth ? " with ground truth>" : ">");
      });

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

  for (const char* name : {"Problem", "Estimate", "PythonSolver"}) guard_creation(m.attr(name));
  m.def(
      "solvers",
      [] {
        std::vector<std::string> names;
        for (const SolverInfo& info : SolverRegistry::instance().list()) names.push_back(info.name);
        return names;
      },
      "The registered solvers' names, as `pnpbench list` shows them (any of them also as NAME+lm).");
  m.def(
      "load_problems",
      [](const std::string& path) {
        std::vector<ProblemRecord> records;
        {
          py::gil_scoped_release release;
          records = read_problems_csv(path);
        }
        return problem_list(std::move(records));
      },
      py::arg("path"), "The problems of a problems CSV (`pnpbench generate`, README \"Problem files\").");
  m.def(
      "generate",
      [](const py::object& config_name, const py::object& samples, const py::object& seed) {
        const SweepConfig config = config_arg(config_name, samples, seed);
        // Every problem is held in memory (the CLI's generate streams them to a file): refused up front above
        // a bound, as the CLI refuses sizes.
        constexpr double kMaxBytes = 4.0 * (1 << 30);
        const double bytes = static_cast<double>(config.samples) * config.num_levels() *
                             static_cast<double>(config.base.scene.keypoints.size()) *
                             config.base.cluster_size * (sizeof(Correspondence) + 1);
        if (bytes > kMaxBytes)
          throw py::value_error(
              "generate: " + std::to_string(config.samples) + " problems a level at " +
              std::to_string(config.num_levels()) + " levels would hold " +
              std::to_string(static_cast<int64_t>(bytes / (1 << 20))) +
              " MiB of correspondences (at most 4096 MiB in memory): ask for fewer samples, or "
              "write them to a file with `pnpbench generate --out FILE`");
        std::vector<ProblemRecord> records;
        {
          py::gil_scoped_release release;
          records = generate_problem_records(config);
        }
        return problem_list(std::move(records));
      },
      py::arg("config_path"), py::arg("samples") = py::none(), py::arg("seed") = py::none(),
      "The problems `pnpbench generate --config CONFIG [--samples N] [--seed S]` writes, level by level. "
      "config_path: a TOML file, a shipped config's name (\"noiseless\", \"paper/ransac_noise\"), or the "
      "TOML as a dict ({\"seed\": 1, \"solvers\": [...], \"sweep\": {...}, \"scene\": {...}}).");
  m.def("solve", &py_solve, py::arg("name"), py::arg("problems"), py::arg("threads") = py::none(),
        py::arg("solvers") = py::none(),
        "Solver NAME on every problem (batched for the learned solvers) with options KEY=VALUE as keyword "
        "arguments: a list of Estimate, the poses of `pnpbench solve`. threads: 0 or None, all cores. "
        "solvers: {name: function or PythonSolver}, where NAME may be found too.");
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
  m.def("sweep", &py_sweep, py::arg("config_path"), py::arg("samples") = py::none(),
        py::arg("threads") = py::none(), py::arg("seed") = py::none(), py::arg("solvers") = py::none(),
        py::arg("shard") = py::none(), py::arg("part") = py::none(),
        "Run a sweep config (a TOML file or a shipped config's name): its summary rows as dicts, equal to "
        "the CSV `pnpbench sweep` writes. solvers: {name: function or PythonSolver} run beside the "
        "config's. shard=(K, N) with part=PATH: shard K of N, written as a part file for merge (the rows "
        "returned are the shard's).");
  m.def(
      "merge",
      [](const std::vector<std::string>& parts) {
        std::vector<SummaryRow> rows;
        {
          py::gil_scoped_release release;
          rows = summary_rows(merge_parts(parts));
        }
        py::list out;
        for (const SummaryRow& r : rows) out.append(row_dict(r));
        return out;
      },
      py::arg("parts"), "The summary rows of a sharded sweep's part files, as `pnpbench merge` writes them.");
  py::exec(kCodeDigest, m.attr("__dict__"));
}
