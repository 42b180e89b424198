#include "synth/scene_family.h"

#include <cmath>
#include <sstream>
#include <stdexcept>

#include "synth/rng.h"

namespace pnpbench {
namespace {

bool applies(KeypointLaw law, ObjectShape shape, int n) {
  const bool plane = shape == ObjectShape::kPlane;
  switch (law) {
    case KeypointLaw::kFarthestPoint:
      return true;
    case KeypointLaw::kBoxCorners:
      return !plane && n == 8;
    case KeypointLaw::kPlaneCorners:
      return plane && n == 4;
    case KeypointLaw::kPlaneGrid:
      for (int rows = 2; rows <= n / 2; ++rows)
        if (n % rows == 0 && n / rows >= 2) return plane;
      return false;
    case KeypointLaw::kList:
      return false;
  }
  return false;
}

template <typename T>
const T& pick(const std::vector<T>& v, Rng& rng) {
  return v[rng.index(v.size())];
}

double log_uniform(Rng& rng, double lo, double hi) {
  return std::exp(rng.uniform(std::log(lo), std::log(hi)));
}

template <typename E>
std::string names(const std::vector<E>& v) {
  std::string s = "[";
  for (size_t i = 0; i < v.size(); ++i) s += (i ? ", \"" : "\"") + to_string(v[i]) + "\"";
  return s + "]";
}

}  // namespace

double max_pairwise_distance(const std::vector<Eigen::Vector3d>& points) {
  double d = 0;
  for (size_t i = 0; i < points.size(); ++i)
    for (size_t j = i + 1; j < points.size(); ++j) d = std::max(d, (points[i] - points[j]).norm());
  return d;
}

std::string SceneFamily::check() const {
  const auto in = [](double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; };
  if (shapes.empty()) return "family.shapes must name at least one shape";
  for (ObjectShape s : shapes)
    if (s == ObjectShape::kSphere)
      return "family.shapes: 'sphere' is not drawn (an ellipsoid of three equal half-extents is one): use "
             "'ellipsoid'";
  if (!(in(aspect_min, 1e-3, 1) && aspect_min > 0))
    return "family.aspect_min must be a number from 0.001 to 1";
  if (!in(scale_min, 1e-3, 1e4) || !in(scale_max, scale_min, 1e4))
    return "family.scale_min and scale_max must be numbers with 0.001 <= scale_min <= scale_max <= 1e4";
  if (keypoint_laws.empty()) return "family.keypoint_laws must name at least one law";
  bool fps = false;
  for (KeypointLaw l : keypoint_laws) {
    if (l == KeypointLaw::kList) return "family.keypoint_laws: 'list' is not a law a family can draw";
    fps = fps || l == KeypointLaw::kFarthestPoint;
  }
  if (!fps)
    return "family.keypoint_laws must hold 'farthest_point' (the law that gives any count on any shape)";
  if (count_min < kMinKeypoints || count_max > kMaxKeypoints || count_min > count_max)
    return "family.count_min and count_max must be integers with " + std::to_string(kMinKeypoints) +
           " <= count_min <= count_max <= " + std::to_string(kMaxKeypoints);
  if (images.empty()) return "family.images must hold at least one [width, height]";
  for (const auto& [w, h] : images)
    if (w < 16 || h < 16 || w > 100000 || h > 100000)
      return "family.images: every width and height must be an integer from 16 to 100000";
  if (!in(focal_min, 0.05, 100) || !in(focal_max, focal_min, 100))
    return "family.focal_min and focal_max (fx over the image width) must be numbers with 0.05 <= focal_min "
           "<= focal_max <= 100";
  if (!in(lateral, 0, 100)) return "family.lateral must be a number from 0 to 100";
  if (!(in(distance_min, 1, 1000) && distance_min > 1) || !in(distance_max, distance_min, 1000))
    return "family.distance_min and distance_max (t_z over the keypoints' diameter) must be numbers with 1 < "
           "distance_min <= distance_max <= 1000";
  if (!in(max_tilt_deg, 0, 89)) return "family.max_tilt_deg must be a number from 0 to 89";
  if (cell_laws.empty()) return "family.cell_laws must name at least one law";
  int smallest = 100000;
  for (const auto& [w, h] : images) smallest = std::min({smallest, w, h});
  if (stride < 1 || stride > smallest)
    return "family.stride must be an integer from 1 to the smallest image side (" + std::to_string(smallest) +
           ")";
  if (outlier_laws.empty()) return "family.outlier_laws must name at least one law";
  return "";
}

int SceneFamily::draw_count(uint64_t seed) const {
  Rng rng(derive_seed(seed, 0x636f756e74ULL /* "count" */));
  return count_min + static_cast<int>(rng.index(static_cast<uint64_t>(count_max - count_min + 1)));
}

Scene SceneFamily::draw(uint64_t seed, int n) const {
  if (n < count_min || n > count_max)
    throw std::invalid_argument("family: " + std::to_string(n) +
                                " keypoints, outside count_min .. count_max");
  Rng rng(derive_seed(seed, 0x66616d696c79ULL /* "family" */));
  Scene s;
  s.name = "family";
  s.object.shape = pick(shapes, rng);
  const bool plane = s.object.shape == ObjectShape::kPlane;
  const double hx = log_uniform(rng, aspect_min, 1), hy = log_uniform(rng, aspect_min, 1);
  const double hz = plane ? 0.0 : log_uniform(rng, aspect_min, 1);
  s.object.half_extents = {hx, hy, hz};

  std::vector<KeypointLaw> laws;
  for (KeypointLaw l : keypoint_laws)
    if (applies(l, s.object.shape, n)) laws.push_back(l);
  KeypointSpec spec;
  spec.law = pick(laws, rng);
  spec.count = n;
  spec.seed = derive_seed(seed, 0x66707373ULL /* "fpss" */);
  if (spec.law == KeypointLaw::kPlaneGrid) {
    std::vector<int> rows;
    for (int r = 2; r <= n / 2; ++r)
      if (n % r == 0 && n / r >= 2) rows.push_back(r);
    spec.rows = pick(rows, rng);
    spec.cols = n / spec.rows;
  }
  std::vector<Eigen::Vector3d> kps = scene_keypoints(s.object, spec);
  const double scale = log_uniform(rng, scale_min, scale_max), k = scale / max_pairwise_distance(kps);
  s.object.half_extents *= k;
  for (Eigen::Vector3d& p : kps) p *= k;
  s.keypoint_spec.law = KeypointLaw::kList;
  s.keypoint_spec.points = kps;
  s.keypoints = kps;

  const auto& [width, height] = pick(images, rng);
  s.camera.width = width;
  s.camera.height = height;
  s.camera.fx = s.camera.fy = width * rng.uniform(focal_min, focal_max);
  s.camera.cx = width / 2.0;
  s.camera.cy = height / 2.0;
  s.t_min = scale * Eigen::Vector3d(-lateral, -lateral, distance_min);
  s.t_max = scale * Eigen::Vector3d(lateral, lateral, distance_max);
  s.rotation = plane ? RotationLaw::kFrontFacing : RotationLaw::kUniform;
  s.max_tilt_deg = max_tilt_deg;
  s.cells = pick(cell_laws, rng);
  s.grid_stride = stride;
  s.outliers = pick(outlier_laws, rng);
  const std::string err = s.check();
  if (!err.empty())
    throw std::runtime_error("family: scene " + std::to_string(seed) + " is not valid: " + err);
  return s;
}

std::string SceneFamily::to_toml() const {
  std::ostringstream os;
  os << "[family]\nshapes = " << names(shapes) << "\naspect_min = " << toml_number(aspect_min)
     << "\nscale_min = " << toml_number(scale_min) << "\nscale_max = " << toml_number(scale_max)
     << "\nkeypoint_laws = " << names(keypoint_laws) << "\ncount_min = " << count_min
     << "\ncount_max = " << count_max << "\nimages = [";
  for (size_t i = 0; i < images.size(); ++i)
    os << (i ? ", [" : "[") << images[i].first << ", " << images[i].second << "]";
  os << "]\nfocal_min = " << toml_number(focal_min) << "\nfocal_max = " << toml_number(focal_max)
     << "\nlateral = " << toml_number(lateral) << "\ndistance_min = " << toml_number(distance_min)
     << "\ndistance_max = " << toml_number(distance_max) << "\nmax_tilt_deg = " << toml_number(max_tilt_deg)
     << "\ncell_laws = " << names(cell_laws) << "\nstride = " << stride
     << "\noutlier_laws = " << names(outlier_laws) << "\n";
  return os.str();
}

}  // namespace pnpbench
