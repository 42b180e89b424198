#include "experiments/config.h"

#include <toml++/toml.h>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>

namespace pnpbench {
namespace {

[[noreturn]] void fail(const std::string& source, const std::string& what) {
  throw std::runtime_error(source + ": " + what);
}

void reject_unknown_keys(const toml::table& table, const std::set<std::string>& known,
                         const std::string& where, const std::string& source) {
  for (const auto& kv : table) {
    const std::string key(kv.first.str());
    if (!known.count(key)) {
      std::string list;
      for (const std::string& k : known) list += (list.empty() ? "" : ", ") + k;
      fail(source, "unknown key '" + where + key + "' (known: " + list + ")");
    }
  }
}

std::string get_string(const toml::table& t, const std::string& key, const std::string& where,
                       const std::string& source, const std::string* fallback) {
  const toml::node* node = t.get(key);
  if (!node) {
    if (fallback) return *fallback;
    fail(source, "missing key '" + where + key + "'");
  }
  if (auto v = node->value<std::string>()) return *v;
  fail(source, "key '" + where + key + "' must be a string");
}

double get_number(const toml::node* node, const std::string& name, const std::string& source) {
  if (node->is_integer()) return static_cast<double>(node->as_integer()->get());
  if (node->is_floating_point()) return node->as_floating_point()->get();
  fail(source, "'" + name + "' must be a number");
}

int64_t get_integer(const toml::table& t, const std::string& key, const std::string& source,
                    const int64_t* fallback) {
  const toml::node* node = t.get(key);
  if (!node) {
    if (fallback) return *fallback;
    fail(source, "missing key '" + key + "'");
  }
  if (!node->is_integer()) fail(source, "key '" + key + "' must be an integer");
  return node->as_integer()->get();
}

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

}  // namespace

SweepConfig parse_sweep_config(const std::string& text, const std::string& source) {
  toml::table root;
  try {
    root = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    std::ostringstream os;
    os << "line " << e.source().begin.line << ", column " << e.source().begin.column << ": "
       << e.description();
    fail(source, "TOML parse error at " + os.str());
  }
  reject_unknown_keys(root,
                      {"name", "preset", "corr_type", "cluster_size", "samples", "seed", "failure_policy",
                       "solvers", "solver_options", "sweep", "repeats"},
                      "", source);
  SweepConfig c;
  const std::string paper = "paper", point = "point", exclude = "exclude", empty;
  c.name = get_string(root, "name", "", source, &empty);
  try {
    c.base.preset = parse_preset(get_string(root, "preset", "", source, &paper));
    c.base.corr_type = parse_corr_type(get_string(root, "corr_type", "", source, &point));
    c.failure_policy = parse_failure_policy(get_string(root, "failure_policy", "", source, &exclude));
  } catch (const std::invalid_argument& e) {
    fail(source, e.what());
  }
  const int64_t d_m = 200, d_samples = 2000;
  c.base.cluster_size = static_cast<int>(get_integer(root, "cluster_size", source, &d_m));
  c.samples = get_integer(root, "samples", source, &d_samples);
  const int64_t d_repeats = 1;
  c.repeats = static_cast<int>(get_integer(root, "repeats", source, &d_repeats));
  const int64_t seed = get_integer(root, "seed", source, nullptr);
  if (seed < 0) fail(source, "seed must be >= 0");
  c.seed = static_cast<uint64_t>(seed);

  const toml::node* solvers = root.get("solvers");
  if (!solvers) fail(source, "missing key 'solvers'");
  if (!solvers->is_array()) fail(source, "key 'solvers' must be an array of solver names");
  for (const toml::node& s : *solvers->as_array()) {
    auto name = s.value_exact<std::string>();
    if (!name) fail(source, "key 'solvers' must be an array of strings");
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

  const toml::node* sweep_node = root.get("sweep");
  if (!sweep_node) fail(source, "missing table '[sweep]'");
  if (!sweep_node->is_table()) fail(source, "'sweep' must be a table");
  const toml::table& sweep = *sweep_node->as_table();
  reject_unknown_keys(sweep, {"variable", "values", "noise_px", "outlier_ratio"}, "sweep.", source);
  const std::string variable = get_string(sweep, "variable", "sweep.", source, nullptr);
  std::string fixed_key;
  if (variable == "noise_px") {
    c.axis.variable = SweepVariable::kNoise;
    fixed_key = "outlier_ratio";
  } else if (variable == "outlier_ratio") {
    c.axis.variable = SweepVariable::kOutliers;
    fixed_key = "noise_px";
  } else {
    fail(source, "sweep.variable must be 'noise_px' or 'outlier_ratio', got '" + variable + "'");
  }
  if (sweep.get(variable))
    fail(source, "sweep." + variable + " is the swept variable: give its levels in sweep.values only");
  const toml::node* values = sweep.get("values");
  if (!values) fail(source, "missing key 'sweep.values'");
  if (!values->is_array()) fail(source, "key 'sweep.values' must be an array of numbers");
  for (const toml::node& v : *values->as_array())
    c.axis.values.push_back(get_number(&v, "sweep.values", source));
  const toml::node* fixed = sweep.get(fixed_key);
  if (!fixed)
    fail(source, "missing key 'sweep." + fixed_key + "' (the fixed level while " + variable + " is swept)");
  // The fixed level lives in the base options; level(l) sets the swept one.
  (c.axis.variable == SweepVariable::kNoise ? c.base.outlier_ratio : c.base.noise_px) =
      get_number(fixed, "sweep." + fixed_key, source);

  const std::string err = c.check();
  if (!err.empty()) fail(source, err);
  c.toml_text = text;
  return c;
}

SweepConfig load_sweep_config(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open config file");
  std::stringstream ss;
  ss << in.rdbuf();
  SweepConfig c = parse_sweep_config(ss.str(), path);
  if (c.name.empty()) {
    std::string stem = path.substr(path.find_last_of('/') + 1);
    c.name = stem.substr(0, stem.find_last_of('.'));
  }
  return c;
}

}  // namespace pnpbench
