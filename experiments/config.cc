#include "experiments/config.h"

#include "common/file_io.h"
#include "common/parse.h"
#include "common/toml_config.h"
#include "experiments/csv.h"
#include "synth/scene_toml.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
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
  if (root.contains("extends"))
    fail(source, "'extends' names other files: it is resolved only for a config read from a file");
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
  if (!solvers->is_array()) fail(source, "key 'solvers' must be an array of solver names or entries");
  std::set<std::string> entry_options;  // labels whose options the entry gives
  for (const toml::node& s : *solvers->as_array()) {
    std::string label;
    if (auto name = s.value_exact<std::string>()) {
      label = *name;
    } else if (const toml::table* entry = s.as_table()) {
      // {label = "...", solver = "...", OPTION = VALUE, ...}: the options belong to the entry.
      const toml::node* solver = entry->get("solver");
      if (!solver || !solver->value_exact<std::string>())
        fail(source, "a solver entry must name its solver: {label = \"...\", solver = \"NAME\", ...}");
      const std::string name = *solver->value_exact<std::string>();
      const toml::node* label_node = entry->get("label");
      if (label_node && !label_node->value_exact<std::string>())
        fail(source, "the label of solver entry '" + name + "' must be a string");
      label = label_node ? *label_node->value_exact<std::string>() : name;
      SolverParams params;
      for (const auto& o : *entry) {
        const std::string key(o.first.str());
        if (key == "solver" || key == "label") continue;
        params.values[key] = node_to_param(o.second, key, source);
      }
      if (label != name) c.solver_of[label] = name;
      if (!params.values.empty()) {
        c.solver_options[label] = params;
        entry_options.insert(label);
      }
    } else {
      fail(source, "key 'solvers' must be an array of solver names (strings) or entries (inline tables)");
    }
    // A solver label is a cell of every summary row: a line break there would split the row.
    const std::string control = control_character_error(label, "a solver name");
    if (!control.empty()) fail(source, "solver name " + quoted_excerpt(label) + " " + control);
    // ... and the first cell: a row that starts with '#' reads as a comment line of the CSV.
    if (!label.empty() && label.front() == '#')
      fail(source, "solver name " + quoted_excerpt(label) +
                       " starts with '#', which makes its summary rows comment lines of the CSV");
    c.solvers.push_back(label);
  }

  if (const toml::node* opts = root.get("solver_options")) {
    if (!opts->is_table()) fail(source, "'solver_options' must be a table of tables");
    for (const auto& kv : *opts->as_table()) {
      const std::string solver(kv.first.str());
      if (!kv.second.is_table()) fail(source, "'solver_options." + solver + "' must be a table");
      if (entry_options.count(solver))
        fail(source, "solver '" + solver + "' has options in its entry and in [solver_options.\"" + solver +
                         "\"]: give them in one place");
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
    if (config.solver_of.count(name))
      throw std::invalid_argument("solver " + quoted_excerpt(name) +
                                  " labels an entry of the sweep config (" + config.solver_of.at(name) +
                                  "): give the added solver another name");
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
  for (const auto& [label, solver] : config.solver_of)
    if (std::find(names.begin(), names.end(), label) == names.end()) expected.solver_of.erase(label);
  toml::table root = toml_config::parse(config.toml_text, "the sweep config");
  toml::array* solvers = root["solvers"].as_array();
  if (solvers == nullptr) throw std::logic_error("with_only_solvers: the config's text has no solvers array");
  // The kept entries as they are written (a labelled entry keeps its table), in the config's order.
  if (solvers->size() != config.solvers.size())
    throw std::logic_error("with_only_solvers: the config's text lists other solvers than the config");
  for (size_t i = config.solvers.size(); i-- > 0;)
    if (std::find(names.begin(), names.end(), config.solvers[i]) == names.end())
      solvers->erase(solvers->begin() + static_cast<std::ptrdiff_t>(i));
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

namespace {

// `src` merged into `dst`: a table of both merged key by key, anything else (a value, an array) replaced.
void merge_into(toml::table& dst, const toml::table& src) {
  for (const auto& [key, node] : src) {
    toml::node* mine = dst.get(key);
    if (mine && mine->is_table() && node.is_table()) {
      merge_into(*mine->as_table(), *node.as_table());
      continue;
    }
    node.visit([&, k = std::string(key.str())](const auto& value) { dst.insert_or_assign(k, value); });
  }
}

// The labels an array of solver entries gives (a name, or an entry's label or else its solver).
std::set<std::string> entry_labels(const toml::node& solvers) {
  std::set<std::string> out;
  if (const toml::array* a = solvers.as_array())
    for (const toml::node& e : *a) {
      if (auto name = e.value_exact<std::string>()) out.insert(*name);
      if (const toml::table* t = e.as_table()) {
        const toml::node* label = t->get("label") ? t->get("label") : t->get("solver");
        if (label && label->value_exact<std::string>()) out.insert(*label->value_exact<std::string>());
      }
    }
  return out;
}

// The config of `path` with its `extends` resolved: each file it names (a path, or a list of them, relative
// to `path`'s folder) resolved in turn and merged in order, then `path`'s own keys over them. `chain` holds
// the files being resolved, to refuse a cycle.
toml::table resolved_config(const std::string& path, std::vector<std::string>* chain) {
  namespace fs = std::filesystem;
  toml::table root = toml_config::parse(read_file_text(path, "config file"), path);
  const toml::node* extends = root.get("extends");
  if (!extends) return root;
  std::vector<std::string> parents;
  if (auto one = extends->value_exact<std::string>()) {
    parents.push_back(*one);
  } else if (const toml::array* list = extends->as_array()) {
    for (const toml::node& e : *list) {
      if (!e.value_exact<std::string>()) fail(path, "'extends' must be a file name or a list of them");
      parents.push_back(*e.value_exact<std::string>());
    }
  } else {
    fail(path, "'extends' must be a file name or a list of them");
  }
  if (parents.empty()) fail(path, "'extends' names no file");
  toml::table merged;
  for (const std::string& parent : parents) {
    if (parent.empty()) fail(path, "'extends' names an empty path");
    const fs::path file =
        fs::path(parent).is_absolute() ? fs::path(parent) : fs::path(path).parent_path() / parent;
    std::error_code ec;
    const std::string key = fs::weakly_canonical(file, ec).string();
    if (std::find(chain->begin(), chain->end(), key) != chain->end()) {
      std::string cycle;
      for (const std::string& c : *chain) cycle += c + " -> ";
      fail(path, "'extends' makes a cycle: " + cycle + key);
    }
    chain->push_back(key);
    merge_into(merged, resolved_config(file.string(), chain));
    chain->pop_back();
  }
  root.erase("extends");
  // A config that lists its own solvers inherits the options of those only: the parents' options of solvers
  // it leaves out would name solvers that are not in the sweep.
  if (const toml::node* solvers = root.get("solvers"))
    if (toml::table* options = merged["solver_options"].as_table()) {
      const std::set<std::string> kept = entry_labels(*solvers);
      for (auto it = options->begin(); it != options->end();)
        it = kept.count(std::string(it->first.str())) ? std::next(it) : options->erase(it);
    }
  // A name is a config's own (it names the output files): never inherited.
  merged.erase("name");
  // A [sweep] over a variable of its own shares nothing with the parent's.
  if (const toml::table* sweep = root["sweep"].as_table())
    if (sweep->contains("variable")) merged.erase("sweep");
  merge_into(merged, root);
  return merged;
}

}  // namespace

SweepConfig load_sweep_config(const std::string& path) {
  std::vector<std::string> chain;
  std::error_code ec;
  chain.push_back(std::filesystem::weakly_canonical(path, ec).string());
  std::string text = read_file_text(path, "config file");
  // A config that extends others is kept as the one table it resolves to, so that a part file carries the
  // whole sweep to `merge` whatever files the config named.
  if (toml_config::parse(text, path).contains("extends")) {
    std::ostringstream os;
    os << resolved_config(path, &chain) << '\n';
    text = os.str();
  }
  SweepConfig c = parse_sweep_config(text, path);
  if (c.name.empty()) {
    std::string stem = path.substr(path.find_last_of('/') + 1);
    c.name = stem.substr(0, stem.find_last_of('.'));
    if (!file_name_error(c.name).empty())
      throw std::runtime_error(path + ": the file's stem " + quoted_excerpt(c.name) + " " +
                               file_name_error(c.name) + ": give the sweep a plain name (key 'name')");
  }
  return c;
}

void refuse_output_over_option_files(const std::string& out, const std::string& out_what,
                                     const std::string& solver, const SolverParams& params) {
  for (const auto& [key, value] : params.values)
    refuse_output_over_input(out, out_what, value, "that option " + key + " of " + solver + " names,");
}

void refuse_output_over_config_files(const std::string& out, const std::string& out_what,
                                     const SweepConfig& config) {
  for (const auto& [solver, params] : config.solver_options)
    refuse_output_over_option_files(out, out_what, solver, params);
}

}  // namespace pnpbench
