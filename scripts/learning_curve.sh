#!/bin/sh
# The learning curve of the shipped networks: the validation rows (err3d_mean over the diameter on the fixed
# validation sets of 500 problems at sigma = 5 and 15 px, 10 % outliers, val_seed 77) of their training logs.
# Up to the decay of the learning rate (column lr: 0.001, then 0.0001 for the last 20 % of a run with
# lr_milestones = [0.8]) the row at B samples is the network a constant-rate run with budget B ends with
# (same data stream, same steps), so those rows are runs at doubling budgets; a row at lr 0.0001 is the
# decayed network that ships, and its gain is over the last constant-rate row, not a doubling.
# Usage: scripts/learning_curve.sh > results/learning_curve.csv
set -e
cd "$(dirname "$0")/.."
echo "model,samples,lr,val_err3d_sigma5,val_err3d_sigma15,gain_sigma5_pct,gain_sigma15_pct"
for m in net-grouped-point net-grouped-vector net-ungrouped-point net-ungrouped-wide-point; do
  log=results/models/$m.log.csv
  [ -f "$log" ] || continue
  # One row per sample count (a resumed run may log its last validation twice), with the gain over the
  # previous doubling in %.
  awk -F, -v m="$m" 'NR > 1 && $5 != "" && !seen[$2]++ {
    g5 = (p5 == "") ? "" : sprintf("%.1f", 100 * (p5 - $5) / p5);
    g15 = (p15 == "") ? "" : sprintf("%.1f", 100 * (p15 - $6) / p15);
    print m "," $2 "," $3 "," $5 "," $6 "," g5 "," g15; p5 = $5; p15 = $6 }' "$log"
done
