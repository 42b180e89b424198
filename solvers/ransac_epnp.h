// RANSAC-EPNP: OpenCV solvePnPRansac with flag SOLVEPNP_EPNP on all n x m correspondences, the paper's
// baseline (Hu et al. 2020; EPnP: Lepetit et al., IJCV 2009).
// Minimises nothing globally: the largest consensus under an 8 px threshold, then a refit on its inliers.
// Assumes point correspondences; duplicated 3D points (one per candidate) are expected.
#pragma once

#include <memory>

#include "solvers/opencv_pnp.h"

namespace pnpbench {

std::unique_ptr<Solver> make_ransac_epnp(const OpenCvRansacOptions& options);

}  // namespace pnpbench
