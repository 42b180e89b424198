// `pnpbench reproduce`: each config of a folder is swept into OUT_DIR/NAME.csv, a solver that cannot run
// here is left out and named (never replaced), the numbers are those of a plain sweep of the same config,
// and --quick thins long sweeps.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "experiments/compare.h"
#include "experiments/config.h"
#include "experiments/register_all.h"
#include "experiments/reproduce.h"
#include "experiments/summary.h"
#include "experiments/sweep.h"
#include "tests/expect_error.h"
#include "tests/temp_path.h"

namespace pnpbench {
namespace {

namespace fs = std::filesystem;

std::string fresh_dir(const std::string& name) {
  const fs::path dir = fs::path(pnpbench::testing::temp_path("reproduce_" + name));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir.string();
}

void write(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

std::string config_text(const std::string& name, const std::string& solvers, const std::string& values) {
  return "name = \"" + name + "\"\nseed = 2020\nsamples = 12\nsolvers = [" + solvers +
         "]\n[sweep]\nvariable = \"noise_px\"\nvalues = [" + values + "]\noutlier_ratio = 0.1\n";
}

ReproduceOptions options_for(const std::string& configs, const std::string& out) {
  ReproduceOptions o;
  o.config_dir = configs;
  o.out_dir = out;
  o.progress = false;
  o.threads = 2;
  o.plot_script = std::string(PNPBENCH_SOURCE_DIR) + "/plots/plot_sweep.py";
  return o;
}

class Reproduce : public ::testing::Test {
 protected:
  void SetUp() override { register_all_solvers(); }
};

TEST_F(Reproduce, LeavesOutWhatCannotRunAndWritesThePlainSweepsNumbers) {
  const std::string configs = fresh_dir("configs"), out = fresh_dir("out");
  write(configs + "/a_point.toml",
        config_text("a_point", "\"no-such-solver\", \"ransac-epnp\", \"ransac-p3p\"", "0, 8"));
  write(configs + "/b_none.toml", config_text("b_none", "\"no-such-solver\"", "0"));
  write(configs + "/notes.txt", "not a config");
  ReproduceOptions options = options_for(configs, out);
  options.plots = false;
  const ReproduceReport report = reproduce(options);

  ASSERT_EQ(report.figures.size(), 2u);  // sorted by file name, the .txt ignored
  const ReproducedFigure& a = report.figures[0];
  EXPECT_EQ(a.name, "a_point");
  EXPECT_EQ(a.solvers, (std::vector<std::string>{"ransac-epnp", "ransac-p3p"}));
  ASSERT_EQ(a.left_out.size(), 1u);
  EXPECT_EQ(a.left_out[0].name, "no-such-solver");
  EXPECT_EQ(a.left_out[0].reason, "not registered in this build");
  EXPECT_EQ(a.csv_path, out + "/a_point.csv");
  EXPECT_TRUE(report.figures[1].solvers.empty());
  EXPECT_FALSE(fs::exists(out + "/b_none.csv"));
  EXPECT_EQ(report.plot_note, "plots skipped: --no-plots");
  const std::string summary = format_reproduce_report(report);
  EXPECT_NE(summary.find("left out: no-such-solver"), std::string::npos) << summary;
  EXPECT_NE(summary.find("b_none: not run"), std::string::npos) << summary;

  // The same numbers as one `pnpbench sweep` of the config without the solver that cannot run (reproduce
  // sweeps solver by solver and joins the rows).
  SweepConfig plain = load_sweep_config(configs + "/a_point.toml");
  plain.solvers = {"ransac-epnp", "ransac-p3p"};
  SweepRunOptions run;
  run.progress = false;
  write_summary_csv(run_sweep(plain, run), out + "/plain.csv");
  const SummaryTable got = read_summary_csv(a.csv_path), want = read_summary_csv(out + "/plain.csv");
  ASSERT_EQ(got.rows.size(), 4u);
  ASSERT_EQ(got.rows.size(), want.rows.size());
  for (size_t i = 0; i < got.rows.size(); ++i) {
    for (const std::string& column : want.columns) {
      if (column == "ms_per_solve" || column == "ms_median") continue;
      EXPECT_EQ(got.rows[i].cell(column), want.rows[i].cell(column)) << column;
    }
  }
}

void expect_same_numbers(const std::string& a, const std::string& b) {
  const SummaryTable x = read_summary_csv(a), y = read_summary_csv(b);
  ASSERT_EQ(x.columns, y.columns);
  ASSERT_EQ(x.rows.size(), y.rows.size());
  for (size_t i = 0; i < x.rows.size(); ++i) {
    for (const std::string& column : x.columns) {
      if (column == "ms_per_solve" || column == "ms_median") continue;
      EXPECT_EQ(x.rows[i].cell(column), y.rows[i].cell(column)) << column << " of row " << i;
    }
  }
}

TEST_F(Reproduce, TheCacheGivesTheSameCsvAndFollowsTheConfig) {
  const std::string configs = fresh_dir("cache_configs"), cache = fresh_dir("cache");
  write(configs + "/c.toml", config_text("c", "\"ransac-epnp\", \"ransac-p3p\"", "0, 6"));
  ReproduceOptions options = options_for(configs, fresh_dir("cache_out1"));
  options.plots = false;
  options.cache_dir = cache;
  ReproduceReport first = reproduce(options);
  EXPECT_TRUE(first.figures[0].cached.empty());
  options.out_dir = fresh_dir("cache_out2");
  ReproduceReport second = reproduce(options);
  EXPECT_EQ(second.figures[0].cached, (std::vector<std::string>{"ransac-epnp", "ransac-p3p"}));
  expect_same_numbers(first.figures[0].csv_path, second.figures[0].csv_path);
  // The per-problem errors beside each CSV, a column per solver, the same from the cache; a level's mean of
  // a column is the summary's err3d_mean.
  using pnpbench::testing::file_contents;
  const std::string errors = file_contents(options.out_dir + "/c.errors.csv");
  EXPECT_EQ(errors, file_contents(first.out_dir + "/c.errors.csv"));
  EXPECT_NE(errors.find("\nlevel,index,ransac-epnp,ransac-p3p\n"), std::string::npos)
      << errors.substr(0, 300);
  std::istringstream lines(errors);
  std::string line;
  double sum = 0;
  int count = 0;
  while (std::getline(lines, line))
    if (line.rfind("0,", 0) == 0 && line.find(",,") == std::string::npos && line.back() != ',') {
      sum += std::stod(line.substr(line.find(',', 2) + 1));  // ransac-epnp at level 0
      ++count;
    }
  const SummaryTable summary = read_summary_csv(second.figures[0].csv_path);
  ASSERT_EQ(count, summary.rows[0].samples - summary.rows[0].failures);
  EXPECT_NEAR(sum / count, summary.rows[0].err3d_mean, 1e-8 * summary.rows[0].err3d_mean);
  // Another sample count is another sweep: nothing reused.
  options.samples = 5;
  options.out_dir = fresh_dir("cache_out3");
  EXPECT_TRUE(reproduce(options).figures[0].cached.empty());
}

TEST_F(Reproduce, ExcludedSolversAreLeftOutAndNamed) {
  const std::string configs = fresh_dir("exclude_configs");
  write(configs + "/e.toml", config_text("e", "\"ransac-epnp\", \"ransac-p3p\"", "0"));
  ReproduceOptions options = options_for(configs, fresh_dir("exclude_out"));
  options.plots = false;
  options.exclude = {"ransac-p3p"};
  const ReproduceReport report = reproduce(options);
  EXPECT_EQ(report.figures[0].solvers, std::vector<std::string>{"ransac-epnp"});
  ASSERT_EQ(report.figures[0].left_out.size(), 1u);
  EXPECT_EQ(report.figures[0].left_out[0].reason, "excluded by --exclude");
  EXPECT_EQ(read_summary_csv(report.figures[0].csv_path).rows.size(), 1u);
  // Issue 38: a name no figure has (a typo) was ignored; it is an error before any sweep.
  options.exclude = {"ransac-p3p", "ransac-p4p"};
  options.out_dir = configs + "/never";
  try {
    reproduce(options);
    ADD_FAILURE() << "--exclude of an unknown name accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()), "--exclude 'ransac-p4p': no config of " + configs +
                                         " has that solver (they have ransac-epnp, ransac-p3p)");
  }
  EXPECT_FALSE(std::filesystem::exists(options.out_dir));
}

TEST_F(Reproduce, NamesWhyASolverCannotRun) {
  SweepConfig config = parse_sweep_config(config_text("x", "\"ransac-epnp\"", "0"), "x.toml");
  EXPECT_EQ(solver_unavailable_reason(config, "ransac-epnp"), "");
  config.base.corr_type = CorrType::kVector;
  EXPECT_NE(solver_unavailable_reason(config, "ransac-epnp").find("does not take vector correspondences"),
            std::string::npos);
  config.base.corr_type = CorrType::kPoint;
  config.solver_options["ransac-epnp"].values["iterationz"] = "5";
  EXPECT_NE(solver_unavailable_reason(config, "ransac-epnp").find("iterationz"), std::string::npos);
}

TEST_F(Reproduce, QuickThinsLongSweepsAndDrawsWhereMatplotlibIs) {
  const std::string configs = fresh_dir("quick_configs"), out = fresh_dir("quick_out");
  std::string values;
  for (int v = 0; v <= 30; ++v) values += (v ? ", " : "") + std::to_string(v);
  write(configs + "/long.toml", config_text("long", "\"ransac-p3p\"", values));
  ReproduceOptions options = options_for(configs, out);
  options.quick = true;
  options.samples = 3;
  const ReproduceReport report = reproduce(options);
  ASSERT_EQ(report.figures.size(), 1u);
  EXPECT_EQ(report.figures[0].levels, 11);  // sigma = 0, 3, ..., 30
  EXPECT_EQ(report.figures[0].samples, 3);
  const SummaryTable table = read_summary_csv(out + "/long.csv");
  ASSERT_EQ(table.rows.size(), 11u);
  EXPECT_EQ(table.rows[1].cell("noise_px"), "3");
  EXPECT_EQ(table.rows[10].cell("noise_px"), "30");

  const bool matplotlib = std::system("/usr/bin/python3 -c 'import matplotlib' >/dev/null 2>&1") == 0;
  if (matplotlib) {
    EXPECT_TRUE(report.plotted) << report.plot_note;
    EXPECT_GT(fs::file_size(out + "/long.png"), 1000u);
    EXPECT_GT(fs::file_size(out + "/long.svg"), 1000u);
  } else {
    EXPECT_FALSE(report.plotted);
    EXPECT_EQ(report.plot_note.rfind("plots skipped", 0), 0u) << report.plot_note;
  }
}

// Issue 28: a cache or out-dir it cannot write, or a config name too long for the files it makes, failed only
// after the sweeps had run; now before the first one (no figure written).
TEST_F(Reproduce, UnwritableOutputsAreRefusedBeforeAnySweep) {
  const std::string configs = fresh_dir("outputs_configs");
  write(configs + "/a.toml", config_text("a", "\"ransac-epnp\"", "1"));
  const std::string out = fresh_dir("outputs_out");
  write(out + "/file", "x");
  ReproduceOptions o = options_for(configs, out + "/figs");
  o.cache_dir = out + "/file/cache";
  EXPECT_EQ(testing::error_of<std::invalid_argument>([&] { reproduce(o); }),
            "--cache '" + out + "/file/cache/x': '" + out + "/file' is not a directory");
  EXPECT_FALSE(fs::exists(out + "/figs"));
  const std::string name(250, 'a');
  write(configs + "/a.toml", config_text(name, "\"ransac-epnp\"", "1"));
  o.cache_dir.clear();
  EXPECT_NE(testing::error_of<std::invalid_argument>([&] {
              reproduce(o);
            }).find("(261 characters) is longer than the file system's limit of 255 bytes"),
            std::string::npos);
  EXPECT_FALSE(fs::exists(out + "/figs"));
}

TEST_F(Reproduce, AFolderWithoutConfigsIsAnError) {
  const std::string empty = fresh_dir("empty");
  EXPECT_EQ(
      testing::error_of<std::runtime_error>([&] { reproduce(options_for(empty, fresh_dir("empty_out"))); }),
      empty + ": holds no *.toml sweep config");
  EXPECT_EQ(
      testing::error_of<std::runtime_error>(
          [&] { reproduce(options_for("/nonexistent/pnpbench", fresh_dir("none_out"))); }),
      "/nonexistent/pnpbench: no such directory of sweep configs (run from the repository root, or pass "
      "--configs DIR)");
}

}  // namespace
}  // namespace pnpbench
