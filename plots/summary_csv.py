"""Read pnpbench summary CSVs (as `pnpbench sweep`, `merge` and `reproduce` write them); standard library only."""

import csv
import math

REQUIRED = ["solver", "corr_type", "preset", "noise_px", "outlier_ratio", "failure_rate",
            "err3d_mean", "err3d_median", "err3d_q25", "err3d_q75"]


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
    for column in ("noise_px", "outlier_ratio"):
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
