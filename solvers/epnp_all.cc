#include "solvers/epnp_all.h"

#include <opencv2/calib3d.hpp>
#include <stdexcept>

#include "solvers/opencv_pnp.h"

namespace pnpbench {
namespace {

class EpnpAllSolver final : public Solver {
 public:
  std::string name() const override { return "epnp-all"; }
  bool accepts(CorrType type) const override { return type == CorrType::kPoint; }
  Estimate solve(const Problem& problem) const override {
    if (problem.corr_type != CorrType::kPoint) throw std::invalid_argument("needs point correspondences");
    std::vector<cv::Point3d> obj;
    std::vector<cv::Point2d> img;
    point_pairs(problem, &obj, &img);
    cv::Mat rvec, tvec;
    if (!cv::solvePnP(obj, img, camera_matrix(problem.camera), cv::noArray(), rvec, tvec, false,
                      cv::SOLVEPNP_EPNP)) {
      Estimate est;
      est.message = "solvePnP (EPnP) failed";
      return est;
    }
    return estimate_from_rvec(rvec, tvec);
  }
};

}  // namespace

std::unique_ptr<Solver> make_epnp_all() { return std::make_unique<EpnpAllSolver>(); }

}  // namespace pnpbench
