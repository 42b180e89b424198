// A problem from pnpbench's generator, solved with ransac-epnp through the registry, as a downstream
// program sees the installed library. Exit status 0 when the pose is found and close to the truth.
#include <cstdio>
#include <memory>

#include "experiments/metrics.h"
#include "experiments/register_all.h"
#include "solvers/registry.h"
#include "synth/generator.h"

int main() {
  pnpbench::register_all_solvers();
  pnpbench::GeneratorOptions options;  // the paper's protocol: 8 keypoints, 200 correspondences each
  options.noise_px = 2.0;
  options.outlier_ratio = 0.1;
  const pnpbench::Problem problem = pnpbench::generate_problem(options, /*seed=*/7, /*level=*/0, /*index=*/0);
  const std::unique_ptr<pnpbench::Solver> solver = pnpbench::SolverRegistry::instance().make("ransac-epnp");
  const pnpbench::Estimate estimate = pnpbench::timed_solve(*solver, problem);
  if (!estimate.success) {
    std::printf("ransac-epnp failed: %s\n", estimate.message.c_str());
    return 1;
  }
  const pnpbench::PoseErrors errors = pnpbench::pose_errors(problem, estimate.pose());
  std::printf("ransac-epnp: err3d %.4f (of the diameter), rotation %.3f deg, %d inliers\n", errors.err3d,
              errors.rot_deg, estimate.inliers);
  return errors.err3d < 0.05 ? 0 : 1;
}
