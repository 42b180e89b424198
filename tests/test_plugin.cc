// Solver plugins (solvers/plugin.h) as a user meets them: `pnpbench --plugin P` lists, sweeps, shards,
// merges, solves and reproduces with a plugin's solvers as with built-in ones; merge and the reproduce cache
// never mix two builds of a plugin; every broken plugin is one line and a non-zero exit. The plugins are
// those of tests/plugins/test_plugins.cc (TEST_PLUGIN_*_PATH); examples/plugin/ is built against the
// installed package by tests/test_consumer.sh.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "experiments/config.h"
#include "experiments/parts.h"
#include "experiments/register_all.h"
#include "experiments/sweep.h"
#include "solvers/plugin.h"
#include "solvers/registry.h"
#include "tests/run_cli.h"
#include "tests/temp_path.h"

namespace {

namespace fs = std::filesystem;
using pnpbench::testing::CliResult;
using pnpbench::testing::expect_error;
using pnpbench::testing::file_contents;
using pnpbench::testing::run_cli;
using pnpbench::testing::write_text;

const std::string kGood = TEST_PLUGIN_GOOD_PATH;
const std::string kGoodV2 = TEST_PLUGIN_GOOD_V2_PATH;

std::string tmp(const std::string& name) { return pnpbench::testing::temp_path("plugin_" + name); }

// A sweep of the plugin's test-epnp beside built-in solvers, its +lm hybrid included.
std::string config(const std::string& solvers, const std::string& flip) {
  return "name = \"plugged\"\nseed = 11\nsamples = 10\nsolvers = [" + solvers +
         "]\n[sweep]\nvariable = \"outlier_ratio\"\nvalues = [0.0, 0.2]\nnoise_px = 1\n"
         "[solver_options.\"test-epnp\"]\nflip = " +
         flip + "\n";
}

// The summary CSV without its timing columns (ms_per_solve and ms_median, found by the header), row by row.
std::vector<std::string> rows_without_timing(const std::string& csv) {
  std::istringstream in(csv);
  std::vector<std::string> rows;
  std::vector<int> timing;
  for (std::string line; std::getline(in, line);) {
    std::stringstream ls(line);
    std::string row;
    int i = 0;
    const bool header = rows.empty();
    for (std::string cell; std::getline(ls, cell, ','); ++i) {
      if (header && (cell == "ms_per_solve" || cell == "ms_median")) timing.push_back(i);
      if (std::find(timing.begin(), timing.end(), i) == timing.end()) row += cell + ",";
    }
    rows.push_back(row);
  }
  return rows;
}

// The rows of `solver` with the solver column dropped.
std::vector<std::string> rows_of(const std::vector<std::string>& rows, const std::string& solver) {
  std::vector<std::string> out;
  for (const std::string& r : rows)
    if (r.rfind(solver + ",", 0) == 0) out.push_back(r.substr(solver.size()));
  return out;
}

// The value of a part file's "# KEY value" header line.
std::string part_header(const std::string& path, const std::string& key) {
  std::istringstream in(file_contents(path));
  for (std::string line; std::getline(in, line);)
    if (line.rfind("# " + key + " ", 0) == 0) return line.substr(key.size() + 3);
  return "";
}

// One line of output (the error), and a failure.
void expect_one_line_error(const CliResult& r, const std::string& needle) {
  expect_error(r, needle);
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
  EXPECT_EQ(r.out.rfind("pnpbench: error: plugin '", 0), 0u) << r.out;
}

TEST(Plugin, ListsThePluginsSolversBeforeOrAfterTheSubcommand) {
  const CliResult plain = run_cli("list");
  ASSERT_EQ(plain.rc, 0) << plain.out;
  EXPECT_EQ(plain.out.find("test-epnp"), std::string::npos);
  for (const std::string& args : {"--plugin " + kGood + " list", "list --plugin " + kGood}) {
    const CliResult r = run_cli(args);
    ASSERT_EQ(r.rc, 0) << args << ": " << r.out;
    EXPECT_NE(
        r.out.find("\ntest-epnp\n    test plugin: epnp-all, optionally flipped (flip = 0 | 1)\n    from "
                   "plugin " +
                   kGood + " (version test-plugin 1.0)\n    options: flip\n"),
        std::string::npos)
        << r.out;
    EXPECT_NE(r.out.find("\nransac-epnp\n"), std::string::npos) << "the built-in solvers stay: " << r.out;
  }
  // Two plugins load side by side only when their names differ: the same solver twice is refused.
  expect_one_line_error(
      run_cli("--plugin " + kGood + " --plugin " + kGoodV2 + " list"),
      "solver 'test-epnp' registered twice (first by plugin " + kGood + " (version test-plugin 1.0))");
}

TEST(Plugin, ItsSolverSweepsShardsAndMergesLikeABuiltInOne) {
  write_text(tmp("flip0.toml"),
             config("\"test-epnp\", \"epnp-all\", \"ransac-epnp\", \"test-epnp+lm\"", "0"));
  const std::string sweep = "--plugin " + kGood + " sweep --quiet --config " + tmp("flip0.toml");
  const CliResult whole = run_cli(sweep + " --out " + tmp("whole.csv"));
  ASSERT_EQ(whole.rc, 0) << whole.out;
  const std::vector<std::string> rows = rows_without_timing(file_contents(tmp("whole.csv")));
  // Unflipped, test-epnp is epnp-all made through the host's registry: the same numbers, problem by problem.
  ASSERT_EQ(rows_of(rows, "test-epnp").size(), 2u) << file_contents(tmp("whole.csv"));
  EXPECT_EQ(rows_of(rows, "test-epnp"), rows_of(rows, "epnp-all"));
  EXPECT_EQ(rows_of(rows, "test-epnp+lm").size(), 2u);

  // Three shards, merged: the unsharded CSV, row for row; the parts carry the plugin's digest.
  std::string parts;
  for (int k = 1; k <= 3; ++k) {
    const std::string part = tmp("part" + std::to_string(k) + ".csv");
    const CliResult r = run_cli(sweep + " --shard " + std::to_string(k) + "/3 --out " + part);
    ASSERT_EQ(r.rc, 0) << r.out;
    parts += " " + part;
  }
  EXPECT_NE(file_contents(tmp("part1.csv")).find("\n# digest 0 plugin"), std::string::npos);
  EXPECT_NE(file_contents(tmp("part1.csv")).find("\n# digest 3 plugin"), std::string::npos) << "+lm's";
  EXPECT_EQ(file_contents(tmp("part1.csv")).find("\n# digest 1 "), std::string::npos) << "epnp-all has none";
  // merge needs no plugin: the parts say which build they are of.
  const CliResult merged = run_cli("merge --out " + tmp("merged.csv") + parts);
  ASSERT_EQ(merged.rc, 0) << merged.out;
  EXPECT_EQ(rows_without_timing(file_contents(tmp("merged.csv"))), rows);

  // Its option is its own: flipped, its numbers leave epnp-all's; out of range, the registry's message.
  write_text(tmp("flip1.toml"), config("\"test-epnp\", \"epnp-all\"", "1"));
  const CliResult flipped = run_cli("--plugin " + kGood + " sweep --quiet --config " + tmp("flip1.toml") +
                                    " --out " + tmp("f.csv"));
  ASSERT_EQ(flipped.rc, 0) << flipped.out;
  const std::vector<std::string> frows = rows_without_timing(file_contents(tmp("f.csv")));
  ASSERT_EQ(rows_of(frows, "test-epnp").size(), 2u);
  EXPECT_NE(rows_of(frows, "test-epnp"), rows_of(frows, "epnp-all"));
  write_text(tmp("flip2.toml"), config("\"test-epnp\"", "2"));
  expect_error(run_cli("--plugin " + kGood + " sweep --quiet --config " + tmp("flip2.toml")),
               "solver 'test-epnp': solver option 'flip' 2 is out of range (allowed: 0 to 1)");
  // Without the plugin it is unknown, as before.
  expect_error(run_cli("sweep --quiet --config " + tmp("flip0.toml")), "unknown solver 'test-epnp'");
}

TEST(Plugin, SolveTakesItsSolver) {
  write_text(tmp("solve.toml"), config("\"test-epnp\"", "0"));
  ASSERT_EQ(
      run_cli("--plugin " + kGood + " generate --config " + tmp("solve.toml") + " --out " + tmp("p.csv")).rc,
      0);
  const CliResult r = run_cli("solve --plugin " + kGood + " --solver test-epnp --option flip=1 --in " +
                              tmp("p.csv") + " --out " + tmp("e.csv"));
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find("wrote 20 estimates (0 failures"), std::string::npos) << r.out;
  EXPECT_NE(file_contents(tmp("e.csv")).find(",test-epnp,"), std::string::npos);
}

