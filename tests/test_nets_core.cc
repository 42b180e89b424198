// The torch-free part of nets/ (built and run in every configuration, also under the sanitizers): the
// inference kernels, the training config, the checkpoint reader and the pose decoding.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "nets/local_mlp.h"
#include "nets/net_format.h"
#include "nets/train.h"
#include "nets/train_checkpoint.h"
#include "nets/train_kernels.h"
#include "synth/generator.h"
#include "tests/expect_error.h"
#include "tests/temp_path.h"

namespace pnpbench {
namespace {

using testing::expect_error;

// The inference MLP kernels against a float64 evaluation of the same weights, and the AVX-512 kernels
// against the portable ones, on random weights of the network's shapes (grouped 4 -> 128 -> 128 -> 128,
// wide 7 -> 128 -> 128 -> 1024), groups of 200 rows (not a multiple of the 6-row tile).
TEST(LocalMlp, MatchesAFloat64EvaluationAndThePortableKernels) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-0.3f, 0.3f);
  const auto random = [&](size_t n) {
    std::vector<float> v(n);
    for (float& x : v) x = u(rng);
    return v;
  };
  for (const auto& [in, pooled] : {std::pair<int, int>{4, 128}, std::pair<int, int>{7, 1024}}) {
    const int width = 128, groups = 3, m = 200;
    const auto w1 = random(in * width), b1 = random(width), w2 = random(width * width), b2 = random(width),
               w3 = random(width * pooled), b3 = random(pooled), x = random(groups * m * in);
    // The float64 reference.
    std::vector<double> ref(groups * pooled, -1e300);
    for (int g = 0; g < groups; ++g)
      for (int r = 0; r < m; ++r) {
        const float* xr = x.data() + (g * m + r) * in;
        std::vector<double> h1(width), h2(width);
        for (int c = 0; c < width; ++c) {
          double s = b1[c];
          for (int k = 0; k < in; ++k) s += double{xr[k]} * w1[k * width + c];
          h1[c] = s > 0 ? s : 0.1 * s;
        }
        for (int c = 0; c < width; ++c) {
          double s = b2[c];
          for (int k = 0; k < width; ++k) s += h1[k] * w2[k * width + c];
          h2[c] = s > 0 ? s : 0.1 * s;
        }
        for (int c = 0; c < pooled; ++c) {
          double s = b3[c];
          for (int k = 0; k < width; ++k) s += h2[k] * w3[k * pooled + c];
          ref[g * pooled + c] = std::max(ref[g * pooled + c], s);
        }
      }
    for (const Precision precision : {Precision::kFp32, Precision::kBf16}) {
      const bool bf16 = precision == Precision::kBf16;
      LocalMlp mlp(precision, in, width, pooled, w1.data(), b1.data(), w2.data(), b2.data(), w3.data(),
                   b3.data(), 0.1f);
      std::vector<float> fast(groups * pooled), portable(groups * pooled);
      mlp.pool(x.data(), groups, m, fast.data());
      mlp.set_portable(true);
      mlp.pool(x.data(), groups, m, portable.data());
      double worst_ref = 0, worst_kernels = 0, scale = 0;
      for (int i = 0; i < groups * pooled; ++i) {
        scale = std::max(scale, std::fabs(ref[i]));
        worst_ref = std::max(worst_ref, std::fabs(fast[i] - ref[i]));
        worst_kernels = std::max(worst_kernels, double{std::fabs(fast[i] - portable[i])});
      }
      // Measured, outputs of magnitude ~2: bf16 5e-3 from float64 (it keeps 8 bits) and 3e-5 (4 inputs) or
      // 6e-4 (1024 wide) between its kernels, which sum in different orders; fp32 ~1e-6, kernels identical.
      EXPECT_LT(worst_ref, (bf16 ? 0.01 : 1e-5) * scale) << in << (bf16 ? " bf16" : " fp32");
      if (LocalMlp::native(precision) && bf16) {
        EXPECT_LT(worst_kernels, 2e-3 * scale) << in;
      } else if (LocalMlp::native(precision)) {
        EXPECT_EQ(worst_kernels, 0.0) << in;
      }
      if (bf16) {
        EXPECT_GT(worst_ref, 1e-4 * scale);  // the rounding is really there: not the fp32 path
      }
    }
  }
  EXPECT_EQ(to_bf16(1.0f), 0x3f80);
  EXPECT_EQ(from_bf16(to_bf16(1.00390625f)), 1.0f);  // halfway, rounds to even
  EXPECT_EQ(from_bf16(to_bf16(1.01171875f)), 1.015625f);
  EXPECT_TRUE(std::isnan(from_bf16(to_bf16(std::nanf("")))));
}

