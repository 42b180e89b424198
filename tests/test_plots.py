#!/usr/bin/python3
"""Tests of the Python scripts under plots/: summary_csv.py, table.py, claims.py and plot_sweep.py.

    /usr/bin/python3 tests/test_plots.py [SummaryCsvTest|TableTest|ClaimsTest|PlotSweepTest] [-v]

Each test runs a script (with this interpreter) on the small summary CSVs of tests/data/plots/ (hand-written,
in the exact column format pnpbench writes: see tests/data/README.md) and compares what it prints with the
expected text. CTest runs one class per test (tests/CMakeLists.txt). PlotSweepTest needs matplotlib: run
alone without it, it exits 77, which CTest reports as skipped (SKIP_RETURN_CODE).
"""

import csv
import io
import errno
import math
import os
import shutil
import struct
import subprocess
import sys
import tempfile
import unittest
import xml.etree.ElementTree as ET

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
        fixtures = [os.path.join(d, f) for d, _, fs in os.walk(DATA) for f in fs if f.endswith(".csv")]
        self.assertGreaterEqual(len(fixtures), 20)
        for path in fixtures:
            if "malformed" in path:
                continue
            header, rows = read_csv(path)
            self.assertEqual(header, PNPBENCH_HEADER, path)
            self.assertTrue(rows, path)
            self.assertTrue(all(len(r) == len(header) and None not in r for r in rows), path)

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

# The verdict column of claims.py on each fixture set, claim 1 to 5. claims_hold: every claim holds,
# claims_fail: none does, claims_partly: each claim's middle verdict. The numbers follow from the fixtures:
# claim 1: P3P/EPnP median-error ratios 1.02, 1.06, 1.08 (noise, sigma > 0) and 1, 1.04, 1.2 (outliers),
# median of the two sweeps' medians 1.05 <= 1.10; EPnP fails once at r = 0.5. Claim 2: net-grouped below the
# better RANSAC from 10 px, RANSAC 3x the network at 30 px. Claim 3: ungrouped 2x, wide 1.5x the grouped error
# everywhere. Claim 4: best voting 0.06 and 0.1 against the network's 0.05 and 0.06 at 10 and 30 px. Claim 5:
# the network 0.5 ms against voting 3 ms and RANSAC-EPnP 30 ms (50 ms in claims_fail).
VERDICTS = {
    "claims_hold": [
        "**holds**: P3P/EPnP error ratio 1.05 (median over sweeps); EPnP fails more often at high outlier ratios",
        "**holds**: RANSAC better at σ ≤ 1 px, the network from σ = 10 px, ×3 at σ = 30 px",
        "**holds**: grouped lower at every level against both ablations (median ratio ≥ ×1.5)",
        "**holds**: voting better at σ ≤ 1 px, the network from σ = 10 px",
        "**not tested as stated** (the paper times a GPU image pipeline); on pnpbench's CPU solves the network "
        "is the fastest, as in the paper",
    ],
    "claims_partly": [
        "**roughly**: the same shape and order of magnitude, but EPnP's median error is lower at 6 of 6 levels "
        "(P3P/EPnP ×1.3)",
        "**partly**: the network wins from σ = 10 px (×1.2 at σ = 30 px)",
        "**holds** at 9 of 10 levels (sweeps × ablations); median ratios ×1.5 or more",
        "**partly**: the network wins from σ = 1 px, but voting is not better at σ ≤ 1 px",
        "**not tested as stated** (the paper times a GPU image pipeline); on pnpbench's CPU solves the network "
        "is the fastest, as in the paper",
    ],
    "claims_fail": [
        "**does not hold**: P3P/EPnP error ratio ×2",
        "**does not hold**: the network does not overtake RANSAC by σ = 30 px",
        "**does not hold**: grouped lower at only 0 of 10 levels",
        "**does not hold**: the network does not overtake voting by σ = 30 px",
        "**not tested as stated** (the paper times a GPU image pipeline); on pnpbench's CPU solves the ordering "
        "differs from the paper's",
    ],
}

