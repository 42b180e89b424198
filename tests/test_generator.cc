#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <tuple>

#include "synth/generator.h"
#include "tests/expect_error.h"
#include "tests/test_problems.h"

namespace pnpbench {
namespace {

using testing::kTestSeed;
using testing::make_problem;

// The ray through pixel (u, v) meets the unit sphere centred at t.
bool on_sphere_silhouette(const Camera& cam, const Eigen::Vector3d& t, double u, double v) {
  const Eigen::Vector3d d((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, 1.0);
  const double dc = d.dot(t);
  return dc > 0 && t.squaredNorm() - dc * dc / d.squaredNorm() <= 1.0;
}

TEST(Generator, PaperCellsAreDistinctGridCentresInsideMaskAndImage) {
  for (uint64_t i = 0; i < 50; ++i) {
    const Problem p = make_problem(3.0, 0.2, i);
    ASSERT_EQ(p.num_keypoints(), 8);
    ASSERT_EQ(p.corrs.size(), 1600u);
    std::set<std::pair<double, double>> cells;
    for (int j = 0; j < 200; ++j) {
      const Correspondence& c = p.corr(0, j);
      EXPECT_EQ(std::fmod(c.x - 4, 8), 0.0);
      EXPECT_EQ(std::fmod(c.y - 4, 8), 0.0);
      EXPECT_GE(c.x, 0);
      EXPECT_LT(c.x, 640);
      EXPECT_GE(c.y, 0);
      EXPECT_LT(c.y, 480);
      EXPECT_TRUE(on_sphere_silhouette(p.camera, p.cam_from_obj.t, c.x, c.y));
      cells.insert({c.x, c.y});
      // Every keypoint's cluster uses the same cells in the same order (outliers keep the cell in `paper`).
      for (int k = 1; k < 8; ++k) {
        EXPECT_EQ(p.corr(k, j).x, c.x);
        EXPECT_EQ(p.corr(k, j).y, c.y);
      }
    }
    EXPECT_EQ(cells.size(), 200u) << "cells are sampled without replacement";
  }
}

TEST(Generator, OffsetsAreExactAtZeroNoiseAndOutlierCountIsExact) {
  for (double r : {0.0, 0.1, 0.3, 0.5}) {
    const Problem p = make_problem(0.0, r, 7);
    int outliers = 0;
    for (int k = 0; k < 8; ++k) {
      const Eigen::Vector2d uv = p.camera.project(p.cam_from_obj.apply(p.keypoints_obj[k]));
      for (int j = 0; j < 200; ++j) {
        const int i = p.cluster_begin[k] + j;
        const Correspondence& c = p.corrs[i];
        if (p.is_outlier[i]) {
          ++outliers;
          EXPECT_GE(c.x + c.dx, 0 - 1e-9);
          EXPECT_LE(c.x + c.dx, 640 + 1e-9);
          EXPECT_GE(c.y + c.dy, 0 - 1e-9);
          EXPECT_LE(c.y + c.dy, 480 + 1e-9);
        } else {
          EXPECT_NEAR(c.x + c.dx, uv.x(), 1e-9);
          EXPECT_NEAR(c.y + c.dy, uv.y(), 1e-9);
        }
      }
    }
    EXPECT_EQ(outliers, static_cast<int>(std::lround(r * 1600))) << "r = " << r;
  }
}

TEST(Generator, NoiseHasTheRequestedSigma) {
  double sum2 = 0;
  int count = 0;
  for (uint64_t i = 0; i < 20; ++i) {
    const Problem p = make_problem(5.0, 0.0, i);
    for (int k = 0; k < 8; ++k) {
      const Eigen::Vector2d uv = p.camera.project(p.cam_from_obj.apply(p.keypoints_obj[k]));
      for (int j = 0; j < 200; ++j) {
        const Correspondence& c = p.corr(k, j);
        sum2 += std::pow(c.x + c.dx - uv.x(), 2) + std::pow(c.y + c.dy - uv.y(), 2);
        count += 2;
      }
    }
  }
  EXPECT_NEAR(std::sqrt(sum2 / count), 5.0, 0.1);  // 64000 draws: the standard error is ~0.014
}

TEST(Generator, ReferencePresetUsesIntegerCellsAndPositiveOutlierOffsets) {
  for (uint64_t i = 0; i < 20; ++i) {
    const Problem p = make_problem(0.0, 0.2, i, CorrType::kPoint, Preset::kReference);
    EXPECT_DOUBLE_EQ(p.diameter, std::sqrt(3.0));
    EXPECT_DOUBLE_EQ(p.keypoints_obj[0].cwiseAbs().maxCoeff(), 0.5);
    int outliers = 0;
    for (size_t j = 0; j < p.corrs.size(); ++j) {
      const Correspondence& c = p.corrs[j];
      EXPECT_EQ(c.x, std::floor(c.x));
      EXPECT_EQ(c.y, std::floor(c.y));
      EXPECT_GE(c.x, 0);
      EXPECT_LE(c.x, 639);
      EXPECT_GE(c.y, 0);
      EXPECT_LE(c.y, 479);
      if (p.is_outlier[j]) {
        ++outliers;
        EXPECT_GE(c.dx, 0);
        EXPECT_LE(c.dx, 639);
        EXPECT_GE(c.dy, 0);
        EXPECT_LE(c.dy, 479);
      }
    }
    EXPECT_EQ(outliers, 320);
  }
}

TEST(Generator, PosesFollowTheProtocolRanges) {
  Eigen::Matrix3d mean_R = Eigen::Matrix3d::Zero();
  const int N = 2000;
  for (int i = 0; i < N; ++i) {
    const Problem p = make_problem(0.0, 0.0, i, CorrType::kPoint, Preset::kPaper, 1);
    const Pose& gt = p.cam_from_obj;
    EXPECT_NEAR((gt.R.transpose() * gt.R - Eigen::Matrix3d::Identity()).norm(), 0, 1e-12);
    EXPECT_NEAR(gt.R.determinant(), 1, 1e-12);
    EXPECT_GE(gt.t.x(), -2);
    EXPECT_LE(gt.t.x(), 2);
    EXPECT_GE(gt.t.y(), -2);
    EXPECT_LE(gt.t.y(), 2);
    EXPECT_GE(gt.t.z(), 4);
    EXPECT_LE(gt.t.z(), 8);
    mean_R += gt.R / N;
  }
  // Uniform on SO(3): every entry of R has mean 0 and standard deviation 1/sqrt(3); 2000 draws give a
  // standard error of 0.013, so 0.06 is a 4.5-sigma bound.
  EXPECT_LT(mean_R.cwiseAbs().maxCoeff(), 0.06);
}

TEST(Generator, VectorModeGivesUnitDirectionsTowardTheKeypoint) {
  const Problem p = make_problem(0.0, 0.0, 3, CorrType::kVector);
  for (int k = 0; k < 8; ++k) {
    const Eigen::Vector2d uv = p.camera.project(p.cam_from_obj.apply(p.keypoints_obj[k]));
    for (int j = 0; j < 200; ++j) {
      const Correspondence& c = p.corr(k, j);
      const Eigen::Vector2d to_kp = uv - Eigen::Vector2d(c.x, c.y);
      EXPECT_NEAR(std::hypot(c.dx, c.dy), 1.0, 1e-12);
      EXPECT_NEAR(c.dx, to_kp.normalized().x(), 1e-12);
      EXPECT_NEAR(c.dy, to_kp.normalized().y(), 1e-12);
    }
  }
}

TEST(Generator, ProblemIsAPureFunctionOfSeedLevelAndIndex) {
  GeneratorOptions o;
  o.noise_px = 4;
  o.outlier_ratio = 0.2;
  const Problem a = generate_problem(o, 11, 2, 5), b = generate_problem(o, 11, 2, 5);
  const Problem c = generate_problem(o, 11, 2, 6), d = generate_problem(o, 11, 3, 5);
  ASSERT_EQ(a.corrs.size(), b.corrs.size());
  for (size_t i = 0; i < a.corrs.size(); ++i) {
    EXPECT_EQ(a.corrs[i].x, b.corrs[i].x);
    EXPECT_EQ(a.corrs[i].dx, b.corrs[i].dx);
    EXPECT_EQ(a.corrs[i].dy, b.corrs[i].dy);
  }
  EXPECT_EQ(a.cam_from_obj.t, b.cam_from_obj.t);
  EXPECT_NE(a.cam_from_obj.t, c.cam_from_obj.t);
  EXPECT_NE(a.cam_from_obj.t, d.cam_from_obj.t);
  EXPECT_EQ(a.seed, b.seed);
  EXPECT_NE(a.seed, c.seed);
}

TEST(Generator, SmallMasksAreRedrawnAndCounted) {
  GeneratorOptions o;
  o.cluster_size = 600;  // more cells than a far sphere covers: those poses must be drawn again
  int redraws = 0;
  for (uint64_t i = 0; i < 20; ++i) {
    const Problem p = generate_problem(o, kTestSeed, 0, i);
    redraws += p.mask_redraws;
    EXPECT_EQ(p.cluster_size(0), 600);
  }
  EXPECT_GT(redraws, 0);
}

TEST(Generator, RejectsBadOptions) {
  GeneratorOptions o;
  o.outlier_ratio = 1.5;
  EXPECT_EQ(o.check(), "outlier_ratio must lie in [0, 1]");
  EXPECT_EQ(testing::error_of<std::invalid_argument>([&] { generate_problem(o, 1, 0, 0); }),
            "generator: outlier_ratio must lie in [0, 1]");
  o = GeneratorOptions{};
  o.noise_px = std::nan("");
  EXPECT_EQ(o.check(), "noise_px must be a finite value >= 0");
  o = GeneratorOptions{};
  o.cluster_size = 0;
  EXPECT_EQ(o.check(), "cluster_size (m) must be at least 1");
  o = GeneratorOptions{};
  o.cluster_size = 100000;  // more than the 80 x 60 cells of the stride-8 grid: refused up front
  EXPECT_EQ(o.check(),
            "cluster_size (m = 100000) exceeds the 4800 cells of the scene's grid (scene.cells.stride 8)");
  o.cluster_size = 4000;  // within the grid, but no sphere pose covers that many cells
  o.max_redraws = 50;
  EXPECT_EQ(testing::error_of<std::runtime_error>([&] {
              generate_problem(o, 1, 0, 0);
            }).rfind("generator: no pose with at least 4000 mask cells", 0),
            0u);
}

TEST(Problem, ValidateNamesTheDefect) {
  Problem p = make_problem(1.0, 0.1);
  EXPECT_EQ(p.validate(), "");
  Problem q = p;
  q.corrs[17].dx = std::nan("");
  EXPECT_NE(q.validate().find("NaN"), std::string::npos);
  q = p;
  q.keypoints_obj.resize(3);
  q.cluster_begin.resize(4);
  EXPECT_NE(q.validate().find("at least 4 keypoints"), std::string::npos);
}

}  // namespace
}  // namespace pnpbench

namespace pnpbench {
namespace {

TEST(Generator, ShuffledCopyKeepsEveryClusterAsASet) {
  const Problem p = testing::make_problem(3.0, 0.2, 9);
  const Problem q = shuffled_copy(p, 42);
  ASSERT_EQ(q.validate(), "");
  EXPECT_NE(q.seed, p.seed);
  EXPECT_EQ(q.flat_order.size(), p.corrs.size());
  bool moved = false;
  for (int k = 0; k < p.num_keypoints(); ++k) {
    std::multiset<std::tuple<double, double, double, double, int>> a, b;
    for (int j = 0; j < p.cluster_size(k); ++j) {
      const int i = p.cluster_begin[k] + j;
      a.insert({p.corrs[i].x, p.corrs[i].y, p.corrs[i].dx, p.corrs[i].dy, p.is_outlier[i]});
      b.insert({q.corrs[i].x, q.corrs[i].y, q.corrs[i].dx, q.corrs[i].dy, q.is_outlier[i]});
      moved = moved || p.corrs[i].dx != q.corrs[i].dx;
    }
    EXPECT_EQ(a, b) << "cluster " << k;
  }
  EXPECT_TRUE(moved);
}

}  // namespace
}  // namespace pnpbench
