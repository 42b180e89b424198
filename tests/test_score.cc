// `pnpbench score` and the estimates reader: any solver's poses, in the format `solve` writes, scored into
// the summary rows a sweep writes (timing aside), and one clear line for every malformed input.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "experiments/problem_io.h"
#include "experiments/score.h"
#include "experiments/summary.h"
#include "synth/generator.h"
#include "tests/expect_error.h"
#include "tests/run_cli.h"
#include "tests/temp_path.h"

namespace pnpbench {
namespace {

using testing::run_cli;
using testing::write_text;

std::string tmp(const std::string& name) { return testing::temp_path("score_" + name); }

using pnpbench::testing::file_contents;

using testing::expect_error;

// Every column of the rows of `solver` in the two files but the timing (ms_per_solve, ms_median), params and
// `skip`, cell by cell.
void expect_rows_equal_but_timing(const std::string& sweep_csv, const std::string& score_csv,
                                  const std::string& solver, const std::string& skip = "") {
  const SummaryTable sweep = read_summary_csv(sweep_csv), score = read_summary_csv(score_csv);
  std::vector<const SummaryRow*> a, b;
  for (const SummaryRow& r : sweep.rows)
    if (r.solver == solver) a.push_back(&r);
  for (const SummaryRow& r : score.rows)
    if (r.solver == solver) b.push_back(&r);
  ASSERT_EQ(a.size(), 2u) << solver;
  ASSERT_EQ(b.size(), a.size()) << solver;
  for (size_t i = 0; i < a.size(); ++i)
    for (const std::string& c : summary_columns()) {
      // A problems file does not record the options the poses were made with: score writes no params.
      if (c == "ms_per_solve" || c == "ms_median" || c == "params" || c == skip) continue;
      EXPECT_EQ(a[i]->cell(c), b[i]->cell(c)) << solver << " row " << i << " " << c;
    }
}

// Two outlier levels with noise: ransac-epnp fails now and then at 0.6 (3 of 15 problems when this was
// written), so the failure policy counts.
const char* kConfig = R"(seed = 11
samples = 15
solvers = ["epnp-all", "ransac-epnp"]
failure_policy = "POLICY"
[sweep]
variable = "outlier_ratio"
values = [0.1, 0.6]
noise_px = 3
)";

class ScoreFiles : public ::testing::Test {
 protected:
  // The problems and both solvers' estimates, made once for the suite (each CLI process costs about a
  // second); the tests only read them.
  static void SetUpTestSuite() {
    write_text(tmp("cfg.toml"), config("exclude"));
    setup_error_ = run_cli("generate --config " + tmp("cfg.toml") + " --out " + tmp("problems.csv")).out;
    if (!std::filesystem::exists(tmp("problems.csv"))) return;
    setup_error_.clear();
    for (const char* s : {"epnp-all", "ransac-epnp"}) {
      const testing::CliResult r = run_cli("solve --solver " + std::string(s) + " --in " +
                                           tmp("problems.csv") + " --out " + tmp(std::string(s) + ".csv"));
      if (r.rc != 0) setup_error_ += r.out;
    }
  }
  void SetUp() override { ASSERT_EQ(setup_error_, "") << "making the suite's files failed"; }
  static std::string setup_error_;
  static std::string config(const std::string& policy) {
    std::string c = kConfig;
    return c.replace(c.find("POLICY"), 6, policy);
  }
  // The estimates file of `solver` with line `n` (0: the header) replaced.
  static std::string edited(const std::string& solver, size_t n, const std::string& line) {
    std::istringstream in(file_contents(tmp(solver + ".csv")));
    std::string out, l;
    for (size_t i = 0; std::getline(in, l); ++i) out += (i == n ? line : l) + "\n";
    return out;
  }
  static testing::CliResult score(const std::string& estimates, const std::string& extra = "") {
    return run_cli("score --problems " + tmp("problems.csv") + " --estimates " + estimates + " --out " +
                   tmp("out.csv") + extra);
  }
};

std::string ScoreFiles::setup_error_;

TEST_F(ScoreFiles, SolveEstimatesReproduceTheSweepRows) {
  ASSERT_EQ(run_cli("sweep --quiet --config " + tmp("cfg.toml") + " --out " + tmp("sweep.csv")).rc, 0);
  for (const char* s : {"epnp-all", "ransac-epnp"}) {
    const testing::CliResult r = score(tmp(std::string(s) + ".csv"));
    ASSERT_EQ(r.rc, 0) << r.out;
    expect_rows_equal_but_timing(tmp("sweep.csv"), tmp("out.csv"), s);
  }
  // Several solvers in one file (the two files joined): a row per solver and level, in file order.
  std::string both = file_contents(tmp("epnp-all.csv"));
  const std::string second = file_contents(tmp("ransac-epnp.csv"));
  both += second.substr(second.find('\n') + 1);
  write_text(tmp("both.csv"), both);
  ASSERT_EQ(score(tmp("both.csv")).rc, 0);
  const SummaryTable t = read_summary_csv(tmp("out.csv"));
  ASSERT_EQ(t.rows.size(), 4u);
  EXPECT_EQ(t.rows[0].solver, "epnp-all");
  EXPECT_EQ(t.rows[1].outlier_ratio, 0.6);
  EXPECT_EQ(t.rows[2].solver, "ransac-epnp");
  expect_rows_equal_but_timing(tmp("sweep.csv"), tmp("out.csv"), "ransac-epnp");
}

// The files of two solvers concatenated, each with its header: `solve`'s 23 columns and a user's file of the
// 15 required ones (the reader said "expected 23 fields, got 15" at the second header), read as one.
TEST_F(ScoreFiles, ConcatenatedFilesWithTheirHeadersScoreAsOne) {
  ASSERT_EQ(run_cli("sweep --quiet --config " + tmp("cfg.toml") + " --out " + tmp("sweep.csv")).rc, 0);
  // ransac-epnp's file cut to problem, solver, success, r00..r22, t0..t2 (fields 0-2 and 5-16).
  std::istringstream in(file_contents(tmp("ransac-epnp.csv")));
  std::string short_file;
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> f;
    std::stringstream ls(line);
    for (std::string c; std::getline(ls, c, ',');) f.push_back(c);
    ASSERT_GE(f.size(), 17u) << line;
    std::string cut;
    for (size_t i = 0; i < 17; ++i)
      if (i < 3 || i >= 5) cut += (cut.empty() ? "" : ",") + f[i];
    short_file += cut + "\n";
  }
  ASSERT_EQ(short_file.substr(0, short_file.find('\n')),
            "problem,solver,success,r00,r01,r02,r10,r11,r12,r20,r21,r22,t0,t1,t2");
  for (const std::string& second : {file_contents(tmp("ransac-epnp.csv")), short_file}) {
    write_text(tmp("cat.csv"), file_contents(tmp("epnp-all.csv")) + second);
    const testing::CliResult r = score(tmp("cat.csv"));
    ASSERT_EQ(r.rc, 0) << r.out;
    const SummaryTable t = read_summary_csv(tmp("out.csv"));
    ASSERT_EQ(t.rows.size(), 4u);
    EXPECT_EQ(t.rows[0].solver, "epnp-all");
    EXPECT_EQ(t.rows[2].solver, "ransac-epnp");
    expect_rows_equal_but_timing(tmp("sweep.csv"), tmp("out.csv"), "epnp-all");
    // The short file has no invalid column: its invalid poses (4 at 60 % outliers) are not known.
    expect_rows_equal_but_timing(tmp("sweep.csv"), tmp("out.csv"), "ransac-epnp",
                                 second == short_file ? "invalid" : "");
  }
  // A row under the second header has that header's fields; a bad second header is named by its line.
  const size_t first_lines = 1 + 30;  // the header and 30 problems (15 per level)
  const std::string full = file_contents(tmp("ransac-epnp.csv"));
  write_text(tmp("cat.csv"), file_contents(tmp("epnp-all.csv")) +
                                 short_file.substr(0, short_file.find('\n') + 1) +
                                 full.substr(full.find('\n') + 1));
  expect_error(score(tmp("cat.csv")),
               tmp("cat.csv") + ":" + std::to_string(first_lines + 2) + ": expected 15 fields, got 23");
  write_text(tmp("cat.csv"), file_contents(tmp("epnp-all.csv")) + "problem,solver,success\n");
  expect_error(score(tmp("cat.csv")),
               tmp("cat.csv") + ":" + std::to_string(first_lines + 1) +
                   ": not a pnpbench estimates CSV: column 'r00' missing from the header");
}

