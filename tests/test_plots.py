#!/usr/bin/python3
"""Tests of the Python scripts under plots/: summary_csv.py, table.py, claims.py, plot_sweep.py, paired.py,
csv_table.py and check_prose.py (with it, the check that the project's documents match their CSVs).

    /usr/bin/python3 tests/test_plots.py [SummaryCsvTest|TableTest|ClaimsTest|PlotSweepTest|PairedTest|CheckProseTest]
        [-v]

Each test runs a script (with this interpreter) on the small summary CSVs of tests/data/plots/ (hand-written,
in the exact column format pnpbench writes: see tests/data/README.md) and compares what it prints with the
expected text; PairedTest writes its errors files itself, where the answers are known. CTest runs one class per
test (tests/CMakeLists.txt). PlotSweepTest needs matplotlib and PairedTest numpy: run alone without it, each
exits 77, which CTest reports as skipped (SKIP_RETURN_CODE); ClaimsTest skips its tests with errors files.
"""

import csv
import io
import errno
import lzma
import math
import os
import re
import shutil
import struct
import subprocess
import sys
import tempfile
import unittest
import xml.etree.ElementTree as ET
import zlib

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PLOTS = os.path.join(ROOT, "plots")
DATA = os.path.join(ROOT, "tests", "data", "plots")
sys.path.insert(0, PLOTS)

import summary_csv  # noqa: E402
import table  # noqa: E402

try:
    import matplotlib  # noqa: F401

    HAVE_MATPLOTLIB = True
except ImportError:
    HAVE_MATPLOTLIB = False

try:
    import numpy as np

    import paired

    HAVE_NUMPY = True
except ImportError:
    HAVE_NUMPY = False

SKIP = 77  # CTest's SKIP_RETURN_CODE for these tests


def data(*parts):
    return os.path.join(DATA, *parts)


def run(script, *args):
    return subprocess.run([sys.executable, os.path.join(PLOTS, script), *args], capture_output=True, text=True,
                          cwd=ROOT)


def write_csv(path, header, rows):
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=header, lineterminator="\n")
        w.writeheader()
        w.writerows(rows)


def read_csv(path):
    with open(path, newline="") as f:
        r = csv.DictReader(f)
        return r.fieldnames, list(r)


# The header pnpbench writes, from a committed result.
with open(os.path.join(ROOT, "results", "paper", "ransac_noise.csv")) as _f:
    PNPBENCH_HEADER = _f.readline().rstrip("\n").split(",")


class SummaryCsvTest(unittest.TestCase):
    def test_every_fixture_has_the_header_pnpbench_writes(self):
        fixtures = [os.path.join(d, f) for d, _, fs in os.walk(DATA) for f in fs
                    if f.endswith(".csv") and not f.endswith(".errors.csv")]
        self.assertGreaterEqual(len(fixtures), 20)
        for path in fixtures:
            if "malformed" in path:
                continue
            header, rows = read_csv(path)
            self.assertEqual(header, PNPBENCH_HEADER, path)
            self.assertTrue(rows, path)
            self.assertTrue(all(len(r) == len(header) and None not in r for r in rows), path)

    def test_columns_are_the_writers(self):
        # The one column list of experiments/summary.cc (columns()), in its order.
        with open(os.path.join(ROOT, "experiments", "summary.cc")) as f:
            source = f.read()
        block = source[source.index("kColumns = {"):source.index("};", source.index("kColumns = {"))]
        written = re.findall(r'^\s*(?:text|number|count|seed|optional_count)\("(\w+)"', block, re.M)
        self.assertGreater(len(written), 30)
        self.assertEqual(summary_csv.COLUMNS, written)
        self.assertTrue(set(summary_csv.STANDARD_METRICS) <= set(written))

    def test_reads_the_rows_in_file_order_as_text(self):
        rows = summary_csv.read_summary(data("table_noise.csv"))
        self.assertEqual(len(rows), 8)
        self.assertEqual(list(rows[0]), PNPBENCH_HEADER)
        self.assertEqual([(r["solver"], r["noise_px"]) for r in rows[:3]],
                         [("ransac-epnp", "10"), ("ransac-epnp", "0"), ("ransac-epnp", "5")])
        self.assertEqual(rows[2]["failures"], "3")
        self.assertEqual(rows[2]["err3d_mean"], "12.3456")
        self.assertEqual(rows[6]["err3d_mean"], "nan")
        self.assertEqual(rows[0]["solver_note"], "")

    def test_skips_comment_lines(self):
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "commented.csv")
            with open(data("table_noise.csv")) as f:
                text = f.read()
            with open(path, "w") as f:
                f.write("# config = noise_sweep\n# fingerprint = 1234\n" + text)
            self.assertEqual(summary_csv.read_summary(path), summary_csv.read_summary(data("table_noise.csv")))

    def test_groups_by_solver_in_csv_order_sorted_by_the_swept_variable(self):
        rows = summary_csv.read_summary(data("table_noise.csv"))
        self.assertEqual(summary_csv.swept_variable(rows), "noise_px")
        solvers = summary_csv.by_solver(rows, "noise_px")
        self.assertEqual(list(solvers), ["ransac-epnp", "ransac-p3p", "net-grouped"])
        self.assertEqual([r["noise_px"] for r in solvers["ransac-epnp"]], ["0", "5", "10"])
        self.assertEqual([r["noise_px"] for r in solvers["net-grouped"]], ["0", "5"])
        out = summary_csv.read_summary(data("table_outliers.csv"))
        self.assertEqual(summary_csv.swept_variable(out), "outlier_ratio")
        self.assertEqual([r["outlier_ratio"] for r in summary_csv.by_solver(out, "outlier_ratio")["ransac-p3p"]],
                         ["0", "0.25", "0.5"])
        # One level only: the swept column names the axis; in a file from before that column nothing varies and
        # noise_px is the default.
        self.assertEqual(summary_csv.swept_variable(out[:1]), "outlier_ratio")
        legacy = [{k: v for k, v in r.items() if k != "swept"} for r in out[:1]]
        self.assertEqual(summary_csv.swept_variable(legacy), "noise_px")

    def test_number_reads_nan_and_text_as_nan(self):
        self.assertEqual(summary_csv.number("1e-3"), 0.001)
        self.assertEqual(summary_csv.number("30"), 30.0)
        for text in ("nan", "", "abc"):
            self.assertTrue(math.isnan(summary_csv.number(text)), text)

    def test_rejects_a_file_without_rows_or_without_a_required_column(self):
        with tempfile.TemporaryDirectory() as tmp:
            empty = os.path.join(tmp, "empty.csv")
            with open(empty, "w") as f:
                f.write(",".join(PNPBENCH_HEADER) + "\n")
            with self.assertRaises(ValueError) as e:
                summary_csv.read_summary(empty)
            self.assertEqual(str(e.exception), f"{empty}: no rows")

            header, rows = read_csv(data("table_noise.csv"))
            short = [c for c in header if c not in ("err3d_median", "err3d_q75")]
            path = os.path.join(tmp, "short.csv")
            write_csv(path, short, [{c: r[c] for c in short} for r in rows])
            with self.assertRaises(ValueError) as e:
                summary_csv.read_summary(path)
            self.assertEqual(str(e.exception),
                             f"{path}: not a pnpbench summary CSV, missing column(s) err3d_median, err3d_q75")
        missing = os.path.join(DATA, "no_such_file.csv")
        with self.assertRaises(FileNotFoundError) as e:
            summary_csv.read_summary(missing)
        self.assertEqual((e.exception.errno, e.exception.filename), (errno.ENOENT, missing))


TABLE_NOISE = """\
| σ px | ransac-epnp | ransac-p3p | net-grouped |
| --- | --- | --- | --- |
| 0 | 2e-07 | **0** | nan |
| 5 | 12.35 (3) | 1e+04 | **0.0800** |
| 10 | **0.0321** | **0.0321** (1) | nan |
"""

TABLE_NOISE_MEDIAN = """\
| σ px | ransac-epnp | ransac-p3p | net-grouped |
| --- | --- | --- | --- |
| 10 | **0.0123** | 0.0200 (1) | nan |
| 0 | 1e-07 | **0** | 0.0700 |
"""

TABLE_OUTLIERS = """\
| outlier ratio | ransac-epnp | ransac-p3p |
| --- | --- | --- |
| 0 | **0.0100** | 0.0120 |
| 0.25 | **0.0200** | 0.0240 |
| 0.5 | **0.0300** (1) | 0.0360 |
"""


class TableTest(unittest.TestCase):
    def expect(self, args, stdout, rc=0, stderr=""):
        r = run("table.py", *args)
        self.assertEqual((r.returncode, r.stdout, r.stderr), (rc, stdout, stderr))

    def test_default_column_lowest_in_bold_failures_in_brackets(self):
        # Rows by level although the CSV is not in level order; the tie at 10 px is bold twice; the nan mean
        # and the level net-grouped lacks print as nan and are never the lowest; 0 is.
        self.expect([data("table_noise.csv")], TABLE_NOISE)

    def test_chosen_column_and_levels_in_the_order_asked(self):
        self.expect([data("table_noise.csv"), "--column", "err3d_median", "--levels", "10,0"], TABLE_NOISE_MEDIAN)

    def test_outlier_sweep(self):
        self.expect([data("table_outliers.csv"), "--column", "err3d_median"], TABLE_OUTLIERS)

    def test_chosen_solvers_in_the_order_asked_and_more_is_better_where_it_is(self):
        # rep_5px is a fraction of good poses: the highest is bold (net-grouped's 0.2 at 0 and 5 px is not).
        self.expect([data("table_noise.csv"), "--column", "rep_5px", "--solvers", "net-grouped,ransac-p3p"],
                    "| σ px | net-grouped | ransac-p3p |\n| --- | --- | --- |\n| 0 | 0.2000 | **1.0000** |\n"
                    "| 5 | 0.2000 | **1.0000** |\n| 10 | nan | **0.2000** (1) |\n")
        path = data("table_noise.csv")
        self.expect([path, "--solvers", "ransac-p3p,nope"], "", 1,
                    f"table: error: {path}: no solver nope (has ransac-epnp, ransac-p3p, net-grouped)\n")

    def test_the_surface_accuracies_and_aucs_are_better_higher_and_gross_lower(self):
        with tempfile.TemporaryDirectory() as tmp:
            header, rows = read_csv(data("table_noise.csv"))
            header = header + summary_csv.STANDARD_METRICS
            path = os.path.join(tmp, "metrics_noise.csv")
            write_csv(path, header, [dict(r, **{c: repr(0.1 * i) for c in summary_csv.STANDARD_METRICS})
                                     for i, r in enumerate(rows)])
            table_of = {c: run("table.py", path, "--column", c, "--levels", "0", "--solvers", "ransac-epnp,ransac-p3p")
                        for c in ("adds_surf_auc", "add_surf_01d", "gross")}
            for c, r in table_of.items():
                self.assertEqual(r.returncode, 0, r.stderr)
            # At 0 px ransac-epnp's row is the file's second (0.1), ransac-p3p's a later one (higher).
            self.assertIn("| 0 | 0.1000 | **", table_of["adds_surf_auc"].stdout)
            self.assertIn("| 0 | 0.1000 | **", table_of["add_surf_01d"].stdout)
            self.assertIn("| 0 | **0.1000** |", table_of["gross"].stdout)

    def test_number_format(self):
        cases = {0.0: "0", 0.001: "0.0010", 0.07: "0.0700", -0.02: "-0.0200", 9.5: "9.5000", 12.3456: "12.35",
                 9999.0: "9999.00", 12345.0: "1e+04", 0.000123: "1e-04", math.nan: "nan", math.inf: "inf"}
        self.assertEqual({v: table.fmt(v) for v in cases}, cases)

    def test_errors_name_what_is_wrong(self):
        path = data("table_noise.csv")
        self.expect([path, "--column", "foo"], "", 1, f"table: error: {path}: no column 'foo'\n")
        self.expect([path, "--levels", "0,7"], "", 1, f"table: error: {path}: no level 7 of noise_px\n")
        self.expect([path, "--levels", "x"], "", 2, "table: error: --levels must be comma-separated numbers, got 'x'\n")
        bad = data("claims_malformed", "ransac_noise.csv")
        self.expect([bad], "", 1, f"table: error: {bad}: not a pnpbench summary CSV, missing column(s) err3d_median\n")
        missing = data("no_such_file.csv")
        r = run("table.py", missing)
        self.assertEqual((r.returncode, r.stdout), (1, ""))
        self.assertTrue(r.stderr.startswith("table: error: ") and "No such file" in r.stderr, r.stderr)


