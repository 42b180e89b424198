#include "nets/train_checkpoint.h"

#include <cstdio>
#include <limits>
#include <stdexcept>

#include "common/parse.h"
#include "nets/train_kernels.h"
#include "synth/generator.h"

namespace pnpbench {
namespace {

constexpr double kMaxDouble = std::numeric_limits<double>::max();

}  // namespace

void write_train_checkpoint(const TrainCheckpoint& c, const std::string& path) {
  NetFile file;
  file.kind = "checkpoint";
  file.meta["config"] = c.config_toml;
  file.meta["step"] = std::to_string(c.step);
  file.meta["elapsed_s"] = toml_double(c.elapsed_s);
  // Exact ("%a"), so that a resumed run logs the same means as the uninterrupted one.
  char hex[64];
  std::snprintf(hex, sizeof(hex), "%a", c.loss_sum);
  file.meta["loss_sum"] = hex;
  file.meta["loss_count"] = std::to_string(c.loss_count);
  file.meta["adam_step"] = std::to_string(c.adam_step);
  file.meta["adam_state"] = c.adam_state;
  file.payload = c.payload;
  write_net_file(file, path);
}

TrainCheckpoint read_train_checkpoint(const std::string& path) {
  NetFile file = read_net_file(path);
  if (file.kind != "checkpoint")
    throw std::runtime_error(path + ": holds '" + file.kind + "', not a checkpoint");
  const auto entry = [&](const std::string& key) -> std::string& {
    const auto it = file.meta.find(key);
    if (it == file.meta.end()) throw std::runtime_error(path + ": the checkpoint has no '" + key + "' entry");
    return it->second;
  };
  // parse.h's errors name the entry; the file is added here.
  const auto integer = [&](const std::string& key, int64_t min, int64_t max) {
    try {
      return parse_integer(entry(key), key, min, max);
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error(path + ": " + e.what());
    }
  };
  const auto real = [&](const std::string& key) {
    try {
      return parse_real(entry(key), key, 0, kMaxDouble);
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error(path + ": " + e.what());
    }
  };

  TrainCheckpoint c;
  c.config_toml = entry("config");
  c.config = parse_train_config(c.config_toml, path);
  c.step = integer("step", 0, c.config.total_steps());
  c.elapsed_s = real("elapsed_s");
  c.has_loss_window = file.meta.count("loss_sum") > 0;
  if (c.has_loss_window) {
    c.loss_sum = real("loss_sum");
    c.loss_count = integer("loss_count", 0, c.step);
  }
  if (!file.meta.count("adam_state"))
    throw std::runtime_error(path +
                             ": a checkpoint of the LibTorch trainer of an earlier build (no adam_state); "
                             "this build cannot continue it: train afresh without --resume");
  c.adam_step = integer("adam_step", 0, std::numeric_limits<int64_t>::max());
  if (c.adam_step != c.step)
    throw std::runtime_error(path + ": adam_step " + std::to_string(c.adam_step) + " differs from step " +
                             std::to_string(c.step) + " (Adam takes one step per training step)");
  c.adam_state = std::move(entry("adam_state"));
  const size_t floats = NetParams(c.config.arch, static_cast<int>(c.config.scene.keypoints.size())).size();
  if (c.adam_state.size() != 2 * floats * sizeof(float))
    throw std::runtime_error(path + ": adam_state holds " + std::to_string(c.adam_state.size()) +
                             " bytes, this network needs " + std::to_string(2 * floats * sizeof(float)));
  c.payload = std::move(file.payload);
  return c;
}

}  // namespace pnpbench
