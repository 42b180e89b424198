// Regression checks between two summary CSVs (as `pnpbench sweep` writes them, read by
// experiments/summary.h): which solver and level got worse than a tolerance, so that a solver author can put
// pnpbench in CI. The reader goes by column name, so extra columns and any column order are fine.
#pragma once

#include <string>
#include <tuple>
#include <vector>

#include "experiments/summary.h"

namespace pnpbench {

struct CompareOptions {
  // A row is worse when err3d_mean or err3d_median grew by more than `tolerance` relative
  // (new > base * (1 + tolerance) + abs_epsilon), or failure_rate by more than `tolerance` absolute.
  double tolerance = 0.05;
  double abs_epsilon = 1e-9;  // so that 0 -> 1e-12 is not a regression
  std::string check() const;
};

struct Regression {
  SummaryKey key;
  std::string metric;  // err3d_mean, err3d_median, failure_rate, or "row" for a row missing from NEW
  double baseline = 0, now = 0;
};

struct CompareReport {
  std::vector<Regression> regressions;  // in baseline row order
  int rows_compared = 0;                // baseline rows found in NEW
  int rows_only_in_new = 0;             // not a regression; reported
  double tolerance = 0;
  bool ok() const { return regressions.empty(); }
};

// Throws std::runtime_error "the baseline: column 'err3d_mean' is inf for solver 'S' at noise_px A,
// outlier_ratio B: ..." for a baseline error that is infinite, which no new value could exceed.
CompareReport compare_summaries(const SummaryTable& baseline, const SummaryTable& now,
                                const CompareOptions& options);
// Reads both files (see read_summary_csv for the errors) and compares them; the baseline's errors are
// checked as by compare_summaries, the message naming the file.
CompareReport compare_summary_files(const std::string& baseline_path, const std::string& new_path,
                                    const CompareOptions& options);

// A row per regression and a last line with the verdict.
std::string format_compare_report(const CompareReport& report);

}  // namespace pnpbench
