// Part files of a sharded sweep (`pnpbench sweep --shard K/N`) and their merge: a shard's per-problem results
// at full precision, with the config, its fingerprint and the swept axis in '#' header lines
// ("# pnpbench sweep part v1"). Merged, they give the SweepResults of the unsharded run.
#pragma once

#include <string>
#include <vector>

#include "experiments/sweep.h"

namespace pnpbench {

// Parses "K/N" (1 <= K <= N), as --shard and a part's '# shard' line give it; throws std::invalid_argument
// with what is wrong.
void parse_shard(const std::string& text, int* index, int* count);

void write_part_csv(const SweepResults& results, const std::string& path);
// Reads parts written by write_part_csv and joins them; throws std::runtime_error when the parts come
// from different sweeps, a shard is missing or doubled, or a problem is missing.
SweepResults merge_parts(const std::vector<std::string>& paths);

}  // namespace pnpbench