TEST(Plugin, MergeRefusesPartsOfTwoBuildsOfAPlugin) {
  write_text(tmp("builds.toml"), config("\"test-epnp\", \"ransac-epnp\"", "0"));
  const std::string cfg = " sweep --quiet --config " + tmp("builds.toml");
  ASSERT_EQ(run_cli("--plugin " + kGood + cfg + " --shard 1/2 --out " + tmp("b1.csv")).rc, 0);
  ASSERT_EQ(run_cli("--plugin " + kGood + cfg + " --shard 2/2 --out " + tmp("b2.csv")).rc, 0);
  ASSERT_EQ(run_cli("--plugin " + kGoodV2 + cfg + " --shard 2/2 --out " + tmp("b2v2.csv")).rc, 0);
  // Version 2 of the plugin: another digest, so another fingerprint.
  EXPECT_NE(part_header(tmp("b2.csv"), "fingerprint"), "");
  EXPECT_NE(part_header(tmp("b2.csv"), "fingerprint"), part_header(tmp("b2v2.csv"), "fingerprint"));
  EXPECT_EQ(part_header(tmp("b1.csv"), "fingerprint"), part_header(tmp("b2.csv"), "fingerprint"));
  EXPECT_EQ(run_cli("merge --out " + tmp("b.csv") + " " + tmp("b1.csv") + " " + tmp("b2.csv")).rc, 0);
  expect_error(run_cli("merge --out " + tmp("bx.csv") + " " + tmp("b1.csv") + " " + tmp("b2v2.csv")),
               "solver 'test-epnp' is of another build here (digest plugin");
  EXPECT_FALSE(fs::exists(tmp("bx.csv")));
  // A digest line edited to match the other build is an edit, refused as one.
  std::string text = file_contents(tmp("b2v2.csv"));
  const std::string digest_v1 = part_header(tmp("b1.csv"), "digest"),
                    digest_v2 = part_header(tmp("b2v2.csv"), "digest");
  ASSERT_NE(digest_v1, digest_v2);
  text.replace(text.find(digest_v2), digest_v2.size(), digest_v1);
  write_text(tmp("b2edit.csv"), text);
  expect_error(run_cli("merge --out " + tmp("be.csv") + " " + tmp("b1.csv") + " " + tmp("b2edit.csv")),
               "the embedded config does not match the fingerprint: the file was edited");
}