TEST_F(ScoreFiles, FailurePolicyIsTheSweeps) {
  // ransac-epnp fails on some problems at 60 % outliers: both policies must match the sweep's.
  int failures = 0;
  for (const EstimateRecord& e : read_estimates_csv(tmp("ransac-epnp.csv")))
    failures += e.estimate.success ? 0 : 1;
  ASSERT_GT(failures, 0) << "the test needs failures to tell the policies apart";
  for (const char* policy : {"exclude", "fallback"}) {
    write_text(tmp("cfg_p.toml"), config(policy));
    ASSERT_EQ(run_cli("sweep --quiet --config " + tmp("cfg_p.toml") + " --out " + tmp("sweep_p.csv")).rc, 0);
    ASSERT_EQ(score(tmp("ransac-epnp.csv"), std::string(" --failure-policy ") + policy).rc, 0);
    expect_rows_equal_but_timing(tmp("sweep_p.csv"), tmp("out.csv"), "ransac-epnp");
    // Issue 38: the fallback pose puts keypoints behind the camera; every number is finite all the same
    // (but flipped, of planar targets only, and repeat_spread, of repeats only).
    if (std::string(policy) != "fallback") continue;
    for (const SummaryRow& row : read_summary_csv(tmp("out.csv")).rows)
      for (const std::string& c : summary_columns())
        if (summary_column_kind(c) == SummaryColumnKind::kNumber && c != "flipped" && c != "repeat_spread") {
          EXPECT_TRUE(std::isfinite(std::strtod(row.cell(c).c_str(), nullptr))) << c << " " << row.cell(c);
        }
  }
  expect_error(score(tmp("ransac-epnp.csv"), " --failure-policy drop"), "unknown failure_policy 'drop'");
}

