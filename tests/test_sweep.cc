#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <Eigen/Geometry>

#include "experiments/compare.h"
#include "experiments/config.h"
#include "experiments/metrics.h"
#include "experiments/parts.h"
#include "experiments/register_all.h"
#include "experiments/summary.h"
#include "experiments/sweep.h"
#include "solvers/lm_refine.h"
#include "solvers/registry.h"
#include "synth/rng.h"
#include "synth/scene.h"
#include "tests/accuracy_regression.h"
#include "tests/expect_error.h"
#include "tests/planar_problems.h"
#include "tests/registered_solvers.h"
#include "tests/temp_path.h"

namespace pnpbench {
namespace {

const char* kSmallSweep = R"(
name = "small"
seed = 99
samples = 30
solvers = ["ransac-epnp", "epnp-all"]
[sweep]
variable = "noise_px"
values = [0, 10]
outlier_ratio = 0.2
)";

using pnpbench::testing::temp_path;

// Run options without progress lines (the defaults otherwise).
SweepRunOptions quiet() {
  SweepRunOptions o;
  o.progress = false;
  return o;
}

using pnpbench::testing::file_contents;

// The summary CSV without its timing columns (ms_per_solve, ms_median), the only ones allowed to differ
// between runs.
std::string without_timing(const std::string& csv) {
  std::istringstream in(csv);
  std::string out, line;
  std::set<size_t> timing;
  bool header = true;
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream ls(line);
    for (std::string cell; std::getline(ls, cell, ',');) f.push_back(cell);
    if (header)
      for (size_t i = 0; i < f.size(); ++i)
        if (f[i] == "ms_per_solve" || f[i] == "ms_median") timing.insert(i);
    header = false;
    for (size_t i = 0; i < f.size(); ++i)
      if (!timing.count(i)) out += f[i] + ",";
    out += "\n";
  }
  return out;
}

void expect_config_error(const std::string& text, const std::string& needle) {
  try {
    parse_sweep_config(text, "test.toml");
    FAIL() << "no error for a config that should need: " << needle;
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    EXPECT_EQ(std::string(e.what()).rfind("test.toml: ", 0), 0u) << "names the file";
  }
}

TEST(SweepConfig, ParsesTheShippedConfigs) {
  for (const char* name : {"noise_sweep", "outlier_sweep"}) {
    const SweepConfig c =
        load_sweep_config(std::string(PNPBENCH_SOURCE_DIR) + "/experiments/" + name + ".toml");
    EXPECT_EQ(c.samples, 2000);
    EXPECT_EQ(c.name, name);
  }
  const SweepConfig noise =
      load_sweep_config(std::string(PNPBENCH_SOURCE_DIR) + "/experiments/noise_sweep.toml");
  EXPECT_EQ(noise.num_levels(), 31);
  EXPECT_DOUBLE_EQ(noise.level(30).outlier_ratio, 0.1);
  EXPECT_DOUBLE_EQ(noise.level(30).noise_px, 30);
}

// Every sweep config shipped under experiments/ (all but the train_*.toml) loads, passes its check, and names
// only solvers that this build can make with the config's options and that take its correspondences.
TEST(SweepConfig, EveryShippedSweepConfigLoadsAndItsSolversCanBeMade) {
  register_all_solvers();
  int checked = 0;
  for (const auto& entry :
       std::filesystem::recursive_directory_iterator(std::string(PNPBENCH_SOURCE_DIR) + "/experiments")) {
    const std::filesystem::path& path = entry.path();
    if (path.extension() != ".toml" || path.filename().string().rfind("train_", 0) == 0) continue;
    SCOPED_TRACE(path.string());
    SweepConfig c;
    ASSERT_NO_THROW(c = load_sweep_config(path.string()));
    EXPECT_EQ(c.check(), "");
    for (const std::string& name : c.solvers) {
      // A build without LibTorch has no learned solvers; every other solver must be there.
      if (!learned_solvers_built() && !SolverRegistry::instance().contains(c.solver_name(name))) continue;
      EXPECT_NO_THROW(make_sweep_solver(c, name)) << name;
    }
    ++checked;
  }
  EXPECT_GE(checked, 17);  // experiments/*.toml, experiments/paper/ and experiments/beyond/
}

// Part files and reproduce's cache are keyed by the config's fingerprint, and the committed results by the
// configs that made them: every shipped sweep config must keep the fingerprint it has
// (tests/data/sweep_fingerprints.txt; PNPBENCH_WRITE_SWEEP_FINGERPRINTS=1 rewrites it, for a deliberate
// change only), however the config is written (`extends`, entries, aliases) and whatever the code reads.
TEST(SweepConfig, ShippedConfigsKeepTheirFingerprints) {
  namespace fs = std::filesystem;
  const fs::path root = PNPBENCH_SOURCE_DIR, record = root / "tests/data/sweep_fingerprints.txt";
  std::map<std::string, std::string> got;
  for (const auto& entry : fs::recursive_directory_iterator(root / "experiments")) {
    const fs::path& path = entry.path();
    if (path.extension() != ".toml" || path.filename().string().rfind("train_", 0) == 0) continue;
    got[fs::relative(path, root).string()] = load_sweep_config(path.string()).fingerprint();
  }
  std::string text;
  for (const auto& [path, fingerprint] : got) text += path + " " + fingerprint + "\n";
  if (std::getenv("PNPBENCH_WRITE_SWEEP_FINGERPRINTS")) std::ofstream(record.string()) << text;
  EXPECT_EQ(text, file_contents(record.string()));
  EXPECT_GE(got.size(), 40u);
}

TEST(SweepConfig, RejectsMissingUnknownAndBadKeys) {
  const std::string ok = kSmallSweep;
  EXPECT_NO_THROW(parse_sweep_config(ok, "test.toml"));
  std::string no_seed = ok;
  no_seed.replace(no_seed.find("seed = 99"), 9, "");
  expect_config_error(no_seed, "missing key 'seed'");
  expect_config_error(ok + "colour = 3\n", "unknown key 'sweep.colour'");
  expect_config_error("colour = 3\n" + ok, "unknown key 'colour'");
  expect_config_error(
      "seed = 1\nsolvers = [\"a\"]\n[sweep]\nvariable = \"noise\"\nvalues=[1]\noutlier_ratio=0\n",
      "sweep.variable must be");
  expect_config_error("seed = 1\nsolvers = [\"a\"]\n[sweep]\nvariable = \"noise_px\"\nvalues=[1]\n",
                      "missing key 'sweep.outlier_ratio'");
  expect_config_error(
      "seed = 1\nsolvers = [\"a\"]\n[sweep]\nvariable = \"noise_px\"\nvalues=[-1]\noutlier_ratio=0\n",
      "noise_px");
  expect_config_error(
      "seed = 1\nsolvers = [\"a\"]\n[sweep]\nvariable = \"noise_px\"\nvalues=[1]\noutlier_ratio=2\n",
      "outlier_ratio");
  expect_config_error("seed = [1\n", "TOML parse error at line 1");
  expect_config_error(ok + "[solver_options.ransac-p3p]\niterations = 5\n", "not in solvers");
}

class SweepDeterminism : public ::testing::Test {
 protected:
  void SetUp() override { register_all_solvers(); }
  SweepConfig config_ = parse_sweep_config(kSmallSweep, "small.toml");
};

TEST_F(SweepDeterminism, ThreadCountDoesNotChangeAnyNumber) {
  SweepRunOptions one = quiet(), two = quiet();
  one.threads = 1;
  two.threads = 2;
  two.chunk = 7;  // a different split into chunks too
  const SweepResults a = run_sweep(config_, one), b = run_sweep(config_, two);
  for (size_t s = 0; s < a.results.size(); ++s)
    for (size_t l = 0; l < a.results[s].size(); ++l) {
      ASSERT_EQ(a.results[s][l].size(), 30u);
      for (size_t i = 0; i < a.results[s][l].size(); ++i) {
        const SampleResult &x = a.results[s][l][i], &y = b.results[s][l][i];
        EXPECT_EQ(x.index, y.index);
        EXPECT_EQ(x.success, y.success);
        EXPECT_EQ(x.errors.err3d, y.errors.err3d);
        EXPECT_EQ(x.errors.rot_deg, y.errors.rot_deg);
        EXPECT_EQ(x.inliers, y.inliers);
      }
    }
  write_summary_csv(a, temp_path("t1.csv"));
  write_summary_csv(b, temp_path("t2.csv"));
  EXPECT_EQ(without_timing(file_contents(temp_path("t1.csv"))),
            without_timing(file_contents(temp_path("t2.csv"))));
}