CLAIM_HEADER = ["| # | The paper's claim | What pnpbench measured | Verdict |", "|---|---|---|---|"]

NOT_PAIRED = "intervals not measured"
NO_RANSAC_ERRORS = "intervals not measured: ransac_noise.errors.csv missing"
NO_PVNET_ERRORS = "intervals not measured: pvnet_noise.errors.csv missing"
FASTEST = ("**not tested as stated** (the paper times a GPU image pipeline); on pnpbench's CPU solves the network is "
           "the fastest, as in the paper")


def verdict(mean, median=None, paired_txt=NOT_PAIRED, disagree=False):
    """A verdict cell of claims 1 to 4: the mean's verdict, the median's (the mean's text when None), whether
    they disagree, and the paired comparisons."""
    note = " (**the mean and the median disagree**)" if disagree else ""
    return f"{mean}<br>in the median: {median or mean}{note}<br>{paired_txt}"


# The verdict column of claims.py on each fixture set: claims 1, 2 (paper preset), 2 (reference preset: not in
# these sets), 3, 4, 5. claims_hold: every claim holds, claims_fail: none does, claims_partly: each claim's middle
# verdict in the median (the sets were made when the median decided). The numbers follow from the fixtures (mean
# and median alike where one number is given): claim 1: P3P/EPnP error ratios 1.02, 1.06, 1.08 (noise,
# sigma > 0) and 1, 1.04, 1.2 (outliers), median of the two sweeps' medians 1.05 <= 1.10; EPnP fails once at
# r = 0.5. Claim 2: net-grouped's mean (0.012) below the better RANSAC's (0.06) at 30 px only, 5x there; its
# median from 10 px, 3x at 30 px. In claims_partly the mean's 0.03 against 0.06 at 30 px (2x >= 1.5) holds,
# the median from 10 px by 1.2x is "partly": the two disagree. Claim 3: ungrouped 2x, wide 1.5x the grouped error
# everywhere. Claim 4: best voting 0.06 and 0.1 against the network's 0.05 and 0.06 at 10 and 30 px. Claim 5:
# the network 0.5 ms against voting 3 ms and RANSAC-EPnP 30 ms (50 ms in claims_fail).
VERDICTS = {
    "claims_hold": [
        verdict("**holds**: P3P/EPnP error ratio 1.05 (median over sweeps); EPnP fails more often at high outlier "
                "ratios"),
        verdict("**holds**: RANSAC better at σ ≤ 1 px, the network from σ = 30 px, ×5 at σ = 30 px",
                "**holds**: RANSAC better at σ ≤ 1 px, the network from σ = 10 px, ×3 at σ = 30 px",
                NO_RANSAC_ERRORS),
        "not measured",
        verdict("**holds**: grouped lower at every level against both ablations (ratio ≥ ×1.5 at the median level)"),
        verdict("**holds**: voting better at σ ≤ 1 px, the network from σ = 10 px", paired_txt=NO_PVNET_ERRORS),
        FASTEST,
    ],
    "claims_partly": [
        verdict("**roughly**: the same shape and order of magnitude, but EPnP's mean error is lower at 6 of 6 levels "
                "(P3P/EPnP ×1.3)",
                "**roughly**: the same shape and order of magnitude, but EPnP's median error is lower at 6 of 6 "
                "levels (P3P/EPnP ×1.3)"),
        verdict("**holds**: RANSAC better at σ ≤ 1 px, the network from σ = 30 px, ×2 at σ = 30 px",
                "**partly**: the network wins from σ = 10 px (×1.2 at σ = 30 px)", NO_RANSAC_ERRORS, disagree=True),
        "not measured",
        verdict("**holds** at 9 of 10 levels (sweeps × ablations); ratios ×1.5 or more at the median level"),
        verdict("**partly**: the network wins from σ = 1 px (×1.67 at σ = 30 px), but voting is not better at "
                "σ ≤ 1 px", paired_txt=NO_PVNET_ERRORS),
        FASTEST,
    ],
    "claims_fail": [
        verdict("**does not hold**: P3P/EPnP error ratio ×2"),
        verdict("**does not hold**: the network does not overtake RANSAC by σ = 30 px", paired_txt=NO_RANSAC_ERRORS),
        "not measured",
        verdict("**does not hold**: grouped lower at only 0 of 10 levels"),
        verdict("**does not hold**: the network does not overtake voting by σ = 30 px", paired_txt=NO_PVNET_ERRORS),
        "**not tested as stated** (the paper times a GPU image pipeline); on pnpbench's CPU solves the ordering "
        "differs from the paper's",
    ],
}

# The measured column of claims_hold, row by row.
MEASURED_HOLD = [
    "ransac_noise: P3P/EPnP mean-error ratio 1.06 (range 1.02–1.08), median-error ratio 1.06 (range 1.02–1.08) "
    "(medians over the levels); most failures EPnP 0.0 %, P3P 0.0 %; intervals not measured: ransac_noise.errors.csv "
    "missing<br>ransac_outliers: P3P/EPnP mean-error ratio 1.04 (range 1–1.2), median-error ratio 1.04 (range "
    "1–1.2) (medians over the levels); most failures EPnP 10.0 %, P3P 0.0 %; intervals not measured: "
    "ransac_outliers.errors.csv missing",
    "ransac_noise (mean error, the median in brackets): σ = 0 px: best of ransac-epnp/ransac-p3p 2e-07 (1e-07) vs "
    "net-grouped 0.06 (0.05); σ = 1 px: best of ransac-epnp/ransac-p3p 0.002 (0.001) vs net-grouped 0.06 (0.05); "
    "net-grouped lower from σ = 30 px on (σ = 10 px); at σ = 30 px the best other is ×5 (×3) the network's; "
    "intervals not measured: ransac_noise.errors.csv missing<br>ransac_outliers (mean error, the median in "
    "brackets): r = 0: best of ransac-epnp/ransac-p3p 0.02 (0.01) vs net-grouped 0.06 (0.06); net-grouped lower "
    "from r = 0.25 on (r = 0.25); at r = 0.5 the best other is ×5 (×2.5) the network's; intervals not measured: "
    "ransac_outliers.errors.csv missing",
    "not measured: ransac_reference_noise.csv missing",
    "clustering_noise: net-ungrouped/grouped mean error ratio 2 (range 2–2), grouped lower at 3 of 3 levels; "
    "median error ratio 2 (range 2–2), grouped lower at 3 of 3 levels; intervals not measured: "
    "clustering_noise.errors.csv missing<br>clustering_noise: net-ungrouped-wide/grouped mean error ratio 1.5 "
    "(range 1.5–1.5), grouped lower at 3 of 3 levels; median error ratio 1.5 (range 1.5–1.5), grouped lower at 3 "
    "of 3 levels; intervals not measured: clustering_noise.errors.csv missing<br>clustering_outliers: "
    "net-ungrouped/grouped mean error ratio 2 (range 2–2), grouped lower at 2 of 2 levels; median error ratio 2 "
    "(range 2–2), grouped lower at 2 of 2 levels; intervals not measured: clustering_outliers.errors.csv "
    "missing<br>clustering_outliers: net-ungrouped-wide/grouped mean error ratio 1.5 (range 1.5–1.5), grouped lower "
    "at 2 of 2 levels; median error ratio 1.5 (range 1.5–1.5), grouped lower at 2 of 2 levels; intervals not "
    "measured: clustering_outliers.errors.csv missing",
    "pvnet_noise (mean error, the median in brackets): σ = 0 px: best of pvnet-voting/pvnet-uncertainty 0.0005 "
    "(0.0005) vs net-grouped 0.1 (0.1); σ = 1 px: best of pvnet-voting/pvnet-uncertainty 0.002 (0.002) vs "
    "net-grouped 0.1 (0.1); net-grouped lower from σ = 10 px on (σ = 10 px); at σ = 30 px the best other is ×1.67 "
    "(×1.67) the network's; intervals not measured: pvnet_noise.errors.csv missing<br>pvnet_outliers (mean error, "
    "the median in brackets): r = 0: best of pvnet-voting/pvnet-uncertainty 0.01 (0.01) vs net-grouped 0.1 (0.1); "
    "net-grouped never lower (never); at r = 0.5 the best other is ×0.6 (×0.6) the network's; intervals not "
    "measured: pvnet_outliers.errors.csv missing",
    "ms_per_solve averaged over the noise sweep's levels (CPU, 2 cores, as the runs that made the rows measured "
    "it, cached rows included; batched inference for the network; no image pipeline, no GPU): net-grouped 0.5 ms; "
    "pvnet-voting 3 ms; ransac-epnp 30 ms; ransac-p3p 12 ms",
]


def claims_table(stdout):
    """The rows of claims.py's table as (number, claim, measured, verdict), after checking its header."""
    lines = stdout.splitlines()
    assert lines[:2] == CLAIM_HEADER, lines[:2]
    rows = []
    for line in lines[2:]:
        assert line.startswith("| ") and line.endswith(" |"), line
        cells = line[2:-2].split(" | ")
        assert len(cells) == 4, line
        rows.append(tuple(cells))
    return rows


