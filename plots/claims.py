#!/usr/bin/python3
"""Check the paper's claims (PROTOCOL.md, "The paper's claims to check") on pnpbench's figure CSVs.

    python3 plots/claims.py results/paper

Prints a Markdown table, one row per claim: the claim, what the CSVs of `pnpbench reproduce` measured
(ratios, crossover levels), and a verdict. A solver missing from a CSV (say, a network whose weights are
not shipped) makes its claims "not measured"; nothing is assumed in its place. Needs only the standard
library. Columns are looked up by name.

Definitions. The error is err3d over the object diameter; "median" and "mean" are over the 2000 problems of a
level. The crossover of A against B is the smallest level from which A's error stays below B's at every
higher level of the sweep; "none" when A is not below B at the last level.
"""

import math
import os
import statistics
import sys

from summary_csv import by_solver, read_summary, swept_variable

# "About the same": the median of the per-level error ratios within this factor of 1; "roughly" within ROUGHLY.
SAME = 1.10
ROUGHLY = 1.5
# "Much more accurate": the other's error at the sweep's end at least this many times the network's.
MUCH = 1.5
# "Clearly more accurate": lower at every level, and by at least this factor at the median level.
CLEARLY = 1.10


def load(directory, name):
    path = os.path.join(directory, name + ".csv")
    if not os.path.exists(path):
        return None
    rows = read_summary(path)
    variable = swept_variable(rows)
    return {"variable": variable, "solvers": by_solver(rows, variable), "name": name, "path": path}


def number(fig, row, column):
    try:
        return float(row[column])
    except ValueError:
        raise ValueError(f"{fig['path']}: {row['solver']}: {column} '{row[column]}' is not a number") from None


def curve(fig, solver, column="err3d_median"):
    if fig is None or solver not in fig["solvers"]:
        return None
    return [(number(fig, r, fig["variable"]), number(fig, r, column)) for r in fig["solvers"][solver]]


def best_of(fig, solvers, column="err3d_median"):
    """The per-level minimum over `solvers` (those present), and which were present."""
    curves = {s: curve(fig, s, column) for s in solvers}
    curves = {s: c for s, c in curves.items() if c}
    if not curves:
        return None, []
    first = next(iter(curves.values()))
    for c in curves.values():
        paired(first, c)  # the same levels, or an error
    best = [(x, min(c[i][1] for c in curves.values())) for i, (x, _) in enumerate(first)]
    return best, list(curves)


def paired(a, b):
    """[(x, va, vb)] for two curves of one sweep, level by level. Curves over different levels (a solver
    missing a level, rows out of order) are an error, never paired by position."""
    xa, xb = [x for x, _ in a], [x for x, _ in b]
    if xa != xb:
        raise ValueError(f"curves over different levels ({', '.join(f'{x:g}' for x in xa)} against "
                         f"{', '.join(f'{x:g}' for x in xb)})")
    return [(x, va, vb) for (x, va), (_, vb) in zip(a, b)]


def crossover(a, b):
    """Smallest x from which a < b at every higher level; None when a >= b at the last level."""
    x_cross = None
    for x, va, vb in reversed(paired(a, b)):
        if va < vb:
            x_cross = x
        else:
            break
    return x_cross


def ratio_at(a, b, x):
    for xa, va, vb in paired(a, b):
        if xa == x:
            return vb / va if va > 0 else math.inf
    return math.nan


def unit(fig):
    return " px" if fig["variable"] == "noise_px" else ""


def lvl(fig, x):
    if x is None:
        return "none"
    name = "σ" if fig["variable"] == "noise_px" else "r"
    return f"{name} = {x:g}{unit(fig)}"


def f3(v):
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "n/a"
    if v == math.inf:
        return "∞"
    return f"{v:.3g}"


def missing(fig, name, solvers):
    if fig is None:
        return f"not measured: {name}.csv missing"
    gone = [s for s in solvers if s not in fig["solvers"]]
    if gone:
        return f"not measured: {', '.join(gone)} not in {name}.csv (could not be made; see the note above)"
    return None