TEST(Plugin, TheReproduceCacheKeysItsRowsByThePluginsBuild) {
  const std::string configs = tmp("repro_configs"), cache = tmp("repro_cache");
  fs::remove_all(configs);
  fs::remove_all(cache);
  fs::create_directories(configs);
  write_text(configs + "/plugged.toml", config("\"test-epnp\", \"ransac-epnp\"", "0"));
  auto reproduce = [&](const std::string& plugin, const std::string& out) {
    return run_cli("--plugin " + plugin + " reproduce --quiet --no-plots --threads 2 --configs " + configs +
                   " --cache " + cache + " --out-dir " + tmp(out));
  };
  const CliResult first = reproduce(kGood, "repro1");
  ASSERT_EQ(first.rc, 0) << first.out;
  EXPECT_EQ(first.out.find("from the cache"), std::string::npos) << first.out;
  const CliResult again = reproduce(kGood, "repro2");
  ASSERT_EQ(again.rc, 0) << again.out;
  EXPECT_NE(again.out.find("plugged: test-epnp from the cache"), std::string::npos) << again.out;
  EXPECT_NE(again.out.find("plugged: ransac-epnp from the cache"), std::string::npos) << again.out;
  // Another build of the plugin: its solver runs again (the built-in one still comes from the cache).
  const CliResult rebuilt = reproduce(kGoodV2, "repro3");
  ASSERT_EQ(rebuilt.rc, 0) << rebuilt.out;
  EXPECT_EQ(rebuilt.out.find("test-epnp from the cache"), std::string::npos) << rebuilt.out;
  EXPECT_NE(rebuilt.out.find("plugged: ransac-epnp from the cache"), std::string::npos) << rebuilt.out;
}

