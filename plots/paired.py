#!/usr/bin/python3
"""Paired comparisons of two solvers on pnpbench's per-problem errors (NAME.errors.csv, or NAME.errors.csv.xz).

    python3 plots/paired.py compare results/paper/ransac_noise.errors.csv net-grouped ransac-epnp [--level 30]
    python3 plots/paired.py compare FILE_A ransac-epnp+lm ransac-epnp+lm --b-file FILE_B [--level 30]
    python3 plots/paired.py unpaired FILE_A FILE_B net-grouped [--level 5]
    python3 plots/paired.py ratios FILE_A FILE_B [--solvers a,b]

`compare` prints one line per level (or the one level asked) on the problems where both solvers have an error:
how many (and how many were dropped because one cell is empty), on what fraction A's error is lower than B's,
and the ratios mean(A)/mean(B) and median(A)/median(B), each with a 95 % bootstrap interval and its word. With
`--b-file`, B's errors come from a second file of the same problems (two sweeps of one seed and levels, one of
them perhaps on fewer problems per level), paired by problem index on the problems both hold. `ratios` does that
for every solver the two files share (or those of --solvers) at every level they share, as a Markdown table: a
row per level, a column per solver, each cell mean(FILE_A)/mean(FILE_B) on the paired problems with the word of
its interval (say, one sweep's solvers with another refinement backend against the same solvers' first run).
`unpaired` compares one solver's errors in two files of independent problems (say, problems the network was
trained on against problems of the same distribution it never saw): the ratios FILE_A/FILE_B, one line per level
the two files share. Bad arguments or files: one line on stderr, exit 2. Needs numpy.

The errors file: '#' lines first ("# pnpbench errors v1", then "# KEY VALUE": name, swept, failure_policy), then
the header `level,index,SOLVER...`, then one row per problem: the swept variable's value, the problem's index in
its level, and per solver the err3d over the diameter of its pose, empty where the solve failed (or its pose was
refused) and the failure policy leaves it out of the summary's means. Problem (level, index) is the same problem
for every solver of the file, so two columns of one file are paired.

Intervals: 95 % percentile bootstrap intervals (2.5th and 97.5th percentiles) over RESAMPLES = 10 000
resamples, drawn by numpy.random.default_rng(SEED = 2020) afresh for each comparison, so the same files give
the same intervals. Paired: the problem indices are resampled with replacement, the same resample for both
solvers. Unpaired: each file's problems are resampled on their own. The median of an even count is the mean of
the two middle values (numpy's, and pnpbench's summary CSVs'). The word of an interval of a ratio A/B:
"lower" when it lies entirely below 1, "higher" when entirely above, "level" when it contains 1.
"""

import argparse
import lzma
import math
import re
import sys

import numpy as np

SEED = 2020
RESAMPLES = 10_000
VERSION = "# pnpbench errors v1"
SOLVER_NAME = re.compile(r"[A-Za-z0-9._+-]+")
CHUNK = 2_000_000  # resampled values held at once, per solver


def error_value(cell):
    """The float of a non-empty cell; None unless it is a finite number >= 0."""
    try:
        v = float(cell)
    except ValueError:
        return None
    return v if math.isfinite(v) and v >= 0 else None


