#include "synth/generator.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

#include "synth/rng.h"

namespace pnpbench {
namespace {

constexpr double kPi = 3.14159265358979323846;

Eigen::Matrix3d uniform_rotation(Rng& rng) {
  // A normalised 4D Gaussian is uniform on S^3, hence its quaternion uniform on SO(3).
  Eigen::Vector4d q;
  do {
    for (int i = 0; i < 4; ++i) q[i] = rng.normal();
  } while (q.norm() < 1e-9);
  q.normalize();
  return Eigen::Quaterniond(q[0], q[1], q[2], q[3]).toRotationMatrix();
}

Eigen::Matrix3d zxz_euler_rotation(Rng& rng) {
  const double phi = rng.uniform(0, 2 * kPi), theta = rng.uniform(0, kPi), psi = rng.uniform(0, 2 * kPi);
  return (Eigen::AngleAxisd(phi, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(theta, Eigen::Vector3d::UnitX()) *
          Eigen::AngleAxisd(psi, Eigen::Vector3d::UnitZ()))
      .toRotationMatrix();
}

Eigen::Vector3d uniform_translation(const Scene& scene, Rng& rng) {
  const Eigen::Vector3d &lo = scene.t_min, &hi = scene.t_max;
  return {rng.uniform(lo.x(), hi.x()), rng.uniform(lo.y(), hi.y()), rng.uniform(lo.z(), hi.z())};
}

// The object's +z normal turned towards the camera: its angle theta to the ray from the object's origin t
// to the camera (-t) has cos theta ~ U[cos max_tilt, 1] (uniform on the spherical cap), its azimuth about
// that ray and the spin about the normal uniform.
Eigen::Matrix3d front_facing_rotation(Rng& rng, const Eigen::Vector3d& t, double max_tilt_deg) {
  const Eigen::Vector3d v = -t.normalized();
  const Eigen::Vector3d a = v.unitOrthogonal(), b = v.cross(a);
  const double cos_theta = rng.uniform(std::cos(max_tilt_deg * kPi / 180), 1.0);
  const double sin_theta = std::sqrt(std::max(0.0, 1 - cos_theta * cos_theta));
  const double phi = rng.uniform(0, 2 * kPi), psi = rng.uniform(0, 2 * kPi);
  const Eigen::Vector3d n = cos_theta * v + sin_theta * (std::cos(phi) * a + std::sin(phi) * b);
  // FromTwoVectors takes its SVD path near n = -z (a target facing the camera, the common case), whose
  // quaternion is unit only to about 1e-12: normalised here, R is orthonormal to rounding.
  const Eigen::Quaterniond q = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), n) *
                               Eigen::Quaterniond(Eigen::AngleAxisd(psi, Eigen::Vector3d::UnitZ()));
  return q.normalized().toRotationMatrix();
}

// The pose of the scene's law. The rotation is drawn before the translation (the order of every preset
// before scenes), except front-facing, whose rotation depends on the translation.
Pose draw_pose(const Scene& scene, Rng& rng) {
  Pose pose;
  switch (scene.rotation) {
    case RotationLaw::kUniform:
      pose.R = uniform_rotation(rng);
      pose.t = uniform_translation(scene, rng);
      break;
    case RotationLaw::kZxzEuler:
      pose.R = zxz_euler_rotation(rng);
      pose.t = uniform_translation(scene, rng);
      break;
    case RotationLaw::kFrontFacing:
      pose.t = uniform_translation(scene, rng);
      pose.R = front_facing_rotation(rng, pose.t, scene.max_tilt_deg);
      break;
  }
  return pose;
}

// Grid cell centres whose rays meet the object under `pose`: its projected silhouette.
std::vector<Eigen::Vector2d> mask_cells(const Scene& scene, const Pose& pose) {
  const Camera& cam = scene.camera;
  const int stride = scene.grid_stride;
  std::vector<Eigen::Vector2d> cells;
  // Only the cells inside the image rectangle of the object's bounding box can be hit (the object lies in
  // its box, and with the box in front of the camera the box's image lies within that of its corners), so
  // the scan skips the others: the same cells in the same order, without testing the whole grid. A pose
  // that puts the object beside the image then costs nothing, however large the grid (a scene whose object
  // is never in view ends in the redraw limit at once, not after 10^4 scans of the whole image).
  const Eigen::Vector3d& h = scene.object.half_extents;
  double u_lo = 0, u_hi = cam.width, v_lo = 0, v_hi = cam.height;
  bool bounded = true;
  double bu_lo = 1e300, bu_hi = -1e300, bv_lo = 1e300, bv_hi = -1e300;
  for (int i = 0; i < 8 && bounded; ++i) {
    const Eigen::Vector3d x =
        pose.apply({(i & 4) ? h.x() : -h.x(), (i & 2) ? h.y() : -h.y(), (i & 1) ? h.z() : -h.z()});
    if (!(x.z() > 1e-9 * (1 + x.norm()))) {
      bounded = false;  // a corner behind the camera: scan the whole grid
      break;
    }
    const Eigen::Vector2d uv = cam.project(x);
    bu_lo = std::min(bu_lo, uv.x());
    bu_hi = std::max(bu_hi, uv.x());
    bv_lo = std::min(bv_lo, uv.y());
    bv_hi = std::max(bv_hi, uv.y());
  }
  if (bounded) {
    // Clamped to the image (a box wholly beside it gives an empty range, and no int overflows below).
    u_lo = std::min(std::max(u_lo, bu_lo - 1), static_cast<double>(cam.width));
    u_hi = std::min(u_hi, bu_hi + 1);
    v_lo = std::min(std::max(v_lo, bv_lo - 1), static_cast<double>(cam.height));
    v_hi = std::min(v_hi, bv_hi + 1);
  }
  // The first grid coordinate stride * i + stride / 2 at or above lo.
  const auto first = [&](double lo) {
    const int i = lo <= stride / 2 ? 0 : static_cast<int>(std::ceil((lo - stride / 2) / stride));
    return i * stride + stride / 2;
  };
  if (scene.object.shape == ObjectShape::kSphere) {
    // Rotation-free, and as before scenes (bit for bit): the ray hits the sphere iff its distance to the
    // centre is at most the radius.
    const Eigen::Vector3d& centre = pose.t;
    const double c2 = centre.squaredNorm(), r = scene.object.half_extents.x();
    for (int v = first(v_lo); v < cam.height && v <= v_hi; v += stride) {
      for (int u = first(u_lo); u < cam.width && u <= u_hi; u += stride) {
        const Eigen::Vector3d d((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, 1.0);
        const double dc = d.dot(centre);
        if (dc > 0 && c2 - dc * dc / d.squaredNorm() <= r * r) cells.emplace_back(u, v);
      }
    }
    return cells;
  }
  // The camera centre and each ray in the object frame.
  const Eigen::Matrix3d Rt = pose.R.transpose();
  const Eigen::Vector3d origin = -(Rt * pose.t);
  for (int v = first(v_lo); v < cam.height && v <= v_hi; v += stride) {
    for (int u = first(u_lo); u < cam.width && u <= u_hi; u += stride) {
      const Eigen::Vector3d d((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, 1.0);
      if (scene.object.ray_hits(origin, Rt * d)) cells.emplace_back(u, v);
    }
  }
  return cells;
}

// The first k entries of a uniformly shuffled 0..n-1 (partial Fisher-Yates): k distinct indices.
std::vector<int> sample_without_replacement(Rng& rng, int n, int k) {
  std::vector<int> idx(n);
  std::iota(idx.begin(), idx.end(), 0);
  for (int i = 0; i < k; ++i) std::swap(idx[i], idx[i + rng.index(n - i)]);
  idx.resize(k);
  return idx;
}

}  // namespace

int64_t grid_cell_count(int width, int height, int stride) {
  return static_cast<int64_t>((width - stride / 2 + stride - 1) / stride) *
         ((height - stride / 2 + stride - 1) / stride);
}

std::string GeneratorOptions::check() const {
  if (cluster_size < 1) return "cluster_size (m) must be at least 1";
  if (!(noise_px >= 0) || !std::isfinite(noise_px)) return "noise_px must be a finite value >= 0";
  if (!(outlier_ratio >= 0 && outlier_ratio <= 1)) return "outlier_ratio must lie in [0, 1]";
  if (max_redraws < 1) return "max_redraws must be at least 1";
  const std::string scene_error = scene.check();
  if (!scene_error.empty()) return scene_error;
  const Camera& cam = scene.camera;
  if (scene.cells == CellLaw::kUniform &&
      static_cast<int64_t>(cluster_size) > static_cast<int64_t>(cam.width) * cam.height)
    return "cluster_size exceeds the image";
  if (scene.cells == CellLaw::kMask) {
    const int s = scene.grid_stride;
    const int64_t grid = grid_cell_count(cam.width, cam.height, s);
    if (cluster_size > grid)
      return "cluster_size (m = " + std::to_string(cluster_size) + ") exceeds the " + std::to_string(grid) +
             " cells of the scene's grid (scene.cells.stride " + std::to_string(s) + ")";
  }
  return "";
}

std::vector<Eigen::Vector3d> preset_keypoints(Preset preset) { return preset_scene(preset).keypoints; }

double preset_diameter(Preset preset) { return preset_scene(preset).diameter(); }

uint64_t problem_seed(uint64_t seed, Stream stream, uint64_t level, uint64_t index) {
  if (level >= kMaxLevels)
    throw std::invalid_argument("generator: level " + std::to_string(level) + " out of range");
  return derive_seed(seed, level | (static_cast<uint64_t>(stream) << 62), index);
}

Problem generate_problem(const GeneratorOptions& options, uint64_t seed, uint64_t level, uint64_t index,
                         Stream stream) {
  const std::string err = options.check();
  if (!err.empty()) throw std::invalid_argument("generator: " + err);
  const uint64_t problem_seed = pnpbench::problem_seed(seed, stream, level, index);
  Rng rng(problem_seed, stream);

  const Scene& scene = options.scene;
  Problem p;
  p.corr_type = options.corr_type;
  p.camera = scene.camera;
  p.keypoints_obj = scene.keypoints;
  p.diameter = scene.diameter();
  p.scene = scene.name;
  p.seed = mix64(problem_seed ^ 0x5eed50172e5ULL);
  const Camera& cam = p.camera;
  const int n = p.num_keypoints(), m = options.cluster_size;
  const int W = cam.width, H = cam.height;

  std::vector<Eigen::Vector2d> cells;
  if (scene.cells == CellLaw::kMask) {
    for (;;) {
      p.cam_from_obj = draw_pose(scene, rng);
      std::vector<Eigen::Vector2d> mask = mask_cells(scene, p.cam_from_obj);
      if (static_cast<int>(mask.size()) >= m) {
        for (int i : sample_without_replacement(rng, static_cast<int>(mask.size()), m))
          cells.push_back(mask[i]);
        break;
      }
      if (++p.mask_redraws >= options.max_redraws)
        throw std::runtime_error("generator: no pose with at least " + std::to_string(m) +
                                 " mask cells after " + std::to_string(options.max_redraws) +
                                 " draws: the object is out of view or too small in the image at the "
                                 "scene's poses (scene.pose.translation_min and translation_max, "
                                 "scene.camera, cluster_size)");
    }
  } else {
    p.cam_from_obj = draw_pose(scene, rng);
    for (int j = 0; j < m; ++j)
      cells.emplace_back(static_cast<double>(rng.index(W)), static_cast<double>(rng.index(H)));
  }

  p.corrs.resize(static_cast<size_t>(n) * m);
  p.cluster_begin.resize(n + 1);
  for (int k = 0; k <= n; ++k) p.cluster_begin[k] = k * m;
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector2d uv = cam.project(p.cam_from_obj.apply(p.keypoints_obj[k]));
    for (int j = 0; j < m; ++j) {
      Correspondence& c = p.corrs[k * m + j];
      c.x = cells[j].x();
      c.y = cells[j].y();
      c.dx = uv.x() - c.x;
      c.dy = uv.y() - c.y;
    }
  }

  const int total = n * m;
  const int num_outliers = static_cast<int>(std::lround(options.outlier_ratio * total));
  p.is_outlier.assign(total, 0);
  for (int i : sample_without_replacement(rng, total, num_outliers)) {
    p.is_outlier[i] = 1;
    Correspondence& c = p.corrs[i];
    if (scene.outliers == OutlierLaw::kPaper) {
      c.dx = rng.uniform(0, W) - c.x;
      c.dy = rng.uniform(0, H) - c.y;
    } else {
      c.x = static_cast<double>(rng.index(W));
      c.y = static_cast<double>(rng.index(H));
      c.dx = rng.uniform(0, W - 1);
      c.dy = rng.uniform(0, H - 1);
    }
  }

  if (options.noise_px > 0) {
    for (Correspondence& c : p.corrs) {
      c.dx += options.noise_px * rng.normal();
      c.dy += options.noise_px * rng.normal();
    }
  }

  if (options.corr_type == CorrType::kVector) {
    for (Correspondence& c : p.corrs) {
      const double norm = std::hypot(c.dx, c.dy);
      // A cell exactly on the keypoint has no direction; (0, 0) says so and solvers skip it.
      if (norm > 0) {
        c.dx /= norm;
        c.dy /= norm;
      }
    }
  }
  return p;
}

Problem shuffled_copy(const Problem& problem, uint64_t seed) {
  Rng rng(seed);
  Problem p = problem;
  for (int k = 0; k < p.num_keypoints(); ++k) {
    const int begin = p.cluster_begin[k], m = p.cluster_size(k);
    for (int j = m - 1; j > 0; --j) {
      const int r = static_cast<int>(rng.index(j + 1));
      std::swap(p.corrs[begin + j], p.corrs[begin + r]);
      if (!p.is_outlier.empty()) std::swap(p.is_outlier[begin + j], p.is_outlier[begin + r]);
    }
  }
  p.flat_order =
      sample_without_replacement(rng, static_cast<int>(p.corrs.size()), static_cast<int>(p.corrs.size()));
  p.seed = mix64(seed ^ 0x5eed50172e5ULL);
  return p;
}

}  // namespace pnpbench
