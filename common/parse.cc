#include "common/parse.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>

namespace pnpbench {
namespace {

constexpr size_t kExcerpt = 64;

// Leading blanks are accepted by strtoll/strtod but are not part of a well-formed cell.
bool starts_blank(const std::string& text) {
  return !text.empty() && (text[0] == ' ' || text[0] == '\t' || text[0] == '\n' || text[0] == '\r' ||
                           text[0] == '\f' || text[0] == '\v');
}

[[noreturn]] void not_a(const std::string& name, const std::string& text, const char* what) {
  throw std::invalid_argument(name + " " + quoted_excerpt(text) + " is not " + what);
}

// Control characters escaped, so that a message stays one line whatever the text holds.
std::string escaped(const std::string& text) {
  std::string out;
  for (unsigned char c : text) {
    if (c == '\n') {
      out += "\\n";
    } else if (c == '\r') {
      out += "\\r";
    } else if (c == '\t') {
      out += "\\t";
    } else if (c < 0x20 || c == 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", c);
      out += buf;
    } else {
      out += static_cast<char>(c);
    }
  }
  return out;
}

}  // namespace

std::string quoted_excerpt(const std::string& text) {
  if (text.size() <= kExcerpt) return "'" + escaped(text) + "'";
  return "'" + escaped(text.substr(0, kExcerpt)) + "...' (" + std::to_string(text.size()) + " characters)";
}

std::string control_character_error(const std::string& text, const std::string& what) {
  for (unsigned char c : text)
    if (c < 0x20 || c == 0x7f)
      return "holds a control character (" + quoted_excerpt(std::string(1, static_cast<char>(c))) +
             "): " + what + " is one line of printable characters";
  return "";
}

std::string format_duration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  const long long s = std::llround(std::min(seconds, 1e15));
  char buf[48];
  if (s >= 3600)
    std::snprintf(buf, sizeof buf, "%lldh%02lldm", s / 3600, (s / 60) % 60);
  else if (s >= 60)
    std::snprintf(buf, sizeof buf, "%lldm%02llds", s / 60, s % 60);
  else
    std::snprintf(buf, sizeof buf, "%llds", s);
  return buf;
}

std::string plain_number(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

std::string range_message(const std::string& name, const std::string& value, double min, double max) {
  return name + " " + value + " is out of range (allowed: " + plain_number(min) + " to " + plain_number(max) +
         ")";
}

std::string integer_range_message(const std::string& name, const std::string& value, int64_t min,
                                  int64_t max) {
  return name + " " + value + " is out of range (allowed: " + std::to_string(min) + " to " +
         std::to_string(max) + ")";
}

int64_t parse_integer(const std::string& text, const std::string& name, int64_t min, int64_t max) {
  if (text.empty() || starts_blank(text)) not_a(name, text, "an integer");
  errno = 0;
  char* end = nullptr;
  const long long v = std::strtoll(text.c_str(), &end, 10);
  if (end != text.c_str() + text.size()) not_a(name, text, "an integer");
  if (errno == ERANGE || v < min || v > max)
    throw std::invalid_argument(
        integer_range_message(name, text.size() <= kExcerpt ? text : quoted_excerpt(text), min, max));
  return v;
}

uint64_t parse_unsigned(const std::string& text, const std::string& name) {
  if (text.empty() || starts_blank(text) || text[0] == '-' || text[0] == '+')
    not_a(name, text, "an unsigned integer");
  errno = 0;
  char* end = nullptr;
  const unsigned long long v = std::strtoull(text.c_str(), &end, 10);
  if (end != text.c_str() + text.size()) not_a(name, text, "an unsigned integer");
  if (errno == ERANGE)
    throw std::invalid_argument(name + " " + quoted_excerpt(text) +
                                " is out of range (allowed: 0 to 18446744073709551615)");
  return v;
}

double parse_real(const std::string& text, const std::string& name) {
  if (text.empty() || starts_blank(text)) not_a(name, text, "a number");
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end != text.c_str() + text.size()) not_a(name, text, "a number");
  // ERANGE is also set for underflow to a subnormal or zero: only an overflow to infinity is refused.
  if (errno == ERANGE && std::isinf(v))
    throw std::invalid_argument(name + " " + quoted_excerpt(text) + " is beyond the range of a double");
  return v;
}

double parse_real(const std::string& text, const std::string& name, double min, double max) {
  const double v = parse_real(text, name);
  if (!(v >= min && v <= max))
    throw std::invalid_argument(
        range_message(name, text.size() <= kExcerpt ? text : quoted_excerpt(text), min, max));
  return v;
}

}  // namespace pnpbench
