#include "solvers/ransac_p3p.h"

#include <opencv2/calib3d.hpp>

namespace pnpbench {
namespace {

class RansacP3PSolver final : public Solver {
 public:
  explicit RansacP3PSolver(const OpenCvRansacOptions& options) : options_(options) {}
  std::string name() const override { return "ransac-p3p"; }
  bool accepts(CorrType type) const override { return type == CorrType::kPoint; }
  Estimate solve(const Problem& problem) const override {
    return opencv_ransac_pnp(problem, cv::SOLVEPNP_P3P, options_);
  }

 private:
  OpenCvRansacOptions options_;
};

}  // namespace

std::unique_ptr<Solver> make_ransac_p3p(const OpenCvRansacOptions& options) {
  return std::make_unique<RansacP3PSolver>(options);
}

}  // namespace pnpbench
