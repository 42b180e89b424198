#!/usr/bin/python3
"""Check the paper's claims (docs/protocol.md, "What the paper claims") on pnpbench's figure CSVs.

    python3 plots/claims.py results/paper
    python3 plots/claims.py results/family --prefix family --net net-grouped --against epnp-all,sqpnp,magsac,...

Prints a Markdown table, one row per claim (claim 2: one per preset, paper and reference): the claim, what the
CSVs of `pnpbench reproduce` measured (ratios, crossover levels, paired comparisons), and a verdict. A solver
missing from a CSV (say, a network whose weights are not shipped) makes its claims "not measured"; nothing is
assumed in its place. Needs only the standard library, and numpy where a per-problem errors file is there.
With --prefix, claim 2 alone on other sweeps: PREFIX_noise.csv and PREFIX_outliers.csv of the directory (with their
errors files where they are beside them), --net in the network's place against the best of the --against solvers
at each level, on the mean and on the median (say, the network against the envelope of a whole family of classical
solvers; claim 2's "much more accurate" asks the same factor MUCH at the noise sweep's end).
Columns are looked up by name.

Definitions. The error is err3d over the object diameter; "mean" and "median" are over the problems of a level
(2000 in results/paper) that the failure policy keeps. Claims 1 to 4 are decided on the mean error (the
paper's curves are means); the verdict the median error gives is reported beside it, with a note where the two
disagree. The crossover of A against B is the smallest level from which A's error stays below B's at every
higher level of the sweep; "none" when A is not below B at the last level. "Best of" is the better of the
other solvers at each level.

Intervals. Where the per-problem errors file NAME.errors.csv (or NAME.errors.csv.xz) is beside NAME.csv, the
levels a claim speaks of come with paired comparisons on their problems (plots/paired.py: seed 2020, 10 000
bootstrap resamples, the problems where both solvers have an error). The word of a comparison of A with B is
that of the 95 % interval of mean(A)/mean(B): "lower" below 1, "higher" above 1, "level" when it contains 1.
Claims 2 and 4: at the low levels, at both crossovers and at the sweep's end, the network against the solver
with the lowest mean error at that level, each with the fraction of problems on which the network is better and
the mean and median ratios with their intervals. Claims 1 and 3: the words counted over every level they count
(EPnP against P3P, grouped against each ablation). The errors file must be of the run of the CSV (each solver's
mean and median over its non-empty cells equal to its err3d_mean and err3d_median within 1e-6, relative), else
it is an error. Without the file the measured text says "intervals not measured" and no interval is given. The
intervals do not change the verdicts.
"""

import argparse
import functools
import math
import os
import statistics
import sys

from summary_csv import by_solver, read_summary, swept_variable

try:
    import paired
except ImportError:  # numpy missing: only an errors file needs it
    paired = None

# "About the same": the median of the per-level error ratios within this factor of 1; "roughly" within ROUGHLY.
SAME = 1.10
ROUGHLY = 1.5
# "Much more accurate": the other's error at the sweep's end at least this many times the network's.
MUCH = 1.5
# "Clearly more accurate": lower at every level, and by at least this factor at the median level.
CLEARLY = 1.10
COLUMNS = ("err3d_mean", "err3d_median")


@functools.lru_cache(maxsize=None)
def load(directory, name):
    path = os.path.join(directory, name + ".csv")
    if not os.path.exists(path):
        return None
    rows = read_summary(path)
    variable = swept_variable(rows)
    fig = {"variable": variable, "solvers": by_solver(rows, variable), "name": name, "path": path, "errors": None}
    for errors_path in (os.path.join(directory, name + ext) for ext in (".errors.csv", ".errors.csv.xz")):
        if os.path.exists(errors_path):
            fig["errors"] = checked_errors(fig, errors_path)
            break
    return fig


