// Part files of a sharded sweep (`pnpbench sweep --shard K/N`) and their merge: a shard's per-problem results
// at full precision, with the config, its fingerprint and the swept axis in '#' header lines
// ("# pnpbench sweep part v2", then "# checksum fnv1a64 HEX": FNV-1a 64 of every other line of the file, each
// with its newline). A solver with a digest (SolverRegistry::weights_digest: weights, a plugin's build) has a
// "# digest S HEX" line, and the digests enter the part's fingerprint. Merged, they give the SweepResults of
// the unsharded run.
#pragma once

#include <string>
#include <vector>

#include "experiments/sweep.h"

namespace pnpbench {

// Parses "K/N" (1 <= K <= N), as --shard and a part's '# shard' line give it; throws std::invalid_argument
// with what is wrong.
void parse_shard(const std::string& text, int* index, int* count);

void write_part_csv(const SweepResults& results, const std::string& path);
// Reads parts written by write_part_csv and joins them; throws std::runtime_error "PATH:LINE: ..." when a
// part's checksum does not match (an edited part), a part is of version 1 (no checksum: run its shard
// again), a number is malformed or out of its range, the parts come from different sweeps, a shard is
// missing or doubled, a solver's digest differs between parts (two builds of a plugin, two sets of weights),
// or a problem is missing.
SweepResults merge_parts(const std::vector<std::string>& paths);

}  // namespace pnpbench
