// Fuzz target: training configs (parse_train_config, nets/train_config.cc). Documented failure:
// std::runtime_error. A config it accepts must round-trip through to_toml(), the record that weight files
// keep and that --resume compares.
#include <stdexcept>

#include "fuzz/fuzz_util.h"
#include "nets/train.h"

using namespace pnpbench;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  TrainConfig c;
  try {
    c = parse_train_config(std::string(reinterpret_cast<const char*>(data), size), "fuzz.toml");
  } catch (const std::runtime_error&) {
    return 0;
  }
  if (!c.check().empty()) fuzz::finding("an accepted config fails check(): " + c.check());
  (void)c.lr_at(c.total_steps() - 1);
  const std::string record = c.to_toml();
  try {
    if (parse_train_config(record, "to_toml").to_toml() != record)
      fuzz::finding("to_toml() of an accepted config reads back to another config");
  } catch (const std::runtime_error& e) {
    fuzz::finding(std::string("to_toml() of an accepted config does not read back: ") + e.what());
  }
  return 0;
}
