// A training checkpoint (`pnpbench train`, nets/train.h) as a file: everything but the network is read and
// checked here, without LibTorch, so that a hostile or damaged checkpoint is refused with its key and file
// before any of it is used (and so that the reader is fuzzed and tested in every build).
#pragma once

#include <cstdint>
#include <string>

#include "nets/train.h"

namespace pnpbench {

struct TrainCheckpoint {
  std::string config_toml;  // TrainConfig::to_toml() of the run that wrote it
  TrainConfig config;       // parsed from config_toml
  int64_t step = 0;         // steps taken, in [0, config.total_steps()]
  double elapsed_s = 0;     // training time so far
  // The loss window of the next log row (absent in checkpoints of the first builds: the window restarts).
  bool has_loss_window = false;
  double loss_sum = 0;
  int64_t loss_count = 0;
  // Adam: its step count, then exp_avg and exp_avg_sq of every parameter in registration order, as raw
  // little-endian floats (2 * NetParams::size() of the config's network).
  int64_t adam_step = 0;
  std::string adam_state;
  std::string payload;  // the network, a LibTorch archive (nets/pose_net.h reads it)
};

void write_train_checkpoint(const TrainCheckpoint& checkpoint, const std::string& path);
// Throws std::runtime_error "PATH: ..." for an unreadable or foreign file (read_net_file), a missing entry,
// a number out of its range (naming the entry and the range), or an Adam state of the wrong size.
TrainCheckpoint read_train_checkpoint(const std::string& path);

}  // namespace pnpbench
