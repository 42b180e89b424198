#!/usr/bin/env bash
# Submits a sharded pnpbench sweep to Slurm: an array job of N shards and a merge job that runs when all of
# them succeeded. Prints the two job ids. Extra arguments go to sbatch for both jobs (e.g. --partition=...).
#   scripts/slurm/submit.sh CONFIG N OUT_DIR SUMMARY.csv [sbatch flags]
set -euo pipefail
if [ $# -lt 4 ]; then
  echo "usage: $0 CONFIG N OUT_DIR SUMMARY.csv [sbatch flags]" >&2
  exit 2
fi
config=$1 shards=$2 out_dir=$3 summary=$4
shift 4
case "$shards" in '' | *[!0-9]* | 0)
  echo "$0: N must be a positive integer, got '$shards'" >&2
  exit 2
  ;;
esac
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$out_dir"
array=$(sbatch --parsable --array="1-$shards" --output="$out_dir/shard-%a.out" "$@" \
  "$here/sweep_array.sh" "$config" "$out_dir" "$shards")
array=${array%%;*}
merge=$(sbatch --parsable --dependency="afterok:$array" --output="$out_dir/merge.out" "$@" \
  "$here/merge.sh" "$out_dir" "$shards" "$summary")
merge=${merge%%;*}
echo "array job $array ($shards shards), merge job $merge -> $summary"
