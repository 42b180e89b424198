// The command line as a user meets it: every bad input gets one clear line and a non-zero exit.
#include <gtest/gtest.h>

#include <sys/stat.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "experiments/problem_io.h"
#include "experiments/register_all.h"
#include "tests/run_cli.h"
#include "tests/temp_path.h"

namespace {

using Result = pnpbench::testing::CliResult;
Result run(const std::string& args, const std::string& shell_prefix = "") {
  return pnpbench::testing::run_cli(args, shell_prefix);
}

std::string tmp(const std::string& name) { return pnpbench::testing::temp_path("cli_" + name); }

void write(const std::string& path, const std::string& text) { pnpbench::testing::write_text(path, text); }

using pnpbench::testing::file_contents;

const char* kConfig = R"(seed = 5
samples = 12
solvers = ["ransac-epnp", "ransac-p3p"]
[sweep]
variable = "outlier_ratio"
values = [0.0, 0.3]
noise_px = 2
)";

// `base` (kConfig unless given) with its line that starts with `key` replaced by `replacement` (one or more
// lines).
std::string config_with(const std::string& key, const std::string& replacement,
                        const std::string& base = kConfig) {
  std::string text = base;
  const size_t at = text.find(key);
  return text.replace(at, text.find('\n', at) - at, replacement);
}

using pnpbench::testing::expect_error;

// A 4 GiB cap on the address space for a command that must not need more; AddressSanitizer reserves terabytes
// of shadow memory up front, so its build (scripts/sanitize.sh) runs the command uncapped, its output checked
// all the same.
#if defined(__SANITIZE_ADDRESS__)
constexpr const char* kAddressSpaceCap4G = "";
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
constexpr const char* kAddressSpaceCap4G = "";
#else
constexpr const char* kAddressSpaceCap4G = "ulimit -v 4194304;";
#endif
#else
constexpr const char* kAddressSpaceCap4G = "ulimit -v 4194304;";
#endif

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
  expect_error(run("sweep --config " + tmp("ok.toml") + " --frobnicate"),
               "The following argument was not expected: --frobnicate");
  expect_error(run("sweep --config " + tmp("ok.toml") + " --shard 4/3"), "--shard must be K/N");
  expect_error(run("sweep --config " + tmp("ok.toml") + " --samples -3"),
               "--samples: value -3 is out of range (allowed: 1 to 10000000)");
  expect_error(run("sweep --config /no/such/file.toml"), "--config: File does not exist: /no/such/file.toml");
  expect_error(run("solve --solver ransac-epnp --option iterations=lots --in " + tmp("ok.toml") + " --out " +
                   tmp("e.csv")),
               "solver 'ransac-epnp': solver option 'iterations' 'lots' is not an integer");
}

// Every usage error, CLI11's own included, is one line "pnpbench: error: ..." and exit 2 (CLI11 alone printed
// two lines and exited 105, 106, 109 or 114); --help still prints its text and exits 0.
TEST(Cli, UsageErrorsAreOneLineAndExit2) {
  write(tmp("ok.toml"), kConfig);
  const std::string ok = tmp("ok.toml");
  const std::string subcommands =
      "(one of list, solve, score, sweep, merge, join, generate, reproduce, compare" +
      std::string(built_with_torch() ? ", train, bench-nets)" : ")");
  struct Case {
    std::string args, message;
  };
  const std::vector<Case> cases = {
      {"", "a subcommand is required " + subcommands},
      {"frobnicate", "unknown subcommand 'frobnicate' " + subcommands},
      {"--frobnicate", "unknown option '--frobnicate' before the subcommand " + subcommands},
      {"--frobnicate list", "The following argument was not expected: --frobnicate"},
      {"sweep --config " + ok + " --frobnicate", "The following argument was not expected: --frobnicate"},
      {"list extra", "The following argument was not expected: extra"},
      {"solve --solver ransac-epnp --in " + ok, "--out is required"},
      {"sweep --config " + ok + " --threads abc", "--threads: Value abc not in range 0 to 256"},
      {"sweep --config " + ok + " --samples -3",
       "--samples: value -3 is out of range (allowed: 1 to 10000000)"},
      {"sweep --config /no/such/file.toml", "--config: File does not exist: /no/such/file.toml"},
      {"sweep --config " + ok + " --config " + ok + " --out " + tmp("x.csv"),
       "--config given 2 times; it takes one value"},
      {"score --problems " + ok + " --estimates " + ok + " --estimates " + ok + " --out " + tmp("x.csv"),
       "--estimates given 2 times; it takes one value"},
      // Issue 38: every single-valued option and flag, not some; an empty value is no default.
      {"sweep --config " + ok + " --threads 1 --threads 2 --out " + tmp("x.csv"),
       "--threads given 2 times; it takes one value"},
      {"sweep --config " + ok + " --quiet --quiet --out " + tmp("x.csv"),
       "--quiet given 2 times; it takes one value"},
      {"sweep --config " + ok + " --seed 1 --seed 1 --out " + tmp("x.csv"),
       "--seed given 2 times; it takes one value"},
      {"sweep --config " + ok + " --out ''", "--out: an empty value ('') is not one"},
      {"sweep --config " + ok + " --shard '' --out " + tmp("x.csv"),
       "--shard: an empty value ('') is not one"},
      {"reproduce --out-dir ''", "--out-dir: an empty value ('') is not one"},
      {"merge --out " + tmp("x.csv") + " --errors '' " + ok, "--errors: an empty value ('') is not one"},
  };
  for (const Case& c : cases) {
    const Result r = run(c.args);
    EXPECT_EQ(r.rc, 2) << c.args << ": " << r.out;
    EXPECT_EQ(r.out, "pnpbench: error: " + c.message + "\n") << c.args;
  }
  for (const char* help : {"--help", "score --help"}) {
    const Result r = run(help);
    EXPECT_EQ(r.rc, 0) << r.out;
    EXPECT_NE(r.out.find("Usage:"), std::string::npos) << r.out;
  }
  // A file that cannot be read is a runtime error: one line, exit 1 as before.
  const Result bad = run("score --problems " + ok + " --estimates " + ok + " --out " + tmp("x.csv"));
  EXPECT_EQ(bad.rc, 1) << bad.out;
  EXPECT_EQ(bad.out, "pnpbench: error: " + ok +
                         ":1: unknown record 'seed = 5' (expected camera, pose, keypoint, "
                         "corr, level or end)\n");
}