def checked_errors(fig, path):
    """The errors file of `fig`, after checking that it is of the run of fig's CSV."""
    if paired is None:
        raise ValueError(f"{path}: reading it needs numpy (plots/paired.py)")
    errors = paired.read_errors(path)
    if errors["meta"].get("swept") != fig["variable"]:
        raise ValueError(f"{path}: swept '{errors['meta'].get('swept')}', {fig['path']} sweeps {fig['variable']}")
    for solver in (s for s in fig["solvers"] if s in errors["solvers"]):
        for row in fig["solvers"][solver]:
            x = number(fig, row, fig["variable"])
            values = [v for v in paired.cells(errors, solver, x) if not math.isnan(v)]
            for column, stat in zip(COLUMNS, (statistics.fmean, statistics.median)):
                want, got = number(fig, row, column), stat(values) if values else math.nan
                if not (math.isnan(want) and math.isnan(got) or math.isclose(got, want, rel_tol=1e-6, abs_tol=1e-15)):
                    raise ValueError(f"{path}: {solver} at {lvl(fig, x)}: {column} {got:.9g} over its cells but "
                                     f"{want:.9g} in {fig['path']} (not the run of that CSV)")
    return errors


def number(fig, row, column):
    try:
        return float(row[column])
    except ValueError:
        raise ValueError(f"{fig['path']}: {row['solver']}: {column} '{row[column]}' is not a number") from None


def curve(fig, solver, column="err3d_mean"):
    if fig is None or solver not in fig["solvers"]:
        return None
    return [(number(fig, r, fig["variable"]), number(fig, r, column)) for r in fig["solvers"][solver]]


def best_of(fig, solvers, column="err3d_mean"):
    """The per-level minimum over `solvers` (those present), and which were present."""
    curves = {s: curve(fig, s, column) for s in solvers}
    curves = {s: c for s, c in curves.items() if c}
    if not curves:
        return None, []
    first = next(iter(curves.values()))
    for c in curves.values():
        by_level(first, c)  # the same levels, or an error
    best = [(x, min(c[i][1] for c in curves.values())) for i, (x, _) in enumerate(first)]
    return best, list(curves)


def best_at(fig, solvers, x):
    """Which of `solvers` has the lowest mean error at level x."""
    return min(solvers, key=lambda s: dict(curve(fig, s))[x])


def by_level(a, b):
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
    for x, va, vb in reversed(by_level(a, b)):
        if va < vb:
            x_cross = x
        else:
            break
    return x_cross


def ratio_at(a, b, x):
    for xa, va, vb in by_level(a, b):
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


def no_intervals(fig, solvers):
    """Why fig has no paired comparisons of `solvers`; None when it has."""
    if fig["errors"] is None:
        return f"intervals not measured: {fig['name']}.errors.csv missing"
    gone = [s for s in solvers if s not in fig["errors"]["solvers"]]
    if gone:
        return f"intervals not measured: {', '.join(gone)} not in {os.path.basename(fig['errors']['path'])}"
    return None


def word(fig, a, b, x):
    """The word of a's paired comparison with b at level x (the mean ratio's interval only)."""
    return paired.verdict(paired.compare(fig["errors"], a, b, x, medians=False)["mean_interval"])


def counted(words, first, second):
    """'EPnP lower at 3, level at 1, P3P lower at 0 of 4 levels' for a list of paired words."""
    return (f"{first} lower at {words.count('lower')}, level at {words.count('level')}, {second} lower at "
            f"{words.count('higher')} of {len(words)} levels")


def beside(mean, median, paired_txt):
    """The verdict cell: the mean's verdict, the median's beside it (and whether they disagree), the paired
    comparisons. mean, median: (word, text)."""
    note = " (**the mean and the median disagree**)" if mean[0] != median[0] else ""
    return f"{mean[1]}<br>in the median: {median[1]}{note}<br>{paired_txt}"


def claim1_verdict(m, above, levels, failed_more, column):
    fail_txt = "; EPnP fails more often at high outlier ratios" if failed_more else ""
    if m <= SAME:
        return "holds", f"**holds**: P3P/EPnP error ratio {f3(m)} (median over sweeps){fail_txt}"
    if m <= ROUGHLY:
        better = "EPnP" if m > 1 else "P3P"
        return "roughly", (f"**roughly**: the same shape and order of magnitude, but {better}'s {column} error is "
                           f"lower at {above if m > 1 else levels - above} of {levels} levels (P3P/EPnP "
                           f"×{f3(m)}){fail_txt}")
    return "does not hold", f"**does not hold**: P3P/EPnP error ratio ×{f3(m)}"


