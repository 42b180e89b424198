// One declared budget for every robust estimator (issue 37): the budget options and their older names, a
// sweep's [budget] table, the params column, the budget counted, and sweeps over max_iterations and
// cluster_size (issue 42).
#include <dlfcn.h>
#include <gtest/gtest.h>

#include <atomic>
#include <opencv2/calib3d.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "experiments/config.h"
#include "experiments/parts.h"
#include "experiments/register_all.h"
#include "experiments/solve.h"
#include "experiments/summary.h"
#include "experiments/sweep.h"
#include "solvers/budget.h"
#include "solvers/magsac.h"
#include "solvers/registry.h"
#include "synth/generator.h"
#include "tests/expect_error.h"
#include "tests/run_cli.h"
#include "tests/temp_path.h"

// solvePnPRansac's classic RANSAC solves each hypothesis by calling cv::solvePnP on its sample, through
// calib3d's procedure linkage table (the library's own call to the exported function), so this
// executable's definition receives those calls: it counts them while `g_counting` is set and forwards every
// call to OpenCV's.
namespace {
std::atomic<bool> g_counting{false};
std::atomic<long> g_solve_pnp_calls{0};
}  // namespace

namespace cv {
bool solvePnP(InputArray objectPoints, InputArray imagePoints, InputArray cameraMatrix, InputArray distCoeffs,
              OutputArray rvec, OutputArray tvec, bool useExtrinsicGuess, int flags) {
  using Fn = bool (*)(InputArray, InputArray, InputArray, InputArray, OutputArray, OutputArray, bool, int);
  static const Fn opencv = reinterpret_cast<Fn>(
      dlsym(RTLD_NEXT, "_ZN2cv8solvePnPERKNS_11_InputArrayES2_S2_S2_RKNS_12_OutputArrayES5_bi"));
  if (opencv == nullptr) throw std::logic_error("OpenCV's cv::solvePnP not found");
  if (g_counting) ++g_solve_pnp_calls;
  return opencv(objectPoints, imagePoints, cameraMatrix, distCoeffs, rvec, tvec, useExtrinsicGuess, flags);
}
}  // namespace cv