TEST(TrainConfig, ParsesAndRejectsBadFiles) {
  const std::string base =
      "name = \"x\"\narch = \"grouped\"\ncorr_type = \"point\"\nseed = 1\nsamples = 64\nout = \"a.pnw\"\n"
      "log = \"a.csv\"\n";
  const TrainConfig c = parse_train_config(base, "t.toml");
  EXPECT_EQ(c.batch_size, 32);
  EXPECT_EQ(c.checkpoint, "a.pnw.ckpt");
  EXPECT_EQ(parse_train_config(c.to_toml(), "round trip").to_toml(), c.to_toml());
  expect_error([&] { parse_train_config(base + "lr_typo = 1\n", "t.toml"); },
               "t.toml: unknown key 'lr_typo'");
  expect_error([&] { parse_train_config("arch = \"grouped\"\n", "t.toml"); }, "missing key");
  expect_error([&] { parse_train_config(base + "lr = \"fast\"\n", "t.toml"); }, "'lr' must be a number");
  expect_error([&] { parse_train_config(base + "lr_milestones = [0.9, 0.5]\n", "t.toml"); }, "increasing");
  expect_error([&] { parse_train_config(base + "noise_max_px = -1\n", "t.toml"); }, "noise_max_px");
  expect_error([&] { parse_train_config(base + "name = [\n", "t.toml"); }, "line");
  std::string deep = base;
  deep.replace(deep.find("grouped"), 7, "deep");
  expect_error([&] { parse_train_config(deep, "t.toml"); }, "unknown network");
}

// Issue 12: numbers out of range are errors naming the key, the line and the allowed range (never a wrap to
// another value), sizes beyond sense are refused before anything is written, and the three output files must
// differ.
TEST(TrainConfig, OutOfRangeValuesAreErrorsNamingKeyLineAndRange) {
  const std::string base =
      "name = \"x\"\narch = \"grouped\"\ncorr_type = \"point\"\nseed = 1\nsamples = 64\nout = \"a.pnw\"\n"
      "log = \"a.csv\"\n";
  // 4294967328 = 2^32 + 32 once trained with batch 32, 4294967297 = 2^32 + 1 with one thread.
  expect_error([&] { parse_train_config(base + "batch_size = 4294967328\n", "t.toml"); },
               "t.toml: line 8: key 'batch_size' 4294967328 is out of range (allowed: 1 to 4096)");
  expect_error([&] { parse_train_config(base + "threads = 4294967297\n", "t.toml"); },
               "t.toml: line 8: key 'threads' 4294967297 is out of range (allowed: 1 to 256)");
  expect_error([&] { parse_train_config(base + "cluster_size = 100000\n", "t.toml"); },
               "key 'cluster_size' 100000 is out of range (allowed: 1 to 4800)");
  std::string huge = base;
  huge.replace(huge.find("samples = 64"), 12, "samples = 9223372036854775807");
  expect_error(
      [&] { parse_train_config(huge, "t.toml"); },
      "key 'samples' 9223372036854775807 is out of range (allowed: 1 to 10000000000): more would take "
      "months of training");
  expect_error(
      [&] { parse_train_config(base + "batch_size = 4096\ncluster_size = 4800\n", "t.toml"); },
      "batch_size x cluster_size too large: two batches of input would take 4800 MiB (at most 4096)");
  expect_error([&] { parse_train_config(base + "val_noise_px = [5, -5]\n", "t.toml"); },
               "t.toml: val_noise_px must hold finite numbers >= 0");
  expect_error([&] { parse_train_config(base + "lr = inf\n", "t.toml"); }, "lr must be a finite number > 0");
  expect_error([&] { parse_train_config(base + "checkpoint = \"a.csv\"\n", "t.toml"); },
               "out, log and checkpoint must be three different files");
  std::string same = base;
  same.replace(same.find("log = \"a.csv\""), 13, "log = \"./a.pnw\"");
  expect_error([&] { parse_train_config(same, "t.toml"); }, "three different files");
  // The largest sensible values are accepted.
  const TrainConfig c = parse_train_config(base + "batch_size = 4096\nthreads = 256\n", "t.toml");
  EXPECT_EQ(c.batch_size, 4096);
  EXPECT_EQ(c.threads, 256);
}

// Found by fuzz_train_toml: a name or path holding a quote, a backslash or a control character wrote a
// to_toml() record (kept in weight files and checkpoints) that did not parse, so the run could not resume.
TEST(TrainConfig, TheRecordOfAnyNameAndPathReadsBack) {
  TrainConfig c;
  c.samples = 64;
  c.name = "a \"quoted\" \\ name\twith\ttabs\nand a line\x7f";
  c.out = "dir with \"quote\"/a.pnw";
  c.log = "C:\\logs\\a.csv";
  c.checkpoint = "a.ckpt";
  const TrainConfig back = parse_train_config(c.to_toml(), "record");
  EXPECT_EQ(back.name, c.name);
  EXPECT_EQ(back.out, c.out);
  EXPECT_EQ(back.log, c.log);
  EXPECT_EQ(back.to_toml(), c.to_toml());
  // Plain names are written as before, so that the records of existing files still compare equal.
  c.name = "net-grouped-point";
  EXPECT_NE(c.to_toml().find("name = \"net-grouped-point\"\n"), std::string::npos);
}