def claim1(d):
    parts, failures, words, levels = [], [], [], 0
    medians, above = {c: [] for c in COLUMNS}, dict.fromkeys(COLUMNS, 0)
    for name in ("ransac_noise", "ransac_outliers", "ransac_reference_noise", "ransac_reference_outliers"):
        fig = load(d, name)
        if missing(fig, name, ["ransac-epnp", "ransac-p3p"]):
            continue
        # Noise 0 is left out: both are at rounding level (1e-7) there and their ratio means nothing.
        kept = [x for x, v in curve(fig, "ransac-epnp", "err3d_median") if v > 1e-5]
        texts = []
        for column in COLUMNS:
            ratios = [vp / ve for x, ve, vp in by_level(curve(fig, "ransac-epnp", column),
                                                        curve(fig, "ransac-p3p", column)) if x in kept]
            above[column] += sum(1 for r in ratios if r > 1)
            medians[column].append(statistics.median(ratios))
            texts.append(f"{column[6:]}-error ratio {f3(medians[column][-1])} (range {f3(min(ratios))}–"
                         f"{f3(max(ratios))})")
        levels += len(kept)
        fe = max(float(r["failure_rate"]) for r in fig["solvers"]["ransac-epnp"])
        fp = max(float(r["failure_rate"]) for r in fig["solvers"]["ransac-p3p"])
        failures.append((fe, fp))
        wild = max(v for _, v in curve(fig, "ransac-epnp") + curve(fig, "ransac-p3p"))
        why = no_intervals(fig, ["ransac-epnp", "ransac-p3p"])
        if not why:
            sweep_words = [word(fig, "ransac-epnp", "ransac-p3p", x) for x in kept]
            words += sweep_words
        parts.append(f"{name}: P3P/EPnP {texts[0]}, {texts[1]} (medians over the levels); most failures EPnP "
                     f"{100 * fe:.1f} %, P3P {100 * fp:.1f} %"
                     + (f"; means up to {f3(wild)} (rare wild poses)" if wild > 1 else "")
                     + "; " + (why or "paired: " + counted(sweep_words, "EPnP", "P3P")))
    if not parts:
        return "not measured", "not measured"
    failed_more = max(fe for fe, _ in failures) > max(fp for _, fp in failures)
    mean, median = (claim1_verdict(statistics.median(medians[c]), above[c], levels, failed_more, c[6:])
                    for c in COLUMNS)
    paired_txt = ("paired (the sweeps with an errors file): " + counted(words, "EPnP", "P3P") if words
                  else "intervals not measured")
    return "<br>".join(parts), beside(mean, median, paired_txt)


def net_vs(d, name, net, others, low_levels):
    """Measured text, and for `net` against the best of `others` on the mean and on the median:
    {column: (low_ok, crossover, end_ratio)}, with the low levels' and the end's labels and the paired words."""
    fig = load(d, name)
    why = missing(fig, name, [net] + others[:1])
    if why and (fig is None or net not in fig["solvers"] or not any(o in fig["solvers"] for o in others)):
        return why, None
    sides, lows = {}, {}
    for column in COLUMNS:
        best, present = best_of(fig, others, column)
        n = curve(fig, net, column)
        lows[column] = [(x, vn, vb) for x, vn, vb in by_level(n, best) if x in low_levels]
        sides[column] = (all(vb < vn for _, vn, vb in lows[column]), crossover(n, best), ratio_at(n, best, n[-1][0]))
    end = n[-1][0]
    low_txt = "; ".join(f"{lvl(fig, x)}: best of {'/'.join(present)} {f3(vb)} ({f3(mb)}) vs {net} {f3(vn)} "
                        f"({f3(mn)})" for (x, vn, vb), (_, mn, mb) in zip(*lows.values()))
    (_, c_mean, r_mean), (_, c_med, r_med) = sides.values()
    disagree = "; the mean and the median disagree" if (c_mean is None) != (c_med is None) else ""
    lower = f"lower from {lvl(fig, c_mean)} on" if c_mean is not None else "never lower"
    text = (f"{name} (mean error, the median in brackets): {low_txt}; {net} {lower} "
            f"({lvl(fig, c_med) if c_med is not None else 'never'}{disagree}); at {lvl(fig, end)} the best other is ×{f3(r_mean)} (×{f3(r_med)}) the "
            "network's")
    paired_txt = no_intervals(fig, [net] + present)
    if paired_txt:
        text += "; " + paired_txt
    else:
        levels = sorted({x for x, _, _ in lows["err3d_mean"]} | {x for x in (c_mean, c_med, end) if x is not None})
        comparisons, words = [], []
        for x in levels:
            rival = best_at(fig, present, x)
            r = paired.compare(fig["errors"], net, rival, x)
            comparisons.append(f"{lvl(fig, x)}, against {rival}: {paired.describe(r, net)}")
            words.append(f"{paired.verdict(r['mean_interval'])} at {lvl(fig, x)}")
        text += f"<br>{name} paired, {net} over the best other: " + "; ".join(comparisons)
        paired_txt = f"paired, {net} over the best other (mean ratio): " + ", ".join(words)
    low_max = max(x for x, _, _ in lows["err3d_mean"]) if lows["err3d_mean"] else 0
    return text, {"sides": sides, "fig": fig, "paired": paired_txt, "end": lvl(fig, end),
                  "low": f"σ ≤ {low_max:g} px" if low_max > 0 else "σ = 0"}


