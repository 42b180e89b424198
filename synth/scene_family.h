// A family of scenes (docs/training.md, "Training on a family of scenes"): the law a generic network's
// training draws a fresh scene from for every sample, so that one set of weights serves objects, keypoint
// sets and cameras it never saw. Each draw is a complete Scene (synth/scene.h) that the generator then draws
// the sample's pose, cells, noise and outliers from, as for any scene.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "synth/scene.h"

namespace pnpbench {

struct SceneFamily {
  // The object: a shape drawn uniformly from `shapes` (box, ellipsoid, plane; no sphere: an ellipsoid of
  // three equal half-extents is one), each half-extent log-uniform in [aspect_min, 1] (a plane: its two),
  // then the object scaled so that its keypoints' diameter (largest pairwise distance) is the drawn scale,
  // log-uniform in [scale_min, scale_max].
  std::vector<ObjectShape> shapes{ObjectShape::kBox, ObjectShape::kEllipsoid, ObjectShape::kPlane};
  double aspect_min = 0.2;
  double scale_min = 0.1, scale_max = 10.0;
  // The keypoints: their number n drawn uniformly from [count_min, count_max] (for training, one n per
  // batch), then a law drawn uniformly from those of `keypoint_laws` that give n points on the shape:
  // farthest_point (any n, on any shape), box_corners (n = 8, solids), plane_corners (n = 4, planes),
  // plane_grid (planes, n = rows x cols with rows, cols >= 2). farthest_point must be among them.
  std::vector<KeypointLaw> keypoint_laws{KeypointLaw::kBoxCorners, KeypointLaw::kFarthestPoint,
                                         KeypointLaw::kPlaneCorners, KeypointLaw::kPlaneGrid};
  int count_min = 4, count_max = 20;
  // The camera: an image size drawn uniformly from `images`, fx = fy = width x U[focal_min, focal_max],
  // the principal point at the image centre.
  std::vector<std::pair<int, int>> images{{640, 480}, {1280, 720}, {1920, 1080}};
  double focal_min = 0.6, focal_max = 1.6;
  // The pose, in units of the keypoints' diameter s: t uniform in s x ([-lateral, lateral]^2 x [distance_min,
  // distance_max]); rotations uniform on SO(3) for solids, front-facing (at most max_tilt_deg) for planes.
  double lateral = 1.25;
  double distance_min = 1.1, distance_max = 4.8;
  double max_tilt_deg = 60.0;
  // Cells and outliers: a law each drawn uniformly from these lists; mask cells on a grid of `stride`.
  std::vector<CellLaw> cell_laws{CellLaw::kMask, CellLaw::kUniform};
  int stride = 8;
  std::vector<OutlierLaw> outlier_laws{OutlierLaw::kPaper, OutlierLaw::kReference};

  // Empty when valid, else what is wrong, naming the key (family.aspect_min, ...).
  std::string check() const;
  // The keypoint count of draw `seed`: uniform in [count_min, count_max].
  int draw_count(uint64_t seed) const;
  // Scene `seed` of the family with `n` keypoints (count_min <= n <= count_max), named "family": a pure
  // function of its arguments. Its keypoints are an explicit list (KeypointLaw::kList) of the drawn law's
  // points, scaled with the object.
  Scene draw(uint64_t seed, int n) const;
  // The family as a [family] TOML table, every key written (what weight files and checkpoints record).
  std::string to_toml() const;
  bool operator==(const SceneFamily& other) const { return to_toml() == other.to_toml(); }
};

// The largest distance between two of `points` (0 for fewer than two).
double max_pairwise_distance(const std::vector<Eigen::Vector3d>& points);

}  // namespace pnpbench
