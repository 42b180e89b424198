#include "experiments/compare.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>

namespace pnpbench {
namespace {

// One CSV line; a field in double quotes may hold commas and "" for a quote (RFC 4180).
std::vector<std::string> split_csv_line(const std::string& line, bool* ok) {
  std::vector<std::string> out;
  std::string cell;
  bool quoted = false;
  *ok = true;
  for (size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        cell += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        cell += c;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      out.push_back(cell);
      cell.clear();
    } else {
      cell += c;
    }
  }
  if (quoted) *ok = false;
  out.push_back(cell);
  return out;
}

bool parse_double(const std::string& text, double* value) {
  if (text.empty()) return false;
  char* end = nullptr;
  *value = std::strtod(text.c_str(), &end);
  return end == text.c_str() + text.size();
}

double number(const SummaryTable& table, size_t row, const std::string& column) {
  double v = 0;
  const std::string& text = table.rows[row].at(column);
  if (!parse_double(text, &v))
    throw std::runtime_error(table.path + ": row " + std::to_string(row + 1) + ": column '" + column +
                             "' is not a number: '" + text + "'");
  return v;
}

SummaryKey key_of(const SummaryTable& table, size_t row) {
  const auto& r = table.rows[row];
  return {r.at("solver"), r.at("corr_type"), r.at("preset"), number(table, row, "noise_px"),
          number(table, row, "outlier_ratio")};
}

std::string fmt(double v) {
  if (std::isnan(v)) return "nan";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

std::string pad(const std::string& s, size_t width) {
  return s.size() >= width ? s + " " : s + std::string(width - s.size(), ' ');
}

}  // namespace

const std::vector<std::string>& compare_required_columns() {
  static const std::vector<std::string> kColumns = {"solver",     "corr_type",     "preset",
                                                    "noise_px",   "outlier_ratio", "failure_rate",
                                                    "err3d_mean", "err3d_median"};
  return kColumns;
}

SummaryTable read_summary_csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open summary CSV");
  SummaryTable table;
  table.path = path;
  std::string line;
  int line_no = 0;
  auto fail = [&](const std::string& what) {
    return std::runtime_error(path + ":" + std::to_string(line_no) + ": " + what);
  };
  bool ok = true;
  while (std::getline(in, line)) {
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
    if (!seen.insert(c).second) throw fail("column '" + c + "' appears twice in the header");
  for (const std::string& c : compare_required_columns())
    if (!seen.count(c)) throw fail("not a pnpbench summary CSV: column '" + c + "' missing from the header");

  std::set<SummaryKey> keys;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    const std::vector<std::string> fields = split_csv_line(line, &ok);
    if (!ok) throw fail("unterminated quote");
    if (fields.size() != table.columns.size())
      throw fail("expected " + std::to_string(table.columns.size()) + " fields, got " +
                 std::to_string(fields.size()));
    std::map<std::string, std::string> row;
    for (size_t i = 0; i < fields.size(); ++i) row[table.columns[i]] = fields[i];
    for (const char* c : {"noise_px", "outlier_ratio", "failure_rate", "err3d_mean", "err3d_median"}) {
      double v = 0;
      if (!parse_double(row[c], &v))
        throw fail(std::string("column '") + c + "' is not a number: '" + row[c] + "'");
    }
    table.rows.push_back(std::move(row));
    const SummaryKey key = key_of(table, table.rows.size() - 1);
    if (!keys.insert(key).second)
      throw fail("a second row for solver '" + std::get<0>(key) + "' at noise_px " + fmt(std::get<3>(key)) +
                 ", outlier_ratio " + fmt(std::get<4>(key)));
  }
  return table;
}

std::string CompareOptions::check() const {
  if (!(tolerance >= 0) || !std::isfinite(tolerance)) return "tolerance must be a finite number >= 0";
  if (!(abs_epsilon >= 0) || !std::isfinite(abs_epsilon)) return "abs_epsilon must be a finite number >= 0";
  return "";
}

