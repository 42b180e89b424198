#!/usr/bin/python3
"""Accuracy against time: a max_iterations sweep's summary CSV (issue 37) as PNG and SVG.

    /usr/bin/python3 plots/plot_tradeoff.py results/tradeoff/*.csv [--out-dir DIR]

One figure per CSV, written beside it (or into --out-dir) as NAME.png and NAME.svg (plot_sweep.py, and so
`pnpbench reproduce`, draws a max_iterations sweep so too; --solvers A,B,... draws only those). x is the median time per solve (the ms_median column, log scale), y the mean 3D
error over the object diameter (err3d_mean, log scale) above and the failure rate below. Each robust
estimator (a solver whose rows have a `params` budget) is a curve over its max_iterations levels, its
fewest and most iterations labelled; every other solver (networks, non-robust solvers: their numbers do
not depend on the budget) is one point, at its error and the median of its median times over the levels.
A level with failures is a hollow marker (its mean is over the solved problems only), and a grey step line
joins the Pareto front of the points without failures: those that no faster one beats on mean error. A solver's
colour and marker are plot_sweep.py's (style_of). Needs matplotlib (Debian: python3-matplotlib).
"""

import argparse
import math
import statistics
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from summary_csv import by_solver, number, read_summary, swept_variable  # noqa: E402

REQUIRED = ("params", "max_iterations", "ms_median")


def curves(rows):
    """(robust, points): per robust estimator its (iterations, ms, mean, failure rate) by iterations; per other
    solver one (ms, mean, failure rate)."""
    robust, points = {}, {}
    for name, rs in by_solver(rows, "max_iterations").items():
        if any(r["params"] for r in rs):
            robust[name] = [(number(r["max_iterations"]), number(r["ms_median"]), number(r["err3d_mean"]),
                             number(r["failure_rate"])) for r in rs]
        else:
            times = [number(r["ms_median"]) for r in rs if math.isfinite(number(r["ms_median"]))]
            first = rs[0]
            points[name] = (statistics.median(times) if times else math.nan, number(first["err3d_mean"]),
                            number(first["failure_rate"]))
    return robust, points


def pareto(pairs):
    """The (ms, mean) pairs that no faster pair beats on the mean, by time."""
    front, best = [], math.inf
    for ms, mean in sorted(p for p in pairs if all(math.isfinite(v) and v > 0 for v in p)):
        if mean < best:
            front.append((ms, mean))
            best = mean
    return front


def title(rows):
    r = rows[0]
    return (f"accuracy against time: {r['preset']} scene, σ = {number(r['noise_px']):g} px, "
            f"{100 * number(r['outlier_ratio']):g} % outliers")


def draw(path, out_dir, rows=None, names=None):
    """Draws `path` (its rows, where already read) into out_dir (default: beside it); names: the solvers to
    draw (default: all). Returns the files written. A CSV that is not of a max_iterations sweep, or lacks the
    budget columns, is a ValueError."""
    from plot_sweep import chosen_solvers, save_figure, style_of  # as in every other figure

    rows = read_summary(path) if rows is None else rows
    missing = [c for c in REQUIRED if c not in rows[0]]
    if missing:
        raise ValueError(f"{path}: no column(s) {', '.join(missing)}: not written by a pnpbench with budgets")
    if swept_variable(rows) != "max_iterations":
        raise ValueError(f"{path}: swept over {swept_variable(rows)}, not max_iterations")
    chosen = chosen_solvers(path, rows, "max_iterations", names)
    robust, points = curves([r for rs in chosen.values() for r in rs])
    style = style_of(list(chosen))

    fig = plt.figure(figsize=(9, 7))
    grid = fig.add_gridspec(2, 1, height_ratios=[3, 1])
    top = fig.add_subplot(grid[0])
    low = fig.add_subplot(grid[1], sharex=top)
    for name, levels in robust.items():
        color, marker = style[name]
        its, ms, mean, fail = zip(*levels)
        top.plot(ms, mean, color=color, marker=marker, markersize=4, linewidth=1.4, label=name)
        failing = [k for k, f in enumerate(fail) if f > 0]
        top.plot([ms[k] for k in failing], [mean[k] for k in failing], linestyle="none", marker=marker,
                 markersize=6, markerfacecolor="white", markeredgecolor=color)
        low.plot(ms, [100 * f for f in fail], color=color, marker=marker, markersize=3, linewidth=1.0)
        for k in {0, len(levels) - 1}:
            if math.isfinite(ms[k]) and math.isfinite(mean[k]) and ms[k] > 0 and mean[k] > 0:
                top.annotate(f"{its[k]:g}", (ms[k], mean[k]), textcoords="offset points", xytext=(4, 4),
                             fontsize=7, color=color)
    for name, (ms, mean, fail) in points.items():
        color, marker = style[name]
        top.plot([ms], [mean], linestyle="none", color=color, marker=marker, markersize=8,
                 markerfacecolor=color if fail == 0 else "white", markeredgecolor="black",
                 label=f"{name} (no budget)")
        low.plot([ms], [100 * fail], linestyle="none", color=color, marker=marker, markersize=6,
                 markeredgecolor="black")
    front = pareto([(ms, mean) for levels in robust.values() for _, ms, mean, fail in levels if fail == 0] +
                   [(ms, mean) for ms, mean, fail in points.values() if fail == 0])
    if front:
        top.step(*zip(*front), where="post", color="grey", linestyle=":", linewidth=1.2,
                 label="Pareto front (no failures)")
    top.set_xscale("log")
    top.set_yscale("log")
    top.set_ylabel("mean 3D error / object diameter (log)")
    top.set_title(title(rows) + "\ncurves: max_iterations from fewest to most (labelled); hollow: with failures",
                  fontsize=9)
    top.grid(True, which="major", alpha=0.3)
    top.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    low.set_ylabel("failures (%)")
    low.set_xlabel("median time per solve (ms, log)")
    low.grid(True, which="major", alpha=0.3)
    fig.tight_layout()
    return save_figure(fig, path, out_dir)


def main(argv=None):
    parser = argparse.ArgumentParser(description="Draw max_iterations sweeps: accuracy against time.")
    parser.add_argument("csv", nargs="+", help="summary CSVs of max_iterations sweeps")
    parser.add_argument("--out-dir", help="folder for the figures (default: beside each CSV)")
    parser.add_argument("--solvers", type=lambda t: t.split(","), metavar="A,B,...",
                        help="draw only these solvers (default: every solver of the CSV)")
    args = parser.parse_args(argv)
    plt.rcParams["svg.hashsalt"] = "pnpbench"
    from plot_sweep import draw_each

    return draw_each(args.csv, "plot_tradeoff", lambda path: draw(path, args.out_dir, names=args.solvers))


if __name__ == "__main__":
    sys.exit(main())
