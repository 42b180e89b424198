// Sweep configs (a file, a shipped config's name or a dict), sweep() and merge().
#include "python/module.h"

#include <dlfcn.h>

#include <atomic>
#include <climits>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "common/file_io.h"
#include "experiments/config.h"
#include "experiments/csv.h"
#include "experiments/parts.h"
#include "experiments/summary.h"
#include "experiments/sweep.h"
#include "synth/scene.h"

namespace pnpbench::python {

namespace {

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

}  // namespace

SweepConfig config_arg(const py::handle& given, const py::handle& samples, const py::handle& seed,
                       std::string* file) {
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
    if (file) *file = path;
    py::gil_scoped_release release;
    config = load_sweep_config(path);
  }
  if (n) config.samples = *n;
  if (s) config.seed = static_cast<uint64_t>(*s);
  return config;
}

namespace {

py::list py_sweep(const py::object& config_name, const py::object& samples, const py::object& threads,
                  const py::object& seed, const py::object& solvers, const py::object& shard,
                  const py::object& part, const py::object& errors, const py::object& progress) {
  std::string config_file;
  SweepConfig config = config_arg(config_name, samples, seed, &config_file);
  SweepRunOptions options;
  options.threads = threads_arg(threads);
  options.progress = bool_arg(progress, "progress");
  if (!shard.is_none()) {
    if (!py::isinstance<py::tuple>(shard) || py::len(shard) != 2)
      throw py::value_error("shard must be a pair (K, N), 1 <= K <= N, got " + short_repr(shard));
    const py::tuple kn = py::reinterpret_borrow<py::tuple>(shard);
    options.shard_count = static_cast<int>(*integer_arg(kn[1], "shard N", 1, INT_MAX));
    options.shard_index = static_cast<int>(*integer_arg(kn[0], "shard K", 1, options.shard_count));
  }
  const std::optional<std::string> part_path = path_arg(part, "part");
  if (!shard.is_none() && !part_path)
    throw py::value_error("shard needs part=PATH: a shard's results are a part file for pnpbench.merge");
  const std::optional<std::string> errors_path = path_arg(errors, "errors");
  if (errors_path && !shard.is_none())
    throw py::value_error("errors needs every problem: with shard, give it to pnpbench.merge instead");
  std::vector<Output> outputs;
  if (part_path) outputs.push_back({*part_path, "part"});
  if (errors_path) outputs.push_back({*errors_path, "errors"});
  check_outputs(outputs, config, config_file);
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
  // runs its Python solvers and checks for signals every 50 ms between them: Ctrl-C raises KeyboardInterrupt
  // inside a Python solver, or else stops the sweep at its next chunk or solver batch, with no file written.
  std::atomic<bool> stop{false};
  CallerThread caller;
  python.state.caller = &caller;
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
        if (errors_path) write_file_atomically(*errors_path, errors_csv_text(results));
        rows = summary_rows(results);
      } catch (...) {
        failure = std::current_exception();
      }
      caller.worker_done();
    });
    interrupted = !caller.serve(&stop);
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

py::list py_merge(const std::vector<std::string>& parts, const py::object& errors) {
  const std::optional<std::string> errors_path = path_arg(errors, "errors");
  if (errors_path) {
    check_output_path(*errors_path, "errors");
    for (const std::string& part : parts) refuse_output_over_input(*errors_path, "errors", part, "part");
  }
  std::vector<SummaryRow> rows;
  {
    py::gil_scoped_release release;
    const SweepResults results = merge_parts(parts);
    if (errors_path) write_file_atomically(*errors_path, errors_csv_text(results));
    rows = summary_rows(results);
  }
  py::list out;
  for (const SummaryRow& r : rows) out.append(row_dict(r));
  return out;
}

}  // namespace

// sweep and merge.
void add_sweeps(py::module_& m) {
  m.def("sweep", &py_sweep, py::arg("config_path"), py::arg("samples") = py::none(),
        py::arg("threads") = py::none(), py::arg("seed") = py::none(), py::arg("solvers") = py::none(),
        py::arg("shard") = py::none(), py::arg("part") = py::none(), py::arg("errors") = py::none(),
        py::arg("progress") = false,
        "Run a sweep config (a TOML file or a shipped config's name): its summary rows as dicts, equal to "
        "the CSV `pnpbench sweep` writes. solvers: {name: function or PythonSolver} run beside the "
        "config's. shard=(K, N) with part=PATH: shard K of N, written as a part file for merge (the rows "
        "returned are the shard's). errors=PATH: the per-problem errors CSV of `pnpbench sweep --errors` "
        "(not with shard). progress=True: the CLI's progress line on stderr.");
  m.def("merge", &py_merge, py::arg("parts"), py::arg("errors") = py::none(),
        "The summary rows of a sharded sweep's part files, as `pnpbench merge` writes them; errors=PATH: "
        "the per-problem errors CSV of `pnpbench merge --errors`.");
}

}  // namespace pnpbench::python
