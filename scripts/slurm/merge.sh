#!/usr/bin/env bash
# Merges the N part files of scripts/slurm/sweep_array.sh into one summary CSV (`pnpbench merge`, which
# refuses a missing, doubled or foreign shard): submit it with --dependency=afterok:ARRAY_JOB.
#   sbatch --dependency=afterok:JOB scripts/slurm/merge.sh OUT_DIR N SUMMARY.csv
#SBATCH --job-name=pnpbench-merge
#SBATCH --cpus-per-task=1
#SBATCH --output=pnpbench-merge-%j.out
set -euo pipefail
if [ $# -ne 3 ]; then
  echo "usage: sbatch --dependency=afterok:JOB $0 OUT_DIR N SUMMARY.csv" >&2
  exit 2
fi
out_dir=$1 shards=$2 summary=$3
exe=${PNPBENCH:-${SLURM_SUBMIT_DIR:-.}/build/pnpbench}
parts=()
for k in $(seq 1 "$shards"); do parts+=("$out_dir/part-$k.csv"); done
exec "$exe" merge --out "$summary" "${parts[@]}"
