#include "synth/scene.h"

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "synth/generator.h"
#include "synth/rng.h"

namespace pnpbench {
namespace {

template <typename E>
struct Names {
  E value;
  const char* name;
};

const Names<ObjectShape> kShapes[] = {{ObjectShape::kSphere, "sphere"},
                                      {ObjectShape::kBox, "box"},
                                      {ObjectShape::kEllipsoid, "ellipsoid"},
                                      {ObjectShape::kPlane, "plane"}};
const Names<KeypointLaw> kKeypointLaws[] = {{KeypointLaw::kBoxCorners, "box_corners"},
                                            {KeypointLaw::kList, "list"},
                                            {KeypointLaw::kFarthestPoint, "farthest_point"},
                                            {KeypointLaw::kPlaneCorners, "plane_corners"},
                                            {KeypointLaw::kPlaneGrid, "plane_grid"}};
const Names<RotationLaw> kRotationLaws[] = {{RotationLaw::kUniform, "uniform"},
                                            {RotationLaw::kZxzEuler, "zxz_euler"},
                                            {RotationLaw::kFrontFacing, "front_facing"}};
const Names<CellLaw> kCellLaws[] = {{CellLaw::kMask, "mask"}, {CellLaw::kUniform, "uniform"}};
const Names<OutlierLaw> kOutlierLaws[] = {{OutlierLaw::kPaper, "paper"},
                                          {OutlierLaw::kReference, "reference"}};

template <typename E, size_t N>
std::string name_of(const Names<E> (&names)[N], E value) {
  for (const auto& n : names)
    if (n.value == value) return n.name;
  throw std::logic_error("scene: an enum value without a name");
}

template <typename E, size_t N>
E parse_name(const Names<E> (&names)[N], const std::string& s, const std::string& what) {
  std::string accepted;
  for (const auto& n : names) {
    if (s == n.name) return n.value;
    accepted += std::string(accepted.empty() ? "'" : ", '") + n.name + "'";
  }
  throw std::invalid_argument("unknown " + what + " '" + s + "' (expected " + accepted + ")");
}

std::string num(double v) { return toml_number(v); }

// A number in a message: 6 significant digits.
std::string short_num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

std::string vec(const Eigen::Vector3d& v) {
  return "[" + num(v.x()) + ", " + num(v.y()) + ", " + num(v.z()) + "]";
}

bool finite(const Eigen::Vector3d& v) { return v.allFinite(); }

// A point uniform (by area) on the object's surface.
Eigen::Vector3d surface_point(const SceneObject& o, Rng& rng) {
  const Eigen::Vector3d& h = o.half_extents;
  switch (o.shape) {
    case ObjectShape::kPlane:
      return {rng.uniform(-h.x(), h.x()), rng.uniform(-h.y(), h.y()), 0.0};
    case ObjectShape::kBox: {
      // A face with probability proportional to its area, then a point uniform on it.
      const double ax = h.y() * h.z(), ay = h.x() * h.z(), az = h.x() * h.y();
      const double pick = rng.uniform(0, ax + ay + az), side = rng.uniform() < 0.5 ? -1.0 : 1.0;
      const double u = rng.uniform(-1, 1), v = rng.uniform(-1, 1);
      if (pick < ax) return {side * h.x(), u * h.y(), v * h.z()};
      if (pick < ax + ay) return {u * h.x(), side * h.y(), v * h.z()};
      return {u * h.x(), v * h.y(), side * h.z()};
    }
    case ObjectShape::kSphere:
    case ObjectShape::kEllipsoid: {
      // The image of a uniform point u of the unit sphere under diag(h) has the area density
      // |(u / h)| h.prod(); accepted with probability |(u / h)| min(h), that density is made uniform.
      for (;;) {
        Eigen::Vector3d u;
        do {
          for (int i = 0; i < 3; ++i) u[i] = rng.normal();
        } while (u.norm() < 1e-9);
        u.normalize();
        const double accept = u.cwiseQuotient(h).norm() * h.minCoeff();
        if (rng.uniform() < accept) return u.cwiseProduct(h);
      }
    }
  }
  throw std::logic_error("scene: unknown shape");
}

std::string keypoints_error(const std::vector<Eigen::Vector3d>& kps) {
  const int n = static_cast<int>(kps.size());
  if (n < kMinKeypoints || n > kMaxKeypoints)
    return "scene.keypoints: " + std::to_string(n) + " keypoints, but a scene has " +
           std::to_string(kMinKeypoints) + " to " + std::to_string(kMaxKeypoints);
  for (const auto& k : kps)
    if (!finite(k)) return "scene.keypoints.points must be finite numbers";
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j)
      if (kps[i] == kps[j])
        return "scene.keypoints: keypoints " + std::to_string(i) + " and " + std::to_string(j) +
               " are the same point " + vec(kps[i]);
  // Keypoints that no camera resolves: at a vanishing scale, two of them as good as one point (relative to
  // the set's span), or all on one line, about which the pose's rotation is free.
  double span = 0;
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j) span = std::max(span, (kps[i] - kps[j]).stableNorm());
  if (!(span >= kMinKeypointSpan))
    return "scene.keypoints: the keypoints span " + short_num(span) +
           ", less than 1e-6 (object units): too small to be resolved";
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j)
      if ((kps[i] - kps[j]).stableNorm() <= kKeypointTolerance * span)
        return "scene.keypoints: keypoints " + std::to_string(i) + " and " + std::to_string(j) + " are " +
               short_num((kps[i] - kps[j]).stableNorm()) + " apart, within 1e-9 of the keypoints' span " +
               short_num(span) + ": one point twice";
  Eigen::MatrixXd centred(n, 3);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& k : kps) mean += k / n;
  for (int i = 0; i < n; ++i) centred.row(i) = (kps[i] - mean).transpose();
  const Eigen::Vector3d sv = Eigen::JacobiSVD<Eigen::MatrixXd>(centred).singularValues();
  if (!(sv[1] > kKeypointTolerance * sv[0]))
    return "scene.keypoints: the keypoints lie on one line (within 1e-9 of their span): no pose is "
           "determined by collinear points";
  return "";
}