CompareReport compare_summaries(const SummaryTable& baseline, const SummaryTable& now,
                                const CompareOptions& options) {
  const std::string err = options.check();
  if (!err.empty()) throw std::invalid_argument(err);
  CompareReport report;
  report.tolerance = options.tolerance;
  std::map<SummaryKey, size_t> now_rows;
  for (size_t i = 0; i < now.rows.size(); ++i) now_rows[key_of(now, i)] = i;
  std::set<SummaryKey> baseline_keys;
  for (size_t b = 0; b < baseline.rows.size(); ++b) {
    const SummaryKey key = key_of(baseline, b);
    baseline_keys.insert(key);
    const auto it = now_rows.find(key);
    if (it == now_rows.end()) {
      report.regressions.push_back({key, "row", NAN, NAN});
      continue;
    }
    ++report.rows_compared;
    const size_t n = it->second;
    for (const char* metric : {"err3d_mean", "err3d_median"}) {
      const double base = number(baseline, b, metric), value = number(now, n, metric);
      // NaN: no successful solve at that level. Becoming NaN is a regression; leaving NaN is not.
      const bool worse = std::isnan(value) ? !std::isnan(base)
                                           : !std::isnan(base) &&
                                                 value > base * (1 + options.tolerance) + options.abs_epsilon;
      if (worse) report.regressions.push_back({key, metric, base, value});
    }
    const double base = number(baseline, b, "failure_rate"), value = number(now, n, "failure_rate");
    if (value > base + options.tolerance + options.abs_epsilon || (std::isnan(value) && !std::isnan(base)))
      report.regressions.push_back({key, "failure_rate", base, value});
  }
  for (const auto& kv : now_rows) report.rows_only_in_new += baseline_keys.count(kv.first) ? 0 : 1;
  return report;
}

CompareReport compare_summary_files(const std::string& baseline_path, const std::string& new_path,
                                    const CompareOptions& options) {
  return compare_summaries(read_summary_csv(baseline_path), read_summary_csv(new_path), options);
}

std::string format_compare_report(const CompareReport& r) {
  std::ostringstream out;
  if (!r.regressions.empty()) {
    out << pad("solver", 20) << pad("corr_type", 10) << pad("preset", 10) << pad("noise_px", 9)
        << pad("outlier_ratio", 14) << pad("metric", 14) << pad("baseline", 12) << pad("new", 12)
        << "change\n";
    for (const Regression& g : r.regressions) {
      out << pad(std::get<0>(g.key), 20) << pad(std::get<1>(g.key), 10) << pad(std::get<2>(g.key), 10)
          << pad(fmt(std::get<3>(g.key)), 9) << pad(fmt(std::get<4>(g.key)), 14) << pad(g.metric, 14);
      if (g.metric == "row") {
        out << "missing from the new CSV\n";
        continue;
      }
      out << pad(fmt(g.baseline), 12) << pad(fmt(g.now), 12);
      if (g.metric == "failure_rate") {
        out << "+" << fmt(g.now - g.baseline) << " absolute\n";
      } else if (std::isnan(g.now)) {
        out << "no successful solve\n";
      } else {
        char pct[32];
        std::snprintf(pct, sizeof pct, "+%.1f %%", 100 * (g.now / g.baseline - 1));
        out << (g.baseline > 0 ? std::string(pct) : std::string("from 0")) << '\n';
      }
    }
  }
  out << "compare: " << (r.ok() ? "no regression" : std::to_string(r.regressions.size()) + " regression(s)")
      << " in " << r.rows_compared << " rows (tolerance " << fmt(r.tolerance) << ")";
  if (r.rows_only_in_new > 0)
    out << "; " << r.rows_only_in_new << " row(s) only in the new CSV, not compared";
  out << '\n';
  return out.str();
}

}  // namespace pnpbench
