// The one CSV tokenizer and the number formats of pnpbench's files (summary, parts, problems, estimates).
#pragma once

#include <string>
#include <vector>

#include "common/file_io.h"  // write_file_atomically, AtomicFile: how every one of these files is written

namespace pnpbench {

// The cells of one CSV line; a cell in double quotes may hold commas and "" for a quote (RFC 4180). A
// trailing '\r' is dropped. `ok`, when given, is set to false for an unterminated quote.
std::vector<std::string> split_csv_line(const std::string& line, bool* ok = nullptr);

// A cell as written: quoted when it holds a comma, a quote or a line break, else as is.
std::string csv_cell(const std::string& text);

// The significant digits of the summary CSV's numbers (its levels among them: two levels must differ in
// them, SweepConfig::check).
constexpr int kSummaryDigits = 9;
// "%.*g" with `digits` significant digits ("nan" for NaN): the summary's precision.
std::string format_number(double v, int digits = kSummaryDigits);
// "%.17g": round-trips exactly, for the files that carry full precision (parts, problems, estimates).
std::string format_exact(double v);

}  // namespace pnpbench
