#!/usr/bin/python3
"""Print chosen columns of any CSV as a Markdown table, the cells as the CSV writes them.

    python3 plots/csv_table.py results/learning_curve.csv --columns model,samples,val_err3d_sigma5 \
        [--where model=net-grouped-point] [--headings "model,samples,σ = 5 px"]

For the tables of the results that no summary-CSV script prints (plots/table.py prints a summary CSV's column by
level and solver). --where keeps the rows whose column equals the value, or with COLUMN~REGEX matches the regular
expression as a whole (repeatable, all must hold); --headings
renames the columns in the table's first row. Lines starting with '#' are comments. Needs only the standard
library.
"""

import argparse
import csv
import re
import sys


def table(path, columns, where, headings):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(row for row in f if not row.startswith("#")))
    if not rows:
        raise ValueError(f"{path}: no rows")
    for c in columns + [k for k, _, _ in where]:
        if c not in rows[0]:
            raise ValueError(f"{path}: no column '{c}' (has {', '.join(rows[0])})")
    def keep(r):
        return all(re.fullmatch(v, r[k]) if op == "~" else r[k] == v for k, op, v in where)

    kept = [r for r in rows if keep(r)]
    if not kept:
        raise ValueError(f"{path}: no row where {' and '.join(f'{k} {op} {v}' for k, op, v in where)}")
    lines = ["| " + " | ".join(headings or columns) + " |", "|" + " --- |" * len(columns)]
    lines += ["| " + " | ".join(r[c] for c in columns) + " |" for r in kept]
    return "\n".join(lines)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("csv", help="a CSV file with a header row")
    parser.add_argument("--columns", required=True, help="comma-separated columns, in the table's order")
    parser.add_argument("--where", action="append", default=[], metavar="COLUMN=VALUE",
                        help="keep the rows where COLUMN equals VALUE (or COLUMN~REGEX: matches it)")
    parser.add_argument("--headings", help="comma-separated headings, one per column (default: the column names)")
    args = parser.parse_args()
    columns = [c.strip() for c in args.columns.split(",") if c.strip()]
    headings = None if args.headings is None else [h.strip() for h in args.headings.split(",")]
    if headings is not None and len(headings) != len(columns):
        print(f"csv_table: error: {len(headings)} headings for {len(columns)} columns", file=sys.stderr)
        return 2
    where = []
    for w in args.where:
        m = re.fullmatch(r"([^=~]+)([=~])(.*)", w)
        if not m:
            print(f"csv_table: error: --where takes COLUMN=VALUE or COLUMN~REGEX, got '{w}'", file=sys.stderr)
            return 2
        if m.group(2) == "~":
            try:
                re.compile(m.group(3))
            except re.error as e:
                print(f"csv_table: error: --where {w}: bad regular expression: {e}", file=sys.stderr)
                return 2
        where.append(m.groups())
    try:
        print(table(args.csv, columns, where, headings))
    except (OSError, ValueError) as e:
        print(f"csv_table: error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