TEST_F(SweepDeterminism, MergeOfThreeShardsEqualsTheUnshardedRun) {
  const SweepRunOptions opts = quiet();
  write_summary_csv(run_sweep(config_, opts), temp_path("full.csv"));
  std::vector<std::string> parts;
  for (int k = 3; k >= 1; --k) {  // any order
    SweepRunOptions shard = opts;
    shard.shard_index = k;
    shard.shard_count = 3;
    parts.push_back(temp_path("part" + std::to_string(k) + ".csv"));
    write_part_csv(run_sweep(config_, shard), parts.back());
  }
  write_summary_csv(merge_parts(parts), temp_path("merged.csv"));
  const std::string full = file_contents(temp_path("full.csv"));
  EXPECT_EQ(without_timing(full), without_timing(file_contents(temp_path("merged.csv"))));
  EXPECT_NE(full.find("ransac-epnp,point,paper,10,0.2,30,"), std::string::npos) << full;

  // A missing, doubled or foreign part is an error, not a silently partial curve.
  // parts[] holds shards 3, 2 and 1.
  EXPECT_EQ(testing::error_of<std::runtime_error>([&] {
              merge_parts({parts[0], parts[1]});
            }),
            "merge: missing shard(s) 1 of 3");
  const std::string twice = testing::error_of<std::runtime_error>([&] {
    merge_parts({parts[0], parts[1], parts[1]});
  });
  EXPECT_EQ(twice.rfind(parts[1] + ":", 0), 0u) << twice;
  EXPECT_NE(twice.find(": shard 2/3 given twice"), std::string::npos) << twice;
  SweepConfig other = config_;
  other.seed = 100;
  SweepRunOptions shard = opts;
  shard.shard_index = 2;
  shard.shard_count = 3;
  write_part_csv(run_sweep(other, shard), temp_path("foreign.csv"));
  try {
    merge_parts({parts[0], temp_path("foreign.csv"), parts[2]});
    FAIL() << "merged parts of different sweeps";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("different sweep"), std::string::npos) << e.what();
  }
  // The same sweep under another name (the name is no part of the fingerprint) is refused too: the merged
  // curve would carry whichever name came first.
  SweepConfig renamed = config_;
  renamed.name = "renamed";
  write_part_csv(run_sweep(renamed, shard), temp_path("renamed.csv"));
  const std::string name_error = testing::error_of<std::runtime_error>([&] {
    merge_parts({parts[0], temp_path("renamed.csv"), parts[2]});
  });
  EXPECT_EQ(name_error.rfind(temp_path("renamed.csv") + ":", 0), 0u) << name_error;
  EXPECT_NE(name_error.find("part of the sweep named 'renamed', the first part's is '" + config_.name + "'"),
            std::string::npos)
      << name_error;
}

// The part's checksum line as the README gives it: FNV-1a 64 of every other line with its newline.
std::string with_checksum(const std::string& part) {
  std::istringstream in(part);
  uint64_t h = 1469598103934665603ULL;
  std::string line, rest;
  int n = 0;
  while (std::getline(in, line)) {
    if (++n == 2) continue;  // the checksum line itself
    for (unsigned char c : line + "\n") {
      h ^= c;
      h *= 1099511628211ULL;
    }
    rest += line + "\n";
  }
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(h));
  const size_t first = rest.find('\n') + 1;
  return rest.substr(0, first) + "# checksum fnv1a64 " + hex + "\n" + rest.substr(first);
}