bool plain_name(const std::string& s) {
  if (s.empty() || s.size() > 64) return false;
  for (char c : s)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.')) return false;
  return true;
}

}  // namespace

std::string toml_number(double v) {
  std::ostringstream os;
  os.precision(17);
  os << v;
  std::string s = os.str();
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
  return s;
}

std::string scene_name_error(const std::string& name) {
  return plain_name(name)
             ? ""
             : "scene name " +
                   std::string(name.size() > 64 ? "'" + name.substr(0, 64) + "...'" : "'" + name + "'") +
                   " must be 1 to 64 letters, digits, '_', '-' or '.'";
}

std::string to_string(ObjectShape v) { return name_of(kShapes, v); }
std::string to_string(KeypointLaw v) { return name_of(kKeypointLaws, v); }
std::string to_string(RotationLaw v) { return name_of(kRotationLaws, v); }
std::string to_string(CellLaw v) { return name_of(kCellLaws, v); }
std::string to_string(OutlierLaw v) { return name_of(kOutlierLaws, v); }
ObjectShape parse_object_shape(const std::string& s) { return parse_name(kShapes, s, "object shape"); }
KeypointLaw parse_keypoint_law(const std::string& s) { return parse_name(kKeypointLaws, s, "keypoint law"); }
RotationLaw parse_rotation_law(const std::string& s) { return parse_name(kRotationLaws, s, "rotation law"); }
CellLaw parse_cell_law(const std::string& s) { return parse_name(kCellLaws, s, "cell law"); }
OutlierLaw parse_outlier_law(const std::string& s) { return parse_name(kOutlierLaws, s, "outlier law"); }

double SceneObject::diameter() const {
  const Eigen::Vector3d& h = half_extents;
  switch (shape) {
    case ObjectShape::kSphere:
    case ObjectShape::kEllipsoid:
      return 2 * h.maxCoeff();
    case ObjectShape::kBox:
      return 2 * h.norm();
    case ObjectShape::kPlane:
      return 2 * std::hypot(h.x(), h.y());
  }
  throw std::logic_error("scene: unknown shape");
}

