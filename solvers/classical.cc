// Registration of the classical (non-learned) solvers.
#include "solvers/epnp_all.h"
#include "solvers/magsac.h"
#include "solvers/opencv_family.h"
#include "solvers/opengv_p3p.h"
#include "solvers/ransac_epnp.h"
#include "solvers/ransac_epnp_tuned.h"
#include "solvers/ransac_p3p.h"
#include "solvers/registry.h"

namespace pnpbench {

void register_classical_solvers(SolverRegistry& registry) {
  registry.add(robust_estimator(
      {"ransac-epnp", "OpenCV solvePnPRansac + EPnP on all correspondences, the paper's baseline",
       OpenCvRansacOptions::keys(),
       [](const SolverParams& p) { return make_ransac_epnp(OpenCvRansacOptions::from_params(p)); }},
      OpenCvRansacOptions{}.budget()));
  registry.add(robust_estimator(
      {"ransac-p3p", "OpenCV solvePnPRansac + P3P on all correspondences, the paper's baseline",
       OpenCvRansacOptions::keys(),
       [](const SolverParams& p) { return make_ransac_p3p(OpenCvRansacOptions::from_params(p)); }},
      OpenCvRansacOptions{}.budget()));
  registry.add({"epnp-all",
                "EPnP on all correspondences without RANSAC (non-robust reference)",
                {},
                [](const SolverParams&) { return make_epnp_all(); }});
  registry.add(robust_estimator(
      {"magsac",
       "OpenCV USAC with USAC_MAGSAC's settings: MAGSAC++ scoring, sigma-consensus LO (10 iterations, "
       "50-point samples) and P3P (defaults: solvePnPRansac's 8 px max scale, 100 it, 0.99; OpenCV's "
       "generator state 0, or random_state = problem; threshold_px: the largest noise scale)",
       MagsacOptions::keys(),
       [](const SolverParams& p) { return make_magsac(MagsacOptions::from_params(p)); },
       // Its sigma-consensus final fit weights exact inliers slightly unevenly: ~2e-6 measured.
       1e-5},
      MagsacOptions{}.budget()));
  registry.add(
      {"ransac-epnp-tuned",
       "RANSAC-EPnP with iterations in {100, ..., 10000} and threshold in {1, 2, 4, 8, 16} px and {1.5, 2, "
       "3, 4, 6} sigma tuned per sweep level on 500 problems of the tuning stream; OpenCV's default pair "
       "kept unless another beats it by a paired margin (choice in solver_note)",
       RansacTuningOptions::keys(),
       [](const SolverParams& p) { return make_ransac_epnp_tuned(RansacTuningOptions::from_params(p)); },
       1e-6, false, nullptr,
       [](const SolverParams& p, const GeneratorOptions& level, uint64_t seed, int threads) {
         return tune_ransac_epnp(RansacTuningOptions::from_params(p), level, seed, threads);
       }});
  registry.add(robust_estimator(
      {"opengv-p3p",
       "OpenGV RANSAC + Kneip P3P on bearing vectors, then non-linear optimisation on the inliers",
       OpenGvP3pOptions::keys(),
       [](const SolverParams& p) { return make_opengv_p3p(OpenGvP3pOptions::from_params(p)); }},
      OpenGvP3pOptions{}.budget()));
  register_opencv_family(registry);
}

}  // namespace pnpbench
