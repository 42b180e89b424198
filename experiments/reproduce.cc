#include "experiments/reproduce.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>

#include "common/file_io.h"
#include "common/parse.h"
#include "experiments/summary.h"
#include "experiments/sweep.h"
#include "solvers/registry.h"
#include "synth/generator.h"

namespace pnpbench {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

constexpr int kProbeProblems = 4;
// --quick: at most this many levels per noise sweep and per outlier sweep, evenly spaced, both ends kept
// (sigma = 0, 3, ..., 30 px; r = 0, 0.1, ..., 0.5 for the paper's sweeps).
constexpr int kQuickNoiseLevels = 11;
constexpr int kQuickOutlierLevels = 6;

std::vector<double> quick_levels(const SweepConfig& config) {
  const int n = config.num_levels();
  const int most = config.axis.variable == SweepVariable::kNoise ? kQuickNoiseLevels : kQuickOutlierLevels;
  if (n <= most) return config.axis.values;
  const int stride = (n - 1 + most - 2) / (most - 1);  // ceil((n - 1) / (most - 1))
  std::vector<double> kept;
  for (int l = 0; l < n; ++l)
    if (l % stride == 0 || l + 1 == n) kept.push_back(config.axis.values[l]);
  return kept;
}

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

std::string shell_quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

std::string fmt_seconds(double s) {
  char buf[32];
  if (s >= 60)
    std::snprintf(buf, sizeof buf, "%.0f s (%dm%02ds)", s, static_cast<int>(s) / 60,
                  static_cast<int>(s) % 60);
  else
    std::snprintf(buf, sizeof buf, "%.1f s", s);
  return buf;
}

// A multi-line error message (a list of missing files, say) on one line.
std::string one_line(std::string s) {
  for (size_t p; (p = s.find('\n')) != std::string::npos;) {
    size_t end = p + 1;
    while (end < s.size() && s[end] == ' ') ++end;
    s.replace(p, end - p, " ");
  }
  return s;
}

std::vector<std::string> config_paths(const std::string& dir) {
  if (!fs::is_directory(dir))
    throw std::runtime_error(dir +
                             ": no such directory of sweep configs (run from the repository root, or pass "
                             "--configs DIR)");
  std::vector<std::string> paths;
  for (const fs::directory_entry& e : fs::directory_iterator(dir))
    if (e.is_regular_file() && e.path().extension() == ".toml") paths.push_back(e.path().string());
  std::sort(paths.begin(), paths.end());
  if (paths.empty()) throw std::runtime_error(dir + ": holds no *.toml sweep config");
  return paths;
}

// Draws every CSV; returns "" on success, else why not.
std::string draw(const ReproduceOptions& options, const std::vector<std::string>& csvs) {
  if (!options.plots) return "plots skipped: --no-plots";
  if (!fs::exists(options.plot_script)) return "plots skipped: " + options.plot_script + " not found";
  const std::string probe = shell_quote(options.python) + " -c 'import matplotlib' >/dev/null 2>&1";
  if (std::system(probe.c_str()) != 0)
    return "plots skipped: " + options.python +
           " cannot import matplotlib (Debian: apt-get install python3-matplotlib); the CSVs are written";
  std::string cmd = shell_quote(options.python) + " " + shell_quote(options.plot_script);
  for (const std::string& csv : csvs) cmd += " " + shell_quote(csv);
  std::cerr << "reproduce: drawing " << csvs.size() << " figures with " << options.plot_script << '\n';
  const int rc = std::system(cmd.c_str());
  if (rc != 0) return "plots failed: `" + cmd + "` exited with status " + std::to_string(rc);
  return "";
}

// The rows of a summary CSV whose columns are today's, and the errors CSV cached beside it; false when
// either is missing or unreadable, or the rows have other columns (a cache entry of a build that wrote other
// columns or no errors).
bool read_cached(const std::string& path, std::vector<SummaryRow>* rows, std::string* errors) {
  if (!fs::exists(path) || !fs::exists(path + ".errors")) return false;
  SummaryTable table;
  try {
    table = read_summary_csv(path);
    *errors = read_file_text(path + ".errors", "cached errors CSV");
  } catch (const std::runtime_error&) {
    return false;
  }
  if (table.columns != summary_columns() || table.rows.empty()) return false;
  *rows = std::move(table.rows);
  return true;
}

}  // namespace

std::string ReproduceOptions::check() const {
  if (config_dir.empty()) return "config_dir must not be empty";
  if (samples < 0 || samples > kMaxSweepSamples)
    return integer_range_message("samples", std::to_string(samples), 0, kMaxSweepSamples) +
           " (0: the config's): " + kTooManySamples;
  if (threads < 0) return "threads must be >= 0 (0: all cores)";
  return "";
}

std::string ReproduceOptions::resolved_out_dir() const {
  if (!out_dir.empty()) return out_dir;
  return quick ? "results/quick/paper" : "results/paper";
}

int64_t ReproduceOptions::resolved_samples(int64_t config_samples) const {
  if (samples > 0) return samples;
  return quick ? kQuickSamples : config_samples;
}