bool SceneObject::ray_hits(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir) const {
  const Eigen::Vector3d& h = half_extents;
  switch (shape) {
    case ObjectShape::kSphere:
    case ObjectShape::kEllipsoid: {
      // In the frame where the object is the unit sphere: the ray meets it iff the centre lies ahead and
      // the ray's distance to it is at most 1.
      const Eigen::Vector3d c = -origin.cwiseQuotient(h), d = dir.cwiseQuotient(h);
      const double dc = d.dot(c);
      return dc > 0 && c.squaredNorm() - dc * dc / d.squaredNorm() <= 1.0;
    }
    case ObjectShape::kBox: {
      // Slabs: the ray's parameter interval inside each pair of faces, intersected.
      double lo = 0, hi = std::numeric_limits<double>::infinity();
      for (int i = 0; i < 3; ++i) {
        if (dir[i] == 0) {
          if (std::abs(origin[i]) > h[i]) return false;
          continue;
        }
        double a = (-h[i] - origin[i]) / dir[i], b = (h[i] - origin[i]) / dir[i];
        if (a > b) std::swap(a, b);
        lo = std::max(lo, a);
        hi = std::min(hi, b);
      }
      return lo <= hi;
    }
    case ObjectShape::kPlane: {
      if (dir.z() == 0) return false;
      const double s = -origin.z() / dir.z();
      if (!(s > 0)) return false;
      const Eigen::Vector3d p = origin + s * dir;
      return std::abs(p.x()) <= h.x() && std::abs(p.y()) <= h.y();
    }
  }
  throw std::logic_error("scene: unknown shape");
}

std::string SceneObject::check() const {
  const Eigen::Vector3d& h = half_extents;
  constexpr double kMaxSize = 1e6;
  const auto positive = [&](double v) { return v > 0 && v <= kMaxSize; };
  switch (shape) {
    case ObjectShape::kSphere:
      if (!positive(h.x()) || h.y() != h.x() || h.z() != h.x())
        return "scene.object.radius must be a number > 0 and at most 1e6";
      break;
    case ObjectShape::kBox:
    case ObjectShape::kEllipsoid:
      if (!positive(h.x()) || !positive(h.y()) || !positive(h.z()))
        return "scene.object.half_extents must be three numbers > 0 and at most 1e6";
      break;
    case ObjectShape::kPlane:
      if (!positive(h.x())) return "scene.object.half_width must be a number > 0 and at most 1e6";
      if (!positive(h.y())) return "scene.object.half_height must be a number > 0 and at most 1e6";
      if (h.z() != 0) return "scene.object: a plane has no thickness";
      break;
  }
  return "";
}

std::vector<Eigen::Vector3d> surface_points(const SceneObject& object) {
  Rng rng(derive_seed(0x73757266ULL /* "surf" */, 0));
  std::vector<Eigen::Vector3d> points(kSurfacePoints);
  for (Eigen::Vector3d& x : points) x = surface_point(object, rng);
  return points;
}

std::vector<Eigen::Vector3d> scene_keypoints(const SceneObject& object, const KeypointSpec& spec) {
  const Eigen::Vector3d& h = object.half_extents;
  const bool plane = object.shape == ObjectShape::kPlane;
  std::vector<Eigen::Vector3d> kps;
  switch (spec.law) {
    case KeypointLaw::kBoxCorners:
      if (plane)
        throw std::invalid_argument(
            "scene.keypoints.law 'box_corners' needs a solid object: a plane's bounding box is flat (use "
            "'plane_corners' or 'plane_grid')");
      for (int i = 0; i < 8; ++i)
        kps.emplace_back((i & 4) ? h.x() : -h.x(), (i & 2) ? h.y() : -h.y(), (i & 1) ? h.z() : -h.z());
      break;
    case KeypointLaw::kList:
      kps = spec.points;
      break;
    case KeypointLaw::kFarthestPoint: {
      if (spec.count < kMinKeypoints || spec.count > kMaxKeypoints)
        throw std::invalid_argument("scene.keypoints.count must be an integer from " +
                                    std::to_string(kMinKeypoints) + " to " + std::to_string(kMaxKeypoints));
      Rng rng(derive_seed(spec.seed, 0x66707370ULL /* "fpsp" */));
      std::vector<Eigen::Vector3d> cand(kFarthestCandidates);
      for (auto& c : cand) c = surface_point(object, rng);
      // The first keypoint is the candidate farthest from the origin, each next one the candidate
      // farthest from those chosen (ties: the lowest index).
      std::vector<double> dist(cand.size());
      for (size_t i = 0; i < cand.size(); ++i) dist[i] = cand[i].squaredNorm();
      for (int k = 0; k < spec.count; ++k) {
        const size_t best = std::max_element(dist.begin(), dist.end()) - dist.begin();
        kps.push_back(cand[best]);
        for (size_t i = 0; i < cand.size(); ++i)
          dist[i] = k == 0 ? (cand[i] - cand[best]).squaredNorm()
                           : std::min(dist[i], (cand[i] - cand[best]).squaredNorm());
      }
      break;
    }
    case KeypointLaw::kPlaneCorners:
      if (!plane) throw std::invalid_argument("scene.keypoints.law 'plane_corners' needs a plane object");
      kps = {{-h.x(), -h.y(), 0}, {h.x(), -h.y(), 0}, {h.x(), h.y(), 0}, {-h.x(), h.y(), 0}};
      break;
    case KeypointLaw::kPlaneGrid:
      if (!plane) throw std::invalid_argument("scene.keypoints.law 'plane_grid' needs a plane object");
      if (spec.rows < 2 || spec.cols < 2 || spec.rows * spec.cols < kMinKeypoints ||
          spec.rows * spec.cols > kMaxKeypoints)
        throw std::invalid_argument(
            "scene.keypoints.rows and cols must be at least 2 each, with rows x cols "
            "from " +
            std::to_string(kMinKeypoints) + " to " + std::to_string(kMaxKeypoints));
      for (int r = 0; r < spec.rows; ++r)
        for (int c = 0; c < spec.cols; ++c)
          kps.emplace_back(-h.x() + 2 * h.x() * c / (spec.cols - 1), -h.y() + 2 * h.y() * r / (spec.rows - 1),
                           0.0);
      break;
  }
  const std::string err = keypoints_error(kps);
  if (!err.empty()) throw std::invalid_argument(err);
  return kps;
}