// Issue 28: a config within every single limit could need about 123 GB for its validation sets and ran until
// it was out of memory: the run's total (two batches and the validation sets) is refused up front, naming it.
TEST(TrainConfig, TheRunsTotalMemoryIsBoundedBeforeItStarts) {
  const std::string base =
      "name = \"x\"\narch = \"grouped\"\ncorr_type = \"point\"\nseed = 1\nsamples = 64\nout = \"a.pnw\"\n"
      "log = \"a.csv\"\n";
  EXPECT_NO_THROW(parse_train_config(base + "val_samples = 10000\n", "t.toml"));
  expect_error([&] { parse_train_config(base + "val_samples = 100000\ncluster_size = 4800\n", "t.toml"); },
               "the run would hold about");
  expect_error([&] { parse_train_config(base + "val_samples = 100000\ncluster_size = 4800\n", "t.toml"); },
               "validation sets 241699 MiB: 2 levels x val_samples 100000 x 8 keypoints x cluster_size 4800 "
               "correspondences); at most 8192 MiB");
  std::string levels = "val_noise_px = [";
  for (int i = 0; i < 65; ++i) levels += (i ? ", " : "") + std::to_string(i) + ".0";
  expect_error([&] { parse_train_config(base + levels + "]\n", "t.toml"); },
               "val_noise_px holds 65 levels (at most 64)");
}

// A resumed run compares the checkpoint's recorded to_toml() with its config's, and the shipped trainings
// run for days from checkpoints written by earlier builds: every shipped training config must give exactly
// the record it gave before scenes came to training configs (tests/data/train_records/, written by that
// build; PNPBENCH_WRITE_TRAIN_RECORDS=1 rewrites them from this one, for a deliberate change only).
TEST(TrainConfig, ShippedConfigsGiveTheirRecordedToToml) {
  namespace fs = std::filesystem;
  const fs::path root = PNPBENCH_SOURCE_DIR, records = root / "tests/data/train_records";
  const bool write = std::getenv("PNPBENCH_WRITE_TRAIN_RECORDS") != nullptr;
  int checked = 0;
  for (const auto& entry : fs::recursive_directory_iterator(root / "experiments")) {
    const std::string file = entry.path().filename().string();
    if (!entry.is_regular_file() || file.rfind("train_", 0) != 0 || entry.path().extension() != ".toml")
      continue;
    std::string stem = fs::relative(entry.path(), root / "experiments").string();
    std::replace(stem.begin(), stem.end(), '/', '_');
    const fs::path record = records / stem;
    const std::string got = load_train_config(entry.path().string()).to_toml();
    if (write) {
      fs::create_directories(records);
      std::ofstream(record, std::ios::binary) << got;
    }
    EXPECT_EQ(got, testing::file_contents(record.string())) << entry.path() << " against " << record;
    ++checked;
  }
  EXPECT_GE(checked, 8);  // the six of experiments/ and the two of experiments/recipe/
}

// Issue 24: `pnpbench train` trains on any scene its config gives, by `preset` or a [scene] table, read by
// the sweep configs' reader; the record names a named scene as before and writes any other as its table.
TEST(TrainConfig, TrainsOnTheSceneOfItsConfig) {
  const std::string base =
      "name = \"x\"\narch = \"grouped\"\ncorr_type = \"point\"\nseed = 1\nsamples = 64\nout = \"a.pnw\"\n"
      "log = \"a.csv\"\ncluster_size = 20\n";
  const TrainConfig planar = parse_train_config(base + "preset = \"planar\"\n", "t.toml");
  EXPECT_EQ(planar.scene, named_scene("planar"));
  EXPECT_NE(planar.to_toml().find("\npreset = \"planar\"\n"), std::string::npos) << planar.to_toml();
  EXPECT_EQ(planar.to_toml().find("[scene]"), std::string::npos);
  EXPECT_EQ(training_sample(planar, 0).num_keypoints(), 4);
  EXPECT_EQ(training_sample(planar, 0).scene, "planar");
  EXPECT_EQ(validation_problem(planar, 1, 2).keypoints_obj, named_scene("planar").keypoints);

  const std::string table =
      "[scene]\nname = \"box12\"\n[scene.object]\nshape = \"box\"\nhalf_extents = [1.0, 0.5, 0.25]\n"
      "[scene.keypoints]\nlaw = \"farthest_point\"\ncount = 12\n[scene.camera]\nwidth = 1920\n"
      "height = 1080\ncx = 960.0\ncy = 540.0\n";
  const TrainConfig box = parse_train_config(base + table, "t.toml");
  EXPECT_EQ(box.scene.name, "box12");
  EXPECT_EQ(box.scene.keypoints.size(), 12u);
  EXPECT_EQ(box.scene.camera.width, 1920);
  EXPECT_EQ(box.to_toml().find("preset ="), std::string::npos);
  EXPECT_NE(box.to_toml().find(box.scene.to_toml()), std::string::npos);
  // The record reads back as the same config (a checkpoint of this run resumes).
  const TrainConfig back = parse_train_config(box.to_toml(), "record");
  EXPECT_EQ(back.scene, box.scene);
  EXPECT_EQ(back.to_toml(), box.to_toml());
  const Problem p = training_sample(box, 3);
  EXPECT_EQ(p.scene, "box12");
  EXPECT_EQ(p.keypoints_obj, box.scene.keypoints);
  EXPECT_EQ(p.camera.width, 1920);

  expect_error([&] { parse_train_config(base + "preset = \"planar\"\n" + table, "t.toml"); }, "t.toml:");
  expect_error([&] { parse_train_config(base + "preset = \"cube\"\n", "t.toml"); }, "unknown scene 'cube'");
  expect_error([&] { parse_train_config(base + "[scene.camera]\nfx = -1.0\n", "t.toml"); },
               "scene.camera.fx");
}

