// Whole-text number parsing with the full range checked, and the two pieces every error message about a
// value needs: an excerpt of the text as read and a number in plain digits. Every reader of a flag, a config
// or a file parses through these, so no value wraps, clamps or truncates silently.
#pragma once

#include <cstdint>
#include <string>

namespace pnpbench {

// `text` quoted for a message: as is up to 64 characters, else its first 64 and the length, so that a
// megabyte field is never echoed in full; control characters escaped (\n, \x01), so that it stays one line.
std::string quoted_excerpt(const std::string& text);

// Empty when `text` is one line of printable characters (no byte below 0x20, no DEL), else "holds a control
// character ('\n'): WHAT is one line of printable characters", for a name that becomes a cell, a header line
// or a file name.
std::string control_character_error(const std::string& text, const std::string& what);

// A duration as a progress line prints it: "42s", "3m07s", "2h05m"; "?" when unknown (negative or not
// finite).
std::string format_duration(double seconds);

// A number as a message prints it: up to 10 significant digits ("1.797693135e+308", never 309 digits).
std::string plain_number(double v);

// The whole of `text` as an integer in [min, max]. Throws std::invalid_argument naming `name`:
// "NAME 'TEXT' is not an integer" or "NAME TEXT is out of range (allowed: MIN to MAX)".
int64_t parse_integer(const std::string& text, const std::string& name, int64_t min, int64_t max);
// The same for the full unsigned 64-bit range (seeds).
uint64_t parse_unsigned(const std::string& text, const std::string& name);

// The whole of `text` as a double (strtod: also "nan" and "inf"). Throws std::invalid_argument for an
// empty cell, trailing text, or a finite literal beyond the double range ("1e999").
double parse_real(const std::string& text, const std::string& name);
// The same, and the value must lie in [min, max] (NaN never does).
double parse_real(const std::string& text, const std::string& name, double min, double max);

// "NAME VALUE is out of range (allowed: MIN to MAX)", the one wording of a range error.
std::string range_message(const std::string& name, const std::string& value, double min, double max);
// The same with the bounds as exact integers (9223372036854775807, not 9.223372037e+18).
std::string integer_range_message(const std::string& name, const std::string& value, int64_t min,
                                  int64_t max);

}  // namespace pnpbench