std::string Scene::check() const {
  if (!plain_name(name)) return "scene.name '" + name + "' must be 1 to 64 letters, digits, '_', '-' or '.'";
  std::string err = object.check();
  if (!err.empty()) return err;
  constexpr double kMaxSize = 1e6;
  err = keypoints_error(keypoints);
  if (!err.empty()) return err;
  const Camera& c = camera;
  // A focal length of 1e308 px overflows every projection, one below a pixel sees nearly a half-space.
  const auto focal = [](double f) { return f >= kMinFocalPx && f <= kMaxFocalPx; };
  const std::string focal_range = "a number from 1 to 1e7 (pixels)";
  if (!focal(c.fx)) return "scene.camera.fx " + short_num(c.fx) + " must be " + focal_range;
  if (!focal(c.fy)) return "scene.camera.fy " + short_num(c.fy) + " must be " + focal_range;
  if (!(std::abs(c.cx) <= kMaxFocalPx)) return "scene.camera.cx must be a number of at most 1e7 in size";
  if (!(std::abs(c.cy) <= kMaxFocalPx)) return "scene.camera.cy must be a number of at most 1e7 in size";
  if (c.width < kMinImageSide || c.width > kMaxImageSide || c.height < kMinImageSide ||
      c.height > kMaxImageSide)
    return "scene.camera.width and height must be integers from " + std::to_string(kMinImageSide) + " to " +
           std::to_string(kMaxImageSide) + " (pixels), got " + std::to_string(c.width) + " x " +
           std::to_string(c.height);
  if (!finite(t_min) || !finite(t_max) || t_min.cwiseAbs().maxCoeff() > kMaxSize ||
      t_max.cwiseAbs().maxCoeff() > kMaxSize)
    return "scene.pose.translation_min and translation_max must be finite numbers of at most 1e6";
  for (int i = 0; i < 3; ++i)
    if (t_min[i] > t_max[i])
      return "scene.pose.translation_min must not exceed translation_max (axis " + std::string(1, "xyz"[i]) +
             ": " + num(t_min[i]) + " > " + num(t_max[i]) + ")";
  // Every point of the object and every keypoint in front of the camera, whatever the pose.
  double reach = diameter() / 2;
  for (const auto& k : keypoints) reach = std::max(reach, k.norm());
  if (!(t_min.z() > reach))
    return "scene.pose.translation_min z (" + num(t_min.z()) +
           ") must exceed the object's reach from its origin (" + num(reach) +
           ") so that the object and its keypoints lie in front of the camera";
  if (!(max_tilt_deg >= 0 && max_tilt_deg <= 89))
    return "scene.pose.max_tilt_deg must be a number from 0 to 89";
  if (grid_stride < 1 || grid_stride > std::min(c.width, c.height))
    return "scene.cells.stride must be an integer from 1 to the smaller image side (" +
           std::to_string(std::min(c.width, c.height)) + ")";
  if (cells == CellLaw::kMask) {
    const int64_t grid = grid_cell_count(c.width, c.height, grid_stride);
    if (grid > kMaxMaskCells)
      return "scene.camera.width x height (" + std::to_string(c.width) + " x " + std::to_string(c.height) +
             ") at scene.cells.stride " + std::to_string(grid_stride) + " makes a grid of " +
             std::to_string(grid) + " cells, more than the " + std::to_string(kMaxMaskCells) +
             " a silhouette mask may hold: a larger stride or a smaller image";
  }
  return "";
}