namespace pnpbench {
namespace {

using testing::error_of;
using testing::file_contents;
using testing::temp_path;

class Budgets : public ::testing::Test {
 protected:
  void SetUp() override { register_all_solvers(); }
  const SolverRegistry& registry_ = SolverRegistry::instance();
};

SweepRunOptions quiet() {
  SweepRunOptions o;
  o.progress = false;
  o.threads = 2;
  return o;
}

// The robust estimators pnpbench registers: every solver that samples pose hypotheses.
const std::vector<std::string> kRobust = {
    "ransac-epnp", "ransac-p3p", "ransac-ap3p",  "ransac-sqpnp",  "ransac-iterative", "ransac-ippe",
    "magsac",      "opengv-p3p", "usac-default", "usac-parallel", "usac-fast",        "usac-accurate"};

TEST_F(Budgets, EveryRobustEstimatorTakesTheSameThreeOptionsAndOthersNone) {
  std::set<std::string> with_budget;
  for (const SolverInfo& info : registry_.list()) {
    if (!info.budget) continue;
    with_budget.insert(info.name);
    for (const std::string& key : budget_keys())
      EXPECT_NE(std::find(info.option_keys.begin(), info.option_keys.end(), key), info.option_keys.end())
          << info.name << " " << key;
  }
  EXPECT_EQ(with_budget, std::set<std::string>(kRobust.begin(), kRobust.end()));
  // Not robust estimators, or not of hypotheses of a pose: untouched by a budget.
  for (const char* name : {"epnp-all", "sqpnp", "iterative", "pvnet-voting", "ransac-epnp-tuned"})
    EXPECT_FALSE(effective_budget(registry_, name, {})) << name;
  // The defaults each states (`pnpbench list`, docs/solvers.md), unchanged by the budget's names.
  EXPECT_EQ(budget_text(*effective_budget(registry_, "ransac-epnp", {})),
            "max_iterations=100;confidence=0.99;threshold_px=8");
  EXPECT_EQ(budget_text(*effective_budget(registry_, "opengv-p3p", {})),
            "max_iterations=1001;confidence=0.99;threshold_px=8");
  EXPECT_EQ(budget_text(*effective_budget(registry_, "ransac-epnp+lm", {})),
            "max_iterations=100;confidence=0.99;threshold_px=8");
}

TEST_F(Budgets, OlderNamesAreAliasesAndAnAliasBesideItsNameIsRefused) {
  SolverParams old_names, new_names;
  old_names.values = {{"iterations", "250"}, {"reprojection_px", "3.5"}};
  new_names.values = {{"max_iterations", "250"}, {"threshold_px", "3.5"}};
  EXPECT_EQ(budget_text(*effective_budget(registry_, "ransac-epnp", old_names)),
            "max_iterations=250;confidence=0.99;threshold_px=3.5");
  EXPECT_EQ(budget_text(*effective_budget(registry_, "ransac-epnp", old_names)),
            budget_text(*effective_budget(registry_, "ransac-epnp", new_names)));
  SolverParams opengv;
  opengv.values = {{"reprojection_px", "2"}};
  EXPECT_EQ(budget_text(*effective_budget(registry_, "opengv-p3p", opengv)),
            "max_iterations=1001;confidence=0.99;threshold_px=2");

  SolverParams both;
  both.values = {{"iterations", "10"}, {"max_iterations", "20"}};
  EXPECT_EQ(error_of<std::invalid_argument>([&] { registry_.make("ransac-epnp", both); }),
            "solver 'ransac-epnp': options 'iterations' and 'max_iterations' are one option ('iterations' is "
            "its older name): give one");
  both.values = {{"reprojection_px", "1"}, {"threshold_px", "1"}};
  EXPECT_NE(error_of<std::invalid_argument>([&] {
              registry_.make("opengv-p3p", both);
            }).find("options 'reprojection_px' and 'threshold_px' are one option"),
            std::string::npos);
  // Out of range under the name given; the solvers that never had an older name do not take one.
  SolverParams bad;
  bad.values = {{"iterations", "0"}};
  EXPECT_NE(error_of<std::invalid_argument>([&] {
              registry_.make("ransac-p3p", bad);
            }).find("solver option 'iterations' 0 is out of range"),
            std::string::npos);
  EXPECT_NE(error_of<std::invalid_argument>([&] {
              registry_.make("magsac", bad);
            }).find("has no option 'iterations'"),
            std::string::npos);
  bad.values = {{"max_iterations", "1"}};
  EXPECT_NE(error_of<std::invalid_argument>([&] { registry_.make("opengv-p3p", bad); }).find("at least 2"),
            std::string::npos);
}

const char* kBudgetSweep = R"(
name = "budgeted"
seed = 5
samples = 6
solvers = ["ransac-epnp", "ransac-p3p", "ransac-ap3p", "ransac-sqpnp", "ransac-iterative", "magsac",
           "opengv-p3p", "usac-default", "usac-parallel", "usac-fast", "usac-accurate", "ransac-epnp+lm",
           "epnp-all", "sqpnp", "ransac-epnp-tuned"]
[budget]
max_iterations = 40
confidence = 0.95
threshold_px = 6
[solver_options.ransac-p3p]
iterations = 7
[solver_options.usac-fast]
threshold_px = 3
[solver_options.ransac-epnp-tuned]
tuning_samples = 2
[sweep]
variable = "outlier_ratio"
values = [0.1]
noise_px = 2
)";

TEST_F(Budgets, TheBudgetTableSetsEveryRobustSolverOfASweepAndTheirOwnOptionsWin) {
  const SweepConfig config = parse_sweep_config(kBudgetSweep, "budgeted.toml");
  const SweepResults results = run_sweep(config, quiet());
  const std::vector<SummaryRow> rows = summary_rows(results);
  ASSERT_EQ(rows.size(), config.solvers.size());
  for (const SummaryRow& row : rows) {
    std::string want = "max_iterations=40;confidence=0.95;threshold_px=6";
    if (row.solver == "ransac-p3p") want = "max_iterations=7;confidence=0.95;threshold_px=6";  // its own
    if (row.solver == "usac-fast") want = "max_iterations=40;confidence=0.95;threshold_px=3";
    if (row.solver == "epnp-all" || row.solver == "sqpnp" || row.solver == "ransac-epnp-tuned") want = "";
    EXPECT_EQ(row.params, want) << row.solver;
    EXPECT_EQ(row.max_iterations, 40) << row.solver;
  }
  // The options each was made with, as the sweep made it.
  EXPECT_EQ(config.level_params("ransac-epnp", 0).values,
            (std::map<std::string, std::string>{
                {"max_iterations", "40"}, {"confidence", "0.94999999999999996"}, {"threshold_px", "6"}}));
  EXPECT_EQ(config.level_params("epnp-all", 0).values.size(), 0u);
#if PNPBENCH_WITH_TORCH
  // hybrid-lm: its RANSAC base's options.
  EXPECT_EQ(config.level_params("hybrid-lm", 0).values.count("ransac_max_iterations"), 1u);
  SolverParams hybrid;
  hybrid.values = {{"ransac_solver", "magsac"}, {"ransac_threshold_px", "2"}};
  Budget magsac = MagsacOptions{}.budget();
  magsac.threshold_px = 2;
  EXPECT_EQ(budget_text(*effective_budget(registry_, "hybrid-lm", hybrid)), budget_text(magsac));
  hybrid.values = {{"ransac_solver", "epnp-all"}};
  EXPECT_FALSE(effective_budget(registry_, "hybrid-lm", hybrid));
#endif

  // Written and read back; the budget enters the fingerprint, so parts of two budgets never merge.
  const std::string path = temp_path("budgeted.csv");
  write_summary_csv(rows, path);
  const SummaryTable table = read_summary_csv(path);
  for (size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ(table.rows[i].params, rows[i].params);
    EXPECT_EQ(table.rows[i].max_iterations, 40);
    EXPECT_EQ(table.rows[i].cluster_size, 200);
    EXPECT_GE(table.rows[i].ms_median, 0);
  }
  SweepConfig other = config;
  other.budget.values["max_iterations"] = "41";
  EXPECT_NE(other.fingerprint(), config.fingerprint());
  SweepConfig none = config;
  none.budget.values.clear();
  EXPECT_NE(none.fingerprint(), config.fingerprint());
}

TEST_F(Budgets, ConfigsWithoutABudgetRunAsBeforeAndBadBudgetsAreRefused) {
  const std::string head = "seed = 1\nsolvers = [\"ransac-epnp\", \"epnp-all\"]\n";
  const std::string tail = "[sweep]\nvariable = \"noise_px\"\nvalues = [1]\noutlier_ratio = 0\n";
  const SweepConfig plain = parse_sweep_config(head + tail, "plain.toml");
  EXPECT_TRUE(plain.budget.values.empty());
  EXPECT_EQ(plain.level_params("ransac-epnp", 0).values.size(), 0u);
  EXPECT_EQ(plain.level_max_iterations(0), -1);
  EXPECT_EQ(plain.level_budget_text(0, 0), "max_iterations=100;confidence=0.99;threshold_px=8");
  EXPECT_EQ(plain.level_budget_text(1, 0), "");
  const auto refused = [&](const std::string& budget, const std::string& needle) {
    const std::string e =
        error_of<std::runtime_error>([&] { parse_sweep_config(head + budget + tail, "b.toml"); });
    EXPECT_NE(e.find(needle), std::string::npos) << "'" << e << "' lacks '" << needle << "'";
  };
  refused("[budget]\niterations = 5\n", "unknown key 'budget.iterations'");
  refused("[budget]\nmax_iterations = 0\n", "max_iterations");
  refused("[budget]\nmax_iterations = 2.5\n", "max_iterations");
  refused("[budget]\nconfidence = 1\n", "budget.confidence 1 is out of range");
  refused("[budget]\nthreshold_px = 0\n", "budget.threshold_px 0 is out of range");
  refused("budget = 3\n", "'budget' must be a table");
  // A solver's alias beside the name, through the sweep: refused when the sweep makes it.
  const SweepConfig both = parse_sweep_config(
      head + "[solver_options.ransac-epnp]\niterations = 3\nmax_iterations = 4\n" + tail, "both.toml");
  EXPECT_NE(error_of<std::invalid_argument>([&] {
              run_sweep(both, quiet());
            }).find("options 'iterations' and 'max_iterations' are one option"),
            std::string::npos);
}

// A problem of outliers only: no hypothesis has a consensus, so that at a confidence near 1 a RANSAC loop
// runs to its cap.
Problem outliers_only() {
  GeneratorOptions gen;
  gen.cluster_size = 50;
  gen.outlier_ratio = 1.0;
  return generate_problem(gen, 7, 0, 3);
}

TEST_F(Budgets, ARobustSolverNeverDrawsMoreHypothesesThanItsMaxIterationsCounted) {
  const Problem problem = outliers_only();
  for (const int cap : {12, 40}) {
    SolverParams p;
    p.values = {{"max_iterations", std::to_string(cap)}, {"confidence", "0.999999"}, {"threshold_px", "1"}};
    // OpenGV counts its own hypotheses.
    const Estimate opengv = registry_.make("opengv-p3p", p)->solve(problem);
    EXPECT_EQ(opengv.hypotheses, cap);
    // solvePnPRansac: one cv::solvePnP per hypothesis, and one refit of the consensus when there is one.
    for (const char* name :
         {"ransac-epnp", "ransac-p3p", "ransac-ap3p", "ransac-sqpnp", "ransac-iterative"}) {
      const std::unique_ptr<Solver> solver = registry_.make(name, p);
      g_solve_pnp_calls = 0;
      g_counting = true;
      const Estimate e = solver->solve(problem);
      g_counting = false;
      EXPECT_GE(g_solve_pnp_calls.load(), cap) << name << ": the loop ran to its cap";
      EXPECT_LE(g_solve_pnp_calls.load(), cap + (e.success ? 1 : 0)) << name;
    }
  }
  // An easy problem stops early, and never beyond the cap.
  GeneratorOptions easy;
  easy.noise_px = 1;
  SolverParams p;
  p.values = {{"max_iterations", "500"}};
  const Estimate early = registry_.make("opengv-p3p", p)->solve(generate_problem(easy, 7, 0, 1));
  EXPECT_TRUE(early.success);
  EXPECT_GE(early.hypotheses, 1);
  EXPECT_LT(early.hypotheses, 500);
}

// A sweep config: its seed, samples and solvers, tables before [sweep], and the [sweep] table's lines.
std::string sweep_config(const std::string& head, const std::string& tables, const std::string& sweep) {
  return head + "\n" + tables + "[sweep]\n" + sweep;
}

const std::string kIterationSweep = sweep_config(
    "seed = 11\nsamples = 8\nsolvers = [\"ransac-epnp\", \"epnp-all\", \"opengv-p3p+lm\", \"opengv-p3p\"]",
    "[budget]\nthreshold_px = 5\n",
    "variable = \"max_iterations\"\nvalues = [2, 30, 300]\nnoise_px = 3\noutlier_ratio = 0.4\n");

TEST_F(Budgets, MaxIterationsIsASweepVariableOverTheSameProblems) {
  const SweepConfig config = parse_sweep_config(kIterationSweep, "tradeoff.toml");
  ASSERT_EQ(config.num_levels(), 3);
  for (int l = 0; l < 3; ++l) {
    EXPECT_EQ(config.problem_level(l), 0);
    EXPECT_EQ(config.level_max_iterations(l), static_cast<int64_t>(config.axis.values[l]));
  }
  const SweepResults results = run_sweep(config, quiet());
  // epnp-all takes no budget: the same problems give it the same errors at every level.
  for (int l = 1; l < 3; ++l)
    for (int i = 0; i < 8; ++i)
      EXPECT_EQ(results.results[1][l][i].errors.err3d, results.results[1][0][i].errors.err3d)
          << l << " " << i;
  // The RANSAC ran with each level's budget.
  const std::vector<SummaryRow> rows = summary_rows(results);
  ASSERT_EQ(rows.size(), 12u);
  EXPECT_EQ(rows[0].params, "max_iterations=2;confidence=0.99;threshold_px=5");
  EXPECT_EQ(rows[2].params, "max_iterations=300;confidence=0.99;threshold_px=5");
  EXPECT_EQ(rows[3].params, "");
  EXPECT_EQ(rows[6].params, "max_iterations=2;confidence=0.99;threshold_px=5");  // opengv-p3p+lm's base
  for (const SummaryRow& r : rows) EXPECT_EQ(r.swept, "max_iterations");
  // Levels that differ only in their budget are rows of their own, and read back so.
  const std::string path = temp_path("tradeoff.csv");
  write_summary_csv(rows, path);
  const SummaryTable table = read_summary_csv(path);
  ASSERT_EQ(table.rows.size(), 12u);
  EXPECT_EQ(table.rows[1].max_iterations, 30);
  EXPECT_EQ(join_summaries(config, {table}).size(), 12u);
  // The errors CSV keys its rows by the budget.
  const std::string errors = errors_csv_text(results);
  EXPECT_NE(errors.find("# swept max_iterations\n"), std::string::npos);
  EXPECT_NE(errors.find("\n300,7,"), std::string::npos) << errors;
  // Shards merge to the unsharded run.
  std::vector<std::string> parts;
  for (int k = 1; k <= 2; ++k) {
    SweepRunOptions shard = quiet();
    shard.shard_index = k;
    shard.shard_count = 2;
    parts.push_back(temp_path("tradeoff_part" + std::to_string(k) + ".csv"));
    write_part_csv(run_sweep(config, shard), parts.back());
  }
  const SweepResults merged = merge_parts(parts);
  for (size_t s = 0; s < results.results.size(); ++s)
    for (int l = 0; l < 3; ++l)
      for (int i = 0; i < 8; ++i)
        EXPECT_EQ(merged.results[s][l][i].errors.err3d, results.results[s][l][i].errors.err3d);
  EXPECT_EQ(summary_rows(merged)[2].params, rows[2].params);
}

TEST_F(Budgets, TheSweptBudgetIsGivenInSweepValuesOnly) {
  const std::string sweep =
      "[sweep]\nvariable = \"max_iterations\"\nvalues = [10, 100]\nnoise_px = 1\noutlier_ratio = 0.1\n";
  const auto parsed = [&](const std::string& head) { return parse_sweep_config(head + sweep, "t.toml"); };
  const auto refused = [](const std::string& text, const std::string& needle) {
    const std::string e = error_of<std::runtime_error>([&] { parse_sweep_config(text, "t.toml"); });
    EXPECT_NE(e.find(needle), std::string::npos) << "'" << e << "' lacks '" << needle << "'";
  };
  refused("seed = 1\nsolvers = [\"magsac\"]\n[budget]\nmax_iterations = 5\n" + sweep,
          "max_iterations is the swept variable");
  const SweepConfig own =
      parsed("seed = 1\nsolvers = [\"ransac-epnp\"]\n[solver_options.ransac-epnp]\niterations = 5\n");
  EXPECT_NE(error_of<std::invalid_argument>([&] {
              run_sweep(own, quiet());
            }).find("max_iterations is the swept variable"),
            std::string::npos);
  const std::string head = "seed = 1\nsolvers = [\"magsac\"]\n[sweep]\nvariable = \"max_iterations\"\n";
  refused(head + "values = [10, 2.5]\nnoise_px = 1\noutlier_ratio = 0.1\n",
          "max_iterations level 2.5 is not an integer from 1 to 1000000");
  refused(head + "values = [10]\nnoise_px = 1\n", "missing key 'sweep.outlier_ratio'");
  // A level opengv-p3p cannot run is refused before any problem is solved.
  const SweepConfig low = parse_sweep_config(
      "seed = 1\nsolvers = [\"opengv-p3p\"]\n[sweep]\nvariable = \"max_iterations\"\nvalues = [10, 1]\n"
      "noise_px = 1\noutlier_ratio = 0.1\n",
      "t.toml");
  EXPECT_NE(error_of<std::invalid_argument>([&] { run_sweep(low, quiet()); }).find("at least 2"),
            std::string::npos);
}

const std::string kClusterSweep =
    sweep_config("seed = 3\nsamples = 5\nsolvers = [\"epnp-all\", \"ransac-epnp\"]", "",
                 "variable = \"cluster_size\"\nvalues = [4, 25, 100]\nnoise_px = 2\noutlier_ratio = 0.1\n");

TEST_F(Budgets, ClusterSizeIsASweepVariableWithProblemsSeededPerLevel) {
  const SweepConfig config = parse_sweep_config(kClusterSweep, "clusters.toml");
  for (int l = 0; l < 3; ++l) {
    EXPECT_EQ(config.problem_level(l), l);
    EXPECT_EQ(config.level(l).cluster_size, static_cast<int>(config.axis.values[l]));
    const Problem p = generate_problem(config.level(l), config.seed, config.problem_level(l), 0);
    for (int k = 0; k < p.num_keypoints(); ++k) EXPECT_EQ(p.cluster_size(k), config.level(l).cluster_size);
  }
  const SweepResults a = run_sweep(config, quiet());
  SweepRunOptions one = quiet();
  one.threads = 1;
  const SweepResults b = run_sweep(config, one);
  const std::vector<SummaryRow> rows = summary_rows(a), again = summary_rows(b);
  ASSERT_EQ(rows.size(), 6u);
  for (size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ(rows[i].cluster_size, static_cast<int64_t>(config.axis.values[i % 3]));
    EXPECT_EQ(rows[i].swept, "cluster_size");
    EXPECT_EQ(rows[i].err3d_mean, again[i].err3d_mean);  // deterministic, whatever the threads
  }
  const std::string path = temp_path("clusters.csv");
  write_summary_csv(rows, path);
  EXPECT_EQ(read_summary_csv(path).rows.size(), 6u);
  EXPECT_NE(errors_csv_text(a).find("\n100,4,"), std::string::npos);
  // A problems file's level records cannot tell these levels apart: generate refuses both sweeps.
  for (const std::string& text : {kClusterSweep, kIterationSweep})
    EXPECT_NE(error_of<std::invalid_argument>([&] {
                generate_problem_records(parse_sweep_config(text, "t.toml"));
              }).find("cannot be written as one (run `sweep`)"),
              std::string::npos);
  // Its cluster size lives in sweep.values only; levels are integers in the sweep's range.
  const std::string sweep = kClusterSweep;
  EXPECT_NE(error_of<std::runtime_error>([&] {
              parse_sweep_config("cluster_size = 50\n" + sweep, "t.toml");
            }).find("cluster_size is the swept variable"),
            std::string::npos);
  std::string bad = sweep;
  bad.replace(bad.find("[4, 25, 100]"), 12, "[4, 20000]");
  EXPECT_NE(error_of<std::runtime_error>([&] {
              parse_sweep_config(bad, "t.toml");
            }).find("cluster_size level 20000 is not an integer from 1 to 10000"),
            std::string::npos);
}

TEST_F(Budgets, ListStatesEachRobustSolversDefaultsInOneForm) {
  const testing::CliResult r = testing::run_cli("list");
  ASSERT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(
      r.out.find("ransac-epnp\n    OpenCV solvePnPRansac + EPnP on all correspondences, the paper's "
                 "baseline\n    options: max_iterations confidence threshold_px iterations "
                 "reprojection_px\n    budget defaults: max_iterations=100;confidence=0.99;threshold_px=8\n"),
      std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("magsac\n"), std::string::npos);
  EXPECT_NE(r.out.find("    budget defaults: " + budget_text(MagsacOptions{}.budget()) + "\n",
                       r.out.find("magsac\n")),
            std::string::npos);
  // A solver without a budget has no budget line: epnp-all's entry (the list's first) ends before the next.
  ASSERT_EQ(r.out.rfind("epnp-all\n", 0), 0u) << r.out;
  size_t next = r.out.find('\n');  // the entry ends where a line no longer starts with its indent
  while (next != std::string::npos && next + 1 < r.out.size() && r.out[next + 1] == ' ')
    next = r.out.find('\n', next + 1);
  const std::string entry = r.out.substr(0, next);
  EXPECT_EQ(entry.find("budget"), std::string::npos) << entry;
}

}  // namespace
}  // namespace pnpbench
