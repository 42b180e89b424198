#include "solvers/ransac_epnp.h"

#include <opencv2/calib3d.hpp>

namespace pnpbench {
namespace {

class RansacEPNPSolver final : public Solver {
 public:
  explicit RansacEPNPSolver(const OpenCvRansacOptions& options) : options_(options) {}
  std::string name() const override { return "ransac-epnp"; }
  bool accepts(CorrType type) const override { return type == CorrType::kPoint; }
  Estimate solve(const Problem& problem) const override {
    return opencv_ransac_pnp(problem, cv::SOLVEPNP_EPNP, options_);
  }

 private:
  OpenCvRansacOptions options_;
};

}  // namespace

std::unique_ptr<Solver> make_ransac_epnp(const OpenCvRansacOptions& options) {
  return std::make_unique<RansacEPNPSolver>(options);
}

}  // namespace pnpbench
