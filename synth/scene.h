// A scene of the synthetic protocol (docs/protocol.md, "Scenes"): the object and its keypoints, the camera,
// the law of the pose, the law of the cells and the law of the outliers. The presets are named scenes: the
// paper's (Hu et al., CVPR 2020: the unit sphere's 8 box corners, uniform rotations, mask cells) and the
// reference code's (the cube of half-size 0.5, ZXZ Euler angles, uniform cells), and `planar` (a square
// target seen front-facing). The generator (synth/generator.h) draws every problem from its scene.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "synth/problem.h"

namespace pnpbench {

enum class ObjectShape { kSphere, kBox, kEllipsoid, kPlane };
enum class KeypointLaw { kBoxCorners, kList, kFarthestPoint, kPlaneCorners, kPlaneGrid };
enum class RotationLaw { kUniform, kZxzEuler, kFrontFacing };
enum class CellLaw { kMask, kUniform };
enum class OutlierLaw { kPaper, kReference };

std::string to_string(ObjectShape shape);
std::string to_string(KeypointLaw law);
std::string to_string(RotationLaw law);
std::string to_string(CellLaw law);
std::string to_string(OutlierLaw law);
// Throw std::invalid_argument naming the accepted values.
ObjectShape parse_object_shape(const std::string& s);
KeypointLaw parse_keypoint_law(const std::string& s);
RotationLaw parse_rotation_law(const std::string& s);
CellLaw parse_cell_law(const std::string& s);
OutlierLaw parse_outlier_law(const std::string& s);

// The object, centred at the object origin. Sphere: radius half_extents.x() (all three equal); box and
// ellipsoid: their half-extents along x, y, z; plane: the rectangle |x| <= half_extents.x(),
// |y| <= half_extents.y(), z = 0 (half_extents.z() is 0), its normal +z.
struct SceneObject {
  ObjectShape shape = ObjectShape::kSphere;
  Eigen::Vector3d half_extents{1.0, 1.0, 1.0};
  // The largest distance between two points of the object, the denominator of err3d: 2 x the largest
  // half-extent for a sphere or an ellipsoid, the space diagonal of a box, the diagonal of a plane's
  // rectangle. (The paper's sphere: 2; the reference cube of half-size 0.5: sqrt(3).)
  double diameter() const;
  // Whether the ray origin + s * dir, s > 0, meets the object (both in the object frame).
  bool ray_hits(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir) const;
  // Empty when valid, else what is wrong, naming the key.
  std::string check() const;
};

// How the keypoints are chosen. kBoxCorners: the 8 corners of the object's 3D bounding box in the order
// (i & 4 ? +x : -x, i & 2 ? +y : -y, i & 1 ? +z : -z) (the paper's choice; not for a plane). kList: `points`.
// kFarthestPoint: `count` points of the object's surface by farthest-point sampling over
// kFarthestCandidates area-uniform surface points drawn from `seed` (the first keypoint is the candidate
// farthest from the origin). kPlaneCorners: the rectangle's 4 corners. kPlaneGrid: rows x cols points
// spanning the rectangle, corners included.
struct KeypointSpec {
  KeypointLaw law = KeypointLaw::kBoxCorners;
  std::vector<Eigen::Vector3d> points;
  int count = 8;
  uint64_t seed = 1;
  int rows = 3, cols = 3;
};
constexpr int kMinKeypoints = 4, kMaxKeypoints = 64;
// Keypoints a scene accepts: spanning at least kMinKeypointSpan (object units), no two within
// kKeypointTolerance of that span, and not all on one line (the second singular value of the centred set
// above kKeypointTolerance times the first). No PnP solves a pose from fewer distinct, non-collinear points.
constexpr double kMinKeypointSpan = 1e-6, kKeypointTolerance = 1e-9;
// The camera a scene accepts: fx and fy in [kMinFocalPx, kMaxFocalPx], |cx| and |cy| at most kMaxFocalPx,
// each image side in [kMinImageSide, kMaxImageSide] pixels (an image of a few pixels has no cells to tell
// keypoints apart by).
constexpr double kMinFocalPx = 1, kMaxFocalPx = 1e7;
constexpr int kMinImageSide = 8, kMaxImageSide = 100000;
// The most cells of the grid a mask scene (CellLaw::kMask) may have (its image at its stride): the
// silhouette mask of a pose holds up to that many cells, 16 bytes each.
constexpr int64_t kMaxMaskCells = 4000000;
constexpr int kFarthestCandidates = 4096;

// The object's surface as ADD and ADD-S see it (experiments/metrics.h, surface_errors): kSurfacePoints points
// uniform by area on the surface, drawn from a fixed seed, so the same object always gives the same points
// (one set per shape and size, whatever the scene's keypoints, pose law or seed).
constexpr int kSurfacePoints = 512;
std::vector<Eigen::Vector3d> surface_points(const SceneObject& object);

// The keypoints of `spec` on `object`. Throws std::invalid_argument for a law the object has no keypoints
// of (box corners of a plane, plane corners of a solid) or a count out of range.
std::vector<Eigen::Vector3d> scene_keypoints(const SceneObject& object, const KeypointSpec& spec);

struct Scene {
  // The scene's name: a preset's, or the config's own (what the preset column and problems files say).
  std::string name = "paper";
  SceneObject object;
  KeypointSpec keypoint_spec;
  std::vector<Eigen::Vector3d> keypoints;  // scene_keypoints(object, keypoint_spec), in cluster order
  Camera camera;
  // The translation t of cam_from_obj: uniform in the box [t_min, t_max] (camera frame).
  Eigen::Vector3d t_min{-2.0, -2.0, 4.0}, t_max{2.0, 2.0, 8.0};
  // kUniform: uniform on SO(3); kZxzEuler: Rz(phi) Rx(theta) Rz(psi), phi, psi ~ U[0, 2 pi), theta ~ U[0,
  // pi) (the reference code's); kFrontFacing: the object's +z normal turned towards the camera, its angle
  // to the ray from the object's origin to the camera at most max_tilt_deg (cos uniform, so the normal is
  // uniform on that cap), the spin about the normal uniform.
  RotationLaw rotation = RotationLaw::kUniform;
  double max_tilt_deg = 60.0;
  // kMask: m distinct cells of the grid (centres at stride * i + stride / 2) whose rays meet the object
  // (its projected silhouette), the pose redrawn while fewer than m; kUniform: m integer pixels uniform over
  // the image, with repetition.
  CellLaw cells = CellLaw::kMask;
  int grid_stride = 8;
  // kPaper: an outlier keeps its cell and predicts a point uniform in the image; kReference: its cell is
  // redrawn (an integer pixel) and its offset drawn from U[0, W - 1] x U[0, H - 1] (the reference code's).
  OutlierLaw outliers = OutlierLaw::kPaper;

  double diameter() const { return object.diameter(); }
  // Empty when valid, else what is wrong, naming the scene key (scene.object.half_extents, ...).
  std::string check() const;
  // Every field that determines the problems, as one line: what fingerprints compare. A preset's scene
  // unchanged gives its name alone (so that part files of before scenes still match).
  std::string canonical() const;
  // The scene as a [scene] TOML table (the keypoints as an explicit list when not a law's).
  std::string to_toml() const;
  bool operator==(const Scene& other) const { return canonical() == other.canonical(); }
  bool operator!=(const Scene& other) const { return !(*this == other); }
};

// `v` as a TOML number that reads back as the same double (17 significant digits, ".0" where it would
// read as an integer).
std::string toml_number(double v);

// Empty when `name` may name a scene (1 to 64 letters, digits, '_', '-' or '.'), else what is wrong.
std::string scene_name_error(const std::string& name);

// The named scenes: "paper", "reference", "planar". Throws std::invalid_argument naming them.
Scene named_scene(const std::string& name);
std::vector<std::string> scene_names();
Scene preset_scene(Preset preset);

}  // namespace pnpbench