// Issue 27: a generic network's config may give a [family] of scenes instead of one scene: every sample
// draws a scene of its own (one keypoint count per batch), every validation problem one of the validation
// stream, the same at every level; the record reads back, and what cannot work is refused naming the key.
TEST(TrainConfig, TrainsAGenericNetworkOnAFamilyOfScenes) {
  const std::string base =
      "name = \"x\"\narch = \"generic\"\ncorr_type = \"point\"\nseed = 1\nsamples = 640\nout = \"a.pnw\"\n"
      "log = \"a.csv\"\ncluster_size = 20\nbatch_size = 8\nval_noise_px = [5.0, 15.0]\n";
  const std::string family = "[family]\ncount_min = 4\ncount_max = 9\nimages = [[640, 480], [320, 240]]\n";
  const TrainConfig c = parse_train_config(base + family, "t.toml");
  ASSERT_TRUE(c.family.has_value());
  EXPECT_EQ(c.family->count_max, 9);
  EXPECT_EQ(c.family->images.size(), 2u);
  EXPECT_EQ(c.to_toml().find("preset ="), std::string::npos) << c.to_toml();
  EXPECT_NE(c.to_toml().find(c.family->to_toml()), std::string::npos);
  const TrainConfig back = parse_train_config(c.to_toml(), "record");
  EXPECT_EQ(back.to_toml(), c.to_toml());
  EXPECT_TRUE(*back.family == *c.family);

  // One count per batch, several over the run; every sample of a batch has it.
  std::set<int> counts;
  for (int64_t step = 0; step < 12; ++step) {
    const int n = batch_keypoints(c, step);
    counts.insert(n);
    for (int64_t i = 0; i < c.batch_size; i += 7)
      EXPECT_EQ(training_sample(c, step * c.batch_size + i).num_keypoints(), n) << step << " " << i;
  }
  EXPECT_GE(counts.size(), 3u);
  EXPECT_GE(*counts.begin(), 4);
  EXPECT_LE(*counts.rbegin(), 9);
  // Each sample its own scene, a pure function of (seed, g).
  const Problem a = training_sample(c, 5), b = training_sample(c, 6);
  EXPECT_EQ(a.scene, "family");
  EXPECT_NE(a.keypoints_obj, b.keypoints_obj);
  EXPECT_EQ(training_sample(c, 5).corrs.size(), a.corrs.size());
  EXPECT_EQ(training_sample(c, 5).keypoints_obj, a.keypoints_obj);
  EXPECT_EQ(training_sample(c, 5).cam_from_obj.t, a.cam_from_obj.t);
  // Validation: a scene per problem, the same at both levels, none of the training stream's.
  const Problem v0 = validation_problem(c, 0, 3), v1 = validation_problem(c, 1, 3);
  EXPECT_EQ(v0.keypoints_obj, v1.keypoints_obj);
  EXPECT_EQ(v0.camera.fx, v1.camera.fx);
  EXPECT_NE(v0.keypoints_obj, validation_problem(c, 0, 4).keypoints_obj);
  for (int64_t g = 0; g < 64; ++g) EXPECT_NE(training_sample(c, g).keypoints_obj, v0.keypoints_obj) << g;

  expect_error([&] { parse_train_config(base + "preset = \"paper\"\n" + family, "t.toml"); },
               "t.toml: a [family] of scenes replaces 'preset' and [scene]");
  std::string grouped = base;
  grouped.replace(grouped.find("generic"), 7, "grouped");
  expect_error([&] { parse_train_config(grouped + family, "t.toml"); },
               "a [family] of scenes trains a generic network only");
  expect_error([&] { parse_train_config(base + "[family]\ncount_max = 21\n", "t.toml"); },
               "a generic network takes 4 to 20 keypoints, the family has 4 to 21");
  expect_error([&] { parse_train_config(base + "[family]\ncount_typo = 3\n", "t.toml"); },
               "unknown key 'family.count_typo'");
  expect_error([&] { parse_train_config(base + "[family]\nshapes = [\"sphere\"]\n", "t.toml"); },
               "family.shapes: 'sphere' is not drawn");
  expect_error([&] { parse_train_config(base + "[family]\nshapes = [\"cone\"]\n", "t.toml"); },
               "key 'family.shapes': unknown object shape 'cone'");
  expect_error([&] { parse_train_config(base + "[family]\nkeypoint_laws = [\"box_corners\"]\n", "t.toml"); },
               "family.keypoint_laws must hold 'farthest_point'");
  expect_error([&] { parse_train_config(base + "[family]\ndistance_min = 0.5\n", "t.toml"); },
               "family.distance_min and distance_max");
  expect_error([&] { parse_train_config(base + "[family]\nimages = [[640, 480.5]]\n", "t.toml"); },
               "family.images");
  expect_error([&] { parse_train_config(base + "[family]\nimages = [[32, 24]]\nstride = 8\n", "t.toml"); },
               "cluster_size (m = 20) exceeds the cells of the 32 x 24 image of family.images");
}

