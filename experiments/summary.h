// The summary CSV (README, "The summary CSV"): one typed row per solver and level, with its columns listed
// once (summary_columns), one writer and one reader. sweep, merge, reproduce and compare all go through it;
// plots/summary_csv.py is its Python reader.
#pragma once

#include <cmath>
#include <cstdint>
#include <string>
#include <tuple>
#include <vector>

#include "experiments/sweep.h"

namespace pnpbench {

struct SummaryRow {
  std::string solver, corr_type, preset;
  double noise_px = NAN, outlier_ratio = NAN;  // the level
  int64_t samples = 0, failures = 0;
  double failure_rate = NAN;
  double err3d_mean = NAN, err3d_median = NAN, err3d_q25 = NAN, err3d_q75 = NAN;
  double err2d_mean_px = NAN, err2d_median_px = NAN, rot_deg_median = NAN, trans_pct_median = NAN;
  double add_01d = NAN, rep_5px = NAN, ms_per_solve = NAN;
  uint64_t seed = 0;
  double repeat_spread = NAN;
  std::string solver_note;
  // The swept axis, "noise_px" or "outlier_ratio". Files written before the column existed have none; the
  // reader then takes the one of the two that varies over the file's rows (noise_px when neither does).
  std::string swept;
  // Poses that broke the validity rule (docs/reference.md, "Pose validity"); -1, written as an empty cell, in
  // a file written before the column existed, whose count is unknown.
  int64_t invalid = -1;
  // Of a planar target: the fraction of the level's solved problems whose estimate is flipped
  // (experiments/metrics.h, kFlipBound); `nan` for other scenes and in a file written before the column
  // existed.
  double flipped = NAN;
  // The standard metrics beside err3d (LevelSummary's, experiments/metrics.h): `nan` in a file written before
  // they existed, and where they are unknown.
  double gross = NAN;
  double rot_deg_mean = NAN, rot_deg_p90 = NAN;
  double trans_mean = NAN, trans_median = NAN, trans_p90 = NAN;
  double trans_pct_mean = NAN, trans_pct_p90 = NAN;
  double add_surf_01d = NAN, adds_surf_01d = NAN, add_surf_auc = NAN, adds_surf_auc = NAN;

  // Budgets and cluster sizes (issue 37, 42): their columns follow the others'.
  // The budget the row's robust estimator ran with (solvers/budget.h, budget_text:
  // "max_iterations=100;confidence=0.99;threshold_px=8"); empty for a solver without one and in a file
  // written before the column.
  std::string params;
  // The level's declared max_iterations (the swept value, or the [budget] table's); -1, an empty cell, where
  // the sweep declares none.
  int64_t max_iterations = -1;
  // Correspondences per keypoint at the level; -1, an empty cell, where unknown (`score`, older files).
  int64_t cluster_size = -1;
  // The median wall time per solve, ms; nan in a file written before the column.
  double ms_median = NAN;

  // The cell of `column` (one of summary_columns()) as the writer writes it.
  std::string cell(const std::string& column) const;
};

// The columns, in the order they are written.
const std::vector<std::string>& summary_columns();
// Sets the field of `column` (one of summary_columns()) from its cell as the reader reads it, checked as the
// reader checks it (for the Python module's write_csv, from its dicts). Throws std::invalid_argument naming
// the column for an unknown column or a cell not of its kind or range.
void set_summary_cell(SummaryRow* row, const std::string& column, const std::string& cell);
// What a column's cells hold (text, a number as format_number writes it, or an unsigned integer), for
// readers that type them (the Python module's dicts). Throws std::invalid_argument for an unknown column.
enum class SummaryColumnKind { kText, kNumber, kInteger };
SummaryColumnKind summary_column_kind(const std::string& column);
// The columns a summary CSV must hold to be read (others missing from an older or hand-made file keep
// SummaryRow's defaults).
const std::vector<std::string>& summary_required_columns();

// The rows of a sweep: solver by solver (config order), level by level, each level read from the results.
std::vector<SummaryRow> summary_rows(const SweepResults& results);

// The header line and one line per row; the file is written by write_file_atomically (experiments/csv.h).
std::string summary_csv_text(const std::vector<SummaryRow>& rows);

// The per-problem errors CSV (README, "Per-problem errors"), for paired comparisons (plots/paired.py): '#'
// lines (the version, name, swept variable and failure policy), then `level,index,SOLVER...`: the swept
// variable's value, the problem's index in its level, and per solver its pose's err3d over the diameter on
// that problem (format_number), empty where the failure policy leaves the solve out of the summary's means.
// Of a whole (unsharded) run; throws std::invalid_argument for a shard's.
std::string errors_csv_text(const SweepResults& results);
// The columns of errors CSVs of one config's problems (runs of some of its solvers each) side by side;
// throws std::invalid_argument when their '#' lines or problems differ.
std::string join_errors_csv(const std::vector<std::string>& texts);
void write_summary_csv(const std::vector<SummaryRow>& rows, const std::string& path);
void write_summary_csv(const SweepResults& results, const std::string& path);

// A row's key, (solver, corr_type, preset, noise_px, outlier_ratio, the level of a max_iterations or
// cluster_size sweep as "max_iterations=100" or "cluster_size=25", else empty). A level is nan in the rows
// that `score` writes for problems without level records: SummaryKeyLess orders nan before every number and
// as equal to itself, so that such rows key a map as any other.
using SummaryKey = std::tuple<std::string, std::string, std::string, double, double, std::string>;
SummaryKey summary_key(const SummaryRow& row);
struct SummaryKeyLess {
  bool operator()(const SummaryKey& a, const SummaryKey& b) const;
};

// One summary CSV, header-driven: columns by name in any order, unknown columns ignored, '#' and empty
// lines skipped.
struct SummaryTable {
  std::string path;
  std::vector<std::string> columns;  // as in the file's header
  std::vector<SummaryRow> rows;
};

// Throws std::runtime_error "PATH:LINE: what is wrong" for an unreadable file, an empty file, a missing
// required column, a row with the wrong number of fields, a cell that is not a number where one is
// expected, or a duplicate (solver, corr_type, preset, noise_px, outlier_ratio) row.
SummaryTable read_summary_csv(const std::string& path);

// The summary rows of `config` joined from summary CSVs of runs of some of its solvers each (`pnpbench
// join`; `sweep --solver` runs some): solver by solver in the config's order, each solver's rows from the
// last table that has it. Throws std::invalid_argument naming the file and solver when a table holds a solver
// the config does not list, a config solver is in no table, or a solver's rows are not the config's levels
// one for one with its preset, correspondence type, swept variable, seed and samples.
std::vector<SummaryRow> join_summaries(const SweepConfig& config, const std::vector<SummaryTable>& tables);

}  // namespace pnpbench