TEST(Plugin, EveryBrokenPluginIsOneLineAndANonZeroExit) {
  write_text(tmp("not_a_library.so"), "just text\n");
  fs::create_directories(tmp("a_dir.so"));
  const std::vector<std::pair<std::string, std::string>> cases = {
      {tmp("missing.so"), "plugin '" + tmp("missing.so") + "': no such file"},
      {tmp("a_dir.so"), "a directory, not a shared library"},
      {tmp("not_a_library.so"), "cannot load it as a shared library: "},
      {TEST_PLUGIN_NO_ENTRY_PATH,
       "not a pnpbench solver plugin: it has no entry point pnpbench_register_solvers (define it with "
       "PNPBENCH_PLUGIN, solvers/plugin.h)"},
      {TEST_PLUGIN_THROWS_PATH, "registering its solvers failed: cannot find my licence file"},
      {TEST_PLUGIN_FAILS_PATH, "registering its solvers failed: no GPU found"},
      {TEST_PLUGIN_FOREIGN_ABI_PATH,
       "built against another pnpbench or C++ library (the plugin's ABI: pnpbench 0.0 plugin ABI 0; this "
       "pnpbench's: pnpbench " +
           std::string(pnpbench::kVersion) + " plugin ABI "},
      {TEST_PLUGIN_DUPLICATE_PATH,
       "registering its solvers failed: solver 'ransac-epnp' registered twice (pnpbench has a solver of that "
       "name)"},
      {TEST_PLUGIN_BAD_NAME_PATH,
       "solver name 'my/solver' has a character other than letters, digits, '.', '_' and '-'"},
      {TEST_PLUGIN_NONE_PATH, "it registers no solvers"},
  };
  for (const auto& [path, message] : cases) {
    SCOPED_TRACE(path);
    expect_one_line_error(run_cli("--plugin " + path + " list"), message);
  }
}

// Issue 38: a plugin whose solvers load but break when used: `throw 42` ended the host in std::terminate
// (exit 134), a null solver was a segmentation fault (139) in sweep, solve and NAME+lm, and a throwing digest
// said "no weights here" without the plugin. Each is now one line that names the plugin and the solver.
TEST(Plugin, ABrokenSolverOfAPluginIsOneLineNamingThePluginAndTheSolver) {
  const std::string hostile = TEST_PLUGIN_HOSTILE_PATH;
  const std::string origin = "plugin '" + hostile + "' (version test-plugin hostile): solver '";
  const CliResult list = run_cli("--plugin " + hostile + " list");
  ASSERT_EQ(list.rc, 0) << list.out;
  EXPECT_NE(list.out.find("\nhostile-null\n"), std::string::npos) << list.out;
  write_text(tmp("hostile_problems.toml"),
             "seed = 1\nsamples = 2\nsolvers = [\"epnp-all\"]\n[sweep]\nvariable = "
             "\"noise_px\"\nvalues = [1]\noutlier_ratio = 0\n");
  ASSERT_EQ(run_cli("generate --config " + tmp("hostile_problems.toml") + " --samples 2 --out " +
                    tmp("hostile_p.csv"))
                .rc,
            0);
  const std::string thrown_int = "threw an exception that is not a std::exception";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"hostile-throws-int", "hostile-throws-int' " + thrown_int},
      {"hostile-null", "hostile-null': its make function returned no solver"},
      {"hostile-make-int", "hostile-make-int': its make function " + thrown_int},
      {"hostile-digest-throws", "hostile-digest-throws': its digest function threw: no weights here"},
      {"hostile-digest-int", "hostile-digest-int': its digest function " + thrown_int},
      {"hostile-digest-bad",
       "hostile-digest-bad': its digest function returned 'ab\\n# name other', which has a "
       "character other than letters, digits"},
  };
  for (const auto& [solver, message] : cases) {
    for (const std::string& name : {solver, solver + "+lm"}) {
      SCOPED_TRACE(name);
      write_text(tmp("hostile.toml"),
                 "name = \"hostile\"\nseed = 1\nsamples = 3\nsolvers = [\"" + name +
                     "\"]\n[sweep]\nvariable = \"noise_px\"\nvalues = [1]\noutlier_ratio = 0\n");
      const std::string out = tmp("hostile_out.csv");
      fs::remove(out);
      expect_one_line_error(
          run_cli("--plugin " + hostile + " sweep --quiet --config " + tmp("hostile.toml") + " --out " + out),
          origin + message);
      EXPECT_FALSE(fs::exists(out));
      // solve computes no digest: the digest cases solve (their solvers are epnp-all).
      const CliResult solved = run_cli("--plugin " + hostile + " solve --solver " + name + " --in " +
                                       tmp("hostile_p.csv") + " --out " + out);
      if (solver.find("digest") != std::string::npos) {
        EXPECT_EQ(solved.rc, 0) << solved.out;
      } else {
        expect_one_line_error(solved, origin + message);
        EXPECT_FALSE(fs::exists(out));
      }
    }
  }
}