// Issue 12: part rows were read with stoi and friends (a bare "stoi" message, values wrapped); a part that
// passes its checksum but holds a value out of range (a hand-made one) is refused naming column and line.
TEST_F(SweepDeterminism, PartRowsAreRangeCheckedBehindTheirChecksum) {
  SweepConfig small = config_;
  small.samples = 3;
  write_part_csv(run_sweep(small, quiet()), temp_path("rows.csv"));
  const std::string part = file_contents(temp_path("rows.csv"));
  ASSERT_EQ(with_checksum(part), part) << "the checksum is the documented one";
  auto merge_error = [&](const std::string& from, const std::string& to) {
    std::string text = part;
    text.replace(text.find(from), from.size(), to);
    std::ofstream(temp_path("bad_rows.csv")) << with_checksum(text);
    try {
      merge_parts({temp_path("bad_rows.csv")});
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string path = temp_path("bad_rows.csv");
  EXPECT_NE(merge_error("\n1,1,2,", "\n2,1,2,").find("solver_idx 2 is out of range (allowed: 0 to 1)"),
            std::string::npos);
  EXPECT_NE(
      merge_error("\n0,0,0,", "\n0,0,4294967296,").find("index 4294967296 is out of range (allowed: 0 to 2)"),
      std::string::npos);
  EXPECT_NE(merge_error("\n0,0,0,1,", "\n0,0,0,7,").find("success 7 is out of range (allowed: 0 to 1)"),
            std::string::npos);
  EXPECT_EQ(merge_error("\n0,0,0,1,", "\n0,0,0,x,").rfind(path + ":", 0), 0u) << "names the part and line";
  // Issue 28: the numbers too. Field `field` of the first row of solver 0, level 0, problem 0 set to `value`.
  const size_t row_at = part.find("\n0,0,0,") + 1;
  const std::string row = part.substr(row_at, part.find('\n', row_at) - row_at);
  auto with_field = [&](size_t field, const std::string& value) {
    std::vector<std::string> f;
    std::stringstream ss(row);
    for (std::string cell; std::getline(ss, cell, ',');) f.push_back(cell);
    f.at(field) = value;
    std::string joined;
    for (const std::string& cell : f) joined += (joined.empty() ? "" : ",") + cell;
    return merge_error("\n" + row + "\n", "\n" + joined + "\n");
  };
  EXPECT_EQ(with_field(4, "0.5"), "no error") << "the helper edits a row that merges";
  EXPECT_NE(with_field(4, "-0.5").find("err3d '-0.5' is negative (allowed: >= 0 or nan)"), std::string::npos);
  EXPECT_NE(with_field(5, "-inf").find("err2d_px '-inf' is negative"), std::string::npos);
  EXPECT_NE(with_field(6, "-1").find("rot_deg '-1' is negative"), std::string::npos);
  EXPECT_NE(with_field(7, "-1e-9").find("trans_pct '-1e-9' is negative"), std::string::npos);
  EXPECT_NE(with_field(9, "nan").find("ms nan is out of range"), std::string::npos);
  EXPECT_NE(with_field(9, "-2").find("ms -2 is out of range"), std::string::npos);
  EXPECT_NE(with_field(10, "-3").find("spread '-3' is negative"), std::string::npos);
  EXPECT_EQ(with_field(5, "inf"), "no error") << "a raw pose may project to infinity";
  EXPECT_EQ(with_field(10, "nan"), "no error") << "no repeats: no spread";
  EXPECT_NE(with_field(13, "-1").find("trans '-1' is negative"), std::string::npos);
  EXPECT_NE(with_field(14, "-0.1").find("add_surf '-0.1' is negative"), std::string::npos);
  EXPECT_NE(with_field(15, "x").find("adds_surf"), std::string::npos);
  EXPECT_NE(with_field(16, "2").find("gross 2 is out of range (allowed: -1 to 1)"), std::string::npos);
  EXPECT_EQ(with_field(14, "inf"), "no error") << "a failure's surface errors are infinite";
  // The same edit without the checksum's update is refused as an edit.
  std::string edited = part;
  edited.replace(edited.find("\n0,0,0,1,"), 9, "\n0,0,0,0,");
  std::ofstream(temp_path("edited.csv")) << edited;
  try {
    merge_parts({temp_path("edited.csv")});
    FAIL() << "merged an edited part";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(":2: the part's checksum does not match"), std::string::npos)
        << e.what();
  }
}

// Issue 28, item 9: every refusal of merge, fed the input it exists to refuse (with the checksum recomputed
// where the check lies behind it), so that removing or weakening any one of them fails here. The refusals of
// rows' numbers are PartRowsAreRangeCheckedBehindTheirChecksum's; of another sweep, name, duplicate shard,
// version 1 part and another build, test_cli's, the test above's and test_plugin's.
TEST_F(SweepDeterminism, EveryRefusalOfMergeIsTestedByTheInputItRefuses) {
  std::string text = kSmallSweep;
  text.replace(text.find("samples = 30"), 12, "samples = 4");
  const std::string both = "[\"ransac-epnp\", \"epnp-all\"]";
  text.replace(text.find(both), both.size(), "[\"epnp-all\"]");
  const SweepConfig small = parse_sweep_config(text, "small.toml");
  ASSERT_EQ(small.solvers.size(), 1u);
  SweepRunOptions opts = quiet();
  const auto part_of = [&](int k, int n) {
    opts.shard_index = k;
    opts.shard_count = n;
    const std::string path = temp_path("m" + std::to_string(k) + "of" + std::to_string(n) + ".csv");
    write_part_csv(run_sweep(small, opts), path);
    return file_contents(path);
  };
  const std::string one = part_of(1, 2), two = part_of(2, 2), three = part_of(2, 3);
  ASSERT_NO_THROW(merge_parts({temp_path("m1of2.csv"), temp_path("m2of2.csv")}));
  int count = 0;
  // The merge of `first` (as written, or edited) with `second`; "" when it merges.
  const auto error_of = [&](const std::string& first, const std::string& second, bool rechecksum = true) {
    const std::string a = temp_path("r" + std::to_string(++count) + "a.csv"),
                      b = temp_path("r" + std::to_string(count) + "b.csv");
    std::ofstream(a) << (rechecksum ? with_checksum(first) : first);
    std::ofstream(b) << second;
    try {
      merge_parts({a, b});
    } catch (const std::runtime_error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  const auto edit = [](std::string text, const std::string& from, const std::string& to) {
    const size_t at = text.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return at == std::string::npos ? text : text.replace(at, from.size(), to);
  };
  const auto expect_refusal = [](const std::string& error, const std::string& needle) {
    EXPECT_NE(error.find(needle), std::string::npos) << "expected '" << needle << "', got: " << error;
  };
  EXPECT_EQ(error_of(one, two), "") << "the helper's files merge";
  expect_refusal(error_of(edit(one, "# checksum fnv1a64 ", "# sum "), two, false),
                 ":2: expected the line '# checksum fnv1a64 HEX'");
  expect_refusal(error_of(edit(one, "solver_idx,", "solver,"), two), "expected the column header");
  expect_refusal(error_of(edit(one, "# seed 99\n", ""), two), "header line '# seed' missing");
  expect_refusal(error_of(edit(one, "# samples 4\n", "# samples four\n"), two), "bad header: ");
  expect_refusal(error_of(edit(one, "# swept noise_px\n", "# swept noise_px\n# digest 0\n"), two),
                 "malformed digest line '# digest 0'");
  expect_refusal(error_of(edit(one, "# swept noise_px\n", "# swept outlier_ratio\n"), two),
                 "header line '# swept outlier_ratio' does not match the embedded config");
  expect_refusal(error_of(edit(one, "# shard 1/2\n", "# shard 3/2\n"), two),
                 "--shard must be K/N with 1 <= K <= N <= 2147483647, got '3/2'");
  expect_refusal(error_of(one, three), "shard 2/3 does not match the other parts' shard count 2");
  expect_refusal(error_of(edit(one, "# swept noise_px\n", "# swept noise_px\n# note 0 7 x\n"), two),
                 "malformed note line '# note 0 7 x'");
  EXPECT_EQ(error_of(two, with_checksum(edit(one, "# swept noise_px\n", "# swept noise_px\n# note 0 1 b\n"))),
            "")
      << "a note in one part alone is that level's note";
  expect_refusal(error_of(edit(two, "# swept noise_px\n", "# swept noise_px\n# note 0 1 a\n"),
                          with_checksum(edit(one, "# swept noise_px\n", "# swept noise_px\n# note 0 1 b\n"))),
                 "solver note of solver 0, level 1 differs between parts");
  // Rows: too few fields; a problem of the other shard; one missing in the middle and one at the end.
  const size_t row_at = one.find("\n0,0,0,") + 1;
  const std::string row = one.substr(row_at, one.find('\n', row_at) - row_at);
  expect_refusal(error_of(edit(one, row + "\n", "0,0,0,1\n"), two), "expected 17 fields, got 4");
  expect_refusal(error_of(edit(one, "\n0,0,0,", "\n0,0,1,"), two), "problem 1 does not belong to shard 1/2");
  expect_refusal(error_of(edit(one, row + "\n", ""), two), "merge: problem 0 missing or doubled");
  const size_t last_at = two.find("\n0,1,3,") + 1;
  const std::string last = two.substr(last_at, two.find('\n', last_at) + 1 - last_at);
  expect_refusal(error_of(edit(two, last, ""), one),
                 "merge: a solver and level holds 3 problems, expected 4");
  // Files that are not there, or none.
  try {
    merge_parts({});
    ADD_FAILURE() << "merged no parts";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "merge: no part files given");
  }
  try {
    merge_parts({temp_path("nowhere.csv")});
    ADD_FAILURE() << "merged a missing file";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("nowhere.csv: cannot open part file"), std::string::npos)
        << e.what();
  }
}

// NAME+lm refines the estimates of NAME when both are in one sweep with the same options (no recomputation):
// every number equal to NAME+lm swept alone, at every thread count; with options of its own it computes its
// base itself, equally.
// kSmallSweep's text with `solvers` for its solvers array and `extra` after it, at 12 samples a level.
std::string small_sweep_text(const std::string& solvers, const std::string& extra = "") {
  std::string text = kSmallSweep;
  const std::string both = "[\"ransac-epnp\", \"epnp-all\"]";
  text.replace(text.find(both), both.size(), solvers);
  text.replace(text.find("samples = 30"), 12, "samples = 12");
  return text + extra;
}

TEST_F(SweepDeterminism, NameLmRefinesTheEstimatesOfNameInTheSameSweep) {
  const auto with_solvers = [&](const std::string& solvers, const std::string& extra = "") {
    return parse_sweep_config(small_sweep_text(solvers, extra), "small.toml");
  };
  const SweepConfig together =
      with_solvers("[\"ransac-epnp\", \"epnp-all\", \"ransac-epnp+lm\", \"epnp-all+lm\"]");
  const SweepConfig alone = with_solvers("[\"ransac-epnp+lm\", \"epnp-all+lm\"]");
  const SweepConfig own =
      with_solvers("[\"ransac-epnp\", \"ransac-epnp+lm\"]",
                   "[solver_options.\"ransac-epnp+lm\"]\niterations = 100\nlm_scale_px = 3\n");
  SweepRunOptions one = quiet(), two = quiet();
  one.threads = 1;
  two.threads = 2;
  two.chunk = 5;
  const SweepResults a = run_sweep(together, two), b = run_sweep(alone, one), c = run_sweep(own, one);
  const SweepConfig own_alone = with_solvers(
      "[\"ransac-epnp+lm\"]", "[solver_options.\"ransac-epnp+lm\"]\niterations = 100\nlm_scale_px = 3\n");
  const SweepResults d = run_sweep(own_alone, two);
  const auto expect_same = [](const std::vector<SampleResult>& x, const std::vector<SampleResult>& y) {
    ASSERT_EQ(x.size(), y.size());
    for (size_t i = 0; i < x.size(); ++i) {
      EXPECT_EQ(x[i].index, y[i].index);
      EXPECT_EQ(x[i].success, y[i].success) << i;
      EXPECT_EQ(x[i].errors.err3d, y[i].errors.err3d) << i;
      EXPECT_EQ(x[i].errors.rot_deg, y[i].errors.rot_deg) << i;
      EXPECT_EQ(x[i].inliers, y[i].inliers) << i;
      EXPECT_EQ(x[i].invalid, y[i].invalid) << i;
    }
  };
  for (int l = 0; l < together.num_levels(); ++l) {
    expect_same(a.results[2][l], b.results[0][l]);  // ransac-epnp+lm
    expect_same(a.results[3][l], b.results[1][l]);  // epnp-all+lm
    expect_same(c.results[1][l], d.results[0][l]);  // with options of its own
  }
}

// A labelled entry runs its solver with the entry's options under its label: one sweep holds a solver twice,
// each row as that solver with those options alone, and NAME+lm reuses the estimates of the entry of NAME
// whose options are its own, whatever the labels.
TEST_F(SweepDeterminism, LabelledEntriesRunTheirSolverWithTheirOptions) {
  const auto sweep = [&](const std::string& solvers, const std::string& extra = "") {
    return parse_sweep_config(small_sweep_text(solvers, extra), "small.toml");
  };
  const SweepConfig labelled = sweep(
      "[\"ransac-epnp\", {label = \"ransac-epnp@500\", solver = \"ransac-epnp\", iterations = 500}, "
      "{label = \"lm@500\", solver = \"ransac-epnp+lm\", iterations = 500}]");
  EXPECT_EQ(labelled.solvers, (std::vector<std::string>{"ransac-epnp", "ransac-epnp@500", "lm@500"}));
  EXPECT_EQ(labelled.solver_name("ransac-epnp@500"), "ransac-epnp");
  EXPECT_EQ(labelled.solver_name("ransac-epnp"), "ransac-epnp");
  EXPECT_EQ(labelled.solver_params("ransac-epnp@500").values.at("iterations"), "500");
  EXPECT_EQ(refined_bases(labelled, quiet()), (std::vector<int>{-1, -1, 1}));
  const SweepConfig plain =
      sweep("[\"ransac-epnp\"]", "[solver_options.\"ransac-epnp\"]\niterations = 500\n");
  const SweepConfig plain_lm =
      sweep("[\"ransac-epnp+lm\"]", "[solver_options.\"ransac-epnp+lm\"]\niterations = 500\n");
  SweepRunOptions two = quiet();
  two.threads = 2;
  const SweepResults all = run_sweep(labelled, two), one = run_sweep(plain, two),
                     lm = run_sweep(plain_lm, two);
  for (int l = 0; l < labelled.num_levels(); ++l) {
    ASSERT_EQ(all.results[1][l].size(), one.results[0][l].size());
    for (size_t i = 0; i < one.results[0][l].size(); ++i) {
      EXPECT_EQ(all.results[1][l][i].errors.err3d, one.results[0][l][i].errors.err3d) << i;
      EXPECT_EQ(all.results[2][l][i].errors.err3d, lm.results[0][l][i].errors.err3d) << i;
    }
  }
  const std::string csv = summary_csv_text(summary_rows(all));
  EXPECT_NE(csv.find("\nransac-epnp@500,"), std::string::npos) << csv;
  EXPECT_NE(csv.find("\nlm@500,"), std::string::npos) << csv;
  // A plain entry with its options in the entry is the [solver_options] form: the same sweep.
  EXPECT_EQ(sweep("[{solver = \"ransac-epnp\", iterations = 500}]").fingerprint(), plain.fingerprint());
  // The label is part of what the sweep is; plain configs keep the fingerprints they had.
  EXPECT_NE(sweep("[{label = \"x@500\", solver = \"ransac-epnp\", iterations = 500}]").fingerprint(),
            plain.fingerprint());
  // --solver keeps a labelled entry with its solver and options.
  const SweepConfig only = with_only_solvers(labelled, {"ransac-epnp@500"});
  EXPECT_EQ(only.solvers, (std::vector<std::string>{"ransac-epnp@500"}));
  EXPECT_EQ(only.solver_name("ransac-epnp@500"), "ransac-epnp");
  EXPECT_EQ(only.fingerprint(), with_only_solvers(labelled, {"ransac-epnp@500"}).fingerprint());
  EXPECT_EQ(parse_sweep_config(only.toml_text, "only.toml").fingerprint(), only.fingerprint());

  const auto with = [](const std::string& solvers, const std::string& extra = "") {
    return small_sweep_text(solvers, extra);
  };
  expect_config_error(with("[{label = \"a\"}]"), "must name its solver");
  expect_config_error(with("[{label = 3, solver = \"ransac-epnp\"}]"), "must be a string");
  expect_config_error(with("[\"ransac-epnp\", {label = \"ransac-epnp\", solver = \"magsac\"}]"),
                      "listed twice");
  expect_config_error(with("[{label = \"x+lm\", solver = \"ransac-epnp\"}]"), "no refinement");
  expect_config_error(with("[{label = \"a\", solver = \"ransac-epnp\", iterations = 5}]",
                           "[solver_options.a]\niterations = 6\n"),
                      "give them in one place");
  expect_config_error(with("[3]"), "solver names (strings) or entries");
}

// `extends`: a config is its parents' keys (merged in order, tables key by key) with its own over them; the
// sweep it gives is the one its resolved text gives, which is what a part file carries.
TEST(SweepConfig, ExtendsMergesParentsAndRefusesCycles) {
  namespace fs = std::filesystem;
  const fs::path dir = temp_path("extends");
  fs::create_directories(dir / "sub");
  const auto write = [&](const std::string& name, const std::string& text) {
    std::ofstream((dir / name).string()) << text;
    return (dir / name).string();
  };
  write("base.toml", small_sweep_text("[\"ransac-epnp\", \"epnp-all\"]",
                                      "[solver_options.ransac-epnp]\niterations = 50\n"));
  write("scene.toml",
        "[scene]\nname = \"box12\"\n[scene.object]\nshape = \"box\"\nhalf_extents = [1.0, 0.5, "
        "0.25]\n[scene.keypoints]\nlaw = \"farthest_point\"\ncount = 12\n");
  // An override of one key: the same sweep as the full copy with that key changed.
  const std::string child = write("sub/child.toml", "extends = \"../base.toml\"\nseed = 7\n");
  std::string copy =
      small_sweep_text("[\"ransac-epnp\", \"epnp-all\"]", "[solver_options.ransac-epnp]\niterations = 50\n");
  copy.replace(copy.find("seed = 99"), 9, "seed = 7");
  const SweepConfig c = load_sweep_config(child);
  EXPECT_EQ(c.fingerprint(), parse_sweep_config(copy, "copy.toml").fingerprint());
  EXPECT_EQ(c.name, "child") << "a name is never inherited";
  EXPECT_EQ(parse_sweep_config(c.toml_text, "part").fingerprint(), c.fingerprint()) << c.toml_text;
  // Tables merged key by key; a solver list of its own keeps only its solvers' inherited options.
  const SweepConfig t = load_sweep_config(
      write("table.toml", "extends = \"base.toml\"\nsolvers = [\"epnp-all\"]\n[sweep]\nvalues = [5]\n"));
  EXPECT_EQ(t.axis.values, std::vector<double>{5});
  EXPECT_EQ(t.base.outlier_ratio, 0.2);
  EXPECT_EQ(t.solvers, std::vector<std::string>{"epnp-all"});
  EXPECT_TRUE(t.solver_options.empty());
  // A chain, and a list of parents (a scene file among them), merged in order.
  const SweepConfig chain =
      load_sweep_config(write("chain.toml", "extends = \"sub/child.toml\"\nsamples = 3\n"));
  EXPECT_EQ(chain.seed, 7u);
  EXPECT_EQ(chain.samples, 3);
  const SweepConfig scene =
      load_sweep_config(write("scene_child.toml", "extends = [\"base.toml\", \"scene.toml\"]\n"));
  EXPECT_EQ(scene.base.scene.name, "box12");
  EXPECT_EQ(scene.base.scene.keypoints.size(), 12u);
  // A sweep over another variable replaces the parent's [sweep] whole.
  const SweepConfig other = load_sweep_config(write(
      "other.toml",
      "extends = \"base.toml\"\n[sweep]\nvariable = \"outlier_ratio\"\nvalues = [0.1]\nnoise_px = 2\n"));
  EXPECT_EQ(other.axis.variable, SweepVariable::kOutliers);
  EXPECT_EQ(other.base.noise_px, 2);
  // Cycles, missing parents and bad values are refused, naming the file.
  write("a.toml", "extends = \"b.toml\"\n");
  write("b.toml", "extends = \"a.toml\"\n");
  const auto refused = [&](const std::string& path, const std::string& needle) {
    try {
      load_sweep_config(path);
      ADD_FAILURE() << path << " was accepted";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  refused((dir / "a.toml").string(), "makes a cycle");
  refused(write("self.toml", "extends = \"self.toml\"\n"), "makes a cycle");
  refused(write("missing.toml", "extends = \"nope.toml\"\n"), "nope.toml");
  refused(write("number.toml", "extends = 3\n"), "must be a file name or a list of them");
  refused(write("empty.toml", "extends = []\n"), "names no file");
  expect_config_error("extends = \"base.toml\"\n", "resolved only for a config read from a file");
}

TEST(SweepConfig, IntegersKeepTheirRangeAndNamesArePlain) {
  const std::string ok = kSmallSweep;
  auto with = [&](const std::string& from, const std::string& to) {
    std::string text = ok;
    return text.replace(text.find(from), from.size(), to);
  };
  expect_config_error(with("samples = 30", "samples = 20000000"),
                      "key 'samples' 20000000 is out of range (allowed: 1 to 10000000)");
  expect_config_error(with("samples = 30", "samples = 30\ncluster_size = 4294967496"),
                      "key 'cluster_size' 4294967496 is out of range (allowed: 1 to 10000)");
  expect_config_error(with("samples = 30", "samples = 30\nrepeats = 4294967297"),
                      "key 'repeats' 4294967297 is out of range (allowed: 1 to 100)");
  expect_config_error(with("seed = 99", "seed = -1"), "key 'seed' -1 is out of range");
  expect_config_error(with("name = \"small\"", "name = \"../small\""),
                      "name '../small' holds a path separator");
  expect_config_error(with("name = \"small\"", "name = \"\""), "name '' is empty");
  // Results are kept in memory: samples x levels x solvers is bounded too.
  std::string many = with("values = [0, 10]", "values = [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10]");
  many = many.replace(many.find("samples = 30"), 12, "samples = 10000000");
  expect_config_error(many, "results, more than 100000000");
}

// Found by fuzz (F2): a name holding a line break went into a part file's "# name" header line, where the
// break ended the line and the rest read as another header. The config refuses it, naming the character.
TEST(SweepConfig, NamesAreOneLineOfPrintableCharacters) {
  std::string text = kSmallSweep;
  const std::string from = "name = \"small\"";
  for (const auto& [name, shown] :
       std::vector<std::pair<std::string, std::string>>{{"\"tiny\\n# shard 2\"", "'\\n'"},
                                                        {"\"\"\"\ntiny\nx\"\"\"", "'\\n'"},
                                                        {"\"a\\tb\"", "'\\t'"},
                                                        {"\"a\\u007fb\"", "'\\x7f'"}})
    expect_config_error(
        std::string(text).replace(text.find(from), from.size(), "name = " + name),
        "holds a control character (" + shown + "): a name is one line of printable characters");
}

// Found by fuzz (seed 1 of .ci/run): a solver name with a line break was accepted, and the summary CSV of
// that config did not read back (the name is a cell of every row). The config refuses it.
TEST(SweepConfig, SolverNamesAreOneLineOfPrintableCharacters) {
  const std::string text = kSmallSweep;
  const size_t at = text.find("solvers = [\"");
  ASSERT_NE(at, std::string::npos);
  const std::string broken = std::string(text).insert(at + std::string("solvers = [\"").size(), "r\\n");
  expect_config_error(broken,
                      "holds a control character ('\\n'): a solver name is one line of printable characters");
  // Found by .ci/run's fuzz run, seed 1 (fuzz/corpus/fuzz_sweep_toml/solver_name_starting_with_hash.toml): a
  // solver name starting with '#' made every row of that solver a comment line of the summary CSV.
  const std::string hashed = std::string(text).insert(at + std::string("solvers = [\"").size(), "#");
  expect_config_error(hashed, "starts with '#', which makes its summary rows comment lines of the CSV");
}

// Found by fuzz (F3): levels that differ but print equal at the summary CSV's 9 significant digits gave a
// summary CSV that `compare` refused as holding a second row of the same level. The config refuses them.
TEST_F(SweepDeterminism, LevelsThatPrintEqualInTheSummaryAreRefusedAndDistinctOnesReadBack) {
  auto with_values = [](const std::string& values) {
    std::string text = kSmallSweep;
    const std::string from = "values = [0, 10]";
    return text.replace(text.find(from), from.size(), "values = " + values);
  };
  expect_config_error(
      with_values("[0.1, 0.5, 0.10000000001]"),
      "sweep.values 0.10000000000000001 (level 0) and 0.10000000001000001 (level 2) are one level in "
      "the summary CSV, which keeps 9 significant digits (0.1 and 0.1)");
  expect_config_error(with_values("[5, 5]"), "(level 0) and 5 (level 1) are one level");
  expect_config_error(with_values("[0.0, -0.0]"), "keeps 9 significant digits (0 and -0)");
  // Levels one unit apart in the 9th digit are two rows of a summary CSV that reads back and compares.
  SweepConfig c = parse_sweep_config(with_values("[0.1, 0.100000001]"), "close.toml");
  c.samples = 3;
  c.solvers = {"epnp-all"};
  write_summary_csv(run_sweep(c, quiet()), temp_path("close.csv"));
  const SummaryTable table = read_summary_csv(temp_path("close.csv"));
  ASSERT_EQ(table.rows.size(), 2u);
  EXPECT_NE(table.rows[0].noise_px, table.rows[1].noise_px);
  EXPECT_TRUE(compare_summary_files(temp_path("close.csv"), temp_path("close.csv"), CompareOptions{}).ok());
}

TEST_F(SweepDeterminism, SummarySaysWhichAxisWasSweptAndReadsFilesWithoutTheColumn) {
  const SweepResults r = run_sweep(config_, quiet());
  ASSERT_EQ(r.levels.size(), 2u);
  EXPECT_EQ(r.levels[1].noise_px, 10);  // each level's options travel with the results
  EXPECT_EQ(r.levels[1].outlier_ratio, 0.2);
  write_summary_csv(r, temp_path("swept.csv"));
  const SummaryTable table = read_summary_csv(temp_path("swept.csv"));
  EXPECT_EQ(table.columns, summary_columns());
  ASSERT_EQ(table.rows.size(), 4u);
  for (const SummaryRow& row : table.rows) EXPECT_EQ(row.swept, "noise_px");
  // A summary from before the swept column: the axis is the one that varies.
  std::ofstream(temp_path("old.csv"))
      << "solver,corr_type,preset,noise_px,outlier_ratio,failure_rate,err3d_mean,"
         "err3d_median\nx,point,paper,5,0,0,1,1\nx,point,paper,5,0.5,0,1,1\n";
  for (const SummaryRow& row : read_summary_csv(temp_path("old.csv")).rows)
    EXPECT_EQ(row.swept, "outlier_ratio");
}

TEST(Tuning, TheSolverIsStatelessAndTheSweepTunesThroughTheRegistry) {
  register_all_solvers();
  const SolverInfo& info = SolverRegistry::instance().info("ransac-epnp-tuned");
  ASSERT_TRUE(info.tune);
  EXPECT_FALSE(info.learned);
  EXPECT_FALSE(SolverRegistry::instance().info("ransac-epnp").tune);
  EXPECT_FALSE(SolverRegistry::instance().info("ransac-epnp-tuned+lm").learned);
  GeneratorOptions level;
  level.noise_px = 2;
  level.outlier_ratio = 0.1;
  SolverParams params;
  params.values["tuning_samples"] = "4";
  const LevelTuning tuning = info.tune(params, level, 11, 1);
  EXPECT_EQ(tuning.solver, "ransac-epnp");
  EXPECT_EQ(tuning.note.rfind("iterations=" + tuning.params.values.at("iterations") +
                                  ";reprojection_px=" + tuning.params.values.at("reprojection_px") + ";bad=",
                              0),
            0u)
      << tuning.note;
  EXPECT_NE(tuning.note.find("/4;default_bad="), std::string::npos) << tuning.note;
  EXPECT_NO_THROW(SolverRegistry::instance().make(tuning.solver, tuning.params));
  // The same level and seed give the same choice whatever the thread count.
  EXPECT_EQ(info.tune(params, level, 11, 2).note, tuning.note);
}

TEST(Metrics, QuantileIsType7) {
  EXPECT_DOUBLE_EQ(quantile({4, 1, 3, 2}, 0.25), 1.75);
  EXPECT_DOUBLE_EQ(quantile({4, 1, 3, 2}, 0.5), 2.5);
  EXPECT_DOUBLE_EQ(quantile({5}, 0.75), 5);
  EXPECT_TRUE(std::isnan(quantile({}, 0.5)));
}

TEST(Metrics, FailuresAreExcludedOrScoredAsTheFallbackPose) {
  std::vector<SampleResult> r(4);
  for (int i = 0; i < 4; ++i) {
    r[i].index = i;
    r[i].success = i != 3;
    r[i].errors.err3d = 0.01 * (i + 1);
    r[i].errors.err2d_px = 1;
  }
  r[3].errors.err3d = 10;  // what the fallback pose scored
  const LevelSummary ex = summarize(r, FailurePolicy::kExclude);
  EXPECT_EQ(ex.samples, 4);
  EXPECT_EQ(ex.failures, 1);
  EXPECT_DOUBLE_EQ(ex.err3d_mean, 0.02);
  EXPECT_DOUBLE_EQ(ex.add_01d, 0.75);  // the failure is a miss
  const LevelSummary fb = summarize(r, FailurePolicy::kFallback);
  EXPECT_DOUBLE_EQ(fb.err3d_mean, (0.01 + 0.02 + 0.03 + 10) / 4);
  EXPECT_DOUBLE_EQ(fb.add_01d, 0.75);
}

// Issue 24, the planar ambiguity: a square target of half-size 1 on the optical axis at depth `depth`, tilted
// by theta about the camera's x axis. The line of sight is the optical axis and the normal the object's z, so
// the mirror rotation is diag(1, 1, -1) Rx(theta) diag(1, 1, -1) = Rx(-theta): the same tilt the other way.
Problem tilted_square(double theta, double depth = 20.0) {
  Problem p;
  p.keypoints_obj = {{-1, -1, 0}, {1, -1, 0}, {1, 1, 0}, {-1, 1, 0}};
  p.diameter = 2 * std::sqrt(2.0);
  p.cam_from_obj.R = Eigen::AngleAxisd(theta, Eigen::Vector3d::UnitX()).toRotationMatrix();
  p.cam_from_obj.t = Eigen::Vector3d(0, 0, depth);
  return p;
}

double reprojection_px(const Problem& p, const Pose& pose) {
  double e = 0;
  for (const Eigen::Vector3d& X : p.keypoints_obj)
    e += (p.camera.project(pose.apply(X)) - p.camera.project(p.cam_from_obj.apply(X))).norm();
  return e / p.num_keypoints();
}

TEST(Metrics, PlanarMirrorPoseOfAKnownTilt) {
  const double theta = 0.6;
  const Problem p = tilted_square(theta);
  Pose m;
  ASSERT_TRUE(planar_mirror_pose(p, &m));
  const Eigen::Matrix3d expected = Eigen::AngleAxisd(-theta, Eigen::Vector3d::UnitX()).toRotationMatrix();
  EXPECT_LT((m.R - expected).norm(), 1e-12) << m.R;
  // By symmetry about the y-z plane the translation stays on it, near the target's centre. The mirror pose
  // is 0.4 diameters from the truth yet explains its projections almost as well: 2.27 px (measured) for a
  // target 80 px wide, and the error is of second order in the target's size over its depth: at twice the
  // depth a quarter (0.57 px).
  EXPECT_NEAR(m.t.x(), 0, 1e-12);
  EXPECT_LT((m.t - p.cam_from_obj.t).norm(), 0.1) << m.t.transpose();
  EXPECT_NEAR(p.pose_distance(m, p.cam_from_obj), 0.40, 0.01);
  EXPECT_NEAR(reprojection_px(p, m), 2.27, 0.01);
  const Problem far = tilted_square(theta, 40.0);
  Pose mf;
  ASSERT_TRUE(planar_mirror_pose(far, &mf));
  EXPECT_NEAR(reprojection_px(far, mf) / reprojection_px(p, m), 0.25, 0.01);
  // The truth tilted by 0.2 rad, a sixth of the mirror's 1.2, with the truth's translation, fits worse
  // (3.83 px).
  Pose wrong = p.cam_from_obj;
  wrong.R = Eigen::AngleAxisd(theta - 0.2, Eigen::Vector3d::UnitX()).toRotationMatrix();
  EXPECT_LT(reprojection_px(p, m), reprojection_px(p, wrong));
  // Off the axis, in general position: the mirror normal is the truth's rotated by 180 degrees about the
  // line of sight to the centre, and R' is a rotation.
  Problem off = tilted_square(0.3);
  off.cam_from_obj.R = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 0.5).normalized()).toRotationMatrix();
  off.cam_from_obj.t = Eigen::Vector3d(3, -2, 20);
  Pose mo;
  ASSERT_TRUE(planar_mirror_pose(off, &mo));
  const Eigen::Vector3d v = off.cam_from_obj.t.normalized(), n = off.cam_from_obj.R.col(2);
  EXPECT_LT((mo.R.col(2) - (2 * n.dot(v) * v - n)).norm(), 1e-12);
  EXPECT_NEAR(mo.R.determinant(), 1.0, 1e-12);
  EXPECT_LT((mo.R.transpose() * mo.R - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  EXPECT_LT(reprojection_px(off, mo), 5.0);
  // Facing the camera the two coincide.
  Problem facing = tilted_square(0.0);
  ASSERT_TRUE(planar_mirror_pose(facing, &mo));
  EXPECT_LT((mo.R - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  // The 8 corners of a box are no planar target; 4 collinear points have no plane.
  Problem box = tilted_square(theta);
  box.keypoints_obj.push_back({0, 0, 1});
  EXPECT_FALSE(planar_mirror_pose(box, &mo));
  Problem line = tilted_square(theta);
  line.keypoints_obj = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {3, 0, 0}};
  EXPECT_FALSE(planar_mirror_pose(line, &mo));
}

// A solve that returned `pose`.
Estimate estimate(const Pose& pose) {
  Estimate e;
  e.success = true;
  e.R = pose.R;
  e.t = pose.t;
  return e;
}

TEST(Metrics, FlippedMarksEstimatesNearerTheMirrorPose) {
  const Problem p = tilted_square(0.6, 10.0);
  Pose mirror;
  ASSERT_TRUE(planar_mirror_pose(p, &mirror));
  Pose near_truth = p.cam_from_obj;
  near_truth.t.x() += 0.01;
  Pose near_mirror = mirror;
  near_mirror.t.y() += 0.01;
  const SampleResult a = score(p, estimate(mirror), 0, FailurePolicy::kExclude);
  const SampleResult b = score(p, estimate(near_mirror), 1, FailurePolicy::kExclude);
  const SampleResult c = score(p, estimate(near_truth), 2, FailurePolicy::kExclude);
  const SampleResult d = score(p, Estimate{}, 3, FailurePolicy::kFallback);
  EXPECT_EQ(a.flipped, 1);
  EXPECT_EQ(b.flipped, 1);
  EXPECT_EQ(c.flipped, 0);
  EXPECT_EQ(d.flipped, -1);  // a failure is not judged, not even its fallback pose
  // The fraction of the solved problems: 2 of 3, whatever the policy.
  EXPECT_DOUBLE_EQ(summarize({a, b, c, d}, FailurePolicy::kExclude).flipped, 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(summarize({a, b, c, d}, FailurePolicy::kFallback).flipped, 2.0 / 3.0);
  EXPECT_TRUE(std::isnan(summarize({d}, FailurePolicy::kExclude).flipped));
  // Not a planar target: not judged.
  Problem box = p;
  box.keypoints_obj.push_back({0, 0, 1});
  const SampleResult e = score(box, estimate(mirror), 0, FailurePolicy::kExclude);
  EXPECT_EQ(e.flipped, -1);
  EXPECT_TRUE(std::isnan(summarize({e}, FailurePolicy::kExclude).flipped));
}

// A flip is an estimate near the mirror pose (within kFlipBound) and nearer it than the truth; an
// estimate far from both is a gross error, whichever of the two it is nearer, and so is any estimate of a
// solid beyond kGrossBound.
TEST(Metrics, GrossErrorsAreNotFlips) {
  const Problem p = tilted_square(0.6, 10.0);
  Pose mirror;
  ASSERT_TRUE(planar_mirror_pose(p, &mirror));
  const SampleResult at_mirror = score(p, estimate(mirror), 0, FailurePolicy::kExclude);
  EXPECT_GT(at_mirror.errors.err3d, kGrossBound) << "the mirror pose is far from the truth";
  EXPECT_EQ(at_mirror.flipped, 1);
  EXPECT_EQ(at_mirror.gross, 0);
  // The mirror pose moved by a diameter: nearer the mirror than the truth (flipped by the rule of before),
  // but near neither.
  Pose far = mirror;
  far.t += Eigen::Vector3d(p.diameter, 0, 0);
  ASSERT_LT(p.pose_distance(far, mirror), p.pose_distance(far, p.cam_from_obj));
  ASSERT_GT(p.pose_distance(far, mirror), kFlipBound);
  const SampleResult lost = score(p, estimate(far), 1, FailurePolicy::kExclude);
  EXPECT_EQ(lost.flipped, 0);
  EXPECT_EQ(lost.gross, 1);
  Pose near_truth = p.cam_from_obj;
  near_truth.t.x() += 0.01;
  const SampleResult good = score(p, estimate(near_truth), 2, FailurePolicy::kExclude);
  EXPECT_EQ(good.flipped, 0);
  EXPECT_EQ(good.gross, 0);
  const SampleResult failed = score(p, Estimate{}, 3, FailurePolicy::kFallback);
  EXPECT_EQ(failed.gross, -1);
  for (FailurePolicy policy : {FailurePolicy::kExclude, FailurePolicy::kFallback}) {
    const LevelSummary s = summarize({at_mirror, lost, good, failed}, policy);
    EXPECT_DOUBLE_EQ(s.flipped, 1.0 / 3.0);
    EXPECT_DOUBLE_EQ(s.gross, 1.0 / 3.0);
  }
  // A solid: never flipped, gross beyond kGrossBound (err3d 0.1 is a miss of add_01d, so gross).
  Problem box = p;
  box.keypoints_obj.push_back({0, 0, 1});
  Pose off = box.cam_from_obj;
  off.t.x() += 0.5 * box.diameter;
  const SampleResult solid = score(box, estimate(off), 0, FailurePolicy::kExclude);
  EXPECT_EQ(solid.flipped, -1);
  EXPECT_EQ(solid.gross, 1);
  const SampleResult fine = score(box, estimate(box.cam_from_obj), 1, FailurePolicy::kExclude);
  EXPECT_EQ(fine.gross, 0);
  const LevelSummary s = summarize({solid, fine}, FailurePolicy::kExclude);
  EXPECT_DOUBLE_EQ(s.gross, 0.5);
  EXPECT_TRUE(std::isnan(s.flipped));
  // Unknown (a part of before the column) is never counted as 0.
  SampleResult unknown = fine;
  unknown.gross = -1;
  EXPECT_TRUE(std::isnan(summarize({solid, unknown}, FailurePolicy::kExclude).gross));
  EXPECT_TRUE(std::isnan(summarize({failed}, FailurePolicy::kFallback).gross)) << "nothing solved";
}

// The rotation and translation statistics: mean, median and 90th percentile (type 7) over the problems the
// policy scores.
TEST(Metrics, RotationAndTranslationStatistics) {
  std::vector<SampleResult> r(11);
  for (int i = 0; i < 11; ++i) {
    r[i].index = i;
    r[i].success = i != 10;
    r[i].errors.rot_deg = i;
    r[i].errors.trans = 0.1 * i;
    r[i].errors.trans_pct = 2.0 * i;
  }
  const LevelSummary ex = summarize(r, FailurePolicy::kExclude);  // 0 .. 9
  EXPECT_DOUBLE_EQ(ex.rot_deg_mean, 4.5);
  EXPECT_DOUBLE_EQ(ex.rot_deg_median, 4.5);
  EXPECT_DOUBLE_EQ(ex.rot_deg_p90, 8.1);
  EXPECT_NEAR(ex.trans_mean, 0.45, 1e-12);
  EXPECT_NEAR(ex.trans_median, 0.45, 1e-12);
  EXPECT_NEAR(ex.trans_p90, 0.81, 1e-12);
  EXPECT_DOUBLE_EQ(ex.trans_pct_mean, 9.0);
  EXPECT_DOUBLE_EQ(ex.trans_pct_p90, 16.2);
  const LevelSummary fb = summarize(r, FailurePolicy::kFallback);  // 0 .. 10
  EXPECT_DOUBLE_EQ(fb.rot_deg_mean, 5.0);
  EXPECT_DOUBLE_EQ(fb.rot_deg_p90, 9.0);
  EXPECT_NEAR(fb.trans_median, 0.5, 1e-12);
  // An unknown absolute translation (a part of before the column) leaves its statistics unknown.
  r[4].errors.trans = std::numeric_limits<double>::quiet_NaN();
  const LevelSummary part = summarize(r, FailurePolicy::kExclude);
  EXPECT_TRUE(std::isnan(part.trans_mean));
  EXPECT_TRUE(std::isnan(part.trans_median));
  EXPECT_TRUE(std::isnan(part.trans_p90));
  EXPECT_DOUBLE_EQ(part.trans_pct_mean, 9.0);
}

TEST(Metrics, SurfacePointsAreFixedAndOnTheSurface) {
  for (const std::string& name : scene_names()) {
    const Scene scene = named_scene(name);
    const std::vector<Eigen::Vector3d> a = surface_points(scene.object), b = surface_points(scene.object);
    ASSERT_EQ(a.size(), static_cast<size_t>(kSurfacePoints));
    EXPECT_EQ(a, b) << name;
    const Eigen::Vector3d& h = scene.object.half_extents;
    for (const Eigen::Vector3d& x : a) {
      if (scene.object.shape == ObjectShape::kSphere) {
        EXPECT_NEAR(x.norm(), h.x(), 1e-12);
      } else {
        // A box or plane: inside, and on a face (a plane's only face is z = 0).
        EXPECT_LE(x.cwiseAbs().maxCoeff(), h.maxCoeff() + 1e-12);
        EXPECT_NEAR(((x.cwiseAbs() - h).cwiseAbs().minCoeff()), 0.0, 1e-12) << name << " " << x.transpose();
      }
    }
  }
  // The k-d tree finds the nearest point as a scan does.
  const std::vector<Eigen::Vector3d> points = surface_points(named_scene("reference").object);
  const ObjectSurface surface(points);
  Rng rng(7);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d q(rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-2, 2));
    double best = std::numeric_limits<double>::infinity();
    for (const Eigen::Vector3d& x : points) best = std::min(best, (q - x).squaredNorm());
    EXPECT_EQ(surface.nearest_distance(q), std::sqrt(best)) << q.transpose();
  }
}

// ADD and ADD-S on the paper's sphere: a shift moves every surface point by it; a spin about the centre moves
// ADD but not ADD-S beyond the points' spacing, the symmetry ADD-S forgives.
TEST(Metrics, AddAndAddSOnTheSurface) {
  const Scene scene = named_scene("paper");
  const ObjectSurface surface(surface_points(scene.object));
  Problem p;
  p.keypoints_obj = scene.keypoints;
  p.diameter = scene.diameter();
  p.cam_from_obj.R = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  p.cam_from_obj.t = {0.5, -0.2, 6};
  const SurfaceErrors exact = surface_errors(p, p.cam_from_obj, surface);
  EXPECT_LT(exact.add, 1e-12);  // R^T R is I to rounding
  EXPECT_LT(exact.adds, 1e-12);
  Pose shifted = p.cam_from_obj;
  shifted.t.x() += 0.2;
  const SurfaceErrors s = surface_errors(p, shifted, surface);
  EXPECT_NEAR(s.add, 0.1, 1e-12);
  EXPECT_LE(s.adds, s.add);
  Pose spun = p.cam_from_obj;
  spun.R = p.cam_from_obj.R * Eigen::AngleAxisd(1.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const SurfaceErrors r = surface_errors(p, spun, surface);
  EXPECT_GT(r.add, 0.3);
  EXPECT_LT(r.adds, 0.05);  // the spacing of 512 points on the unit sphere, over its diameter
  EXPECT_TRUE(std::isnan(surface_errors(p, spun, ObjectSurface()).add));
  // Through score() and summarize(): accuracy below kAddThreshold and the AUC over all samples, a failure a
  // miss, the AUC the exact integral: mean of max(0, 1 - e / 0.1).
  Pose small = p.cam_from_obj;
  small.t.x() += 0.05;  // ADD 0.025
  const std::vector<SampleResult> level = {
      score(p, estimate(p.cam_from_obj), 0, FailurePolicy::kExclude, surface),
      score(p, estimate(small), 1, FailurePolicy::kExclude, surface),
      score(p, estimate(spun), 2, FailurePolicy::kExclude, surface),
      score(p, Estimate{}, 3, FailurePolicy::kExclude, surface)};
  EXPECT_TRUE(std::isinf(level[3].surface.add));
  const LevelSummary m = summarize(level, FailurePolicy::kExclude);
  EXPECT_DOUBLE_EQ(m.add_surf_01d, 2.0 / 4.0);
  EXPECT_DOUBLE_EQ(m.adds_surf_01d, 3.0 / 4.0);
  EXPECT_NEAR(m.add_surf_auc, (1.0 + 0.75 + 0 + 0) / 4, 1e-12);
  EXPECT_NEAR(m.adds_surf_auc, (1.0 + (1 - level[1].surface.adds / 0.1) + (1 - r.adds / 0.1)) / 4, 1e-12);
  EXPECT_DOUBLE_EQ(summarize(level, FailurePolicy::kFallback).add_surf_01d, 2.0 / 4.0);
  // An unknown object: every ADD(-S) column nan, never 0, even where everything failed.
  const std::vector<SampleResult> unknown = {score(p, estimate(small), 0, FailurePolicy::kExclude),
                                             score(p, Estimate{}, 1, FailurePolicy::kExclude)};
  const LevelSummary u = summarize(unknown, FailurePolicy::kExclude);
  EXPECT_TRUE(std::isnan(u.add_surf_01d));
  EXPECT_TRUE(std::isnan(u.adds_surf_auc));
  EXPECT_TRUE(std::isnan(summarize({unknown[1]}, FailurePolicy::kExclude).add_surf_auc));
}

// The fallback pose puts keypoints behind the camera; each counts as the image's diagonal, so
// that every error column of a fallback level is finite.
TEST(Metrics, TheFallbackPoseScoresFinitely) {
  const Scene scene = named_scene("paper");
  Problem p;
  p.keypoints_obj = scene.keypoints;
  p.diameter = scene.diameter();
  p.cam_from_obj.t = {0, 0, 6};
  // R = I, t = (0, 0, 1) puts the corners of z = -1 at depth 0.
  EXPECT_TRUE(std::isinf(pose_errors(p, fallback_pose()).err2d_px)) << "a raw pose behind the camera";
  const SampleResult f = score(p, Estimate{}, 0, FailurePolicy::kFallback);
  const double diagonal = std::hypot(640.0, 480.0);
  EXPECT_DOUBLE_EQ(behind_camera_penalty_px(p.camera), diagonal);
  double in_front = 0;
  for (const Eigen::Vector3d& X : p.keypoints_obj)
    if (X.z() > 0)
      in_front +=
          (p.camera.project(fallback_pose().apply(X)) - p.camera.project(p.cam_from_obj.apply(X))).norm();
  EXPECT_NEAR(f.errors.err2d_px, (in_front + 4 * diagonal) / 8, 1e-9);
  const LevelSummary s = summarize({f, f}, FailurePolicy::kFallback);
  for (double v : {s.err3d_mean, s.err3d_median, s.err2d_mean_px, s.err2d_median_px, s.rot_deg_mean,
                   s.rot_deg_median, s.rot_deg_p90, s.trans_mean, s.trans_median, s.trans_p90,
                   s.trans_pct_mean, s.trans_pct_median, s.trans_pct_p90, s.add_01d, s.rep_5px})
    EXPECT_TRUE(std::isfinite(v)) << v;
}

TEST(Metrics, PoseErrorsOfKnownPerturbations) {
  Problem p;
  p.keypoints_obj = {{1, 1, 1}, {-1, 1, 1}, {1, -1, 1}, {1, 1, -1}};
  p.diameter = 2;
  p.cam_from_obj.t = {0, 0, 5};
  Pose est = p.cam_from_obj;
  est.t.x() += 0.2;
  const PoseErrors e = pose_errors(p, est);
  EXPECT_NEAR(e.err3d, 0.1, 1e-12);
  EXPECT_NEAR(e.trans_pct, 4.0, 1e-12);
  EXPECT_NEAR(e.rot_deg, 0.0, 1e-12);
  est = p.cam_from_obj;
  est.R = Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitY()).toRotationMatrix();
  EXPECT_NEAR(pose_errors(p, est).rot_deg, 0.1 * 180 / M_PI, 1e-9);
}

}  // namespace
}  // namespace pnpbench

namespace pnpbench {
namespace {

TEST(Repeatability, OrderIndependentSolversShowNoSpreadAndRansacDoes) {
  register_all_solvers();
  SweepConfig c = parse_sweep_config(R"(
seed = 3
samples = 12
repeats = 3
solvers = ["epnp-all", "ransac-epnp"]
[sweep]
variable = "noise_px"
values = [5]
outlier_ratio = 0.3
)",
                                     "repeat.toml");
  const SweepRunOptions opts = quiet();
  const SweepResults r = run_sweep(c, opts);
  const LevelSummary epnp = summarize(r.results[0][0], c.failure_policy);
  const LevelSummary ransac = summarize(r.results[1][0], c.failure_policy);
  // EPnP on all points is a deterministic function of the set of correspondences: only rounding differs.
  EXPECT_LT(epnp.repeat_spread, 1e-9);
  // RANSAC's answer depends on the order of its input (the paper's Fig. 1b).
  EXPECT_GT(ransac.repeat_spread, 1e-6);
  // Repeats never change the first solve's numbers.
  c.repeats = 1;
  const SweepResults once = run_sweep(c, opts);
  EXPECT_EQ(summarize(once.results[1][0], c.failure_policy).err3d_mean, ransac.err3d_mean);
  EXPECT_TRUE(std::isnan(summarize(once.results[1][0], c.failure_policy).repeat_spread));
}

TEST(Tuning, TunedRansacRecordsItsChoicePerLevel) {
  register_all_solvers();
  const SweepConfig c = parse_sweep_config(R"(
seed = 4
samples = 10
solvers = ["ransac-epnp-tuned"]
[solver_options.ransac-epnp-tuned]
tuning_samples = 8
[sweep]
variable = "noise_px"
values = [0, 12]
outlier_ratio = 0.1
)",
                                           "tuned.toml");
  const SweepRunOptions opts = quiet();
  const SweepResults r = run_sweep(c, opts);
  for (int l = 0; l < 2; ++l) {
    EXPECT_EQ(r.notes[0][l].rfind("iterations=", 0), 0u) << r.notes[0][l];
    EXPECT_NE(r.notes[0][l].find(";reprojection_px="), std::string::npos);
  }
  // The note travels through shard files to the merged CSV.
  SweepRunOptions shard = opts;
  shard.shard_count = 2;
  std::vector<std::string> parts;
  for (int k = 1; k <= 2; ++k) {
    shard.shard_index = k;
    parts.push_back(temp_path("tuned" + std::to_string(k) + ".csv"));
    write_part_csv(run_sweep(c, shard), parts.back());
  }
  EXPECT_EQ(merge_parts(parts).notes, r.notes);
}

}  // namespace
}  // namespace pnpbench

