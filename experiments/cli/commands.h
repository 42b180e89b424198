// The pnpbench command line, one file per group of subcommands: each add_*_commands adds its subcommands to
// the app with their flags, and a callback that calls the library and sets *exit_code. main.cc wires them.
#pragma once

#include <CLI/CLI.hpp>

#include <cstdint>
#include <stdexcept>
#include <string>

#include "common/file_io.h"
#include "common/parse.h"
#include "experiments/config.h"
#include "experiments/solve.h"

namespace pnpbench {

// The most threads a --threads flag accepts (experiments/solve.h).
constexpr int kMaxThreadsFlag = kMaxThreads;
inline CLI::Range threads_range(int lo) { return CLI::Range(lo, kMaxThreadsFlag); }

// An integer flag parsed by common/parse.h before CLI11 converts it: the whole text, its range in plain
// numbers. CLI11 alone clamps 10^23 to 2^63 - 1 silently, takes 0x10 for 16, and prints a double bound in
// 309 digits.
inline CLI::Validator integer_flag(int64_t min, int64_t max) {
  return CLI::Validator(
      [min, max](std::string& text) {
        try {
          parse_integer(text, "value", min, max);
          return std::string();
        } catch (const std::invalid_argument& e) {
          return std::string(e.what());
        }
      },
      "INT in [" + std::to_string(min) + " - " + std::to_string(max) + "]");
}
// The same for an unsigned 64-bit value (a seed).
inline CLI::Validator unsigned_flag() {
  return CLI::Validator(
      [](std::string& text) {
        try {
          parse_unsigned(text, "value");
          return std::string();
        } catch (const std::invalid_argument& e) {
          return std::string(e.what());
        }
      },
      "UINT64");
}

// --pose-validity checked|raw (docs/reference.md, "Pose validity"), for `solve` and `sweep`.
inline void add_pose_validity_flag(CLI::App* cmd, std::string* value, const std::string& default_text) {
  cmd->add_option("--pose-validity", *value,
                  "checked: a pose that breaks the validity rule is a failure; raw: kept, as the reference "
                  "implementation has it, and counted as invalid (default: " +
                      default_text + ")")
      ->check(CLI::IsMember({"checked", "raw"}));
}

void add_solve_commands(CLI::App& app, int* exit_code);   // list, solve, score
void add_sweep_commands(CLI::App& app, int* exit_code);   // sweep, merge, join, generate
void add_report_commands(CLI::App& app, int* exit_code);  // reproduce, compare
#if PNPBENCH_WITH_TORCH
void add_train_commands(CLI::App& app, int* exit_code);  // train, bench-nets (links nets/, LibTorch)
#endif

}  // namespace pnpbench
