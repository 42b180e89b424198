// The command line as a user meets it: every bad input gets one clear line and a non-zero exit.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "experiments/register_all.h"
#include "tests/run_cli.h"
#include "tests/temp_path.h"

namespace {

using Result = pnpbench::testing::CliResult;
Result run(const std::string& args) { return pnpbench::testing::run_cli(args); }

std::string tmp(const std::string& name) { return pnpbench::testing::temp_path("cli_" + name); }

void write(const std::string& path, const std::string& text) { pnpbench::testing::write_text(path, text); }

std::string read(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

const char* kConfig = R"(seed = 5
samples = 12
solvers = ["ransac-epnp", "ransac-p3p"]
[sweep]
variable = "outlier_ratio"
values = [0.0, 0.3]
noise_px = 2
)";

void expect_error(const Result& r, const std::string& needle) {
  EXPECT_NE(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find(needle), std::string::npos) << "expected '" << needle << "' in: " << r.out;
  EXPECT_EQ(r.out.find("terminate called"), std::string::npos) << r.out;
}

// The learned solvers and the train commands exist only in a build with LibTorch (`list` says when not).
bool built_with_torch() { return run("list").out.find("not in this build") == std::string::npos; }

TEST(Cli, ListsEverySolverWithADescription) {
  const Result r = run("list");
  EXPECT_EQ(r.rc, 0);
  for (const char* name : {"ransac-epnp", "ransac-p3p", "epnp-all"})
    EXPECT_NE(r.out.find(name), std::string::npos);
  EXPECT_NE(r.out.find("solvePnPRansac"), std::string::npos);
  // Without LibTorch the learned solvers are not registered, and `list` says so.
  if (pnpbench::learned_solvers_built()) {
    EXPECT_NE(r.out.find("net-grouped\n"), std::string::npos) << r.out;
  } else {
    EXPECT_NE(r.out.find("-DPNPBENCH_WITH_TORCH=OFF"), std::string::npos) << r.out;
  }
}

TEST(Cli, MissingConfigKeyIsNamed) {
  std::string text = kConfig;
  text.replace(text.find("seed = 5"), 8, "");
  write(tmp("noseed.toml"), text);
  expect_error(run("sweep --config " + tmp("noseed.toml") + " --out " + tmp("x.csv")), "missing key 'seed'");
}

TEST(Cli, UnknownSolverIsNamed) {
  std::string text = kConfig;
  text.replace(text.find("\"ransac-p3p\""), 12, "\"ransac-p4p\"");
  write(tmp("badsolver.toml"), text);
  expect_error(run("sweep --config " + tmp("badsolver.toml") + " --out " + tmp("x.csv")),
               "unknown solver 'ransac-p4p'");
  write(tmp("one.csv"), "camera,0,800,800,320,240,640,480,point,2\n");
  expect_error(run("solve --solver nope --in " + tmp("one.csv") + " --out " + tmp("e.csv")),
               "unknown solver 'nope'");
}

TEST(Cli, WrongFlagsAreRejected) {
  write(tmp("ok.toml"), kConfig);
  expect_error(run("sweep --config " + tmp("ok.toml") + " --frobnicate"), "frobnicate");
  expect_error(run("sweep --config " + tmp("ok.toml") + " --shard 4/3"), "--shard must be K/N");
  expect_error(run("sweep --config " + tmp("ok.toml") + " --samples -3"), "samples");
  expect_error(run("sweep --config /no/such/file.toml"), "/no/such/file.toml");
  expect_error(run("solve --solver ransac-epnp --option iterations=lots --in " + tmp("ok.toml") + " --out " +
                   tmp("e.csv")),
               "iterations");
}

// Issue 12: --threads 100000 crashed `sweep` and `solve` (20000 hung once); above 256 it is an error that
// says the range, for every subcommand that takes the flag.
TEST(Cli, ThreadCountsBeyondTheLimitAreRejected) {
  write(tmp("ok.toml"), kConfig);
  std::vector<std::string> cmds = {"sweep --config " + tmp("ok.toml"),
                                   "solve --solver ransac-epnp --in " + tmp("ok.toml"),
                                   "reproduce --quick --out-dir " + tmp("never")};
  if (built_with_torch()) {
    cmds.push_back("train --config " + tmp("ok.toml"));
    cmds.push_back("bench-nets");
  }
  for (const std::string& cmd : cmds)
    for (const char* threads : {"100000", "20000", "257"})
      expect_error(run(cmd + " --threads " + threads),
                   "--threads: Value " + std::string(threads) + " not in range " +
                       (cmd.rfind("train", 0) == 0 || cmd == "bench-nets" ? "1" : "0") + " to 256");
}

// Issue 12: a NaN tolerance exited 1, the code for "a regression"; an empty weights path said
// "error: : cannot open network file".
TEST(Cli, BadToleranceAndEmptyWeightsPathAreClearErrors) {
  const std::string base = std::string(PNPBENCH_SOURCE_DIR) + "/tests/data/quick_baseline.csv";
  const Result nan = run("compare " + base + " " + base + " --tolerance nan");
  EXPECT_EQ(nan.rc, 2) << nan.out;
  EXPECT_NE(nan.out.find("--tolerance must be a finite number >= 0, got nan"), std::string::npos) << nan.out;
  if (built_with_torch()) {
    write(tmp("one.toml"), kConfig);
    const Result gen = run("generate --config " + tmp("one.toml") + " --samples 1 --out " + tmp("one.csv"));
    ASSERT_EQ(gen.rc, 0) << gen.out;
    expect_error(run("solve --solver net-grouped --option weights= --in " + tmp("one.csv") + " --out " +
                     tmp("one_est.csv")),
                 "network file: the path is empty");
  }
}

class ProblemFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    write(tmp("gen.toml"), kConfig);
    const Result r =
        run("generate --config " + tmp("gen.toml") + " --samples 3 --out " + tmp("problems.csv"));
    ASSERT_EQ(r.rc, 0) << r.out;
    problems_ = read(tmp("problems.csv"));
  }
  // The problems file with line `n` (0-based, counting every line) changed by `edit`.
  std::string edited(const std::string& marker, const std::string& replacement) {
    std::string s = problems_;
    const size_t at = s.find(marker);
    EXPECT_NE(at, std::string::npos);
    const size_t end = s.find('\n', at);
    return s.replace(at, end - at, replacement);
  }
  std::string problems_;
};