namespace pnpbench {
namespace {

// Every solver of this build that the sweep may run, each a function of the problem: the registered solvers
// (the learned ones too: a network's pose does not depend on its batch or the thread count), and NAME+lm of
// each that takes point correspondences (but a learned solver whose weights do not ship).
std::vector<std::string> every_swept_solver() {
  register_all_solvers();
  std::vector<std::string> names;
  for (const std::string& name : testing::makeable_solver_names()) {
    names.push_back(name);
    if (testing::takes_points(name)) names.push_back(name + "+lm");
  }
  return names;
}

bool same_number(double a, double b) { return a == b || (std::isnan(a) && std::isnan(b)); }

// The results of two runs of one sweep agree in every number but the timings.
void expect_same_numbers(const SweepResults& a, const SweepResults& b, const std::string& what) {
  SCOPED_TRACE(what);
  EXPECT_EQ(a.notes, b.notes);
  ASSERT_EQ(a.results.size(), b.results.size());
  for (size_t s = 0; s < a.results.size(); ++s) {
    ASSERT_EQ(a.results[s].size(), b.results[s].size());
    for (size_t l = 0; l < a.results[s].size(); ++l) {
      ASSERT_EQ(a.results[s][l].size(), b.results[s][l].size());
      for (size_t i = 0; i < a.results[s][l].size(); ++i) {
        const SampleResult &x = a.results[s][l][i], &y = b.results[s][l][i];
        SCOPED_TRACE("level " + std::to_string(l) + ", problem " + std::to_string(x.index));
        EXPECT_EQ(x.index, y.index);
        EXPECT_EQ(x.success, y.success);
        EXPECT_EQ(x.invalid, y.invalid);
        EXPECT_EQ(x.flipped, y.flipped);
        EXPECT_EQ(x.inliers, y.inliers);
        EXPECT_TRUE(same_number(x.errors.err3d, y.errors.err3d))
            << x.errors.err3d << " vs " << y.errors.err3d;
        EXPECT_TRUE(same_number(x.errors.err2d_px, y.errors.err2d_px));
        EXPECT_TRUE(same_number(x.errors.rot_deg, y.errors.rot_deg));
        EXPECT_TRUE(same_number(x.errors.trans_pct, y.errors.trans_pct));
        EXPECT_TRUE(same_number(x.errors.trans, y.errors.trans));
        EXPECT_EQ(x.gross, y.gross);
        EXPECT_TRUE(same_number(x.surface.add, y.surface.add)) << x.surface.add << " vs " << y.surface.add;
        EXPECT_TRUE(same_number(x.surface.adds, y.surface.adds));
        EXPECT_TRUE(same_number(x.spread, y.spread)) << x.spread << " vs " << y.spread;
      }
    }
  }
}

// Issue 15: a sweep's numbers (all but timings) depend neither on --threads, nor on the split into shards
// (the merge of 3 shards is the unsharded run), nor on the batch (chunk) size, with repeats, for every
// geometric solver (the three OpenCV ones were the only ones checked before).
class EverySolverSweep : public ::testing::TestWithParam<std::string> {};

TEST_P(EverySolverSweep, NumbersDependOnNeitherThreadsNorShardsNorBatches) {
  register_all_solvers();
  const std::string name = GetParam();
  const bool vector = !SolverRegistry::instance().make(name)->accepts(CorrType::kPoint);
  // A tuned solver tunes each level in each of the five runs below (15 grid points, up to 1000 RANSAC
  // iterations each): on one tuning problem of 80 correspondences and one level, to keep it near seconds.
  const bool tunes = SolverRegistry::instance().info(name).tune && !is_lm_name(name);
  std::string toml = "name = \"det\"\nseed = 17\nsamples = 7\nrepeats = 2\n";
  toml += tunes ? "cluster_size = 10\n" : "cluster_size = 50\n";
  if (vector) toml += "corr_type = \"vector\"\n";
  toml += "solvers = [\"" + name + "\"]\n";
  if (tunes) toml += "[solver_options.\"" + name + "\"]\ntuning_samples = 1\n";
  toml += std::string("[sweep]\nvariable = \"noise_px\"\nvalues = ") + (tunes ? "[12]" : "[2, 12]") +
          "\noutlier_ratio = 0.2\n";
  const SweepConfig c = parse_sweep_config(toml, "det.toml");

  SweepRunOptions one = quiet(), two = quiet();
  one.threads = 1;  // one batch of 7 problems per level
  two.threads = 2;
  two.chunk = 3;  // batches of 3, 3 and 1
  const SweepResults a = run_sweep(c, one);
  int problems = 0, successes = 0, spreads = 0;
  for (const auto& level : a.results[0])
    for (const SampleResult& x : level) {
      ++problems;
      successes += x.success ? 1 : 0;
      spreads += std::isnan(x.spread) ? 0 : 1;
    }
  if (testing::is_planar_solver(name)) {
    // The paper scene is not planar: a planar solver refuses every problem (test_opencv_family.cc), and
    // its failures are what must not depend on threads, shards or batches. Its poses on planar problems
    // are compared batch against single in SolverProperties.
    EXPECT_EQ(successes, 0) << "of " << problems;
  } else {
    EXPECT_GE(successes, 0.7 * problems) << "of " << problems << ": the comparison compares poses";
    EXPECT_GE(spreads, 0.7 * problems) << "the repeats were solved and compared";
  }
  expect_same_numbers(a, run_sweep(c, two), "2 threads, batches of 3");

  std::vector<std::string> parts;
  for (int k = 1; k <= 3; ++k) {
    SweepRunOptions shard = two;
    shard.chunk = 2;
    shard.shard_index = k;
    shard.shard_count = 3;
    parts.push_back(temp_path("every_" + testing::test_name(name) + "_part" + std::to_string(k) + ".csv"));
    write_part_csv(run_sweep(c, shard), parts.back());
  }
  const SweepResults merged = merge_parts(parts);
  expect_same_numbers(a, merged, "merge of 3 shards");
  const std::string stem = temp_path("every_" + testing::test_name(name));
  write_summary_csv(a, stem + "_one.csv");
  write_summary_csv(merged, stem + "_merged.csv");
  EXPECT_EQ(without_timing(file_contents(stem + "_one.csv")),
            without_timing(file_contents(stem + "_merged.csv")));
}

INSTANTIATE_TEST_SUITE_P(AllSolvers, EverySolverSweep, ::testing::ValuesIn(every_swept_solver()),
                         [](const ::testing::TestParamInfo<std::string>& info) {
                           return testing::test_name(info.param);
                         });

}  // namespace
}  // namespace pnpbench

