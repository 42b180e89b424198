// Registration of PVNet's voting-based solvers (point-to-vector correspondences).
#include "solvers/pvnet_uncertainty.h"
#include "solvers/pvnet_voting.h"
#include "solvers/registry.h"

namespace pnpbench {

void register_pvnet_solvers(SolverRegistry& registry) {
  registry.add(
      {"pvnet-voting",
       "PVNet RANSAC voting per keypoint (512 hypotheses, cos > 0.99, LS refit), then EPnP + LM on the "
       "voted keypoints (vector correspondences)",
       PvnetVotingOptions::keys(),
       [](const SolverParams& p) { return make_pvnet_voting(PvnetVotingOptions::from_params(p)); }});
  registry.add({"pvnet-uncertainty",
                "PVNet voting with per-keypoint covariances, P3P on the 4 most certain keypoints, then "
                "Ceres LM on the Mahalanobis reprojection error (vector correspondences)",
                PvnetUncertaintyOptions::keys(), [](const SolverParams& p) {
                  return make_pvnet_uncertainty(PvnetUncertaintyOptions::from_params(p));
                }});
}

}  // namespace pnpbench
