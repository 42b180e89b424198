#include "experiments/summary.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>
#include <tuple>

#include "common/file_io.h"
#include "common/parse.h"
#include "experiments/csv.h"
#include "experiments/metrics.h"

namespace pnpbench {
namespace {

struct Column {
  std::string name;
  std::function<std::string(const SummaryRow&)> write;
  // Throws std::invalid_argument naming the column when the cell is not of its kind or range.
  std::function<void(const std::string&, SummaryRow*)> read;
  SummaryColumnKind kind = SummaryColumnKind::kText;
};

Column text(const char* name, std::string SummaryRow::*field) {
  return {name, [field](const SummaryRow& r) { return r.*field; },
          [field](const std::string& s, SummaryRow* r) { r->*field = s; }, SummaryColumnKind::kText};
}

// What a number column may hold. pnpbench writes no negative number; NaN means "no successful solve".
enum class Domain {
  kLevel,     // a sweep level (noise_px, outlier_ratio): finite, >= 0, or nan (no level record); a row's key
  kMeasure,   // an error, a time, a spread: >= 0 or NaN
  kFraction,  // a fraction: in [0, 1], or NaN when there was nothing to count (no problem, or none solved)
};

double read_number(const std::string& s, const std::string& label, Domain domain) {
  const double v = parse_real(s, label);
  if (domain == Domain::kLevel) {
    if (std::isnan(v)) return v;  // `score` of problems without level records
    if (!(std::isfinite(v) && v >= 0))
      throw std::invalid_argument(label + " " + quoted_excerpt(s) +
                                  " is not a level: a finite number >= 0 (or nan: no level record)");
    // A level is a row's key at the precision pnpbench writes it, so that two rows the writer would
    // write alike are one level (a second row for it is refused) and a file reads back as written.
    return std::strtod(format_number(v).c_str(), nullptr);
  } else if (!std::isnan(v) && (v < 0 || (domain == Domain::kFraction && v > 1))) {
    throw std::invalid_argument(label + " " + quoted_excerpt(s) +
                                (domain == Domain::kFraction ? " is not a rate in [0, 1] (or nan)"
                                                             : " is negative (a measure is >= 0, or nan)"));
  }
  return v;
}

Column number(const char* name, double SummaryRow::*field, Domain domain, int digits = kSummaryDigits) {
  const std::string label = std::string("column '") + name + "'";
  return {name, [field, digits](const SummaryRow& r) { return format_number(r.*field, digits); },
          [field, label, domain](const std::string& s, SummaryRow* r) {
            r->*field = read_number(s, label, domain);
          },
          SummaryColumnKind::kNumber};
}

Column count(const char* name, int64_t SummaryRow::*field) {
  const std::string label = std::string("column '") + name + "'";
  return {name, [field](const SummaryRow& r) { return std::to_string(r.*field); },
          [field, label](const std::string& s, SummaryRow* r) {
            r->*field = parse_integer(s, label, 0, std::numeric_limits<int64_t>::max());
          },
          SummaryColumnKind::kInteger};
}

Column seed(const char* name, uint64_t SummaryRow::*field) {
  const std::string label = std::string("column '") + name + "'";
  return {name, [field](const SummaryRow& r) { return std::to_string(r.*field); },
          [field, label](const std::string& s, SummaryRow* r) { r->*field = parse_unsigned(s, label); },
          SummaryColumnKind::kInteger};
}

// A count that may be unknown: negative in the row, an empty cell in the file.
Column optional_count(const char* name, int64_t SummaryRow::*field) {
  const std::string label = std::string("column '") + name + "'";
  return {name,
          [field](const SummaryRow& r) { return r.*field < 0 ? std::string() : std::to_string(r.*field); },
          [field, label](const std::string& s, SummaryRow* r) {
            r->*field = s.empty() ? -1 : parse_integer(s, label, 0, std::numeric_limits<int64_t>::max());
          },
          SummaryColumnKind::kInteger};
}

// The summary's columns, once: the writer, the reader and SummaryRow::cell follow this list.
const std::vector<Column>& columns() {
  static const std::vector<Column> kColumns = {
      text("solver", &SummaryRow::solver),
      text("corr_type", &SummaryRow::corr_type),
      text("preset", &SummaryRow::preset),
      number("noise_px", &SummaryRow::noise_px, Domain::kLevel),
      number("outlier_ratio", &SummaryRow::outlier_ratio, Domain::kLevel),
      count("samples", &SummaryRow::samples),
      count("failures", &SummaryRow::failures),
      number("failure_rate", &SummaryRow::failure_rate, Domain::kFraction),
      number("err3d_mean", &SummaryRow::err3d_mean, Domain::kMeasure),
      number("err3d_median", &SummaryRow::err3d_median, Domain::kMeasure),
      number("err3d_q25", &SummaryRow::err3d_q25, Domain::kMeasure),
      number("err3d_q75", &SummaryRow::err3d_q75, Domain::kMeasure),
      number("err2d_mean_px", &SummaryRow::err2d_mean_px, Domain::kMeasure),
      number("err2d_median_px", &SummaryRow::err2d_median_px, Domain::kMeasure),
      number("rot_deg_median", &SummaryRow::rot_deg_median, Domain::kMeasure),
      number("trans_pct_median", &SummaryRow::trans_pct_median, Domain::kMeasure),
      number("add_01d", &SummaryRow::add_01d, Domain::kFraction),
      number("rep_5px", &SummaryRow::rep_5px, Domain::kFraction),
      number("ms_per_solve", &SummaryRow::ms_per_solve, Domain::kMeasure, 4),
      seed("seed", &SummaryRow::seed),
      number("repeat_spread", &SummaryRow::repeat_spread, Domain::kMeasure),
      text("solver_note", &SummaryRow::solver_note),
      text("swept", &SummaryRow::swept),
      optional_count("invalid", &SummaryRow::invalid),
      number("flipped", &SummaryRow::flipped, Domain::kFraction),
      // The standard metrics beside err3d (gross errors, rotation and translation statistics, ADD(-S) on
      // the object's surface), in one block: a file written before them reads them as nan.
      number("gross", &SummaryRow::gross, Domain::kFraction),
      number("rot_deg_mean", &SummaryRow::rot_deg_mean, Domain::kMeasure),
      number("rot_deg_p90", &SummaryRow::rot_deg_p90, Domain::kMeasure),
      number("trans_mean", &SummaryRow::trans_mean, Domain::kMeasure),
      number("trans_median", &SummaryRow::trans_median, Domain::kMeasure),
      number("trans_p90", &SummaryRow::trans_p90, Domain::kMeasure),
      number("trans_pct_mean", &SummaryRow::trans_pct_mean, Domain::kMeasure),
      number("trans_pct_p90", &SummaryRow::trans_pct_p90, Domain::kMeasure),
      number("add_surf_01d", &SummaryRow::add_surf_01d, Domain::kFraction),
      number("adds_surf_01d", &SummaryRow::adds_surf_01d, Domain::kFraction),
      number("add_surf_auc", &SummaryRow::add_surf_auc, Domain::kFraction),
      number("adds_surf_auc", &SummaryRow::adds_surf_auc, Domain::kFraction),
      // Budgets and cluster sizes (issue 37, 42).
      text("params", &SummaryRow::params),
      optional_count("max_iterations", &SummaryRow::max_iterations),
      optional_count("cluster_size", &SummaryRow::cluster_size),
      number("ms_median", &SummaryRow::ms_median, Domain::kMeasure, 4),
  };
  return kColumns;
}

const Column* find_column(const std::string& name) {
  for (const Column& c : columns())
    if (c.name == name) return &c;
  return nullptr;
}

const Column& column_named(const std::string& name) {
  const Column* c = find_column(name);
  if (!c) throw std::invalid_argument("the summary CSV has no column '" + name + "'");
  return *c;
}

}  // namespace

namespace {

// The key's level beyond noise_px and outlier_ratio: that of a sweep over the budget or the cluster size.
std::string swept_level(const std::string& swept, int64_t max_iterations, int64_t cluster_size) {
  if (swept == "max_iterations") return swept + "=" + std::to_string(max_iterations);
  if (swept == "cluster_size") return swept + "=" + std::to_string(cluster_size);
  return "";
}

}  // namespace

SummaryKey summary_key(const SummaryRow& row) {
  return {row.solver,   row.corr_type,     row.preset,
          row.noise_px, row.outlier_ratio, swept_level(row.swept, row.max_iterations, row.cluster_size)};
}

bool SummaryKeyLess::operator()(const SummaryKey& a, const SummaryKey& b) const {
  const auto level = [](double v) { return std::isnan(v) ? std::make_pair(0, 0.0) : std::make_pair(1, v); };
  return std::forward_as_tuple(std::get<0>(a), std::get<1>(a), std::get<2>(a), level(std::get<3>(a)),
                               level(std::get<4>(a)), std::get<5>(a)) <
         std::forward_as_tuple(std::get<0>(b), std::get<1>(b), std::get<2>(b), level(std::get<3>(b)),
                               level(std::get<4>(b)), std::get<5>(b));
}

std::string SummaryRow::cell(const std::string& column) const { return column_named(column).write(*this); }

void set_summary_cell(SummaryRow* row, const std::string& column, const std::string& cell) {
  column_named(column).read(cell, row);
}

SummaryColumnKind summary_column_kind(const std::string& column) { return column_named(column).kind; }

const std::vector<std::string>& summary_columns() {
  static const std::vector<std::string> kNames = [] {
    std::vector<std::string> names;
    for (const Column& c : columns()) names.push_back(c.name);
    return names;
  }();
  return kNames;
}

const std::vector<std::string>& summary_required_columns() {
  static const std::vector<std::string> kColumns = {"solver",     "corr_type",     "preset",
                                                    "noise_px",   "outlier_ratio", "failure_rate",
                                                    "err3d_mean", "err3d_median"};
  return kColumns;
}

namespace {

// The solver_note of one solver and level: its tuning's note, then each tag (SweepResults::tags) as its
// share of the level's problems ("kept ransac-epnp=87.5%;net-grouped failed=12.5%").
std::string solver_note(const std::string& note, const std::map<std::string, int64_t>& tags,
                        int64_t samples) {
  std::string out = note;
  for (const auto& [tag, count] : tags) {
    char share[32];
    std::snprintf(share, sizeof share, "%.4g%%", samples > 0 ? 100.0 * count / samples : NAN);
    out += (out.empty() ? "" : ";") + tag + "=" + share;
  }
  return out;
}

}  // namespace

std::vector<SummaryRow> summary_rows(const SweepResults& r) {
  const SweepConfig& c = r.config;
  std::vector<SummaryRow> rows;
  for (size_t s = 0; s < c.solvers.size(); ++s) {
    for (size_t l = 0; l < r.levels.size(); ++l) {
      const GeneratorOptions& level = r.levels[l];
      const LevelSummary m = summarize(r.results[s][l], c.failure_policy);
      SummaryRow row;
      row.solver = c.solvers[s];
      row.corr_type = to_string(level.corr_type);
      row.preset = level.scene.name;
      row.noise_px = level.noise_px;
      row.outlier_ratio = level.outlier_ratio;
      row.samples = m.samples;
      row.failures = m.failures;
      row.failure_rate = m.samples > 0 ? static_cast<double>(m.failures) / m.samples : NAN;
      row.err3d_mean = m.err3d_mean;
      row.err3d_median = m.err3d_median;
      row.err3d_q25 = m.err3d_q25;
      row.err3d_q75 = m.err3d_q75;
      row.err2d_mean_px = m.err2d_mean_px;
      row.err2d_median_px = m.err2d_median_px;
      row.rot_deg_median = m.rot_deg_median;
      row.trans_pct_median = m.trans_pct_median;
      row.add_01d = m.add_01d;
      row.rep_5px = m.rep_5px;
      row.ms_per_solve = m.ms_per_solve;
      row.seed = c.seed;
      row.repeat_spread = m.repeat_spread;
      row.solver_note =
          solver_note(r.notes.empty() ? "" : r.notes[s][l],
                      r.tags.empty() ? std::map<std::string, int64_t>{} : r.tags[s][l], m.samples);
      row.swept = to_string(c.axis.variable);
      row.invalid = m.invalid;
      row.flipped = m.flipped;
      row.gross = m.gross;
      row.rot_deg_mean = m.rot_deg_mean;
      row.rot_deg_p90 = m.rot_deg_p90;
      row.trans_mean = m.trans_mean;
      row.trans_median = m.trans_median;
      row.trans_p90 = m.trans_p90;
      row.trans_pct_mean = m.trans_pct_mean;
      row.trans_pct_p90 = m.trans_pct_p90;
      row.add_surf_01d = m.add_surf_01d;
      row.adds_surf_01d = m.adds_surf_01d;
      row.add_surf_auc = m.add_surf_auc;
      row.adds_surf_auc = m.adds_surf_auc;
      row.params = r.params.empty() ? "" : r.params[s][l];
      row.max_iterations = c.level_max_iterations(static_cast<int>(l));
      row.cluster_size = level.cluster_size;
      row.ms_median = m.ms_median;
      rows.push_back(std::move(row));
    }
  }
  return rows;
}

std::string summary_csv_text(const std::vector<SummaryRow>& rows) {
  std::string out;
  for (const Column& c : columns()) out += (out.empty() ? "" : ",") + c.name;
  out += '\n';
  for (const SummaryRow& row : rows) {
    bool first = true;
    for (const Column& c : columns()) {
      out += (first ? "" : ",") + csv_cell(c.write(row));
      first = false;
    }
    out += '\n';
  }
  return out;
}

void write_summary_csv(const std::vector<SummaryRow>& rows, const std::string& path) {
  write_file_atomically(path, summary_csv_text(rows));
}

void write_summary_csv(const SweepResults& results, const std::string& path) {
  write_summary_csv(summary_rows(results), path);
}

std::string errors_csv_text(const SweepResults& r) {
  const SweepConfig& c = r.config;
  if (r.shard_count != 1)
    throw std::invalid_argument("errors CSV: a shard holds only some problems: merge first");
  std::string out = "# pnpbench errors v1\n# name " + c.name + "\n# swept " + to_string(c.axis.variable) +
                    "\n# failure_policy " + to_string(c.failure_policy) + "\nlevel,index";
  for (const std::string& solver : c.solvers) out += "," + csv_cell(solver);
  out += '\n';
  for (size_t l = 0; l < r.levels.size(); ++l) {
    const std::string x = format_number(c.axis.values.at(l));
    for (int64_t i = 0; i < c.samples; ++i) {
      out += x + "," + std::to_string(i);
      for (const auto& per_level : r.results) {
        const SampleResult& e = per_level.at(l).at(static_cast<size_t>(i));
        if (e.index != i) throw std::logic_error("errors CSV: problem " + std::to_string(i) + " is missing");
        out += ',';
        if (e.success || c.failure_policy != FailurePolicy::kExclude) out += format_number(e.errors.err3d);
      }
      out += '\n';
    }
  }
  return out;
}

std::string join_errors_csv(const std::vector<std::string>& texts) {
  if (texts.empty()) throw std::invalid_argument("errors CSV: nothing to join");
  std::vector<std::istringstream> in;
  for (const std::string& t : texts) in.emplace_back(t);
  std::string out, first, line;
  for (int64_t line_no = 1;; ++line_no) {
    if (!std::getline(in[0], first)) {
      for (size_t k = 1; k < in.size(); ++k)
        if (std::getline(in[k], line))
          throw std::invalid_argument("errors CSV: the files have different problems");
      return out;
    }
    // The '#' lines must be the same; a row's first two fields (the header's "level,index") too.
    const bool comment = !first.empty() && first[0] == '#';
    const size_t key_end = comment ? first.size() : first.find(',', first.find(',') + 1);
    out += first;
    for (size_t k = 1; k < in.size(); ++k) {
      if (!std::getline(in[k], line) || line.compare(0, key_end, first, 0, key_end) != 0 ||
          (!comment && (line.size() < key_end || (line.size() > key_end && line[key_end] != ','))))
        throw std::invalid_argument("errors CSV: line " + std::to_string(line_no) +
                                    " differs between the files: not the same sweep");
      if (!comment) out += line.substr(key_end);
    }
    out += '\n';
  }
}

SummaryTable read_summary_csv(const std::string& path) {
  LineReader in(path, "summary CSV");
  SummaryTable table;
  table.path = path;
  std::string line;
  int line_no = 0;
  auto fail = [&](const std::string& what) {
    return std::runtime_error(path + ":" + std::to_string(line_no) + ": " + what);
  };
  bool ok = true;
  while (in.next(&line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    table.columns = split_csv_line(line, &ok);
    break;
  }
  if (table.columns.empty()) throw fail("empty file: expected a summary CSV header");
  if (!ok) throw fail("unterminated quote in the header");
  std::set<std::string> seen;
  for (const std::string& c : table.columns)
    if (!seen.insert(c).second) throw fail("column " + quoted_excerpt(c) + " appears twice in the header");
  for (const std::string& c : summary_required_columns())
    if (!seen.count(c)) throw fail("not a pnpbench summary CSV: column '" + c + "' missing from the header");
  std::vector<const Column*> known;  // per field of a line; null for a column pnpbench does not write
  for (const std::string& c : table.columns) known.push_back(find_column(c));

  std::set<SummaryKey, SummaryKeyLess> keys;
  bool swept_given = seen.count("swept") > 0;
  while (in.next(&line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    const std::vector<std::string> fields = split_csv_line(line, &ok);
    if (!ok) throw fail("unterminated quote");
    if (fields.size() != table.columns.size())
      throw fail("expected " + std::to_string(table.columns.size()) + " fields, got " +
                 std::to_string(fields.size()));
    SummaryRow row;
    for (size_t i = 0; i < fields.size(); ++i) {
      try {
        if (known[i]) known[i]->read(fields[i], &row);
      } catch (const std::invalid_argument& e) {
        throw fail(e.what());
      }
    }
    // failure_rate is nan only for a level without problems (summarize()); a baseline of nan beside problems
    // could never regress (issue 28).
    if (std::isnan(row.failure_rate) && row.samples > 0)
      throw fail("column 'failure_rate' is nan at a level of " + std::to_string(row.samples) + " samples");
    if (swept_given && row.swept.empty()) swept_given = false;
    if (!keys.insert(summary_key(row)).second) {
      const std::string more = std::get<5>(summary_key(row));
      throw fail("a second row for solver " + quoted_excerpt(row.solver) + " at noise_px " +
                 format_number(row.noise_px, 6) + ", outlier_ratio " + format_number(row.outlier_ratio, 6) +
                 (more.empty() ? "" : ", " + more));
    }
    table.rows.push_back(std::move(row));
  }
  if (!swept_given) {
    // A file from before the swept column: the axis is the one that varies (noise_px when neither does).
    std::set<std::string> noise, outliers;  // as written: nan is one value
    for (const SummaryRow& r : table.rows) {
      noise.insert(format_number(r.noise_px));
      outliers.insert(format_number(r.outlier_ratio));
    }
    const std::string swept = noise.size() <= 1 && outliers.size() > 1 ? "outlier_ratio" : "noise_px";
    for (SummaryRow& r : table.rows) r.swept = swept;
  }
  return table;
}

std::vector<SummaryRow> join_summaries(const SweepConfig& config, const std::vector<SummaryTable>& tables) {
  std::map<std::string, size_t> source;  // solver -> the last table holding it
  for (size_t t = 0; t < tables.size(); ++t) {
    for (const SummaryRow& row : tables[t].rows) {
      if (std::find(config.solvers.begin(), config.solvers.end(), row.solver) == config.solvers.end())
        throw std::invalid_argument(tables[t].path + ": solver " + quoted_excerpt(row.solver) +
                                    " is not one of the sweep " + config.name + "'s");
      source[row.solver] = t;
    }
  }
  // A level as the writer keys it (9 significant digits), so that a level read back is the level written.
  const auto key = [&config](double noise, double outliers, int64_t max_iterations, int64_t cluster_size) {
    const std::string more = swept_level(to_string(config.axis.variable), max_iterations, cluster_size);
    return format_number(noise) + "," + format_number(outliers) + (more.empty() ? "" : "," + more);
  };
  const std::string swept = to_string(config.axis.variable);
  std::vector<SummaryRow> joined;
  for (const std::string& solver : config.solvers) {
    const auto it = source.find(solver);
    if (it == source.end())
      throw std::invalid_argument("solver " + quoted_excerpt(solver) + " of the sweep " + config.name +
                                  " is in none of the files");
    const SummaryTable& table = tables[it->second];
    std::map<std::string, const SummaryRow*> rows;
    for (const SummaryRow& row : table.rows)
      if (row.solver == solver)
        rows[key(row.noise_px, row.outlier_ratio, row.max_iterations, row.cluster_size)] = &row;
    const std::string where = table.path + ": solver " + quoted_excerpt(solver) + ": ";
    if (static_cast<int>(rows.size()) != config.num_levels())
      throw std::invalid_argument(where + std::to_string(rows.size()) + " levels, the sweep has " +
                                  std::to_string(config.num_levels()));
    for (int l = 0; l < config.num_levels(); ++l) {
      const GeneratorOptions level = config.level(l);
      const std::string k =
          key(level.noise_px, level.outlier_ratio, config.level_max_iterations(l), level.cluster_size);
      const auto r = rows.find(k);
      if (r == rows.end()) throw std::invalid_argument(where + "no row at the sweep's level " + k);
      const SummaryRow& row = *r->second;
      const auto differs = [&](const char* what, const std::string& has, const std::string& wants) {
        if (has != wants)
          throw std::invalid_argument(where + "level " + k + ": " + what + " " + quoted_excerpt(has) +
                                      ", the sweep's is " + quoted_excerpt(wants));
      };
      differs("preset", row.preset, level.scene.name);
      differs("corr_type", row.corr_type, to_string(level.corr_type));
      differs("swept", row.swept, swept);
      differs("seed", std::to_string(row.seed), std::to_string(config.seed));
      differs("samples", std::to_string(row.samples), std::to_string(config.samples));
      joined.push_back(row);
    }
  }
  return joined;
}

}  // namespace pnpbench
