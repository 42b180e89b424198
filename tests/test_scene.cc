// Scenes (synth/scene.h): the committed configs give the same problems as before scenes existed, bit for
// bit. The expected digests were computed with the generator before the refactoring to scenes (commit
// fdee8c2) and are fixed here: a change to the generator that moves one bit of one problem of a committed
// config fails this test. To see the digests of the current code: PNPBENCH_PRINT_DIGESTS=1 test_scene.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "experiments/config.h"
#include "experiments/problem_io.h"
#include "experiments/solve.h"
#include "nets/train.h"
#include "synth/generator.h"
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

// The bytes of `pnpbench generate --samples N CONFIG`, hashed.
uint64_t generate_digest(SweepConfig config, int64_t samples) {
  config.samples = samples;
  const std::string path = temp_path("digest.csv");
  write_problems_csv(generate_problem_records(config), path);
  const uint64_t h = fnv1a(file_contents(path));
  std::remove(path.c_str());
  return h;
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
  const std::string path = temp_path("digest_train.csv");
  write_problems_csv(records, path);
  const uint64_t h = fnv1a(file_contents(path));
  std::remove(path.c_str());
  return h;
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
// 200 per level of the noise sweep (every problem index below 200 of its 31 levels).
const std::map<std::string, std::string> kExpected = {
    {"experiments/beyond/noise.toml", "87f45c8d4f483a5b"},
    {"experiments/beyond/outliers.toml", "81141b09a8b80a16"},
    {"experiments/noise_sweep.toml", "e27ad14a670a080d"},
    {"experiments/noise_sweep.toml@200", "e32bfa583e7bd1ab"},
    {"experiments/noise_sweep_nets.toml", "e27ad14a670a080d"},
    {"experiments/noise_sweep_nets_bf16.toml", "e27ad14a670a080d"},
    {"experiments/noiseless.toml", "dddeb65f330fc1d7"},
    {"experiments/outlier_sweep.toml", "81141b09a8b80a16"},
    {"experiments/overlap/seen.toml", "cb30d94ad2aaffe7"},
    {"experiments/overlap/unseen.toml", "9181ea3e5b80b021"},
    {"experiments/paper/clustering_noise.toml", "e27ad14a670a080d"},
    {"experiments/paper/clustering_outliers.toml", "81141b09a8b80a16"},
    {"experiments/paper/pvnet_noise.toml", "909e597b77fbde83"},
    {"experiments/paper/pvnet_outliers.toml", "f6fd1c35d8bf8150"},
    {"experiments/paper/ransac_noise.toml", "e27ad14a670a080d"},
    {"experiments/paper/ransac_outliers.toml", "81141b09a8b80a16"},
    {"experiments/paper/ransac_reference_noise.toml", "a455f55121fa34de"},
    {"experiments/paper/ransac_reference_outliers.toml", "a219b88858f8a06f"},
    {"experiments/recipe/train_grouped_point_lr1e-3.toml", "d6455da185adfdbc"},
    {"experiments/recipe/train_grouped_point_lr1e-4.toml", "d6455da185adfdbc"},
    {"experiments/train_grouped_point.toml", "d6455da185adfdbc"},
    {"experiments/train_grouped_reference_point.toml", "67ab56035f125614"},
    {"experiments/train_grouped_vector.toml", "4009db570dffd354"},
    {"experiments/train_ungrouped_point.toml", "d6455da185adfdbc"},
    {"experiments/train_ungrouped_wide_point.toml", "d6455da185adfdbc"},
    {"experiments/vector_noise_sweep.toml", "909e597b77fbde83"},
    {"experiments/vector_outlier_sweep.toml", "f6fd1c35d8bf8150"},
};

TEST(SceneDigest, CommittedConfigsGenerateTheSameProblemsAsBeforeScenes) {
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

}  // namespace
}  // namespace pnpbench