def net_verdict(r, column, rival, much):
    """(word, text) of "the network wins against `rival` as noise grows" on one column; `much`: the network
    must also be MUCH better at the sweep's end."""
    low_ok, c, end_ratio = r["sides"][column]
    if low_ok and c is not None and (end_ratio >= MUCH or not much):
        return "holds", (f"**holds**: {rival} better at {r['low']}, the network from {lvl(r['fig'], c)}"
                         + (f", ×{f3(end_ratio)} at {r['end']}" if much else ""))
    if c is not None:
        return "partly", (f"**partly**: the network wins from {lvl(r['fig'], c)} (×{f3(end_ratio)} at {r['end']})"
                          + ("" if low_ok else f", but {rival} is not better at {r['low']}"))
    return "does not hold", f"**does not hold**: the network does not overtake {rival} by {r['end']}"


def network_claim(d, prefix, others, rival, much, net="net-grouped"):
    t1, r1 = net_vs(d, prefix + "_noise", net, others, [0, 1])
    t2, r2 = net_vs(d, prefix + "_outliers", net, others, [0])
    if r1 is None:
        return t1, "not measured"
    mean, median = (net_verdict(r1, c, rival, much) for c in COLUMNS)
    return t1 + ("<br>" + t2 if r2 else ""), beside(mean, median, r1["paired"])


def claim2(prefix):
    return lambda d: network_claim(d, prefix, ["ransac-epnp", "ransac-p3p"], "RANSAC", much=True)


def claim4(d):
    return network_claim(d, "pvnet", ["pvnet-voting", "pvnet-uncertainty"], "voting", much=False)


def claim3_verdict(verdicts):
    wins = sum(w for w, _, _ in verdicts)
    levels = sum(n for _, n, _ in verdicts)
    lowest = min(m for _, _, m in verdicts)
    if wins == levels and lowest >= CLEARLY:
        return "holds", (f"**holds**: grouped lower at every level against both ablations (ratio ≥ ×{f3(lowest)} "
                         "at the median level)")
    if wins >= 0.9 * levels and lowest >= CLEARLY:
        return "holds", (f"**holds** at {wins} of {levels} levels (sweeps × ablations); ratios ×{f3(lowest)} or "
                         "more at the median level")
    if wins > levels / 2:
        return "partly", f"**partly**: grouped lower at {wins} of {levels} levels"
    return "does not hold", f"**does not hold**: grouped lower at only {wins} of {levels} levels"


