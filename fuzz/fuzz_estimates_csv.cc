// Fuzz target: the estimates CSV of `pnpbench solve` and `score --estimates` (read_estimates_csv). Documented
// failure: std::runtime_error. What it accepts must be what the format promises: a non-empty solver name, a
// problem id >= 0, inliers >= -1, a time >= 0 or NaN, and a success with a finite rotation and translation
// (a failure with none).
#include <cmath>
#include <stdexcept>

#include "experiments/problem_io.h"
#include "fuzz/fuzz_util.h"

using namespace pnpbench;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path =
      fuzz::write_temp("estimates.csv", std::string(reinterpret_cast<const char*>(data), size));
  std::vector<EstimateRecord> records;
  try {
    records = read_estimates_csv(path);
  } catch (const std::runtime_error&) {
    return 0;
  }
  if (records.empty()) fuzz::finding("an accepted estimates file holds no estimate");
  for (const EstimateRecord& r : records) {
    if (r.solver.empty()) fuzz::finding("an accepted estimate has no solver name");
    if (r.problem < 0) fuzz::finding("an accepted estimate has a negative problem id");
    if (r.line < 2) fuzz::finding("an accepted estimate has no line of its own");
    const Estimate& e = r.estimate;
    if (e.inliers < -1) fuzz::finding("an accepted estimate has inliers below -1");
    if (!(std::isnan(e.ms) || e.ms >= 0)) fuzz::finding("an accepted estimate has a negative time");
    if (e.success && !(e.R.allFinite() && e.t.allFinite()))
      fuzz::finding("an accepted success has a pose that is not finite");
  }
  return 0;
}
