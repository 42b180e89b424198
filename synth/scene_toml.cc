#include "synth/scene_toml.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "common/toml_config.h"
#include "synth/scene_family.h"

namespace pnpbench {
namespace {

using toml_config::fail;
using toml_config::reject_unknown_keys;

const toml::table* subtable(const toml::table& t, const std::string& key, const std::string& source) {
  const toml::node* node = t.get(key);
  if (!node) return nullptr;
  if (!node->is_table()) fail(source, "'scene." + key + "' must be a table");
  return node->as_table();
}

double get_number(const toml::table& t, const std::string& key, const std::string& where,
                  const std::string& source, double fallback) {
  const toml::node* node = t.get(key);
  if (!node) return fallback;
  const double v = toml_config::number(*node, where + key, source);
  if (!std::isfinite(v)) fail(source, "key '" + where + key + "' must be a finite number");
  return v;
}

double required_number(const toml::table& t, const std::string& key, const std::string& where,
                       const std::string& source) {
  if (!t.get(key)) fail(source, "missing key '" + where + key + "'");
  return get_number(t, key, where, source, 0);
}

Eigen::Vector3d vector3(const toml::node& node, const std::string& name, const std::string& source) {
  const std::vector<double> v = toml_config::numbers(node, name, source);
  if (v.size() != 3) fail(source, "key '" + name + "' must be an array of 3 numbers (x, y, z)");
  for (double x : v)
    if (!std::isfinite(x)) fail(source, "key '" + name + "' must hold finite numbers");
  return {v[0], v[1], v[2]};
}

template <typename F>
auto parse_enum(const toml::table& t, const std::string& key, const std::string& where,
                const std::string& source, const std::string& fallback, F parse) {
  const std::string s = toml_config::string_value(t, key, where, source, &fallback);
  try {
    return parse(s);
  } catch (const std::invalid_argument& e) {
    fail(source, "key '" + where + key + "': " + e.what());
  }
}

void read_object(const toml::table& t, const std::string& source, Scene* s) {
  const std::string w = "scene.object.";
  reject_unknown_keys(t, {"shape", "radius", "half_extents", "half_width", "half_height"}, w, source);
  s->object.shape = parse_enum(t, "shape", w, source, to_string(s->object.shape), parse_object_shape);
  const auto refuse = [&](std::initializer_list<const char*> keys, const char* shape) {
    for (const char* k : keys)
      if (t.get(k))
        fail(source, "key '" + w + k + "' is not a " + shape + "'s (scene.object.shape = '" + shape + "')");
  };
  switch (s->object.shape) {
    case ObjectShape::kSphere: {
      refuse({"half_extents", "half_width", "half_height"}, "sphere");
      const double r = required_number(t, "radius", w, source);
      s->object.half_extents = {r, r, r};
      break;
    }
    case ObjectShape::kBox:
    case ObjectShape::kEllipsoid:
      refuse({"radius", "half_width", "half_height"},
             s->object.shape == ObjectShape::kBox ? "box" : "ellipsoid");
      if (!t.get("half_extents")) fail(source, "missing key '" + w + "half_extents'");
      s->object.half_extents = vector3(*t.get("half_extents"), w + "half_extents", source);
      break;
    case ObjectShape::kPlane:
      refuse({"radius", "half_extents"}, "plane");
      s->object.half_extents = {required_number(t, "half_width", w, source),
                                required_number(t, "half_height", w, source), 0.0};
      break;
  }
}

void read_keypoints(const toml::table& t, const std::string& source, Scene* s) {
  const std::string w = "scene.keypoints.";
  reject_unknown_keys(t, {"law", "points", "count", "seed", "rows", "cols"}, w, source);
  KeypointSpec& k = s->keypoint_spec;
  k.law = parse_enum(t, "law", w, source, to_string(k.law), parse_keypoint_law);
  const auto only = [&](const char* key, KeypointLaw law) {
    if (t.get(key) && k.law != law)
      fail(source, "key '" + w + key + "' belongs to scene.keypoints.law '" + to_string(law) + "', not '" +
                       to_string(k.law) + "'");
  };
  only("points", KeypointLaw::kList);
  only("count", KeypointLaw::kFarthestPoint);
  only("seed", KeypointLaw::kFarthestPoint);
  only("rows", KeypointLaw::kPlaneGrid);
  only("cols", KeypointLaw::kPlaneGrid);
  switch (k.law) {
    case KeypointLaw::kList: {
      const toml::node* points = t.get("points");
      if (!points) fail(source, "missing key '" + w + "points'");
      const toml::array* a = points->as_array();
      if (!a) fail(source, "key '" + w + "points' must be an array of [x, y, z] points");
      k.points.clear();
      for (const toml::node& p : *a) k.points.push_back(vector3(p, w + "points", source));
      if (static_cast<int>(k.points.size()) < kMinKeypoints ||
          static_cast<int>(k.points.size()) > kMaxKeypoints)
        fail(source, "key '" + w + "points' holds " + std::to_string(k.points.size()) + " points (allowed: " +
                         std::to_string(kMinKeypoints) + " to " + std::to_string(kMaxKeypoints) + ")");
      break;
    }
    case KeypointLaw::kFarthestPoint: {
      const int64_t d_seed = 1;
      if (!t.get("count")) fail(source, "missing key '" + w + "count'");
      k.count = static_cast<int>(
          toml_config::integer_value(t, "count", w, source, nullptr, kMinKeypoints, kMaxKeypoints));
      k.seed = static_cast<uint64_t>(
          toml_config::integer_value(t, "seed", w, source, &d_seed, 0, std::numeric_limits<int64_t>::max()));
      break;
    }
    case KeypointLaw::kPlaneGrid: {
      const int64_t d = 3;
      k.rows = static_cast<int>(toml_config::integer_value(t, "rows", w, source, &d, 2, kMaxKeypoints / 2));
      k.cols = static_cast<int>(toml_config::integer_value(t, "cols", w, source, &d, 2, kMaxKeypoints / 2));
      if (k.rows * k.cols > kMaxKeypoints)
        fail(source, "keys '" + w + "rows' x '" + w + "cols' = " + std::to_string(k.rows * k.cols) +
                         " keypoints (at most " + std::to_string(kMaxKeypoints) + ")");
      break;
    }
    default:
      break;
  }
}

void read_camera(const toml::table& t, const std::string& source, Scene* s) {
  const std::string w = "scene.camera.";
  reject_unknown_keys(t, {"fx", "fy", "cx", "cy", "width", "height"}, w, source);
  Camera& c = s->camera;
  c.fx = get_number(t, "fx", w, source, c.fx);
  c.fy = get_number(t, "fy", w, source, c.fy);
  const int64_t d_w = c.width, d_h = c.height;
  c.width = static_cast<int>(toml_config::integer_value(t, "width", w, source, &d_w, 1, 100000));
  c.height = static_cast<int>(toml_config::integer_value(t, "height", w, source, &d_h, 1, 100000));
  c.cx = get_number(t, "cx", w, source, c.cx);
  c.cy = get_number(t, "cy", w, source, c.cy);
  if (!(c.fx > 0)) fail(source, "key '" + w + "fx' must be > 0");
  if (!(c.fy > 0)) fail(source, "key '" + w + "fy' must be > 0");
}

void read_pose(const toml::table& t, const std::string& source, Scene* s) {
  const std::string w = "scene.pose.";
  reject_unknown_keys(t, {"translation_min", "translation_max", "rotation", "max_tilt_deg"}, w, source);
  if (const toml::node* n = t.get("translation_min")) s->t_min = vector3(*n, w + "translation_min", source);
  if (const toml::node* n = t.get("translation_max")) s->t_max = vector3(*n, w + "translation_max", source);
  s->rotation = parse_enum(t, "rotation", w, source, to_string(s->rotation), parse_rotation_law);
  if (t.get("max_tilt_deg") && s->rotation != RotationLaw::kFrontFacing)
    fail(source, "key '" + w + "max_tilt_deg' belongs to scene.pose.rotation 'front_facing'");
  s->max_tilt_deg = get_number(t, "max_tilt_deg", w, source, s->max_tilt_deg);
}

void read_cells(const toml::table& t, const std::string& source, Scene* s) {
  const std::string w = "scene.cells.";
  reject_unknown_keys(t, {"law", "stride"}, w, source);
  s->cells = parse_enum(t, "law", w, source, to_string(s->cells), parse_cell_law);
  if (t.get("stride") && s->cells != CellLaw::kMask)
    fail(source, "key '" + w + "stride' belongs to scene.cells.law 'mask'");
  const int64_t d = s->grid_stride;
  s->grid_stride = static_cast<int>(toml_config::integer_value(t, "stride", w, source, &d, 1, 100000));
}

void read_outliers(const toml::table& t, const std::string& source, Scene* s) {
  const std::string w = "scene.outliers.";
  reject_unknown_keys(t, {"law"}, w, source);
  s->outliers = parse_enum(t, "law", w, source, to_string(s->outliers), parse_outlier_law);
}

}  // namespace

Scene read_scene_table(const toml::table& table, const std::string& source) {
  reject_unknown_keys(table, {"name", "preset", "object", "keypoints", "camera", "pose", "cells", "outliers"},
                      "scene.", source);
  const std::string paper = "paper", custom = "custom";
  const std::string preset = toml_config::string_value(table, "preset", "scene.", source, &paper);
  Scene s;
  try {
    s = named_scene(preset);
  } catch (const std::invalid_argument& e) {
    fail(source, std::string("key 'scene.preset': ") + e.what());
  }
  s.name = toml_config::string_value(table, "name", "scene.", source, &custom);
  const bool object_given = table.get("object") != nullptr;
  if (const toml::table* t = subtable(table, "object", source)) read_object(*t, source, &s);
  // A new object with no keypoints table: its box corners, or a plane's corners.
  if (object_given && !table.get("keypoints"))
    s.keypoint_spec.law =
        s.object.shape == ObjectShape::kPlane ? KeypointLaw::kPlaneCorners : KeypointLaw::kBoxCorners;
  if (const toml::table* t = subtable(table, "keypoints", source)) read_keypoints(*t, source, &s);
  if (const toml::table* t = subtable(table, "camera", source)) read_camera(*t, source, &s);
  if (const toml::table* t = subtable(table, "pose", source)) read_pose(*t, source, &s);
  if (const toml::table* t = subtable(table, "cells", source)) read_cells(*t, source, &s);
  if (const toml::table* t = subtable(table, "outliers", source)) read_outliers(*t, source, &s);
  const std::string object_error = s.object.check();
  if (!object_error.empty()) fail(source, object_error);
  try {
    s.keypoints = scene_keypoints(s.object, s.keypoint_spec);
  } catch (const std::invalid_argument& e) {
    fail(source, e.what());
  }
  const std::string err = s.check();
  if (!err.empty()) fail(source, err);
  const std::vector<std::string> presets = scene_names();
  if (std::find(presets.begin(), presets.end(), s.name) != presets.end() && s.canonical() != s.name)
    fail(source, "scene.name '" + s.name +
                     "' is the name of a preset, and this scene is not that preset's: "
                     "give it a name of its own");
  return s;
}

SceneFamily read_scene_family(const toml::table& t, const std::string& source) {
  const std::string w = "family.";
  reject_unknown_keys(t,
                      {"shapes", "aspect_min", "scale_min", "scale_max", "keypoint_laws", "count_min",
                       "count_max", "images", "focal_min", "focal_max", "lateral", "distance_min",
                       "distance_max", "max_tilt_deg", "cell_laws", "stride", "outlier_laws"},
                      w, source);
  SceneFamily f;
  // A list of names of one law; an empty or misspelt one is an error naming the key.
  const auto laws = [&](const char* key, auto parse, auto* dst) {
    const toml::node* node = t.get(key);
    if (!node) return;
    const toml::array* a = node->as_array();
    if (!a || a->empty()) fail(source, "key '" + w + key + "' must be a non-empty array of names");
    dst->clear();
    for (const toml::node& e : *a) {
      const auto* name = e.as_string();
      if (!name) fail(source, "key '" + w + key + "' must be an array of names");
      try {
        dst->push_back(parse(name->get()));
      } catch (const std::invalid_argument& err) {
        fail(source, "key '" + w + key + "': " + err.what());
      }
    }
  };
  laws("shapes", parse_object_shape, &f.shapes);
  laws("keypoint_laws", parse_keypoint_law, &f.keypoint_laws);
  laws("cell_laws", parse_cell_law, &f.cell_laws);
  laws("outlier_laws", parse_outlier_law, &f.outlier_laws);
  for (auto [key, dst] :
       {std::pair{"aspect_min", &f.aspect_min}, std::pair{"scale_min", &f.scale_min},
        std::pair{"scale_max", &f.scale_max}, std::pair{"focal_min", &f.focal_min},
        std::pair{"focal_max", &f.focal_max}, std::pair{"lateral", &f.lateral},
        std::pair{"distance_min", &f.distance_min}, std::pair{"distance_max", &f.distance_max},
        std::pair{"max_tilt_deg", &f.max_tilt_deg}})
    *dst = get_number(t, key, w, source, *dst);
  for (auto [key, dst] : {std::pair{"count_min", &f.count_min}, std::pair{"count_max", &f.count_max},
                          std::pair{"stride", &f.stride}}) {
    const int64_t d = *dst;
    *dst = static_cast<int>(toml_config::integer_value(t, key, w, source, &d, 1, 100000));
  }
  if (const toml::node* node = t.get("images")) {
    const toml::array* a = node->as_array();
    if (!a || a->empty()) fail(source, "key 'family.images' must be a non-empty array of [width, height]");
    f.images.clear();
    for (const toml::node& e : *a) {
      const std::vector<double> v = toml_config::numbers(e, "family.images", source);
      if (v.size() != 2 || v[0] != std::floor(v[0]) || v[1] != std::floor(v[1]) ||
          !(v[0] >= 16 && v[0] <= 100000) || !(v[1] >= 16 && v[1] <= 100000))
        fail(source, "key 'family.images' must hold [width, height] pairs of integers from 16 to 100000");
      f.images.emplace_back(static_cast<int>(v[0]), static_cast<int>(v[1]));
    }
  }
  const std::string err = f.check();
  if (!err.empty()) fail(source, err);
  return f;
}

Scene read_config_scene(const toml::table& root, const std::string& source) {
  const toml::node* table = root.get("scene");
  if (table && root.get("preset"))
    fail(source,
         "give the scene either as 'preset' or as a [scene] table, not both (a [scene] table starts "
         "from a preset with its own key scene.preset)");
  if (table) {
    if (!table->is_table()) fail(source, "'scene' must be a table");
    return read_scene_table(*table->as_table(), source);
  }
  const std::string paper = "paper";
  try {
    return named_scene(toml_config::string_value(root, "preset", "", source, &paper));
  } catch (const std::invalid_argument& e) {
    fail(source, e.what());
  }
}

}  // namespace pnpbench
