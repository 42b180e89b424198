#!/usr/bin/env bash
# Writes the seeds that the real program makes (fuzz/README.md): the part files of fuzz_parts, from the small
# sweeps of fuzz/seeds/parts_*.toml (`pnpbench sweep --shard K/N`; a seed with several parts has them joined
# by form feeds, as the target splits them), and the generated problems CSVs of fuzz_problems_csv. Rerun
# from the repository root after a change to either format:
#   fuzz/make_part_seeds.sh [PNPBENCH]        (default build/pnpbench)
# A part's ms column is a timing: a rerun writes other bytes, never another format.
set -euo pipefail
cd "$(dirname "$0")/.."
exe=${1:-build/pnpbench}
out=fuzz/corpus/fuzz_parts
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# part CONFIG K/N: the part file of shard K/N of fuzz/seeds/parts_CONFIG.toml on stdout.
part() {
  "$exe" sweep --config "fuzz/seeds/parts_$1.toml" --shard "$2" --threads 1 --quiet --out "$tmp/part.csv" \
    2>"$tmp/log" || { cat "$tmp/log" >&2; exit 1; }
  cat "$tmp/part.csv"
}

rm -f "$out"/*
{ part tiny 1/2; printf '\f'; part tiny 2/2; } >"$out/two_shards"
part tiny 2/2 >"$out/shard_2_of_2_alone"
part vector 1/1 >"$out/one_shard_vector"
{ part repeats_raw 3/3; printf '\f'; part repeats_raw 1/3; printf '\f'; part repeats_raw 2/3; } \
  >"$out/three_shards_repeats_raw"
"$exe" generate --config fuzz/seeds/parts_tiny.toml --samples 1 --out fuzz/corpus/fuzz_problems_csv/point.csv
"$exe" generate --config fuzz/seeds/parts_vector.toml --out fuzz/corpus/fuzz_problems_csv/vector.csv
"$exe" solve --solver ransac-epnp --in fuzz/corpus/fuzz_problems_csv/point.csv \
  --out fuzz/corpus/fuzz_estimates_csv/solve_ransac_epnp.csv
ls -l "$out" fuzz/corpus/fuzz_problems_csv
