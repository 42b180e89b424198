#!/usr/bin/python3
"""Draw pnpbench summary CSVs (as `pnpbench sweep` and `pnpbench reproduce` write them) as PNG and SVG.

    /usr/bin/python3 plots/plot_sweep.py results/paper/*.csv [--out-dir DIR] [--solvers A,B,...]

One figure per CSV, written beside it (or into --out-dir) as NAME.png and NAME.svg: x is the swept
variable (the one of noise_px and outlier_ratio that varies), y the 3D error over the object diameter,
linear on the left and log on the right; per solver the median as a line, the interquartile range as a
band and the mean dashed. A lower panel shows the failure rate where a solver failed at all. One legend,
right of the panels, with one entry per solver. Where any solver returned the mirror pose of a planar target
(the `flipped` column), a last panel shows that fraction. A sweep over max_iterations is drawn as accuracy
against time instead (plot_tradeoff.py). Columns are looked up by name. Needs matplotlib (Debian:
python3-matplotlib).

--solvers draws only the solvers named, in that order (each must be in at least one of the CSVs; a CSV
with none of them is an error for that file). A solver's colour and marker follow its name, not its
position (style_of), so it keeps them across figures. A solver whose median coincides with an earlier
one's at every level (within COINCIDE, relative) is marked "(= OTHER)" in the legend, and the two draw
alternating dashes and markers so that neither hides the other. The linear panel leaves out a solver far
above all the others (FAR_OFF) and marks its medians above the axis with a hollow triangle; the log
panel shows every solver whole.
"""

import argparse
import math
import os
import sys
import zlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

from summary_csv import by_solver, number, read_summary, swept_variable  # noqa: E402

# The paper's panel titles, by the config name's prefix (experiments/paper/).
PANELS = [
    ("ransac_reference", "Comparison with RANSAC PnP (reference protocol)"),
    ("ransac", "Comparison with RANSAC PnP"),
    ("clustering", "Importance of correspondence clustering"),
    ("pvnet", "Comparison with PVNet's voting-based PnP"),
]
# 24 styles, one colour each: tab10 (slots 0-9), tab20's light shades in the same hue order (slot k + 10 is
# slot k's hue, lighter) and four dark extras (20-23). The markers cycle with a period of 7, prime to 10, so
# that a colour and its lighter shade never share a marker either.
COLORS = ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22",
          "#17becf",
          "#aec7e8", "#ff9896", "#98df8a", "#ffbb78", "#c5b0d5", "#c49c94", "#f7b6d2", "#c7c7c7", "#dbdb8d",
          "#9edae5",
          "#393b79", "#000000", "#843c39", "#7b4173"]
MARKERS = ["o", "s", "^", "D", "v", "P", "X"]
STYLES = [(c, MARKERS[i % len(MARKERS)]) for i, c in enumerate(COLORS)]
# The slot of each solver pnpbench knows, so that it has the same style in every figure: the paper's
# solvers first (net-grouped, ransac-epnp and ransac-p3p keep the blue, red and green they had in the
# paper's figures), NAME+lm in NAME's lighter shade. Append only: a change re-colours published figures.
_BASES = ["net-grouped", "ransac-epnp", "ransac-p3p", "net-ungrouped", "net-ungrouped-wide", "magsac",
          "pvnet-uncertainty", "epnp-all", "pvnet-voting", "opengv-p3p"]
KNOWN_SOLVERS = {**{name: i for i, name in enumerate(_BASES)},
                 **{f"{name}+lm": i + 10 for i, name in enumerate(_BASES)},
                 "hybrid-lm": 21, "ransac-epnp-tuned": 23}
# Medians within 2 % of each other at every level, or both below 1e-4 of the largest value drawn (exact to
# rounding, as without noise), draw as one line.
COINCIDE = 0.02
EXACT = 1e-4
FAR_OFF = 4.0  # a solver peaking at more than 4 times the next one's peak is left off the linear panel


def style_of(names):
    """The (colour, marker) of each name: a known solver's slot (KNOWN_SOLVERS), another name's by a hash
    of the name (crc32, the same in every run); where that slot is taken in this figure, the next free one.
    Distinct for up to len(STYLES) names; beyond that the styles repeat."""
    taken, slots = set(), {}
    known = [n for n in names if n in KNOWN_SOLVERS]
    for name in known + [n for n in names if n not in KNOWN_SOLVERS]:
        slot = KNOWN_SOLVERS.get(name, zlib.crc32(name.encode()) % len(STYLES))
        for probe in range(len(STYLES)):
            if (slot + probe) % len(STYLES) not in taken:
                slot = (slot + probe) % len(STYLES)
                break
        taken.add(slot)
        slots[name] = slot
    return {name: STYLES[slots[name]] for name in names}