class ClaimsTest(unittest.TestCase):
    def claims(self, directory):
        r = run("claims.py", directory)
        self.assertEqual((r.returncode, r.stderr), (0, ""))
        rows = claims_table(r.stdout)
        self.assertEqual([n for n, _, _, _ in rows], ["1", "2", "2", "3", "4", "5"])
        return rows

    def test_verdicts_where_every_claim_holds_partly_holds_and_fails(self):
        for name, expected in VERDICTS.items():
            with self.subTest(name):
                self.assertEqual([v for _, _, _, v in self.claims(data(name))], expected)

    def test_each_verdict_flips_between_the_holding_and_the_failing_fixtures(self):
        hold = [v for _, _, _, v in self.claims(data("claims_hold"))]
        fail = [v for _, _, _, v in self.claims(data("claims_fail"))]
        for i in (0, 1, 3, 4):  # claims 1 to 4; row 2 is claim 2 on the reference preset, not in these sets
            for verdicts, start in ((hold, "**holds**:"), (fail, "**does not hold**:")):
                mean, median, _ = verdicts[i].split("<br>")
                self.assertTrue(mean.startswith(start) and median.startswith("in the median: " + start), verdicts[i])
        self.assertTrue(hold[5].endswith("the network is the fastest, as in the paper"), hold[5])
        self.assertTrue(fail[5].endswith("the ordering differs from the paper's"), fail[5])

    def test_measured_column(self):
        rows = self.claims(data("claims_hold"))
        self.assertEqual([m for _, _, m, _ in rows], MEASURED_HOLD)
        self.assertTrue(rows[0][1].startswith("RANSAC-EPnP and RANSAC-P3P perform about the same."))
        self.assertTrue(rows[1][1].startswith("Both are more accurate than the learned network"))
        self.assertEqual(rows[2][1], rows[1][1].replace("(paper preset)", "(reference preset)"))

    def test_missing_figures_and_solvers_are_not_measured(self):
        with tempfile.TemporaryDirectory() as tmp:
            rows = self.claims(tmp)
            self.assertEqual([v for _, _, _, v in rows],
                             ["not measured"] * 5 +
                             ["not measured (the network's time is missing); not a like-for-like test in any case"])
            self.assertEqual(rows[1][2], "not measured: ransac_noise.csv missing")
            self.assertEqual(rows[2][2], "not measured: ransac_reference_noise.csv missing")
            self.assertEqual(rows[3][2], "not measured: clustering_noise.csv missing<br>"
                                         "not measured: clustering_outliers.csv missing")
            # The holding set without net-grouped in the RANSAC noise sweep: claim 2 is not measured (nothing
            # assumed in its place), claim 1 does not depend on the network, claim 5 has no network time.
            for f in os.listdir(data("claims_hold")):
                shutil.copy(data("claims_hold", f), tmp)
            header, csv_rows = read_csv(os.path.join(tmp, "ransac_noise.csv"))
            write_csv(os.path.join(tmp, "ransac_noise.csv"), header,
                      [r for r in csv_rows if r["solver"] != "net-grouped"])
            rows = self.claims(tmp)
            self.assertEqual(rows[0][3], VERDICTS["claims_hold"][0])
            self.assertEqual(rows[1][2:], ("not measured: net-grouped not in ransac_noise.csv (could not be made; "
                                           "see the note above)", "not measured"))
            self.assertEqual(rows[3][3], VERDICTS["claims_hold"][3])
            self.assertEqual(rows[5][3], "not measured (the network's time is missing); not a like-for-like test "
                                         "in any case")

    def test_errors(self):
        missing = os.path.join(DATA, "no_such_directory")
        r = run("claims.py", missing)
        self.assertEqual((r.returncode, r.stdout, r.stderr), (2, "", f"claims: error: {missing}: no such directory\n"))
        # A CSV without a required column, and one with a value that is not a number: one error line, exit 1.
        bad = data("claims_malformed")
        r = run("claims.py", bad)
        self.assertEqual((r.returncode, r.stderr), (1, f"claims: error: {os.path.join(bad, 'ransac_noise.csv')}: not "
                                                       "a pnpbench summary CSV, missing column(s) err3d_median\n"))
        self.assertEqual(r.stdout, "")  # no half table before the error
        with tempfile.TemporaryDirectory() as tmp:
            header, rows = read_csv(data("claims_hold", "ransac_noise.csv"))
            rows[5]["err3d_median"] = "abc"
            path = os.path.join(tmp, "ransac_noise.csv")
            write_csv(path, header, rows)
            r = run("claims.py", tmp)
            self.assertEqual((r.returncode, r.stdout, r.stderr),
                             (1, "", f"claims: error: {path}: {rows[5]['solver']}: err3d_median 'abc' is not a number\n"))

    def test_curves_are_paired_by_level_not_by_position(self):
        # ransac-p3p without its first level: pairing by position would compare sigma = 1 with sigma = 0.
        with tempfile.TemporaryDirectory() as tmp:
            header, rows = read_csv(data("claims_hold", "ransac_noise.csv"))
            first = min(float(r["noise_px"]) for r in rows)
            rows = [r for r in rows if not (r["solver"] == "ransac-p3p" and float(r["noise_px"]) == first)]
            write_csv(os.path.join(tmp, "ransac_noise.csv"), header, rows)
            r = run("claims.py", tmp)
            self.assertEqual((r.returncode, r.stdout), (1, ""))
            self.assertTrue(r.stderr.startswith("claims: error: curves over different levels ("), r.stderr)

    def test_the_verdict_names_the_sweeps_last_level(self):
        # The holding set with its last level (30 px) relabelled 20 px: the verdict speaks of 20 px, not of a
        # hard-coded 30.
        with tempfile.TemporaryDirectory() as tmp:
            for f in os.listdir(data("claims_hold")):
                shutil.copy(data("claims_hold", f), tmp)
            header, rows = read_csv(os.path.join(tmp, "ransac_noise.csv"))
            for r in rows:
                if float(r["noise_px"]) == 30:
                    r["noise_px"] = "20"
            write_csv(os.path.join(tmp, "ransac_noise.csv"), header, rows)
            verdict = self.claims(tmp)[1][3]
            self.assertTrue(verdict.split("<br>")[0].endswith(" at σ = 20 px"), verdict)
            self.assertNotIn("30 px", verdict)

    # claims_paired: the paper preset's noise sweep with its errors file (ransac_noise.errors.csv), the outlier
    # sweep without one, the reference preset's noise sweep without net-grouped and with an xz errors file; no
    # clustering or PVNet sweeps. Ten problems per level. The network's error is 0.1 on every problem; EPnP's is
    # 1e-7 at 0 px, 0.001 at 1 px, and at 10 and 30 px 0.03 and 0.05 on nine problems and 1.0 and 2.0 on the
    # tenth (means 0.127 and 0.245, medians 0.03 and 0.05); P3P's is 1.25 times EPnP's on every problem and fails
    # on one problem at 30 px (mean 0.333). So on the mean the network is lower from 10 px on and 2.45 times
    # better at 30 px (holds), on the median never (does not hold). Paired with EPnP at 10 and 30 px, the network
    # is better on one problem of ten; a resample without that problem (probability 0.9^10 = 0.35) has the mean
    # ratio 0.1 / 0.03 = 3.33 (0.1 / 0.05 = 2), one with it 0.787 (0.408): the interval contains 1, "level". At 0
    # and 1 px the ratios are 1e6 and 100 on every problem: degenerate intervals, "higher".
    PAIRED_CLAIM2 = verdict(
        "**holds**: RANSAC better at σ ≤ 1 px, the network from σ = 10 px, ×2.45 at σ = 30 px",
        "**does not hold**: the network does not overtake RANSAC by σ = 30 px",
        "paired, net-grouped over the best other (mean ratio): higher at σ = 0 px, higher at σ = 1 px, level at "
        "σ = 10 px, level at σ = 30 px", disagree=True)

    @unittest.skipUnless(HAVE_NUMPY, f"numpy is not importable by {sys.executable}")
    def test_the_mean_decides_the_median_is_beside_it_with_paired_intervals(self):
        rows = self.claims(data("claims_paired"))
        self.assertEqual(rows[1][3], self.PAIRED_CLAIM2)
        noise, noise_paired, outliers = rows[1][2].split("<br>")
        self.assertEqual(noise, "ransac_noise (mean error, the median in brackets): σ = 0 px: best of "
                                "ransac-epnp/ransac-p3p 1e-07 (1e-07) vs net-grouped 0.1 (0.1); σ = 1 px: best of "
                                "ransac-epnp/ransac-p3p 0.001 (0.001) vs net-grouped 0.1 (0.1); net-grouped lower "
                                "from σ = 10 px on (never; the mean and the median disagree); at σ = 30 px the best "
                                "other is ×2.45 (×0.5) the network's")
        # Each level the verdict speaks of, against the solver with the lowest mean there, as paired.py has it.
        errors = paired.read_errors(data("claims_paired", "ransac_noise.errors.csv"))
        expected = "; ".join(f"σ = {x:g} px, against ransac-epnp: "
                             + paired.describe(paired.compare(errors, "net-grouped", "ransac-epnp", x), "net-grouped")
                             for x in (0.0, 1.0, 10.0, 30.0))
        self.assertEqual(noise_paired, "ransac_noise paired, net-grouped over the best other: " + expected)
        self.assertIn("σ = 30 px, against ransac-epnp: n = 10, net-grouped better on 10 %, mean ratio 0.408 [",
                      noise_paired)
        self.assertIn("(level), median ratio 2 [2, 2] (higher)", noise_paired)
        self.assertIn("σ = 0 px, against ransac-epnp: n = 10, net-grouped better on 0 %, mean ratio 1e+06 "
                      "[1e+06, 1e+06] (higher)", noise_paired)
        self.assertTrue(outliers.endswith("; intervals not measured: ransac_outliers.errors.csv missing"), outliers)

    @unittest.skipUnless(HAVE_NUMPY, f"numpy is not importable by {sys.executable}")
    def test_claim_2_alone_against_the_best_of_any_solvers(self):
        # --prefix: the same claim on other files (a family sweep's), the rival the best of --against at each
        # level. On claims_paired's files renamed fam_*, against both RANSACs it is the default's claim 2 row.
        with tempfile.TemporaryDirectory() as tmp:
            for f in ("ransac_noise.csv", "ransac_noise.errors.csv", "ransac_outliers.csv"):
                shutil.copy(data("claims_paired", f), os.path.join(tmp, f.replace("ransac_", "fam_")))
            r = run("claims.py", tmp, "--prefix", "fam", "--against", "ransac-epnp,ransac-p3p", "--rival", "RANSAC")
            self.assertEqual((r.returncode, r.stderr), (0, ""))
            (row,) = claims_table(r.stdout)
            default = self.claims(data("claims_paired"))[1]
            self.assertEqual(row[:2], ("2", default[1].replace("(paper preset)", "(fam: net-grouped against the best "
                                                                                 "of 2 solvers at each level)")))
            self.assertEqual(row[2:], (default[2].replace("ransac_", "fam_"), self.PAIRED_CLAIM2))
            # Another solver in the network's place: P3P (1.25x EPnP on every problem) never overtakes EPnP.
            r = run("claims.py", tmp, "--prefix", "fam", "--net", "ransac-p3p", "--against", "ransac-epnp")
            self.assertEqual((r.returncode, r.stderr), (0, ""))
            (row,) = claims_table(r.stdout)
            self.assertTrue(row[3].startswith("**does not hold**: the network does not overtake the best of the "
                                              "others by σ = 30 px<br>"), row[3])
            self.assertIn("paired, ransac-p3p over the best other (mean ratio): higher at σ = 0 px", row[3])
            for args, message in ((["--prefix", "fam"], "--prefix and --against go together"),
                                  (["--against", "ransac-epnp"], "--prefix and --against go together"),
                                  (["--net", "ransac-p3p"], "--net and --rival need --prefix"),
                                  (["--prefix", "fam", "--against", "net-grouped"],
                                   "--against must name solvers other than net-grouped")):
                r = run("claims.py", tmp, *args)
                self.assertEqual((r.returncode, r.stdout, r.stderr), (2, "", f"claims: error: {message}\n"), args)
            r = run("claims.py", tmp, "--prefix", "nothing", "--against", "ransac-epnp")
            self.assertEqual(r.returncode, 0)
            self.assertEqual(claims_table(r.stdout)[0][2:], ("not measured: nothing_noise.csv missing",
                                                             "not measured"))

    @unittest.skipUnless(HAVE_NUMPY, f"numpy is not importable by {sys.executable}")
    def test_claim_2_has_a_row_per_preset_and_claim_1_reads_the_xz_errors_file(self):
        rows = self.claims(data("claims_paired"))
        self.assertEqual(rows[2][2:], ("not measured: net-grouped not in ransac_reference_noise.csv (could not be "
                                       "made; see the note above)", "not measured"))
        # Claim 1: EPnP/P3P is 0.8 on every problem (at 1, 10 and 30 px; 0 px is left out), a degenerate "lower",
        # in ransac_noise.errors.csv and in ransac_reference_noise.errors.csv.xz (P3P 1.5 times EPnP there); the
        # outlier sweep has no errors file.
        measured = rows[0][2].split("<br>")
        self.assertEqual([m.rsplit("; ", 1)[1] for m in measured],
                         ["paired: EPnP lower at 3, level at 0, P3P lower at 0 of 3 levels",
                          "intervals not measured: ransac_outliers.errors.csv missing",
                          "paired: EPnP lower at 3, level at 0, P3P lower at 0 of 3 levels"])
        self.assertTrue(rows[0][3].endswith("<br>paired (the sweeps with an errors file): EPnP lower at 6, level at "
                                            "0, P3P lower at 0 of 6 levels"), rows[0][3])

    @unittest.skipUnless(HAVE_NUMPY, f"numpy is not importable by {sys.executable}")
    def test_plain_and_xz_errors_files_give_the_same_table(self):
        with tempfile.TemporaryDirectory() as tmp:
            for f in os.listdir(data("claims_paired")):
                shutil.copy(data("claims_paired", f), tmp)
            with open(os.path.join(tmp, "ransac_noise.errors.csv"), "rb") as f, \
                    lzma.open(os.path.join(tmp, "ransac_noise.errors.csv.xz"), "wb") as xz:
                xz.write(f.read())
            os.remove(os.path.join(tmp, "ransac_noise.errors.csv"))
            self.assertEqual(self.claims(tmp), self.claims(data("claims_paired")))

    def test_without_errors_files_the_intervals_are_not_measured(self):
        with tempfile.TemporaryDirectory() as tmp:
            for f in os.listdir(data("claims_paired")):
                if ".errors." not in f:
                    shutil.copy(data("claims_paired", f), tmp)
            rows = self.claims(tmp)
            mean, median, _ = self.PAIRED_CLAIM2.split("<br>")
            self.assertEqual(rows[1][3], f"{mean}<br>{median}<br>{NO_RANSAC_ERRORS}")
            self.assertTrue(rows[1][2].split("<br>")[0].endswith("; " + NO_RANSAC_ERRORS), rows[1][2])
            self.assertTrue(rows[0][3].endswith("<br>intervals not measured"), rows[0][3])
            self.assertNotIn("[", "".join(m + v for _, _, m, v in rows))  # no interval anywhere

    @unittest.skipUnless(HAVE_NUMPY, f"numpy is not importable by {sys.executable}")
    def test_an_errors_file_not_of_the_csvs_run_or_malformed_is_an_error(self):
        with tempfile.TemporaryDirectory() as tmp:
            for f in os.listdir(data("claims_paired")):
                shutil.copy(data("claims_paired", f), tmp)
            path, errors_path = os.path.join(tmp, "ransac_noise.csv"), os.path.join(tmp, "ransac_noise.errors.csv")
            header, rows = read_csv(path)
            for r in rows:
                if r["solver"] == "ransac-epnp" and r["noise_px"] == "30":
                    r["err3d_mean"] = "0.25"
            write_csv(path, header, rows)
            r = run("claims.py", tmp)
            self.assertEqual((r.returncode, r.stdout, r.stderr),
                             (1, "", f"claims: error: {errors_path}: ransac-epnp at σ = 30 px: err3d_mean 0.245 over "
                                     f"its cells but 0.25 in {path} (not the run of that CSV)\n"))
            shutil.copy(data("claims_paired", "ransac_noise.csv"), path)
            with open(errors_path) as f:
                lines = f.read().splitlines()
            lines[7] += ",0.1"
            with open(errors_path, "w") as f:
                f.write("\n".join(lines) + "\n")
            r = run("claims.py", tmp)
            self.assertEqual((r.returncode, r.stdout, r.stderr),
                             (1, "", f"claims: error: {errors_path}:8: 6 fields, the header has 5\n"))


