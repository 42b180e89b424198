// What the module writes and loads besides sweeps: the outputs' checks, write_csv() and load_plugin().
#include "python/module.h"

#include <dlfcn.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "common/file_io.h"
#include "common/parse.h"
#include "experiments/config.h"
#include "experiments/summary.h"
#include "solvers/plugin.h"

namespace pnpbench::python {

void check_outputs(const std::vector<Output>& outputs, const SweepConfig& config,
                   const std::string& config_file) {
  std::vector<std::pair<std::string, std::string>> named;
  for (const Output& o : outputs) {
    check_output_path(o.path, o.what);
    if (!config_file.empty()) refuse_output_over_input(o.path, o.what, config_file, "config");
    refuse_output_over_config_files(o.path, o.what, config);
    named.emplace_back(o.what, o.path);
  }
  refuse_shared_outputs(named);
}

namespace {

// The text of a summary row's cell from a dict's value, for set_summary_cell: text as given, a number at
// full precision (the writer rounds it to the column's), an integer as written, None for an unknown count.
std::string cell_arg(const py::handle& v, const std::string& column, const std::string& name) {
  switch (summary_column_kind(column)) {
    case SummaryColumnKind::kText:
      if (!PyUnicode_Check(v.ptr())) throw py::type_error(name + " must be a str, got " + short_repr(v));
      return v.cast<std::string>();
    case SummaryColumnKind::kNumber: {
      if (PyBool_Check(v.ptr()) || !(PyFloat_Check(v.ptr()) || PyLong_Check(v.ptr())))
        throw py::type_error(name + " must be a number, got " + short_repr(v));
      const double d = py::float_(py::reinterpret_borrow<py::object>(v)).cast<double>();
      if (std::isnan(d)) return "nan";
      char buf[32];
      std::snprintf(buf, sizeof buf, "%.17g", d);
      return buf;
    }
    case SummaryColumnKind::kInteger:
      if (v.is_none()) return "";  // a count not recorded; set_summary_cell refuses it where one is required
      if (PyBool_Check(v.ptr()) || !PyLong_Check(v.ptr()))
        throw py::type_error(name + " must be an int, got " + short_repr(v));
      return py::str(v).cast<std::string>();
  }
  return "";
}

// pnpbench.write_csv: summary rows (the dicts of sweep, merge, score_rows) as the summary CSV the CLI writes.
void py_write_csv(const py::object& rows, const py::object& path) {
  const std::optional<std::string> out = path_arg(path, "path");
  if (!out) throw py::type_error("path must be a path (str or os.PathLike), got None");
  if (py::isinstance<py::dict>(rows))
    throw py::type_error("rows must be a list of rows (dicts), got one dict: give [row]");
  const py::list items(rows);
  std::vector<SummaryRow> table;
  for (size_t i = 0; i < items.size(); ++i) {
    const std::string name = "rows[" + std::to_string(i) + "]";
    if (!py::isinstance<py::dict>(items[i]))
      throw py::type_error(name + " is not a summary row (a dict) but " + short_repr(items[i]));
    const py::dict d = py::reinterpret_borrow<py::dict>(items[i]);
    const std::vector<std::string>& columns = summary_columns();
    for (const auto& kv : d)
      if (!py::isinstance<py::str>(kv.first) ||
          std::find(columns.begin(), columns.end(), kv.first.cast<std::string>()) == columns.end())
        throw py::value_error(name + " has a key " + short_repr(kv.first) +
                              " that is no column of the summary CSV (README, \"The summary CSV\")");
    SummaryRow row;
    for (const std::string& column : columns) {
      if (!d.contains(column)) throw py::value_error(name + " has no '" + column + "'");
      const std::string cell = cell_arg(d[column.c_str()], column, name + "['" + column + "']");
      try {
        set_summary_cell(&row, column, cell);
      } catch (const std::invalid_argument& e) {
        throw py::value_error(name + ": " + e.what());
      }
    }
    table.push_back(std::move(row));
  }
  check_output_path(*out, "path");
  py::gil_scoped_release release;
  write_summary_csv(table, *out);
}

// pnpbench.load_plugin: a solver plugin's solvers added to the registry, as `pnpbench --plugin PATH`. The
// plugin finds the host's pnpbench symbols at load time (solvers/plugin.h), and Python loaded this module
// with RTLD_LOCAL: it is made global first, so that the plugin binds to this module's registry.
py::dict py_load_plugin(const py::object& path) {
  const std::optional<std::string> file = path_arg(path, "path");
  if (!file) throw py::type_error("path must be a path (str or os.PathLike), got None");
  Dl_info self;
  if (dladdr(reinterpret_cast<void*>(&py_load_plugin), &self) == 0 || self.dli_fname == nullptr ||
      dlopen(self.dli_fname, RTLD_NOW | RTLD_NOLOAD | RTLD_GLOBAL) == nullptr)
    throw std::runtime_error("plugin " + quoted_excerpt(*file) +
                             ": cannot make the pnpbench module's symbols visible to plugins");
  PluginInfo info;
  {
    py::gil_scoped_release release;
    info = load_solver_plugin(*file);
  }
  py::dict d;
  d["path"] = info.path;
  d["version"] = info.version;
  d["digest"] = info.digest;
  d["solvers"] = info.solvers;
  return d;
}

}  // namespace

// write_csv and load_plugin.
void add_files(py::module_& m) {
  m.def("write_csv", &py_write_csv, py::arg("rows"), py::arg("path"),
        "Summary rows (the dicts of sweep, merge, score and score_rows) as the summary CSV `pnpbench sweep` "
        "writes, byte for byte.");
  m.def("load_plugin", &py_load_plugin, py::arg("path"),
        "Load a solver plugin (a shared library, solvers/plugin.h) as `pnpbench --plugin PATH` does: its "
        "solvers join pnpbench.solvers() for the rest of the process. Returns {path, version, digest, "
        "solvers}.");
}

}  // namespace pnpbench::python
