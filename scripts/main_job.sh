#!/usr/bin/env bash
# The main job: install what is missing, build, and run a quick preset of the sweeps (200 problems per
# level instead of 2000), CSV (and PNG where matplotlib is present) under results/quick/.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install_deps.sh
scripts/build.sh
mkdir -p results/quick
for config in experiments/noise_sweep.toml experiments/outlier_sweep.toml; do
  name=$(basename "$config" .toml)
  build/pnpbench sweep --config "$config" --samples 200 --out "results/quick/$name.csv"
done
echo "main job: CSVs in results/quick/"
