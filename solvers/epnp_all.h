// EPnP (Lepetit, Moreno-Noguer, Fua, IJCV 2009) on all n x m correspondences, no RANSAC: the
// least-squares answer of a non-robust solver, to show what outliers cost. Point correspondences only.
#pragma once

#include <memory>

#include "solvers/solver.h"

namespace pnpbench {

std::unique_ptr<Solver> make_epnp_all();

}  // namespace pnpbench
