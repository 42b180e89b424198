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
#include "synth/scene.h"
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

// ----- Scenes other than the presets (synth/scene.h): a long box on a 1920 x 1080 camera with mask cells,
// a square plane seen front-facing, and 20 farthest-point keypoints of an ellipsoid with uniform cells and
// the reference outlier law. The same laws as above, checked on each.
namespace scenes {

Scene box_scene() {
  Scene s = named_scene("paper");
  s.name = "box";
  s.object.shape = ObjectShape::kBox;
  s.object.half_extents = {1.5, 0.5, 0.25};
  s.keypoints = scene_keypoints(s.object, s.keypoint_spec);
  s.camera = Camera{1400, 1300, 960, 540, 1920, 1080};
  s.t_min = {-1.0, -0.5, 6.0};
  s.t_max = {1.0, 0.5, 12.0};
  s.grid_stride = 12;
  return s;
}

Scene plane_scene() {
  Scene s = named_scene("planar");
  s.name = "plane";
  s.keypoint_spec.law = KeypointLaw::kPlaneGrid;
  s.keypoints = scene_keypoints(s.object, s.keypoint_spec);
  s.max_tilt_deg = 50;
  return s;
}

Scene fps_scene() {
  Scene s = named_scene("reference");
  s.name = "fps20";
  s.object.shape = ObjectShape::kEllipsoid;
  s.object.half_extents = {1.0, 0.6, 0.4};
  s.keypoint_spec.law = KeypointLaw::kFarthestPoint;
  s.keypoint_spec.count = 20;
  s.keypoints = scene_keypoints(s.object, s.keypoint_spec);
  return s;
}

Problem scene_problem(const Scene& scene, double noise, double outliers, uint64_t i, int m = 200) {
  GeneratorOptions o;
  o.scene = scene;
  o.noise_px = noise;
  o.outlier_ratio = outliers;
  o.cluster_size = m;
  return generate_problem(o, 4242, 0, i);
}

// Whether image point (u, v) lies in the convex hull of the projected points (the silhouette of a convex
// polytope): an independent test of the mask, by the sign of cross products around the hull.
bool in_projected_hull(const Problem& p, const std::vector<Eigen::Vector3d>& corners, double u, double v) {
  std::vector<Eigen::Vector2d> q;
  for (const auto& c : corners) q.push_back(p.camera.project(p.cam_from_obj.apply(c)));
  // Andrew's monotone chain.
  std::sort(q.begin(), q.end(),
            [](const auto& a, const auto& b) { return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y()); });
  auto cross = [](const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return (a - o).x() * (b - o).y() - (a - o).y() * (b - o).x();
  };
  std::vector<Eigen::Vector2d> h(2 * q.size());
  size_t k = 0;
  for (size_t i = 0; i < q.size(); ++i) {
    while (k >= 2 && cross(h[k - 2], h[k - 1], q[i]) <= 0) --k;
    h[k++] = q[i];
  }
  for (size_t i = q.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && cross(h[k - 2], h[k - 1], q[i - 1]) <= 0) --k;
    h[k++] = q[i - 1];
  }
  h.resize(k - 1);
  const Eigen::Vector2d x(u, v);
  for (size_t i = 0; i < h.size(); ++i)
    if (cross(h[i], h[(i + 1) % h.size()], x) < -1e-9) return false;
  return true;
}

// The ray of pixel (u, v) meets the ellipsoid: the quadratic |A (o + s d)|^2 = 1 has a root s > 0.
bool ray_meets_ellipsoid(const Problem& p, const Eigen::Vector3d& h, double u, double v) {
  const Eigen::Matrix3d Rt = p.cam_from_obj.R.transpose();
  const Eigen::Vector3d o = (-(Rt * p.cam_from_obj.t)).cwiseQuotient(h);
  const Eigen::Vector3d d =
      (Rt * Eigen::Vector3d((u - p.camera.cx) / p.camera.fx, (v - p.camera.cy) / p.camera.fy, 1))
          .cwiseQuotient(h);
  const double a = d.squaredNorm(), b = 2 * o.dot(d), c = o.squaredNorm() - 1;
  return b * b - 4 * a * c >= 0 && -b > 0;
}