def coincident(curves, tolerance=COINCIDE, exact=EXACT):
    """For each curve (name: (x, y)) equal to an earlier one at every x, within `tolerance` (relative) or
    with both below `exact` times the largest y of all the curves (NaN equals NaN): that earlier one's
    name. Curves join the first earlier one they equal."""
    floor = exact * max([abs(v) for _, y in curves.values() for v in y if math.isfinite(v)] or [0.0])

    def close(a, b):
        if math.isnan(a) or math.isnan(b):
            return math.isnan(a) and math.isnan(b)
        return abs(a - b) <= tolerance * max(abs(a), abs(b)) or max(abs(a), abs(b)) <= floor

    leaders, same = [], {}
    for name, (x, y) in curves.items():
        for lead in leaders:
            lx, ly = curves[lead]
            if lx == x and all(close(a, b) for a, b in zip(y, ly)):
                same[name] = lead
                break
        else:
            leaders.append(name)
    return same


def turns(names, same):
    """Each name's (position, size) in its group of coinciding curves (same: as coincident returns)."""
    groups = {}
    for name in names:
        groups.setdefault(same.get(name, name), []).append(name)
    return {n: (k, len(g)) for g in groups.values() for k, n in enumerate(g)}


def plot_in_turns(ax, x, y, turn, dash=4.0, **style):
    """Plots a curve that may coincide with others (turn: its (position, size) in their group): the first
    drawn whole, each other one in its own share of a dash period on top of it, the markers taking turns,
    so that every member shows along the line."""
    k, g = turn
    linestyle = "-" if k == 0 else ((g - k) * dash, (dash, (g - 1) * dash))
    ax.plot(x, y, linestyle=linestyle, markevery=(k, g) if g > 1 else None, **style)


