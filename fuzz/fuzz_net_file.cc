// Fuzz target: weight files (read_net_file, nets/net_format.cc). Documented failure: std::runtime_error.
// Each input is read twice: as it is, and with its checksum appended, so that mutations reach what is
// checked after the checksum. What it accepts must write and read back to the same file.
#include <stdexcept>

#include "fuzz/fuzz_util.h"
#include "nets/net_format.h"

using namespace pnpbench;

namespace {

void check_round_trip(const NetFile& f) {
  const std::string again = fuzz::temp_file("net_again.pnw");
  write_net_file(f, again);
  try {
    const NetFile g = read_net_file(again);
    if (g.kind != f.kind || g.meta != f.meta || g.payload != f.payload)
      fuzz::finding("a written network file reads back to another one");
  } catch (const std::runtime_error& e) {
    fuzz::finding(std::string("a written network file does not read back: ") + e.what());
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  for (const std::string& file : {bytes, bytes + fuzz::fnv1a_le(bytes)}) {
    try {
      const NetFile f = read_net_file(fuzz::write_temp("net.pnw", file));
      for (const auto& kv : f.meta) (void)f.get(kv.first);
      check_round_trip(f);
    } catch (const std::runtime_error&) {
    }
  }
  return 0;
}
