#include "common/toml_config.h"

#include <sstream>

#include <stdexcept>
#include "common/parse.h"

namespace pnpbench::toml_config {

void fail(const std::string& source, const std::string& what) {
  throw std::runtime_error(source + ": " + what);
}

toml::table parse(const std::string& text, const std::string& source) {
  try {
    return toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    std::ostringstream os;
    os << "TOML parse error at line " << e.source().begin.line << ", column " << e.source().begin.column
       << ": " << e.description();
    fail(source, os.str());
  }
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

std::string string_value(const toml::table& table, const std::string& key, const std::string& where,
                         const std::string& source, const std::string* fallback) {
  const toml::node* node = table.get(key);
  if (!node) {
    if (fallback) return *fallback;
    fail(source, "missing key '" + where + key + "'");
  }
  if (auto v = node->value_exact<std::string>()) return *v;
  fail(source, "key '" + where + key + "' must be a string");
}

int64_t integer_value(const toml::table& table, const std::string& key, const std::string& where,
                      const std::string& source, const int64_t* fallback) {
  const toml::node* node = table.get(key);
  if (!node) {
    if (fallback) return *fallback;
    fail(source, "missing key '" + where + key + "'");
  }
  if (!node->is_integer()) fail(source, "key '" + where + key + "' must be an integer");
  return node->as_integer()->get();
}

int64_t integer_value(const toml::table& table, const std::string& key, const std::string& where,
                      const std::string& source, const int64_t* fallback, int64_t min, int64_t max,
                      const std::string& why) {
  const int64_t v = integer_value(table, key, where, source, fallback);
  if (v < min || v > max) {
    const toml::node* node = table.get(key);
    const std::string line = node ? "line " + std::to_string(node->source().begin.line) + ": " : "";
    fail(source, line + integer_range_message("key '" + where + key + "'", std::to_string(v), min, max) +
                     (why.empty() ? "" : ": " + why));
  }
  return v;
}

double number(const toml::node& node, const std::string& name, const std::string& source) {
  if (node.is_integer()) return static_cast<double>(node.as_integer()->get());
  if (node.is_floating_point()) return node.as_floating_point()->get();
  fail(source, "'" + name + "' must be a number");
}

std::vector<double> numbers(const toml::node& node, const std::string& name, const std::string& source) {
  const toml::array* array = node.as_array();
  if (!array) fail(source, "key '" + name + "' must be an array of numbers");
  std::vector<double> out;
  for (const toml::node& e : *array) out.push_back(number(e, name, source));
  return out;
}

}  // namespace pnpbench::toml_config
