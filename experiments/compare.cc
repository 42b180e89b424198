#include "experiments/compare.h"

#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "common/parse.h"
#include "experiments/csv.h"

namespace pnpbench {
namespace {

std::string fmt(double v) { return format_number(v, 6); }

std::string pad(const std::string& s, size_t width) {
  return s.size() >= width ? s + " " : s + std::string(width - s.size(), ' ');
}

// A baseline's err3d of inf could never be exceeded: every new value would pass. nan stays (no solve
// succeeded at that level), so does inf in the new file (a regression).
void check_baseline(const SummaryTable& baseline, const std::string& label) {
  for (const SummaryRow& r : baseline.rows)
    for (const auto& [metric, value] :
         {std::pair<const char*, double>{"err3d_mean", r.err3d_mean}, {"err3d_median", r.err3d_median}})
      if (std::isinf(value))
        throw std::runtime_error(label + ": column '" + metric + "' is " + fmt(value) + " for solver " +
                                 quoted_excerpt(r.solver) + " at noise_px " + fmt(r.noise_px) +
                                 ", outlier_ratio " + fmt(r.outlier_ratio) +
                                 ": a baseline's errors must be finite (or nan: no successful solve)");
}

}  // namespace

std::string CompareOptions::check() const {
  if (!(tolerance >= 0) || !std::isfinite(tolerance)) return "tolerance must be a finite number >= 0";
  if (!(abs_epsilon >= 0) || !std::isfinite(abs_epsilon)) return "abs_epsilon must be a finite number >= 0";
  return "";
}

CompareReport compare_summaries(const SummaryTable& baseline, const SummaryTable& now,
                                const CompareOptions& options) {
  const std::string err = options.check();
  if (!err.empty()) throw std::invalid_argument(err);
  check_baseline(baseline, "the baseline");
  CompareReport report;
  report.tolerance = options.tolerance;
  std::map<SummaryKey, size_t, SummaryKeyLess> now_rows;
  for (size_t i = 0; i < now.rows.size(); ++i) now_rows[summary_key(now.rows[i])] = i;
  std::set<SummaryKey, SummaryKeyLess> baseline_keys;
  for (size_t b = 0; b < baseline.rows.size(); ++b) {
    const SummaryRow& base_row = baseline.rows[b];
    const SummaryKey key = summary_key(base_row);
    baseline_keys.insert(key);
    const auto it = now_rows.find(key);
    if (it == now_rows.end()) {
      report.regressions.push_back({key, "row", NAN, NAN});
      continue;
    }
    ++report.rows_compared;
    const SummaryRow& now_row = now.rows[it->second];
    const std::pair<const char*, double SummaryRow::*> metrics[] = {
        {"err3d_mean", &SummaryRow::err3d_mean}, {"err3d_median", &SummaryRow::err3d_median}};
    for (const auto& [metric, field] : metrics) {
      const double base = base_row.*field, value = now_row.*field;
      // NaN: no successful solve at that level. Becoming NaN is a regression; leaving NaN is not.
      const bool worse = std::isnan(value) ? !std::isnan(base)
                                           : !std::isnan(base) &&
                                                 value > base * (1 + options.tolerance) + options.abs_epsilon;
      if (worse) report.regressions.push_back({key, metric, base, value});
    }
    const double base = base_row.failure_rate, value = now_row.failure_rate;
    // nan: a level without problems. Failures where there were no problems before are a regression too.
    if (value > base + options.tolerance + options.abs_epsilon || (std::isnan(value) && !std::isnan(base)) ||
        (std::isnan(base) && value > options.tolerance + options.abs_epsilon))
      report.regressions.push_back({key, "failure_rate", base, value});
  }
  for (const auto& kv : now_rows) report.rows_only_in_new += baseline_keys.count(kv.first) ? 0 : 1;
  return report;
}

CompareReport compare_summary_files(const std::string& baseline_path, const std::string& new_path,
                                    const CompareOptions& options) {
  const SummaryTable baseline = read_summary_csv(baseline_path);
  check_baseline(baseline, baseline_path);
  return compare_summaries(baseline, read_summary_csv(new_path), options);
}

std::string format_compare_report(const CompareReport& r) {
  std::ostringstream out;
  if (!r.regressions.empty()) {
    out << pad("solver", 20) << pad("corr_type", 10) << pad("preset", 10) << pad("noise_px", 9)
        << pad("outlier_ratio", 14) << pad("metric", 14) << pad("baseline", 12) << pad("new", 12)
        << "change\n";
    for (const Regression& g : r.regressions) {
      out << pad(std::get<0>(g.key), 20) << pad(std::get<1>(g.key), 10) << pad(std::get<2>(g.key), 10)
          << pad(fmt(std::get<3>(g.key)), 9) << pad(fmt(std::get<4>(g.key)), 14);
      if (!std::get<5>(g.key).empty()) out << pad(std::get<5>(g.key), 21);
      out << pad(g.metric, 14);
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