def claim3(d):
    parts, verdicts, words = [], {c: [] for c in COLUMNS}, []
    for name in ("clustering_noise", "clustering_outliers"):
        fig = load(d, name)
        if curve(fig, "net-grouped") is None:
            parts.append(missing(fig, name, ["net-grouped"]))
            continue
        for other in ("net-ungrouped", "net-ungrouped-wide"):
            if curve(fig, other) is None:
                parts.append(f"{name}: {other} not measured")
                continue
            texts = []
            for column in COLUMNS:
                g, u = curve(fig, "net-grouped", column), curve(fig, other, column)
                ratios = [vu / vg for _, vg, vu in by_level(g, u) if vg > 0]
                wins = sum(1 for _, vg, vu in by_level(g, u) if vg < vu)
                verdicts[column].append((wins, len(g), statistics.median(ratios)))
                texts.append(f"{column[6:]} error ratio {f3(verdicts[column][-1][2])} (range {f3(min(ratios))}–"
                             f"{f3(max(ratios))}), grouped lower at {wins} of {len(g)} levels")
            why = no_intervals(fig, ["net-grouped", other])
            if not why:
                sweep_words = [word(fig, "net-grouped", other, x) for x, _ in curve(fig, "net-grouped")]
                words += sweep_words
            parts.append(f"{name}: {other}/grouped {texts[0]}; {texts[1]}; "
                         + (why or "paired: " + counted(sweep_words, "grouped", other)))
    if not verdicts["err3d_mean"]:
        return "<br>".join(p for p in parts if p) or "not measured", "not measured"
    paired_txt = ("paired (the sweeps with an errors file): " + counted(words, "grouped", "the ablation") if words
                  else "intervals not measured")
    return "<br>".join(parts), beside(*(claim3_verdict(verdicts[c]) for c in COLUMNS), paired_txt)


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


CLAIM2 = ("Both are more accurate than the learned network at very low noise; the network is much more accurate "
          "and robust once noise grows.")
CLAIMS = [
    ("1", "RANSAC-EPnP and RANSAC-P3P perform about the same.", claim1),
    ("2", CLAIM2 + " (paper preset)", claim2("ransac")),
    ("2", CLAIM2 + " (reference preset)", claim2("ransac_reference")),
    ("3", "The grouped network is clearly more accurate than the ungrouped max-pool one.", claim3),
    ("4", "With point-to-vector correspondences, PVNet's voting-based PnP wins at low noise and the network wins "
          "as noise grows.", claim4),
    ("5", "In the image pipeline the learned fusion takes 8 ms against 26 ms for PVNet's voting and 20 ms for "
          "SegDriven's RANSAC.", claim5),
]


def parse(argv):
    parser = argparse.ArgumentParser(prog="claims", description=__doc__.split("\n\n")[0])

    def error(message):
        print(f"claims: error: {message}", file=sys.stderr)
        sys.exit(2)

    parser.error = error
    parser.add_argument("directory", nargs="?", default="results/paper", help="default: results/paper")
    parser.add_argument("--prefix", help="claim 2 alone, on PREFIX_noise.csv and PREFIX_outliers.csv of the "
                        "directory, against the best of --against at each level")
    parser.add_argument("--net", default="net-grouped", help="with --prefix: the solver in the network's place")
    parser.add_argument("--against", help="with --prefix: comma-separated solvers whose best at each level is "
                        "the rival")
    parser.add_argument("--rival", default="the best of the others", help="with --prefix: the rival's name")
    args = parser.parse_args(argv)
    if (args.prefix is None) != (args.against is None):
        error("--prefix and --against go together")
    if args.prefix is None and (args.net != "net-grouped" or args.rival != "the best of the others"):
        error("--net and --rival need --prefix")
    if args.against is not None:
        args.against = [s for s in args.against.split(",") if s]
        if not args.against or args.net in args.against:
            error(f"--against must name solvers other than {args.net}")
    return args


def main(argv=None):
    args = parse(sys.argv[1:] if argv is None else argv)
    d = args.directory
    if not os.path.isdir(d):
        print(f"claims: error: {d}: no such directory", file=sys.stderr)
        return 2
    claims = CLAIMS
    if args.prefix is not None:

        def against(directory):
            return network_claim(directory, args.prefix, args.against, args.rival, much=True, net=args.net)

        claims = [("2", f"{CLAIM2} ({args.prefix}: {args.net} against the best of {len(args.against)} solvers at "
                        "each level)", against)]
    # Every claim is checked before anything is printed: an error leaves no half table on stdout.
    lines = ["| # | The paper's claim | What pnpbench measured | Verdict |", "|---|---|---|---|"]
    for number_, claim, check in claims:
        try:
            measured, verdict = check(d)
        except (OSError, ValueError, KeyError) as e:
            print(f"claims: error: {e}", file=sys.stderr)
            return 1
        lines.append(f"| {number_} | {claim} | {measured} | {verdict} |")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
