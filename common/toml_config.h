// The one TOML helper of pnpbench's config files, shared by the sweep configs (experiments/config.cc) and
// the training configs (nets/train.cc). Every error is a std::runtime_error "SOURCE: what" that names the
// key with its table (`where`, e.g. "sweep.").
#pragma once

#include <toml++/toml.h>

#include <cstdint>
#include <set>
#include <string>
#include <vector>

namespace pnpbench::toml_config {

[[noreturn]] void fail(const std::string& source, const std::string& what);

// The document; a syntax error is "SOURCE: TOML parse error at line L, column C: what".
toml::table parse(const std::string& text, const std::string& source);

// Throws for a key of `table` not in `known`, naming the known ones.
void reject_unknown_keys(const toml::table& table, const std::set<std::string>& known,
                         const std::string& where, const std::string& source);

// The value of `key`; when it is missing, *fallback, or an error without one.
std::string string_value(const toml::table& table, const std::string& key, const std::string& where,
                         const std::string& source, const std::string* fallback);
int64_t integer_value(const toml::table& table, const std::string& key, const std::string& where,
                      const std::string& source, const int64_t* fallback);
// The same, and it must lie in [min, max]: else "SOURCE: line L: key 'KEY' V is out of range (allowed: MIN
// to MAX)" and ": WHY" where given, so that a value for an int field never wraps (cluster_size = 4294967496
// is not 200).
int64_t integer_value(const toml::table& table, const std::string& key, const std::string& where,
                      const std::string& source, const int64_t* fallback, int64_t min, int64_t max,
                      const std::string& why = "");

// An integer or floating-point node as a double; `name` is the key for the message.
double number(const toml::node& node, const std::string& name, const std::string& source);
// An array of numbers.
std::vector<double> numbers(const toml::node& node, const std::string& name, const std::string& source);

}  // namespace pnpbench::toml_config