def claim1(d):
    parts, medians, above, levels, failures = [], [], 0, 0, []
    for name in ("ransac_noise", "ransac_outliers", "ransac_reference_noise", "ransac_reference_outliers"):
        fig = load(d, name)
        if missing(fig, name, ["ransac-epnp", "ransac-p3p"]):
            continue
        e, p = curve(fig, "ransac-epnp"), curve(fig, "ransac-p3p")
        # Noise 0 is left out: both are at rounding level (1e-7) there and their ratio means nothing.
        ratios = [vp / ve for _, ve, vp in paired(e, p) if ve > 1e-5]
        above += sum(1 for r in ratios if r > 1)
        levels += len(ratios)
        em, pm = curve(fig, "ransac-epnp", "err3d_mean"), curve(fig, "ransac-p3p", "err3d_mean")
        fe = max(float(r["failure_rate"]) for r in fig["solvers"]["ransac-epnp"])
        fp = max(float(r["failure_rate"]) for r in fig["solvers"]["ransac-p3p"])
        failures.append((fe, fp))
        med = statistics.median(ratios)
        medians.append(med)
        wild = max(v for _, v in em + pm)
        parts.append(
            f"{name}: P3P/EPnP median-error ratio {f3(med)} (median over the levels; range {f3(min(ratios))}–"
            f"{f3(max(ratios))}); most failures EPnP {100 * fe:.1f} %, P3P {100 * fp:.1f} %"
            + (f"; means up to {f3(wild)} (rare wild poses)" if wild > 1 else ""))
    if not parts:
        return "not measured", "not measured"
    m = statistics.median(medians)
    fail_txt = ""
    if max(fe for fe, _ in failures) > max(fp for _, fp in failures):
        fail_txt = "; EPnP fails more often at high outlier ratios"
    if m <= SAME:
        verdict = f"**holds**: P3P/EPnP error ratio {f3(m)} (median over sweeps){fail_txt}"
    elif m <= ROUGHLY:
        better = "EPnP" if m > 1 else "P3P"
        verdict = (f"**roughly**: the same shape and order of magnitude, but {better}'s median error is lower at "
                   f"{above if m > 1 else levels - above} of {levels} levels (P3P/EPnP ×{f3(m)}){fail_txt}")
    else:
        verdict = f"**does not hold**: P3P/EPnP error ratio ×{f3(m)}"
    return "<br>".join(parts), verdict


def net_vs(d, name, net, others, low_levels):
    """Measured text, and (low_ok, cross_median, cross_mean, end_ratio) for `net` against the best of `others`."""
    fig = load(d, name)
    why = missing(fig, name, [net] + others[:1])
    if why and (fig is None or net not in fig["solvers"] or not any(o in fig["solvers"] for o in others)):
        return why, None
    best, present = best_of(fig, others)
    best_mean, _ = best_of(fig, others, "err3d_mean")
    n, n_mean = curve(fig, net), curve(fig, net, "err3d_mean")
    low = [(x, vn, vb) for x, vn, vb in paired(n, best) if x in low_levels]
    low_ok = all(vb < vn for _, vn, vb in low)
    c_med, c_mean = crossover(n, best), crossover(n_mean, best_mean)
    end = n[-1][0]
    end_ratio = ratio_at(n, best, end)
    low_txt = "; ".join(f"{lvl(fig, x)}: best of {'/'.join(present)} {f3(vb)} vs {net} {f3(vn)}"
                        for x, vn, vb in low)
    text = (f"{name} (median error): {low_txt}; {net} lower from {lvl(fig, c_med)} on (on the mean: "
            f"{lvl(fig, c_mean)}); at {lvl(fig, end)} the best other is ×{f3(end_ratio)} the network's")
    low_max = max(x for x, _, _ in low) if low else 0
    return text, (low_ok, c_med, c_mean, end_ratio, f"σ ≤ {low_max:g} px" if low_max > 0 else "σ = 0",
                  lvl(fig, end))


def claim2(d):
    t1, r1 = net_vs(d, "ransac_noise", "net-grouped", ["ransac-epnp", "ransac-p3p"], [0, 1])
    t2, r2 = net_vs(d, "ransac_outliers", "net-grouped", ["ransac-epnp", "ransac-p3p"], [0])
    if r1 is None:
        return t1, "not measured"
    low_ok, c_med, _, end_ratio, low, end = r1
    if low_ok and c_med is not None and end_ratio >= MUCH:
        verdict = (f"**holds**: RANSAC better at {low}, the network from σ = {c_med:g} px, "
                   f"×{f3(end_ratio)} at {end}")
    elif c_med is not None:
        verdict = (f"**partly**: the network wins from σ = {c_med:g} px (×{f3(end_ratio)} at {end})"
                   + ("" if low_ok else ", but RANSAC is not better at the lowest noise"))
    else:
        verdict = f"**does not hold**: the network does not overtake RANSAC by {end}"
    return t1 + ("<br>" + t2 if r2 else ""), verdict


