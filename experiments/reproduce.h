// `pnpbench reproduce`: every synthetic figure of Hu et al. (CVPR 2020) from one command. Runs each sweep
// config of experiments/paper/ (sorted by file name), writes OUT_DIR/NAME.csv and its per-problem errors
// OUT_DIR/NAME.errors.csv (experiments/summary.h, errors_csv_text), and draws each CSV with
// plots/plot_sweep.py where Debian's python3 has matplotlib. A solver that cannot be made here (a learned
// solver whose weights are not shipped, a solver not registered, or one that cannot take the config's
// problems) is left out of that figure and named, never replaced.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "experiments/config.h"

namespace pnpbench {

constexpr int64_t kQuickSamples = 200;

struct ReproduceOptions {
  std::string config_dir = "experiments/paper";
  std::string out_dir;  // empty: results/paper, or results/quick/paper with `quick`
  // kQuickSamples problems per level, into results/quick/paper, and fewer levels: at most 11 per noise sweep
  // (sigma = 0, 3, ..., 30) and 6 per outlier sweep (r = 0, 0.1, ..., 0.5), evenly spaced.
  bool quick = false;
  int64_t samples = 0;  // problems per level; 0: each config's (2000), or kQuickSamples with `quick`
  int threads = 0;      // 0: all cores
  bool progress = true;
  bool plots = true;
  std::string python = "/usr/bin/python3";  // Debian's, with python3-matplotlib
  std::string plot_script = "plots/plot_sweep.py";
  // Where each (figure, solver) sweep's rows and per-problem errors are kept, named by the sweep's
  // fingerprint (levels, samples, seed, protocol, solver options), and reused instead of run again. Empty:
  // no cache, everything runs. A learned solver's rows are keyed by its weights' digest as well
  // (SolverInfo::weights_digest), a plugin's solver's by its shared library's
  // (SolverRegistry::weights_digest). The cache trusts its files: clear it after changing a solver's code.
  std::string cache_dir;
  // Solvers to leave out of every figure (named in the summary like those that cannot be made), e.g. the
  // networks where their inference would not fit the time at hand.
  std::vector<std::string> exclude;
  std::string check() const;
  std::string resolved_out_dir() const;
  int64_t resolved_samples(int64_t config_samples) const;
};

struct LeftOutSolver {
  std::string name, reason;
};

struct ReproducedFigure {
  std::string name, config_path, csv_path;
  std::vector<std::string> solvers;     // those that ran
  std::vector<LeftOutSolver> left_out;  // and those that could not
  std::vector<std::string> cached;      // those of `solvers` whose rows came from the cache
  int64_t samples = 0;
  int levels = 0;
  double seconds = 0;
};

struct ReproduceReport {
  std::vector<ReproducedFigure> figures;
  bool plotted = false;
  std::string plot_note;  // why plots were skipped or failed; empty when drawn
  double seconds = 0;
  std::string out_dir;
};

// Why `name` cannot run on the problems of `config`, or "" when it can: it is
// registered, make() succeeds with the config's options, it accepts the correspondence type, and it solves
// at least one of a few noiseless problems of the config's scene (a network trained on another scene
// refuses all of them, naming both scenes).
std::string solver_unavailable_reason(const SweepConfig& config, const std::string& name);

// Throws std::runtime_error when the config directory holds no config, a config is malformed, two configs
// share a name (each names OUT_DIR/NAME.csv), or a CSV cannot be written; every check on the configs comes
// before anything is written. Plot failures do not throw: they are reported in plot_note.
ReproduceReport reproduce(const ReproduceOptions& options);

// The closing summary: a line per figure (solvers run and left out, time) and the wall time.
std::string format_reproduce_report(const ReproduceReport& report);

}  // namespace pnpbench
