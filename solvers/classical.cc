// Registration of the classical (non-learned) solvers.
#include "solvers/epnp_all.h"
#include "solvers/ransac_epnp.h"
#include "solvers/ransac_p3p.h"
#include "solvers/registry.h"

namespace pnpbench {

void register_classical_solvers(SolverRegistry& registry) {
  registry.add(
      {"ransac-epnp",
       "OpenCV solvePnPRansac + EPnP on all correspondences (defaults: 100 it, 8 px, 0.99), the paper's "
       "baseline",
       OpenCvRansacOptions::keys(),
       [](const SolverParams& p) { return make_ransac_epnp(OpenCvRansacOptions::from_params(p)); }});
  registry.add(
      {"ransac-p3p",
       "OpenCV solvePnPRansac + P3P on all correspondences (defaults: 100 it, 8 px, 0.99), the paper's "
       "baseline",
       OpenCvRansacOptions::keys(),
       [](const SolverParams& p) { return make_ransac_p3p(OpenCvRansacOptions::from_params(p)); }});
  registry.add({"epnp-all",
                "EPnP on all correspondences without RANSAC (non-robust reference)",
                {},
                [](const SolverParams&) { return make_epnp_all(); }});
}

}  // namespace pnpbench