// A weight file records its network's scene as a [scene] table (and a named scene's name as `preset`, all
// that files of before scenes hold); both read back as the scene.
TEST(NetFormat, WeightFileEntriesRecordTheScene) {
  for (const std::string& name : scene_names()) {
    std::map<std::string, std::string> meta;
    put_scene_entries(named_scene(name), &meta);
    EXPECT_EQ(meta.at("preset"), name);
    EXPECT_EQ(meta.at("scene"), named_scene(name).to_toml());
    EXPECT_EQ(scene_of_entries(meta), named_scene(name));
    meta.erase("scene");
    EXPECT_EQ(scene_of_entries(meta), named_scene(name));
  }
  Scene box = named_scene("paper");
  box.name = "box12";
  box.object.shape = ObjectShape::kBox;
  box.object.half_extents = {1.0, 0.5, 0.25};
  box.keypoint_spec.law = KeypointLaw::kFarthestPoint;
  box.keypoint_spec.count = 12;
  box.keypoints = scene_keypoints(box.object, box.keypoint_spec);
  std::map<std::string, std::string> meta = {{"preset", "paper"}};
  put_scene_entries(box, &meta);
  EXPECT_EQ(meta.count("preset"), 0u);  // an older build must not read it as the paper scene
  const Scene back = scene_of_entries(meta);
  EXPECT_EQ(back, box);
  EXPECT_EQ(back.name, "box12");
  expect_error([&] { scene_of_entries({}); }, "no 'scene' nor 'preset' entry");
  expect_error([&] { scene_of_entries({{"preset", "cube"}}); }, "unknown scene 'cube'");
  expect_error([&] { scene_of_entries({{"scene", "[scene]\nname = 3\n"}}); }, "the 'scene' entry");
}

// A network serves the problems of its scene only: a problem of another scene is refused naming both, one
// of no named scene is judged by its camera and keypoints.
TEST(NetFormat, TheContractRefusesAnotherSceneNamingBoth) {
  const NetContract paper{NetArch::kGrouped, CorrType::kPoint, named_scene("paper")};
  GeneratorOptions opts;
  opts.cluster_size = 10;
  Problem p = generate_problem(opts, 1, 0, 0);
  EXPECT_EQ(paper.check(p), "");
  opts.scene = named_scene("planar");
  Problem planar = generate_problem(opts, 1, 0, 0);
  EXPECT_EQ(paper.check(planar),
            "the network was trained on scene 'paper', the problem is of scene 'planar'");
  planar.scene.clear();
  EXPECT_EQ(
      paper.check(planar),
      "the network was trained on scene 'paper': the network needs 8 keypoint clusters, the problem (of no "
      "named scene) has 4");
  // Same name, another camera: refused, the camera named.
  p.camera.width = 1920;
  EXPECT_NE(paper.check(p).find("the network was trained on scene 'paper' and its camera (640 x 480, fx 800, "
                                "fy 800, cx 320, cy 240); the problem of scene 'paper' has another camera"),
            std::string::npos)
      << paper.check(p);
  const NetContract flat{NetArch::kGrouped, CorrType::kPoint, named_scene("planar")};
  planar.scene = "planar";
  EXPECT_EQ(flat.check(planar), "");
}

