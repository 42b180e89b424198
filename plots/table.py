#!/usr/bin/python3
"""Print one column of a pnpbench summary CSV as a Markdown table: a row per level, a column per solver.

    python3 plots/table.py results/beyond/beyond_noise.csv [--column err3d_mean] [--levels 0,3,6] [--solvers a,b]

The best value of each row is in bold (all of them where several are equally good): the lowest, or the highest for
the columns where more is better (add_01d, rep_5px and the ADD(-S) accuracies and AUCs: HIGHER_IS_BETTER); a
solver's failures, where it had any, follow its value in brackets. --solvers picks and orders the columns (default: every solver, in the CSV's order). Values are printed with 4 decimals from 0.001 to 10, else in
scientific notation with 1 digit (2 decimals from 10 to 10 000). Needs only the standard library.
"""

import argparse
import math
import sys

from summary_csv import by_solver, number, read_summary, swept_variable

HEADINGS = {"noise_px": "σ px", "outlier_ratio": "outlier ratio"}
HIGHER_IS_BETTER = {"add_01d", "rep_5px", "add_surf_01d", "adds_surf_01d", "add_surf_auc", "adds_surf_auc"}


def fmt(v):
    if math.isnan(v):
        return "nan"
    if math.isinf(v):
        return "inf"
    a = abs(v)
    if a == 0:
        return "0"
    if 1e-3 <= a < 10:
        return f"{v:.4f}"
    if 10 <= a < 1e4:
        return f"{v:.2f}"
    return f"{v:.0e}"


def table(path, column, levels, only=None):
    rows = read_summary(path)
    if column not in rows[0]:
        raise ValueError(f"{path}: no column '{column}'")
    variable = swept_variable(rows)
    solvers = by_solver(rows, variable)
    if only is not None:
        unknown = [s for s in only if s not in solvers]
        if unknown:
            raise ValueError(f"{path}: no solver {', '.join(unknown)} (has {', '.join(solvers)})")
        solvers = {s: solvers[s] for s in only}
    values = {s: {number(r[variable]): r for r in rs} for s, rs in solvers.items()}
    xs = sorted({x for v in values.values() for x in v})
    if levels is not None:
        unknown = [x for x in levels if x not in xs]
        if unknown:
            raise ValueError(f"{path}: no level {', '.join(f'{x:g}' for x in unknown)} of {variable}")
        xs = levels
    lines = [f"| {HEADINGS[variable]} | " + " | ".join(solvers) + " |",
             "| --- |" + " --- |" * len(solvers)]
    for x in xs:
        cells = []
        for s in solvers:
            r = values[s].get(x)
            cells.append((number(r[column]), int(number(r["failures"]))) if r else (math.nan, 0))
        finite = [v for v, _ in cells if math.isfinite(v)]
        low = (max if column in HIGHER_IS_BETTER else min)(finite) if finite else None
        out = []
        for v, failures in cells:
            text = fmt(v)
            if low is not None and v == low:
                text = f"**{text}**"
            if failures > 0:
                text += f" ({failures})"
            out.append(text)
        lines.append(f"| {x:g} | " + " | ".join(out) + " |")
    return "\n".join(lines)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("csv", help="summary CSV")
    parser.add_argument("--column", default="err3d_mean", help="column to tabulate (default: err3d_mean)")
    parser.add_argument("--levels", help="comma-separated levels of the swept variable (default: all)")
    parser.add_argument("--solvers", help="comma-separated solvers, in the order of the columns (default: all)")
    args = parser.parse_args()
    try:
        levels = None if args.levels is None else [float(t) for t in args.levels.split(",")]
    except ValueError:
        print(f"table: error: --levels must be comma-separated numbers, got '{args.levels}'", file=sys.stderr)
        return 2
    try:
        only = None if args.solvers is None else [t.strip() for t in args.solvers.split(",") if t.strip()]
        print(table(args.csv, args.column, levels, only))
    except (OSError, ValueError, KeyError) as e:
        print(f"table: error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