namespace pnpbench {
namespace {

// A sweep of the planar scene writes the flipped fraction, the paper scene's is nan; parts carry the flags
// through a merge, and parts of the older layouts (12 columns: before flipped; 13: before gross, with flipped
// by an older rule) still merge, with what they lack unknown: nan in the summary, never 0.
TEST(Metrics, PlanarSweepsWriteFlippedAndOldPartsStillMerge) {
  const std::string planar_config = R"(
name = "planar_small"
preset = "planar"
seed = 4
samples = 40
cluster_size = 50
solvers = ["epnp-all", "ransac-p3p"]
[sweep]
variable = "noise_px"
values = [2, 40]
outlier_ratio = 0.0
)";
  const SweepConfig planar = parse_sweep_config(planar_config, "planar.toml");
  const SweepResults r = run_sweep(planar, quiet());
  int judged = 0;
  for (const auto& solver : r.results)
    for (const auto& level : solver)
      for (const SampleResult& x : level) {
        EXPECT_EQ(x.flipped >= 0, x.success);
        EXPECT_EQ(x.gross >= 0, x.success);
        EXPECT_FALSE(x.flipped == 1 && x.gross == 1);
        EXPECT_EQ(std::isfinite(x.surface.add), x.success);
        judged += x.flipped >= 0;
      }
  EXPECT_GT(judged, 100);
  const std::vector<SummaryRow> rows = summary_rows(r);
  ASSERT_EQ(rows.size(), 4u);
  for (const SummaryRow& row : rows) {
    EXPECT_GE(row.flipped, 0.0) << row.solver;
    EXPECT_LE(row.flipped + row.gross, 1.0) << row.solver;
    EXPECT_GE(row.add_surf_auc, 0.0) << row.solver;
    EXPECT_LE(row.adds_surf_01d, 1.0) << row.solver;
  }
  // At 40 px of noise on a 4-point target some estimates fall near the mirror, and more go wrong.
  EXPECT_GT(rows[1].flipped + rows[1].gross, 0.0);
  EXPECT_LT(rows[0].flipped + rows[0].gross, rows[1].flipped + rows[1].gross);
  write_summary_csv(rows, temp_path("planar.csv"));
  const SummaryTable back = read_summary_csv(temp_path("planar.csv"));
  for (size_t i = 0; i < rows.size(); ++i) {
    EXPECT_NEAR(back.rows[i].flipped, rows[i].flipped, 1e-9);
    EXPECT_NEAR(back.rows[i].gross, rows[i].gross, 1e-9);
    EXPECT_NEAR(back.rows[i].adds_surf_auc, rows[i].adds_surf_auc, 1e-9);
    EXPECT_NEAR(back.rows[i].trans_p90, rows[i].trans_p90, 1e-9 * rows[i].trans_p90);
  }
  SweepConfig paper = planar;
  paper.base.scene = named_scene("paper");
  paper.samples = 5;
  for (const SummaryRow& row : summary_rows(run_sweep(paper, quiet()))) {
    EXPECT_TRUE(std::isnan(row.flipped));
    EXPECT_GE(row.gross, 0.0);
    EXPECT_GE(row.adds_surf_01d, 0.0);
  }
  // The flags survive a part file; a part of an older layout reads what it lacks as unknown.
  write_part_csv(r, temp_path("flip_part.csv"));
  expect_same_numbers(merge_parts({temp_path("flip_part.csv")}), r, "part round trip");
  const auto truncated = [&](size_t fields) {
    std::istringstream in(file_contents(temp_path("flip_part.csv")));
    std::string old, line;
    bool rows_started = false;
    while (std::getline(in, line)) {
      rows_started = rows_started || line.rfind("solver_idx,", 0) == 0;
      if (rows_started && !line.empty()) {
        size_t end = 0;
        for (size_t f = 0; f < fields; ++f) end = line.find(',', end) + 1;
        line = line.substr(0, end - 1);
      }
      old += line + "\n";
    }
    const std::string path = temp_path("old_part" + std::to_string(fields) + ".csv");
    std::ofstream(path) << with_checksum(old);
    return merge_parts({path});
  };
  for (size_t fields : {12, 13}) {
    SCOPED_TRACE(std::to_string(fields) + " columns");
    const SweepResults merged = truncated(fields);
    for (const auto& solver : merged.results)
      for (const auto& level : solver)
        for (const SampleResult& x : level) {
          EXPECT_EQ(x.flipped, -1);
          EXPECT_EQ(x.gross, -1);
          EXPECT_TRUE(std::isnan(x.errors.trans));
          EXPECT_TRUE(std::isnan(x.surface.adds));
        }
    const std::vector<SummaryRow> old_rows = summary_rows(merged);
    for (size_t i = 0; i < old_rows.size(); ++i) {
      const SummaryRow& row = old_rows[i];
      EXPECT_TRUE(std::isnan(row.flipped));
      EXPECT_TRUE(std::isnan(row.gross));
      EXPECT_TRUE(std::isnan(row.trans_mean));
      EXPECT_TRUE(std::isnan(row.add_surf_01d));
      EXPECT_TRUE(std::isnan(row.adds_surf_auc));
      // What they hold is read as before.
      EXPECT_EQ(row.err3d_mean, rows[i].err3d_mean);
      EXPECT_EQ(row.rot_deg_p90, rows[i].rot_deg_p90);
      EXPECT_EQ(row.trans_pct_mean, rows[i].trans_pct_mean);
    }
  }
  // A summary CSV without the column reads as nan.
  std::ofstream(temp_path("old_summary.csv"))
      << "solver,corr_type,preset,noise_px,outlier_ratio,failure_rate,err3d_mean,err3d_median\n"
         "x,point,planar,5,0,0,1,1\n";
  const SummaryRow old = read_summary_csv(temp_path("old_summary.csv")).rows[0];
  for (double v : {old.flipped, old.gross, old.rot_deg_mean, old.trans_median, old.trans_pct_p90,
                   old.add_surf_01d, old.adds_surf_auc})
    EXPECT_TRUE(std::isnan(v));
}

}  // namespace
}  // namespace pnpbench
