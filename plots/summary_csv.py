"""Read pnpbench summary CSVs (as `pnpbench sweep`, `merge` and `reproduce` write them); standard library only.

COLUMNS is the Python copy of the one column list in experiments/summary.cc (summary_columns()).
"""

import csv
import math

# Every column, in the order pnpbench writes them. "swept" (the axis the sweep varied), "invalid" (poses that
# broke the validity rule; empty where not recorded), "flipped" (planar targets: the fraction of solved
# problems near the mirror pose and nearer it than the truth; nan elsewhere), STANDARD_METRICS and the budget
# block ("params", the budget a robust estimator ran with; "max_iterations" and "cluster_size", empty where
# unknown; "ms_median") are missing from files written before they existed (read them with
# row.get(column, "nan")); the others before them are what the scripts read.
# The standard metrics beside err3d (docs/reference.md, "The summary CSV"): gross errors, rotation and
# translation statistics, ADD and ADD-S on the object's surface; nan where unknown.
STANDARD_METRICS = ["gross", "rot_deg_mean", "rot_deg_p90", "trans_mean", "trans_median", "trans_p90",
                    "trans_pct_mean", "trans_pct_p90", "add_surf_01d", "adds_surf_01d", "add_surf_auc",
                    "adds_surf_auc"]
BUDGET_COLUMNS = ["params", "max_iterations", "cluster_size", "ms_median"]
COLUMNS = ["solver", "corr_type", "preset", "noise_px", "outlier_ratio", "samples", "failures", "failure_rate",
           "err3d_mean", "err3d_median", "err3d_q25", "err3d_q75", "err2d_mean_px", "err2d_median_px",
           "rot_deg_median", "trans_pct_median", "add_01d", "rep_5px", "ms_per_solve", "seed", "repeat_spread",
           "solver_note", "swept", "invalid", "flipped"] + STANDARD_METRICS + BUDGET_COLUMNS
AXES = ("noise_px", "outlier_ratio", "max_iterations", "cluster_size")
REQUIRED = COLUMNS[:COLUMNS.index("err3d_q75") + 1]


def number(text):
    try:
        return float(text)
    except ValueError:
        return math.nan


def read_summary(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(row for row in f if not row.startswith("#")))
    if not rows:
        raise ValueError(f"{path}: no rows")
    missing = [c for c in REQUIRED if c not in rows[0]]
    if missing:
        raise ValueError(f"{path}: not a pnpbench summary CSV, missing column(s) {', '.join(missing)}")
    return rows


def swept_variable(rows):
    """The swept axis: the file's swept column, or for files from before it, the axis that varies."""
    given = {r.get("swept") for r in rows}
    if len(given) == 1 and next(iter(given)) in AXES:
        return next(iter(given))
    for column in AXES[:2]:  # files without the column predate the other axes
        if len({number(r[column]) for r in rows}) > 1:
            return column
    return "noise_px"


def by_solver(rows, variable):
    """The rows of each solver, in the CSV's solver order, sorted by the swept variable."""
    solvers = {}
    for r in rows:
        solvers.setdefault(r["solver"], []).append(r)
    for name in solvers:
        solvers[name].sort(key=lambda r: number(r[variable]))
    return solvers
