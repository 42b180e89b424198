#!/bin/sh
# The learning curves of the shipped networks and of the recipe comparison: the validation rows (err3d_mean
# over the diameter on the fixed validation sets of 500 problems at sigma = 5 and 15 px, 10 % outliers,
# val_seed 77) of their training logs, one row per sample count, with the learning rate of the last step
# (column lr) and the gain over the previous row in %.
# With lr_milestones = [0.5, 0.8, 0.9] (the shipped configs and the recipe runs) the rows up to half the
# budget see the constant rate, and such a row at B samples is the network a constant-rate run with budget B
# ends with (same data stream, same steps); from half the budget on each row is the decayed run itself, so the
# gain there is the schedule's, not a doubling's.
# net-generic's validation sets are held-out scenes of its training family instead (a fresh object, keypoint
# set and camera per problem, from the validation stream: docs/training.md, "Training on a family of
# scenes"), at the same levels.
# The models: results/models/NAME.log.csv (shipped) and results/models/recipe/NAME.log.csv (recipe runs,
# named recipe/NAME). A log of a run still in progress gives the rows it has so far.
# Usage: scripts/learning_curve.sh > results/learning_curve.csv
set -e
cd "$(dirname "$0")/.."
echo "model,samples,lr,val_err3d_sigma5,val_err3d_sigma15,gain_sigma5_pct,gain_sigma15_pct"
for log in results/models/recipe/*.log.csv results/models/net-grouped-point.log.csv \
  results/models/net-grouped-vector.log.csv results/models/net-ungrouped-point.log.csv \
  results/models/net-ungrouped-wide-point.log.csv results/models/net-grouped-reference-point.log.csv \
  results/models/net-grouped-planar-point.log.csv results/models/net-generic-point.log.csv; do
  [ -f "$log" ] || continue
  m=${log#results/models/}
  m=${m%.log.csv}
  # One row per sample count (a resumed run may log its last validation twice).
  awk -F, -v m="$m" 'NR > 1 && $5 != "" && !seen[$2]++ {
    g5 = (p5 == "") ? "" : sprintf("%.1f", 100 * (p5 - $5) / p5);
    g15 = (p15 == "") ? "" : sprintf("%.1f", 100 * (p15 - $6) / p15);
    print m "," $2 "," $3 "," $5 "," $6 "," g5 "," g15; p5 = $5; p15 = $6 }' "$log"
done
