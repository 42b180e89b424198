// Fuzz target: part files of a sharded sweep (merge_parts). The input holds up to 8 parts separated by form
// feeds. Documented failure: std::runtime_error. Merged parts must give a summary, and written as one part,
// merge back to the same summary.
#include <stdexcept>

#include "experiments/parts.h"
#include "experiments/summary.h"
#include "fuzz/fuzz_util.h"

using namespace pnpbench;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::vector<std::string> pieces = fuzz::split_pieces(data, size, 8);
  std::vector<std::string> paths;
  for (size_t i = 0; i < pieces.size(); ++i)
    paths.push_back(fuzz::write_temp("part" + std::to_string(i) + ".csv", pieces[i]));
  SweepResults merged;
  try {
    merged = merge_parts(paths);
  } catch (const std::runtime_error&) {
    return 0;
  }
  const std::string summary = summary_csv_text(summary_rows(merged));
  merged.shard_index = merged.shard_count = 1;
  const std::string whole = fuzz::temp_file("part_whole.csv");
  write_part_csv(merged, whole);
  try {
    if (summary_csv_text(summary_rows(merge_parts({whole}))) != summary)
      fuzz::finding("merged parts written as one part merge to another summary");
  } catch (const std::runtime_error& e) {
    fuzz::finding(std::string("merged parts written as one part do not merge: ") + e.what());
  }
  return 0;
}