TEST_F(ScoreFiles, EveryProblemOnceAndOnlyKnownProblems) {
  std::string text = file_contents(tmp("epnp-all.csv"));
  write_text(tmp("missing.csv"), text.substr(0, text.rfind('\n', text.size() - 2) + 1));  // last row dropped
  expect_error(score(tmp("missing.csv")), "solver 'epnp-all' has no estimate of problem 29 of");
  const std::string row =
      text.substr(text.find('\n') + 1, text.find('\n', text.find('\n') + 1) - text.find('\n'));
  write_text(tmp("twice.csv"), text + row);
  expect_error(score(tmp("twice.csv")),
               "a second estimate of problem 0 by solver 'epnp-all' (the first is on line 2)");
  write_text(tmp("unknown.csv"), edited("epnp-all", 1, "99" + row.substr(1, row.size() - 2)));
  expect_error(score(tmp("unknown.csv")), "unknown.csv:2: problem 99 is not in");
}

TEST_F(ScoreFiles, MalformedEstimatesNameFileAndLine) {
  const std::string good = edited("epnp-all", 99999, "");
  std::istringstream in(good);
  std::string header, row;
  std::getline(in, header);
  std::getline(in, row);
  auto with_field = [&](size_t i, const std::string& v) {
    std::vector<std::string> f;
    std::stringstream ls(row);
    for (std::string c; std::getline(ls, c, ',');) f.push_back(c);
    if (row.back() == ',') f.push_back("");
    f.at(i) = v;
    std::string out;
    for (size_t k = 0; k < f.size(); ++k) out += (k ? "," : "") + f[k];
    return out;
  };
  struct Case {
    std::string line, message;
  };
  // Fields: problem,solver,success,inliers,ms,r00..r22 (5..13),t0..t2
  // (14..16),err3d..trans_pct,invalid,message.
  const std::vector<Case> cases = {
      {with_field(0, "x1"), ":2: problem 'x1' is not an integer"},
      {with_field(0, "99999999999999999999"), ":2: problem 99999999999999999999 is out of range"},
      {with_field(2, "2"), ":2: success 2 is out of range (allowed: 0 to 1)"},
      {with_field(3, "4294967296"), ":2: inliers 4294967296 is out of range (allowed: -1 to 2147483647)"},
      {with_field(4, "-1"), ":2: ms -1 is out of range"},
      {with_field(5, "abc"), ":2: r00 'abc' is not a number"},
      {with_field(9, "nan"), ":2: r11 nan is out of range"},
      {with_field(16, "1e999"), ":2: t2 '1e999' is beyond the range of a double"},
      {with_field(17, "-0.5"), ":2: err3d -0.5 is out of range"},
      {with_field(1, ""), ":2: the solver name is empty"},
      {with_field(2, "0"), ":2: r00 is given for a failure (success 0): a failed estimate has no pose"},
      {row + ",extra", ":2: expected 23 fields, got 24"},
  };
  // Through the reader that `score` uses (a process per case cost a second each); the command's own
  // message is checked on one case.
  const auto read_error = [](const std::string& path) {
    try {
      read_estimates_csv(path);
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  const auto expect_read_error = [&](const std::string& path, const std::string& message) {
    const std::string e = read_error(path);
    EXPECT_NE(e.find(message), std::string::npos) << "expected '" << message << "', got: " << e;
  };
  for (const Case& c : cases) {
    write_text(tmp("bad.csv"), header + "\n" + c.line + "\n");
    expect_read_error(tmp("bad.csv"), tmp("bad.csv") + c.message);
  }
  write_text(tmp("bad.csv"), header + "\n" + cases.front().line + "\n");
  expect_error(score(tmp("bad.csv")), tmp("bad.csv") + cases.front().message);
  write_text(tmp("bad.csv"), "problem,solver,success,r00\n");
  expect_read_error(tmp("bad.csv"), ":1: not a pnpbench estimates CSV: column 'r01' missing from the header");
  write_text(tmp("bad.csv"), header + ",colour\n");
  expect_read_error(
      tmp("bad.csv"),
      ":1: unknown column 'colour' in the header (an estimates CSV has problem, solver, success, inliers, "
      "ms, r00, r01, r02, r10, r11, r12, r20, r21, r22, t0, t1, t2, err3d, err2d_px, rot_deg, trans_pct, "
      "invalid, message)");
  write_text(tmp("bad.csv"), "problem,problem\n");
  expect_read_error(tmp("bad.csv"), ":1: column 'problem' appears twice in the header");
  write_text(tmp("bad.csv"), "# nothing\n");
  expect_read_error(tmp("bad.csv"), "bad.csv: empty file: expected an estimates CSV header");
  write_text(tmp("bad.csv"), header + "\n");
  expect_read_error(tmp("bad.csv"), "bad.csv: no estimates in the file");
  expect_error(score(tmp("nowhere.csv")), "File does not exist");
}

TEST(Score, EstimatesRoundTripExactlyAndOptionalColumnsMayBeLeftOut) {
  ProblemRecord r;
  r.problem.keypoints_obj.assign(4, Eigen::Vector3d::Zero());
  std::vector<ProblemRecord> problems(2, r);
  problems[1].id = 7;
  std::vector<Estimate> est(2);
  est[0].success = true;
  est[0].R = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  est[0].t = Eigen::Vector3d(0.1, -1.0 / 3, 5.0);
  est[0].inliers = 1234;
  est[0].ms = 1.0 / 7;
  est[1].message = "no consensus";
  problems[0].problem.has_ground_truth = problems[1].problem.has_ground_truth = false;
  write_estimates_csv(problems, "mine", est, tmp("rt.csv"));
  const std::vector<EstimateRecord> back = read_estimates_csv(tmp("rt.csv"));
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back[0].problem, 0);
  EXPECT_EQ(back[1].problem, 7);
  EXPECT_EQ(back[0].solver, "mine");
  EXPECT_TRUE(back[0].estimate.success);
  EXPECT_EQ(back[0].estimate.R, est[0].R);  // bit for bit: the writer's %.17g
  EXPECT_EQ(back[0].estimate.t, est[0].t);
  EXPECT_EQ(back[0].estimate.inliers, 1234);
  EXPECT_EQ(back[0].estimate.ms, est[0].ms);
  EXPECT_FALSE(back[1].estimate.success);
  EXPECT_EQ(back[1].estimate.message, "no consensus");
  EXPECT_EQ(back[1].line, 3);
  // A user's file: the required columns only, in another order.
  write_text(tmp("mine.csv"),
             "solver,problem,success,t0,t1,t2,r00,r01,r02,r10,r11,r12,r20,r21,r22\nmy-net,3,1,0,0,5,1,0,0,0,"
             "1,0,0,0,1\n");
  const std::vector<EstimateRecord> mine = read_estimates_csv(tmp("mine.csv"));
  ASSERT_EQ(mine.size(), 1u);
  EXPECT_EQ(mine[0].estimate.t, Eigen::Vector3d(0, 0, 5));
  EXPECT_EQ(mine[0].estimate.R, Eigen::Matrix3d::Identity());
  EXPECT_EQ(mine[0].estimate.inliers, -1);
  EXPECT_TRUE(std::isnan(mine[0].estimate.ms));  // no timing given: ms_per_solve is nan
}

// Problems with ground truth and level records as the test wants them, from the generator's protocol.
std::vector<ProblemRecord> level_problems(const std::vector<int>& levels) {
  std::vector<ProblemRecord> out;
  for (size_t i = 0; i < levels.size(); ++i) {
    ProblemRecord r;
    r.id = static_cast<long long>(i);
    GeneratorOptions g;
    g.noise_px = levels[i] >= 0 ? levels[i] : 1;
    r.problem = generate_problem(g, 3, 0, i);
    r.level = levels[i];
    r.noise_px = g.noise_px;
    out.push_back(r);
  }
  return out;
}

TEST(Score, RowsFollowTheLevelRecords) {
  const std::vector<ProblemRecord> problems = level_problems({2, 0, 2, -1, 0});
  std::vector<const ProblemRecord*> ptrs;
  for (const ProblemRecord& r : problems) ptrs.push_back(&r);
  SolverEstimates s{"truth", {}};
  for (const ProblemRecord& r : problems) {
    Estimate e;
    e.success = true;
    e.R = r.problem.cam_from_obj.R;
    e.t = r.problem.cam_from_obj.t;
    s.estimates.push_back(e);
  }
  s.estimates[4].success = false;  // problem 4 (level 0) failed
  auto label = [](size_t i) { return "problem " + std::to_string(i); };
  const std::vector<SummaryRow> rows =
      score_rows(ptrs, {s}, FailurePolicy::kExclude, ScoreGroups::kByLevel, label);
  ASSERT_EQ(rows.size(), 3u);  // level 0, level 2, then the problem without a level record
  EXPECT_EQ(rows[0].noise_px, 0);
  EXPECT_EQ(rows[0].samples, 2);
  EXPECT_EQ(rows[0].failures, 1);
  EXPECT_EQ(rows[0].add_01d, 0.5);   // the failure is a miss
  EXPECT_EQ(rows[0].err3d_mean, 0);  // the exact pose, the failure excluded
  // The problems are the paper scene's, and say so: their surface is the sphere's.
  EXPECT_EQ(rows[0].add_surf_01d, 0.5);
  EXPECT_EQ(rows[0].adds_surf_01d, 0.5);
  EXPECT_EQ(rows[0].gross, 0);
  // A problem of no named scene, or of other keypoints than its named scene's, has no known surface.
  for (int edit = 0; edit < 2; ++edit) {
    std::vector<ProblemRecord> other = problems;
    for (ProblemRecord& r : other) {
      if (edit == 0) r.problem.scene.clear();
      if (edit == 1) r.problem.keypoints_obj[0] *= 0.5;
    }
    std::vector<const ProblemRecord*> other_ptrs;
    for (const ProblemRecord& r : other) other_ptrs.push_back(&r);
    for (const SummaryRow& row :
         score_rows(other_ptrs, {s}, FailurePolicy::kExclude, ScoreGroups::kByLevel, label)) {
      EXPECT_TRUE(std::isnan(row.add_surf_01d)) << edit;
      EXPECT_TRUE(std::isnan(row.adds_surf_auc)) << edit;
    }
  }
  EXPECT_EQ(rows[1].noise_px, 2);
  EXPECT_EQ(rows[1].samples, 2);
  EXPECT_TRUE(std::isnan(rows[2].noise_px));
  EXPECT_EQ(rows[2].samples, 1);
  // Level records that name no sweep: preset and swept are left empty (readers infer swept), seed 0.
  EXPECT_EQ(rows[0].preset, "");
  EXPECT_EQ(rows[0].swept, "");
  EXPECT_EQ(rows[0].seed, 0u);
  // One row over everything: the levels differ, so the row's level is unknown.
  const std::vector<SummaryRow> all =
      score_rows(ptrs, {s}, FailurePolicy::kFallback, ScoreGroups::kAll, label);
  ASSERT_EQ(all.size(), 1u);
  EXPECT_EQ(all[0].samples, 5);
  EXPECT_TRUE(std::isnan(all[0].noise_px));
  EXPECT_GT(all[0].err3d_mean, 0);  // the fallback pose is scored

  std::vector<ProblemRecord> bad = problems;
  bad[2].noise_px = 3;  // level 2 said noise 2 before
  std::vector<const ProblemRecord*> bad_ptrs;
  for (const ProblemRecord& r : bad) bad_ptrs.push_back(&r);
  auto score_error = [&] {
    return testing::error_of<std::invalid_argument>(
        [&] { score_rows(bad_ptrs, {s}, FailurePolicy::kExclude, ScoreGroups::kByLevel, label); });
  };
  EXPECT_NE(score_error().find("problem 2: level 2 is (noise_px 3"), std::string::npos) << score_error();
  bad = problems;
  bad[1].problem.has_ground_truth = false;
  EXPECT_NE(score_error().find("problem 1 has no ground-truth pose"), std::string::npos) << score_error();
}

TEST(Score, LevelRecordsNameTheirSweepOrNothing) {
  const std::string head = "camera,0,800,800,320,240,640,480,point,2\n";
  const std::string rest =
      "keypoint,0,0,1,1,1\nkeypoint,0,1,-1,1,1\nkeypoint,0,2,1,-1,1\nkeypoint,0,3,1,1,-1\n"
      "corr,0,0,1,1,0,0,\ncorr,0,1,2,1,0,0,\ncorr,0,2,1,2,0,0,\ncorr,0,3,2,2,0,0,\n";
  auto level = [&](const std::string& record) {
    write_text(tmp("lv.csv"), head + record + "\n" + rest);
    return run_cli("solve --solver epnp-all --in " + tmp("lv.csv") + " --out " + tmp("lv_e.csv"));
  };
  EXPECT_EQ(level("level,0,1,2,0.5").rc, 0);  // files from before the sweep fields
  EXPECT_EQ(read_problems_csv(tmp("lv.csv"))[0].preset, "");
  EXPECT_EQ(level("level,0,1,2,0.5,reference,outlier_ratio,18446744073709551615").rc, 0);
  const ProblemRecord r = read_problems_csv(tmp("lv.csv"))[0];
  EXPECT_EQ(r.preset, "reference");
  EXPECT_EQ(r.swept, "outlier_ratio");
  EXPECT_EQ(r.seed, 18446744073709551615ull);
  expect_error(level("level,0,1,2,0.5,paper,noise_px"), "lv.csv:2: 'level' record needs 5 fields");
  expect_error(level("level,0,1,2,0.5,cube!,noise_px,1"),
               "lv.csv:2: scene name 'cube!' must be 1 to 64 letters, digits, '_', '-' or '.'");
  // A scene of a config's own, by its name.
  EXPECT_EQ(level("level,0,1,2,0.5,box12,noise_px,1").rc, 0);
  EXPECT_EQ(read_problems_csv(tmp("lv.csv"))[0].preset, "box12");
  expect_error(level("level,0,1,2,0.5,paper,sigma,1"),
               "lv.csv:2: swept must be 'noise_px' or 'outlier_ratio'");
  expect_error(level("level,0,1,2,0.5,paper,noise_px,-1"), "lv.csv:2: seed '-1' is not an unsigned integer");
}

}  // namespace
}  // namespace pnpbench

