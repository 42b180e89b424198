// Python arguments as C++ values (and back), each refused with a one-line error naming it, and the guard
// that keeps the module's objects from being made without their value.
#include "python/module.h"

#include <cstdint>
#include <optional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "experiments/solve.h"

namespace pnpbench::python {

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

bool bool_arg(const py::handle& obj, const std::string& name) {
  if (!PyBool_Check(obj.ptr()))
    throw py::type_error(name + " must be True or False, got " + std::string(py::str(py::repr(obj))));
  return obj.ptr() == Py_True;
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

Pose pose_arg(const py::handle& obj, const std::string& name) {
  if (!py::isinstance<py::sequence>(obj) || py::isinstance<py::str>(obj) || py::len(obj) != 2)
    throw py::value_error(name + " must be a pair (R, t): R of shape (3, 3), t of shape (3,)");
  const py::sequence pair = py::reinterpret_borrow<py::sequence>(obj);
  return {matrix3_arg(pair[0], name + " R"), vector3_arg(pair[1], name + " t")};
}

int threads_arg(const py::handle& obj) {
  return static_cast<int>(integer_arg(obj, "threads", 0, kMaxThreads).value_or(0));
}

namespace {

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

}  // namespace

SolverParams solver_options_arg(const py::kwargs& options) {
  SolverParams params;
  for (const auto& kv : options) {
    const std::string key = py::str(kv.first);
    params.values[key] = option_text(key, kv.second);
  }
  return params;
}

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

std::string short_repr(const py::handle& obj) {
  std::string r;
  try {
    r = py::str(py::repr(obj));
  } catch (py::error_already_set&) {
    return std::string("<a ") + Py_TYPE(obj.ptr())->tp_name + " whose repr() raised>";
  }
  return r.size() > 80 ? r.substr(0, 77) + "..." : r;
}

std::optional<std::string> path_arg(const py::handle& obj, const std::string& name) {
  if (obj.is_none()) return std::nullopt;
  if (!PyUnicode_Check(obj.ptr()) &&
      !PyObject_HasAttrString(reinterpret_cast<PyObject*>(Py_TYPE(obj.ptr())), "__fspath__"))
    throw py::type_error(name + " must be a path (str or os.PathLike), got " + short_repr(obj));
  const py::object path = py::module_::import("os").attr("fsdecode")(obj);
  return path.cast<std::string>();
}

namespace {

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

}  // namespace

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

}  // namespace pnpbench::python