# The measured column of claims_hold, claim by claim.
MEASURED_HOLD = [
    "ransac_noise: P3P/EPnP median-error ratio 1.06 (median over the levels; range 1.02–1.08); most failures "
    "EPnP 0.0 %, P3P 0.0 %<br>ransac_outliers: P3P/EPnP median-error ratio 1.04 (median over the levels; range "
    "1–1.2); most failures EPnP 10.0 %, P3P 0.0 %",
    "ransac_noise (median error): σ = 0 px: best of ransac-epnp/ransac-p3p 1e-07 vs net-grouped 0.05; σ = 1 px: "
    "best of ransac-epnp/ransac-p3p 0.001 vs net-grouped 0.05; net-grouped lower from σ = 10 px on (on the mean: "
    "σ = 30 px); at σ = 30 px the best other is ×3 the network's<br>ransac_outliers (median error): r = 0: best "
    "of ransac-epnp/ransac-p3p 0.01 vs net-grouped 0.06; net-grouped lower from r = 0.25 on (on the mean: r = "
    "0.25); at r = 0.5 the best other is ×2.5 the network's",
    "clustering_noise: net-ungrouped/grouped median error ratio 2 (range 2–2); grouped lower at 3 of 3 levels<br>"
    "clustering_noise: net-ungrouped-wide/grouped median error ratio 1.5 (range 1.5–1.5); grouped lower at 3 of 3 "
    "levels<br>clustering_outliers: net-ungrouped/grouped median error ratio 2 (range 2–2); grouped lower at 2 of "
    "2 levels<br>clustering_outliers: net-ungrouped-wide/grouped median error ratio 1.5 (range 1.5–1.5); grouped "
    "lower at 2 of 2 levels",
    "pvnet_noise (median error): σ = 0 px: best of pvnet-voting/pvnet-uncertainty 0.0005 vs net-grouped 0.1; "
    "σ = 1 px: best of pvnet-voting/pvnet-uncertainty 0.002 vs net-grouped 0.1; net-grouped lower from σ = 10 px "
    "on (on the mean: σ = 10 px); at σ = 30 px the best other is ×1.67 the network's<br>pvnet_outliers (median "
    "error): r = 0: best of pvnet-voting/pvnet-uncertainty 0.01 vs net-grouped 0.1; net-grouped lower from none "
    "on (on the mean: none); at r = 0.5 the best other is ×0.6 the network's",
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
        self.assertEqual([n for n, _, _, _ in rows], ["1", "2", "3", "4", "5"])
        return rows

    def test_verdicts_where_every_claim_holds_partly_holds_and_fails(self):
        for name, expected in VERDICTS.items():
            with self.subTest(name):
                self.assertEqual([v for _, _, _, v in self.claims(data(name))], expected)

    def test_each_verdict_flips_between_the_holding_and_the_failing_fixtures(self):
        hold = [v for _, _, _, v in self.claims(data("claims_hold"))]
        fail = [v for _, _, _, v in self.claims(data("claims_fail"))]
        for i in range(4):
            self.assertTrue(hold[i].startswith("**holds**:"), hold[i])
            self.assertTrue(fail[i].startswith("**does not hold**:"), fail[i])
        self.assertTrue(hold[4].endswith("the network is the fastest, as in the paper"), hold[4])
        self.assertTrue(fail[4].endswith("the ordering differs from the paper's"), fail[4])

    def test_measured_column(self):
        rows = self.claims(data("claims_hold"))
        self.assertEqual([m for _, _, m, _ in rows], MEASURED_HOLD)
        self.assertTrue(rows[0][1].startswith("RANSAC-EPnP and RANSAC-P3P perform about the same."))

    def test_missing_figures_and_solvers_are_not_measured(self):
        with tempfile.TemporaryDirectory() as tmp:
            rows = self.claims(tmp)
            self.assertEqual([v for _, _, _, v in rows],
                             ["not measured"] * 4 +
                             ["not measured (the network's time is missing); not a like-for-like test in any case"])
            self.assertEqual(rows[1][2], "not measured: ransac_noise.csv missing")
            self.assertEqual(rows[2][2], "not measured: clustering_noise.csv missing<br>"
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
            self.assertEqual(rows[2][3], VERDICTS["claims_hold"][2])
            self.assertEqual(rows[4][3], "not measured (the network's time is missing); not a like-for-like test "
                                         "in any case")

    def test_the_results_readme_table_is_what_claims_prints_on_results_paper(self):
        # results/README.md, "The paper's claims": "python3 plots/claims.py results/paper prints this table".
        with open(os.path.join(ROOT, "results", "README.md")) as f:
            readme = f.read()
        section = readme.split("## The paper's claims", 1)[1].split("\nWhat the table says", 1)[0]
        committed = [line for line in section.splitlines() if line.startswith("|")]
        r = run("claims.py", os.path.join(ROOT, "results", "paper"))
        self.assertEqual((r.returncode, r.stderr), (0, ""))
        self.assertEqual(len(committed), 7)
        self.assertEqual(r.stdout.splitlines(), committed)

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
            self.assertTrue(verdict.endswith(" at σ = 20 px"), verdict)
            self.assertNotIn("30 px", verdict)


def png_size(path):
    with open(path, "rb") as f:
        head = f.read(24)
    assert head[:8] == b"\x89PNG\r\n\x1a\n" and head[12:16] == b"IHDR", path
    return struct.unpack(">II", head[16:24])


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
            # Each solver's colour (plot_sweep.COLORS, in CSV order) is on the PNG: its curves were drawn.
            colours = [(0x1f, 0x77, 0xb4), (0xd6, 0x27, 0x28), (0x2c, 0xa0, 0x2c)]
            for png in (written[0], written[2]):
                pixels = matplotlib.image.imread(png)[:, :, :3].reshape(-1, 3) * 255
                for c in colours:
                    exact = int((abs(pixels - c) < 2).all(axis=1).sum())
                    self.assertGreater(exact, 200, f"{png}: colour {c}")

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


if __name__ == "__main__":
    if sys.argv[1:2] == ["PlotSweepTest"] and not HAVE_MATPLOTLIB:
        print(f"SKIPPED: matplotlib is not importable by {sys.executable} (Debian: apt-get install "
              "python3-matplotlib)")
        sys.exit(SKIP)
    unittest.main()
