// The pnpbench command line, one file per group of subcommands: each add_*_commands adds its subcommands to
// the app with their flags, and a callback that calls the library and sets *exit_code. main.cc wires them.
#pragma once

#include <CLI/CLI.hpp>

namespace pnpbench {

// The most threads a --threads flag accepts (0: all cores): more would only oversubscribe, and at 10^5 the
// thread pools ran out of memory (a crash, issue 12). Above it the flag is an error, not clamped.
constexpr int kMaxThreadsFlag = 256;
inline CLI::Range threads_range(int lo) { return CLI::Range(lo, kMaxThreadsFlag); }

void add_solve_commands(CLI::App& app, int* exit_code);   // list, solve
void add_sweep_commands(CLI::App& app, int* exit_code);   // sweep, merge, generate
void add_report_commands(CLI::App& app, int* exit_code);  // reproduce, compare
#if PNPBENCH_WITH_TORCH
void add_train_commands(CLI::App& app, int* exit_code);  // train, bench-nets (links nets/, LibTorch)
#endif

}  // namespace pnpbench