namespace pnpbench {
namespace {

// Issue 24: the planar scene's problems files name their scene (each problem read back knows it), and
// `score` judges flipped estimates from the problems alone, as the sweep does.
TEST(Score, PlanarProblemsFilesKeepTheirSceneAndScoreFlippedAsTheSweep) {
  write_text(tmp("planar.toml"), R"(seed = 5
samples = 30
preset = "planar"
cluster_size = 40
solvers = ["ransac-p3p"]
[sweep]
variable = "noise_px"
values = [1, 20]
outlier_ratio = 0.1
)");
  ASSERT_EQ(run_cli("generate --config " + tmp("planar.toml") + " --out " + tmp("planar_p.csv")).rc, 0);
  const std::vector<ProblemRecord> records = read_problems_csv(tmp("planar_p.csv"));
  ASSERT_EQ(records.size(), 60u);
  for (const ProblemRecord& r : records) EXPECT_EQ(r.problem.scene, "planar");
  const testing::CliResult solved =
      run_cli("solve --solver ransac-p3p --in " + tmp("planar_p.csv") + " --out " + tmp("planar_e.csv"));
  ASSERT_EQ(solved.rc, 0) << solved.out;
  ASSERT_EQ(run_cli("score --problems " + tmp("planar_p.csv") + " --estimates " + tmp("planar_e.csv") +
                    " --out " + tmp("planar_s.csv"))
                .rc,
            0);
  ASSERT_EQ(run_cli("sweep --quiet --config " + tmp("planar.toml") + " --out " + tmp("planar_w.csv")).rc, 0);
  expect_rows_equal_but_timing(tmp("planar_w.csv"), tmp("planar_s.csv"), "ransac-p3p");
  const SummaryTable t = read_summary_csv(tmp("planar_s.csv"));
  ASSERT_EQ(t.rows.size(), 2u);
  // ransac-p3p's 4-point samples of a 4-keypoint target repeat a keypoint 9 times in 10: it goes wrong often,
  // far from the mirror pose as from the truth (0 flipped and 73 % gross at 1 px, 0 and 87 % at 20 px when
  // this was written). Judged all the same: flipped is a number, not the nan of a solid.
  for (const SummaryRow& row : t.rows) {
    EXPECT_GE(row.flipped, 0.0);
    EXPECT_LE(row.flipped + row.gross, 1.0);
    EXPECT_GT(row.gross, 0.5);
  }
}

}  // namespace
}  // namespace pnpbench
