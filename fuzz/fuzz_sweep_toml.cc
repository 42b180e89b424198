// Fuzz target: sweep configs (parse_sweep_config). Documented failure: std::runtime_error. A config it
// accepts must survive a part file (`sweep --shard`, which embeds it) and merge back to the same sweep, and
// its summary CSV must read back (as `compare` reads it) to one row per solver and level.
#include <stdexcept>

#include "experiments/config.h"
#include "experiments/parts.h"
#include "experiments/summary.h"
#include "fuzz/fuzz_util.h"

using namespace pnpbench;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  SweepConfig c;
  try {
    c = parse_sweep_config(std::string(reinterpret_cast<const char*>(data), size), "fuzz.toml");
  } catch (const std::runtime_error&) {
    return 0;
  }
  for (int l = 0; l < c.num_levels(); ++l)
    if (!c.level(l).check().empty()) fuzz::finding("an accepted config has an invalid level");
  // A one-shard part of results that are all failures (small sweeps only: the part holds every problem).
  const double problems = static_cast<double>(c.samples) * c.solvers.size() * c.num_levels();
  if (problems > 2000) return 0;
  SweepResults r;
  r.config = c;
  r.shard_index = r.shard_count = 1;
  r.levels.resize(c.num_levels());
  for (int l = 0; l < c.num_levels(); ++l) r.levels[l] = c.level(l);
  r.results.assign(c.solvers.size(), std::vector<std::vector<SampleResult>>(c.num_levels()));
  r.notes.assign(c.solvers.size(), std::vector<std::string>(c.num_levels()));
  for (auto& per_solver : r.results)
    for (auto& per_level : per_solver)
      for (int64_t i = 0; i < c.samples; ++i) {
        SampleResult x;
        x.index = i;
        per_level.push_back(x);
      }
  const std::string part = fuzz::temp_file("sweep_part.csv");
  try {
    write_part_csv(r, part);
  } catch (const std::runtime_error& e) {
    fuzz::finding(std::string("the part file of an accepted config cannot be written: ") + e.what());
  }
  try {
    const SweepResults merged = merge_parts({part});
    if (merged.config.fingerprint() != c.fingerprint() || merged.config.name != c.name)
      fuzz::finding("the part file of an accepted config merges to another sweep");
  } catch (const std::runtime_error& e) {
    fuzz::finding(std::string("the part file of an accepted config does not merge: ") + e.what());
  }
  const std::string summary = fuzz::write_temp("sweep_summary.csv", summary_csv_text(summary_rows(r)));
  try {
    if (read_summary_csv(summary).rows.size() != c.solvers.size() * c.num_levels())
      fuzz::finding("the summary CSV of an accepted config reads back to another number of rows");
  } catch (const std::runtime_error& e) {
    fuzz::finding(std::string("the summary CSV of an accepted config does not read back: ") + e.what());
  }
  return 0;
}
