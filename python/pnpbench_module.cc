// pnpbench for Python: problems from numpy arrays, problems files or sweep configs, every registered
// solver, the metrics and the sweep engine, through the library calls the CLI makes (experiments/solve.h,
// score.h, sweep.h, summary.h), so that both give the same poses and the same rows. Errors raise ValueError
// (bad arguments, unknown solvers or options, with the CLI's messages) or RuntimeError (unreadable or
// malformed files: "PATH:LINE: ..."). The GIL is released while problems are generated, solved or swept.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <opencv2/core.hpp>

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "common/parse.h"
#include "experiments/config.h"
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
  const std::string defect = p.validate();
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

SweepConfig config_arg(const std::string& path, const py::handle& samples, const py::handle& seed) {
  const auto n = integer_arg(samples, "samples", 1, std::numeric_limits<int64_t>::max());
  const auto s = integer_arg(seed, "seed", 0, std::numeric_limits<int64_t>::max());
  SweepConfig config;
  {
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
      case SummaryColumnKind::kInteger:
        d[column.c_str()] = py::int_(py::str(cell));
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

// ----- the functions
// -----------------------------------------------------------------------------------------

py::list py_solve(const std::string& name, const py::object& problems, const py::object& threads,
                  const py::kwargs& options) {
  SolverParams params;
  for (const auto& kv : options) {
    const std::string key = py::str(kv.first);
    params.values[key] = option_text(key, kv.second);
  }
  const int n_threads = threads_arg(threads);
  py::list items;
  const std::vector<const PyProblem*> wrapped = problems_arg(problems, &items);
  std::vector<const Problem*> ptrs;
  for (const PyProblem* p : wrapped) ptrs.push_back(&p->record.problem);
  std::vector<Estimate> estimates;
  {
    py::gil_scoped_release release;
    SerialOpenCv serial;
    const std::unique_ptr<Solver> solver = SolverRegistry::instance().make(name, params);
    estimates = solve_problems(*solver, name, ptrs, label, n_threads);
  }
  py::list out;
  for (Estimate& e : estimates) out.append(PyEstimate{name, std::move(e)});
  return out;
}

py::dict py_score(const py::object& problems, const py::object& estimates,
                  const std::string& failure_policy) {
  FailurePolicy policy;
  try {
    policy = parse_failure_policy(failure_policy);
  } catch (const std::invalid_argument& e) {
    throw py::value_error(e.what());
  }
  py::list items;
  const std::vector<const PyProblem*> wrapped = problems_arg(problems, &items);
  const py::list given(estimates);
  if (given.size() != wrapped.size())
    throw py::value_error("score: " + std::to_string(wrapped.size()) + " problems but " +
                          std::to_string(given.size()) + " estimates");
  SolverEstimates scored;
  std::optional<size_t> by;  // the first Estimate, which names the solver
  for (size_t i = 0; i < given.size(); ++i) {
    const py::handle h = given[i];
    const std::string name = "estimates[" + std::to_string(i) + "]";
    Estimate e;
    e.ms = std::numeric_limits<double>::quiet_NaN();  // a pose of the caller's: no timing
    if (py::isinstance<PyEstimate>(h)) {
      const PyEstimate& pe = h.cast<const PyEstimate&>();
      if (by && pe.solver != scored.solver)
        throw py::value_error(name + " is by solver '" + pe.solver + "' but estimates[" +
                              std::to_string(*by) + "] by '" + scored.solver +
                              "': score one solver at a time");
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
  std::vector<const ProblemRecord*> records;
  for (const PyProblem* p : wrapped) records.push_back(&p->record);
  const std::vector<SummaryRow> rows = score_rows(records, {scored}, policy, ScoreGroups::kAll, label);
  return row_dict(rows.at(0));
}

py::list py_sweep(const std::string& config_path, const py::object& samples, const py::object& threads,
                  const py::object& seed) {
  const SweepConfig config = config_arg(config_path, samples, seed);
  SweepRunOptions options;
  options.threads = threads_arg(threads);
  options.progress = false;
  std::vector<SummaryRow> rows;
  {
    py::gil_scoped_release release;
    SerialOpenCv serial;
    rows = summary_rows(run_sweep(config, options));
  }
  py::list out;
  for (const SummaryRow& r : rows) out.append(row_dict(r));
  return out;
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
      [](const std::string& config_path, const py::object& samples, const py::object& seed) {
        const SweepConfig config = config_arg(config_path, samples, seed);
        std::vector<ProblemRecord> records;
        {
          py::gil_scoped_release release;
          records = generate_problem_records(config);
        }
        return problem_list(std::move(records));
      },
      py::arg("config_path"), py::arg("samples") = py::none(), py::arg("seed") = py::none(),
      "The problems `pnpbench generate --config CONFIG [--samples N] [--seed S]` writes, level by level.");
  m.def("solve", &py_solve, py::arg("name"), py::arg("problems"), py::arg("threads") = py::none(),
        "Solver NAME on every problem (batched for the learned solvers) with options KEY=VALUE as keyword "
        "arguments: a list of Estimate, the poses of `pnpbench solve`. threads: 0 or None, all cores.");
  m.def("score", &py_score, py::arg("problems"), py::arg("estimates"), py::arg("failure_policy") = "exclude",
        "The summary metrics of one solver's estimates (Estimate objects, or (R, t) pairs from a solver of "
        "your "
        "own and None for a failure) on problems with ground truth: a dict of the summary CSV's columns, one "
        "row over all the problems, with the sweep's failure policy (exclude or fallback).");
  m.def("sweep", &py_sweep, py::arg("config_path"), py::arg("samples") = py::none(),
        py::arg("threads") = py::none(), py::arg("seed") = py::none(),
        "Run a sweep config: its summary rows as dicts, equal to the CSV `pnpbench sweep` writes.");
}