TEST_F(ProblemFiles, RoundTripThroughSolveRecoversNoiselessPoses) {
  const Result r = run("solve --solver ransac-epnp --in " + tmp("problems.csv") + " --out " + tmp("est.csv"));
  ASSERT_EQ(r.rc, 0) << r.out;
  std::istringstream in(read(tmp("est.csv")));
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line.rfind("problem,solver,success,inliers,ms,r00", 0), 0u);
  int rows = 0;
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream ls(line);
    for (std::string c; std::getline(ls, c, ',');) f.push_back(c);
    ASSERT_GE(f.size(), 21u) << line;
    EXPECT_EQ(f[2], "1");
    // Level 0 holds no outliers, but sigma is 2 px: errors are small, not zero.
    if (rows < 3) {
      EXPECT_LT(std::stod(f[17]), 0.02) << line;
    }
    ++rows;
  }
  EXPECT_EQ(rows, 6);  // 2 levels x 3 samples
}

TEST_F(ProblemFiles, MalformedFileNamesTheLine) {
  write(tmp("bad.csv"), edited("corr,0,0,", "corr,0,0,12,abc,1,1,0"));
  expect_error(run("solve --solver ransac-epnp --in " + tmp("bad.csv") + " --out " + tmp("e.csv")),
               "'abc' is not a number");
  const Result r = run("solve --solver ransac-epnp --in " + tmp("bad.csv") + " --out " + tmp("e.csv"));
  EXPECT_NE(r.out.find(tmp("bad.csv") + ":"), std::string::npos) << "names file and line: " << r.out;
  write(tmp("short.csv"), edited("corr,0,0,", "corr,0,0,12"));
  expect_error(run("solve --solver ransac-epnp --in " + tmp("short.csv") + " --out " + tmp("e.csv")),
               "needs 8 fields");
  write(tmp("kind.csv"), edited("corr,0,0,", "cor,0,0,1,1,1,1,0"));
  expect_error(run("solve --solver ransac-epnp --in " + tmp("kind.csv") + " --out " + tmp("e.csv")),
               "unknown record 'cor'");
  write(tmp("empty.csv"), "# nothing\n");
  expect_error(run("solve --solver ransac-epnp --in " + tmp("empty.csv") + " --out " + tmp("e.csv")),
               "no problems");
}

