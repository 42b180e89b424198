// Fuzz target: training checkpoints (read_train_checkpoint, nets/train_checkpoint.cc). Documented failure:
// std::runtime_error. An input is a checkpoint without its last 8 bytes: the harness appends the checksum, so
// that mutations reach the entries rather than stop at the checksum. What it accepts must write and read
// back to the same checkpoint.
#include <stdexcept>

#include "fuzz/fuzz_util.h"
#include "nets/train_checkpoint.h"

using namespace pnpbench;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  TrainCheckpoint c;
  try {
    c = read_train_checkpoint(fuzz::write_temp("checkpoint.ckpt", bytes + fuzz::fnv1a_le(bytes)));
  } catch (const std::runtime_error&) {
    return 0;
  }
  const std::string again = fuzz::temp_file("checkpoint_again.ckpt");
  write_train_checkpoint(c, again);
  try {
    const TrainCheckpoint d = read_train_checkpoint(again);
    if (d.config_toml != c.config_toml || d.step != c.step || d.elapsed_s != c.elapsed_s ||
        d.loss_sum != c.loss_sum || d.loss_count != c.loss_count || d.adam_step != c.adam_step ||
        d.adam_state != c.adam_state || d.payload != c.payload)
      fuzz::finding("a written checkpoint reads back to another one");
  } catch (const std::runtime_error& e) {
    fuzz::finding(std::string("a written checkpoint does not read back: ") + e.what());
  }
  return 0;
}