// In process (this test exports its pnpbench symbols as the binary does): a plugin that fails leaves the
// registry as it was, even when it had added solvers before failing, and a good one then loads.
TEST(Plugin, AFailedLoadLeavesTheRegistryAsItWas) {
  pnpbench::register_all_solvers();
  pnpbench::SolverRegistry& registry = pnpbench::SolverRegistry::instance();
  auto names = [&] {
    std::vector<std::string> out;
    for (const pnpbench::SolverInfo& info : registry.list()) out.push_back(info.name);
    return out;
  };
  const std::vector<std::string> before = names();
  for (const char* path : {TEST_PLUGIN_THROWS_PATH, TEST_PLUGIN_DUPLICATE_PATH, TEST_PLUGIN_BAD_NAME_PATH,
                           TEST_PLUGIN_FOREIGN_ABI_PATH}) {
    EXPECT_THROW(pnpbench::load_solver_plugin(path), std::runtime_error) << path;
    EXPECT_EQ(names(), before) << path;
  }
  const pnpbench::PluginInfo info = pnpbench::load_solver_plugin(kGood);
  EXPECT_EQ(info.version, "test-plugin 1.0");
  EXPECT_EQ(info.solvers, std::vector<std::string>{"test-epnp"});
  EXPECT_EQ(info.digest.size(), 16u);
  EXPECT_EQ(registry.info("test-epnp").plugin_digest, info.digest);
  EXPECT_EQ(registry.weights_digest("test-epnp+lm", {}), "plugin" + info.digest);
  EXPECT_TRUE(registry.make("test-epnp+lm"));
}

// The same path for a learned solver's weights: parts swept with two sets of weights do not merge either.
// (A stand-in learned solver, its weights digest set by the test, so that this runs without LibTorch.)
TEST(Plugin, MergeRefusesPartsOfTwoSetsOfWeights) {
  pnpbench::register_all_solvers();
  static std::string weights = "aaaaaaaaaaaaaaaa";
  pnpbench::SolverInfo info;
  info.name = "stand-in-learned";
  info.description = "epnp-all, with a weights digest";
  info.make = [](const pnpbench::SolverParams&) {
    return pnpbench::SolverRegistry::instance().make("epnp-all");
  };
  info.learned = true;
  info.weights_digest = [](const pnpbench::SolverParams&) { return weights; };
  pnpbench::SolverRegistry::instance().add(std::move(info));

  const pnpbench::SweepConfig sweep = pnpbench::parse_sweep_config(
      "seed = 3\nsamples = 6\nsolvers = [\"ransac-epnp\", \"stand-in-learned\"]\n[sweep]\nvariable = "
      "\"noise_px\"\nvalues = [1]\noutlier_ratio = 0\n",
      "weights.toml");
  auto part = [&](int k, const std::string& path) {
    pnpbench::SweepRunOptions run;
    run.shard_index = k;
    run.shard_count = 2;
    run.progress = false;
    pnpbench::write_part_csv(pnpbench::run_sweep(sweep, run), path);
  };
  part(1, tmp("w1.csv"));
  part(2, tmp("w2.csv"));
  EXPECT_EQ(part_header(tmp("w1.csv"), "digest"), "1 aaaaaaaaaaaaaaaa");
  EXPECT_NE(part_header(tmp("w1.csv"), "fingerprint"), sweep.fingerprint());
  EXPECT_EQ(pnpbench::merge_parts({tmp("w1.csv"), tmp("w2.csv")}).results.size(), 2u);
  weights = "bbbbbbbbbbbbbbbb";
  part(2, tmp("w2b.csv"));
  try {
    pnpbench::merge_parts({tmp("w1.csv"), tmp("w2b.csv")});
    ADD_FAILURE() << "merged parts of two sets of weights";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(
        std::string(e.what()).find("solver 'stand-in-learned' is of another build here (digest "
                                   "bbbbbbbbbbbbbbbb) than in the first part (digest aaaaaaaaaaaaaaaa)"),
        std::string::npos)
        << e.what();
  }
}

}  // namespace
