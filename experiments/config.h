// Sweep configs, the TOML format (see experiments/noise_sweep.toml and the README): the one reader of the
// files that becomes a SweepConfig (experiments/sweep.h). The engine itself never parses text.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "experiments/sweep.h"

namespace pnpbench {

// Throws std::runtime_error with "FILE: what is wrong" (parse errors with line and column, missing or
// unknown keys, values of the wrong type or out of range).
SweepConfig load_sweep_config(const std::string& path);
SweepConfig parse_sweep_config(const std::string& toml_text, const std::string& source_name);

// `config` with solvers added that are no part of its file (the Python module's solvers of Python
// functions): each (name, options) keeps its place where config.solvers lists the name already and is
// appended otherwise, with the options as its [solver_options."NAME"] table, so that the fingerprint tells
// them apart. Its toml_text is rewritten to say the same (comments dropped), so that a part file carries
// them to `merge`; the name, samples, seed and pose_validity stay config's. Throws std::invalid_argument for
// a name that already has options in the config or one that a config cannot hold.
SweepConfig with_added_solvers(const SweepConfig& config,
                               const std::vector<std::pair<std::string, SolverParams>>& added);

// `config` with only the named ones of its solvers (`sweep --solver`), in the config's order, each with its
// options; the text rewritten to say the same, as above. A solver's rows depend only on the config and the
// solver, so they are those of the whole sweep. Throws std::invalid_argument for no name, a name twice or
// one the config does not list.
SweepConfig with_only_solvers(const SweepConfig& config, const std::vector<std::string>& names);

// Refuses `out` (OUT_WHAT in the message) when it is a file that an option of `solver` names (a `weights`
// file, say): every file an option's value names is an input of the run, whatever the option. Throws
// refuse_output_over_input's std::invalid_argument.
void refuse_output_over_option_files(const std::string& out, const std::string& out_what,
                                     const std::string& solver, const SolverParams& params);
// The same for every solver's options in the config: what the CLI's sweep and generate, and the Python
// module's sweep, check each output against before any work.
void refuse_output_over_config_files(const std::string& out, const std::string& out_what,
                                     const SweepConfig& config);

}  // namespace pnpbench