def png_size(path):
    with open(path, "rb") as f:
        head = f.read(24)
    assert head[:8] == b"\x89PNG\r\n\x1a\n" and head[12:16] == b"IHDR", path
    return struct.unpack(">II", head[16:24])


def rgb(color):
    return tuple(int(color[i:i + 2], 16) for i in (1, 3, 5))


def svg_texts(path):
    """The texts of a matplotlib SVG (drawn as paths, each after a comment holding the text)."""
    with open(path) as f:
        return [t.strip() for t in re.findall(r"<!-- (.*?) -->", f.read(), re.S)]


def scaled(rows, solver, name, factor):
    """The rows of `solver` as `name`, their error columns times `factor`."""
    out = []
    for r in rows:
        if r["solver"] == solver:
            r = dict(r, solver=name)
            for c in ("err3d_mean", "err3d_median", "err3d_q25", "err3d_q75"):
                r[c] = repr(float(r[c]) * factor)
            out.append(r)
    return out


@unittest.skipUnless(HAVE_MATPLOTLIB, f"matplotlib is not importable by {sys.executable}")
class PlotSweepTest(unittest.TestCase):
    def plot(self, out_dir, *csvs):
        return run("plot_sweep.py", *csvs, "--out-dir", out_dir)

    def test_writes_a_png_and_an_svg_with_the_curves_drawn(self):
        import matplotlib.image

        with tempfile.TemporaryDirectory() as tmp:
            # table_noise has failures (a lower panel: 12 x 5.8 in at 110 dpi), clustering_noise none (12 x 4.4).
            sources = [data("table_noise.csv"), data("claims_hold", "clustering_noise.csv")]
            r = self.plot(tmp, *sources)
            self.assertEqual((r.returncode, r.stdout), (0, ""), r.stderr)
            written = [os.path.join(tmp, f"{stem}.{ext}") for stem in ("table_noise", "clustering_noise")
                       for ext in ("png", "svg")]
            self.assertEqual(r.stderr.splitlines(), [f"plot_sweep: wrote {p}" for p in written])
            self.assertEqual(sorted(os.listdir(tmp)), sorted(os.path.basename(p) for p in written))
            self.assertEqual(png_size(written[0]), (1320, 638))
            self.assertEqual(png_size(written[2]), (1320, 484))
            for svg in (written[1], written[3]):
                self.assertGreater(os.path.getsize(svg), 10000)
                self.assertEqual(ET.parse(svg).getroot().tag, "{http://www.w3.org/2000/svg}svg")
            # Each solver's colour (plot_sweep.style_of, by name) is on the PNG: its curves were drawn.
            import plot_sweep

            solvers = {written[0]: ["ransac-epnp", "ransac-p3p", "net-grouped"],
                       written[2]: ["net-grouped", "net-ungrouped", "net-ungrouped-wide"]}
            for png, names in solvers.items():
                pixels = matplotlib.image.imread(png)[:, :, :3].reshape(-1, 3) * 255
                for name in names:
                    c = rgb(plot_sweep.style_of(names)[name][0])
                    exact = int((abs(pixels - c) < 2).all(axis=1).sum())
                    self.assertGreater(exact, 200, f"{png}: colour {c} of {name}")

    def test_a_planar_sweeps_flipped_poses_get_a_panel_of_their_own(self):
        with tempfile.TemporaryDirectory() as tmp:
            header, rows = read_csv(data("table_noise.csv"))  # has failures: one lower panel already
            header = [c for c in header if c != "flipped"] + ["flipped"]
            flipped = [dict(r, flipped=repr(0.1 * i) if r["solver"] == "ransac-p3p" else "nan")
                       for i, r in enumerate(rows)]
            unflipped = [dict(r, flipped="nan") for r in rows]
            write_csv(os.path.join(tmp, "flipped_noise.csv"), header, flipped)
            write_csv(os.path.join(tmp, "unflipped_noise.csv"), header, unflipped)
            for name in ("flipped_noise.csv", "unflipped_noise.csv"):
                self.assertEqual(self.plot(tmp, os.path.join(tmp, name)).returncode, 0)
            # 4.4 in and 1.4 in per lower panel, at 110 dpi: failures and flips, then failures only.
            self.assertEqual(png_size(os.path.join(tmp, "flipped_noise.png")), (1320, 792))
            self.assertEqual(png_size(os.path.join(tmp, "unflipped_noise.png")), (1320, 638))
            self.assertIn("of the solved)", svg_texts(os.path.join(tmp, "flipped_noise.svg")))
            self.assertNotIn("of the solved)", svg_texts(os.path.join(tmp, "unflipped_noise.svg")))

    def test_the_same_csv_gives_the_same_files(self):
        with tempfile.TemporaryDirectory() as a, tempfile.TemporaryDirectory() as b:
            for d in (a, b):
                self.assertEqual(self.plot(d, data("table_outliers.csv")).returncode, 0)
            for name in ("table_outliers.svg", "table_outliers.png"):
                with open(os.path.join(a, name), "rb") as fa, open(os.path.join(b, name), "rb") as fb:
                    self.assertEqual(fa.read(), fb.read(), name)

    def test_a_malformed_csv_is_an_error_and_the_others_are_still_drawn(self):
        with tempfile.TemporaryDirectory() as tmp:
            bad = data("claims_malformed", "ransac_noise.csv")
            r = self.plot(tmp, bad, data("table_outliers.csv"))
            self.assertEqual(r.returncode, 1)
            self.assertEqual(r.stderr.splitlines()[0],
                             f"plot_sweep: error: {bad}: not a pnpbench summary CSV, missing column(s) err3d_median")
            self.assertEqual(sorted(os.listdir(tmp)), ["table_outliers.png", "table_outliers.svg"])

    def legend(self, svg):
        """The legend entries of a figure: its texts after the legend's title line."""
        texts = svg_texts(svg)
        return texts[texts.index("range, dashed: mean") + 1:]

    def test_one_legend_entry_per_solver(self):
        with tempfile.TemporaryDirectory() as tmp:
            self.assertEqual(self.plot(tmp, data("table_noise.csv")).returncode, 0)
            self.assertEqual(self.legend(os.path.join(tmp, "table_noise.svg")),
                             ["ransac-epnp", "ransac-p3p", "net-grouped"])
            # 24 solvers (no failures): 24 entries, the figure taller than 4.4 in so that they fit.
            header, rows = read_csv(data("claims_hold", "clustering_noise.csv"))
            names = [f"s{i}" for i in range(24)]
            many = [r for i, n in enumerate(names) for r in scaled(rows, "net-grouped", n, 1 + 0.1 * i)]
            path = os.path.join(tmp, "many_noise.csv")
            write_csv(path, header, many)
            self.assertEqual(self.plot(tmp, path).returncode, 0)
            self.assertEqual(self.legend(os.path.join(tmp, "many_noise.svg")), names)
            width, height = png_size(os.path.join(tmp, "many_noise.png"))
            self.assertEqual(width, 1320)
            self.assertGreater(height, 484)

    def test_solvers_draws_only_those_in_that_order(self):
        with tempfile.TemporaryDirectory() as tmp:
            r = run("plot_sweep.py", data("table_noise.csv"), data("table_outliers.csv"), "--out-dir", tmp,
                    "--solvers", "net-grouped,ransac-epnp")
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertEqual(self.legend(os.path.join(tmp, "table_noise.svg")), ["net-grouped", "ransac-epnp"])
            # table_outliers has no net-grouped: the one of the two it has.
            self.assertEqual(self.legend(os.path.join(tmp, "table_outliers.svg")), ["ransac-epnp"])
            # Without failing solvers drawn there is no failure panel: the short figure.
            r = run("plot_sweep.py", data("table_noise.csv"), "--out-dir", tmp, "--solvers", "net-grouped")
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertEqual(self.legend(os.path.join(tmp, "table_noise.svg")), ["net-grouped"])
            self.assertEqual(png_size(os.path.join(tmp, "table_noise.png")), (1320, 484))

    def test_an_unknown_solver_is_one_line_exit_2_naming_the_solvers_there_are(self):
        with tempfile.TemporaryDirectory() as tmp:
            noise, outliers = data("table_noise.csv"), data("table_outliers.csv")
            r = run("plot_sweep.py", noise, "--out-dir", tmp, "--solvers", "ransac-epnp,hybrid-lm")
            self.assertEqual((r.returncode, r.stdout, r.stderr), (2, "", (
                f"plot_sweep: error: --solvers: no solver 'hybrid-lm' in the CSV "
                f"({noise} has ransac-epnp, ransac-p3p, net-grouped)\n")))
            r = run("plot_sweep.py", noise, outliers, "--out-dir", tmp, "--solvers", "x,net-grouped,y")
            self.assertEqual((r.returncode, r.stderr), (2, (
                f"plot_sweep: error: --solvers: no solver 'x', 'y' in any of the CSVs ({noise} has ransac-epnp, "
                f"ransac-p3p, net-grouped; {outliers} has ransac-epnp, ransac-p3p)\n")))
            self.assertEqual(os.listdir(tmp), [])
            # In one CSV but not in another: that other one is an error of its own, the first is drawn.
            r = run("plot_sweep.py", noise, outliers, "--out-dir", tmp, "--solvers", "net-grouped")
            self.assertEqual(r.returncode, 1)
            self.assertEqual(r.stderr.splitlines()[2], f"plot_sweep: error: {outliers}: none of the --solvers "
                                                       "(net-grouped) is in it (it has ransac-epnp, ransac-p3p)")
            self.assertEqual(sorted(os.listdir(tmp)), ["table_noise.png", "table_noise.svg"])
            for bad in (["--solvers", ","], ["--solvers"], ["--frobnicate"], []):
                with self.subTest(bad):
                    r = run("plot_sweep.py", *([noise] if bad else []), *bad)
                    self.assertEqual((r.returncode, len(r.stderr.splitlines())), (2, 1), r.stderr)
                    self.assertTrue(r.stderr.startswith("plot_sweep: error: "), r.stderr)

    def test_24_solvers_have_24_styles_each_by_name(self):
        import plot_sweep

        names = list(plot_sweep.KNOWN_SOLVERS) + [f"solver-{i}" for i in range(24 - len(plot_sweep.KNOWN_SOLVERS))]
        styles = plot_sweep.style_of(names)
        self.assertEqual(len(set(styles.values())), 24)
        self.assertEqual(len({c for c, _ in styles.values()}), 24)
        # A colour and its lighter shade (slot k + 10) never share a marker.
        for k in range(10):
            self.assertNotEqual(plot_sweep.STYLES[k][1], plot_sweep.STYLES[k + 10][1])
        # A known solver has its style whatever the others and its position; the paper's three keep theirs.
        for subset in (names[::-1], ["epnp-all", "ransac-epnp"], ["ransac-epnp"]):
            for name in (n for n in subset if n in plot_sweep.KNOWN_SOLVERS):
                self.assertEqual(plot_sweep.style_of(subset)[name], styles[name], name)
        self.assertEqual([plot_sweep.style_of(["net-grouped", "ransac-epnp", "ransac-p3p"])[n][0]
                          for n in ("net-grouped", "ransac-epnp", "ransac-p3p")], ["#1f77b4", "#d62728", "#2ca02c"])
        # Another name by its hash (the same in every run), moved on to a free slot where that is taken.
        self.assertEqual(plot_sweep.style_of(["mine"]), plot_sweep.style_of(["mine"]))
        slot = zlib.crc32(b"mine") % 24
        self.assertEqual(plot_sweep.style_of(["mine"])["mine"], plot_sweep.STYLES[slot])
        holder = next(n for n, s in plot_sweep.KNOWN_SOLVERS.items() if s == slot) if slot in \
            plot_sweep.KNOWN_SOLVERS.values() else None
        if holder:
            self.assertNotEqual(plot_sweep.style_of([holder, "mine"])["mine"], plot_sweep.STYLES[slot])
        # A 25th repeats a style (there are 24).
        self.assertEqual(len(set(plot_sweep.style_of(names + ["one-more"]).values())), 24)

    def test_coinciding_and_far_off_rules(self):
        import plot_sweep

        x = [0, 1, 2]
        same = plot_sweep.coincident({"a": (x, [1e-15, 0.5, 1.0]), "b": (x, [3e-15, 0.505, 0.99]),
                                      "c": (x, [1e-15, 0.5, 1.03]), "d": (x, [1e-3, 0.5, 1.0]),
                                      "e": (x, [math.nan, 0.5, 1.0]), "f": ([0, 1, 3], [1e-15, 0.5, 1.0])})
        # b: within 2 %, its first level exact to rounding (below 1e-4 of the largest value); c 3 % off; d's
        # first level is not exact; e lacks a level a has; f is at other levels.
        self.assertEqual(same, {"b": "a"})
        self.assertEqual(plot_sweep.far_off({"a": 1.0, "b": 0.2, "c": 0.24}), {"a"})
        self.assertEqual(plot_sweep.far_off({"a": 1.0, "b": 0.3, "c": 0.3}), set())
        self.assertEqual(plot_sweep.far_off({"a": 10, "b": 9, "c": 1, "d": 1}), {"a", "b"})
        # At most half of them, and never against nothing.
        self.assertEqual(plot_sweep.far_off({"a": 10, "b": 1, "c": 0.1}), {"a"})
        self.assertEqual(plot_sweep.far_off({"a": 1.0, "b": 0.0}), set())

    def test_coinciding_curves_are_noted_in_the_legend_and_a_far_off_one_is_marked(self):
        with tempfile.TemporaryDirectory() as tmp:
            header, rows = read_csv(data("claims_hold", "clustering_noise.csv"))
            # "copy" is net-grouped 1 % higher, "other" 5 % higher; "far" 100 times net-ungrouped's.
            extra = (scaled(rows, "net-grouped", "copy", 1.01) + scaled(rows, "net-grouped", "other", 1.05)
                     + scaled(rows, "net-ungrouped", "far", 100))
            path = os.path.join(tmp, "coincide_noise.csv")
            write_csv(path, header, rows + extra)
            self.assertEqual(self.plot(tmp, path).returncode, 0)
            svg = os.path.join(tmp, "coincide_noise.svg")
            self.assertEqual(self.legend(svg), ["net-grouped", "net-ungrouped", "net-ungrouped-wide",
                                                "copy (= net-grouped)", "other", "far"])
            texts = svg_texts(svg)
            self.assertIn("linear scale; △ median above the axis", texts)
            self.assertIn("log scale", texts)
            # Without "far" the linear panel has nothing off it.
            write_csv(path, header, rows + extra[:-3])
            self.assertEqual(self.plot(tmp, path).returncode, 0)
            self.assertIn("linear scale", svg_texts(svg))

    def tradeoff_csv(self, path):
        """A max_iterations sweep's summary CSV: two robust estimators over three budgets, a network and a
        non-robust solver (no params) at each."""
        import summary_csv

        rows = []
        for solver, robust, ms0, err0 in (("ransac-epnp", True, 0.5, 0.4), ("magsac", True, 1.0, 0.2),
                                          ("net-grouped", False, 0.05, 0.03), ("epnp-all", False, 0.2, 3.0)):
            for k, its in enumerate((10, 100, 1000)):
                r = {c: "nan" for c in summary_csv.COLUMNS}
                r.update(solver=solver, corr_type="point", preset="paper", noise_px="5", outlier_ratio="0.5",
                         samples="20", failures="0", failure_rate=repr(0.3 / (k + 1) if robust else 0.0),
                         err3d_mean=repr(err0 / (4 ** k) if robust else err0), err3d_median="0.01",
                         err3d_q25="0.01", err3d_q75="0.02", ms_per_solve="1", seed="1", solver_note="",
                         swept="max_iterations", invalid="0", max_iterations=str(its), cluster_size="200",
                         params=f"max_iterations={its};confidence=0.99;threshold_px=8" if robust else "",
                         ms_median=repr(ms0 * (10 ** k) if robust else ms0 * (1 + 0.01 * k)))
                rows.append(r)
        write_csv(path, summary_csv.COLUMNS, rows)
        return path

    def test_a_max_iterations_sweep_is_drawn_as_error_against_time(self):
        import matplotlib.image
        import plot_sweep
        import plot_tradeoff

        with tempfile.TemporaryDirectory() as tmp:
            csv_path = self.tradeoff_csv(os.path.join(tmp, "trade.csv"))
            robust, points = plot_tradeoff.curves(summary_csv_rows(csv_path))
            self.assertEqual(list(robust), ["ransac-epnp", "magsac"])
            self.assertEqual([lv[0] for lv in robust["magsac"]], [10, 100, 1000])
            self.assertEqual(sorted(points), ["epnp-all", "net-grouped"])
            self.assertAlmostEqual(points["net-grouped"][0], 0.0505)  # the median of its median times
            # plot_sweep.py draws it so too, as reproduce does.
            for script in ("plot_tradeoff.py", "plot_sweep.py"):
                out = os.path.join(tmp, script)
                os.mkdir(out)
                r = run(script, csv_path, "--out-dir", out)
                self.assertEqual(r.returncode, 0, r.stderr)
                self.assertEqual(sorted(os.listdir(out)), ["trade.png", "trade.svg"])
            png = os.path.join(tmp, "plot_tradeoff.py", "trade.png")
            pixels = matplotlib.image.imread(png)[:, :, :3].reshape(-1, 3) * 255
            style = plot_sweep.style_of(["ransac-epnp", "magsac", "net-grouped", "epnp-all"])
            for name in ("ransac-epnp", "magsac", "net-grouped"):
                exact = int((abs(pixels - rgb(style[name][0])) < 2).all(axis=1).sum())
                self.assertGreater(exact, 30, f"colour of {name}")
            texts = svg_texts(os.path.join(tmp, "plot_tradeoff.py", "trade.svg"))
            self.assertIn("net-grouped (no budget)", texts)
            self.assertIn("Pareto front (no failures)", texts)
            self.assertIn("median time per solve (ms, log)", texts)

    def test_the_pareto_front_keeps_the_points_no_faster_one_beats(self):
        import plot_tradeoff

        self.assertEqual(plot_tradeoff.pareto([(1, 0.5), (2, 0.6), (3, 0.1), (0.5, 2), (4, 0.1)]),
                         [(0.5, 2), (1, 0.5), (3, 0.1)])

    def test_a_sweep_over_another_variable_or_without_budget_columns_is_an_error(self):
        with tempfile.TemporaryDirectory() as tmp:
            r = run("plot_tradeoff.py", data("table_noise.csv"), "--out-dir", tmp)
            self.assertEqual(r.returncode, 1)
            self.assertIn("no column(s) params, max_iterations, ms_median", r.stderr)
            import summary_csv

            path = self.tradeoff_csv(os.path.join(tmp, "noise.csv"))
            rows = summary_csv.read_summary(path)
            for row in rows:
                row["swept"] = "noise_px"
            write_csv(path, summary_csv.COLUMNS, rows)
            r = run("plot_tradeoff.py", path, "--out-dir", tmp)
            self.assertEqual(r.returncode, 1)
            self.assertIn("swept over noise_px, not max_iterations", r.stderr)
            self.assertEqual(os.listdir(tmp), ["noise.csv"])


