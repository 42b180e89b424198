// Fuzz target: the problems CSV of `pnpbench generate` and `solve --in` (read_problems_csv). Documented
// failure: std::runtime_error. What it accepts must write and read back to the same file.
#include <stdexcept>

#include "experiments/problem_io.h"
#include "fuzz/fuzz_util.h"

using namespace pnpbench;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path =
      fuzz::write_temp("problems.csv", std::string(reinterpret_cast<const char*>(data), size));
  std::vector<ProblemRecord> records;
  try {
    records = read_problems_csv(path);
  } catch (const std::runtime_error&) {
    return 0;
  }
  const std::string once = fuzz::temp_file("problems_once.csv"),
                    twice = fuzz::temp_file("problems_twice.csv");
  write_problems_csv(records, once);
  try {
    write_problems_csv(read_problems_csv(once), twice);
  } catch (const std::runtime_error& e) {
    fuzz::finding(std::string("the problems written from an accepted file do not read back: ") + e.what());
  }
  if (fuzz::read_file(once) != fuzz::read_file(twice))
    fuzz::finding("the problems written from an accepted file read back to other problems");
  return 0;
}