std::string Scene::to_toml() const {
  std::ostringstream os;
  os << "[scene]\nname = \"" << name << "\"\n";
  os << "[scene.object]\nshape = \"" << to_string(object.shape) << "\"\n";
  const Eigen::Vector3d& h = object.half_extents;
  switch (object.shape) {
    case ObjectShape::kSphere:
      os << "radius = " << num(h.x()) << "\n";
      break;
    case ObjectShape::kBox:
    case ObjectShape::kEllipsoid:
      os << "half_extents = " << vec(h) << "\n";
      break;
    case ObjectShape::kPlane:
      os << "half_width = " << num(h.x()) << "\nhalf_height = " << num(h.y()) << "\n";
      break;
  }
  os << "[scene.keypoints]\nlaw = \"" << to_string(keypoint_spec.law) << "\"\n";
  if (keypoint_spec.law == KeypointLaw::kList) {
    os << "points = [";
    for (size_t i = 0; i < keypoints.size(); ++i) os << (i ? ", " : "") << vec(keypoints[i]);
    os << "]\n";
  } else if (keypoint_spec.law == KeypointLaw::kFarthestPoint) {
    os << "count = " << keypoint_spec.count << "\nseed = " << keypoint_spec.seed << "\n";
  } else if (keypoint_spec.law == KeypointLaw::kPlaneGrid) {
    os << "rows = " << keypoint_spec.rows << "\ncols = " << keypoint_spec.cols << "\n";
  }
  os << "[scene.camera]\nfx = " << num(camera.fx) << "\nfy = " << num(camera.fy)
     << "\ncx = " << num(camera.cx) << "\ncy = " << num(camera.cy) << "\nwidth = " << camera.width
     << "\nheight = " << camera.height << "\n";
  os << "[scene.pose]\ntranslation_min = " << vec(t_min) << "\ntranslation_max = " << vec(t_max)
     << "\nrotation = \"" << to_string(rotation) << "\"\n";
  if (rotation == RotationLaw::kFrontFacing) os << "max_tilt_deg = " << num(max_tilt_deg) << "\n";
  os << "[scene.cells]\nlaw = \"" << to_string(cells) << "\"\n";
  if (cells == CellLaw::kMask) os << "stride = " << grid_stride << "\n";
  os << "[scene.outliers]\nlaw = \"" << to_string(outliers) << "\"\n";
  return os.str();
}

std::string Scene::canonical() const {
  for (const std::string& preset : scene_names())
    if (name == preset && to_toml() == named_scene(preset).to_toml()) return name;
  std::string line = to_toml();
  std::replace(line.begin(), line.end(), '\n', ';');
  return "scene{" + line + "}";
}

std::vector<std::string> scene_names() { return {"paper", "reference", "planar"}; }

Scene named_scene(const std::string& name) {
  Scene s;
  if (name == "paper") {
    // The unit sphere (Hu et al.): the defaults of Scene.
  } else if (name == "reference") {
    s.object.shape = ObjectShape::kBox;
    s.object.half_extents = {0.5, 0.5, 0.5};
    s.rotation = RotationLaw::kZxzEuler;
    s.cells = CellLaw::kUniform;
    s.outliers = OutlierLaw::kReference;
  } else if (name == "planar") {
    // A square target (a marker) of side 2, its 4 corners the keypoints, seen front-facing.
    s.object.shape = ObjectShape::kPlane;
    s.object.half_extents = {1.0, 1.0, 0.0};
    s.keypoint_spec.law = KeypointLaw::kPlaneCorners;
    s.rotation = RotationLaw::kFrontFacing;
    s.max_tilt_deg = 60.0;
  } else {
    std::string accepted;
    for (const std::string& n : scene_names()) accepted += (accepted.empty() ? "'" : ", '") + n + "'";
    throw std::invalid_argument("unknown scene '" + name + "' (expected " + accepted + ")");
  }
  s.name = name;
  s.keypoints = scene_keypoints(s.object, s.keypoint_spec);
  return s;
}

Scene preset_scene(Preset preset) { return named_scene(to_string(preset)); }

}  // namespace pnpbench
