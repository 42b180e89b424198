// pnpbench.Problem and pnpbench.SolverInput (a problem and what a solver sees of it), load_problems and
// generate.
#include "python/module.h"

#include <algorithm>
#include <climits>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "experiments/problem_io.h"
#include "experiments/solve.h"
#include "experiments/sweep.h"

namespace pnpbench::python {

namespace {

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

// The items of a list (or any iterable) of problems, kept alive by `items`: Problem objects, and with
// `inputs_too` SolverInput objects as well.
std::vector<py::handle> problem_items(const py::handle& obj, py::list* items, bool inputs_too) {
  *items = py::list(py::reinterpret_borrow<py::object>(obj));
  std::vector<py::handle> out;
  for (size_t i = 0; i < items->size(); ++i) {
    const py::handle h = (*items)[i];
    if (!py::isinstance<PyProblem>(h) && !(inputs_too && py::isinstance<PySolverInput>(h)))
      throw py::type_error("problems[" + std::to_string(i) + "] is not a pnpbench.Problem" +
                           (inputs_too ? " or SolverInput" : "") + " but " +
                           std::string(Py_TYPE(h.ptr())->tp_name));
    out.push_back(h);
  }
  return out;
}

}  // namespace

std::vector<const PyProblem*> problems_arg(const py::handle& obj, py::list* items) {
  std::vector<const PyProblem*> out;
  for (const py::handle h : problem_items(obj, items, false)) out.push_back(&h.cast<const PyProblem&>());
  return out;
}

// The problems of solve(): a solver of one's own may hand the SolverInput it got on to a built-in solver.
std::vector<const Problem*> solvable_problems_arg(const py::handle& obj, py::list* items) {
  std::vector<const Problem*> out;
  for (const py::handle h : problem_items(obj, items, true))
    out.push_back(py::isinstance<PyProblem>(h) ? &problem_of(h.cast<const PyProblem&>())
                                               : &problem_of(h.cast<const PySolverInput&>()));
  return out;
}

std::string label(size_t i) { return "problems[" + std::to_string(i) + "]"; }

namespace {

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

py::list problem_list(std::vector<ProblemRecord> records) {
  py::list out;
  for (ProblemRecord& r : records) out.append(PyProblem{std::move(r), true});
  return out;
}

// The attributes of a problem that a solver may read (Problem's and SolverInput's): what a real solver has.
template <typename T>
void add_solver_view(py::class_<T>& cls) {
  cls.def_property_readonly("keypoints",
                            [](const T& p) {
                              const Problem& q = problem_of(p);
                              py::array_t<double> a({q.num_keypoints(), 3});
                              auto v = a.mutable_unchecked<2>();
                              for (int k = 0; k < q.num_keypoints(); ++k)
                                for (int c = 0; c < 3; ++c) v(k, c) = q.keypoints_obj[k][c];
                              return a;
                            })
      .def_property_readonly("cells", [](const T& p) { return clusters_object(problem_of(p), 0); })
      .def_property_readonly("offsets", [](const T& p) { return clusters_object(problem_of(p), 1); })
      .def_property_readonly("corr_type", [](const T& p) { return to_string(problem_of(p).corr_type); })
      .def_property_readonly("camera",
                             [](const T& p) {
                               const Camera& c = problem_of(p).camera;
                               py::dict d;
                               d["fx"] = c.fx;
                               d["fy"] = c.fy;
                               d["cx"] = c.cx;
                               d["cy"] = c.cy;
                               d["width"] = c.width;
                               d["height"] = c.height;
                               return d;
                             })
      .def_property_readonly("diameter", [](const T& p) { return problem_of(p).diameter; })
      .def_property_readonly("seed", [](const T& p) { return problem_of(p).seed; });
}

}  // namespace

// Problem and SolverInput, load_problems and generate.
void add_problems(py::module_& m) {
  py::class_<PyProblem> problem(
      m, "Problem",
      "A PnP problem: n keypoints (object frame) and one cluster of cell-to-keypoint "
      "correspondences per keypoint, in keypoint order.");
  problem.def(
      py::init(&make_problem), py::arg("keypoints"), py::arg("cells"), py::arg("offsets"),
      py::arg("corr_type") = "point", py::arg("camera") = py::none(), py::arg("pose") = py::none(),
      py::arg("diameter") = 2.0, py::arg("seed") = 0,
      "keypoints (n, 3); cells and offsets (n, m, 2), or lists of n arrays (m_k, 2): point mode, cell "
      "(x, y) predicts the keypoint at (x + dx, y + dy); vector mode, (dx, dy) is the unit direction "
      "towards it. camera: dict or tuple (fx, fy, cx, cy, width, height), default the protocol's "
      "(800, 800, 320, 240, 640, 480). pose: ground truth (R, t), x_cam = R x_obj + t, needed by score. "
      "diameter: the object's, err3d's unit (default 2, the paper's unit sphere). seed: for solvers "
      "that draw random numbers.");
  add_solver_view(problem);
  problem
      .def_property_readonly("pose",
                             [](const PyProblem& p) -> py::object {
                               const Problem& q = p.record.problem;
                               return q.has_ground_truth ? pose_object(q.cam_from_obj) : py::none();
                             })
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

  py::class_<PySolverInput> input(
      m, "SolverInput",
      "What a Python solver receives: a problem without its ground truth (no pose, no outlier flags, no "
      "id or level record), with the attributes a real solver has: keypoints, cells, offsets, corr_type, "
      "camera, diameter, seed. pnpbench.solve takes it too.");
  add_solver_view(input);
  input.def("__repr__", [](const PySolverInput& p) {
    return "<pnpbench.SolverInput n=" + std::to_string(p.problem.num_keypoints()) +
           " correspondences=" + std::to_string(p.problem.corrs.size()) + " " +
           to_string(p.problem.corr_type) + ">";
  });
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
}

}  // namespace pnpbench::python