def far_off(peaks, factor=FAR_OFF):
    """The names (of name: peak) above the lowest gap in the upper half of the peaks where a peak is more
    than `factor` times the next lower (positive) one: at most half of the solvers are left off."""
    order = sorted(peaks, key=lambda n: -peaks[n])
    cut = 0
    for i in range(len(order) // 2):
        if peaks[order[i + 1]] > 0 and peaks[order[i]] > factor * peaks[order[i + 1]]:
            cut = i + 1
    return set(order[:cut])


def title_of(path, rows, variable):
    stem = os.path.splitext(os.path.basename(path))[0]
    title = stem
    for prefix, panel in PANELS:
        if stem.startswith(prefix):
            title = panel
            break
    sweep = "against noise" if variable == "noise_px" else "against outliers"
    r = rows[0]
    return f"{title}, {sweep}\n{stem}.csv: scene {r['preset']}, {r['corr_type']} correspondences"


def x_label(rows, variable):
    if variable == "cluster_size":
        return (f"correspondences per keypoint, at σ = {number(rows[0]['noise_px']):g} px and "
                f"{100 * number(rows[0]['outlier_ratio']):g} % outliers")
    if variable == "noise_px":
        fixed = number(rows[0]["outlier_ratio"])
        return f"noise σ (px), at {100 * fixed:g} % outliers"
    fixed = number(rows[0]["noise_px"])
    return f"outlier ratio (fraction of all correspondences), at σ = {fixed:g} px"


def series(rs, variable, column):
    return [number(r[variable]) for r in rs], [number(r[column]) for r in rs]


def finite(values):
    return [v for v in values if math.isfinite(v)]


def chosen_solvers(path, rows, variable, names):
    """The rows of each solver to draw: all, in CSV order, or those of `names` that the CSV has, in that
    order (an error where it has none of them)."""
    solvers = by_solver(rows, variable)
    if names is None:
        return solvers
    chosen = {n: solvers[n] for n in names if n in solvers}
    if not chosen:
        raise ValueError(f"{path}: none of the --solvers ({', '.join(names)}) is in it "
                         f"(it has {', '.join(solvers)})")
    return chosen


def draw(path, out_dir, names=None, rows=None):
    """Draws `path` (its rows, where already read) into out_dir (default: beside it); names: the solvers
    to draw (default: all). Returns the files written."""
    rows = read_summary(path) if rows is None else rows
    variable = swept_variable(rows)
    if variable == "max_iterations":  # accuracy against time (plot_tradeoff.py)
        import plot_tradeoff

        return plot_tradeoff.draw(path, out_dir, rows, names)
    solvers = chosen_solvers(path, rows, variable, names)
    failing = any(number(r["failure_rate"]) > 0 for rs in solvers.values() for r in rs)
    # A planar scene's `flipped` column (empty or nan elsewhere, absent in older CSVs): a panel of its own
    # where any solver returned a mirror pose.
    flipping = any(number(r.get("flipped") or "") > 0 for rs in solvers.values() for r in rs)  # nan > 0 is false
    lower = (["failure_rate"] if failing else []) + (["flipped"] if flipping else [])
    style = style_of(list(solvers))
    same = coincident({name: series(rs, variable, "err3d_median") for name, rs in solvers.items()})
    member = turns(solvers, same)

    fig = plt.figure(figsize=(12, 4.4 + 1.4 * len(lower)))
    grid = fig.add_gridspec(1 + len(lower), 2, height_ratios=[3] + [1] * len(lower))
    upper = [fig.add_subplot(grid[0, 0])]
    upper.append(fig.add_subplot(grid[0, 1], sharex=upper[0]))
    # The axes follow the medians and quartiles: a mean that a few wild poses blow up (RANSAC can return a
    # pose far off the object) would flatten every curve, so it is drawn as a triangle on the top edge. On
    # the linear panel a solver far above all the others (a non-robust one among robust ones) would do the
    # same to the medians: the axis leaves it out and its medians above it are hollow triangles.
    peaks = {name: max(finite(series(rs, variable, "err3d_q75")[1] + series(rs, variable, "err3d_median")[1])
                       or [0.0]) for name, rs in solvers.items()}
    off_linear = far_off(peaks)
    band_top = max(peaks.values()) or 1.0
    linear_top = max([p for n, p in peaks.items() if n not in off_linear]) or band_top
    positive = [v for rs in solvers.values() for c in ("err3d_q25", "err3d_median")
                for v in series(rs, variable, c)[1] if math.isfinite(v) and v > 0]
    tops = [1.25 * linear_top, 3 * band_top]
    for col, log in enumerate([False, True]):
        ax = upper[col]
        top = tops[col]
        marks = []  # (name, x of the means above the axis, x of the medians above the axis)
        for name, rs in solvers.items():
            color, marker = style[name]
            x, median = series(rs, variable, "err3d_median")
            _, q25 = series(rs, variable, "err3d_q25")
            _, q75 = series(rs, variable, "err3d_q75")
            _, mean = series(rs, variable, "err3d_mean")
            ax.fill_between(x, q25, q75, color=color, alpha=0.18, linewidth=0)
            plot_in_turns(ax, x, median, member[name], color=color, marker=marker, markersize=4, linewidth=1.6)
            ax.plot(x, [m if m <= top else math.nan for m in mean], color=color, linestyle="--", linewidth=1.0)
            high = [xi for xi, m in zip(x, median) if math.isfinite(m) and m > top]
            wild = [xi for xi, m in zip(x, mean) if math.isfinite(m) and m > top and xi not in high]
            if high or wild:
                marks.append((name, wild, high))
        # Side by side where several solvers are off the axis at the same level, within 6 % of the x range
        # and without widening the axis.
        x_lim = ax.get_xlim()
        x_all = [number(r[variable]) for rs in solvers.values() for r in rs]
        step = min(0.012, 0.06 / max(len(marks) - 1, 1)) * (max(x_all) - min(x_all))
        for j, (name, wild, high) in enumerate(marks):
            color, _ = style[name]
            shift = (j - (len(marks) - 1) / 2) * step
            if wild:
                ax.plot([xi + shift for xi in wild], [top] * len(wild), linestyle="none", marker="^", color=color,
                        markersize=7, clip_on=False)
            if high:
                ax.plot([xi + shift for xi in high], [top] * len(high), linestyle="none", marker="^",
                        markerfacecolor="white", markeredgecolor=color, markeredgewidth=1.4, markersize=7,
                        clip_on=False)
        ax.set_xlim(x_lim)
        ax.set_ylabel("3D error / object diameter" + (" (log)" if log else ""))
        ax.grid(True, which="major", alpha=0.3)
        note = "; ▲ mean above the axis" if any(w for _, w, _ in marks) else ""
        note += "; △ median above the axis" if any(h for _, _, h in marks) else ""
        if log:
            ax.set_yscale("log")
            ax.set_ylim(bottom=0.5 * min(positive) if positive else None, top=top)
            ax.set_title("log scale" + note, fontsize=9)
        else:
            ax.set_ylim(bottom=0, top=top)
            ax.set_title("linear scale" + note, fontsize=9)
        if not lower:
            ax.set_xlabel(x_label(rows, variable))

    labels = {"failure_rate": "failures (%)", "flipped": "flipped poses (%\nof the solved)"}
    for row, column in enumerate(lower, start=1):
        ax = fig.add_subplot(grid[row, :], sharex=upper[0])
        rates = {name: series(rs, variable, column) for name, rs in solvers.items()}
        rates = {name: (x, [100 * v for v in rate]) for name, (x, rate) in rates.items()
                 if any(v > 0 for v in rate)}
        rate_turns = turns(rates, coincident(rates))
        for name, (x, rate) in rates.items():
            color, marker = style[name]
            plot_in_turns(ax, x, rate, rate_turns[name], color=color, marker=marker, markersize=3, linewidth=1.2)
        ax.set_ylabel(labels[column], fontsize=9 if column == "flipped" else None)
        ax.set_ylim(bottom=0)
        ax.grid(True, alpha=0.3)
        if row == len(lower):
            ax.set_xlabel(x_label(rows, variable))

    fig.suptitle(title_of(path, rows, variable), fontsize=11)
    # One legend entry per solver, right of the panels: measured first, the figure made taller where the
    # entries need it, the panels laid out in what is left of the width.
    handles = [Line2D([], [], color=style[n][0], marker=style[n][1], markersize=5, linewidth=1.6,
                      label=n + (f" (= {same[n]})" if n in same else "")) for n in solvers]
    legend = fig.legend(handles=handles, loc="center left", bbox_to_anchor=(0.0, 0.5), fontsize=8,
                        frameon=False, handlelength=2.2, title_fontsize=8, alignment="left",
                        title="line: median, band: interquartile\nrange, dashed: mean")
    fig.canvas.draw()
    box = legend.get_window_extent()
    width, height = fig.get_size_inches()
    needed = box.height / fig.dpi + 0.6  # with room above and below
    if needed > height:
        fig.set_size_inches(width, needed)
        height = needed
    legend_width = box.width / fig.dpi / width
    fig.tight_layout(rect=(0, 0, 1 - legend_width - 0.01, 1))
    legend.set_bbox_to_anchor((1 - legend_width - 0.005, 0.5), transform=fig.transFigure)
    return save_figure(fig, path, out_dir)


def save_figure(fig, path, out_dir):
    """Writes `fig` as STEM.png and STEM.svg of the CSV `path`, into out_dir (default: beside it), closes it
    and returns the files written."""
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


def solver_list(text):
    names = list(dict.fromkeys(n.strip() for n in text.split(",") if n.strip()))
    if not names:
        raise argparse.ArgumentTypeError("expected a comma-separated list of solver names")
    return names


def main(argv=None):
    parser = argparse.ArgumentParser(prog="plot_sweep", description=__doc__.split("\n\n")[0])

    def usage_error(message):
        print(f"plot_sweep: error: {message}", file=sys.stderr)
        sys.exit(2)

    parser.error = usage_error
    parser.add_argument("csv", nargs="+", help="summary CSVs")
    parser.add_argument("--out-dir", help="folder for the figures (default: beside each CSV)")
    parser.add_argument("--solvers", type=solver_list, metavar="A,B,...",
                        help="draw only these solvers, in this order (default: every solver, in CSV order)")
    args = parser.parse_args(argv)
    plt.rcParams["svg.hashsalt"] = "pnpbench"
    read = {}
    for path in args.csv:
        try:
            read[path] = read_summary(path)
        except (OSError, ValueError) as e:
            read[path] = e
    if args.solvers:
        has = {p: list(dict.fromkeys(r["solver"] for r in rows)) for p, rows in read.items()
               if not isinstance(rows, Exception)}
        known = {n for names in has.values() for n in names}
        unknown = [n for n in args.solvers if n not in known]
        if unknown and has:
            listing = "; ".join(f"{p} has {', '.join(names)}" for p, names in has.items())
            usage_error(f"--solvers: no solver {', '.join(repr(n) for n in unknown)} in "
                        f"{'the CSV' if len(has) == 1 else 'any of the CSVs'} ({listing})")

    def draw_read(path):
        if isinstance(read[path], Exception):
            raise read[path]
        return draw(path, args.out_dir, args.solvers, read[path])

    return draw_each(args.csv, "plot_sweep", draw_read)


def draw_each(paths, prog, draw_one):
    """Draws each CSV by draw_one(path), which returns the files it wrote, naming each file and each error
    (an OSError or ValueError, the other CSVs still drawn) on stderr; returns the exit status."""
    status = 0
    for path in paths:
        try:
            for out in draw_one(path):
                print(f"{prog}: wrote {out}", file=sys.stderr)
        except (OSError, ValueError) as e:
            print(f"{prog}: error: {e}", file=sys.stderr)
            status = 1
    return status


if __name__ == "__main__":
    sys.exit(main())
