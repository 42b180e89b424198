// The pnpbench command line, one file per group of subcommands: each add_*_commands adds its subcommands to
// the app with their flags, and a callback that calls the library and sets *exit_code. main.cc wires them.
#pragma once

#include <CLI/CLI.hpp>

namespace pnpbench {

void add_solve_commands(CLI::App& app, int* exit_code);   // list, solve
void add_sweep_commands(CLI::App& app, int* exit_code);   // sweep, merge, generate
void add_report_commands(CLI::App& app, int* exit_code);  // reproduce, compare
#if PNPBENCH_WITH_TORCH
void add_train_commands(CLI::App& app, int* exit_code);  // train, bench-nets (links nets/, LibTorch)
#endif

}  // namespace pnpbench