std::string solver_unavailable_reason(const SweepConfig& config, const std::string& name) {
  const SolverRegistry& registry = SolverRegistry::instance();
  if (!registry.contains(config.solver_name(name))) return "not registered in this build";
  std::unique_ptr<Solver> solver;
  try {
    solver = registry.make(config.solver_name(name), config.solver_params(name));
  } catch (const std::exception& e) {
    return one_line(e.what());
  }
  if (!solver->accepts(config.base.corr_type))
    return "does not take " + to_string(config.base.corr_type) +
           " correspondences (no weights or method for them)";
  GeneratorOptions gen = config.level(0);
  gen.noise_px = 0;
  gen.outlier_ratio = 0;
  std::vector<Problem> problems;
  for (int i = 0; i < kProbeProblems; ++i) problems.push_back(generate_problem(gen, config.seed, 0, i));
  std::vector<const Problem*> ptrs;
  for (const Problem& p : problems) ptrs.push_back(&p);
  const std::vector<Estimate> estimates = solver->solve_batch(ptrs, 1);
  for (const Estimate& e : estimates)
    if (e.success) return "";
  return "solves none of " + std::to_string(kProbeProblems) + " noiseless " + config.base.scene.name +
         "-scene problems: " +
         (estimates.empty() ? std::string("no estimate") : one_line(estimates[0].message));
}

namespace {

// `config` with `name` its one solver: a solver's rows depend only on the config and the solver.
SweepConfig one_solver(const SweepConfig& config, const std::string& name) {
  SweepConfig one = config;
  one.solvers = {name};
  one.solver_options.clear();
  one.solver_of.clear();
  if (config.solver_options.count(name)) one.solver_options[name] = config.solver_options.at(name);
  if (config.solver_of.count(name)) one.solver_of[name] = config.solver_of.at(name);
  return one;
}

// Where the cache keeps the rows of `one` (one solver, `name`), or empty when they are not cached. The
// fingerprint covers the config, not a network's weight files or a plugin's build: such a solver's rows are
// keyed by their digest too, so that new weights or a rebuilt plugin never meet rows of the old ones, and a
// learned solver without a digest is not cached.
std::string cache_file(const ReproduceOptions& options, const SweepConfig& one, const std::string& name) {
  if (options.cache_dir.empty()) return "";
  const SolverRegistry& registry = SolverRegistry::instance();
  std::string key = one.fingerprint();
  const std::string digest = registry.weights_digest(one.solver_name(name), one.solver_params(name));
  if (registry.info(one.solver_name(name)).learned && digest.empty()) return "";
  if (!digest.empty()) key += "." + digest;
  return (fs::path(options.cache_dir) / (one.name + "." + name + "." + key + ".csv")).string();
}

// Every file `reproduce` would write, checked before the first sweep (a folder it cannot write into or a name
// too long fails now, not after the work): the longest name of each figure in the out-dir, and each cache
// file of a solver that can run.
void check_outputs(const ReproduceOptions& options, const std::string& out_dir,
                   const std::vector<SweepConfig>& configs) {
  if (!options.cache_dir.empty()) check_output_path((fs::path(options.cache_dir) / "x").string(), "--cache");
  for (const SweepConfig& config : configs) {
    check_output_path((fs::path(out_dir) / (config.name + ".errors.csv")).string(), "reproduce's output");
    for (const std::string& name : config.solvers) {
      if (!SolverRegistry::instance().contains(config.solver_name(name))) continue;
      std::string cached;
      try {
        cached = cache_file(options, one_solver(config, name), name);
      } catch (const std::exception&) {
        continue;  // its weights cannot be read: the solver is left out below, with the reason
      }
      if (!cached.empty()) check_output_path(cached + ".errors", "the cache file");
    }
  }
}

}  // namespace

