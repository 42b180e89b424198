// Registers every solver module's solvers exactly once: the classical ones (solvers/), and the learned ones
// (nets/) where the build has them (PNPBENCH_WITH_TORCH). This target and the CLI's train commands are the
// only parts of experiments/ that link nets/, and so LibTorch.
#pragma once

#include <string>

namespace pnpbench {

void register_all_solvers();

// Whether this build registers the learned solvers (configured with PNPBENCH_WITH_TORCH=ON).
bool learned_solvers_built();
// One line saying which solvers this build leaves out and why (for `pnpbench list`); empty when none.
std::string unregistered_solvers_note();

}  // namespace pnpbench
