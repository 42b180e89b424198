#!/usr/bin/env bash
# One shard of a pnpbench sweep as a Slurm array task: task K of an array 1-N runs the problems i with
# i % N == K - 1 of every level (`pnpbench sweep --shard K/N`) and writes OUT_DIR/part-K.csv.
#   sbatch --array=1-N scripts/slurm/sweep_array.sh CONFIG OUT_DIR N [more pnpbench sweep flags]
# PNPBENCH names the binary (default: build/pnpbench under the directory sbatch was called from).
#SBATCH --job-name=pnpbench-shard
#SBATCH --cpus-per-task=1
#SBATCH --output=pnpbench-shard-%A_%a.out
set -euo pipefail
if [ $# -lt 3 ] || [ -z "${SLURM_ARRAY_TASK_ID:-}" ]; then
  echo "usage: sbatch --array=1-N $0 CONFIG OUT_DIR N [sweep flags]" >&2
  exit 2
fi
config=$1 out_dir=$2 shards=$3
shift 3
exe=${PNPBENCH:-${SLURM_SUBMIT_DIR:-.}/build/pnpbench}
k=$SLURM_ARRAY_TASK_ID
mkdir -p "$out_dir"
exec "$exe" sweep --config "$config" --shard "$k/$shards" --threads "${SLURM_CPUS_PER_TASK:-1}" --quiet \
  --out "$out_dir/part-$k.csv" "$@"