ReproduceReport reproduce(const ReproduceOptions& options) {
  const std::string err = options.check();
  if (!err.empty()) throw std::invalid_argument(err);
  const auto t0 = Clock::now();
  ReproduceReport report;
  report.out_dir = options.resolved_out_dir();
  const std::vector<std::string> paths = config_paths(options.config_dir);
  // Parse every config first, so that a typo in the last one does not cost the sweeps before it.
  std::vector<SweepConfig> configs;
  std::map<std::string, std::string> config_of_name;
  for (const std::string& path : paths) {
    configs.push_back(load_sweep_config(path));
    // Names become OUT_DIR/NAME.csv, .png and .svg: the config reader allows plain names only, so every file
    // written or removed below is inside the out-dir, and two configs must not share one.
    const std::string& name = configs.back().name;
    if (!file_name_error(name).empty())
      throw std::runtime_error(path + ": name " + quoted_excerpt(name) + " " + file_name_error(name));
    const auto [it, fresh] = config_of_name.emplace(name, path);
    if (!fresh)
      throw std::runtime_error(path + ": name " + quoted_excerpt(name) + " is also the name of " +
                               it->second +
                               ": each figure's files are OUT_DIR/NAME.csv, so names must differ");
  }
  // A name in --exclude that no figure has is a typo, not a solver left out.
  for (const std::string& name : options.exclude) {
    std::set<std::string> all;
    for (const SweepConfig& config : configs) all.insert(config.solvers.begin(), config.solvers.end());
    if (!all.count(name)) {
      std::string known;
      for (const std::string& s : all) known += (known.empty() ? "" : ", ") + s;
      throw std::invalid_argument("--exclude " + quoted_excerpt(name) + ": no config of " +
                                  options.config_dir + " has that solver (they have " + known + ")");
    }
  }
  check_outputs(options, report.out_dir, configs);
  fs::create_directories(report.out_dir);

  std::vector<std::string> csvs;
  for (size_t c = 0; c < configs.size(); ++c) {
    const auto tc = Clock::now();
    SweepConfig config = configs[c];
    config.samples = options.resolved_samples(config.samples);
    if (options.quick) config.axis.values = quick_levels(config);
    ReproducedFigure fig;
    fig.name = config.name;
    fig.config_path = paths[c];
    fig.csv_path = (fs::path(report.out_dir) / (config.name + ".csv")).string();
    fig.samples = config.samples;
    fig.levels = config.num_levels();
    std::vector<std::string> kept;
    for (const std::string& name : config.solvers) {
      const bool excluded =
          std::find(options.exclude.begin(), options.exclude.end(), name) != options.exclude.end();
      const std::string why = excluded ? "excluded by --exclude" : solver_unavailable_reason(config, name);
      if (why.empty()) {
        kept.push_back(name);
      } else {
        fig.left_out.push_back({name, why});
        config.solver_options.erase(name);
        std::cerr << "reproduce: " << config.name << ": " << name << " left out: " << why << '\n';
      }
    }
    config.solvers = kept;
    fig.solvers = kept;
    if (kept.empty()) {
      // Nothing to draw; stale files of an earlier run would say otherwise.
      for (const char* ext : {".csv", ".errors.csv", ".png", ".svg"})
        fs::remove(fs::path(report.out_dir) / (config.name + ext));
      fig.csv_path.clear();
      std::cerr << "reproduce: " << config.name << ": skipped, none of its solvers can run\n";
    } else {
      // One sweep per solver: a solver's rows depend only on the config and the solver (problem i of level l
      // is the same for all), so the joined CSV is the CSV of one sweep of all of them, and a cached
      // solver need not run again.
      std::vector<SummaryRow> figure_rows;
      std::vector<std::string> errors_columns;  // each solver's errors CSV
      for (const std::string& name : kept) {
        const SweepConfig one = one_solver(config, name);
        const std::string cached = cache_file(options, one, name);
        std::vector<SummaryRow> rows;
        std::string errors;
        if (!cached.empty() && read_cached(cached, &rows, &errors)) {
          fig.cached.push_back(name);
          std::cerr << "reproduce: " << config.name << ": " << name << " from the cache " << cached << '\n';
        } else {
          SweepRunOptions run;
          run.threads = options.threads;
          run.progress = options.progress;
          const SweepResults results = run_sweep(one, run);
          rows = summary_rows(results);
          errors = errors_csv_text(results);
          if (!cached.empty()) {
            fs::create_directories(options.cache_dir);
            write_summary_csv(rows, cached);
            write_file_atomically(cached + ".errors", errors);
          }
        }
        figure_rows.insert(figure_rows.end(), rows.begin(), rows.end());
        errors_columns.push_back(std::move(errors));
      }
      write_summary_csv(figure_rows, fig.csv_path);
      write_file_atomically((fs::path(report.out_dir) / (config.name + ".errors.csv")).string(),
                            join_errors_csv(errors_columns));
      csvs.push_back(fig.csv_path);
      std::cerr << "reproduce: wrote " << fig.csv_path << '\n';
    }
    fig.seconds = seconds_since(tc);
    report.figures.push_back(std::move(fig));
  }
  report.plot_note = csvs.empty() ? "plots skipped: no CSV written" : draw(options, csvs);
  report.plotted = report.plot_note.empty();
  report.seconds = seconds_since(t0);
  return report;
}

std::string format_reproduce_report(const ReproduceReport& r) {
  std::ostringstream out;
  out << "reproduce: " << r.figures.size() << " figures into " << r.out_dir << "/\n";
  for (const ReproducedFigure& f : r.figures) {
    out << "  " << f.name << ": ";
    if (f.solvers.empty()) {
      out << "not run";
    } else {
      for (size_t i = 0; i < f.solvers.size(); ++i) out << (i ? ", " : "") << f.solvers[i];
      out << " (" << f.levels << " levels x " << f.samples << " problems, " << fmt_seconds(f.seconds) << ")";
    }
    if (!f.cached.empty()) {
      out << "; from the cache:";
      for (const std::string& s : f.cached) out << ' ' << s;
    }
    if (!f.left_out.empty()) {
      out << "; left out:";
      for (const LeftOutSolver& s : f.left_out) out << ' ' << s.name;
    }
    out << '\n';
  }
  out << (r.plotted ? "  plots: PNG and SVG beside each CSV\n" : "  " + r.plot_note + "\n");
  out << "reproduce: done in " << fmt_seconds(r.seconds) << '\n';
  return out.str();
}

}  // namespace pnpbench