def claim3(d):
    parts, verdicts = [], []
    for name in ("clustering_noise", "clustering_outliers"):
        fig = load(d, name)
        g = curve(fig, "net-grouped")
        if g is None:
            parts.append(missing(fig, name, ["net-grouped"]))
            continue
        for other in ("net-ungrouped", "net-ungrouped-wide"):
            u = curve(fig, other)
            if u is None:
                parts.append(f"{name}: {other} not measured")
                continue
            ratios = [vu / vg for _, vg, vu in paired(g, u) if vg > 0]
            wins = sum(1 for _, vg, vu in paired(g, u) if vg < vu)
            med = statistics.median(ratios)
            verdicts.append((wins, len(g), med))
            parts.append(f"{name}: {other}/grouped median error ratio {f3(med)} (range {f3(min(ratios))}–"
                         f"{f3(max(ratios))}); grouped lower at {wins} of {len(g)} levels")
    if not verdicts:
        return "<br>".join(p for p in parts if p) or "not measured", "not measured"
    wins = sum(w for w, _, _ in verdicts)
    levels = sum(n for _, n, _ in verdicts)
    lowest = min(m for _, _, m in verdicts)
    if wins == levels and lowest >= CLEARLY:
        verdict = f"**holds**: grouped lower at every level against both ablations (median ratio ≥ ×{f3(lowest)})"
    elif wins >= 0.9 * levels and lowest >= CLEARLY:
        verdict = (f"**holds** at {wins} of {levels} levels (sweeps × ablations); median ratios ×{f3(lowest)} "
                   "or more")
    elif wins > levels / 2:
        verdict = f"**partly**: grouped lower at {wins} of {levels} levels"
    else:
        verdict = f"**does not hold**: grouped lower at only {wins} of {levels} levels"
    return "<br>".join(parts), verdict


def claim4(d):
    t1, r1 = net_vs(d, "pvnet_noise", "net-grouped", ["pvnet-voting", "pvnet-uncertainty"], [0, 1])
    t2, r2 = net_vs(d, "pvnet_outliers", "net-grouped", ["pvnet-voting", "pvnet-uncertainty"], [0])
    if r1 is None:
        return t1, "not measured"
    low_ok, c_med, _, end_ratio, low, end = r1
    if low_ok and c_med is not None:
        verdict = f"**holds**: voting better at {low}, the network from σ = {c_med:g} px"
    elif c_med is not None:
        verdict = f"**partly**: the network wins from σ = {c_med:g} px, but voting is not better at {low}"
    else:
        verdict = f"**does not hold**: the network does not overtake voting by {end}"
    return t1 + ("<br>" + t2 if r2 else ""), verdict


def ms(d, name, solver):
    fig = load(d, name)
    if fig is None or solver not in fig["solvers"]:
        return None
    return statistics.mean(float(r["ms_per_solve"]) for r in fig["solvers"][solver])


def claim5(d):
    vals = {s: ms(d, f, s) for f, s in (("ransac_noise", "net-grouped"), ("pvnet_noise", "pvnet-voting"),
                                        ("ransac_noise", "ransac-epnp"), ("ransac_noise", "ransac-p3p"))}
    text = "; ".join(f"{s} {f3(v)} ms" if v is not None else f"{s} not measured" for s, v in vals.items())
    text = ("ms_per_solve averaged over the noise sweep's levels (CPU, 2 cores, as the runs that made the rows "
            "measured it, cached rows included; batched inference for the network; no image pipeline, no GPU): " + text)
    n, v, e = vals["net-grouped"], vals["pvnet-voting"], vals["ransac-epnp"]
    if n is None:
        return text, "not measured (the network's time is missing); not a like-for-like test in any case"
    order = n < v and n < e if v is not None and e is not None else None
    verdict = ("**not tested as stated** (the paper times a GPU image pipeline); on pnpbench's CPU solves the "
               + ("network is the fastest, as in the paper" if order else "ordering differs from the paper's"))
    return text, verdict


CLAIMS = [
    ("RANSAC-EPnP and RANSAC-P3P perform about the same.", claim1),
    ("Both are more accurate than the learned network at very low noise; the network is much more accurate "
     "and robust once noise grows.", claim2),
    ("The grouped network is clearly more accurate than the ungrouped max-pool one.", claim3),
    ("With point-to-vector correspondences, PVNet's voting-based PnP wins at low noise and the network wins "
     "as noise grows.", claim4),
    ("In the image pipeline the learned fusion takes 8 ms against 26 ms for PVNet's voting and 20 ms for "
     "SegDriven's RANSAC.", claim5),
]


def main():
    d = sys.argv[1] if len(sys.argv) > 1 else "results/paper"
    if not os.path.isdir(d):
        print(f"claims: error: {d}: no such directory", file=sys.stderr)
        return 2
    # Every claim is checked before anything is printed: an error leaves no half table on stdout.
    lines = ["| # | The paper's claim | What pnpbench measured | Verdict |", "|---|---|---|---|"]
    for i, (claim, check) in enumerate(CLAIMS, 1):
        try:
            measured, verdict = check(d)
        except (OSError, ValueError, KeyError) as e:
            print(f"claims: error: {e}", file=sys.stderr)
            return 1
        lines.append(f"| {i} | {claim} | {measured} | {verdict} |")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
