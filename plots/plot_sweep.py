#!/usr/bin/python3
"""Draw pnpbench summary CSVs (as `pnpbench sweep` and `pnpbench reproduce` write them) as PNG and SVG.

    /usr/bin/python3 plots/plot_sweep.py results/paper/*.csv [--out-dir DIR]

One figure per CSV, written beside it (or into --out-dir) as NAME.png and NAME.svg: x is the swept
variable (the one of noise_px and outlier_ratio that varies), y the 3D error over the object diameter,
linear on the left and log on the right; per solver the median as a line, the interquartile range as a
band and the mean dashed. A lower panel shows the failure rate where a solver failed at all. Columns are
looked up by name. Needs matplotlib (Debian: python3-matplotlib).
"""

import argparse
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from summary_csv import by_solver, number, read_summary, swept_variable  # noqa: E402

# The paper's panel titles, by the config name's prefix (experiments/paper/).
PANELS = [
    ("ransac_reference", "Comparison with RANSAC PnP (reference protocol)"),
    ("ransac", "Comparison with RANSAC PnP"),
    ("clustering", "Importance of correspondence clustering"),
    ("pvnet", "Comparison with PVNet's voting-based PnP"),
]
COLORS = ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f"]


def title_of(path, rows, variable):
    stem = os.path.splitext(os.path.basename(path))[0]
    title = stem
    for prefix, panel in PANELS:
        if stem.startswith(prefix):
            title = panel
            break
    sweep = "against noise" if variable == "noise_px" else "against outliers"
    r = rows[0]
    return f"{title}, {sweep}\n{stem}.csv: {r['preset']} preset, {r['corr_type']} correspondences"


def x_label(rows, variable):
    if variable == "noise_px":
        fixed = number(rows[0]["outlier_ratio"])
        return f"noise σ (px), at {100 * fixed:g} % outliers"
    fixed = number(rows[0]["noise_px"])
    return f"outlier ratio (fraction of all correspondences), at σ = {fixed:g} px"


def series(rs, variable, column):
    return [number(r[variable]) for r in rs], [number(r[column]) for r in rs]


def draw(path, out_dir):
    rows = read_summary(path)
    variable = swept_variable(rows)
    solvers = by_solver(rows, variable)
    failing = any(number(r["failure_rate"]) > 0 for r in rows)

    fig = plt.figure(figsize=(12, 5.8 if failing else 4.4))
    grid = fig.add_gridspec(2 if failing else 1, 2, height_ratios=[3, 1] if failing else [1])
    upper = [fig.add_subplot(grid[0, 0])]
    upper.append(fig.add_subplot(grid[0, 1], sharex=upper[0]))
    # The axes follow the medians and quartiles: a mean that a few wild poses blow up (RANSAC can return a
    # pose far off the object) would flatten every curve, so it is drawn as a triangle on the top edge.
    band_top = max([v for rs in solvers.values() for c in ("err3d_q75", "err3d_median")
                    for v in series(rs, variable, c)[1] if math.isfinite(v)] or [1.0])
    positive = [v for rs in solvers.values() for c in ("err3d_q25", "err3d_median")
                for v in series(rs, variable, c)[1] if math.isfinite(v) and v > 0]
    tops = [1.25 * band_top, 3 * band_top]
    for col, log in enumerate([False, True]):
        ax = upper[col]
        top = tops[col]
        clipped = False
        for i, (name, rs) in enumerate(solvers.items()):
            color = COLORS[i % len(COLORS)]
            x, median = series(rs, variable, "err3d_median")
            _, q25 = series(rs, variable, "err3d_q25")
            _, q75 = series(rs, variable, "err3d_q75")
            _, mean = series(rs, variable, "err3d_mean")
            ax.fill_between(x, q25, q75, color=color, alpha=0.18, linewidth=0)
            ax.plot(x, median, color=color, marker="o", markersize=3, linewidth=1.6, label=f"{name} median")
            ax.plot(x, [m if m <= top else math.nan for m in mean], color=color, linestyle="--", linewidth=1.0,
                    label=f"{name} mean")
            off = [(xi, m) for xi, m in zip(x, mean) if math.isfinite(m) and m > top]
            if off:
                clipped = True
                # Side by side where several solvers' means are off the axis at the same level.
                shift = (i - (len(solvers) - 1) / 2) * 0.012 * (max(x) - min(x))
                ax.plot([xi + shift for xi, _ in off], [top] * len(off), linestyle="none", marker="^", color=color,
                        markersize=7, clip_on=False)
        ax.set_ylabel("3D error / object diameter" + (" (log)" if log else ""))
        ax.grid(True, which="major", alpha=0.3)
        note = "; ▲ mean above the axis" if clipped else ""
        if log:
            ax.set_yscale("log")
            ax.set_ylim(bottom=0.5 * min(positive) if positive else None, top=top)
            ax.set_title("log scale" + note, fontsize=9)
        else:
            ax.set_ylim(bottom=0, top=top)
            ax.set_title("linear scale; band: interquartile range, dashed: mean" + note, fontsize=9)
        if not failing:
            ax.set_xlabel(x_label(rows, variable))
    upper[0].legend(fontsize=8, ncol=1, loc="upper left")

    if failing:
        ax = fig.add_subplot(grid[1, :], sharex=upper[0])
        for i, (name, rs) in enumerate(solvers.items()):
            x, rate = series(rs, variable, "failure_rate")
            if any(v > 0 for v in rate):
                ax.plot(x, [100 * v for v in rate], color=COLORS[i % len(COLORS)], marker=".", linewidth=1.2,
                        label=name)
        ax.set_ylabel("failures (%)")
        ax.set_ylim(bottom=0)
        ax.grid(True, alpha=0.3)
        ax.set_xlabel(x_label(rows, variable))
        ax.legend(fontsize=8, loc="upper left")

    fig.suptitle(title_of(path, rows, variable), fontsize=11)
    fig.tight_layout()
    stem = os.path.splitext(os.path.basename(path))[0]
    target = out_dir or os.path.dirname(path) or "."
    os.makedirs(target, exist_ok=True)
    written = []
    for ext in ("png", "svg"):
        out = os.path.join(target, f"{stem}.{ext}")
        # No date in the metadata and a fixed hash salt, so that the same CSV gives the same file. Written to
        # a temporary beside it, flushed and renamed into place: a failure never leaves half a figure.
        tmp = f"{out}.tmp.{os.getpid()}"
        try:
            with open(tmp, "wb") as f:
                fig.savefig(f, format=ext, dpi=110 if ext == "png" else None,
                            metadata={"Date": None} if ext == "svg" else {})
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, out)
        finally:
            if os.path.exists(tmp):
                os.remove(tmp)
        written.append(out)
    plt.close(fig)
    return written


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("csv", nargs="+", help="summary CSVs")
    parser.add_argument("--out-dir", help="folder for the figures (default: beside each CSV)")
    args = parser.parse_args()
    plt.rcParams["svg.hashsalt"] = "pnpbench"
    status = 0
    for path in args.csv:
        try:
            for out in draw(path, args.out_dir):
                print(f"plot_sweep: wrote {out}", file=sys.stderr)
        except (OSError, ValueError) as e:
            print(f"plot_sweep: error: {e}", file=sys.stderr)
            status = 1
    return status


if __name__ == "__main__":
    sys.exit(main())
