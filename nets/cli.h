// The learned solvers' subcommands of the pnpbench command line: `train` and `bench-nets`.
#pragma once

namespace CLI {
class App;
}

namespace pnpbench {

// Adds the subcommands to `app`; their callbacks store the command's exit status in *exit_code.
void add_net_commands(CLI::App& app, int* exit_code);

}  // namespace pnpbench