def summary_csv_rows(path):
    import summary_csv

    return summary_csv.read_summary(path)


HEAD = ["# pnpbench errors v1", "# name test_noise", "# swept noise_px", "# failure_policy exclude"]


def write_errors(path, solvers, rows, head=HEAD):
    """An errors file (xz-compressed where path ends in .xz): the '#' lines, the header, one line per row
    (level, index, cell...; None is an empty cell)."""
    lines = head + ["level,index," + ",".join(solvers)]
    lines += [",".join("" if c is None else str(c) for c in row) for row in rows]
    with (lzma.open if path.endswith(".xz") else open)(path, "wt") as f:
        f.write("\n".join(lines) + "\n")
    return path


def halves():
    """Two levels of ten problems: a's errors (i + 1) / 8 and (i + 1) / 4, b's exactly twice a's (binary
    fractions: the file's text reads back to exactly these floats)."""
    return [(x, i, (i + 1) / d, 2 * (i + 1) / d) for x, d in ((0, 8), (5, 4)) for i in range(10)]


@unittest.skipUnless(HAVE_NUMPY, f"numpy is not importable by {sys.executable}")
class PairedTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.addCleanup(self.tmp.cleanup)

    def path(self, name):
        return os.path.join(self.tmp.name, name)

    def test_reads_the_file_pnpbench_writes(self):
        path = write_errors(self.path("e.errors.csv"), ["ransac-epnp", "net-grouped"],
                            [(0, 0, "1.23456789e-07", "0.0345678912"), (0, 1, "3.1e-07", None),
                             (0.5, 0, None, "0.0412")])
        e = paired.read_errors(path)
        self.assertEqual((e["path"], e["solvers"], list(e["levels"])), (path, ["ransac-epnp", "net-grouped"], [0, 0.5]))
        self.assertEqual(e["meta"], {"name": "test_noise", "swept": "noise_px", "failure_policy": "exclude"})
        np.testing.assert_array_equal(paired.cells(e, "ransac-epnp", 0.0), [1.23456789e-07, 3.1e-07])
        np.testing.assert_array_equal(paired.cells(e, "net-grouped", 0.0), [0.0345678912, np.nan])
        np.testing.assert_array_equal(paired.cells(e, "ransac-epnp", 0.5), [np.nan])
        with self.assertRaises(ValueError) as c:
            paired.cells(e, "p3p", 0.0)
        self.assertEqual(str(c.exception), f"{path}: no solver 'p3p' (it has ransac-epnp, net-grouped)")
        with self.assertRaises(ValueError) as c:
            paired.cells(e, "net-grouped", 7.0)
        self.assertEqual(str(c.exception), f"{path}: no level 7 of noise_px")

    def test_twice_the_error_is_half_with_a_degenerate_interval(self):
        e = paired.read_errors(write_errors(self.path("e.errors.csv"), ["a", "b"], halves()))
        for x in (0.0, 5.0):
            r = paired.compare(e, "a", "b", x)
            self.assertEqual(r, {"level": x, "n": 10, "dropped": 0, "better": 1.0, "mean_ratio": 0.5,
                                 "mean_interval": (0.5, 0.5), "median_ratio": 0.5, "median_interval": (0.5, 0.5)})
            self.assertEqual(paired.verdict(r["mean_interval"]), "lower")
            r = paired.compare(e, "b", "a", x)
            self.assertEqual((r["better"], r["mean_ratio"], r["mean_interval"]), (0.0, 2.0, (2.0, 2.0)))
            self.assertEqual(paired.verdict(r["median_interval"]), "higher")

    def test_b_from_a_second_file_is_paired_by_problem_index(self):
        # The second file holds b (twice a) on problems 0..4 of each level only, in reverse order, plus a
        # problem 40 that the first lacks: the pairs are the five common problems, matched by index.
        e = paired.read_errors(write_errors(self.path("e.errors.csv"), ["a", "b"], halves()))
        rows = [(x, i, 0.0, 2 * a) for x, i, a, _ in reversed(halves()) if i < 5] + [(5, 40, 0.0, 1e9)]
        f = paired.read_errors(write_errors(self.path("f.errors.csv"), ["c", "b"], rows))
        for x in (0.0, 5.0):
            r = paired.compare(e, "a", "b", x, errors_b=f)
            self.assertEqual((r["n"], r["dropped"], r["mean_ratio"], r["mean_interval"], r["median_interval"]),
                             (5, 0, 0.5, (0.5, 0.5), (0.5, 0.5)))
        with self.assertRaisesRegex(ValueError, "no solver 'a'"):
            paired.compare(e, "a", "a", 0.0, errors_b=f)
        g = paired.read_errors(write_errors(self.path("g.errors.csv"), ["b"], [(0, 20, 1.0)]))
        with self.assertRaisesRegex(ValueError, "no problem of level 0 in common"):
            paired.compare(e, "a", "b", 0.0, errors_b=g)
        r = run("paired.py", "compare", e["path"], "a", "b", "--b-file", f["path"], "--level", "5")
        self.assertEqual((r.returncode, r.stdout), (0, "noise_px = 5: n = 5, a better on 100 %, mean ratio 0.5 "
                                                       "[0.5, 0.5] (lower), median ratio 0.5 [0.5, 0.5] (lower)\n"))
        other = write_errors(self.path("o.errors.csv"), ["b"], [(0.1, 0, 1.0)],
                             head=["# pnpbench errors v1", "# swept outlier_ratio"])
        r = run("paired.py", "compare", e["path"], "a", "b", "--b-file", other)
        self.assertEqual((r.returncode, r.stdout, r.stderr),
                         (2, "", f"paired: error: {e['path']} sweeps noise_px, {other} outlier_ratio\n"))

    def test_ratios_tables_every_shared_solver_paired_by_index(self):
        # File a: a and b on two levels of ten problems; file b: b at twice a's errors and c, on problems 0..4.
        e = write_errors(self.path("e.errors.csv"), ["a", "b"], halves())
        rows = [(x, i, 2 * a, 1.0) for x, i, a, _ in halves() if i < 5]
        f = write_errors(self.path("f.errors.csv"), ["a", "c"], rows)
        r = run("paired.py", "ratios", e, f)
        self.assertEqual((r.returncode, r.stderr), (0, ""))
        self.assertEqual(r.stdout, "| noise_px | a |\n| --- | --- |\n| 0 | 0.5 (lower) |\n| 5 | 0.5 (lower) |\n")
        g = write_errors(self.path("g.errors.csv"), ["a", "b"], [(x, i, a, b) for x, i, a, b in halves() if i < 5])
        r = run("paired.py", "ratios", e, g, "--solvers", "b,a")
        self.assertEqual(r.stdout.splitlines()[:3], ["| noise_px | b | a |", "| --- | --- | --- |",
                                                     "| 0 | 1 (level) | 1 (level) |"])
        for args, message in (((e, f, "--solvers", "b"), f"b not in both {e} and {f}"),
                              ((f, write_errors(self.path("h.errors.csv"), ["z"], [(0, 0, 1.0)])),
                               f"{f} and {self.path('h.errors.csv')} have no solver in common")):
            r = run("paired.py", "ratios", *args)
            self.assertEqual((r.returncode, r.stdout, r.stderr), (2, "", f"paired: error: {message}\n"))

    def test_identical_columns_are_level(self):
        e = paired.read_errors(write_errors(self.path("e.errors.csv"), ["a", "b"],
                                            [(x, i, a, a) for x, i, a, _ in halves()]))
        r = paired.compare(e, "a", "b", 0.0)
        self.assertEqual((r["better"], r["mean_ratio"], r["mean_interval"], r["median_interval"]),
                         (0.0, 1.0, (1.0, 1.0), (1.0, 1.0)))
        self.assertEqual(paired.verdict(r["mean_interval"]), "level")

    def test_problems_with_an_empty_cell_are_dropped_and_counted(self):
        rows = [list(r) for r in halves()]
        rows[2][2] = rows[5][2] = rows[5][3] = rows[7][3] = None  # level 0: problems 2, 5 and 7 lose a cell
        e = paired.read_errors(write_errors(self.path("e.errors.csv"), ["a", "b"], rows))
        r = paired.compare(e, "a", "b", 0.0)
        self.assertEqual((r["n"], r["dropped"], r["better"], r["mean_ratio"], r["mean_interval"]),
                         (7, 3, 1.0, 0.5, (0.5, 0.5)))
        self.assertEqual((paired.compare(e, "a", "b", 5.0)["n"], paired.compare(e, "a", "b", 5.0)["dropped"]), (10, 0))
        # Where no problem has both cells there is nothing to compare.
        e = paired.read_errors(write_errors(self.path("f.errors.csv"), ["a", "b"], [(0, 0, 1, None), (0, 1, None, 1)]))
        r = paired.compare(e, "a", "b", 0.0)
        self.assertEqual((r["n"], r["dropped"], paired.verdict(r["mean_interval"])), (0, 2, "n/a"))
        self.assertTrue(math.isnan(r["mean_ratio"]) and math.isnan(r["better"]))

    def test_the_interval_is_the_paired_percentile_bootstrap_of_the_fixed_seed(self):
        # Errors where the ratio varies from problem to problem: a reference bootstrap written out here (one
        # resample of the problem indices for both solvers, numpy.random.default_rng(2020)) gives the same bounds.
        a = [0.01 * (i + 1) for i in range(10)]
        b = [0.05, 0.01, 0.2, 0.02, 0.08, 0.03, 0.09, 0.1, 0.04, 0.3]
        e = paired.read_errors(write_errors(self.path("e.errors.csv"), ["a", "b"],
                                            [(1, i, a[i], b[i]) for i in range(10)]))
        a, b = paired.cells(e, "a", 1.0), paired.cells(e, "b", 1.0)
        self.assertEqual((paired.SEED, paired.RESAMPLES), (2020, 10_000))
        for resamples in (paired.RESAMPLES, 500):
            idx = np.random.default_rng(2020).integers(0, 10, size=(resamples, 10))
            r = paired.compare(e, "a", "b", 1.0, resamples=resamples)
            self.assertEqual(r["mean_interval"], tuple(np.percentile(a[idx].mean(1) / b[idx].mean(1), [2.5, 97.5])))
            self.assertEqual(r["median_interval"],
                             tuple(np.percentile(np.median(a[idx], 1) / np.median(b[idx], 1), [2.5, 97.5])))
            self.assertEqual((r["better"], r["mean_ratio"]), (0.6, a.mean() / b.mean()))
            self.assertLess(r["mean_interval"][0], r["mean_ratio"])
            self.assertLess(r["mean_ratio"], r["mean_interval"][1])
        self.assertEqual(paired.compare(e, "a", "b", 1.0), paired.compare(e, "a", "b", 1.0))
        self.assertNotEqual(paired.compare(e, "a", "b", 1.0)["mean_interval"],
                            paired.compare(e, "a", "b", 1.0, seed=7)["mean_interval"])
        # medians=False (claims.py's level counts) gives the same mean interval, and no median interval.
        without = paired.compare(e, "a", "b", 1.0, medians=False)
        self.assertEqual(without["mean_interval"], paired.compare(e, "a", "b", 1.0)["mean_interval"])
        self.assertTrue(all(math.isnan(v) for v in without["median_interval"]))

    def test_unpaired_resamples_each_file_on_its_own(self):
        a = [0.01 * (i + 1) for i in range(10)]
        b = [0.03, 0.01, 0.2, 0.02, 0.08, 0.05]
        ea = paired.read_errors(write_errors(self.path("a.errors.csv"), ["net"], [(5, i, v) for i, v in enumerate(a)]
                                             + [(5, 10, None)]))
        eb = paired.read_errors(write_errors(self.path("b.errors.csv"), ["net"], [(5, i, v) for i, v in enumerate(b)]))
        r = paired.unpaired(ea, eb, "net", 5.0)
        rng = np.random.default_rng(2020)
        ia, ib = rng.integers(0, 10, size=(10_000, 10)), rng.integers(0, 6, size=(10_000, 6))
        a, b = np.array(a), np.array(b)
        self.assertEqual(r, {"level": 5.0, "n_a": 10, "n_b": 6, "dropped_a": 1, "dropped_b": 0,
                             "mean_ratio": a.mean() / b.mean(), "median_ratio": np.median(a) / np.median(b),
                             "mean_interval": tuple(np.percentile(a[ia].mean(1) / b[ib].mean(1), [2.5, 97.5])),
                             "median_interval": tuple(np.percentile(np.median(a[ia], 1) / np.median(b[ib], 1),
                                                                    [2.5, 97.5]))})
        # Constant errors, twice as large in b: the ratio is 0.5 in every resample.
        ec = paired.read_errors(write_errors(self.path("c.errors.csv"), ["net"], [(5, i, 0.25) for i in range(4)]))
        ed = paired.read_errors(write_errors(self.path("d.errors.csv"), ["net"], [(5, i, 0.5) for i in range(9)]))
        r = paired.unpaired(ec, ed, "net", 5.0)
        self.assertEqual((r["mean_ratio"], r["mean_interval"], r["median_interval"]), (0.5, (0.5, 0.5), (0.5, 0.5)))

    def test_verdict_words(self):
        cases = {(0.5, 0.9): "lower", (1.1, 2.0): "higher", (0.9, 1.1): "level", (1.0, 1.0): "level",
                 (0.5, 1.0): "level", (1.0, 1.5): "level", (math.nan, math.nan): "n/a"}
        self.assertEqual({i: paired.verdict(i) for i in cases}, cases)

    def test_malformed_files_are_errors_naming_the_file_and_line(self):
        # (the '#' lines, the rows, the header line in place of 'level,index,a,b' where not None, the line named)
        good = [(0, 0, 0.1, 0.2), (0, 1, 0.1, 0.2)]
        cases = [
            (HEAD, [], None, 5, "no rows after the header"),
            (["level,index,a,b"], good, None, 1,
             "not a pnpbench errors file (expected '# pnpbench errors v1' on its first line)"),
            (["# pnpbench errors v2"] + HEAD[1:], good, None, 1,
             "unknown version line '# pnpbench errors v2' (this reader knows '# pnpbench errors v1')"),
            (HEAD, good, "level,a,b", 5, "missing header (expected 'level,index,SOLVER...' after the '#' lines)"),
            (HEAD, good, "level,index", 5, "missing header (expected 'level,index,SOLVER...' after the '#' lines)"),
            (HEAD, good, "level,index,a,a", 5, "bad or repeated solver name 'a' in the header"),
            (HEAD, good, "level,index,a,b c", 5, "bad or repeated solver name 'b c' in the header"),
            (HEAD, good + [(0, 2, 0.1)], None, 8, "3 fields, the header has 4"),
            (HEAD, good + [(0, 2, 0.1, 0.2, 0.3)], None, 8, "5 fields, the header has 4"),
            (HEAD, good + [(0, 2, "x", 0.2)], None, 8, "a: 'x' is not an error (a number >= 0, or empty)"),
            (HEAD, good + [(0, 2, 0.1, "nan")], None, 8, "b: 'nan' is not an error (a number >= 0, or empty)"),
            (HEAD, good + [(0, 2, -0.1, 0.2)], None, 8, "a: '-0.1' is not an error (a number >= 0, or empty)"),
            (HEAD, good + [("x", 2, 0.1, 0.2)], None, 8, "level 'x' or index '2' is not a number"),
            (HEAD, good + [(0, 1.5, 0.1, 0.2)], None, 8, "level '0' or index '1.5' is not a number"),
            (HEAD, good + [("0.0", 1, 0.1, 0.2)], None, 8, "problem (level 0.0, index 1) appears twice"),
        ]
        for head, rows, header, line, message in cases:
            with self.subTest(message):
                path = write_errors(self.path("bad.errors.csv"), ["a", "b"], rows, head)
                if header is not None:
                    with open(path) as f:
                        text = f.read()
                    with open(path, "w") as f:
                        f.write(text.replace("level,index,a,b\n", header + "\n"))
                with self.assertRaises(ValueError) as c:
                    paired.read_errors(path)
                self.assertEqual(str(c.exception), f"{path}:{line}: {message}")
        empty = self.path("empty.errors.csv")
        open(empty, "w").close()
        with self.assertRaises(ValueError) as c:
            paired.read_errors(empty)
        self.assertEqual(str(c.exception), f"{empty}:1: not a pnpbench errors file (expected '# pnpbench errors "
                                           "v1' on its first line)")
        path = self.path("bad.errors.csv.xz")
        with open(path, "wb") as f:
            f.write(b"not xz data")
        with self.assertRaises(ValueError) as c:
            paired.read_errors(path)
        self.assertTrue(str(c.exception).startswith(f"{path}: cannot be read ("), str(c.exception))

    def test_xz_reads_as_plain(self):
        rows = [list(r) for r in halves()]
        rows[3][3] = None
        plain = paired.read_errors(write_errors(self.path("e.errors.csv"), ["a", "b"], rows))
        xz = paired.read_errors(write_errors(self.path("e.errors.csv.xz"), ["a", "b"], rows))
        self.assertEqual((xz["path"], xz["meta"], xz["solvers"]), (self.path("e.errors.csv.xz"), plain["meta"],
                                                                   plain["solvers"]))
        self.assertEqual(list(xz["levels"]), list(plain["levels"]))
        for x in plain["levels"]:
            for s in ("a", "b"):
                np.testing.assert_array_equal(paired.cells(xz, s, x), paired.cells(plain, s, x))
        self.assertEqual(paired.compare(xz, "a", "b", 0.0), paired.compare(plain, "a", "b", 0.0))

    def test_cli(self):
        path = write_errors(self.path("e.errors.csv"), ["a", "b"], halves())
        half = "mean ratio 0.5 [0.5, 0.5] (lower), median ratio 0.5 [0.5, 0.5] (lower)"
        r = run("paired.py", "compare", path, "a", "b")
        self.assertEqual((r.returncode, r.stdout, r.stderr),
                         (0, f"noise_px = 0: n = 10, a better on 100 %, {half}\n"
                             f"noise_px = 5: n = 10, a better on 100 %, {half}\n", ""))
        r = run("paired.py", "compare", path, "b", "a", "--level", "5")
        self.assertEqual((r.returncode, r.stdout), (0, "noise_px = 5: n = 10, b better on 0 %, mean ratio 2 [2, 2] "
                                                       "(higher), median ratio 2 [2, 2] (higher)\n"))
        other = write_errors(self.path("f.errors.csv"), ["a", "b"], [(5, i, 0.5, None) for i in range(4)])
        r = run("paired.py", "unpaired", other, path, "b", "--level", "5")
        self.assertEqual((r.returncode, r.stdout), (0, "noise_px = 5: n = 0 against 10 (empty cells 4 and 0), "
                                                       "mean ratio nan [nan, nan] (n/a), median ratio nan [nan, nan] "
                                                       "(n/a)\n"))
        r = run("paired.py", "unpaired", other, path, "a")
        self.assertEqual(r.returncode, 0)
        self.assertTrue(r.stdout.startswith("noise_px = 5: n = 4 against 10 (empty cells 0 and 0), mean ratio 0.364 ["),
                        r.stdout)

    def test_cli_errors_are_one_line_and_exit_2(self):
        path = write_errors(self.path("e.errors.csv"), ["a", "b"], halves())
        bad = write_errors(self.path("bad.errors.csv"), ["a", "b"], [(0, 0, 0.1)])
        cases = [
            ((), None),
            (("compare", path, "a"), None),
            (("compare", path, "a", "b", "--level", "x"), None),
            (("frobnicate",), None),
            (("compare", path, "a", "c"), f"{path}: no solver 'c' (it has a, b)"),
            (("compare", path, "a", "b", "--level", "7"), f"{path}: no level 7 of noise_px"),
            (("compare", bad, "a", "b"), f"{bad}:6: 3 fields, the header has 4"),
            (("unpaired", path, self.path("missing.errors.csv"), "a"), None),
        ]
        for args, message in cases:
            with self.subTest(args):
                r = run("paired.py", *args)
                self.assertEqual((r.returncode, r.stdout, len(r.stderr.splitlines())), (2, "", 1), r.stderr)
                self.assertTrue(r.stderr.startswith("paired: error: "), r.stderr)
                if message:
                    self.assertEqual(r.stderr, f"paired: error: {message}\n")