// Issue 38: a vector cluster whose directions are all (0, 0), or all parallel, was "solved" with success:
// its lines meet nowhere, so it is no evidence of a point, for the grouped and the generic contract alike.
TEST(NetFormat, AVectorClusterOfNoCrossingDirectionsCarriesNoEvidence) {
  GeneratorOptions opts;
  opts.cluster_size = 10;
  opts.corr_type = CorrType::kVector;
  const Problem p = generate_problem(opts, 1, 0, 0);
  for (const NetContract& contract :
       {make_contract(NetArch::kGrouped, CorrType::kVector, named_scene("paper")),
        make_contract(NetArch::kGeneric, CorrType::kVector, named_scene("paper"))}) {
    EXPECT_EQ(contract.check(p), "");
    Problem zero = p, parallel = p, one_crossing = p;
    for (int i = p.cluster_begin[2]; i < p.cluster_begin[3]; ++i) {
      zero.corrs[i].dx = zero.corrs[i].dy = 0;
      parallel.corrs[i].dx = 1;
      parallel.corrs[i].dy = 0;
      one_crossing.corrs[i] = parallel.corrs[i];
    }
    // Parallel within 1e-7 rad is parallel still; one direction at a right angle is a point.
    parallel.corrs[p.cluster_begin[2] + 3].dy = 1e-7;
    one_crossing.corrs[p.cluster_begin[2] + 5].dx = 0;
    one_crossing.corrs[p.cluster_begin[2] + 5].dy = 1;
    EXPECT_EQ(contract.check(zero),
              "cluster 2 carries no evidence of a point: every direction of its candidates is (0, 0)");
    EXPECT_EQ(
        contract.check(parallel),
        "cluster 2 carries no evidence of a point: the directions of its candidates are all parallel, and "
        "parallel lines do not meet");
    EXPECT_EQ(contract.check(one_crossing), "");
  }
}

TEST(TrainConfig, MultiStepSchedule) {
  TrainConfig c;
  c.samples = 3200;  // 100 steps of 32
  c.lr = 1e-3;
  c.lr_milestones = {0.5, 0.8, 0.9};
  EXPECT_DOUBLE_EQ(c.lr_at(0), 1e-3);
  EXPECT_DOUBLE_EQ(c.lr_at(49), 1e-3);
  EXPECT_DOUBLE_EQ(c.lr_at(50), 1e-4);
  EXPECT_DOUBLE_EQ(c.lr_at(80), 1e-5);
  EXPECT_NEAR(c.lr_at(99), 1e-6, 1e-18);
}

// Issue 38: a weights file of 2 GB of zeros was read whole before "bad magic". The magic is read first, and a
// file of the right magic but longer than any network is refused by its size, before it is read (both files
// sparse: they take no disk).
TEST(NetFormat, AForeignOrHugeFileIsRefusedBeforeItIsRead) {
  const std::string zeros = testing::temp_path("nets_core_zeros.pnw");
  const std::string huge = testing::temp_path("nets_core_huge.pnw");
  { std::ofstream(zeros, std::ios::trunc); }
  std::filesystem::resize_file(zeros, uintmax_t{2} << 30);
  expect_error([&] { read_net_file(zeros); }, zeros + ": not a pnpbench network file (bad magic");
  { std::ofstream(huge, std::ios::trunc) << std::string("PNPBNET\x1a", 8); }
  std::filesystem::resize_file(huge, kMaxNetFileBytes + 1);
  expect_error([&] { read_net_file(huge); }, huge + ": " + std::to_string(kMaxNetFileBytes + 1) +
                                                 " bytes, more than the " + std::to_string(kMaxNetFileBytes) +
                                                 " a network file may hold");
  std::filesystem::remove(zeros);
  std::filesystem::remove(huge);
}

