// An example solver plugin: example-sqpnp, OpenCV's solvePnPRansac with the SOLVEPNP_SQPNP flag (RANSAC
// samples with EPnP, and SQPnP fits the consensus set): the method of the built-in ransac-sqpnp, written
// from outside the binary to show how, under its own name (a plugin may not take a built-in's). Built
// against the installed package (CMakeLists.txt beside this file) and loaded with `pnpbench --plugin
// libransac_sqpnp.so`.
#include <opencv2/calib3d.hpp>

#include <memory>
#include <string>

#include "solvers/opencv_pnp.h"
#include "solvers/plugin.h"

namespace {

// Stateless and thread-safe, as every Solver: its pose depends only on the problem and its options
// (solvePnPRansac seeds its own sampler, so the same problem gives the same pose in any shard or thread).
class RansacSqpnp final : public pnpbench::Solver {
 public:
  explicit RansacSqpnp(const pnpbench::OpenCvRansacOptions& options) : options_(options) {}
  std::string name() const override { return "example-sqpnp"; }
  bool accepts(pnpbench::CorrType type) const override { return type == pnpbench::CorrType::kPoint; }
  pnpbench::Estimate solve(const pnpbench::Problem& problem) const override {
    // pnpbench's own helper, the one ransac-epnp calls with SOLVEPNP_EPNP: the plugin finds it in the binary.
    return pnpbench::opencv_ransac_pnp(problem, cv::SOLVEPNP_SQPNP, options_);
  }

 private:
  pnpbench::OpenCvRansacOptions options_;
};

void register_solvers(pnpbench::SolverRegistry& registry) {
  pnpbench::SolverInfo info;
  info.name = "example-sqpnp";
  info.description =
      "OpenCV solvePnPRansac with SOLVEPNP_SQPNP, as ransac-sqpnp: EPnP samples, SQPnP on the inliers "
      "(example plugin, examples/plugin/)";
  // The same options as ransac-epnp, with their ranges: from_params throws "solver option 'max_iterations'
  // ... is out of range (allowed: 1 to 1000000)" for a bad one, and the registry refuses keys not listed
  // here.
  info.option_keys = pnpbench::OpenCvRansacOptions::keys();
  // A robust estimator: it takes a sweep's [budget], and `pnpbench list` states these defaults.
  info.budget = pnpbench::OpenCvRansacOptions{}.budget();
  info.make = [](const pnpbench::SolverParams& params) -> std::unique_ptr<pnpbench::Solver> {
    return std::make_unique<RansacSqpnp>(pnpbench::OpenCvRansacOptions::from_params(params));
  };
  info.noiseless_err3d_bound = 1e-6;  // a geometric solver: exact on noiseless inliers
  registry.add(std::move(info));
}

}  // namespace

PNPBENCH_PLUGIN("example-sqpnp " RANSAC_SQPNP_VERSION, register_solvers);