TEST(GeneratorStatsScenes, MaskCellsAreDistinctGridCellsInsideTheSilhouette) {
  for (const Scene& scene : {box_scene(), plane_scene()}) {
    const int s = scene.grid_stride;
    std::vector<Eigen::Vector3d> corners;
    const Eigen::Vector3d& h = scene.object.half_extents;
    for (int i = 0; i < 8; ++i)
      corners.emplace_back((i & 4) ? h.x() : -h.x(), (i & 2) ? h.y() : -h.y(), (i & 1) ? h.z() : -h.z());
    int checked = 0;
    for (uint64_t i = 0; i < 40; ++i) {
      const Problem p = scene_problem(scene, 0.0, 0.0, i, 60);
      std::vector<std::pair<double, double>> cells;
      for (int j = 0; j < p.cluster_size(0); ++j) {
        const Correspondence& c = p.corr(0, j);
        cells.emplace_back(c.x, c.y);
        // The same cell in every cluster, on the stride grid, inside the image and the silhouette.
        for (int k = 1; k < p.num_keypoints(); ++k) ASSERT_EQ(p.corr(k, j).x, c.x);
        EXPECT_EQ(std::fmod(c.x - s / 2, s), 0.0) << scene.name;
        EXPECT_EQ(std::fmod(c.y - s / 2, s), 0.0) << scene.name;
        EXPECT_TRUE(c.x >= 0 && c.x < p.camera.width && c.y >= 0 && c.y < p.camera.height);
        EXPECT_TRUE(in_projected_hull(p, corners, c.x, c.y))
            << scene.name << " problem " << i << " cell " << c.x << "," << c.y;
        ++checked;
      }
      std::sort(cells.begin(), cells.end());
      EXPECT_EQ(std::unique(cells.begin(), cells.end()), cells.end()) << scene.name << ": a cell twice";
    }
    EXPECT_EQ(checked, 40 * 60);
  }
}

TEST(GeneratorStatsScenes, UniformCellsOfTheFarthestPointScene) {
  const Scene scene = fps_scene();
  std::vector<double> x, y;
  Rng jitter(3);
  for (uint64_t i = 0; i < 20; ++i) {
    const Problem p = scene_problem(scene, 0.0, 0.0, i);
    for (int j = 0; j < p.cluster_size(0); ++j) {
      ASSERT_EQ(p.corr(0, j).x, std::floor(p.corr(0, j).x));
      x.push_back(p.corr(0, j).x + jitter.uniform());
      y.push_back(p.corr(0, j).y + jitter.uniform());
    }
  }
  expect_law(x, uniform_cdf(0, 640), "fps20: cell x ~ U{0..639}");
  expect_law(y, uniform_cdf(0, 480), "fps20: cell y ~ U{0..479}");
}

TEST(GeneratorStatsScenes, FarthestPointKeypointsLieOnTheSurfaceAndSpreadOut) {
  const Scene scene = fps_scene();
  ASSERT_EQ(scene.keypoints.size(), 20u);
  EXPECT_EQ(scene_keypoints(scene.object, scene.keypoint_spec), scene.keypoints);  // a fixed seed
  KeypointSpec other = scene.keypoint_spec;
  other.seed = 2;
  EXPECT_NE(scene_keypoints(scene.object, other), scene.keypoints);
  const Eigen::Vector3d& h = scene.object.half_extents;
  double min_fps = 1e9, min_random = 1e9;
  Rng rng(9);
  std::vector<Eigen::Vector3d> random;
  for (int i = 0; i < 20; ++i) {
    Eigen::Vector3d u(rng.normal(), rng.normal(), rng.normal());
    random.push_back(u.normalized().cwiseProduct(h));
  }
  for (size_t i = 0; i < 20; ++i) {
    EXPECT_NEAR(scene.keypoints[i].cwiseQuotient(h).norm(), 1.0, 1e-12);
    for (size_t j = i + 1; j < 20; ++j) {
      min_fps = std::min(min_fps, (scene.keypoints[i] - scene.keypoints[j]).norm());
      min_random = std::min(min_random, (random[i] - random[j]).norm());
    }
  }
  std::printf("[ stats    ] fps20: smallest keypoint distance %.3f (20 random surface points: %.3f)\n",
              min_fps, min_random);
  // Farthest-point sampling keeps every pair apart: well above what random points give, and the first
  // keypoint is an end of the longest axis.
  EXPECT_GT(min_fps, 0.35);
  EXPECT_GT(min_fps, 2 * min_random);
  EXPECT_NEAR(std::abs(scene.keypoints[0].x()), 1.0, 0.05);
}

TEST(GeneratorStatsScenes, OutlierCountIsRoundOfRTimesNTimesM) {
  for (const Scene& scene : {box_scene(), plane_scene(), fps_scene()}) {
    const int n = static_cast<int>(scene.keypoints.size());
    for (double r : {0.0, 0.013, 0.2, 1.0}) {
      const Problem p = scene_problem(scene, 1.0, r, 5, 50);
      int outliers = 0;
      for (uint8_t o : p.is_outlier) outliers += o;
      EXPECT_EQ(outliers, std::lround(r * n * 50)) << scene.name << " r = " << r;
    }
  }
}

