// hybrid-lm: runs a learned solver (net-grouped) and a RANSAC one (ransac-epnp) on the same problem, refines
// each pose with the robust LM of NAME+lm (solvers/lm_refine.h, its final step included) and keeps the one of
// lower robust cost over all correspondences: RANSAC's pose where the network is grossly wrong, the network's
// where RANSAC's consensus drifts. Point correspondences only; it fails only when both bases fail.
#pragma once

#include "solvers/registry.h"

namespace pnpbench {

constexpr const char* kHybridLmName = "hybrid-lm";

// Options: net_solver (default net-grouped) and ransac_solver (default ransac-epnp) name the bases, any
// registered solvers that take point correspondences; net_KEY and ransac_KEY pass option KEY to that base;
// lm_* configure the refinement as for NAME+lm. Its declared keys are built from the solvers already in
// `registry`, so it is registered after the classical and learned ones.
void register_hybrid_lm(SolverRegistry& registry);

}  // namespace pnpbench
