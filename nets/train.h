// Online synthetic training of the learned solvers (docs/protocol.md): every step draws a fresh batch from
// synth/ with sigma ~ U[0, noise_max_px] and r ~ U[0, outlier_max] per sample, Adam on the 3D reconstruction
// loss with a multi-step schedule. Sample g of a run is a pure function of (seed, g), so a run resumed
// from a checkpoint continues exactly as the uninterrupted run would.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "nets/net_format.h"
#include "nets/train_kernels.h"
#include "synth/scene.h"
#include "synth/scene_family.h"

namespace pnpbench {

struct TrainConfig {
  std::string name;
  NetArch arch = NetArch::kGrouped;
  CorrType corr_type = CorrType::kPoint;
  // The scene the network is trained on (docs/reference.md, "Scenes"): the config's `preset` or [scene]
  // table, as for a sweep. Its weight file records it, and the network serves that scene's problems only.
  Scene scene = named_scene("paper");
  // A generic network's alternative (docs/training.md, "Training on a family of scenes"): a [family] table,
  // from which every sample draws a scene of its own (one keypoint count per batch) and every validation
  // problem one of the validation stream's (held-out scenes). Exclusive with `preset` and [scene].
  std::optional<SceneFamily> family;
  int cluster_size = 200;  // m of the training problems
  uint64_t seed = 0;       // initialisation and data stream
  int64_t samples = 0;     // budget (rounded up to whole batches)
  int batch_size = 32;
  double lr = 1e-3;
  std::vector<double> lr_milestones{0.5, 0.8, 0.9};  // fractions of the budget where lr *= lr_gamma
  double lr_gamma = 0.1;
  double noise_max_px = 15.0;
  double outlier_max = 0.3;
  int threads = 2;                  // LibTorch intra-op threads
  int64_t log_every = 50;           // steps between CSV rows (and progress lines)
  int64_t checkpoint_every = 1000;  // steps
  int64_t val_every = 0;            // steps; 0: only at the curve points
  int64_t curve_start = 16000;      // validate at curve_start * 2^k samples (0: never)
  int val_samples = 500;            // per validation level
  uint64_t val_seed = 77;
  double val_outlier_ratio = 0.1;
  std::vector<double> val_noise_px{5.0, 15.0};
  std::string out, log, checkpoint;  // weight file, CSV log, checkpoint file
  std::string check() const;
  int64_t total_steps() const { return (samples + batch_size - 1) / batch_size; }
  double lr_at(int64_t step) const;
  // Every field, one `key = value` line each: what a weight file records and a checkpoint must match. A named
  // scene left as it is is the line `preset = "NAME"` (so the records of the configs before scenes are
  // unchanged), any other scene its [scene] table, after the other keys.
  std::string to_toml() const;
};

// Throws std::runtime_error "FILE: what is wrong" for parse errors, missing or unknown keys, bad values.
// (nets/train_config.cc: no LibTorch.)
TrainConfig load_train_config(const std::string& path);
TrainConfig parse_train_config(const std::string& toml_text, const std::string& source);

// The first step before `steps` that `a` and `b` give different learning rates, or -1 (whether a checkpoint
// of `a` may continue as `b`). Checks at the milestones only: instant for any budget.
int64_t first_lr_difference(const TrainConfig& a, const TrainConfig& b, int64_t steps);

// `v` as a TOML float that reads back as the same double (17 digits, ".0" where it would read as an
// integer): the config records of weight files and checkpoints.
std::string toml_double(double v);

// The keypoint count of the batch at `step`: the scene's, or for a family one drawn per batch.
int batch_keypoints(const TrainConfig& config, int64_t step);

// Sample g of a run of `config` (sigma ~ U[0, noise_max_px] and r ~ U[0, outlier_max] drawn from their own
// stream, the problem from synth/'s training stream at level 0, index g) and problem i of its validation
// level l (val_noise_px[l], val_outlier_ratio, from the validation stream of val_seed). Neither stream is one
// a sweep can draw (synth/rng.h). With a family, sample g's scene is drawn from (seed, g) with the count of
// its batch, and validation problem i's from (val_seed, i), the same scene at every level; a drawn scene
// whose mask cannot give m cells is drawn again (the next attempt's seed). Without LibTorch
// (nets/train_config.cc), for the tests of that.
Problem training_sample(const TrainConfig& config, int64_t g);
Problem validation_problem(const TrainConfig& config, int level, int64_t i);

struct TrainRunOptions {
  bool resume = false;     // continue from config.checkpoint
  int64_t stop_after = 0;  // stop (with a checkpoint) after this many steps of this invocation; 0: run out
  bool progress = true;    // progress lines on stderr
  bool overwrite = false;  // without resume: start over although config.checkpoint exists
};

struct TrainSummary {
  int64_t steps = 0, samples = 0;
  double last_loss = 0;
  bool finished = false;  // reached the budget and wrote the weight file
};

// One run per checkpoint and per log at a time: the lock files CHECKPOINT.lock and LOG.lock
// (common/file_io.h, LockFile, lock_path_of) are held for the run. Without `resume`, an existing checkpoint
// is an error unless `overwrite`; the log and the checkpoint of an earlier run stay as they were until this
// run has trained to its first log row (the log then written whole, the earlier checkpoint removed unless
// this run has written its own), so a run that fails before that (a config that cannot draw its first sample)
// leaves them untouched.
TrainSummary train(const TrainConfig& config, const TrainRunOptions& options);

// Training throughput of `config`'s network with a fresh initialisation: `repeats` timings of `steps`
// steps each (data generation included, as in train()), after `warmup` steps, on pnpbench's kernels (as
// train() runs) or on the LibTorch reference path (autograd and torch::optim::Adam). Returns samples/s per
// repeat and prints a breakdown of one step's time to `report`.
enum class TrainPath { kKernels, kLibTorch };

// The reference of nets/train_kernels.h on LibTorch: the loss of `params` on a batch and its gradients by
// autograd (PoseNetImpl::forward and reconstruction_loss), and one torch::optim::Adam step (`state`
// carries the moments in and out). For tests.
double reference_loss_and_gradients(const NetParams& params, const float* input, const float* target,
                                    const float* keypoints, BatchShape shape, NetParams* grads);
void reference_adam_step(NetParams* params, const NetParams& grads, double lr, AdamState* state);
std::vector<double> bench_training(const TrainConfig& config, TrainPath path, int warmup, int steps,
                                   int repeats, std::string* report);

}  // namespace pnpbench
