// The commit `pnpbench --version` names (generated at build time by cmake/PnpbenchBuildId.cmake), so that a
// result can name the build that wrote it.
#pragma once

namespace pnpbench {

// `git describe` of the source tree at build time: "0123456789ab", "0123456789ab-dirty" for a tree with
// uncommitted changes, "unknown" outside a git checkout.
const char* build_commit();

}  // namespace pnpbench