def read_errors(path):
    """{"path", "meta": {key: value}, "solvers": [...], "levels": {level: {solver: array}}, "indices": {level:
    array}}: levels and rows in file order, NaN where a cell is empty, each row's problem index beside it.
    ValueError naming the file and line for a malformed file."""
    opener = lzma.open if path.endswith(".xz") else open
    try:
        with opener(path, "rt", newline="") as f:
            lines = f.read().splitlines()
    except (lzma.LZMAError, EOFError, UnicodeDecodeError) as e:
        raise ValueError(f"{path}: cannot be read ({e})") from None

    def fail(i, what):
        return ValueError(f"{path}:{i + 1}: {what}")

    if not lines or not lines[0].startswith("# pnpbench errors"):
        raise fail(0, f"not a pnpbench errors file (expected '{VERSION}' on its first line)")
    if lines[0] != VERSION:
        raise fail(0, f"unknown version line '{lines[0]}' (this reader knows '{VERSION}')")
    meta, i = {}, 1
    while i < len(lines) and lines[i].startswith("#"):
        key, _, value = lines[i][1:].strip().partition(" ")
        meta[key] = value.strip()
        i += 1
    header = lines[i].split(",") if i < len(lines) else []
    solvers = header[2:]
    if header[:2] != ["level", "index"] or not solvers:
        raise fail(i, "missing header (expected 'level,index,SOLVER...' after the '#' lines)")
    for s in solvers:
        if not SOLVER_NAME.fullmatch(s) or solvers.count(s) > 1:
            raise fail(i, f"bad or repeated solver name '{s}' in the header")
    rows, indices, seen = {}, {}, set()
    for i in range(i + 1, len(lines)):
        fields = lines[i].split(",")
        if len(fields) != len(header):
            raise fail(i, f"{len(fields)} fields, the header has {len(header)}")
        try:
            level, index = float(fields[0]), int(fields[1])
            if not math.isfinite(level) or index < 0:
                raise ValueError
        except ValueError:
            raise fail(i, f"level '{fields[0]}' or index '{fields[1]}' is not a number") from None
        if (level, index) in seen:
            raise fail(i, f"problem (level {fields[0]}, index {index}) appears twice")
        seen.add((level, index))
        cells = []
        for s, cell in zip(solvers, fields[2:]):
            v = error_value(cell) if cell else math.nan
            if v is None:
                raise fail(i, f"{s}: '{cell}' is not an error (a number >= 0, or empty)")
            cells.append(v)
        rows.setdefault(level, []).append(cells)
        indices.setdefault(level, []).append(index)
    if not rows:
        raise fail(len(lines) - 1, "no rows after the header")
    levels = {x: dict(zip(solvers, np.array(r, dtype=float).T)) for x, r in rows.items()}
    return {"path": path, "meta": meta, "solvers": solvers, "levels": levels,
            "indices": {x: np.array(i, dtype=np.int64) for x, i in indices.items()}}


def cells(errors, solver, level):
    """The errors of `solver` on the problems of `level`, in file order, NaN where empty."""
    if solver not in errors["solvers"]:
        raise ValueError(f"{errors['path']}: no solver '{solver}' (it has {', '.join(errors['solvers'])})")
    if level not in errors["levels"]:
        raise ValueError(f"{errors['path']}: no level {level:g} of {errors['meta'].get('swept', 'the sweep')}")
    return errors["levels"][level][solver]


