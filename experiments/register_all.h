// Registers every solver module's solvers (classical here; learned ones from nets/) exactly once.
#pragma once

namespace pnpbench {

void register_all_solvers();

}  // namespace pnpbench
