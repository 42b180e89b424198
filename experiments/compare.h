// Regression checks between two summary CSVs (as `pnpbench sweep` writes them): which solver and level got
// worse than a tolerance, so that a solver author can put pnpbench in CI. Columns are looked up by name, so
// extra columns and any column order are fine.
#pragma once

#include <map>
#include <string>
#include <tuple>
#include <vector>

namespace pnpbench {

// The columns a summary CSV must hold to be compared.
const std::vector<std::string>& compare_required_columns();

// One summary CSV, header-driven: every row as column name -> cell text.
struct SummaryTable {
  std::string path;
  std::vector<std::string> columns;
  std::vector<std::map<std::string, std::string>> rows;
};

// Throws std::runtime_error "PATH:LINE: what is wrong" for an unreadable file, an empty file, a missing
// required column, a row with the wrong number of fields or a duplicate (solver, level) row.
SummaryTable read_summary_csv(const std::string& path);

struct CompareOptions {
  // A row is worse when err3d_mean or err3d_median grew by more than `tolerance` relative
  // (new > base * (1 + tolerance) + abs_epsilon), or failure_rate by more than `tolerance` absolute.
  double tolerance = 0.05;
  double abs_epsilon = 1e-9;  // so that 0 -> 1e-12 is not a regression
  std::string check() const;
};

// (solver, corr_type, preset, noise_px, outlier_ratio)
using SummaryKey = std::tuple<std::string, std::string, std::string, double, double>;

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

CompareReport compare_summaries(const SummaryTable& baseline, const SummaryTable& now,
                                const CompareOptions& options);
// Reads both files (see read_summary_csv for the errors) and compares them.
CompareReport compare_summary_files(const std::string& baseline_path, const std::string& new_path,
                                    const CompareOptions& options);

// A row per regression and a last line with the verdict.
std::string format_compare_report(const CompareReport& report);

}  // namespace pnpbench