TEST_F(ProblemFiles, NanInACorrespondenceIsNamed) {
  write(tmp("nan.csv"), edited("corr,1,2,", "corr,1,2,100,100,nan,3,0"));
  expect_error(run("solve --solver ransac-p3p --in " + tmp("nan.csv") + " --out " + tmp("e.csv")),
               "problem 1: correspondence");
  const Result r = run("solve --solver ransac-p3p --in " + tmp("nan.csv") + " --out " + tmp("e.csv"));
  EXPECT_NE(r.out.find("NaN"), std::string::npos) << r.out;
}

TEST_F(ProblemFiles, FewerThanFourKeypointsIsNamed) {
  // Keep keypoints 0..2 of problem 0 and their correspondences only.
  std::istringstream in(problems_);
  std::string out, line;
  while (std::getline(in, line)) {
    if (line.rfind("keypoint,0,", 0) == 0 || line.rfind("corr,0,", 0) == 0) {
      const int k = std::stoi(line.substr(line.find(',', line.find(',') + 1) + 1));
      if (k >= 3) continue;
    }
    out += line + "\n";
  }
  write(tmp("three.csv"), out);
  expect_error(run("solve --solver ransac-epnp --in " + tmp("three.csv") + " --out " + tmp("e.csv")),
               "at least 4 keypoints");
}

std::string without_timing(const std::string& csv) {
  std::istringstream in(csv);
  std::string out, line;
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream ls(line);
    for (std::string c; std::getline(ls, c, ',');) f.push_back(c);
    for (size_t i = 0; i < f.size(); ++i)
      if (i != 18) out += f[i] + ",";  // column 18 is ms_per_solve
    out += "\n";
  }
  return out;
}

TEST(Cli, SweepIsIdenticalAcrossThreadsAndShards) {
  write(tmp("det.toml"), kConfig);
  const std::string cfg = "sweep --quiet --config " + tmp("det.toml");
  ASSERT_EQ(run(cfg + " --threads 1 --out " + tmp("t1.csv")).rc, 0);
  ASSERT_EQ(run(cfg + " --threads 2 --out " + tmp("t2.csv")).rc, 0);
  std::string parts;
  for (int k = 1; k <= 3; ++k) {
    const std::string part = tmp("p" + std::to_string(k) + ".csv");
    ASSERT_EQ(run(cfg + " --shard " + std::to_string(k) + "/3 --out " + part).rc, 0);
    parts += " " + part;
  }
  const Result m = run("merge --out " + tmp("merged.csv") + parts);
  ASSERT_EQ(m.rc, 0) << m.out;
  const std::string t1 = read(tmp("t1.csv"));
  EXPECT_EQ(
      t1.rfind("solver,corr_type,preset,noise_px,outlier_ratio,samples,failures,failure_rate,err3d_mean", 0),
      0u);
  EXPECT_EQ(without_timing(t1), without_timing(read(tmp("t2.csv"))));
  EXPECT_EQ(without_timing(t1), without_timing(read(tmp("merged.csv"))));
  expect_error(run("merge --out " + tmp("m2.csv") + " " + tmp("p1.csv") + " " + tmp("p2.csv")),
               "missing shard(s) 3");
  expect_error(run("merge --out " + tmp("m3.csv") + " " + tmp("t1.csv")), "not a pnpbench sweep part file");
}

}  // namespace
