// Statistical tests of the generator's laws (docs/protocol.md): the noise on dx, dy (per-axis mean, variance
// and shape at several sigma), the rotation law of each preset, the translation law, and where the outliers
// go. Each test compares a fixed-seed sample with the law it must follow, at thresholds a correct generator
// passes with a wide margin (the measured statistic is printed beside its bound), and that a bias, a wrong
// scale or a wrong law fails. Kolmogorov-Smirnov tests use the asymptotic critical value at alpha = 0.001,
// sqrt(N) * D < 1.949; a failure replays, since every problem is a pure function of (seed, level, index).
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include "synth/generator.h"
#include "synth/rng.h"
#include "tests/test_problems.h"

namespace pnpbench {
namespace {

using testing::make_problem;

constexpr double kPi = 3.14159265358979323846;
constexpr double kKsCritical = 1.949;  // sqrt(N) * D at alpha = 0.001 (Kolmogorov distribution)

// sqrt(N) times the Kolmogorov-Smirnov statistic of `x` against the continuous CDF `cdf`.
double ks_statistic(std::vector<double> x, const std::function<double(double)>& cdf) {
  std::sort(x.begin(), x.end());
  const double n = static_cast<double>(x.size());
  double d = 0;
  for (size_t i = 0; i < x.size(); ++i) {
    const double f = cdf(x[i]);
    d = std::max({d, f - i / n, (i + 1) / n - f});
  }
  return std::sqrt(n) * d;
}

std::function<double(double)> uniform_cdf(double lo, double hi) {
  return [lo, hi](double v) { return std::clamp((v - lo) / (hi - lo), 0.0, 1.0); };
}

double normal_cdf(double z) { return 0.5 * std::erfc(-z / std::sqrt(2.0)); }

// Checks x against a continuous law by KS, and prints the statistic.
void expect_law(const std::vector<double>& x, const std::function<double(double)>& cdf,
                const std::string& what) {
  const double ks = ks_statistic(x, cdf);
  std::printf("[ stats    ] %s: sqrt(N) D = %.3f (N = %zu, bound %.3f)\n", what.c_str(), ks, x.size(),
              kKsCritical);
  EXPECT_LT(ks, kKsCritical) << what << ": N = " << x.size();
}

double mean_of(const std::vector<double>& x) {
  double s = 0;
  for (double v : x) s += v;
  return s / x.size();
}

// The noise added to the inliers' predicted points: observed (x + dx, y + dy) minus the keypoint's true
// projection, which the recorded ground-truth pose gives.
void inlier_noise(const Problem& p, std::vector<double>& ex, std::vector<double>& ey) {
  for (int k = 0; k < p.num_keypoints(); ++k) {
    const Eigen::Vector2d uv = p.camera.project(p.cam_from_obj.apply(p.keypoints_obj[k]));
    for (int j = 0; j < p.cluster_size(k); ++j) {
      const int i = p.cluster_begin[k] + j;
      if (p.is_outlier[i]) continue;
      ex.push_back(p.corrs[i].x + p.corrs[i].dx - uv.x());
      ey.push_back(p.corrs[i].y + p.corrs[i].dy - uv.y());
    }
  }
}

// Per axis, for sigma = 0.5, 5 and 20 px on both presets with 10 % outliers: 20 problems give N = 28 800
// inlier draws per axis. The mean must lie within 4 standard errors (sigma / sqrt(N)) of 0 (a 5 px bias is
// 170 standard errors at sigma = 5, 0.5 px still 4.2 at sigma = 20); the sample variance over sigma^2 within
// the chi-square(N) interval at z = +-4 (Wilson-Hilferty: [0.967, 1.034] here, so a sigma 3 % off fails); the
// x-y correlation within 4 / sqrt(N) of 0; and the standardised draws must pass a KS test against N(0, 1).
TEST(GeneratorStats, NoiseIsUnbiasedGaussianWithTheRequestedSigmaOnEachAxis) {
  for (Preset preset : {Preset::kPaper, Preset::kReference}) {
    for (double sigma : {0.5, 5.0, 20.0}) {
      std::vector<double> ex, ey;
      // Other problems at each sigma: the same ones would repeat the same standard normal draws.
      const uint64_t first = 100 + 1000 * static_cast<uint64_t>(sigma * 2);
      for (uint64_t i = 0; i < 20; ++i)
        inlier_noise(make_problem(sigma, 0.1, first + i, CorrType::kPoint, preset), ex, ey);
      ASSERT_EQ(ex.size(), 20u * 1440u);
      const double n = static_cast<double>(ex.size());
      const std::string tag = std::string(preset == Preset::kPaper ? "paper" : "reference") +
                              ", sigma = " + std::to_string(sigma).substr(0, 4);
      // chi-square(N) / N lies in [lo, hi] with probability 1 - 6e-5 (z = 4, Wilson-Hilferty).
      const double z = 4, a = 2 / (9 * n);
      const double lo = std::pow(1 - a - z * std::sqrt(a), 3), hi = std::pow(1 - a + z * std::sqrt(a), 3);
      double sxy = 0;
      const double mx = mean_of(ex), my = mean_of(ey);
      for (size_t j = 0; j < ex.size(); ++j) sxy += ex[j] * ey[j];
      for (const auto& [axis, e] : {std::pair{"x", &ex}, std::pair{"y", &ey}}) {
        const double mean = mean_of(*e);
        double ss = 0;
        for (double v : *e) ss += v * v;  // about the known mean 0: chi-square with N degrees of freedom
        const double var_ratio = ss / n / (sigma * sigma);
        const double mean_se = mean / (sigma / std::sqrt(n));
        std::printf(
            "[ stats    ] noise %s, %s: mean %.4g px = %.2f SE (bound 4), var / sigma^2 = %.4f in [%.4f, "
            "%.4f]\n",
            axis, tag.c_str(), mean, mean_se, var_ratio, lo, hi);
        EXPECT_LT(std::abs(mean_se), 4.0) << axis << ", " << tag;
        EXPECT_GT(var_ratio, lo) << axis << ", " << tag;
        EXPECT_LT(var_ratio, hi) << axis << ", " << tag;
        std::vector<double> zs(e->size());
        for (size_t j = 0; j < zs.size(); ++j) zs[j] = (*e)[j] / sigma;
        expect_law(zs, normal_cdf, std::string("noise ") + axis + " / sigma ~ N(0, 1), " + tag);
      }
      const double corr = (sxy / n - mx * my) / (sigma * sigma);
      std::printf("[ stats    ] noise corr(x, y), %s: %.4f (bound %.4f)\n", tag.c_str(), corr,
                  4 / std::sqrt(n));
      EXPECT_LT(std::abs(corr), 4 / std::sqrt(n)) << tag;
    }
  }
}

// Paper preset: uniform on SO(3). The rotation angle theta = acos((tr R - 1) / 2) has the CDF
// (theta - sin theta) / pi on [0, pi]; every entry of R is uniform on [-1, 1] (each column is uniform on the
// sphere, Archimedes); the rotation axis is uniform on the sphere, so its z component is uniform on [-1, 1].
// m = 1 so that no pose is redrawn (the mask test only looks at t, but then no conditioning at all). ZXZ
// Euler angles here give sqrt(N) D = 6.7 on R(2,2), a quaternion uniform in the cube [-1, 1]^4 5.2.
TEST(GeneratorStats, PaperRotationsAreUniformOnSO3) {
  const int N = 4000;
  std::vector<double> angle, axis_z;
  std::array<std::vector<double>, 9> entries;
  for (int i = 0; i < N; ++i) {
    const Problem p = make_problem(0.0, 0.0, i, CorrType::kPoint, Preset::kPaper, 1);
    ASSERT_EQ(p.mask_redraws, 0);
    const Eigen::Matrix3d& R = p.cam_from_obj.R;
    angle.push_back(std::acos(std::clamp((R.trace() - 1) / 2, -1.0, 1.0)));
    const Eigen::AngleAxisd aa(R);
    axis_z.push_back(aa.axis().z());
    for (int e = 0; e < 9; ++e) entries[e].push_back(R(e / 3, e % 3));
  }
  expect_law(
      angle, [](double t) { return (t - std::sin(t)) / kPi; }, "paper: rotation angle, (1 - cos) / pi");
  expect_law(axis_z, uniform_cdf(-1, 1), "paper: rotation axis z ~ U[-1, 1]");
  for (int e = 0; e < 9; ++e)
    expect_law(entries[e], uniform_cdf(-1, 1),
               "paper: R(" + std::to_string(e / 3) + "," + std::to_string(e % 3) + ") ~ U[-1, 1]");
}

// Reference preset: R = Rz(phi) Rx(theta) Rz(psi) with phi, psi ~ U[0, 2 pi) and theta ~ U[0, pi). Then
// R(2,2) = cos theta, (R(0,2), R(1,2)) = sin theta (sin phi, -cos phi), (R(2,0), R(2,1)) = sin theta (sin
// psi, cos psi): the three angles recovered from R must each be uniform. The same R(2,2) is far from the
// uniform law of the paper preset (which checks that the test has the power to tell the two presets apart).
TEST(GeneratorStats, ReferenceRotationsAreUniformZxzEulerAngles) {
  const int N = 4000;
  std::vector<double> phi, theta, psi, r22;
  for (int i = 0; i < N; ++i) {
    const Problem p = make_problem(0.0, 0.0, i, CorrType::kPoint, Preset::kReference, 1);
    const Eigen::Matrix3d& R = p.cam_from_obj.R;
    auto wrap = [](double a) { return a < 0 ? a + 2 * kPi : a; };
    theta.push_back(std::acos(std::clamp(R(2, 2), -1.0, 1.0)));
    phi.push_back(wrap(std::atan2(R(0, 2), -R(1, 2))));
    psi.push_back(wrap(std::atan2(R(2, 0), R(2, 1))));
    r22.push_back(R(2, 2));
  }
  expect_law(theta, uniform_cdf(0, kPi), "reference: ZXZ theta ~ U[0, pi)");
  expect_law(phi, uniform_cdf(0, 2 * kPi), "reference: ZXZ phi ~ U[0, 2 pi)");
  expect_law(psi, uniform_cdf(0, 2 * kPi), "reference: ZXZ psi ~ U[0, 2 pi)");
  const double ks_haar = ks_statistic(r22, uniform_cdf(-1, 1));
  std::printf(
      "[ stats    ] reference: R(2,2) against the Haar law U[-1, 1]: sqrt(N) D = %.3f (must exceed %.3f)\n",
      ks_haar, kKsCritical);
  EXPECT_GT(ks_haar, kKsCritical) << "ZXZ with uniform angles is not uniform on SO(3)";
}

TEST(GeneratorStats, TranslationsAreUniformInTheProtocolBox) {
  const int N = 4000;
  for (Preset preset : {Preset::kPaper, Preset::kReference}) {
    const std::string tag = preset == Preset::kPaper ? "paper" : "reference";
    std::array<std::vector<double>, 3> t;
    for (int i = 0; i < N; ++i) {
      const Problem p = make_problem(0.0, 0.0, i, CorrType::kPoint, preset, 1);
      ASSERT_EQ(p.mask_redraws, 0);  // m = 1: the law is not conditioned on the mask
      for (int a = 0; a < 3; ++a) t[a].push_back(p.cam_from_obj.t[a]);
    }
    expect_law(t[0], uniform_cdf(-2, 2), tag + ": t.x ~ U[-2, 2]");
    expect_law(t[1], uniform_cdf(-2, 2), tag + ": t.y ~ U[-2, 2]");
    expect_law(t[2], uniform_cdf(4, 8), tag + ": t.z ~ U[4, 8]");
  }
}

TEST(GeneratorStats, OutlierCountIsRoundOfRTimesNTimesM) {
  // lround(r * n * m), with rounding cases: 0.16 -> 0, 1.6 -> 2, 196.8 -> 197, 5.6 -> 6.
  const struct {
    double r;
    int m, expected;
  } cases[] = {{0.0001, 200, 0}, {0.001, 200, 2}, {0.123, 200, 197}, {0.5, 200, 800},
               {1.0, 200, 1600}, {0.1, 7, 6},     {0.25, 7, 14}};
  for (const auto& c : cases) {
    for (Preset preset : {Preset::kPaper, Preset::kReference}) {
      const Problem p = make_problem(1.0, c.r, 3, CorrType::kPoint, preset, c.m);
      int outliers = 0;
      for (uint8_t o : p.is_outlier) outliers += o;
      EXPECT_EQ(outliers, c.expected) << "r = " << c.r << ", m = " << c.m;
    }
  }
}

// Paper preset at sigma = 0: an outlier's predicted point (x + dx, y + dy) is uniform in the 640 x 480 image,
// whatever its cell; the outliers are spread uniformly over the 8 clusters and over the candidates within one
// (chi-square over the clusters, 7 degrees of freedom, critical value 24.32 at alpha = 0.001).
TEST(GeneratorStats, PaperOutliersPredictUniformImagePointsInUniformlyChosenCorrespondences) {
  std::vector<double> u, v, slot;
  std::array<double, 8> per_cluster{};
  Rng jitter(1);  // j + U[0, 1) is U[0, 200) exactly when j is uniform on 0..199
  for (uint64_t i = 0; i < 100; ++i) {
    const Problem p = make_problem(0.0, 0.2, 500 + i);
    for (int k = 0; k < 8; ++k) {
      for (int j = 0; j < 200; ++j) {
        const int idx = p.cluster_begin[k] + j;
        if (!p.is_outlier[idx]) continue;
        u.push_back(p.corrs[idx].x + p.corrs[idx].dx);
        v.push_back(p.corrs[idx].y + p.corrs[idx].dy);
        slot.push_back(j + jitter.uniform());
        per_cluster[k] += 1;
      }
    }
  }
  ASSERT_EQ(u.size(), 100u * 320u);
  expect_law(u, uniform_cdf(0, 640), "paper outliers: x + dx ~ U[0, 640)");
  expect_law(v, uniform_cdf(0, 480), "paper outliers: y + dy ~ U[0, 480)");
  expect_law(slot, uniform_cdf(0, 200), "paper outliers: candidate index ~ U{0..199}");
  double chi2 = 0;
  const double expected = u.size() / 8.0;
  for (double c : per_cluster) chi2 += (c - expected) * (c - expected) / expected;
  std::printf("[ stats    ] paper outliers per cluster: chi2 = %.2f (7 dof, bound 24.32)\n", chi2);
  EXPECT_LT(chi2, 24.32);
}

// Reference preset at sigma = 0: an outlier's cell is an integer pixel uniform over the image and its offset
// (dx, dy) uniform on [0, 639] x [0, 479].
TEST(GeneratorStats, ReferenceOutliersHaveUniformCellsAndPositiveUniformOffsets) {
  std::vector<double> x, y, dx, dy;
  Rng jitter(2);  // an integer uniform on 0..W-1 plus U[0, 1) is U[0, W)
  for (uint64_t i = 0; i < 50; ++i) {
    const Problem p = make_problem(0.0, 0.2, 700 + i, CorrType::kPoint, Preset::kReference);
    for (size_t j = 0; j < p.corrs.size(); ++j) {
      if (!p.is_outlier[j]) continue;
      x.push_back(p.corrs[j].x + jitter.uniform());
      y.push_back(p.corrs[j].y + jitter.uniform());
      dx.push_back(p.corrs[j].dx);
      dy.push_back(p.corrs[j].dy);
    }
  }
  ASSERT_EQ(x.size(), 50u * 320u);
  expect_law(x, uniform_cdf(0, 640), "reference outliers: cell x ~ U{0..639}");
  expect_law(y, uniform_cdf(0, 480), "reference outliers: cell y ~ U{0..479}");
  expect_law(dx, uniform_cdf(0, 639), "reference outliers: dx ~ U[0, 639]");
  expect_law(dy, uniform_cdf(0, 479), "reference outliers: dy ~ U[0, 479]");
}

}  // namespace
}  // namespace pnpbench
