// Sweep configs, the TOML format (see experiments/noise_sweep.toml and the README): the one reader of the
// files that becomes a SweepConfig (experiments/sweep.h). The engine itself never parses text.
#pragma once

#include <string>

#include "experiments/sweep.h"

namespace pnpbench {

// Throws std::runtime_error with "FILE: what is wrong" (parse errors with line and column, missing or
// unknown keys, values of the wrong type or out of range).
SweepConfig load_sweep_config(const std::string& path);
SweepConfig parse_sweep_config(const std::string& toml_text, const std::string& source_name);

}  // namespace pnpbench