PROSE_DOCS = ["README.md", os.path.join("results", "README.md")] + sorted(
    os.path.join("docs", f) for f in os.listdir(os.path.join(ROOT, "docs")) if f.endswith(".md"))
SIMPLE_MARK = re.compile(r'<!--=\s*(?P<path>[^:]+?)\s*:\s*v\("(?P<solver>[^"]+)",\s*(?P<level>[-+0-9.e]+)'
                         r'(?:,\s*"(?P<column>\w+)")?\)\s*-->')


class CheckProseTest(unittest.TestCase):
    """plots/check_prose.py: quoted numbers and generated blocks against their CSVs; the project's own documents."""

    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="pnpbench-prose-")
        self.addCleanup(shutil.rmtree, self.tmp)
        shutil.copytree(PLOTS, os.path.join(self.tmp, "plots"))
        shutil.copy(data("table_noise.csv"), os.path.join(self.tmp, "noise.csv"))

    def write(self, name, text):
        path = os.path.join(self.tmp, name)
        with open(path, "w") as f:
            f.write(text)
        return path

    def check(self, *args):
        r = run("check_prose.py", "--root", self.tmp, *args)
        return r.returncode, r.stdout, r.stderr

    def test_quoted_values_match_at_the_decimals_shown(self):
        # table_noise.csv: ransac-epnp's err3d_mean is 0.0321 at 10 px, 12.3456 at 5 px with 3 failures of 10.
        doc = self.write("ok.md", 'EPnP: 0.032<!--= noise.csv: v("ransac-epnp", 10) --> at 10 px, '
                                  '12.35<!--= noise.csv: v("ransac-epnp", 5) -->, fails 30 %<!--= noise.csv: '
                                  '100 * v("ransac-epnp", 5, "failure_rate") --> of the time; median 0.0123<!--= '
                                  'noise.csv: v("ransac-epnp", 10, "err3d_median") -->.\n')
        self.assertEqual(self.check(doc), (0, f"check_prose: 4 marks in 1 file(s) match their CSVs\n", ""))

    def test_a_changed_value_fails_with_file_line_and_both_numbers(self):
        doc = self.write("stale.md", "line one\nEPnP: 0.0322<!--= noise.csv: v(\"ransac-epnp\", 10) -->\n")
        rc, out, err = self.check(doc)
        self.assertEqual((rc, out), (1, ""))
        self.assertIn(f"{doc}:2: quotes 0.0322, noise.csv: v(\"ransac-epnp\", 10) = 0.0321000 (rounds to 0.0321)", err)

    def test_generated_blocks_are_compared_and_fixed(self):
        block = ("<!-- generated by: plots/table.py noise.csv --levels 0 --solvers ransac-p3p -->\n{}\n"
                 "<!-- end generated -->\n")
        good = "| σ px | ransac-p3p |\n| --- | --- |\n| 0 | **0** |"
        doc = self.write("gen.md", "intro\n" + block.format(good.replace("**0**", "**1**")))
        rc, _, err = self.check(doc)
        self.assertEqual(rc, 1)
        self.assertIn("gen.md:5: generated block of 'plots/table.py noise.csv --levels 0 --solvers ransac-p3p' is "
                      "stale: line 3 reads '| 0 | **1** |', the command prints '| 0 | **0** |'", err)
        self.assertEqual(self.check(doc, "--fix")[0], 0)
        with open(doc) as f:
            self.assertEqual(f.read(), "intro\n" + block.format(good))
        self.assertEqual(self.check(doc)[0], 0)

    def test_csv_table_prints_chosen_columns_and_rows_as_written(self):
        r = run("csv_table.py", data("table_noise.csv"), "--columns", "solver,noise_px,err3d_mean", "--where",
                "solver~ransac-.*", "--where", "noise_px=0", "--headings", "solver,σ px,mean")
        self.assertEqual((r.returncode, r.stdout, r.stderr),
                         (0, "| solver | σ px | mean |\n| --- | --- | --- |\n| ransac-epnp | 0 | 2.4e-07 |\n"
                             "| ransac-p3p | 0 | 0 |\n", ""))
        r = run("csv_table.py", data("table_noise.csv"), "--columns", "solver", "--where", "solver=nope")
        self.assertEqual((r.returncode, r.stdout), (1, ""))
        self.assertIn("no row where solver = nope", r.stderr)
        r = run("csv_table.py", data("table_noise.csv"), "--columns", "solver", "--where", "solver")
        self.assertEqual(r.returncode, 2)

    def test_marks_that_cannot_be_read_exit_2(self):
        cases = {'0.1<!--= missing.csv: v("ransac-epnp", 10) -->': "no file missing.csv",
                 '0.1<!--= noise.csv: v("nope", 10) -->': "no solver 'nope'",
                 '0.1<!--= noise.csv: v("ransac-epnp", 7) -->': "solver 'ransac-epnp' has no noise_px = 7",
                 '0.1<!--= noise.csv: open("x") -->': "cannot evaluate 'open(\"x\")'",
                 'no number <!--= noise.csv: v("ransac-epnp", 10) -->': "without a number before it",
                 "<!-- generated by: plots/table.py nothing.csv -->\nx\n": "without '<!-- end generated -->'",
                 "<!-- generated by: plots/claims.py --rival the_family's -->\n<!-- end generated -->\n":
                     "cannot be split into arguments (No closing quotation)"}
        for i, (text, message) in enumerate(cases.items()):
            doc = self.write(f"bad{i}.md", text + "\n")
            rc, out, err = self.check(doc)
            self.assertEqual((rc, out), (2, ""), text)
            self.assertIn(message, err, text)

    def test_the_projects_documents_match_their_csvs(self):
        # README.md, results/README.md and docs/*.md: every quoted value and generated block. The count guards
        # against marks lost in an edit (results/README.md alone carried 167 when the check came in).
        r = run("check_prose.py", *[os.path.join(ROOT, d) for d in PROSE_DOCS])
        self.assertEqual(r.returncode, 0, r.stderr)
        m = re.fullmatch(r"check_prose: (\d+) marks in (\d+) file\(s\) match their CSVs\n", r.stdout)
        self.assertIsNotNone(m, r.stdout)
        self.assertEqual(int(m.group(2)), len(PROSE_DOCS))
        self.assertGreaterEqual(int(m.group(1)), 150)

    def test_an_edited_copy_of_a_quoted_csv_fails_the_results_readme(self):
        # The doc check can fail: copy results/ (the weights aside) and the documents, change the cell that the
        # first plain v(...) mark of results/README.md quotes by 10 %, and the check names that line.
        with open(os.path.join(ROOT, "results", "README.md")) as f:
            text = f.read()
        # The first such mark on a CSV without a per-problem errors file beside it: an edited CSV with one
        # would no longer be of its errors file's run, which claims.py and paired.py refuse (exit 2).
        def has_errors_file(mark):
            stem = os.path.join(ROOT, mark.group("path"))[:-len(".csv")]
            return any(os.path.exists(stem + ext) for ext in (".errors.csv", ".errors.csv.xz"))

        m = next((m for m in SIMPLE_MARK.finditer(text) if not has_errors_file(m)), None)
        self.assertIsNotNone(m, "results/README.md quotes no value with a plain v(...) mark")
        shutil.copytree(os.path.join(ROOT, "results"), os.path.join(self.tmp, "results"),
                        ignore=shutil.ignore_patterns("models"))
        path = os.path.join(self.tmp, m.group("path"))
        with open(path, newline="") as f:
            lines = f.read().split("\n")
        header = lines[0].split(",")
        column = header.index(m.group("column") or "err3d_mean")
        solver, level = m.group("solver"), float(m.group("level"))
        swept = [r.split(",") for r in lines[1:] if r]
        edited = 0
        for i, line in enumerate(lines[1:], 1):
            cells = line.split(",")
            if len(cells) == len(header) and cells[0] == solver and level in (float(cells[3]), float(cells[4])):
                cells[column] = repr(float(cells[column]) * 1.1)
                lines[i] = ",".join(cells)
                edited += 1
        self.assertGreaterEqual(edited, 1, swept[:1])
        with open(path, "w", newline="") as f:
            f.write("\n".join(lines))
        copy = os.path.join(self.tmp, "results", "README.md")
        r = run("check_prose.py", "--root", self.tmp, copy)
        line = text[:m.start()].count("\n") + 1
        self.assertEqual(r.returncode, 1, r.stderr)
        self.assertIn(f"{copy}:{line}: quotes ", r.stderr)


if __name__ == "__main__":
    if sys.argv[1:2] == ["PlotSweepTest"] and not HAVE_MATPLOTLIB:
        print(f"SKIPPED: matplotlib is not importable by {sys.executable} (Debian: apt-get install "
              "python3-matplotlib)")
        sys.exit(SKIP)
    if sys.argv[1:2] == ["PairedTest"] and not HAVE_NUMPY:
        print(f"SKIPPED: numpy is not importable by {sys.executable} (Debian: apt-get install python3-numpy)")
        sys.exit(SKIP)
    unittest.main()
