// The training, validation and evaluation streams of synth/ are disjoint (issue: test problems no network
// has seen): by construction (the stream seeds the engine), and, for the shipped configs, even in the 64-bit
// part of every generator seed.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <string>
#include <unordered_set>
#include <vector>

#include "experiments/config.h"
#include "nets/train.h"
#include "synth/generator.h"
#include "synth/rng.h"

namespace pnpbench {
namespace {

namespace fs = std::filesystem;

constexpr int64_t kTrainingSamplesChecked = 100'000;

bool is_train_config(const fs::path& path) { return path.filename().string().rfind("train_", 0) == 0; }

// Every TOML file under experiments/, sorted: the training configs (train_*.toml, in any folder) and the
// sweep configs (all the others).
void shipped_configs(std::vector<std::string>* sweeps, std::vector<std::string>* trainings) {
  const fs::path root = fs::path(PNPBENCH_SOURCE_DIR) / "experiments";
  for (const auto& entry : fs::recursive_directory_iterator(root)) {
    if (!entry.is_regular_file() || entry.path().extension() != ".toml") continue;
    (is_train_config(entry.path()) ? trainings : sweeps)->push_back(entry.path().string());
  }
  std::sort(sweeps->begin(), sweeps->end());
  std::sort(trainings->begin(), trainings->end());
}

TEST(Streams, ShippedSweepsShareNoGeneratorSeedWithTrainingOrValidation) {
  std::vector<std::string> sweeps, trainings;
  shipped_configs(&sweeps, &trainings);
  ASSERT_GE(sweeps.size(), 15u);
  ASSERT_GE(trainings.size(), 5u);

  // The 64-bit parts of every sweep problem's generator seed (their stream is kEvaluation).
  std::unordered_set<uint64_t> evaluation;
  for (const std::string& path : sweeps) {
    const SweepConfig c = load_sweep_config(path);
    for (int l = 0; l < c.num_levels(); ++l)
      for (int64_t i = 0; i < c.samples; ++i)
        evaluation.insert(
            problem_seed(c.seed, Stream::kEvaluation, static_cast<uint64_t>(l), static_cast<uint64_t>(i)));
  }
  ASSERT_GE(evaluation.size(), 31u * 2000u);  // the 31 noise levels of 2000 problems at least

  for (const std::string& path : trainings) {
    const TrainConfig c = load_train_config(path);
    int64_t shared = 0;
    for (int64_t g = 0; g < kTrainingSamplesChecked; ++g)
      shared += evaluation.count(problem_seed(c.seed, Stream::kTraining, 0, static_cast<uint64_t>(g)));
    for (size_t l = 0; l < c.val_noise_px.size(); ++l)
      for (int64_t i = 0; i < c.val_samples; ++i)
        shared +=
            evaluation.count(problem_seed(c.val_seed, Stream::kValidation, l, static_cast<uint64_t>(i)));
    EXPECT_EQ(shared, 0) << path;
  }
}

// The pose of a problem, bit for bit, as a key.
std::string pose_key(const Problem& p) {
  return std::string(reinterpret_cast<const char*>(p.cam_from_obj.R.data()), 9 * sizeof(double)) +
         std::string(reinterpret_cast<const char*>(p.cam_from_obj.t.data()), 3 * sizeof(double));
}

// What the trainer draws (training_sample, validation_problem: the functions it calls), checked by content:
// no pose of the first 400 training samples or of a validation set is the pose of a problem that a sweep of
// the same seed draws. This is what failed before the streams were split: sample g of a training run was
// problem g of level 0 of every sweep with the training seed.
TEST(Streams, TrainingSamplesAreNotSweepProblems) {
  std::vector<std::string> sweeps, trainings;
  shipped_configs(&sweeps, &trainings);
  constexpr int kProblems = 400;
  for (const std::string& path : trainings) {
    const TrainConfig c = load_train_config(path);
    std::unordered_set<std::string> drawn;
    for (int l = 0; l < 2; ++l) {
      GeneratorOptions opts;
      opts.scene = c.scene;
      opts.corr_type = c.corr_type;
      opts.cluster_size = c.cluster_size;
      for (uint64_t seed : {c.seed, c.val_seed})
        for (int i = 0; i < kProblems; ++i) drawn.insert(pose_key(generate_problem(opts, seed, l, i)));
    }
    int shared = 0;
    for (int64_t g = 0; g < kProblems; ++g) shared += drawn.count(pose_key(training_sample(c, g)));
    for (size_t l = 0; l < c.val_noise_px.size(); ++l)
      for (int i = 0; i < std::min(c.val_samples, kProblems); ++i)
        shared += drawn.count(pose_key(validation_problem(c, static_cast<int>(l), i)));
    EXPECT_EQ(shared, 0) << path;
  }
}

// By construction: one 64-bit seed gives a different engine in each stream, so a sweep cannot draw a
// training or validation problem whatever seed its config names.
TEST(Streams, OneSeedGivesThreeDifferentEngines) {
  for (uint64_t seed : {uint64_t{0}, uint64_t{2020}, ~uint64_t{0}}) {
    Rng evaluation(seed), training(seed, Stream::kTraining), validation(seed, Stream::kValidation);
    Rng evaluation_again(seed, Stream::kEvaluation);
    const uint64_t e = evaluation.engine()(), t = training.engine()(), v = validation.engine()();
    EXPECT_EQ(evaluation_again.engine()(), e);
    EXPECT_NE(e, t);
    EXPECT_NE(e, v);
    EXPECT_NE(t, v);
  }
  GeneratorOptions opts;
  const Problem a = generate_problem(opts, 2020, 0, 0);
  const Problem b = generate_problem(opts, 2020, 0, 0, Stream::kTraining);
  EXPECT_NE(pose_key(a), pose_key(b));
}

TEST(Streams, EvaluationStreamIsTheSweepsOwn) {
  // The evaluation stream is the one every committed sweep was drawn from: its seeds are derive_seed's.
  EXPECT_EQ(problem_seed(2020, Stream::kEvaluation, 3, 17), derive_seed(2020, 3, 17));
  EXPECT_NE(problem_seed(2020, Stream::kTraining, 3, 17), derive_seed(2020, 3, 17));
  EXPECT_THROW(problem_seed(2020, Stream::kEvaluation, kMaxLevels, 0), std::invalid_argument);
}

}  // namespace
}  // namespace pnpbench