// `pnpbench --version`: one line with the version and the commit of the build, exit 0, before any subcommand
// or beside one (a result's provenance can then name the binary that wrote it).
TEST(Cli, VersionNamesTheCommit) {
  const std::regex line(R"(pnpbench [0-9]+\.[0-9]+ \(commit ([0-9a-f]{7,}(-dirty)?|unknown)\)\n)");
  for (const char* args : {"--version", "--version sweep"}) {
    const Result r = run(args);
    EXPECT_EQ(r.rc, 0) << args << ": " << r.out;
    EXPECT_TRUE(std::regex_match(r.out, line)) << args << ": " << r.out;
  }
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
    problems_ = file_contents(tmp("problems.csv"));
  }
  // The problems file with line `n` (0-based, counting every line) changed by `edit`.
  std::string edited(const std::string& marker, const std::string& replacement) {
    std::string s = problems_;
    const size_t at = s.find(marker);
    EXPECT_NE(at, std::string::npos);
    const size_t end = s.find('\n', at);
    return s.replace(at, end - at, replacement);
  }
  // `solve` on the problems file edited so, saved as `name`.
  Result solve_edited(const std::string& name, const std::string& marker, const std::string& replacement) {
    write(tmp(name), edited(marker, replacement));
    return run("solve --solver ransac-epnp --in " + tmp(name) + " --out " + tmp("e.csv"));
  }
  std::string problems_;
};

