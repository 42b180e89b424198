#include "experiments/config.h"

#include "common/file_io.h"
#include "common/parse.h"
#include "common/toml_config.h"
#include "experiments/csv.h"
#include "synth/scene_toml.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>
#include <set>
#include <sstream>
#include <stdexcept>
#include <utility>

namespace pnpbench {
namespace {

using toml_config::fail;
using toml_config::reject_unknown_keys;

std::string node_to_param(const toml::node& node, const std::string& name, const std::string& source) {
  if (auto s = node.value_exact<std::string>()) return *s;
  if (node.is_integer()) return std::to_string(node.as_integer()->get());
  if (node.is_floating_point()) {
    std::ostringstream os;
    os.precision(17);
    os << node.as_floating_point()->get();
    return os.str();
  }
  if (node.is_boolean()) return node.as_boolean()->get() ? "true" : "false";
  fail(source, "solver option '" + name + "' must be a string, number or boolean");
}

// The [budget] table (experiments/sweep.h, SweepConfig::budget), its values as solver options.
void read_budget_table(const toml::table& root, const std::string& source, SweepConfig* c) {
  const toml::node* node = root.get("budget");
  if (!node) return;
  if (!node->is_table()) fail(source, "'budget' must be a table (max_iterations, confidence, threshold_px)");
  const toml::table& budget = *node->as_table();
  reject_unknown_keys(budget, {"max_iterations", "confidence", "threshold_px"}, "budget.", source);
  if (budget.get("max_iterations"))
    c->budget.values["max_iterations"] = std::to_string(toml_config::integer_value(
        budget, "max_iterations", "budget.", source, nullptr, 1, kMaxRansacIterations));
  const auto real = [&](const char* key, auto in_range, const char* allowed) {
    const toml::node* v = budget.get(key);
    if (!v) return;
    const double x = toml_config::number(*v, std::string("budget.") + key, source);
    if (!in_range(x))
      fail(source, std::string("budget.") + key + " " + format_exact(x) +
                       " is out of range (allowed: " + allowed + ")");
    c->budget.values[key] = node_to_param(*v, key, source);
  };
  real(
      "confidence", [](double x) { return x > 0 && x < 1; }, "strictly between 0 and 1");
  real(
      "threshold_px", [](double x) { return x > 0 && x <= kMaxThresholdPx; }, "more than 0, at most 10000");
}

}  // namespace

SweepConfig parse_sweep_config(const std::string& text, const std::string& source) {
  const toml::table root = toml_config::parse(text, source);
  reject_unknown_keys(root,
                      {"name", "preset", "corr_type", "cluster_size", "samples", "seed", "failure_policy",
                       "pose_validity", "solvers", "solver_options", "sweep", "repeats", "scene", "budget"},
                      "", source);
  SweepConfig c;
  const std::string point = "point", exclude = "exclude", checked = "checked", empty;
  c.name = toml_config::string_value(root, "name", "", source, &empty);
  // The name becomes file names (NAME.csv, reproduce's OUT_DIR/NAME.png) and a part file's header line.
  if (root.get("name") && !file_name_error(c.name).empty())
    fail(source, "name " + quoted_excerpt(c.name) + " " + file_name_error(c.name) +
                     " (it names the output files: a plain name, no path)");
  try {
    c.base.corr_type = parse_corr_type(toml_config::string_value(root, "corr_type", "", source, &point));
    c.failure_policy =
        parse_failure_policy(toml_config::string_value(root, "failure_policy", "", source, &exclude));
    c.pose_validity =
        parse_pose_validity(toml_config::string_value(root, "pose_validity", "", source, &checked));
  } catch (const std::invalid_argument& e) {
    fail(source, e.what());
  }
  c.base.scene = read_config_scene(root, source);
  const int64_t d_m = 200, d_samples = 2000, d_repeats = 1;
  c.base.cluster_size = static_cast<int>(
      toml_config::integer_value(root, "cluster_size", "", source, &d_m, 1, kMaxSweepClusterSize));
  c.samples = toml_config::integer_value(root, "samples", "", source, &d_samples, 1, kMaxSweepSamples,
                                         kTooManySamples);
  c.repeats = static_cast<int>(
      toml_config::integer_value(root, "repeats", "", source, &d_repeats, 1, kMaxSweepRepeats));
  c.seed = static_cast<uint64_t>(
      toml_config::integer_value(root, "seed", "", source, nullptr, 0, std::numeric_limits<int64_t>::max()));

  const toml::node* solvers = root.get("solvers");
  if (!solvers) fail(source, "missing key 'solvers'");
  if (!solvers->is_array()) fail(source, "key 'solvers' must be an array of solver names");
  for (const toml::node& s : *solvers->as_array()) {
    auto name = s.value_exact<std::string>();
    if (!name) fail(source, "key 'solvers' must be an array of strings");
    // A solver name is a cell of every summary row: a line break there would split the row.
    const std::string control = control_character_error(*name, "a solver name");
    if (!control.empty()) fail(source, "solver name " + quoted_excerpt(*name) + " " + control);
    // ... and the first cell: a row that starts with '#' reads as a comment line of the CSV.
    if (!name->empty() && name->front() == '#')
      fail(source, "solver name " + quoted_excerpt(*name) +
                       " starts with '#', which makes its summary rows comment lines of the CSV");
    c.solvers.push_back(*name);
  }

  if (const toml::node* opts = root.get("solver_options")) {
    if (!opts->is_table()) fail(source, "'solver_options' must be a table of tables");
    for (const auto& kv : *opts->as_table()) {
      const std::string solver(kv.first.str());
      if (!kv.second.is_table()) fail(source, "'solver_options." + solver + "' must be a table");
      SolverParams params;
      for (const auto& o : *kv.second.as_table())
        params.values[std::string(o.first.str())] =
            node_to_param(o.second, std::string(o.first.str()), source);
      c.solver_options[solver] = params;
    }
  }

  read_budget_table(root, source, &c);

  const toml::node* sweep_node = root.get("sweep");
  if (!sweep_node) fail(source, "missing table '[sweep]'");
  if (!sweep_node->is_table()) fail(source, "'sweep' must be a table");
  const toml::table& sweep = *sweep_node->as_table();
  reject_unknown_keys(sweep, {"variable", "values", "noise_px", "outlier_ratio"}, "sweep.", source);
  const std::string variable = toml_config::string_value(sweep, "variable", "sweep.", source, nullptr);
  const auto& variables = sweep_variables();
  const auto known =
      std::find_if(variables.begin(), variables.end(), [&](const auto& v) { return variable == v.first; });
  if (known == variables.end()) {
    std::string names;
    for (const auto& v : variables) names += (names.empty() ? "'" : ", '") + v.first + "'";
    fail(source, "sweep.variable must be one of " + names + ", got " + quoted_excerpt(variable));
  }
  c.axis.variable = known->second;
  if (sweep.get(variable))
    fail(source, "sweep." + variable + " is the swept variable: give its levels in sweep.values only");
  // The swept variable has its levels in sweep.values only; elsewhere in the file it would be a second value.
  if (c.axis.variable == SweepVariable::kClusterSize && root.get("cluster_size"))
    fail(source,
         "cluster_size is the swept variable: give its levels in sweep.values only, not as the "
         "top-level key cluster_size");
  if (c.axis.variable == SweepVariable::kMaxIterations && c.budget.has("max_iterations"))
    fail(source,
         "max_iterations is the swept variable: give its levels in sweep.values only, not as "
         "budget.max_iterations");
  const toml::node* values = sweep.get("values");
  if (!values) fail(source, "missing key 'sweep.values'");
  c.axis.values = toml_config::numbers(*values, "sweep.values", source);
  // The levels that are not swept live in the base options; level(l) sets the swept one.
  for (const auto& [key, field] : {std::make_pair("noise_px", &GeneratorOptions::noise_px),
                                   std::make_pair("outlier_ratio", &GeneratorOptions::outlier_ratio)}) {
    if (variable == key) continue;
    const toml::node* fixed = sweep.get(key);
    if (!fixed)
      fail(source,
           "missing key 'sweep." + std::string(key) + "' (the fixed level while " + variable + " is swept)");
    c.base.*field = toml_config::number(*fixed, "sweep." + std::string(key), source);
  }

  const std::string err = c.check();
  if (!err.empty()) fail(source, err);
  c.toml_text = text;
  return c;
}

namespace {

// `root` written out and read back as the config of `config`'s name, samples, seed and pose_validity (which
// may be overrides of its text); it must be the sweep `expected` describes: merge rebuilds a part's config
// from its text and checks the fingerprint.
SweepConfig reparsed(const toml::table& root, const SweepConfig& config, const SweepConfig& expected,
                     const char* caller, const char* source) {
  std::ostringstream text;
  text << root << '\n';
  SweepConfig out;
  try {
    out = parse_sweep_config(text.str(), source);
  } catch (const std::runtime_error& e) {
    throw std::invalid_argument(e.what());  // a name the config format cannot hold
  }
  out.name = config.name;
  out.samples = config.samples;
  out.seed = config.seed;
  out.pose_validity = config.pose_validity;
  if (out.fingerprint() != expected.fingerprint())
    throw std::logic_error(std::string(caller) + ": the rewritten config text does not give the same sweep");
  return out;
}

}  // namespace

SweepConfig with_added_solvers(const SweepConfig& config,
                               const std::vector<std::pair<std::string, SolverParams>>& added) {
  SweepConfig expected = config;
  toml::table root = toml_config::parse(config.toml_text, "the sweep config");
  if (!root.contains("solver_options")) root.insert("solver_options", toml::table{});
  toml::array* solvers = root["solvers"].as_array();
  toml::table* options = root["solver_options"].as_table();
  if (solvers == nullptr || options == nullptr)
    throw std::logic_error("with_added_solvers: the config's text has no solvers array or options table");
  for (const auto& [name, params] : added) {
    if (config.solver_options.count(name))
      throw std::invalid_argument("solver " + quoted_excerpt(name) +
                                  " has options in the sweep config ([solver_options.\"" + name +
                                  "\"]), but it is not the config's to configure");
    if (std::find(config.solvers.begin(), config.solvers.end(), name) == config.solvers.end()) {
      solvers->push_back(name);
      expected.solvers.push_back(name);
    }
    toml::table table;
    for (const auto& [key, value] : params.values) table.insert(key, value);
    options->insert(name, std::move(table));
    expected.solver_options[name] = params;
  }
  return reparsed(root, config, expected, "with_added_solvers", "the sweep config with the added solvers");
}

SweepConfig with_only_solvers(const SweepConfig& config, const std::vector<std::string>& names) {
  if (names.empty()) throw std::invalid_argument("with_only_solvers: no solver named");
  std::string listed;
  for (const std::string& s : config.solvers) listed += (listed.empty() ? "" : ", ") + s;
  for (size_t i = 0; i < names.size(); ++i) {
    if (std::find(config.solvers.begin(), config.solvers.end(), names[i]) == config.solvers.end())
      throw std::invalid_argument("solver " + quoted_excerpt(names[i]) + " is not one of the sweep's (" +
                                  listed + ")");
    if (std::find(names.begin(), names.begin() + static_cast<std::ptrdiff_t>(i), names[i]) !=
        names.begin() + static_cast<std::ptrdiff_t>(i))
      throw std::invalid_argument("solver " + quoted_excerpt(names[i]) + " is named twice");
  }
  SweepConfig expected = config;
  expected.solvers.clear();
  for (const std::string& s : config.solvers)  // the config's order, whatever the order of `names`
    if (std::find(names.begin(), names.end(), s) != names.end()) expected.solvers.push_back(s);
  toml::table root = toml_config::parse(config.toml_text, "the sweep config");
  toml::array* solvers = root["solvers"].as_array();
  if (solvers == nullptr) throw std::logic_error("with_only_solvers: the config's text has no solvers array");
  solvers->clear();
  for (const std::string& s : expected.solvers) solvers->push_back(s);
  if (toml::table* options = root["solver_options"].as_table()) {
    for (const auto& [name, params] : config.solver_options) {
      if (std::find(expected.solvers.begin(), expected.solvers.end(), name) == expected.solvers.end()) {
        options->erase(name);
        expected.solver_options.erase(name);
      }
    }
  }
  return reparsed(root, config, expected, "with_only_solvers", "the sweep config with some of its solvers");
}

SweepConfig load_sweep_config(const std::string& path) {
  SweepConfig c = parse_sweep_config(read_file_text(path, "config file"), path);
  if (c.name.empty()) {
    std::string stem = path.substr(path.find_last_of('/') + 1);
    c.name = stem.substr(0, stem.find_last_of('.'));
    if (!file_name_error(c.name).empty())
      throw std::runtime_error(path + ": the file's stem " + quoted_excerpt(c.name) + " " +
                               file_name_error(c.name) + ": give the sweep a plain name (key 'name')");
  }
  return c;
}

}  // namespace pnpbench