TEST(GeneratorStatsScenes, NoiseIsGaussianWithTheGivenSigma) {
  for (const Scene& scene : {box_scene(), plane_scene(), fps_scene()}) {
    std::vector<double> ex, ey;
    for (uint64_t i = 0; i < 10; ++i) inlier_noise(scene_problem(scene, 5.0, 0.1, 100 + i), ex, ey);
    for (auto* e : {&ex, &ey}) {
      expect_law(
          *e, [](double v) { return normal_cdf(v / 5.0); }, scene.name + ": noise ~ N(0, 5^2)");
      EXPECT_LT(std::abs(mean_of(*e)), 4 * 5.0 / std::sqrt(e->size())) << scene.name;
    }
  }
}

TEST(GeneratorStatsScenes, RotationLaws) {
  const int N = 3000;
  // Box: uniform on SO(3), the rotation angle's CDF (theta - sin theta) / pi. m = 1: no redraws.
  std::vector<double> angle;
  for (int i = 0; i < N; ++i) {
    const Problem p = scene_problem(box_scene(), 0, 0, i, 1);
    angle.push_back(std::acos(std::clamp((p.cam_from_obj.R.trace() - 1) / 2, -1.0, 1.0)));
  }
  expect_law(
      angle, [](double t) { return (t - std::sin(t)) / kPi; }, "box: rotation angle");
  // Plane, front-facing: the cosine of the angle between the target's normal and the ray to the camera is
  // uniform on [cos 50 deg, 1]; the normal's azimuth about that ray is uniform, and so is the spin (the
  // angle of the target's x axis about its normal, measured from a fixed reference direction).
  Scene plane = plane_scene();
  plane.cells = CellLaw::kUniform;  // no redraws: the law itself, not conditioned on the target being seen
  const double c0 = std::cos(50 * kPi / 180);
  std::vector<double> cosines, spin;
  for (int i = 0; i < N; ++i) {
    const Problem p = scene_problem(plane, 0, 0, i, 1);
    const Eigen::Matrix3d& R = p.cam_from_obj.R;
    EXPECT_NEAR((R * R.transpose() - Eigen::Matrix3d::Identity()).norm(), 0, 1e-12);
    EXPECT_NEAR(R.determinant(), 1, 1e-12);
    const Eigen::Vector3d n = R.col(2), v = -p.cam_from_obj.t.normalized();
    cosines.push_back(n.dot(v));
    const Eigen::Vector3d ref = (Eigen::Vector3d::UnitX() - n.x() * n).normalized(), ref2 = n.cross(ref);
    spin.push_back(std::atan2(R.col(0).dot(ref2), R.col(0).dot(ref)) + kPi);
  }
  expect_law(cosines, uniform_cdf(c0, 1), "plane: cos(normal, ray to camera) ~ U[cos 50, 1]");
  EXPECT_GE(*std::min_element(cosines.begin(), cosines.end()), c0 - 1e-12);
  expect_law(spin, uniform_cdf(0, 2 * kPi), "plane: spin about the normal ~ U[0, 2 pi)");
  // Farthest-point scene (the reference's ZXZ law): theta = acos R(2,2) uniform on [0, pi).
  std::vector<double> theta;
  for (int i = 0; i < N; ++i)
    theta.push_back(
        std::acos(std::clamp(scene_problem(fps_scene(), 0, 0, i, 1).cam_from_obj.R(2, 2), -1.0, 1.0)));
  expect_law(theta, uniform_cdf(0, kPi), "fps20: ZXZ theta ~ U[0, pi)");
}

TEST(GeneratorStatsScenes, TranslationsAreUniformInTheSceneBox) {
  const int N = 3000;
  Scene plane = plane_scene();
  plane.cells = CellLaw::kUniform;  // a front-facing target can leave the image: no redraws here
  for (const Scene& scene : {box_scene(), plane, fps_scene()}) {
    std::array<std::vector<double>, 3> t;
    for (int i = 0; i < N; ++i) {
      const Problem p = scene_problem(scene, 0, 0, i, 1);
      ASSERT_EQ(p.mask_redraws, 0);
      for (int a = 0; a < 3; ++a) t[a].push_back(p.cam_from_obj.t[a]);
    }
    for (int a = 0; a < 3; ++a)
      expect_law(t[a], uniform_cdf(scene.t_min[a], scene.t_max[a]),
                 scene.name + ": t" + "xyz"[a] + " ~ U[min, max]");
  }
}

TEST(GeneratorStatsScenes, EllipsoidMaskMatchesTheQuadric) {
  Scene s = fps_scene();
  s.cells = CellLaw::kMask;
  for (uint64_t i = 0; i < 30; ++i) {
    const Problem p = scene_problem(s, 0, 0, i, 40);
    for (int j = 0; j < p.cluster_size(0); ++j)
      EXPECT_TRUE(ray_meets_ellipsoid(p, s.object.half_extents, p.corr(0, j).x, p.corr(0, j).y));
  }
}

}  // namespace scenes

}  // namespace
}  // namespace pnpbench
