// Scenes (synth/scene.h): the committed configs give the same problems as before scenes existed, bit for
// bit. The expected digests were computed with the generator before the refactoring to scenes (commit
// fdee8c2) and are fixed here: a change to the generator that moves one bit of one problem of a committed
// config fails this test. To see the digests of the current code: PNPBENCH_PRINT_DIGESTS=1 test_scene.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "experiments/config.h"
#include "experiments/problem_io.h"
#include "experiments/solve.h"
#include "nets/train.h"
#include "synth/generator.h"
#include "synth/scene.h"
#include "synth/scene_family.h"
#include "tests/temp_path.h"

namespace pnpbench {
namespace {

namespace fs = std::filesystem;
using testing::file_contents;
using testing::temp_path;

uint64_t fnv1a(const std::string& bytes, uint64_t h = 0xcbf29ce484222325ULL) {
  for (unsigned char c : bytes) h = (h ^ c) * 0x100000001b3ULL;
  return h;
}

std::string hex(uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

// The problem records of `records` written as a problems file, hashed: every line but the '#' lines and the
// end record, which the file's version changed (v2, issue 28) while the problems stayed the same bytes.
uint64_t records_digest(const std::vector<ProblemRecord>& records, const std::string& path) {
  write_problems_csv(records, path);
  std::istringstream in(file_contents(path));
  std::remove(path.c_str());
  uint64_t h = 0xcbf29ce484222325ULL;
  for (std::string line; std::getline(in, line);)
    if (!line.empty() && line[0] != '#' && line.rfind("end,", 0) != 0) h = fnv1a(line + "\n", h);
  return h;
}

// The problems of `pnpbench generate --samples N CONFIG`, hashed.
uint64_t generate_digest(SweepConfig config, int64_t samples) {
  config.samples = samples;
  // Every level of a budget sweep solves level 0's problems, which a problems file cannot label by budget:
  // they are the problems of the one-level sweep at its fixed noise and outlier ratio.
  if (config.axis.variable == SweepVariable::kMaxIterations) {
    config.axis.variable = SweepVariable::kNoise;
    config.axis.values = {config.base.noise_px};
  }
  return records_digest(generate_problem_records(config), temp_path("digest.csv"));
}

// The training samples and validation problems of a training config, written as a problems file.
uint64_t training_digest(const TrainConfig& config, int64_t samples) {
  std::vector<ProblemRecord> records;
  for (int64_t g = 0; g < samples; ++g) {
    ProblemRecord r;
    r.id = static_cast<long long>(records.size());
    r.problem = training_sample(config, g);
    records.push_back(r);
  }
  for (int l = 0; l < static_cast<int>(config.val_noise_px.size()); ++l)
    for (int64_t i = 0; i < samples; ++i) {
      ProblemRecord r;
      r.id = static_cast<long long>(records.size());
      r.problem = validation_problem(config, l, i);
      records.push_back(r);
    }
  return records_digest(records, temp_path("digest_train.csv"));
}

bool is_train_config(const fs::path& path) { return path.filename().string().rfind("train_", 0) == 0; }

// Every committed TOML under experiments/, relative to the source root, sorted.
std::vector<std::string> committed_configs() {
  std::vector<std::string> out;
  const fs::path root = fs::path(PNPBENCH_SOURCE_DIR);
  for (const auto& entry : fs::recursive_directory_iterator(root / "experiments"))
    if (entry.is_regular_file() && entry.path().extension() == ".toml")
      out.push_back(fs::relative(entry.path(), root).string());
  std::sort(out.begin(), out.end());
  return out;
}

// 3 problems per level (sweeps), 3 training samples and 3 validation problems per level (trainings), and
// 200 per level of the noise sweep (every problem index below 200 of its 31 levels). The digests are of the
// problem records alone since problems files became v2 (issue 28: a new header line and an end record);
// recomputed then, after `generate` of every sweep config gave the same record lines with the v1 and the v2
// build (their writer of a problem's records did not change).
const std::map<std::string, std::string> kExpected = {
    {"experiments/beyond/noise.toml", "b2c010d438712f4f"},
    {"experiments/beyond/outliers.toml", "e3c0c44c57f647aa"},
    {"experiments/extreme/train_grouped_r90_point.toml", "8299236d2162a693"},
    {"experiments/family/noise.toml", "b2c010d438712f4f"},
    {"experiments/family/opencv_lm_noise.toml", "b2c010d438712f4f"},
    {"experiments/family/opencv_lm_outliers.toml", "e3c0c44c57f647aa"},
    {"experiments/family/opencv_vvs_noise.toml", "b2c010d438712f4f"},
    {"experiments/family/opencv_vvs_outliers.toml", "e3c0c44c57f647aa"},
    {"experiments/family/outliers.toml", "e3c0c44c57f647aa"},
    // Issue 27's test scenes, recorded when added (the paper scene's on the family sweeps' problems); each
    // NAME_hybrid_magsac (hybrid-lm on a MAGSAC++ base, alone) has the problems of NAME, which it pairs with.
    {"experiments/generic/box4_noise.toml", "356ffaaed26d9239"},
    {"experiments/generic/box4_noise_hybrid_magsac.toml", "356ffaaed26d9239"},
    {"experiments/generic/box4_outliers.toml", "0ccad26560f43fbe"},
    {"experiments/generic/box4_outliers_hybrid_magsac.toml", "0ccad26560f43fbe"},
    {"experiments/generic/ellipsoid20_noise.toml", "1a883b273bc5a404"},
    {"experiments/generic/ellipsoid20_noise_hybrid_magsac.toml", "1a883b273bc5a404"},
    {"experiments/generic/ellipsoid20_outliers.toml", "e1584f83564d8f30"},
    {"experiments/generic/ellipsoid20_outliers_hybrid_magsac.toml", "e1584f83564d8f30"},
    {"experiments/generic/paper_noise.toml", "b2c010d438712f4f"},
    {"experiments/generic/paper_noise_hybrid_magsac.toml", "b2c010d438712f4f"},
    {"experiments/generic/paper_outliers.toml", "e3c0c44c57f647aa"},
    {"experiments/generic/paper_outliers_hybrid_magsac.toml", "e3c0c44c57f647aa"},
    {"experiments/generic/planar_noise.toml", "e43a1964f1b40173"},
    {"experiments/generic/planar_noise_hybrid_magsac.toml", "e43a1964f1b40173"},
    {"experiments/generic/planar_outliers.toml", "aeca9fe55a579cd3"},
    {"experiments/generic/planar_outliers_hybrid_magsac.toml", "aeca9fe55a579cd3"},
    {"experiments/generic/reference_noise.toml", "e2866717a9be2c4a"},
    {"experiments/generic/reference_noise_hybrid_magsac.toml", "e2866717a9be2c4a"},
    {"experiments/generic/reference_outliers.toml", "ae9bd567632cb5c4"},
    {"experiments/generic/reference_outliers_hybrid_magsac.toml", "ae9bd567632cb5c4"},
    {"experiments/generic/study/train_generic_lr-early.toml", "c73ecaf9f22edc98"},
    {"experiments/generic/study/train_generic_lr-late.toml", "c73ecaf9f22edc98"},
    {"experiments/generic/study/train_generic_lr-shipped.toml", "c73ecaf9f22edc98"},
    {"experiments/noise_sweep.toml", "f2268857a2751ed1"},
    {"experiments/noise_sweep.toml@200", "5cdd0d3b8ef2084f"},
    {"experiments/noise_sweep_nets.toml", "f2268857a2751ed1"},
    {"experiments/noise_sweep_nets_bf16.toml", "f2268857a2751ed1"},
    {"experiments/noiseless.toml", "08e067715be84523"},
    {"experiments/outlier_sweep.toml", "e3c0c44c57f647aa"},
    {"experiments/overlap/seen.toml", "60b2c345bfaf88d3"},
    {"experiments/overlap/unseen.toml", "b47e23235e3f52a5"},
    {"experiments/paper/clustering_noise.toml", "f2268857a2751ed1"},
    {"experiments/paper/clustering_outliers.toml", "e3c0c44c57f647aa"},
    {"experiments/paper/pvnet_noise.toml", "687121aa77171ddf"},
    {"experiments/paper/pvnet_outliers.toml", "c9a12270f9c34b74"},
    {"experiments/paper/ransac_noise.toml", "f2268857a2751ed1"},
    {"experiments/paper/ransac_outliers.toml", "e3c0c44c57f647aa"},
    {"experiments/paper/ransac_reference_noise.toml", "d7931acea9641e2a"},
    {"experiments/paper/ransac_reference_outliers.toml", "3b9f854027b0d60b"},
    // The planar and box scenes' sweeps, new with scenes: recorded when they were added (issue 24).
    {"experiments/planar/noise.toml", "f70a637483452ac8"},
    {"experiments/planar/outliers.toml", "42e87f9c2be8e76d"},
    {"experiments/scenes/box12_hd_noise.toml", "37338e936bbc4a4b"},
    {"experiments/recipe/train_grouped_point_lr1e-3.toml", "3e655ece6d969a00"},
    {"experiments/recipe/train_grouped_point_lr1e-4.toml", "3e655ece6d969a00"},
    {"experiments/tradeoff/paper_5px_50pct.toml", "3338f605e3e2dd83"},
    {"experiments/train_generic_point.toml", "c73ecaf9f22edc98"},  // issue 27: recorded when added
    {"experiments/train_grouped_planar_point.toml", "bf7637f229188b5f"},
    {"experiments/train_grouped_point.toml", "3e655ece6d969a00"},
    {"experiments/train_grouped_reference_point.toml", "00911d7f27f81ca0"},
    {"experiments/train_grouped_vector.toml", "f47df5a2b645a628"},
    {"experiments/train_ungrouped_point.toml", "3e655ece6d969a00"},
    {"experiments/train_ungrouped_wide_point.toml", "3e655ece6d969a00"},
    {"experiments/vector_noise_sweep.toml", "687121aa77171ddf"},
    {"experiments/vector_outlier_sweep.toml", "c9a12270f9c34b74"},
};

TEST(SceneDigest, CommittedConfigsGenerateTheSameProblemsAsBeforeScenes) {
#if defined(__clang__)
  // The digests are of the problems' exact bits as GCC's build computes them (the one the committed results
  // came from). clang's build (build-sanitize/) differs in the last bits of the reference preset's problems
  // (its ZXZ Euler rotations), so the bit-for-bit check belongs to the GCC build, where scripts/test.sh runs
  // it.
  GTEST_SKIP() << "digests recorded with GCC's build; clang's floating point differs in the last bits";
#endif
  const bool print = std::getenv("PNPBENCH_PRINT_DIGESTS") != nullptr;
  std::map<std::string, std::string> got;
  for (const std::string& rel : committed_configs()) {
    const std::string path = std::string(PNPBENCH_SOURCE_DIR) + "/" + rel;
    if (is_train_config(rel)) {
      got[rel] = hex(training_digest(load_train_config(path), 3));
    } else {
      const SweepConfig c = load_sweep_config(path);
      got[rel] = hex(generate_digest(c, 3));
      if (rel == "experiments/noise_sweep.toml") got[rel + "@200"] = hex(generate_digest(c, 200));
    }
  }
  if (print)
    for (const auto& [k, v] : got) std::printf("    {\"%s\", \"%s\"},\n", k.c_str(), v.c_str());
  ASSERT_GE(got.size(), 27u);
  // Every committed config has its digest here, and none is left over from a config since removed.
  for (const auto& [k, v] : got) {
    auto it = kExpected.find(k);
    if (it == kExpected.end()) {
      ADD_FAILURE() << k << ": no expected digest (a new config? add {\"" << k << "\", \"" << v << "\"})";
      continue;
    }
    EXPECT_EQ(v, it->second) << k << ": the generated problems changed";
  }
  for (const auto& [k, v] : kExpected) EXPECT_TRUE(got.count(k)) << k << ": expected but not committed";
}

const char* kSweepHead = R"(
seed = 5
samples = 3
solvers = ["epnp-all"]
)";
const char* kSweepTail = R"(
[sweep]
variable = "noise_px"
values = [0.0, 2.0]
outlier_ratio = 0.1
)";

SweepConfig parse(const std::string& scene_toml) {
  return parse_sweep_config(std::string(kSweepHead) + scene_toml + kSweepTail, "t.toml");
}

std::string parse_error(const std::string& scene_toml) {
  try {
    parse(scene_toml);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(Scene, PresetsAreScenes) {
  const Scene paper = named_scene("paper"), reference = named_scene("reference");
  EXPECT_EQ(paper.diameter(), 2.0);
  EXPECT_EQ(reference.diameter(), std::sqrt(3.0));  // the cube's space diagonal, bit for bit
  EXPECT_EQ(paper.keypoints, preset_keypoints(Preset::kPaper));
  EXPECT_EQ(reference.keypoints.size(), 8u);
  EXPECT_EQ(reference.keypoints[7], Eigen::Vector3d(0.5, 0.5, 0.5));
  EXPECT_EQ(paper.canonical(), "paper");
  EXPECT_EQ(named_scene("planar").keypoints.size(), 4u);
  EXPECT_EQ(named_scene("planar").diameter(), 2 * std::sqrt(2.0));
  // The shorthand and the scene it names.
  EXPECT_EQ(parse("preset = \"reference\"\n").base.scene, reference);
  EXPECT_EQ(parse("").base.scene, paper);
  EXPECT_EQ(parse("[scene]\nname = \"paper\"\n").base.scene, paper);
  Scene changed = paper;
  changed.grid_stride = 4;
  EXPECT_NE(changed.canonical(), "paper");
}

TEST(Scene, ABoxWithFarthestPointKeypointsOnAWideCamera) {
  const SweepConfig c = parse(R"(
[scene]
name = "box12"
[scene.object]
shape = "box"
half_extents = [1.5, 0.5, 0.25]
[scene.keypoints]
law = "farthest_point"
count = 12
[scene.camera]
fx = 1400
fy = 1400
cx = 960
cy = 540
width = 1920
height = 1080
[scene.pose]
translation_min = [-1, -1, 6]
translation_max = [1, 1, 12]
)");
  const Scene& s = c.base.scene;
  EXPECT_EQ(s.name, "box12");
  EXPECT_EQ(s.object.shape, ObjectShape::kBox);
  EXPECT_EQ(s.keypoints.size(), 12u);
  EXPECT_DOUBLE_EQ(s.diameter(), 2 * std::sqrt(1.5 * 1.5 + 0.25 + 0.0625));
  EXPECT_EQ(s.camera.width, 1920);
  EXPECT_EQ(s.cells, CellLaw::kMask);  // the paper's, where the table says nothing
  const ProblemRecord r = generate_problem_record(c, 1, 2);
  EXPECT_EQ(r.preset, "box12");
  EXPECT_EQ(r.problem.num_keypoints(), 12);
  EXPECT_EQ(r.problem.camera.width, 1920);
  EXPECT_EQ(r.problem.diameter, s.diameter());
  EXPECT_EQ(r.problem.validate(), "");
  // The scene is part of what a part file's fingerprint compares.
  EXPECT_NE(c.fingerprint(), parse("").fingerprint());
  // ... and written out, it reads back as the same scene.
  EXPECT_EQ(parse(s.to_toml()).base.scene, s);
}

TEST(Scene, EveryBadValueIsNamed) {
  const struct {
    const char *toml, *expected;
  } cases[] = {
      {"[scene]\nfov = 3\n", "unknown key 'scene.fov'"},
      {"[scene.camera]\nfov = 3\n", "unknown key 'scene.camera.fov'"},
      {"[scene.camera]\nfx = -1\n", "scene.camera.fx' must be > 0"},
      {"[scene.camera]\nwidth = 0\n", "key 'scene.camera.width' 0 is out of range"},
      {"[scene.object]\nshape = \"cone\"\n", "key 'scene.object.shape': unknown object shape 'cone'"},
      {"[scene.object]\nshape = \"box\"\n", "missing key 'scene.object.half_extents'"},
      {"[scene.object]\nshape = \"box\"\nhalf_extents = [1, 0, 1]\n",
       "scene.object.half_extents must be three"},
      {"[scene.object]\nshape = \"sphere\"\nhalf_width = 1\n",
       "key 'scene.object.half_width' is not a sphere's"},
      {"[scene.object]\nshape = \"plane\"\nhalf_width = 1\nhalf_height = 1\n[scene.keypoints]\nlaw = "
       "\"box_corners\"\n",
       "'box_corners' needs a solid object"},
      {"[scene.keypoints]\nlaw = \"farthest_point\"\ncount = 3\n",
       "key 'scene.keypoints.count' 3 is out of range"},
      {"[scene.keypoints]\nlaw = \"list\"\npoints = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]\n",
       "key 'scene.keypoints.points' holds 3 points"},
      {"[scene.keypoints]\ncount = 5\n",
       "'scene.keypoints.count' belongs to scene.keypoints.law 'farthest_point'"},
      {"[scene.pose]\ntranslation_min = [0, 0, 0.5]\n", "scene.pose.translation_min z (0.5) must exceed"},
      {"[scene.pose]\ntranslation_min = [3, 0, 4]\n", "must not exceed translation_max (axis x"},
      {"[scene.pose]\nrotation = \"front_facing\"\nmax_tilt_deg = 95\n", "scene.pose.max_tilt_deg must be"},
      {"[scene.pose]\nmax_tilt_deg = 30\n", "belongs to scene.pose.rotation 'front_facing'"},
      {"[scene.cells]\nlaw = \"uniform\"\nstride = 4\n", "belongs to scene.cells.law 'mask'"},
      {"[scene.cells]\nstride = 700\n", "scene.cells.stride must be an integer from 1 to"},
      {"[scene.outliers]\nlaw = \"gauss\"\n", "unknown outlier law 'gauss'"},
      {"[scene]\nname = \"reference\"\n", "scene.name 'reference' is the name of a preset"},
      {"[scene]\nname = \"a,b\"\n", "scene.name 'a,b' must be 1 to 64"},
      {"[scene]\npreset = \"cube\"\n", "key 'scene.preset': unknown scene 'cube'"},
      {"preset = \"planar\"\n[scene]\n", "either as 'preset' or as a [scene] table"},
      {"preset = \"cube\"\n", "unknown scene 'cube' (expected 'paper', 'reference', 'planar')"},
      // Issue 38: scenes that no PnP solves, refused when read, not problem by problem.
      {"[scene.keypoints]\nlaw = \"list\"\npoints = [[0, 0, 0], [1, 1, 1], [2, 2, 2], [-1, -1, -1.0]]\n",
       "scene.keypoints: the keypoints lie on one line (within 1e-9 of their span)"},
      {"[scene.keypoints]\nlaw = \"list\"\npoints = [[0, 0, 0], [1e-15, 0, 0], [0, 1, 0], [0, 0, 1.0]]\n",
       "scene.keypoints: keypoints 0 and 1 are 1e-15 apart, within 1e-9 of the keypoints' span 1.41421: one "
       "point twice"},
      {"[scene.keypoints]\nlaw = \"list\"\npoints = [[0, 0, 0], [1e-300, 0, 0], [0, 1e-300, 0], [0, 0, "
       "1e-300]]\n",
       "scene.keypoints: the keypoints span 1.41421e-300, less than 1e-6 (object units)"},
      {"[scene.camera]\nfx = 1e308\n", "scene.camera.fx 1e+308 must be a number from 1 to 1e7 (pixels)"},
      {"[scene.camera]\nfy = 0.5\n", "scene.camera.fy 0.5 must be a number from 1 to 1e7 (pixels)"},
      {"[scene.camera]\nwidth = 1\nheight = 1\n",
       "scene.camera.width and height must be integers from 8 to 100000 (pixels), got 1 x 1"},
      {"[scene.camera]\nwidth = 100000\nheight = 100000\n",
       "scene.camera.width x height (100000 x 100000) at scene.cells.stride 8 makes a grid of 156250000 "
       "cells, "
       "more than the 4000000 a silhouette mask may hold"},
  };
  for (const auto& c : cases) {
    const std::string e = parse_error(c.toml);
    EXPECT_NE(e.find(c.expected), std::string::npos) << c.toml << "\n gave: " << e;
  }
}
// Issue 38: an object never in view scanned the whole grid at every one of its 10^4 pose draws (10^10 cells
// on a large image: a hang). The scan covers the object's image only, so the redraw limit comes at once.
TEST(Scene, AnObjectNeverInViewFailsAtOnceWhateverTheImage) {
  for (const char* shape : {"[scene.object]\nshape = \"sphere\"\nradius = 1\n",
                            "[scene.object]\nshape = \"box\"\nhalf_extents = [1, 1, 1]\n"}) {
    const SweepConfig c = parse(std::string(shape) +
                                "[scene.camera]\nwidth = 16000\nheight = 16000\ncx = 8000\ncy = 8000\n"
                                "[scene.pose]\ntranslation_min = [1000, 1000, 5]\ntranslation_max = [1000, "
                                "1000, 6]\n");
    const auto start = std::chrono::steady_clock::now();
    try {
      generate_problem(c.level(0), c.seed, 0, 0);
      ADD_FAILURE() << "a problem of an object never in view";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("mask cells after 10000 draws: the object is out of view"),
                std::string::npos)
          << e.what();
    }
    EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 5.0) << shape;
  }
}

// Issue 27: the family a generic network trains on draws complete, valid scenes: every shape, camera, cell
// and outlier law of its lists, the keypoints' diameter in the scale range, the translation box in units of
// it, planes front-facing; a pure function of the seed.
TEST(SceneFamily, DrawsValidScenesOfEveryShapeAndLaw) {
  const SceneFamily f;
  ASSERT_EQ(f.check(), "");
  std::set<std::string> shapes, cells, outliers;
  std::set<int> widths, counts;
  int corners = 0;
  for (uint64_t seed = 0; seed < 400; ++seed) {
    const int n = f.draw_count(seed);
    counts.insert(n);
    const Scene s = f.draw(seed, n);
    ASSERT_EQ(s.check(), "") << seed;
    ASSERT_EQ(static_cast<int>(s.keypoints.size()), n);
    const double scale = max_pairwise_distance(s.keypoints);
    EXPECT_GE(scale, f.scale_min * (1 - 1e-12));
    EXPECT_LE(scale, f.scale_max * (1 + 1e-12));
    EXPECT_NEAR(s.t_min.z(), f.distance_min * scale, 1e-9 * scale);
    EXPECT_NEAR(s.t_max.x(), f.lateral * scale, 1e-9 * scale);
    EXPECT_EQ(s.rotation,
              s.object.shape == ObjectShape::kPlane ? RotationLaw::kFrontFacing : RotationLaw::kUniform);
    EXPECT_DOUBLE_EQ(s.camera.cx, s.camera.width / 2.0);
    EXPECT_GE(s.camera.fx, f.focal_min * s.camera.width);
    EXPECT_LE(s.camera.fx, f.focal_max * s.camera.width);
    shapes.insert(to_string(s.object.shape));
    cells.insert(to_string(s.cells));
    outliers.insert(to_string(s.outliers));
    widths.insert(s.camera.width);
    // Box corners: n = 8 and every keypoint at a corner of the object's half-extents.
    const Eigen::Vector3d& h = s.object.half_extents;
    bool at_corners = n == 8 && s.object.shape != ObjectShape::kPlane;
    for (const auto& k : s.keypoints) at_corners = at_corners && k.cwiseAbs().isApprox(h, 1e-12);
    corners += at_corners;
    EXPECT_EQ(f.draw(seed, n).to_toml(), s.to_toml());
  }
  EXPECT_EQ(shapes, (std::set<std::string>{"box", "ellipsoid", "plane"}));
  EXPECT_EQ(cells, (std::set<std::string>{"mask", "uniform"}));
  EXPECT_EQ(outliers, (std::set<std::string>{"paper", "reference"}));
  EXPECT_EQ(widths, (std::set<int>{640, 1280, 1920}));
  EXPECT_EQ(*counts.begin(), 4);
  EXPECT_EQ(*counts.rbegin(), 20);
  EXPECT_GT(corners, 0);
  EXPECT_NE(f.draw(1, 8).to_toml(), f.draw(2, 8).to_toml());
  EXPECT_THROW(f.draw(1, 21), std::invalid_argument);
  EXPECT_THROW(f.draw(1, 3), std::invalid_argument);
}

}  // namespace
}  // namespace pnpbench