TEST(NetFormat, DecodesTheProtocolTranslationBox) {
  const float out[7] = {1, 0, 0, 0, -0.5f, 0.5f, 0};
  const Pose p = decode_pose(out);
  EXPECT_LT((p.R - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  EXPECT_NEAR(p.t.x(), -2.0, 1e-6);
  EXPECT_NEAR(p.t.y(), 2.0, 1e-6);
  EXPECT_NEAR(p.t.z(), 6.0, 1e-6);
}

// Issue 27: the generic network's frame and encoding. The frame of a keypoint set (bounding-box midpoint,
// diameter) is the same bits in any order; the input is the keypoint in that frame and the image data
// through K^-1 of the problem's camera; an output that encodes the true pose in the normalised frame
// decodes back to it in the problem's units, and the normalised target is what that pose makes of the
// normalised keypoints.
TEST(NetFormat, TheGenericNetworkSeesKeypointsInTheirFrameAndImagesThroughKInverse) {
  GeneratorOptions opts;
  opts.cluster_size = 5;
  opts.noise_px = 2.0;
  Problem p = generate_problem(opts, 3, 0, 1);
  p.camera.fx = 700;  // another camera: the encoding follows it
  p.camera.cy = 250;
  const KeypointFrame f = keypoint_frame(p.keypoints_obj);
  EXPECT_NEAR(f.scale, 2 * std::sqrt(3.0), 1e-12);  // the paper scene's box, corners at +-1
  EXPECT_LT(f.centre.norm(), 1e-12);
  std::vector<Eigen::Vector3d> reversed(p.keypoints_obj.rbegin(), p.keypoints_obj.rend());
  const KeypointFrame g = keypoint_frame(reversed);
  EXPECT_EQ(g.scale, f.scale);
  EXPECT_EQ(g.centre, f.centre);
  // A shifted and scaled copy of the object has the same normalised keypoints.
  Problem moved = p;
  for (Eigen::Vector3d& k : moved.keypoints_obj) k = 3 * k + Eigen::Vector3d(1, -2, 5);
  EXPECT_NEAR(keypoint_frame(moved.keypoints_obj).scale, 3 * f.scale, 1e-12);

  const int n = p.num_keypoints(), m = 5, dim = net_input_dim(NetArch::kGeneric);
  std::vector<float> in(static_cast<size_t>(n) * m * dim), in_moved = in;
  encode_problem(p, NetArch::kGeneric, m, in.data());
  encode_problem(moved, NetArch::kGeneric, m, in_moved.data());
  for (size_t i = 0; i < in.size(); ++i) EXPECT_NEAR(in[i], in_moved[i], 1e-6) << i;
  const Correspondence& c = p.corr(2, 1);
  const float* row = in.data() + (2 * m + 1) * dim;
  for (int i = 0; i < 3; ++i) EXPECT_FLOAT_EQ(row[i], static_cast<float>(p.keypoints_obj[2][i] / f.scale));
  EXPECT_FLOAT_EQ(row[3], static_cast<float>((c.x - 320) / 700));
  EXPECT_FLOAT_EQ(row[4], static_cast<float>((c.y - 250) / 800));
  EXPECT_FLOAT_EQ(row[5], static_cast<float>(c.dx / 700));
  EXPECT_FLOAT_EQ(row[6], static_cast<float>(c.dy / 800));

  // The true pose of the moved object as a raw output, and back.
  const KeypointFrame fm = keypoint_frame(moved.keypoints_obj);
  const Pose& truth = moved.cam_from_obj;
  const Eigen::Quaterniond q(truth.R);
  const Eigen::Vector3d t_net = (truth.R * fm.centre + truth.t) / fm.scale;
  const Eigen::Vector3d lo = translation_min(NetArch::kGeneric), hi = translation_max(NetArch::kGeneric);
  float out[kNetOutputs] = {static_cast<float>(q.w()), static_cast<float>(q.x()), static_cast<float>(q.y()),
                            static_cast<float>(q.z())};
  for (int i = 0; i < 3; ++i) out[4 + i] = static_cast<float>((t_net[i] - lo[i]) / (hi[i] - lo[i]) - 0.5);
  const Pose back = decode_pose(NetArch::kGeneric, out, moved);
  EXPECT_LT((back.R - truth.R).norm(), 1e-6);
  EXPECT_LT((back.t - truth.t).norm(), 1e-5 * truth.t.norm());
  std::vector<float> target(3 * n), kp(3 * n);
  encode_generic_target(moved, target.data());
  encode_generic_keypoints(moved, kp.data());
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector3d x = truth.R * Eigen::Vector3d(kp[3 * k], kp[3 * k + 1], kp[3 * k + 2]) + t_net;
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(x[i], target[3 * k + i], 1e-5) << k;
  }
}

// A checkpoint of a tiny grouped run at step 4 of 10, with an Adam state of the right size.
TrainCheckpoint tiny_checkpoint(const std::string& name) {
  TrainConfig c;
  c.name = name;
  c.cluster_size = 16;
  c.batch_size = 8;
  c.samples = 80;
  c.out = pnpbench::testing::temp_path(name + ".pnw");
  c.log = pnpbench::testing::temp_path(name + ".csv");
  c.checkpoint = pnpbench::testing::temp_path(name + ".ckpt");
  TrainCheckpoint ck;
  ck.config_toml = c.to_toml();
  ck.config = c;
  ck.step = 4;
  ck.elapsed_s = 1.25;
  ck.has_loss_window = true;
  ck.loss_sum = 0.1;  // not a short binary fraction: the hex form must keep every bit
  ck.loss_count = 4;
  ck.adam_step = 4;
  const size_t floats = NetParams(c.arch, static_cast<int>(c.scene.keypoints.size())).size();
  ck.adam_state.assign(2 * floats * sizeof(float), '\x01');
  ck.payload = "not a LibTorch archive: only the network loader reads it";
  return ck;
}

TEST(TrainCheckpoint, WritesAndReadsBackEveryEntry) {
  const TrainCheckpoint ck = tiny_checkpoint("ckpt_round_trip");
  write_train_checkpoint(ck, ck.config.checkpoint);
  const TrainCheckpoint back = read_train_checkpoint(ck.config.checkpoint);
  EXPECT_EQ(back.config_toml, ck.config_toml);
  EXPECT_EQ(back.config.to_toml(), ck.config_toml);
  EXPECT_EQ(back.step, 4);
  EXPECT_EQ(back.elapsed_s, 1.25);
  EXPECT_TRUE(back.has_loss_window);
  EXPECT_EQ(back.loss_sum, 0.1);
  EXPECT_EQ(back.loss_count, 4);
  EXPECT_EQ(back.adam_step, 4);
  EXPECT_EQ(back.adam_state, ck.adam_state);
  EXPECT_EQ(back.payload, ck.payload);
}

// Issue 12: every number of a checkpoint is parsed with its range checked, and an error names the entry and
// the file (the reader used bare stoll/stod: "stoll" for a damaged step, a wrap or a hang for a huge one).
TEST(TrainCheckpoint, BadEntriesAreErrorsNamingTheEntryAndTheFile) {
  const TrainCheckpoint ck = tiny_checkpoint("ckpt_bad");
  const std::string& path = ck.config.checkpoint;
  write_train_checkpoint(ck, path);
  const NetFile good = read_net_file(path);
  const auto expect_entry_error = [&](const std::string& key, const std::string* value,
                                      const std::string& needle) {
    NetFile f = good;
    if (value)
      f.meta[key] = *value;
    else
      f.meta.erase(key);
    write_net_file(f, path);
    expect_error([&] { read_train_checkpoint(path); }, path + ": " + needle);
  };
  const auto set = [&](const std::string& key, const std::string& value, const std::string& needle) {
    expect_entry_error(key, &value, needle);
  };
  set("step", "ten", "step 'ten' is not an integer");
  set("step", " 4", "step ' 4' is not an integer");
  set("step", "11", "step 11 is out of range (allowed: 0 to 10)");
  set("step", "-1", "step -1 is out of range (allowed: 0 to 10)");
  set("step", "9223372036854775808", "step 9223372036854775808 is out of range (allowed: 0 to 10)");
  set("adam_step", "3", "adam_step 3 differs from step 4");
  set("adam_step", "4x", "adam_step '4x' is not an integer");
  set("elapsed_s", "-1", "elapsed_s -1 is out of range (allowed: 0 to 1.797693135e+308)");
  set("elapsed_s", "nan", "elapsed_s nan is out of range");
  set("elapsed_s", "1e999", "elapsed_s '1e999' is beyond the range of a double");
  set("loss_sum", "inf", "loss_sum inf is out of range");
  set("loss_count", "5", "loss_count 5 is out of range (allowed: 0 to 4)");
  set("adam_state", "short",
      "adam_state holds 5 bytes, this network needs " + std::to_string(ck.adam_state.size()));
  set("config", "name = [", "TOML parse error");
  expect_entry_error("step", nullptr, "the checkpoint has no 'step' entry");
  expect_entry_error("loss_count", nullptr, "the checkpoint has no 'loss_count' entry");
  expect_entry_error("adam_state", nullptr, "a checkpoint of the LibTorch trainer of an earlier build");
  NetFile weights = good;
  weights.kind = "weights";
  write_net_file(weights, path);
  expect_error([&] { read_train_checkpoint(path); }, path + ": holds 'weights', not a checkpoint");
  // Without a loss window (the first builds' checkpoints) the window restarts.
  NetFile early = good;
  early.meta.erase("loss_sum");
  early.meta.erase("loss_count");
  write_net_file(early, path);
  const TrainCheckpoint back = read_train_checkpoint(path);
  EXPECT_FALSE(back.has_loss_window);
  EXPECT_EQ(back.loss_count, 0);
}

TEST(TrainConfig, FirstLrDifferenceIsFoundAtTheMilestones) {
  TrainConfig constant, decayed;
  constant.samples = decayed.samples = 3200;  // 100 steps of 32
  constant.lr_milestones = {};
  decayed.lr_milestones = {0.5};  // step 50
  EXPECT_EQ(first_lr_difference(constant, decayed, 50), -1);
  EXPECT_EQ(first_lr_difference(constant, decayed, 51), 50);
  EXPECT_EQ(first_lr_difference(decayed, decayed, 100), -1);
  TrainConfig faster = constant;
  faster.lr = 2e-3;
  EXPECT_EQ(first_lr_difference(constant, faster, 1), 0);
  // The largest budget (10^10 steps of one sample) is compared at once, not step by step.
  TrainConfig huge = decayed, late = decayed;
  huge.samples = late.samples = 10'000'000'000;
  huge.batch_size = late.batch_size = 1;
  late.lr_milestones = {0.75};
  EXPECT_EQ(first_lr_difference(huge, late, huge.total_steps()), 5'000'000'000);
}

}  // namespace
}  // namespace pnpbench