def resampled(rng, resamples, columns, medians=True):
    """Means and medians (arrays of shape (len(columns), resamples); the medians NaN unless `medians`) of the
    columns over `resamples` resamples of their common problem indices with replacement, the same resample for
    every column."""
    n = len(columns[0])
    means, meds = np.empty((len(columns), resamples)), np.full((len(columns), resamples), math.nan)
    step = max(1, CHUNK // n)
    for start in range(0, resamples, step):
        idx = rng.integers(0, n, size=(min(step, resamples - start), n))
        for k, c in enumerate(columns):
            values = c[idx]
            means[k, start:start + len(idx)] = values.mean(axis=1)
            if medians:
                meds[k, start:start + len(idx)] = np.median(values, axis=1)
    return means, meds


def interval(ratios):
    """The 95 % percentile interval of the resampled ratios."""
    lo, hi = np.percentile(ratios, [2.5, 97.5])
    return float(lo), float(hi)


def ratios(a, b, means, medians):
    """The ratios of the means and the medians of a to b, with the intervals of the resampled ones (means and
    medians: rows a and b)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return {"mean_ratio": float(np.mean(a) / np.mean(b)), "median_ratio": float(np.median(a) / np.median(b)),
                "mean_interval": interval(means[0] / means[1]), "median_interval": interval(medians[0] / medians[1])}


def nan_result():
    return {"mean_ratio": math.nan, "mean_interval": (math.nan, math.nan), "median_ratio": math.nan,
            "median_interval": (math.nan, math.nan)}


def compare(errors, a, b, level, seed=SEED, resamples=RESAMPLES, medians=True, errors_b=None):
    """Solver a against solver b on the problems of `level` where both have an error: n, dropped (problems
    left out because a cell is empty), better (the fraction where a's error is lower than b's), mean_ratio and
    median_ratio (a over b) and their 95 % paired bootstrap intervals (mean_interval, median_interval; the
    latter NaN unless `medians`: the medians of the resamples take most of the time). With `errors_b`, b's
    errors are that file's, paired by problem index: the problems of the level that both files hold, in the
    order of `errors` (two runs on the same problems, say one of them on the first 500 of each level)."""
    va, vb = cells(errors, a, level), cells(errors if errors_b is None else errors_b, b, level)
    if errors_b is not None:
        position = {int(k): j for j, k in enumerate(errors_b["indices"][level])}
        ia = errors["indices"][level]
        common = [j for j, k in enumerate(ia) if int(k) in position]
        if not common:
            raise ValueError(f"{errors['path']} and {errors_b['path']} have no problem of level {level:g} in common")
        va, vb = va[common], vb[[position[int(ia[j])] for j in common]]
    both = ~np.isnan(va) & ~np.isnan(vb)
    va, vb = va[both], vb[both]
    r = {"level": level, "n": len(va), "dropped": int(np.count_nonzero(~both))}
    if not len(va):
        return {**r, "better": math.nan, **nan_result()}
    means, meds = resampled(np.random.default_rng(seed), resamples, (va, vb), medians)
    return {**r, "better": float(np.mean(va < vb)), **ratios(va, vb, means, meds)}


def unpaired(errors_a, errors_b, solver, level, seed=SEED, resamples=RESAMPLES):
    """`solver` in two files of independent problems at `level`: n_a, n_b, dropped_a, dropped_b (empty cells),
    mean_ratio and median_ratio (file a over file b) and their 95 % bootstrap intervals, each file resampled on
    its own."""
    va, vb = cells(errors_a, solver, level), cells(errors_b, solver, level)
    r = {"level": level, "n_a": int(np.count_nonzero(~np.isnan(va))), "n_b": int(np.count_nonzero(~np.isnan(vb))),
         "dropped_a": int(np.count_nonzero(np.isnan(va))), "dropped_b": int(np.count_nonzero(np.isnan(vb)))}
    va, vb = va[~np.isnan(va)], vb[~np.isnan(vb)]
    if not len(va) or not len(vb):
        return {**r, **nan_result()}
    rng = np.random.default_rng(seed)
    (mean_a,), (median_a,) = resampled(rng, resamples, (va,))
    (mean_b,), (median_b,) = resampled(rng, resamples, (vb,))
    return {**r, **ratios(va, vb, np.array([mean_a, mean_b]), np.array([median_a, median_b]))}


def verdict(interval):
    """"lower", "higher" or "level" for the interval of a ratio; "n/a" when there is none (no problems)."""
    lo, hi = interval
    if math.isnan(lo) or math.isnan(hi):
        return "n/a"
    return "lower" if hi < 1 else "higher" if lo > 1 else "level"


def ratio_text(r, key):
    lo, hi = r[key + "_interval"]
    return f"{key} ratio {r[key + '_ratio']:.3g} [{lo:.3g}, {hi:.3g}] ({verdict((lo, hi))})"


def describe(r, a):
    """One comparison of compare() as text: 'n = 2000, A better on 61 %, mean ratio 0.9 [0.85, 0.96] (lower),
    median ratio ...'; the dropped problems, where there are any."""
    dropped = f" ({r['dropped']} dropped: a cell empty)" if r["dropped"] else ""
    better = "n/a" if math.isnan(r["better"]) else f"{100 * r['better']:.3g} %"
    return (f"n = {r['n']}{dropped}, {a} better on {better}, {ratio_text(r, 'mean')}, "
            f"{ratio_text(r, 'median')}")


def same_axis(errors_a, errors_b):
    """ValueError unless the two files sweep the same axis (pairing needs the same problems)."""
    a, b = errors_a["meta"].get("swept"), errors_b["meta"].get("swept")
    if a != b:
        raise ValueError(f"{errors_a['path']} sweeps {a}, {errors_b['path']} {b}")


def common_levels(errors_a, errors_b):
    """The levels of a that b has too, in a's order; ValueError when there is none."""
    levels = [x for x in errors_a["levels"] if x in errors_b["levels"]]
    if not levels:
        raise ValueError(f"{errors_a['path']} and {errors_b['path']} have no level in common")
    return levels


def ratios_table(errors_a, errors_b, only=None):
    """The Markdown table of `ratios`: mean ratios of each shared solver, file a over file b, paired by index."""
    solvers = [s for s in errors_a["solvers"] if s in errors_b["solvers"]]
    if only is not None:
        unknown = [s for s in only if s not in solvers]
        if unknown:
            raise ValueError(f"{', '.join(unknown)} not in both {errors_a['path']} and {errors_b['path']}")
        solvers = only
    if not solvers:
        raise ValueError(f"{errors_a['path']} and {errors_b['path']} have no solver in common")
    levels = common_levels(errors_a, errors_b)
    swept = errors_a["meta"].get("swept", "level")
    lines = [f"| {swept} | " + " | ".join(solvers) + " |", "| --- |" + " --- |" * len(solvers)]
    for x in levels:
        cells = []
        for s in solvers:
            r = compare(errors_a, s, s, x, medians=False, errors_b=errors_b)
            cells.append(f"{r['mean_ratio']:.3g} ({verdict(r['mean_interval'])})")
        lines.append(f"| {x:g} | " + " | ".join(cells) + " |")
    return lines


def main(argv=None):
    parser = argparse.ArgumentParser(prog="paired", description="Paired comparisons on pnpbench errors files.")

    def error(message):
        print(f"paired: error: {message}", file=sys.stderr)
        sys.exit(2)

    parser.error = error
    sub = parser.add_subparsers(dest="command", required=True)
    c = sub.add_parser("compare", help="solver A against solver B, level by level")
    c.add_argument("file")
    c.add_argument("a")
    c.add_argument("b")
    c.add_argument("--b-file", help="B's errors from this file, paired with A's by problem index (the problems "
                   "both files hold)")
    u = sub.add_parser("unpaired", help="one solver in two files of independent problems")
    u.add_argument("file_a")
    u.add_argument("file_b")
    u.add_argument("solver")
    t = sub.add_parser("ratios", help="every shared solver in two files of the same problems, level by level")
    t.add_argument("file_a")
    t.add_argument("file_b")
    t.add_argument("--solvers", help="comma-separated solvers, in this order (default: every shared one)")
    t.error = error
    for p in (c, u):
        p.error = error
        p.add_argument("--level", type=float, help="only this level of the swept variable")
    args = parser.parse_args(argv)
    try:
        if args.command == "compare":
            errors = read_errors(args.file)
            errors_b = None if args.b_file is None else read_errors(args.b_file)
            if errors_b is not None:
                same_axis(errors, errors_b)
            levels = ([args.level] if args.level is not None else
                      list(errors["levels"]) if errors_b is None else common_levels(errors, errors_b))
            lines = [f"{errors['meta'].get('swept', 'level')} = {x:g}: "
                     f"{describe(compare(errors, args.a, args.b, x, errors_b=errors_b), args.a)}" for x in levels]
        elif args.command == "ratios":
            ea, eb = read_errors(args.file_a), read_errors(args.file_b)
            same_axis(ea, eb)
            lines = ratios_table(ea, eb, None if args.solvers is None else [s for s in args.solvers.split(",") if s])
        else:
            ea, eb = read_errors(args.file_a), read_errors(args.file_b)
            levels = common_levels(ea, eb) if args.level is None else [args.level]
            lines = []
            for x in levels:
                r = unpaired(ea, eb, args.solver, x)
                lines.append(f"{ea['meta'].get('swept', 'level')} = {x:g}: n = {r['n_a']} against {r['n_b']} "
                             f"(empty cells {r['dropped_a']} and {r['dropped_b']}), {ratio_text(r, 'mean')}, "
                             f"{ratio_text(r, 'median')}")
    except (OSError, ValueError) as e:
        error(e)
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
