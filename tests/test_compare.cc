// `pnpbench compare`: a planted regression is found and fails the exit status, the same file passes,
// missing rows and malformed files are named; and pnpbench's own classical solvers, swept quickly, still
// match the committed baseline (tests/data/quick_baseline.csv).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>

#include "tests/expect_error.h"
#include "tests/run_cli.h"
#include "tests/temp_path.h"

#include "experiments/compare.h"

namespace pnpbench {
namespace {

using Result = pnpbench::testing::CliResult;
Result run(const std::string& args) { return pnpbench::testing::run_cli(args); }

std::string tmp(const std::string& name) { return pnpbench::testing::temp_path("compare_" + name); }

void write(const std::string& path, const std::string& text) { pnpbench::testing::write_text(path, text); }

// Two solvers at two levels, with an extra column the comparison must ignore and the columns in an order
// of their own: the reader goes by name.
const char* kHeader =
    "solver,corr_type,preset,noise_px,outlier_ratio,failure_rate,err3d_median,extra,err3d_mean\n";
const char* kRows =
    "ransac-epnp,point,paper,0,0.1,0,0.001,x,0.002\n"
    "ransac-epnp,point,paper,10,0.1,0.01,0.05,x,0.06\n"
    "ransac-p3p,point,paper,0,0.1,0,0.0011,x,0.0021\n"
    "ransac-p3p,point,paper,10,0.1,0.02,0.052,x,0.061\n";

std::string baseline() {
  const std::string path = tmp("base.csv");
  write(path, std::string(kHeader) + kRows);
  return path;
}

// kRows with one cell replaced: row `row`, the `field`-th comma-separated value set to `value`.
std::string planted(int row, int field, const std::string& value) {
  std::istringstream in(kRows);
  std::string out, line;
  for (int r = 0; std::getline(in, line); ++r) {
    if (r == row) {
      size_t begin = 0;
      for (int f = 0; f < field; ++f) begin = line.find(',', begin) + 1;
      const size_t end = line.find(',', begin);
      line.replace(begin, end == std::string::npos ? std::string::npos : end - begin, value);
    }
    out += line + "\n";
  }
  return std::string(kHeader) + out;
}

CompareReport compare_text(const std::string& now_text, double tolerance = 0.05) {
  write(tmp("now.csv"), now_text);
  CompareOptions options;
  options.tolerance = tolerance;
  return compare_summary_files(baseline(), tmp("now.csv"), options);
}

TEST(Compare, SameFileHasNoRegression) {
  const CompareReport r = compare_text(std::string(kHeader) + kRows);
  EXPECT_TRUE(r.ok()) << format_compare_report(r);
  EXPECT_EQ(r.rows_compared, 4);
  EXPECT_EQ(r.rows_only_in_new, 0);
}

// compare compares err3d_mean, err3d_median and failure_rate only (docs/reference.md): the standard metrics
// beside them, worse or missing from the baseline, are no regression.
TEST(Compare, TheOtherMetricsAreNotCompared) {
  std::istringstream in(kRows);
  std::string now =
      std::string(kHeader).insert(std::string(kHeader).size() - 1, ",gross,adds_surf_auc,rot_deg_p90");
  for (std::string line; std::getline(in, line);) now += line + ",1,0,180\n";
  const CompareReport r = compare_text(now);
  EXPECT_TRUE(r.ok()) << format_compare_report(r);
  EXPECT_EQ(r.rows_compared, 4);
}

TEST(Compare, MeanGrowthBeyondToleranceIsARegression) {
  // err3d_mean of ransac-p3p at noise 10: 0.061 -> 0.07 (+14.8 %).
  const CompareReport r = compare_text(planted(3, 8, "0.07"));
  ASSERT_EQ(r.regressions.size(), 1u) << format_compare_report(r);
  EXPECT_EQ(std::get<0>(r.regressions[0].key), "ransac-p3p");
  EXPECT_EQ(std::get<3>(r.regressions[0].key), 10.0);
  EXPECT_EQ(r.regressions[0].metric, "err3d_mean");
  EXPECT_DOUBLE_EQ(r.regressions[0].baseline, 0.061);
  EXPECT_DOUBLE_EQ(r.regressions[0].now, 0.07);
  // The same change passes a 20 % tolerance.
  EXPECT_TRUE(compare_text(planted(3, 8, "0.07"), 0.2).ok());
}

TEST(Compare, GrowthWithinToleranceAndImprovementsPass) {
  EXPECT_TRUE(compare_text(planted(1, 8, "0.0629")).ok());  // +4.8 %
  EXPECT_TRUE(compare_text(planted(1, 6, "0.01")).ok());    // median better
  EXPECT_TRUE(compare_text(planted(1, 5, "0")).ok());       // fewer failures
}

TEST(Compare, MedianAndFailureRateAreChecked) {
  CompareReport r = compare_text(planted(0, 6, "0.002"));
  ASSERT_EQ(r.regressions.size(), 1u);
  EXPECT_EQ(r.regressions[0].metric, "err3d_median");
  // failure_rate is absolute: 0.02 -> 0.06 is within 0.05, 0.02 -> 0.08 is not.
  EXPECT_TRUE(compare_text(planted(3, 5, "0.06")).ok());
  r = compare_text(planted(3, 5, "0.08"));
  ASSERT_EQ(r.regressions.size(), 1u);
  EXPECT_EQ(r.regressions[0].metric, "failure_rate");
}

TEST(Compare, LosingEverySolveIsARegression) {
  const CompareReport r = compare_text(planted(2, 8, "nan"));
  ASSERT_EQ(r.regressions.size(), 1u);
  EXPECT_EQ(r.regressions[0].metric, "err3d_mean");
  EXPECT_NE(format_compare_report(r).find("no successful solve"), std::string::npos);
}

TEST(Compare, MissingRowIsARegressionAndAnExtraRowIsNot) {
  std::string text = std::string(kHeader) + kRows;
  text.erase(text.find("ransac-p3p,point,paper,0,"),
             std::string("ransac-p3p,point,paper,0,0.1,0,0.0011,x,0.0021\n").size());
  CompareReport r = compare_text(text);
  ASSERT_EQ(r.regressions.size(), 1u);
  EXPECT_EQ(r.regressions[0].metric, "row");
  EXPECT_EQ(std::get<0>(r.regressions[0].key), "ransac-p3p");
  EXPECT_NE(format_compare_report(r).find("missing from the new CSV"), std::string::npos);

  r = compare_text(std::string(kHeader) + kRows + "net-grouped,point,paper,0,0.1,0,0.01,x,0.02\n");
  EXPECT_TRUE(r.ok());
  EXPECT_EQ(r.rows_only_in_new, 1);
}

TEST(Compare, AnAcceptedFileHasNoRegressionAgainstItself) {
  // NaN errors (no successful solve) are measures; against itself the file does not regress. (An infinite
  // error is no baseline: AnInfiniteBaselineErrorIsRefused.)
  const std::string path = tmp("self.csv");
  write(path, planted(0, 8, "nan") + "ransac-epnp,point,paper,20,0.1,1,nan,x,nan\n");
  const CompareReport report = compare_summary_files(path, path, CompareOptions{});
  EXPECT_TRUE(report.ok()) << format_compare_report(report);
  EXPECT_EQ(report.rows_compared, 5);
}

// Issue 28: `score` of problems without level records writes nan levels; compare keys rows by them as by any
// level (a nan level is one key, equal to itself and apart from every number), so that such a file compares
// against itself and against one with levels, and a regression at a nan level is found.
TEST(Compare, RowsOfNanLevelsAreKeysLikeAnyOther) {
  const std::string path = tmp("nan_levels.csv");
  const std::string text = planted(0, 3, "nan") + "ransac-epnp,point,paper,nan,nan,0,0.001,x,0.002\n" +
                           "ransac-epnp,point,paper,0,nan,0,0.001,x,0.002\n";
  write(path, text);
  CompareReport report = compare_summary_files(path, path, CompareOptions{});
  EXPECT_TRUE(report.ok()) << format_compare_report(report);
  EXPECT_EQ(report.rows_compared, 6);
  // A nan level matches no numbered level: the baseline's four rows are missing, the nan row is new.
  report = compare_text(std::string(kHeader) + "ransac-epnp,point,paper,nan,nan,0,0.001,x,0.002\n");
  EXPECT_EQ(report.rows_compared, 0);
  EXPECT_EQ(report.regressions.size(), 4u);
  EXPECT_EQ(report.rows_only_in_new, 1);
  const std::string worse = tmp("nan_levels_worse.csv");
  write(worse, planted(0, 3, "nan") + "ransac-epnp,point,paper,nan,nan,0,0.001,x,0.02\n" +
                   "ransac-epnp,point,paper,0,nan,0,0.001,x,0.002\n");
  report = compare_summary_files(path, worse, CompareOptions{});
  ASSERT_EQ(report.regressions.size(), 1u) << format_compare_report(report);
  EXPECT_TRUE(std::isnan(std::get<3>(report.regressions[0].key)));
  EXPECT_TRUE(std::isnan(std::get<4>(report.regressions[0].key)));
  EXPECT_EQ(report.regressions[0].metric, "err3d_mean");
}

TEST(Compare, FailuresAtALevelThatHadNoProblemsAreARegression) {
  const std::string header =
      "solver,corr_type,preset,noise_px,outlier_ratio,samples,failure_rate,err3d_mean,err3d_median\n";
  write(tmp("empty_level.csv"), header + "a,point,paper,0,0,0,nan,nan,nan\n");
  write(tmp("failing_level.csv"), header + "a,point,paper,0,0,10,1,nan,nan\n");
  write(tmp("solved_level.csv"), header + "a,point,paper,0,0,10,0,0.1,0.1\n");
  const CompareReport failing =
      compare_summary_files(tmp("empty_level.csv"), tmp("failing_level.csv"), CompareOptions{});
  ASSERT_EQ(failing.regressions.size(), 1u) << format_compare_report(failing);
  EXPECT_EQ(failing.regressions[0].metric, "failure_rate");
  EXPECT_TRUE(compare_summary_files(tmp("empty_level.csv"), tmp("solved_level.csv"), CompareOptions{}).ok());
}

// Issue 38: an infinite err3d in the baseline gave "no regression" whatever the new file held. Refused,
// naming the file, the column, the solver and the level (exit 2, a file that is no baseline); in the new file
// it is a regression, and nan (no successful solve) stays a baseline.
TEST(Compare, AnInfiniteBaselineErrorIsRefused) {
  const std::string base = baseline();
  for (const auto& [field, column] : {std::pair<int, std::string>{8, "err3d_mean"}, {6, "err3d_median"}}) {
    write(tmp("inf_base.csv"), planted(3, field, "inf"));
    const Result r = run("compare " + tmp("inf_base.csv") + " " + base);
    EXPECT_EQ(r.rc, 2) << r.out;
    EXPECT_EQ(r.out, "pnpbench compare: error: " + tmp("inf_base.csv") + ": column '" + column +
                         "' is inf for solver 'ransac-p3p' at noise_px 10, outlier_ratio 0.1: a baseline's "
                         "errors must be finite (or nan: no successful solve)\n");
  }
  EXPECT_EQ(compare_text(planted(3, 8, "inf")).regressions.size(), 1u);
  write(tmp("nan_base.csv"), planted(3, 8, "nan"));
  EXPECT_EQ(run("compare " + tmp("nan_base.csv") + " " + base).rc, 0);
}

TEST(Compare, MalformedFilesAreNamed) {
  auto error_of = [](const std::string& text) {
    try {
      compare_text(text);
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(error_of("").find("empty file"), std::string::npos);
  EXPECT_NE(error_of("solver,noise_px\nx,1\n").find("column 'corr_type' missing"), std::string::npos);
  EXPECT_NE(error_of(std::string(kHeader) + "ransac-epnp,point,paper,0\n").find("expected 9 fields, got 4"),
            std::string::npos);
  EXPECT_NE(error_of(planted(1, 8, "oops")).find("column 'err3d_mean' 'oops' is not a number"),
            std::string::npos);
  // Issue 12: a megabyte cell was echoed in full.
  const std::string huge = error_of(planted(1, 8, std::string(1000000, '1') + "x"));
  EXPECT_NE(huge.find("(1000001 characters) is not a number"), std::string::npos) << huge.substr(0, 300);
  EXPECT_LT(huge.size(), 300u);
  EXPECT_NE(error_of(std::string(kHeader) + kRows + "ransac-epnp,point,paper,0,0.1,0,0.001,x,0.002\n")
                .find("a second row for solver 'ransac-epnp'"),
            std::string::npos);
  // A fuzz finding: a negative error or a NaN level made a file regress against itself. pnpbench writes
  // neither; the reader names them.
  EXPECT_NE(error_of(planted(1, 8, "-0.5")).find("column 'err3d_mean' '-0.5' is negative"),
            std::string::npos);
  for (const char* rate : {"1.5", "-0.1"})
    EXPECT_NE(error_of(planted(1, 5, rate))
                  .find("column 'failure_rate' '" + std::string(rate) + "' is not a rate in [0, 1]"),
              std::string::npos)
        << rate;
  // A failure rate is nan only at a level without problems (issue 28: a nan baseline could not regress).
  const std::string with_samples =
      "solver,corr_type,preset,noise_px,outlier_ratio,samples,failure_rate,err3d_mean,err3d_median\n";
  EXPECT_NE(error_of(with_samples + "a,point,paper,0,0,10,nan,1,1\n")
                .find("column 'failure_rate' is nan at a level of 10 samples"),
            std::string::npos);
  EXPECT_EQ(error_of(with_samples + "a,point,paper,0,0,0,nan,nan,nan\n"), "no error");
  // Levels are keys at the precision pnpbench writes (9 significant digits): two that write alike are one.
  EXPECT_NE(error_of(planted(1, 3, "0.1234567891") + "ransac-epnp,point,paper,0.1234567892,0.1,0,1,x,1\n")
                .find("a second row for solver 'ransac-epnp' at noise_px 0.123457"),
            std::string::npos);
  // Issue 28, item 9: the reader's other refusals, each by the input it refuses. Levels are keys: an infinite
  // or a negative level cannot key a row (nan can: `score`'s level of problems without level records).
  for (const char* level : {"inf", "-1", "-inf"})
    EXPECT_NE(error_of(planted(1, 3, level))
                  .find("column 'noise_px' '" + std::string(level) +
                        "' is not a level: a finite number >= 0 (or nan: no level record)"),
              std::string::npos)
        << level;
  EXPECT_NE(error_of(planted(2, 4, "inf")).find("column 'outlier_ratio' 'inf' is not a level"),
            std::string::npos);
  EXPECT_EQ(error_of(planted(2, 4, "nan")), "no error");
  EXPECT_NE(error_of(planted(1, 3, "nan") + "ransac-epnp,point,paper,nan,0.1,0,1,x,1\n")
                .find("a second row for solver 'ransac-epnp' at noise_px nan, outlier_ratio 0.1"),
            std::string::npos);
  EXPECT_NE(error_of(std::string(kHeader).replace(0, 6, "corr_type") + kRows)
                .find("column 'corr_type' appears twice in the header"),
            std::string::npos);
  EXPECT_NE(error_of("\"solver,corr_type\n").find("unterminated quote in the header"), std::string::npos);
  EXPECT_NE(error_of(planted(0, 0, "\"ransac")).find(":2: unterminated quote"), std::string::npos);
  try {
    read_summary_csv(tmp("does-not-exist.csv"));
    ADD_FAILURE() << "no error for a missing file";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("cannot open"), std::string::npos);
  }
}

TEST(Compare, RejectsANegativeTolerance) {
  CompareOptions options;
  options.tolerance = -0.1;
  EXPECT_EQ(options.check(), "tolerance must be a finite number >= 0");
  EXPECT_EQ(testing::error_of<std::invalid_argument>(
                [&] { compare_summary_files(baseline(), baseline(), options); }),
            "tolerance must be a finite number >= 0");
}

TEST(CompareCli, ExitStatusSaysWhetherAnythingGotWorse) {
  write(tmp("cli_now.csv"), planted(1, 8, "0.09"));
  const Result same = run("compare " + baseline() + " " + baseline());
  EXPECT_EQ(same.rc, 0) << same.out;
  EXPECT_NE(same.out.find("no regression in 4 rows"), std::string::npos) << same.out;

  const Result worse = run("compare " + baseline() + " " + tmp("cli_now.csv"));
  EXPECT_EQ(worse.rc, 1) << worse.out;
  EXPECT_NE(worse.out.find("ransac-epnp"), std::string::npos) << worse.out;
  EXPECT_NE(worse.out.find("err3d_mean"), std::string::npos) << worse.out;
  EXPECT_NE(worse.out.find("1 regression(s)"), std::string::npos) << worse.out;

  EXPECT_EQ(run("compare " + baseline() + " " + tmp("cli_now.csv") + " --tolerance 0.6").rc, 0);

  write(tmp("cli_bad.csv"), "not,a,summary\n");
  const Result bad = run("compare " + baseline() + " " + tmp("cli_bad.csv"));
  EXPECT_EQ(bad.rc, 2) << bad.out;
  EXPECT_NE(bad.out.find("column 'solver' missing"), std::string::npos) << bad.out;
}

// The CI use the command is for, on pnpbench itself: the classical solvers swept by the command named in
// tests/data/quick_baseline.toml must not have got worse than the committed result of that command. The
// sweep is deterministic, so today the two are equal apart from ms_per_solve.
TEST(CompareCli, QuickClassicalSweepMatchesTheCommittedBaseline) {
  const std::string data = std::string(PNPBENCH_SOURCE_DIR) + "/tests/data/";
  const Result sweep =
      run("sweep --quiet --config " + data + "quick_baseline.toml --out " + tmp("quick_baseline.csv"));
  ASSERT_EQ(sweep.rc, 0) << sweep.out;
  const Result cmp =
      run("compare " + data + "quick_baseline.csv " + tmp("quick_baseline.csv") + " --tolerance 0.05");
  EXPECT_EQ(cmp.rc, 0) << cmp.out;
  // Every baseline row was found: none of them missing, none new.
  const SummaryTable committed = read_summary_csv(data + "quick_baseline.csv");
  EXPECT_GE(committed.rows.size(), 6u);
  EXPECT_NE(cmp.out.find("no regression in " + std::to_string(committed.rows.size()) + " rows"),
            std::string::npos)
      << cmp.out;
}

}  // namespace
}  // namespace pnpbench
