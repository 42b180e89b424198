// Fuzz target: summary CSVs as `compare` reads them (read_summary_csv, compare_summaries). The input is the
// baseline and, after a form feed, the new file (without one, the file is compared with itself).
// Documented failure: std::runtime_error. An accepted file must write and read back to the same rows.
#include <stdexcept>

#include "experiments/compare.h"
#include "experiments/summary.h"
#include "fuzz/fuzz_util.h"

using namespace pnpbench;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::vector<std::string> pieces = fuzz::split_pieces(data, size, 2);
  const std::string base = fuzz::write_temp("baseline.csv", pieces[0]);
  const std::string now = pieces.size() > 1 ? fuzz::write_temp("new.csv", pieces[1]) : base;
  CompareReport report;
  try {
    report = compare_summary_files(base, now, CompareOptions{});
  } catch (const std::runtime_error&) {
    return 0;
  }
  (void)format_compare_report(report);
  if (pieces.size() == 1 && !report.ok()) fuzz::finding("a summary CSV regresses against itself");
  const std::string text = summary_csv_text(read_summary_csv(base).rows);
  try {
    if (summary_csv_text(read_summary_csv(fuzz::write_temp("again.csv", text)).rows) != text)
      fuzz::finding("a summary CSV written from an accepted one reads back to other rows");
  } catch (const std::runtime_error& e) {
    fuzz::finding(std::string("a summary CSV written from an accepted one does not read back: ") + e.what());
  }
  return 0;
}