TEST_F(ProblemFiles, RoundTripThroughSolveRecoversNoiselessPoses) {
  const Result r = run("solve --solver ransac-epnp --in " + tmp("problems.csv") + " --out " + tmp("est.csv"));
  ASSERT_EQ(r.rc, 0) << r.out;
  std::istringstream in(file_contents(tmp("est.csv")));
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

// Issue 28: `compare` rejected pnpbench's own output of a problems file without level records (its rows'
// levels are nan). Scored with and without them, each summary compares against itself with exit 0, and the
// two against each other report the missing levels as rows, not as an unreadable file.
TEST_F(ProblemFiles, CompareReadsTheScoresOfProblemsWithAndWithoutLevelRecords) {
  std::string bare;
  std::istringstream in(problems_);
  for (std::string line; std::getline(in, line);)
    if (line.rfind("level,", 0) != 0) bare += line + "\n";
  write(tmp("bare.csv"), bare);
  const std::string est = tmp("levels_est.csv");
  ASSERT_EQ(run("solve --solver ransac-epnp --in " + tmp("problems.csv") + " --out " + est).rc, 0);
  for (const std::string name : {"problems", "bare"}) {
    const Result r = run("score --problems " + tmp(name + ".csv") + " --estimates " + est + " --out " +
                         tmp(name + "_summary.csv"));
    ASSERT_EQ(r.rc, 0) << r.out;
    const Result self = run("compare " + tmp(name + "_summary.csv") + " " + tmp(name + "_summary.csv"));
    EXPECT_EQ(self.rc, 0) << name << ": " << self.out;
    EXPECT_NE(self.out.find("no regression"), std::string::npos) << self.out;
  }
  EXPECT_NE(file_contents(tmp("bare_summary.csv")).find("ransac-epnp,point,,nan,nan,6,"), std::string::npos);
  const Result across = run("compare " + tmp("problems_summary.csv") + " " + tmp("bare_summary.csv"));
  EXPECT_EQ(across.rc, 1) << across.out;
  EXPECT_NE(across.out.find("missing from the new CSV"), std::string::npos) << across.out;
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

// Issue 28: a problems file is read for its meaning too: one pose and one level record per problem, levels in
// range, a ground truth that is a rotation with the object in front of the camera, and an end record, so that
// a file cut short (even between two problems' lines) is an error; a file of before end records still reads.
TEST_F(ProblemFiles, RecordsAreCheckedForMeaningAndACutFileIsAnError) {
  ASSERT_NE(problems_.find("\nend,6\n"), std::string::npos) << "the end record counts the problems";
  // The reader's message on the file edited so (the reader the CLI's solve, score and sweep go through; a
  // process per case would cost a second each).
  const auto read_error = [&](const std::string& name, const std::string& text) {
    write(tmp(name), text);
    try {
      pnpbench::read_problems_csv(tmp(name));
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const auto edited_error = [&](const std::string& name, const std::string& marker, const std::string& r) {
    return read_error(name, edited(marker, r));
  };
  const auto expect_has = [](const std::string& message, const std::string& needle) {
    EXPECT_NE(message.find(needle), std::string::npos) << "expected '" << needle << "' in: " << message;
  };
  const size_t pose_at = problems_.find("\npose,1,") + 1;
  const std::string pose_line = problems_.substr(pose_at, problems_.find('\n', pose_at) - pose_at);
  const size_t level_at = problems_.find("\nlevel,1,") + 1;
  const std::string level_line = problems_.substr(level_at, problems_.find('\n', level_at) - level_at);
  expect_has(edited_error("pose2.csv", pose_line, pose_line + "\n" + pose_line),
             "a second pose record for problem 1");
  expect_has(edited_error("level2.csv", level_line, level_line + "\n" + level_line),
             "a second level record for problem 1");
  expect_has(edited_error("nanlevel.csv", "level,1,0,2,", "level,1,0,nan,"), "noise_px nan is out of range");
  expect_has(edited_error("neglevel.csv", "level,1,0,2,", "level,1,0,-2,"), "noise_px -2 is out of range");
  expect_has(edited_error("ratio.csv", "level,1,0,2,0,", "level,1,0,2,1.5,"), "outlier_ratio");
  // R scaled by 2: not a rotation; t negated: the object behind the camera.
  std::vector<std::string> f;
  {
    std::stringstream ss(pose_line);
    for (std::string cell; std::getline(ss, cell, ',');) f.push_back(cell);
  }
  auto pose_with = [&](const std::function<std::string(int, const std::string&)>& cell) {
    std::string line = "pose,1";
    for (int i = 2; i < 14; ++i) line += "," + cell(i, f[i]);
    return line;
  };
  expect_has(edited_error("scaled.csv", pose_line, pose_with([](int i, const std::string& v) {
                            return i < 11 ? std::to_string(2 * std::stod(v)) : v;
                          })),
             "problem 1: the pose record's R is not a rotation");
  expect_has(edited_error("behind.csv", pose_line, pose_with([](int i, const std::string& v) {
                            return i >= 11 ? std::to_string(-std::stod(v)) : v;
                          })),
             "at or behind the camera");
  // Cut short: without the end record (a cut between lines), and inside the last problem.
  const std::string no_end = problems_.substr(0, problems_.find("end,6\n"));
  // The CLI's one line for it.
  write(tmp("cut.csv"), no_end);
  expect_error(run("solve --solver ransac-epnp --in " + tmp("cut.csv") + " --out " + tmp("e.csv")),
               "the file ends without its end record: it was cut short");
  expect_has(read_error("cut2.csv", no_end.substr(0, no_end.rfind("\ncorr,5,") + 1)), "cut short");
  expect_has(edited_error("count.csv", "end,6", "end,7"),
             "the end record counts 7 problems, the file holds 6");
  expect_has(edited_error("after.csv", "end,6", "end,6\n" + pose_line), "a record after the end record");
  // A file of before end records (v1) reads, with a warning.
  std::string v1 = no_end;
  v1.replace(v1.find("problems v2"), 11, "problems v1");
  write(tmp("v1.csv"), v1);
  const Result old = run("solve --solver ransac-epnp --in " + tmp("v1.csv") + " --out " + tmp("e.csv"));
  EXPECT_EQ(old.rc, 0) << old.out;
  EXPECT_NE(old.out.find("whether it was cut short cannot be checked"), std::string::npos) << old.out;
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

// Issue 12: an index or size beyond int read from a problems file wrapped (a cluster index of 2^31 crashed
// every solver, a width of 2^32 + 640 read as 640); each is now an error naming the file, line and range.
TEST_F(ProblemFiles, IntegersBeyondTheirRangeAreNamedNotWrapped) {
  const Result k = solve_edited("k.csv", "corr,0,3,", "corr,0,2147483648,1,1,1,1,0");
  EXPECT_NE(k.rc, -1) << "no signal: " << k.out;
  expect_error(k, "cluster index 2147483648 is out of range (allowed: 0 to 7)");
  EXPECT_NE(k.out.find(tmp("k.csv") + ":"), std::string::npos) << k.out;
  expect_error(solve_edited("w.csv", "camera,0,", "camera,0,800,800,320,240,4294967936,480,point,2"),
               "width 4294967936 is out of range (allowed: 1 to 2147483647)");
  expect_error(solve_edited("o.csv", "corr,0,0,", "corr,0,0,1,1,1,1,2"),
               "is_outlier 2 is out of range (allowed: 0 to 1)");
  expect_error(solve_edited("fx.csv", "camera,0,", "camera,0,inf,800,320,240,640,480,point,2"),
               "problem 0: camera intrinsics are invalid (fx, fy must be finite and > 0");
  expect_error(solve_edited("x.csv", "corr,0,0,", "corr,0,0,1e999,1,1,1,0"),
               "x '1e999' is beyond the range of a double");
}

// Issue 12: a megabyte field was echoed in full.
TEST_F(ProblemFiles, AHugeFieldIsQuotedShort) {
  const Result r =
      solve_edited("huge.csv", "corr,0,0,", "corr,0,0," + std::string(1000000, '9') + "x,1,1,1,0");
  expect_error(r, "(1000001 characters)");
  EXPECT_LT(r.out.size(), 400u) << r.out.substr(0, 400);
}

// Issue 12: an output path that is an input overwrote it; the check compares files, not strings.
TEST_F(ProblemFiles, AnOutputThatIsAnInputIsRefused) {
  const std::string in = tmp("problems.csv");
  const std::string other_spelling = std::filesystem::path(in).parent_path().string() + "/./" +
                                     std::filesystem::path(in).filename().string();
  expect_error(run("solve --solver ransac-epnp --in " + in + " --out " + other_spelling), "is the file --in");
  EXPECT_EQ(file_contents(in), problems_);
  write(tmp("g.toml"), kConfig);
  expect_error(run("generate --config " + tmp("g.toml") + " --samples 1 --out " + tmp("g.toml")),
               "is the file --config");
  expect_error(run("sweep --quiet --config " + tmp("g.toml") + " --out " + tmp("g.toml")),
               "is the file --config");
  EXPECT_EQ(file_contents(tmp("g.toml")), kConfig);

  // Issue 28: score over either of its inputs, and any output over a file that a solver option names.
  ASSERT_EQ(run("solve --solver ransac-epnp --in " + in + " --out " + tmp("est.csv")).rc, 0);
  const std::string estimates = file_contents(tmp("est.csv"));
  const std::string score = "score --problems " + in + " --estimates " + tmp("est.csv") + " --out ";
  expect_error(run(score + tmp("est.csv")), "is the file --estimates");
  expect_error(run(score + other_spelling), "is the file --problems");
  EXPECT_EQ(file_contents(tmp("est.csv")), estimates);
  EXPECT_EQ(file_contents(in), problems_);
  write(tmp("weights.pnw"), "weights\n");
  expect_error(run("solve --solver ransac-epnp --option weights=" + tmp("weights.pnw") + " --in " + in +
                   " --out " + tmp("weights.pnw")),
               "that option weights of ransac-epnp names");
  write(tmp("w.toml"), std::string(kConfig) + "[solver_options.\"ransac-epnp\"]\nweights = \"" +
                           tmp("weights.pnw") + "\"\n");
  for (const std::string& cmd :
       std::vector<std::string>{"sweep --quiet --out ", "sweep --quiet --out " + tmp("w.csv") + " --errors ",
                                std::string("generate --samples 1 --out ")})
    expect_error(run(cmd + tmp("weights.pnw") + " --config " + tmp("w.toml")),
                 "that option weights of ransac-epnp names");
  EXPECT_EQ(file_contents(tmp("weights.pnw")), "weights\n");

  // A name at the file system's limit is written; a longer one is refused before the sweep runs.
  const std::string dir = std::filesystem::path(tmp("x")).parent_path().string();
  const std::string longest = dir + "/" + std::string(251, 'n') + ".csv";
  ASSERT_EQ(run("sweep --quiet --config " + tmp("g.toml") + " --out " + longest).rc, 0);
  EXPECT_TRUE(std::filesystem::exists(longest));
  std::filesystem::remove(longest);
  expect_error(run("sweep --quiet --config " + tmp("g.toml") + " --out " + dir + "/" + std::string(256, 'n')),
               "is longer than the file system's limit of 255 bytes");
}

// Issue 38: a byte-order mark (a spreadsheet's CSV) was "unknown record '<invisible>camera'"; a line beyond
// any problems file's in the middle of one ended the file; a FIFO named as an input waited for a writer.
TEST_F(ProblemFiles, AByteOrderMarkIsSkippedAndALongLineOrAFifoIsRefused) {
  const std::string bom = "\xEF\xBB\xBF";
  write(tmp("bom.csv"), bom + problems_);
  const Result solved =
      run("solve --solver ransac-epnp --in " + tmp("bom.csv") + " --out " + tmp("bom_e.csv"));
  ASSERT_EQ(solved.rc, 0) << solved.out;
  EXPECT_NE(solved.out.find("wrote 6 estimates"), std::string::npos) << solved.out;
  write(tmp("bom_e2.csv"), bom + file_contents(tmp("bom_e.csv")));
  const Result scored = run("score --problems " + tmp("bom.csv") + " --estimates " + tmp("bom_e2.csv") +
                            " --out " + tmp("bom_s.csv"));
  ASSERT_EQ(scored.rc, 0) << scored.out;
  write(tmp("bom_s2.csv"), bom + file_contents(tmp("bom_s.csv")));
  EXPECT_EQ(run("compare " + tmp("bom_s2.csv") + " " + tmp("bom_s.csv")).rc, 0);
  write(tmp("bom.toml"), bom + kConfig);
  EXPECT_EQ(
      run("sweep --quiet --config " + tmp("bom.toml") + " --samples 2 --out " + tmp("bom_sweep.csv")).rc, 0);

  std::string longer = problems_;
  longer.insert(longer.find("\ncorr,") + 1, "# " + std::string(size_t{17} << 20, 'x') + "\n");
  write(tmp("long.csv"), longer);
  expect_error(run("solve --solver ransac-epnp --in " + tmp("long.csv") + " --out " + tmp("long_e.csv")),
               "a line longer than 16777216 bytes: no line of a problems file is that long");
  EXPECT_FALSE(std::filesystem::exists(tmp("long_e.csv")));

  const std::string fifo = tmp("fifo.csv");
  std::filesystem::remove(fifo);
  ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
  expect_error(run("solve --solver ransac-epnp --in " + fifo + " --out " + tmp("fifo_e.csv"), "timeout 20"),
               fifo + ": cannot open problems file: is not a regular file (a FIFO, a device or a socket)");
  expect_error(run("sweep --quiet --config " + fifo, "timeout 20"),
               fifo + ": cannot open config file: is not a regular file");
  std::filesystem::remove(fifo);
}

bool is_char_device(const std::string& path) {
  struct stat st;
  return stat(path.c_str(), &st) == 0 && S_ISCHR(st.st_mode);
}

// Issue 12: `--out /dev/full` exited 0 ("wrote ..."), and as root the rename replaced the device node.
TEST(Cli, AFailedWriteIsAnErrorAndTheDeviceStays) {
  write(tmp("full.toml"), kConfig);
  ASSERT_EQ(run("generate --config " + tmp("full.toml") + " --samples 1 --out " + tmp("full.csv")).rc, 0);
  ASSERT_EQ(run("sweep --quiet --config " + tmp("full.toml") + " --samples 2 --shard 1/1 --out " +
                tmp("full.part.csv"))
                .rc,
            0);
  for (const std::string& cmd :
       {"sweep --quiet --config " + tmp("full.toml") + " --samples 2",
        "generate --config " + tmp("full.toml"), "solve --solver epnp-all --in " + tmp("full.csv"),
        "merge " + tmp("full.part.csv")}) {
    const Result r = run(cmd + " --out /dev/full");
    expect_error(r, "/dev/full: write failed: No space left on device");
    EXPECT_EQ(r.out.find("wrote"), std::string::npos) << r.out;
    EXPECT_TRUE(is_char_device("/dev/full")) << cmd;
  }
  // A pipe is written in place too: /dev/stdout is this test's pipe.
  const Result out = run("merge " + tmp("full.part.csv") + " --out /dev/stdout");
  EXPECT_EQ(out.rc, 0) << out.out;
  EXPECT_NE(out.out.find("solver,corr_type,preset"), std::string::npos) << out.out;
  // Redirected to a file with stderr, /dev/stdout is that descriptor: neither stream writes over the other.
  const Result redirected = run("merge " + tmp("full.part.csv") + " --out /dev/stdout > " + tmp("both.txt"));
  EXPECT_EQ(redirected.rc, 0) << redirected.out;
  const std::string both = file_contents(tmp("both.txt"));
  EXPECT_EQ(both.rfind("solver,corr_type,preset", 0), 0u) << both;
  EXPECT_NE(both.find("\nwrote /dev/stdout from 1 parts\n"), std::string::npos) << both;
}

// Issue 12: under a file-size limit the process died of SIGXFSZ and left an empty file where a good one was.
TEST(Cli, AFileSizeLimitIsAnErrorAndTheOldFileStays) {
  write(tmp("limit.toml"), kConfig);
  const std::string out = tmp("limit.csv");
  ASSERT_EQ(run("generate --config " + tmp("limit.toml") + " --samples 1 --out " + out).rc, 0);
  const std::string good = file_contents(out);
  ASSERT_GT(good.size(), 150000u) << "bigger than the limit below";
  const Result r =
      run("generate --config " + tmp("limit.toml") + " --samples 2 --out " + out, "ulimit -f 100;");
  EXPECT_NE(r.rc, -1) << "no signal: " << r.out;
  expect_error(r, out + ": write failed: File too large");
  EXPECT_EQ(file_contents(out), good);
  for (const auto& e : std::filesystem::directory_iterator(std::filesystem::path(out).parent_path()))
    EXPECT_EQ(e.path().string().find(out + ".tmp"), std::string::npos) << "temporary left: " << e.path();
}

// Issue 28: SIGINT or SIGTERM during a long write left its temporary file behind; now the temporary goes and
// the process ends as the signal ends it (status 128 + the signal's number). The file-size limit keeps a run
// that the signal missed small.
TEST(Cli, ASignalLeavesNoTemporaryBehind) {
  write(tmp("sig.toml"), config_with("samples", "samples = 20000"));
  const std::string out = tmp("sig.csv");
  for (const auto& [signal, status] : {std::pair<const char*, int>{"INT", 130}, {"TERM", 143}}) {
    std::filesystem::remove(out);
    // Started in the background of the test's shell, killed as soon as its temporary exists.
    const Result r = run("generate --config " + tmp("sig.toml") + " --out " + out +
                             " & p=$!; for i in $(seq 1 200); do ls " + out +
                             ".tmp.* >/dev/null 2>&1 && break;"
                             " sleep 0.05; done; kill -" +
                             signal + " $p; wait $p; echo status=$?",
                         "ulimit -f 400000;");
    EXPECT_NE(r.out.find("status=" + std::to_string(status)), std::string::npos) << signal << ": " << r.out;
    EXPECT_FALSE(std::filesystem::exists(out)) << signal;
    for (const auto& e : std::filesystem::directory_iterator(std::filesystem::path(out).parent_path()))
      EXPECT_EQ(e.path().string().find(out + ".tmp"), std::string::npos) << signal << ": left " << e.path();
  }
}

// Issue 12: sizes that would need absurd memory or time are refused up front, saying so.
TEST(Cli, AbsurdSizesAreRefusedUpFront) {
  write(tmp("huge_samples.toml"), config_with("samples", "samples = 1000000000000"));
  expect_error(
      run("sweep --config " + tmp("huge_samples.toml")),
      "key 'samples' 1000000000000 is out of range (allowed: 1 to 10000000): more problems per level would "
      "need too much memory and time");
  write(tmp("ok.toml"), kConfig);
  expect_error(run("generate --config " + tmp("ok.toml") + " --samples 10000000 --out " + tmp("never.csv")),
               "GB, more than the 20 GB generate writes");
  EXPECT_FALSE(std::filesystem::exists(tmp("never.csv")));
  // CLI11 alone clamped 10^23 to 2^63 - 1 and read 0x10 as 16.
  expect_error(run("sweep --config " + tmp("ok.toml") + " --samples 100000000000000000000000"),
               "--samples: value 100000000000000000000000 is out of range (allowed: 1 to 10000000)");
  expect_error(run("sweep --config " + tmp("ok.toml") + " --samples 0x10"), "'0x10' is not an integer");
  expect_error(run("sweep --config " + tmp("ok.toml") + " --seed 18446744073709551616"),
               "--seed: value '18446744073709551616' is out of range");
  expect_error(run("sweep --config " + tmp("ok.toml") + " --seed -1"), "'-1' is not an unsigned integer");
  expect_error(run("reproduce --samples 100000000 --out-dir " + tmp("never")), "--samples: value 100000000");
  write(tmp("wrap.toml"), config_with("samples", "cluster_size = 4294967496"));
  expect_error(run("sweep --config " + tmp("wrap.toml")),
               "line 2: key 'cluster_size' 4294967496 is out of range (allowed: 1 to 10000)");
  write(tmp("wrap2.toml"), config_with("samples", "repeats = 4294967297"));
  expect_error(run("sweep --config " + tmp("wrap2.toml")), "key 'repeats' 4294967297 is out of range");
  if (built_with_torch()) {
    expect_error(run("bench-nets --problems 2000000000"), "--problems: value 2000000000 is out of range");
    // A weight file, log or checkpoint path that is the training config would replace it.
    const std::string train_cfg = tmp("train.toml");
    write(train_cfg,
          file_contents(std::string(PNPBENCH_SOURCE_DIR) + "/experiments/train_grouped_point.toml"));
    const std::string before = file_contents(train_cfg);
    for (const char* flag : {"--out", "--log", "--checkpoint"})
      expect_error(run("train --config " + train_cfg + " " + flag + " " + train_cfg), "is the file --config");
    EXPECT_EQ(file_contents(train_cfg), before);
    expect_error(run("train --config " + tmp("ok.toml") + " --samples 100000000000000000000000"),
                 "--samples: value 100000000000000000000000 is out of range");
    expect_error(run("train --config " + tmp("ok.toml") + " --resume --overwrite"),
                 "--resume excludes --overwrite");
  }
}

// Issue 12: pvnet-voting with hypotheses = 2000000000 failed every problem with "std::bad_alloc" and exited
// 0; every numeric solver option has a range, checked when the solver is made.
TEST(Cli, SolverOptionsOutOfRangeAreRefusedWhenTheSolverIsMade) {
  write(tmp("hyp.toml"), config_with("solvers",
                                     "corr_type = \"vector\"\nsolvers = [\"pvnet-voting\"]\n"
                                     "[solver_options.pvnet-voting]\nhypotheses = 2000000000"));
  const Result r = run("sweep --quiet --config " + tmp("hyp.toml") + " --out " + tmp("hyp.csv"));
  expect_error(r,
               "solver 'pvnet-voting': solver option 'hypotheses' 2000000000 is out of range (allowed: 1 to "
               "100000)");
  EXPECT_EQ(r.out.find("bad_alloc"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists(tmp("hyp.csv")));
  write(tmp("one.csv"), "camera,0,800,800,320,240,640,480,point,2\n");
  for (const auto& [option, message] : std::vector<std::pair<std::string, std::string>>{
           {"iterations=2000000000",
            "solver option 'iterations' 2000000000 is out of range (allowed: 1 to 1000000)"},
           {"confidence=1.5", "solver option 'confidence' 1.5 is out of range (allowed: 0 to 1)"},
           {"reprojection_px=1e308",
            "solver option 'reprojection_px' 1e308 is out of range (allowed: 0 to 10000)"},
       })
    expect_error(run("solve --solver ransac-epnp --option " + option + " --in " + tmp("one.csv") + " --out " +
                     tmp("e.csv")),
                 "solver 'ransac-epnp': " + message);
  expect_error(run("solve --solver ransac-epnp+lm --option lm_iterations=100000000 --in " + tmp("one.csv") +
                   " --out " + tmp("e.csv")),
               "solver 'ransac-epnp+lm': solver option 'lm_iterations' 100000000 is out of range");
}

// Issue 12: a sweep whose problems cannot be generated said "generator: generator: ...".
TEST(Cli, AGeneratorErrorIsSaidOnce) {
  write(tmp("gen_err.toml"), config_with("samples", "samples = 1\ncluster_size = 4000"));
  const Result r = run("sweep --quiet --config " + tmp("gen_err.toml") + " --out " + tmp("gen_err.csv"));
  expect_error(r, "generator: no pose with at least 4000 mask cells");
  EXPECT_EQ(r.out.find("generator: generator:"), std::string::npos) << r.out;
}

// Issue 12: range errors printed DBL_MAX in 309 digits (CLI11's NonNegativeNumber).
TEST(Cli, RangeErrorsPrintPlainNumbers) {
  const std::string base = std::string(PNPBENCH_SOURCE_DIR) + "/tests/data/quick_baseline.csv";
  const Result r = run("compare " + base + " " + base + " --tolerance -1e308");
  EXPECT_EQ(r.rc, 2) << r.out;
  EXPECT_NE(r.out.find("--tolerance must be a finite number >= 0, got -1e+308"), std::string::npos) << r.out;
  EXPECT_LT(r.out.size(), 200u) << r.out;
}

// Issue 12: a huge solver name from a config was echoed in full; names that become file names are plain.
TEST(Cli, ConfigNamesAreShortInMessagesAndPlainAsFileNames) {
  write(tmp("long.toml"), config_with("solvers", "solvers = [\"" + std::string(1000000, 'x') + "\"]"));
  const Result r = run("sweep --config " + tmp("long.toml") + " --out " + tmp("x.csv"));
  expect_error(r, "unknown solver 'xxxx");
  EXPECT_NE(r.out.find("(1000000 characters)"), std::string::npos) << r.out.substr(0, 300);
  EXPECT_LT(r.out.size(), 1000u);
  for (const auto& [name, why] :
       std::vector<std::pair<std::string, std::string>>{{"../victim", "holds a path separator"},
                                                        {"a\\nb", "holds a control character"},
                                                        {"", "is empty"},
                                                        {"..", "is '.' or holds '..'"}}) {
    write(tmp("named.toml"), "name = \"" + name + "\"\n" + kConfig);
    expect_error(run("sweep --config " + tmp("named.toml")), why);
  }
}

// Issue 12: `reproduce` with name = "../victim" and an unmakeable solver deleted ../victim.csv and exited 0;
// two configs of one name left an empty out-dir while the log said "wrote".
TEST(Cli, ReproduceWritesAndRemovesOnlyInsideItsOutDir) {
  namespace fs = std::filesystem;
  const fs::path root = tmp("repro_root");
  fs::remove_all(root);
  fs::create_directories(root / "configs");
  write((root / "victim.csv").string(), "precious\n");
  write((root / "configs" / "a.toml").string(),
        "name = \"../victim\"\n" + config_with("solvers", "solvers = [\"nope\"]"));
  const std::string out_dir = (root / "out").string();
  expect_error(
      run("reproduce --no-plots --quiet --configs " + (root / "configs").string() + " --out-dir " + out_dir),
      "name '../victim' holds a path separator");
  EXPECT_EQ(file_contents((root / "victim.csv").string()), "precious\n");
  fs::remove(root / "configs" / "a.toml");
  write((root / "configs" / "a.toml").string(), "name = \"same\"\n" + std::string(kConfig));
  write((root / "configs" / "b.toml").string(), "name = \"same\"\n" + std::string(kConfig));
  const Result r = run("reproduce --no-plots --quiet --samples 2 --configs " + (root / "configs").string() +
                       " --out-dir " + out_dir);
  expect_error(r, "name 'same' is also the name of");
  EXPECT_EQ(r.out.find("wrote"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(out_dir)) << "refused before anything is written";
}

// Issue 12: merge accepted a part whose rows were edited (the README promised an error).
TEST(Cli, MergeRefusesAnEditedPartAndAVersion1One) {
  write(tmp("edit.toml"), kConfig);
  const std::string cfg = "sweep --quiet --config " + tmp("edit.toml");
  for (int k = 1; k <= 2; ++k)
    ASSERT_EQ(
        run(cfg + " --shard " + std::to_string(k) + "/2 --out " + tmp("e" + std::to_string(k) + ".csv")).rc,
        0);
  const std::string part = file_contents(tmp("e1.csv"));
  ASSERT_EQ(part.rfind("# pnpbench sweep part v2\n# checksum fnv1a64 ", 0), 0u) << part.substr(0, 80);
  // One digit of one row changed.
  std::string edited = part;
  const size_t row = edited.find("\n0,0,0,");
  ASSERT_NE(row, std::string::npos);
  const size_t digit = edited.find_first_of("123456789", row + 8);
  edited[digit] = edited[digit] == '9' ? '8' : '9';
  write(tmp("edited.csv"), edited);
  write(tmp("merged.csv"), "keep\n");
  expect_error(run("merge --out " + tmp("merged.csv") + " " + tmp("edited.csv") + " " + tmp("e2.csv")),
               tmp("edited.csv") + ":2: the part's checksum does not match its contents");
  EXPECT_EQ(file_contents(tmp("merged.csv")), "keep\n");
  std::string v1 = part;
  v1.replace(0, 24, "# pnpbench sweep part v1");
  write(tmp("v1.csv"), v1);
  expect_error(run("merge --out " + tmp("merged.csv") + " " + tmp("v1.csv") + " " + tmp("e2.csv")),
               tmp("v1.csv") +
                   ":1: a version 1 part file, from before parts carried a checksum of their rows: "
                   "run its shard again");
  expect_error(run("merge --out " + tmp("e2.csv") + " " + tmp("e1.csv") + " " + tmp("e2.csv")),
               "is the file part");
  ASSERT_EQ(run("merge --out " + tmp("merged.csv") + " " + tmp("e1.csv") + " " + tmp("e2.csv")).rc, 0);
}

// The fields of the estimates CSV row of problem `id`.
std::vector<std::string> estimate_row(const std::string& csv, const std::string& id) {
  std::istringstream in(csv);
  for (std::string line; std::getline(in, line);) {
    if (line.rfind(id + ",", 0) != 0) continue;
    std::vector<std::string> f;
    std::stringstream ls(line);
    for (std::string c; std::getline(ls, c, ',');) f.push_back(c);
    return f;
  }
  return {};
}

// Issue 12: with every correspondence identical ransac-epnp reported a success with t of about 1e14.
TEST_F(ProblemFiles, IdenticalCorrespondencesAreADegenerateProblemAndRawKeepsTheAbsurdPose) {
  std::istringstream in(problems_);
  std::string out, line;
  while (std::getline(in, line)) {
    if (line.rfind("corr,0,", 0) == 0) {
      const size_t k_end = line.find(',', 7);
      line = line.substr(0, k_end) + ",100,100,1,1,0";
    }
    out += line + "\n";
  }
  write(tmp("same.csv"), out);
  const Result checked =
      run("solve --solver ransac-epnp --in " + tmp("same.csv") + " --out " + tmp("same_est.csv"));
  ASSERT_EQ(checked.rc, 0) << checked.out;
  EXPECT_NE(checked.out.find("(1 failures, 0 invalid poses)"), std::string::npos) << checked.out;
  const std::string est = file_contents(tmp("same_est.csv"));
  const std::vector<std::string> row = estimate_row(est, "0");
  ASSERT_EQ(row.size(), 23u) << est;
  EXPECT_EQ(row[2], "0");
  EXPECT_EQ(row[21], "0") << "a degenerate problem is a failure, not an invalid pose";
  EXPECT_EQ(row[22].rfind("degenerate problem: the predicted image points coincide", 0), 0u) << row[22];
  EXPECT_EQ(estimate_row(est, "1").at(2), "1") << "the other problems are solved";

  const Result raw = run("solve --solver ransac-epnp --pose-validity raw --in " + tmp("same.csv") +
                         " --out " + tmp("same_raw.csv"));
  ASSERT_EQ(raw.rc, 0) << raw.out;
  EXPECT_NE(raw.out.find("(0 failures, 1 invalid poses)"), std::string::npos) << raw.out;
  const std::vector<std::string> kept = estimate_row(file_contents(tmp("same_raw.csv")), "0");
  ASSERT_EQ(kept.size(), 23u);
  EXPECT_EQ(kept[2], "1") << "raw keeps what the solver returned";
  EXPECT_EQ(kept[21], "1") << "and marks it invalid";
  EXPECT_EQ(kept[22].rfind("invalid pose (kept: pose_validity raw): the object would be ", 0), 0u)
      << kept[22];
  EXPECT_GT(std::abs(std::stod(kept[16])), 1e10) << "t_z";

  expect_error(run("solve --solver ransac-epnp --pose-validity lax --in " + tmp("same.csv") + " --out " +
                   tmp("same_lax.csv")),
               "--pose-validity: lax not in {checked,raw}");
}

std::string without_timing(const std::string& csv) {
  std::istringstream in(csv);
  std::string out, line;
  std::vector<size_t> timing;  // ms_per_solve and ms_median, by the header
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream ls(line);
    for (std::string c; std::getline(ls, c, ',');) f.push_back(c);
    if (timing.empty())
      for (size_t i = 0; i < f.size(); ++i)
        if (f[i] == "ms_per_solve" || f[i] == "ms_median") timing.push_back(i);
    for (size_t i = 0; i < f.size(); ++i)
      if (std::find(timing.begin(), timing.end(), i) == timing.end()) out += f[i] + ",";
    out += "\n";
  }
  return out;
}

// bench-nets reports what a caller with one image at a time waits beside the batched throughput, so that a
// network's share of a batch is never compared with a single classical solve.
TEST(Cli, BenchNetsReportsTheLatencyAtBatchOne) {
  if (!built_with_torch()) GTEST_SKIP() << "bench-nets needs LibTorch";
  const Result r = run("bench-nets --threads 1 --train-steps 1 --repeats 1 --problems 12");
  ASSERT_EQ(r.rc, 0) << r.out;
  int lines = 0;  // one per precision, as the throughput lines
  for (size_t p = r.out.find("latency at batch 1 (precision "); p != std::string::npos;
       p = r.out.find("latency at batch 1 (precision ", p + 1))
    ++lines;
  EXPECT_EQ(lines, 2) << r.out;
  const size_t at = r.out.find("latency at batch 1");
  ASSERT_NE(at, std::string::npos) << r.out;
  const std::string line = r.out.substr(at, r.out.find('\n', at) - at);
  EXPECT_NE(line.find("(12 problems one at a time"), std::string::npos) << line;
  double median_ms = -1;
  ASSERT_EQ(std::sscanf(line.c_str() + line.find("median ") + 7, "%lf", &median_ms), 1) << line;
  EXPECT_GT(median_ms, 0) << line;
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
  const std::string t1 = file_contents(tmp("t1.csv"));
  EXPECT_EQ(
      t1.rfind("solver,corr_type,preset,noise_px,outlier_ratio,samples,failures,failure_rate,err3d_mean", 0),
      0u);
  EXPECT_EQ(without_timing(t1), without_timing(file_contents(tmp("t2.csv"))));
  EXPECT_EQ(without_timing(t1), without_timing(file_contents(tmp("merged.csv"))));
  expect_error(run("merge --out " + tmp("m2.csv") + " " + tmp("p1.csv") + " " + tmp("p2.csv")),
               "missing shard(s) 3");
  expect_error(run("merge --out " + tmp("m3.csv") + " " + tmp("t1.csv")), "not a pnpbench sweep part file");
  // Issue 38: the list of the 2147483646 shards missing beside 1/2147483647 took about 23 GB; the count and
  // the first few take nothing (here under a 4 GiB cap on the address space).
  ASSERT_EQ(run(cfg + " --shard 1/2147483647 --out " + tmp("p_huge.csv")).rc, 0);
  const Result huge = run("merge --out " + tmp("m4.csv") + " " + tmp("p_huge.csv"), kAddressSpaceCap4G);
  EXPECT_EQ(huge.out,
            "pnpbench: error: merge: missing shard(s) 2, 3, 4, 5, 6, ... (2147483646 shards in all) of "
            "2147483647\n");
  EXPECT_EQ(huge.rc, 1);
}

// Some of a sweep's solvers redone (`sweep --solver`, whole or sharded) and joined with the rest (`join`):
// the summary CSV of the whole sweep, rows in the config's order; what does not belong to the sweep is
// refused.
TEST(Cli, SomeSolversJoinedAreTheWholeSweep) {
  const std::string jn = config_with("samples", "samples = 3");
  write(tmp("jn.toml"), jn);
  const std::string cfg = "sweep --quiet --config " + tmp("jn.toml");
  ASSERT_EQ(run(cfg + " --threads 1 --out " + tmp("jn_all.csv")).rc, 0);
  ASSERT_EQ(run(cfg + " --solver ransac-epnp --out " + tmp("jn_epnp.csv")).rc, 0);
  for (int k = 1; k <= 2; ++k)
    ASSERT_EQ(run(cfg + " --solver ransac-p3p --shard " + std::to_string(k) + "/2 --out " +
                  tmp("jn_p" + std::to_string(k) + ".csv"))
                  .rc,
              0);
  const Result m = run("merge --out " + tmp("jn_p3p.csv") + " " + tmp("jn_p1.csv") + " " + tmp("jn_p2.csv"));
  ASSERT_EQ(m.rc, 0) << m.out;
  const std::string epnp = file_contents(tmp("jn_epnp.csv"));
  EXPECT_EQ(epnp.find("ransac-p3p"), std::string::npos) << epnp;
  // The p3p file first: the joined rows follow the config's order, not the files'.
  const std::string join = "join --config " + tmp("jn.toml") + " --out ";
  const Result j = run(join + tmp("jn_joined.csv") + " " + tmp("jn_p3p.csv") + " " + tmp("jn_epnp.csv"));
  ASSERT_EQ(j.rc, 0) << j.out;
  const std::string all = without_timing(file_contents(tmp("jn_all.csv")));
  EXPECT_EQ(all, without_timing(file_contents(tmp("jn_joined.csv"))));
  // A later file's rows replace an earlier one's, and --out may be an input.
  ASSERT_EQ(run(join + tmp("jn_all.csv") + " " + tmp("jn_all.csv") + " " + tmp("jn_epnp.csv")).rc, 0);
  EXPECT_EQ(all, without_timing(file_contents(tmp("jn_all.csv"))));

  expect_error(run(cfg + " --solver magsac --out " + tmp("jn_x.csv")),
               "--solver: solver 'magsac' is not one of the sweep's (ransac-epnp, ransac-p3p)");
  expect_error(run(cfg + " --solver ransac-p3p --solver ransac-p3p --out " + tmp("jn_x.csv")), "named twice");
  expect_error(run(join + tmp("jn_x.csv") + " " + tmp("jn_epnp.csv")), "cli_jn is in none of the files");
  write(tmp("jn_other.toml"), config_with("values", "values = [0.0, 0.2]", jn));
  expect_error(run("join --config " + tmp("jn_other.toml") + " --out " + tmp("jn_x.csv") + " " +
                   tmp("jn_p3p.csv") + " " + tmp("jn_epnp.csv")),
               "no row at the sweep's level 2,0.2");
  write(tmp("jn_seed.toml"), config_with("seed", "seed = 6", jn));
  expect_error(run("join --config " + tmp("jn_seed.toml") + " --out " + tmp("jn_x.csv") + " " +
                   tmp("jn_p3p.csv") + " " + tmp("jn_epnp.csv")),
               "seed '5', the sweep's is '6'");
  write(tmp("jn_one.toml"), config_with("solvers", "solvers = [\"ransac-epnp\"]", jn));
  expect_error(
      run("join --config " + tmp("jn_one.toml") + " --out " + tmp("jn_x.csv") + " " + tmp("jn_all.csv")),
      "solver 'ransac-p3p' is not one of the sweep ");
  EXPECT_FALSE(std::filesystem::exists(tmp("jn_x.csv")));
}

// The per-problem errors CSV: the same from one run, from another thread count and from merged shards; a
// shard alone cannot write it, and it never replaces the run's other files.
TEST(Cli, PerProblemErrorsAreTheSameWhateverTheSplit) {
  write(tmp("err.toml"), kConfig);
  const std::string cfg = "sweep --quiet --config " + tmp("err.toml");
  ASSERT_EQ(run(cfg + " --threads 1 --out " + tmp("e1.csv") + " --errors " + tmp("e1.errors.csv")).rc, 0);
  ASSERT_EQ(run(cfg + " --threads 2 --out " + tmp("e2.csv") + " --errors " + tmp("e2.errors.csv")).rc, 0);
  std::string parts;
  for (int k = 1; k <= 3; ++k) {
    const std::string part = tmp("ep" + std::to_string(k) + ".csv");
    ASSERT_EQ(run(cfg + " --shard " + std::to_string(k) + "/3 --out " + part).rc, 0);
    parts += " " + part;
  }
  ASSERT_EQ(run("merge --out " + tmp("em.csv") + " --errors " + tmp("em.errors.csv") + parts).rc, 0);
  const std::string errors = file_contents(tmp("e1.errors.csv"));
  EXPECT_EQ(errors.rfind("# pnpbench errors v1\n# name ", 0), 0u) << errors.substr(0, 200);
  EXPECT_NE(errors.find("\nlevel,index,"), std::string::npos);
  EXPECT_EQ(errors, file_contents(tmp("e2.errors.csv")));
  EXPECT_EQ(errors, file_contents(tmp("em.errors.csv")));
  expect_error(run(cfg + " --shard 1/3 --out " + tmp("ep.csv") + " --errors " + tmp("ep.errors.csv")),
               "--errors needs every problem");
  expect_error(run("merge --out " + tmp("em2.csv") + " --errors " + tmp("ep1.csv") + parts),
               "would destroy the input");
  expect_error(run(cfg + " --out " + tmp("e3.csv") + " --errors " + tmp("err.toml")),
               "would destroy the input");
}

// Issue 38: `--out s.csv --errors s.csv` wrote the errors over the summary (exit 0); so did a link between
// the two, and the same in `merge`. Refused before any work, whether the file exists yet or not.
TEST(Cli, TwoOutputsOfOneCommandAreNeverOneFile) {
  write(tmp("two.toml"), kConfig);
  const std::string cfg = "sweep --quiet --config " + tmp("two.toml");
  const std::string s = tmp("two_s.csv");
  std::filesystem::remove(s);
  expect_error(run(cfg + " --out " + s + " --errors " + s), "is the file --out");
  EXPECT_FALSE(std::filesystem::exists(s)) << "nothing written";
  // A link made before its target exists (dangling), and then one to a file that does.
  const std::string link = tmp("two_link.csv");
  std::filesystem::remove(link);
  std::filesystem::create_symlink(s, link);
  expect_error(run(cfg + " --out " + s + " --errors " + link), "one output would replace the other");
  EXPECT_FALSE(std::filesystem::exists(s));
  ASSERT_EQ(run(cfg + " --out " + s).rc, 0);
  const std::string summary = file_contents(s);
  expect_error(run(cfg + " --out " + link + " --errors " + s), "--errors '" + s + "' is the file --out");
  EXPECT_EQ(file_contents(s), summary);
  ASSERT_EQ(run(cfg + " --shard 1/1 --out " + tmp("two_p.csv")).rc, 0);
  const std::string m = tmp("two_m.csv");
  std::filesystem::remove(m);
  expect_error(run("merge --out " + m + " --errors " + m + " " + tmp("two_p.csv")), "is the file --out");
  const std::string other_spelling =
      std::filesystem::path(s).parent_path().string() + "/./" + std::filesystem::path(s).filename().string();
  expect_error(run("merge --out " + link + " --errors " + other_spelling + " " + tmp("two_p.csv")),
               "is the file --out");
  EXPECT_FALSE(std::filesystem::exists(m));
  EXPECT_EQ(file_contents(s), summary);
  // What is written in place, not replaced, may take both.
  EXPECT_EQ(run(cfg + " --out /dev/null --errors /dev/null").rc, 0);
}

TEST(Cli, PoseValidityIsAConfigKeyAndASweepFlag) {
  write(tmp("pv.toml"), kConfig);
  const Result raw =
      run("sweep --quiet --pose-validity raw --config " + tmp("pv.toml") + " --out " + tmp("pv.csv"));
  ASSERT_EQ(raw.rc, 0) << raw.out;
  const std::string csv = file_contents(tmp("pv.csv"));
  // The standard metrics follow flipped, then the budget block.
  EXPECT_NE(csv.find(",swept,invalid,flipped,gross,"), std::string::npos) << csv;
  EXPECT_NE(csv.find(",adds_surf_auc,params,max_iterations,cluster_size,ms_median"), std::string::npos)
      << csv;
  EXPECT_NE(csv.find(",outlier_ratio,0,nan,"), std::string::npos)
      << "invalid = 0 at these levels, flipped nan (not a planar target): " << csv;
  // The flag travels in the part files: their merge is the raw sweep, and a checked part is foreign to it.
  const std::string cfg = "sweep --quiet --config " + tmp("pv.toml");
  ASSERT_EQ(run(cfg + " --pose-validity raw --shard 1/2 --out " + tmp("pv1.csv")).rc, 0);
  ASSERT_EQ(run(cfg + " --pose-validity raw --shard 2/2 --out " + tmp("pv2.csv")).rc, 0);
  ASSERT_EQ(run(cfg + " --shard 2/2 --out " + tmp("pvc2.csv")).rc, 0);
  ASSERT_EQ(run("merge --out " + tmp("pvm.csv") + " " + tmp("pv1.csv") + " " + tmp("pv2.csv")).rc, 0);
  EXPECT_EQ(without_timing(file_contents(tmp("pvm.csv"))), without_timing(csv));
  expect_error(run("merge --out " + tmp("pvx.csv") + " " + tmp("pv1.csv") + " " + tmp("pvc2.csv")),
               "part of a different sweep");
  expect_error(run(cfg + " --pose-validity lax --out " + tmp("pvl.csv")),
               "--pose-validity: lax not in {checked,raw}");
  write(tmp("pv_bad.toml"), std::string("pose_validity = \"lax\"\n") + kConfig);
  expect_error(run("sweep --quiet --config " + tmp("pv_bad.toml") + " --out " + tmp("pvb.csv")),
               "pose_validity must be \"checked\" or \"raw\", got \"lax\"");
}

}  // namespace
