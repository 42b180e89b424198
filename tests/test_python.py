#!/usr/bin/python3
"""Tests of the Python module pnpbench (python/) against the command line.

    PYTHONPATH=build/python PNPBENCH_EXE=build/pnpbench /usr/bin/python3 tests/test_python.py [CLASS] [-v]

CTest runs one class per test (tests/CMakeLists.txt) with those two variables set. Every function is checked
against what the CLI does on the same input: the same solver names, problems, poses, rows and error messages.
"""

import csv
import math
import os
import re
import subprocess
import sys
import tempfile
import threading
import time
import unittest

import numpy as np

import pnpbench

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EXE = os.environ.get("PNPBENCH_EXE", os.path.join(ROOT, "build", "pnpbench"))

POINT_CONFIG = """seed = 5
samples = 3
solvers = ["epnp-all", "ransac-epnp"]
[sweep]
variable = "noise_px"
values = [0.0, 3.0]
outlier_ratio = 0.2
"""
VECTOR_CONFIG = """seed = 6
samples = 3
corr_type = "vector"
solvers = ["pvnet-voting"]
[sweep]
variable = "outlier_ratio"
values = [0.0, 0.3]
noise_px = 2
"""
# Enough problems that a failure policy has failures to act on (ransac-epnp at 60 % outliers).
SCORE_CONFIG = """seed = 11
samples = 15
solvers = ["epnp-all", "ransac-epnp"]
failure_policy = "POLICY"
[sweep]
variable = "outlier_ratio"
values = [0.1, 0.6]
noise_px = 3
"""


def cli(*args, check=True):
    """Runs pnpbench; returns (exit status, stdout, stderr)."""
    r = subprocess.run([EXE, *args], capture_output=True, text=True)
    if check and r.returncode != 0:
        raise AssertionError("pnpbench %s failed: %s" % (" ".join(args), r.stderr))
    return r.returncode, r.stdout, r.stderr


def cli_error(*args):
    """The error of a failing CLI call, without its 'pnpbench: error: ' prefix: its line and, for a message of
    several lines (net-generic's list of missing weight files), the lines after it."""
    rc, _, err = cli(*args, check=False)
    assert rc != 0, "pnpbench %s should have failed" % " ".join(args)
    lines = err.strip().splitlines()
    prefix = "pnpbench: error: "
    starts = [i for i, line in enumerate(lines) if line.startswith(prefix)]
    assert starts, lines[-1]
    return "\n".join(lines[starts[-1]:])[len(prefix):]


def read_estimates(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def summary_rows_from_csv(path):
    """A summary CSV as the module's dicts type it: text, float or int by column (seed, samples, failures;
    max_iterations and cluster_size, None where empty)."""
    with open(path) as f:
        reader = csv.DictReader(f)
        header = reader.fieldnames
        rows = []
        for r in reader:
            typed = {}
            for k in header:
                v = r[k]
                if k in ("solver", "corr_type", "preset", "solver_note", "swept", "params"):
                    typed[k] = v
                elif k in ("samples", "failures", "seed", "invalid"):
                    typed[k] = int(v)
                elif k in ("max_iterations", "cluster_size"):  # empty: not recorded
                    typed[k] = int(v) if v else None
                else:
                    typed[k] = float(v)
            rows.append(typed)
    return header, rows


def same(a, b):
    """Equality with nan == nan."""
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


class TempDirTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls._tmp = tempfile.TemporaryDirectory(prefix="pnpbench_py_")
        cls.tmp = cls._tmp.name

    @classmethod
    def tearDownClass(cls):
        cls._tmp.cleanup()

    @classmethod
    def write(cls, name, text):
        path = os.path.join(cls.tmp, name)
        with open(path, "w") as f:
            f.write(text)
        return path

    def assertRowsEqual(self, a, b, skip=("ms_per_solve", "ms_median")):
        self.assertEqual(list(a.keys()), list(b.keys()))
        for k in a:
            if k not in skip:
                self.assertTrue(same(a[k], b[k]), "%s: %r != %r" % (k, a[k], b[k]))


class SolversTest(unittest.TestCase):
    def test_names_are_those_list_shows(self):
        _, out, _ = cli("list")
        lines = out.splitlines()
        # A solver is a line at column 0 followed by its indented description (the note has none).
        listed = [l for i, l in enumerate(lines) if not l.startswith(" ") and i + 1 < len(lines)
                  and lines[i + 1].startswith("    ") and l != "NAME+lm"]
        self.assertEqual(pnpbench.solvers(), sorted(listed))
        self.assertIn("ransac-epnp", pnpbench.solvers())

    def test_module_reports_the_version_of_the_cli(self):
        self.assertRegex(pnpbench.__version__, r"^\d+\.\d+")
        _, out, _ = cli("--version")
        self.assertEqual(out.split()[:2], ["pnpbench", pnpbench.__version__])


def box_problem(noise=0.0, corr_type="point", m=5, seed=0):
    """A problem built from arrays as a user would: the paper's box keypoints, cells around their true
    projections, offsets pointing at them (plus noise)."""
    rng = np.random.default_rng(seed)
    kp = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
    c = np.cos(0.3)
    R = np.array([[c, -np.sin(0.3), 0], [np.sin(0.3), c, 0], [0, 0, 1]])
    t = np.array([0.2, -0.1, 6.0])
    cam = (800.0, 800.0, 320.0, 240.0, 640, 480)
    X = kp @ R.T + t
    uv = np.stack([800 * X[:, 0] / X[:, 2] + 320, 800 * X[:, 1] / X[:, 2] + 240], axis=1)
    cells = uv[:, None, :] + rng.uniform(-20, 20, size=(8, m, 2))
    offsets = uv[:, None, :] - cells + rng.normal(0, noise, size=(8, m, 2))
    if corr_type == "vector":
        offsets = offsets / np.linalg.norm(offsets, axis=2, keepdims=True)
    return pnpbench.Problem(kp, cells, offsets, corr_type=corr_type, camera=cam, pose=(R, t)), kp, cells, offsets, R, t


class ProblemTest(TempDirTest):
    def test_attributes_are_what_was_given(self):
        p, kp, cells, offsets, R, t = box_problem(noise=1.0)
        np.testing.assert_array_equal(p.keypoints, kp)
        np.testing.assert_array_equal(p.cells, cells)
        np.testing.assert_array_equal(p.offsets, offsets)
        self.assertEqual(p.corr_type, "point")
        self.assertEqual(p.camera, {"fx": 800.0, "fy": 800.0, "cx": 320.0, "cy": 240.0, "width": 640, "height": 480})
        np.testing.assert_array_equal(p.pose[0], R)
        np.testing.assert_array_equal(p.pose[1], t)
        self.assertEqual(p.diameter, 2.0)
        self.assertEqual(p.seed, 0)
        self.assertIsNone(p.id)
        self.assertIsNone(p.level)
        self.assertIn("n=8", repr(p))

    def test_defaults_camera_dict_ragged_clusters_and_no_pose(self):
        _, kp, cells, offsets, _, _ = box_problem(m=8)
        p = pnpbench.Problem(kp, cells, offsets)
        self.assertEqual(p.camera, {"fx": 800.0, "fy": 800.0, "cx": 320.0, "cy": 240.0, "width": 640, "height": 480})
        self.assertIsNone(p.pose)
        cam = {"fx": 700, "fy": 710, "cx": 300, "cy": 200, "width": 600, "height": np.int64(400)}
        q = pnpbench.Problem(kp.tolist(), [c[: k + 1] for k, c in enumerate(cells)],
                             [o[: k + 1] for k, o in enumerate(offsets)], camera=cam, diameter=3.5, seed=9)
        self.assertEqual(q.camera, {"fx": 700.0, "fy": 710.0, "cx": 300.0, "cy": 200.0, "width": 600, "height": 400})
        self.assertIsInstance(q.cells, list)
        self.assertEqual([c.shape for c in q.offsets], [(k + 1, 2) for k in range(8)])
        np.testing.assert_array_equal(q.cells[3], cells[3][:4])
        self.assertEqual((q.diameter, q.seed), (3.5, 9))

    def test_a_problem_from_arrays_solves_like_the_same_problem_from_a_file(self):
        original = pnpbench.generate(self.write("point.toml", POINT_CONFIG))
        rebuilt = [pnpbench.Problem(p.keypoints, p.cells, p.offsets, p.corr_type, p.camera, p.pose, p.diameter, p.seed)
                   for p in original]
        for a, b in zip(pnpbench.solve("magsac", original), pnpbench.solve("magsac", rebuilt)):
            self.assertTrue(a.success)
            np.testing.assert_array_equal(a.R, b.R)
            np.testing.assert_array_equal(a.t, b.t)

    def test_bad_arguments_are_value_errors_naming_them(self):
        _, kp, cells, offsets, R, t = box_problem()
        cases = [
            (dict(keypoints=kp[:, :2]), "keypoints must have shape (n, 3), got (8, 2)"),
            (dict(keypoints="abc"), "keypoints must be an array of numbers"),
            (dict(cells=cells[:7]), "cells must have shape (n, m, 2) with n = 8 keypoints, got (7, 5, 2)"),
            (dict(cells=[c[: k + 1] for k, c in enumerate(cells[:7])]), "cells must hold n = 8 clusters"),
            (dict(offsets=offsets[:, :4]), "cluster 0 has 5 cells but 4 offsets"),
            (dict(corr_type="line"), "unknown correspondence type 'line' (expected 'point' or 'vector')"),
            (dict(camera={"fx": 800}), "camera is missing 'fy'"),
            (dict(camera={"fx": 1, "fy": 1, "cx": 1, "cy": 1, "width": 1, "height": 1, "k1": 0}),
             "camera has no key 'k1'"),
            (dict(camera=(800, 800, 320, 240, 0, 480)), "camera width 0 is out of range (allowed: 1 to 2147483647)"),
            (dict(camera=(800, 800, 320, 240, 4294967936, 480)), "camera width 4294967936 is out of range"),
            (dict(camera=(800, 800, 320, 240, 640.5, 480)), "camera width must be an integer, got 640.5"),
            (dict(camera=(800, 800, 320, 240, 640)), "camera must be a dict or a tuple"),
            (dict(camera=(-800, 800, 320, 240, 640, 480)), "invalid problem: camera intrinsics are invalid"),
            (dict(pose=(R[:2], t)), "pose R must have shape (3, 3), got (2, 3)"),
            (dict(pose=R), "pose must be a pair (R, t)"),
            (dict(pose=(R, t[:2])), "pose t must have shape (3,), got (2,)"),
            # Issue 28: a ground truth that is no camera's pose of the object would score plausible numbers.
            (dict(pose=(2 * R, t)), "invalid problem: the pose's R is not a rotation (|R^T R - I| = 3"),
            (dict(pose=(R @ np.diag([1.0, 1.0, -1.0]), t)),
             ", det R = -1)"),
            (dict(pose=(R, -t)), "invalid problem: the pose puts keypoint 0 at or behind the camera (z = -"),
            (dict(keypoints=kp[:3], cells=cells[:3], offsets=offsets[:3]),
             "invalid problem: a problem needs at least 4 keypoints, this one has 3"),
            (dict(diameter=0.0), "invalid problem: object diameter must be positive"),
            (dict(seed=-1), "seed -1 is out of range"),
        ]
        nan = offsets.copy()
        nan[0, 3, 1] = np.nan
        cases.append((dict(offsets=nan), "invalid problem: correspondence 3 holds a NaN or infinite value"))
        for change, message in cases:
            args = dict(keypoints=kp, cells=cells, offsets=offsets)
            args.update(change)
            with self.assertRaises(ValueError, msg=message) as e:
                pnpbench.Problem(**args)
            self.assertIn(message, str(e.exception))


class FilesTest(TempDirTest):
    @classmethod
    def setUpClass(cls):
        super().setUpClass()
        cls.config = cls.write("point.toml", POINT_CONFIG)
        cls.problems_csv = os.path.join(cls.tmp, "problems.csv")
        cli("generate", "--config", cls.config, "--samples", "4", "--seed", "9", "--out", cls.problems_csv)

    def assertSameProblems(self, a, b):
        self.assertEqual(len(a), len(b))
        for p, q in zip(a, b):
            for name in ("keypoints", "cells", "offsets"):
                np.testing.assert_array_equal(getattr(p, name), getattr(q, name))
            for name in ("corr_type", "camera", "diameter", "id", "level"):
                self.assertEqual(getattr(p, name), getattr(q, name), name)
            np.testing.assert_array_equal(p.pose[0], q.pose[0])
            np.testing.assert_array_equal(p.pose[1], q.pose[1])

    def test_generate_gives_the_problems_of_the_cli(self):
        loaded = pnpbench.load_problems(self.problems_csv)
        generated = pnpbench.generate(self.config, samples=4, seed=9)
        self.assertEqual(len(loaded), 8)
        self.assertSameProblems(generated, loaded)
        self.assertEqual([p.id for p in loaded], list(range(8)))
        self.assertEqual(loaded[5].level, {"level": 1, "noise_px": 3.0, "outlier_ratio": 0.2, "preset": "paper",
                                           "swept": "noise_px", "seed": 9})
        self.assertEqual(len(pnpbench.generate(self.config)), 6)  # the config's samples and seed

    def test_generate_from_a_dict_equals_generate_of_the_same_toml(self):
        scene = {"name": "box12", "object": {"shape": "box", "half_extents": [1.5, 0.5, 0.25]},
                 "keypoints": {"law": "farthest_point", "count": 12},
                 "camera": {"fx": 1400, "fy": 1400, "cx": 960.0, "cy": 540.0, "width": 1920, "height": 1080},
                 "pose": {"translation_min": [-1, -1, 6], "translation_max": [1, 1, 12]}}
        config = {"seed": 5, "samples": 2, "solvers": ["epnp-all"],
                  "sweep": {"variable": "noise_px", "values": [0.0, 3.0], "outlier_ratio": 0.2}, "scene": scene}
        path = self.write("box12.toml", POINT_CONFIG.replace("samples = 3", "samples = 2") + """
[scene]
name = "box12"
[scene.object]
shape = "box"
half_extents = [1.5, 0.5, 0.25]
[scene.keypoints]
law = "farthest_point"
count = 12
[scene.camera]
fx = 1400
fy = 1400
cx = 960.0
cy = 540.0
width = 1920
height = 1080
[scene.pose]
translation_min = [-1, -1, 6]
translation_max = [1, 1, 12]
""")
        from_dict, from_toml = pnpbench.generate(config), pnpbench.generate(path)
        self.assertSameProblems(from_dict, from_toml)
        self.assertEqual(len(from_dict), 4)
        self.assertEqual(from_dict[0].keypoints.shape, (12, 3))
        self.assertEqual(from_dict[3].level["preset"], "box12")
        self.assertEqual(from_dict[0].camera["width"], 1920)
        # The dict goes through the same checks as a file, its keys named.
        bad = dict(config, scene=dict(scene, camera={"fx": -1}))
        with self.assertRaises(RuntimeError) as e:
            pnpbench.generate(bad)
        self.assertIn("the config dict: key 'scene.camera.fx' must be > 0", str(e.exception))
        with self.assertRaises(TypeError):
            pnpbench.generate({"seed": object()})

    def test_vector_problems(self):
        path = self.write("vector.toml", VECTOR_CONFIG)
        csv_path = os.path.join(self.tmp, "vector.csv")
        cli("generate", "--config", path, "--out", csv_path)
        problems = pnpbench.generate(path)
        self.assertSameProblems(problems, pnpbench.load_problems(csv_path))
        self.assertEqual({p.corr_type for p in problems}, {"vector"})
        np.testing.assert_allclose(np.linalg.norm(problems[0].offsets, axis=2), 1.0)

    def test_errors_carry_the_cli_messages(self):
        with open(self.problems_csv) as f:
            text = f.read()
        bad = self.write("bad.csv", text.replace("corr,0,0,", "corr,0,0,12,abc,", 1))
        with self.assertRaises(RuntimeError) as e:
            pnpbench.load_problems(bad)
        self.assertEqual(str(e.exception), cli_error("solve", "--solver", "epnp-all", "--in", bad, "--out",
                                                     os.path.join(self.tmp, "e.csv")))
        self.assertIn("bad.csv:", str(e.exception))
        with self.assertRaises(RuntimeError) as e:
            pnpbench.load_problems(os.path.join(self.tmp, "nowhere.csv"))
        self.assertIn("nowhere.csv: cannot open problems file", str(e.exception))
        config = self.write("bad.toml", POINT_CONFIG + "colour = 1\n")
        with self.assertRaises(RuntimeError) as e:
            pnpbench.generate(config)
        self.assertEqual(str(e.exception), cli_error("generate", "--config", config, "--out",
                                                     os.path.join(self.tmp, "p.csv")))
        for kwargs, message in [(dict(samples=0), "samples 0 is out of range (allowed: 1 to"),
                                (dict(seed=-1), "seed -1 is out of range (allowed: 0 to"),
                                (dict(samples=2 ** 70), "samples 1180591620717411303424 is out of range"),
                                # The CLI's limit and its message (issue 28: any count was taken).
                                (dict(samples=10 ** 7 + 1), "samples 10000001 is out of range (allowed: 1 to 10000000)"),
                                # Within it, but more than memory can hold: refused before anything is drawn.
                                (dict(samples=10 ** 7), "at most 4096 MiB in memory"),
                                (dict(samples=1.5), "samples must be an integer, got 1.5")]:
            with self.assertRaises(ValueError) as e:
                pnpbench.generate(self.config, **kwargs)
            self.assertIn(message, str(e.exception))


class SolveTest(TempDirTest):
    @classmethod
    def setUpClass(cls):
        super().setUpClass()
        cls.files = {}
        for kind, text in (("point", POINT_CONFIG), ("vector", VECTOR_CONFIG)):
            path = os.path.join(cls.tmp, kind + ".csv")
            cli("generate", "--config", cls.write(kind + ".toml", text), "--out", path)
            cls.files[kind] = path

    def cli_solve(self, solver, problems_csv, *options):
        out = os.path.join(self.tmp, "est.csv")
        cli("solve", "--solver", solver, "--in", problems_csv, "--out", out, *options)
        return read_estimates(out)

    def assertSamePoses(self, rows, estimates, what):
        self.assertEqual(len(rows), len(estimates), what)
        for row, e in zip(rows, estimates):
            where = "%s, problem %s" % (what, row["problem"])
            self.assertEqual(e.success, row["success"] == "1", where)
            self.assertEqual(e.inliers, int(row["inliers"]), where)
            # The CLI's message has ',' and line breaks replaced (a CSV cell).
            self.assertEqual(e.message.replace(",", ";").replace("\n", ";").replace('"', ";"), row["message"], where)
            if e.success:
                R = np.array([float(row["r%d%d" % (i, j)]) for i in range(3) for j in range(3)]).reshape(3, 3)
                t = np.array([float(row["t%d" % i]) for i in range(3)])
                np.testing.assert_array_equal(e.R, R, where)  # %.17g: bit for bit
                np.testing.assert_array_equal(e.t, t, where)
            else:
                self.assertIsNone(e.R)
                self.assertIsNone(e.pose)

    def test_every_solver_gives_the_cli_poses(self):
        # Every registered solver is deterministic (a pose depends on the problem and the options only, the
        # learned ones on their weights too), and a few +lm hybrids stand for the refinement.
        names = pnpbench.solvers() + ["ransac-epnp+lm", "epnp-all+lm"]
        compared = 0
        for name in names:
            for kind, path in self.files.items():
                problems = pnpbench.load_problems(path)
                try:
                    estimates = pnpbench.solve(name, problems)
                except ValueError as e:
                    # A solver that cannot take these problems (or whose weights are missing) is refused by
                    # both, with the same reason; the CLI names the problem by file and id (here its index).
                    expected = re.sub(r"^problems\[(\d+)\]", path.replace("\\", "\\\\") + r": problem \1", str(e))
                    self.assertEqual(expected, cli_error("solve", "--solver", name, "--in", path, "--out",
                                                         os.path.join(self.tmp, "x.csv")))
                    continue
                self.assertSamePoses(self.cli_solve(name, path), estimates, "%s on %s" % (name, kind))
                self.assertTrue(all(e.solver == name for e in estimates))
                compared += 1
        self.assertGreaterEqual(compared, 9)

    def test_options_and_threads(self):
        problems = pnpbench.load_problems(self.files["point"])
        self.assertSamePoses(self.cli_solve("ransac-epnp", self.files["point"], "--option", "iterations=7",
                                            "--option", "reprojection_px=2.5"),
                             pnpbench.solve("ransac-epnp", problems, iterations=7, reprojection_px=2.5), "options")
        self.assertSamePoses(self.cli_solve("opengv-p3p", self.files["point"], "--option", "refine=false"),
                             pnpbench.solve("opengv-p3p", problems, refine=False), "a boolean option")
        one = pnpbench.solve("ransac-p3p", problems, threads=1)
        self.assertSamePoses(self.cli_solve("ransac-p3p", self.files["point"], "--threads", "2"), one, "threads")
        self.assertEqual(pnpbench.solve("epnp-all", []), [])

    def test_errors_carry_the_cli_messages(self):
        problems = pnpbench.load_problems(self.files["point"])
        out = os.path.join(self.tmp, "x.csv")
        for name, kwargs, flags in [("nope", {}, []),
                                    ("ransac-epnp", dict(colour=1), ["--option", "colour=1"]),
                                    ("ransac-epnp", dict(iterations="lots"), ["--option", "iterations=lots"])]:
            with self.assertRaises(ValueError) as e:
                pnpbench.solve(name, problems, **kwargs)
            self.assertEqual(str(e.exception), cli_error("solve", "--solver", name, "--in", self.files["point"],
                                                         "--out", out, *flags))
        with self.assertRaises(ValueError) as e:
            pnpbench.solve("ransac-epnp", pnpbench.load_problems(self.files["vector"]))
        self.assertEqual(str(e.exception),
                         "problems[0] has vector correspondences, which solver 'ransac-epnp' does not accept")
        for threads, message in [(257, "threads 257 is out of range (allowed: 0 to 256)"),
                                 (-1, "threads -1 is out of range (allowed: 0 to 256)"),
                                 ("2", "threads must be an integer, got '2'")]:
            with self.assertRaises(ValueError) as e:
                pnpbench.solve("epnp-all", problems, threads=threads)
            self.assertIn(message, str(e.exception))
        with self.assertRaises(ValueError) as e:
            pnpbench.solve("ransac-epnp", problems, iterations=[1])
        self.assertIn("solver option 'iterations' must be a string, number or boolean", str(e.exception))
        with self.assertRaises(TypeError) as e:
            pnpbench.solve("epnp-all", problems[:1] + ["not a problem"])
        self.assertIn("problems[1] is not a pnpbench.Problem", str(e.exception))


class ScoreTest(TempDirTest):
    @classmethod
    def setUpClass(cls):
        super().setUpClass()
        cls.configs = {}
        cls.sweeps = {}
        for policy in ("exclude", "fallback"):
            cls.configs[policy] = cls.write(policy + ".toml", SCORE_CONFIG.replace("POLICY", policy))
            out = os.path.join(cls.tmp, policy + ".csv")
            cli("sweep", "--quiet", "--config", cls.configs[policy], "--out", out)
            cls.sweeps[policy] = summary_rows_from_csv(out)[1]
        cls.problems = pnpbench.generate(cls.configs["exclude"])

    def by_level(self, level):
        return [p for p in self.problems if p.level["level"] == level]

    def test_score_of_solve_is_the_sweep_row(self):
        for policy in ("exclude", "fallback"):
            rows = self.sweeps[policy]
            for solver in ("epnp-all", "ransac-epnp"):
                for level in (0, 1):
                    problems = self.by_level(level)
                    row = pnpbench.score(problems, pnpbench.solve(solver, problems), failure_policy=policy)
                    expected = [r for r in rows if r["solver"] == solver][level]
                    # A problems file does not record a solver's options: score has no params.
                    self.assertRowsEqual(row, expected, skip=("ms_per_solve", "ms_median", "params"))
        failures = sum(r["failures"] for r in self.sweeps["exclude"])
        self.assertGreater(failures, 0, "the test needs failures to tell the policies apart")

    def test_fallback_scores_are_finite(self):
        # The fallback pose puts keypoints behind the camera: each counts as the image's diagonal, so that
        # err2d_mean_px and err2d_median_px are finite (they were inf and nan); flipped (planar targets) and
        # repeat_spread (repeats) are nan by their definitions.
        problems = self.by_level(1)
        row = pnpbench.score(problems, pnpbench.solve("ransac-epnp", problems), failure_policy="fallback")
        self.assertGreater(row["failures"], 0)
        for column, value in row.items():
            if isinstance(value, float) and column not in ("flipped", "repeat_spread"):
                self.assertTrue(math.isfinite(value), f"{column} = {value}")
        self.assertIn("adds_surf_auc", row)

    def test_poses_of_ones_own_solver(self):
        problems = self.by_level(1)
        estimates = pnpbench.solve("ransac-epnp", problems)
        poses = [e.pose for e in estimates]  # (R, t), None for a failure
        self.assertIn(None, poses)
        a = pnpbench.score(problems, estimates)
        b = pnpbench.score(problems, poses)
        # A None is a plain failure: the poses that `solve` failed as invalid count as failures in both, but
        # as invalid poses only where the estimates say so.
        self.assertRowsEqual(a, b, skip=("solver", "ms_per_solve", "ms_median", "invalid"))
        self.assertEqual(b["invalid"], 0)
        self.assertEqual(a["invalid"], sum(1 for e in estimates if e.invalid))
        self.assertEqual(b["solver"], "")
        self.assertTrue(math.isnan(b["ms_per_solve"]))  # no timing for the caller's poses
        lists = [None if p is None else (p[0].tolist(), list(p[1])) for p in poses]
        self.assertRowsEqual(pnpbench.score(problems, lists), b)
        # The truth scores zero error.
        truth = pnpbench.score(problems, [p.pose for p in problems], solver="truth")
        self.assertEqual((truth["err3d_mean"], truth["failures"], truth["samples"]), (0.0, 0, 15))
        self.assertEqual((truth["solver"], truth["outlier_ratio"], truth["noise_px"]), ("truth", 0.6, 3.0))

    def test_score_is_one_level_and_score_rows_one_row_per_solver_and_level(self):
        with self.assertRaises(ValueError) as e:
            pnpbench.score(self.problems, [p.pose for p in self.problems])
        self.assertIn("problems[15] is of level 1 (noise_px 3, outlier_ratio 0.6) but problems[0] of level 0 "
                      "(noise_px 3, outlier_ratio 0.1): score gives the row of one level", str(e.exception))
        _, kp, cells, offsets, R, t = box_problem()
        mine = pnpbench.Problem(kp, cells, offsets, pose=(R, t))
        with self.assertRaises(ValueError) as e:
            pnpbench.score([mine] + self.problems[:1], [(R, t), None])
        self.assertIn("problems[1] is of level 0 (noise_px 3, outlier_ratio 0.1) but problems[0] of no level "
                      "record", str(e.exception))
        # score_rows: the sweep's rows, solver by solver and level by level, as `pnpbench score` gives them.
        estimates = {s: pnpbench.solve(s, self.problems) for s in ("epnp-all", "ransac-epnp")}
        rows = pnpbench.score_rows(self.problems, estimates)
        self.assertEqual(len(rows), 4)
        for a, b in zip(rows, self.sweeps["exclude"]):
            self.assertRowsEqual(a, b, skip=("ms_per_solve", "ms_median", "params"))
        problems_csv = os.path.join(self.tmp, "score_problems.csv")
        estimates_csv = os.path.join(self.tmp, "score_estimates.csv")
        summary_csv = os.path.join(self.tmp, "score_summary.csv")
        cli("generate", "--config", self.configs["exclude"], "--out", problems_csv)
        cli("solve", "--solver", "ransac-epnp", "--in", problems_csv, "--out", estimates_csv)
        cli("score", "--problems", problems_csv, "--estimates", estimates_csv, "--out", summary_csv)
        _, from_cli = summary_rows_from_csv(summary_csv)
        one = pnpbench.score_rows(pnpbench.load_problems(problems_csv), estimates["ransac-epnp"])
        self.assertEqual(len(one), 2)
        for a, b in zip(one, from_cli):
            self.assertRowsEqual(a, b)
        # Poses of one's own, named; problems without a level record come last.
        named = pnpbench.score_rows(self.problems[:2] + [mine], [p.pose for p in self.problems[:2]] + [(R, t)],
                                    solver="truth")
        self.assertEqual([(r["solver"], r["samples"]) for r in named], [("truth", 2), ("truth", 1)])
        self.assertTrue(math.isnan(named[1]["noise_px"]))
        with self.assertRaises(ValueError) as e:
            pnpbench.score_rows(self.problems, estimates["epnp-all"], solver="other")
        self.assertIn("estimates[0] is by solver 'epnp-all', not 'other'", str(e.exception))

    def test_estimates_of_ones_own(self):
        problems = self.by_level(1)
        solved = pnpbench.solve("ransac-epnp", problems)
        rebuilt = [pnpbench.Estimate(solver="ransac-epnp", R=e.R, t=e.t, inliers=e.inliers, ms=e.ms,
                                     invalid=e.invalid, message=e.message) for e in solved]
        self.assertRowsEqual(pnpbench.score(problems, rebuilt), pnpbench.score(problems, solved), skip=())
        e = pnpbench.Estimate(R=np.eye(3), t=[0, 0, 5])
        self.assertEqual((e.success, e.solver, e.inliers, e.invalid, e.message), (True, "", -1, False, ""))
        self.assertTrue(math.isnan(e.ms))
        np.testing.assert_array_equal(e.t, [0, 0, 5])
        f = pnpbench.Estimate(message="lost")
        self.assertEqual((f.success, f.R, f.pose, f.message), (False, None, None, "lost"))
        for kwargs, message in [(dict(R=np.eye(3)), "Estimate: R is given without t"),
                                (dict(success=True), "Estimate: success=True needs R and t"),
                                (dict(success=False, R=np.eye(3), t=np.zeros(3)), "a failure (success=False) has no pose"),
                                (dict(R=np.eye(2), t=np.zeros(3)), "Estimate R must have shape (3, 3), got (2, 2)"),
                                (dict(inliers=-2), "Estimate inliers -2 is out of range")]:
            with self.assertRaises(ValueError, msg=message) as e:
                pnpbench.Estimate(**kwargs)
            self.assertIn(message, str(e.exception))
        with self.assertRaises(TypeError):
            pnpbench.Estimate(np.eye(3), np.zeros(3))  # keyword arguments only

    def test_errors(self):
        problems = self.by_level(0)
        estimates = pnpbench.solve("epnp-all", problems)
        cases = [
            ((problems, estimates[:-1]), "score: 15 problems but 14 estimates"),
            ((problems, estimates[:1] + pnpbench.solve("ransac-epnp", problems[1:])),
             "estimates[1] is by solver 'ransac-epnp' but estimates[0] by 'epnp-all'"),
            ((problems[:1], [(np.eye(3), np.zeros(2))]), "estimates[0] t must have shape (3,), got (2,)"),
            ((problems[:1], [(np.eye(3) * np.nan, np.zeros(3))]), "estimates[0] holds a NaN or infinite value"),
            ((problems[:1], ["pose"]), "estimates[0] must be a pair (R, t)"),
            (([], []), "no problems to score"),
        ]
        _, kp, cells, offsets, _, _ = box_problem()
        cases.append((([pnpbench.Problem(kp, cells, offsets)], [None]),
                       "problems[0] has no ground-truth pose (pose record): scoring needs one"))
        for args, message in cases:
            with self.assertRaises(ValueError, msg=message) as e:
                pnpbench.score(*args)
            self.assertIn(message, str(e.exception))
        with self.assertRaises(ValueError) as e:
            pnpbench.score(problems, estimates, failure_policy="drop")
        self.assertIn("unknown failure_policy 'drop' (expected 'exclude' or 'fallback')", str(e.exception))

    def test_readme_example_runs(self):
        """The README's Python section, as written there."""
        with open(os.path.join(ROOT, "README.md")) as f:
            readme = f.read()
        start = readme.index("```python\n", readme.index("## Python")) + len("```python\n")
        code = readme[start:readme.index("```", start)]
        r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                           env=dict(os.environ))
        self.assertEqual(r.returncode, 0, r.stderr)
        for name in ("ransac-epnp", "epnp-all"):
            self.assertRegex(r.stdout, r"(?m)^%s +err3d" % name)


class SweepTest(TempDirTest):
    def test_ctrl_c_raises_keyboard_interrupt_promptly_and_writes_no_part(self):
        # Issue 28: Ctrl-C waited for the whole sweep and then discarded it. 2000 problems a level at high
        # noise for RANSAC take minutes; the interrupt arrives after half a second and must end the call long
        # before that (the sweep checks for it before each chunk and each solver's batch).
        import signal
        import threading
        import time
        config = self.write("long.toml", POINT_CONFIG.replace("samples = 3", "samples = 2000")
                            .replace("values = [0.0, 3.0]", "values = [27.0, 28.0, 29.0, 30.0]"))
        part = os.path.join(self.tmp, "long.part1.csv")
        timer = threading.Timer(0.5, lambda: os.kill(os.getpid(), signal.SIGINT))
        start = time.monotonic()
        timer.start()
        with self.assertRaises(KeyboardInterrupt):
            pnpbench.sweep(config, threads=1, shard=(1, 1), part=part)
        elapsed = time.monotonic() - start
        timer.join()
        self.assertLess(elapsed, 30.0)
        self.assertFalse(os.path.exists(part))
        # The module still works after it.
        self.assertEqual(len(pnpbench.sweep(config, samples=2, threads=1)), 8)

    def test_rows_equal_the_cli_csv(self):
        config = self.write("s.toml", POINT_CONFIG.replace('"ransac-epnp"]', '"ransac-epnp", "ransac-epnp-tuned"]') +
                            '[solver_options."ransac-epnp-tuned"]\ntuning_samples = 5\n')
        out = os.path.join(self.tmp, "s.csv")
        cli("sweep", "--quiet", "--config", config, "--samples", "5", "--seed", "3", "--out", out)
        header, expected = summary_rows_from_csv(out)
        rows = pnpbench.sweep(config, samples=5, seed=3)
        self.assertEqual(len(rows), 6)
        self.assertEqual(list(rows[0].keys()), header)
        for a, b in zip(rows, expected):
            self.assertRowsEqual(a, b)
        self.assertNotEqual(rows[4]["solver_note"], "")  # the tuned solver's choice travels too
        for a, b in zip(pnpbench.sweep(config, samples=5, seed=3, threads=1), rows):
            self.assertRowsEqual(a, b)

    def test_errors_carry_the_cli_messages(self):
        for name, text in [("unknown.toml", POINT_CONFIG.replace('"epnp-all"', '"nope"')),
                           ("badkey.toml", POINT_CONFIG + "colour = 1\n")]:
            config = self.write(name, text)
            with self.assertRaises((ValueError, RuntimeError)) as e:
                pnpbench.sweep(config)
            self.assertEqual(str(e.exception), cli_error("sweep", "--quiet", "--config", config, "--out",
                                                         os.path.join(self.tmp, "x.csv")))
        config = self.write("ok.toml", POINT_CONFIG)
        for kwargs, message in [(dict(threads=300), "threads 300 is out of range (allowed: 0 to 256)"),
                                (dict(samples=0), "samples 0 is out of range"),
                                (dict(seed=-2), "seed -2 is out of range")]:
            with self.assertRaises(ValueError) as e:
                pnpbench.sweep(config, **kwargs)
            self.assertIn(message, str(e.exception))


class OutputsTest(TempDirTest):
    """Issue 38: every file a call writes is checked, before any work, against every input of the call (the
    config, the files its solver options name), by any spelling or link, with the CLI's rule and message; and
    no two outputs of one call are one file."""

    def refused(self, config, expected, **kwargs):
        """The call's ValueError, which must leave every file as it was; `expected` the CLI's message with
        its flags' names replaced by the call's arguments'."""
        def files():
            out = {}
            for name in os.listdir(self.tmp):
                if os.path.isfile(os.path.join(self.tmp, name)):
                    with open(os.path.join(self.tmp, name), "rb") as f:
                        out[name] = f.read()
            return out

        before = files()
        with self.assertRaises(ValueError) as e:
            pnpbench.sweep(config, **kwargs)
        self.assertEqual(str(e.exception), expected)
        self.assertEqual(files(), before)
        return str(e.exception)

    def test_a_part_over_an_input_is_refused_as_the_cli_refuses_it(self):
        config = self.write("o.toml", POINT_CONFIG)
        link = os.path.join(self.tmp, "o_link.toml")
        os.symlink("o.toml", link)
        spelled = os.path.join(self.tmp, ".", "o.toml")
        for part in (config, link, spelled):
            expected = cli_error("sweep", "--quiet", "--config", config, "--shard", "1/1", "--out", part)
            self.assertIn("writing it would destroy the input", expected)
            self.refused(config, expected.replace("--out", "part").replace("--config", "config"),
                         shard=(1, 1), part=part)
        # A file that the config's solver options name (a network's weights) is an input too, whatever the
        # solver, and in a config given as a dict as well.
        weights = self.write("w.pnw", "weights\n")
        with_weights = self.write("ow.toml", POINT_CONFIG + '[solver_options."ransac-epnp"]\nweights = "%s"\n'
                                  % weights)
        expected = cli_error("sweep", "--quiet", "--config", with_weights, "--shard", "1/1", "--out", weights)
        self.assertIn("is the file that option weights of ransac-epnp names,", expected)
        self.refused(with_weights, expected.replace("--out", "part"), shard=(1, 1), part=weights)
        self.refused(with_weights, expected.replace("--out", "part"), part=pathlib_path(weights))
        as_dict = {"seed": 5, "samples": 3, "solvers": ["ransac-epnp"],
                   "sweep": {"variable": "noise_px", "values": [0.0], "outlier_ratio": 0.2},
                   "solver_options": {"ransac-epnp": {"weights": weights}}}
        self.refused(as_dict, expected.replace("--out", "part"), part=weights)
        # An output that cannot be written is refused before the work, as the CLI refuses it.
        folder = os.path.join(self.tmp, "folder")
        os.mkdir(folder)
        expected = cli_error("sweep", "--quiet", "--config", config, "--shard", "1/1", "--out", folder)
        self.refused(config, expected.replace("--out", "part"), shard=(1, 1), part=folder)
        self.refused(config, "part '': the path is empty", shard=(1, 1), part="")
        with self.assertRaises(TypeError) as e:
            pnpbench.sweep(config, shard=(1, 1), part=5)
        self.assertEqual(str(e.exception), "part must be a path (str or os.PathLike), got 5")
        # Elsewhere the part is written, a pathlib.Path as well as a str.
        rows = pnpbench.sweep(config, shard=(1, 1), part=pathlib_path(os.path.join(self.tmp, "p.csv")))
        for a, b in zip(pnpbench.merge([os.path.join(self.tmp, "p.csv")]), rows, strict=True):
            self.assertRowsEqual(a, b, skip=())


def pathlib_path(path):
    import pathlib
    return pathlib.Path(path)


class InterruptTest(TempDirTest):
    """Issue 38: Ctrl-C during sweep or solve with a Python solver raises KeyboardInterrupt at once, whatever
    the solver does: each case runs in a child interpreter that is sent SIGINT while its solver runs, a run
    that would otherwise take minutes (a 3 s sleep a problem) or never end (a loop)."""

    CHILD = r"""
import sys, time
import pnpbench

call, kind, config = sys.argv[1:4]

def sleeps(problem):
    time.sleep(3)

def loops(problem):
    while True:
        pass

def sleeps_between(problems):
    for _ in problems:
        time.sleep(3)
    return [None] * len(problems)

fn = {"sleeps": sleeps, "loops": loops, "batch": pnpbench.PythonSolver(sleeps_between, batch=True)}[kind]
problems = pnpbench.generate(config)
print("ready", flush=True)
start = time.monotonic()
try:
    if call == "sweep":
        pnpbench.sweep(config, solvers={"slow": fn}, threads=1)
    else:
        pnpbench.solve("slow", problems, solvers={"slow": fn})
except KeyboardInterrupt:
    print("KeyboardInterrupt after %.2f s" % (time.monotonic() - start), flush=True)
    sys.exit(0)
print("finished", flush=True)
sys.exit(1)
"""

    def test_ctrl_c_stops_a_python_solver_within_a_second(self):
        import signal
        config = self.write("i.toml", PY_CONFIG)
        for call in ("sweep", "solve"):
            for kind in ("sleeps", "loops", "batch"):
                child = subprocess.Popen([sys.executable, "-c", self.CHILD, call, kind, config],
                                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
                try:
                    ready = child.stdout.readline()
                    if ready != "ready\n":
                        child.kill()
                        self.fail("%s %s: %s%s" % (call, kind, ready, child.communicate()[1][-2000:]))
                    time.sleep(1.0)  # inside the solver by now
                    sent = time.monotonic()
                    child.send_signal(signal.SIGINT)
                    out, err = child.communicate(timeout=60)
                    waited = time.monotonic() - sent
                finally:
                    if child.poll() is None:
                        child.kill()
                        child.communicate()
                self.assertEqual(child.returncode, 0, "%s %s: %s%s" % (call, kind, out, err[-2000:]))
                self.assertIn("KeyboardInterrupt after", out)
                self.assertLess(waited, 5.0, "%s %s" % (call, kind))


class WritingTest(TempDirTest):
    """Issue 41: what the CLI writes, Python writes byte for byte: the per-problem errors of sweep and merge,
    the summary CSV of a list of rows, and the progress line."""

    @classmethod
    def setUpClass(cls):
        super().setUpClass()
        cls.config = cls.write("w.toml", POINT_CONFIG)

    def read(self, path):
        with open(path, "rb") as f:
            return f.read()

    def test_errors_file_equals_the_cli_one(self):
        cli_errors = os.path.join(self.tmp, "cli.errors.csv")
        cli("sweep", "--quiet", "--config", self.config, "--out", os.path.join(self.tmp, "cli.csv"),
            "--errors", cli_errors)
        errors = os.path.join(self.tmp, "py.errors.csv")
        rows = pnpbench.sweep(self.config, errors=errors)
        self.assertEqual(len(rows), 4)
        self.assertEqual(self.read(errors), self.read(cli_errors))
        self.assertTrue(self.read(errors).startswith(b"# pnpbench errors v1\n"))
        # Merged from parts, as `merge --errors` writes it.
        parts = [os.path.join(self.tmp, "w%d.part.csv" % k) for k in (1, 2)]
        for k, part in enumerate(parts, 1):
            pnpbench.sweep(self.config, shard=(k, 2), part=part)
        merged = os.path.join(self.tmp, "merged.errors.csv")
        pnpbench.merge(parts, errors=merged)
        self.assertEqual(self.read(merged), self.read(cli_errors))
        # Refused as the CLI refuses it, before any work.
        with self.assertRaises(ValueError) as e:
            pnpbench.sweep(self.config, shard=(1, 2), part=parts[0], errors=errors)
        self.assertEqual(str(e.exception), "errors needs every problem: with shard, give it to pnpbench.merge "
                                           "instead")
        for call, given in ((lambda path: pnpbench.sweep(self.config, errors=path), self.config),
                            (lambda path: pnpbench.merge(parts, errors=path), parts[1])):
            before = self.read(given)
            with self.assertRaises(ValueError) as e:
                call(given)
            self.assertIn("errors '%s' is the file " % given, str(e.exception))
            self.assertIn(": writing it would destroy the input", str(e.exception))
            self.assertEqual(self.read(given), before)
        # Two outputs of one call are two files, by any spelling or link, whether or not they exist yet.
        new = os.path.join(self.tmp, "new.csv")
        link = os.path.join(self.tmp, "new_link.csv")
        os.symlink("new.csv", link)
        for other in (os.path.join(self.tmp, ".", "new.csv"), link):
            with self.assertRaises(ValueError) as e:
                pnpbench.sweep(self.config, part=new, errors=other)
            self.assertEqual(str(e.exception), "errors '%s' is the file part '%s': one output would "
                                               "replace the other" % (other, new))
            self.assertFalse(os.path.exists(new))
        with self.assertRaises(TypeError):
            pnpbench.sweep(self.config, errors=3)

    def test_write_csv_writes_the_cli_csv_byte_for_byte(self):
        config = self.write("wc.toml", SCORE_CONFIG.replace("POLICY", "fallback"))
        out = os.path.join(self.tmp, "cli.csv")
        cli("sweep", "--quiet", "--config", config, "--out", out)
        # The CLI's rows, read back as the module's dicts, write the CLI's file.
        _, from_cli = summary_rows_from_csv(out)
        mine = os.path.join(self.tmp, "mine.csv")
        pnpbench.write_csv(from_cli, mine)
        self.assertEqual(self.read(mine), self.read(out))
        # A sweep's own rows: the same file but for the timing column.
        pnpbench.write_csv(pnpbench.sweep(config), mine)
        def strip(path):
            with open(path) as f:
                lines = list(csv.reader(f))
            timing = {lines[0].index("ms_per_solve"), lines[0].index("ms_median")}
            return [[c for i, c in enumerate(r) if i not in timing] for r in lines]

        self.assertEqual(strip(mine), strip(out))
        self.assertEqual(len(strip(mine)), 5)
        # Rows of score_rows too, and none at all.
        problems = pnpbench.generate(config)
        pnpbench.write_csv(pnpbench.score_rows(problems, pnpbench.solve("epnp-all", problems)), mine)
        self.assertEqual(len(self.read(mine).splitlines()), 3)
        pnpbench.write_csv([], mine)
        self.assertEqual(self.read(mine), self.read(out).splitlines(keepends=True)[0])
        # Bad rows: one error naming the row and the column, and the file left as it was.
        row = dict(from_cli[0])
        before = self.read(mine)
        for rows, error, message in [
                (row, TypeError, "rows must be a list of rows (dicts), got one dict: give [row]"),
                ([row, 3], TypeError, "rows[1] is not a summary row (a dict) but 3"),
                ([dict(row, colour=1)], ValueError, "rows[0] has a key 'colour' that is no column of the summary CSV"),
                ([{k: v for k, v in row.items() if k != "seed"}], ValueError, "rows[0] has no 'seed'"),
                ([dict(row, err3d_mean="0.1")], TypeError, "rows[0]['err3d_mean'] must be a number, got '0.1'"),
                ([dict(row, samples=1.5)], TypeError, "rows[0]['samples'] must be an int, got 1.5"),
                ([dict(row, solver=None)], TypeError, "rows[0]['solver'] must be a str, got None"),
                ([dict(row, failure_rate=2.0)], ValueError, "rows[0]: column 'failure_rate' '2' is not a rate"),
                ([dict(row, samples=-1)], ValueError, "rows[0]: column 'samples'")]:
            with self.assertRaises(error, msg=message) as e:
                pnpbench.write_csv(rows, mine)
            self.assertIn(message, str(e.exception))
            self.assertEqual(self.read(mine), before)
        with self.assertRaises(ValueError) as e:
            pnpbench.write_csv([row], self.tmp)
        self.assertEqual(str(e.exception), "path '%s': is a directory" % self.tmp)

    def test_progress_is_the_cli_progress_line(self):
        child = "import sys, pnpbench; pnpbench.sweep(sys.argv[1], progress=%s)"
        runs = {}
        for progress in ("True", "False"):
            r = subprocess.run([sys.executable, "-c", child % progress, self.config], capture_output=True,
                               text=True, timeout=300)
            self.assertEqual(r.returncode, 0, r.stderr)
            runs[progress] = r.stderr
        _, _, cli_err = cli("sweep", "--config", self.config, "--out", os.path.join(self.tmp, "p.csv"))
        form = lambda text: [re.sub(r"[0-9.]+", "N", l) for l in text.splitlines()  # noqa: E731
                             if l.startswith("[sweep ")]
        self.assertEqual(form(runs["True"]), form(cli_err))
        self.assertEqual(len(form(runs["True"])), 3)  # each level's last chunk, and the end
        self.assertRegex(runs["True"], r"(?m)^\[sweep w\] level 1/2 \(noise_px=0, outlier_ratio=0.2\): 3/3 "
                                       r"problems, \d+ problems/s, ETA ")
        self.assertRegex(runs["True"], r"(?m)^\[sweep w\] done: 6 problems in ")
        self.assertEqual(runs["False"], "")
        with self.assertRaises(TypeError) as e:
            pnpbench.sweep(self.config, progress=None)
        self.assertEqual(str(e.exception), "progress must be True or False, got None")


PLUGIN = os.environ.get("PNPBENCH_TEST_PLUGIN", os.path.join(ROOT, "build", "tests", "libtest_plugin_good.so"))


class PluginTest(TempDirTest):
    def test_load_plugin_adds_its_solvers_as_the_cli_does(self):
        self.assertNotIn("test-epnp", pnpbench.solvers())
        info = pnpbench.load_plugin(PLUGIN)
        self.assertEqual((info["path"], info["version"], info["solvers"]), (PLUGIN, "test-plugin 1.0", ["test-epnp"]))
        self.assertRegex(info["digest"], r"^[0-9a-f]{16}$")
        self.assertIn("test-epnp", pnpbench.solvers())
        # Its rows are those of the CLI with --plugin, its own numbers (flipped: not epnp-all's).
        config = self.write("pl.toml", POINT_CONFIG.replace('["epnp-all", "ransac-epnp"]', '["test-epnp", "epnp-all"]')
                            + '[solver_options."test-epnp"]\nflip = 1\n')
        out = os.path.join(self.tmp, "pl.csv")
        cli("--plugin", PLUGIN, "sweep", "--quiet", "--config", config, "--out", out)
        _, expected = summary_rows_from_csv(out)
        rows = pnpbench.sweep(config)
        for a, b in zip(rows, expected):
            self.assertRowsEqual(a, b)
        self.assertNotEqual(rows[0]["err3d_mean"], rows[2]["err3d_mean"])
        problems = pnpbench.generate(config)
        self.assertTrue(all(e.success for e in pnpbench.solve("test-epnp", problems, flip=0)))
        # Loaded once: a second time, or a file that is none, is the CLI's error.
        with self.assertRaises(RuntimeError) as e:
            pnpbench.load_plugin(PLUGIN)
        self.assertIn("plugin '%s'" % PLUGIN, str(e.exception))
        self.assertIn("test-epnp", str(e.exception))
        missing = os.path.join(self.tmp, "missing.so")
        with self.assertRaises(RuntimeError) as e:
            pnpbench.load_plugin(missing)
        self.assertEqual(str(e.exception), cli_error("--plugin", missing, "list"))
        with self.assertRaises(TypeError):
            pnpbench.load_plugin(None)


class GilTest(TempDirTest):
    """solve and sweep release the GIL: another Python thread runs while they work.

    The main thread keeps the GIL unless it blocks or releases it (a switch interval of 1000 s forbids a
    forced switch), and the other thread counts, yielding at every step. Between two reads of the count in
    the main thread, it can change only if the call between them released the GIL: with the GIL held the
    difference is exactly 0, whatever the machine's speed.
    """

    def count_during(self, call):
        counter = [0]
        stop = threading.Event()

        def count():
            while not stop.is_set():
                counter[0] += 1
                time.sleep(0.0005)  # releases the GIL, long enough for the main thread to take it

        old = sys.getswitchinterval()
        sys.setswitchinterval(1000)
        worker = threading.Thread(target=count)
        try:
            worker.start()
            before = counter[0]
            call()
            after = counter[0]
        finally:
            stop.set()
            worker.join()
            sys.setswitchinterval(old)
        return after - before

    def test_solve_and_sweep_release_the_gil(self):
        config = self.write("g.toml", POINT_CONFIG)
        problems = pnpbench.generate(config, samples=50)
        self.assertGreater(self.count_during(lambda: pnpbench.solve("ransac-epnp", problems, threads=1)), 0)
        self.assertGreater(self.count_during(lambda: pnpbench.sweep(config, samples=50, threads=1)), 0)
        # The control: a call that keeps the GIL leaves the count unchanged.
        self.assertEqual(self.count_during(lambda: sum(i * i for i in range(200000))), 0)


# A sweep for the Python solvers: level 0 is noiseless (a DLT on the clusters' mean predictions is exact
# there), level 1 noisy with outliers.
PY_CONFIG = """seed = 21
samples = 7
solvers = ["ransac-epnp"]
[sweep]
variable = "noise_px"
values = [0.0, 4.0]
outlier_ratio = 0.0
"""


def dlt(problem):
    """A solver of one's own in numpy: the DLT on each cluster's mean predicted keypoint, in normalized
    camera coordinates, its rotation made orthonormal."""
    cam = problem.camera
    cells, offsets = problem.cells, problem.offsets
    uv = np.array([np.mean(np.asarray(c) + np.asarray(o), axis=0) for c, o in zip(cells, offsets)])
    x = (uv[:, 0] - cam["cx"]) / cam["fx"]
    y = (uv[:, 1] - cam["cy"]) / cam["fy"]
    rows = []
    for (X, Y, Z), u, v in zip(problem.keypoints, x, y):
        rows.append([X, Y, Z, 1, 0, 0, 0, 0, -u * X, -u * Y, -u * Z, -u])
        rows.append([0, 0, 0, 0, X, Y, Z, 1, -v * X, -v * Y, -v * Z, -v])
    P = np.linalg.svd(np.array(rows))[2][-1].reshape(3, 4)
    U, S, Vt = np.linalg.svd(P[:, :3])
    scale = S.mean()
    R = U @ Vt
    t = P[:, 3] / scale
    if np.linalg.det(R) < 0:
        R, t = -R, -t
    if (problem.keypoints @ R.T + t)[:, 2].mean() < 0:  # the object in front of the camera
        R, t = -R, -t
    return R, t


def dlt_batch(problems):
    return [dlt(p) for p in problems]


class PythonSolverTest(TempDirTest):
    @classmethod
    def setUpClass(cls):
        super().setUpClass()
        cls.config = cls.write("py.toml", PY_CONFIG)
        cls.problems = pnpbench.generate(cls.config)
        cls.rows = pnpbench.sweep(cls.config, solvers={"my-dlt": dlt}, threads=2)

    def rows_of(self, rows, solver):
        return [r for r in rows if r["solver"] == solver]

    def test_rows_beside_the_built_in_solvers(self):
        self.assertEqual([r["solver"] for r in self.rows], ["ransac-epnp"] * 2 + ["my-dlt"] * 2)
        alone = pnpbench.sweep(self.config, threads=2)
        for a, b in zip(self.rows[:2], alone):
            self.assertRowsEqual(a, b)  # the built-in solvers' rows are those of a sweep without it
        exact, noisy = self.rows_of(self.rows, "my-dlt")
        self.assertEqual((exact["noise_px"], noisy["noise_px"]), (0.0, 4.0))
        self.assertEqual((exact["samples"], exact["failures"]), (7, 0))
        self.assertLess(exact["err3d_mean"], 1e-9)
        self.assertGreater(noisy["err3d_mean"], 1e-6)
        for r in (exact, noisy):
            self.assertTrue(0 < r["ms_per_solve"] < 1000, r["ms_per_solve"])
        # The sweep's rows are score_rows of solve's estimates on the same problems.
        estimates = pnpbench.solve("my-dlt", self.problems, solvers={"my-dlt": dlt})
        self.assertTrue(all(e.solver == "my-dlt" and e.success and e.ms > 0 for e in estimates))
        for a, b in zip(pnpbench.score_rows(self.problems, estimates), (exact, noisy)):
            self.assertRowsEqual(a, b)

    def test_threads_and_batches_give_the_same_rows(self):
        one = pnpbench.sweep(self.config, solvers={"my-dlt": dlt}, threads=1)
        batch_sizes = []

        def counted(problems):
            batch_sizes.append(len(problems))
            return dlt_batch(problems)

        batched = pnpbench.sweep(self.config, threads=2,
                                 solvers={"my-dlt": pnpbench.PythonSolver(counted, batch=True)})
        self.assertEqual(batch_sizes, [7, 7])  # one batch per level (a chunk holds up to 256)
        for a, b, c in zip(self.rows, one, batched):
            self.assertRowsEqual(a, b)
            self.assertRowsEqual(a, c)
            self.assertTrue(c["ms_per_solve"] > 0)

    def test_sharded_and_merged_equals_unsharded(self):
        solver = pnpbench.PythonSolver(dlt, version="1")
        parts = [os.path.join(self.tmp, "part%d.csv" % k) for k in (1, 2, 3)]
        for k, part in enumerate(parts, 1):
            shard_rows = pnpbench.sweep(self.config, solvers={"my-dlt": solver}, shard=(k, 3), part=part)
            self.assertEqual(shard_rows[0]["samples"], len(range(k - 1, 7, 3)))
        merged = pnpbench.merge(parts)
        self.assertEqual(len(merged), 4)
        for a, b in zip(merged, self.rows):
            self.assertRowsEqual(a, b)
        # The CLI merges them too: the config the parts carry names the Python solver.
        out = os.path.join(self.tmp, "merged.csv")
        cli("merge", "--out", out, *parts)
        _, from_cli = summary_rows_from_csv(out)
        for a, b in zip(from_cli, merged):
            self.assertRowsEqual(a, b, skip=())
        # Another version of the solver is another sweep: its part does not merge with these.
        other = os.path.join(self.tmp, "other.csv")
        pnpbench.sweep(self.config, solvers={"my-dlt": pnpbench.PythonSolver(dlt, version="2")}, shard=(3, 3),
                       part=other)
        with self.assertRaises(RuntimeError) as e:
            pnpbench.merge(parts[:2] + [other])
        self.assertIn("part of a different sweep", str(e.exception))
        with self.assertRaises(ValueError) as e:
            pnpbench.sweep(self.config, solvers={"my-dlt": dlt}, shard=(1, 3))
        self.assertIn("shard needs part=PATH", str(e.exception))
        with self.assertRaises(ValueError) as e:
            pnpbench.sweep(self.config, shard=(4, 3), part=other)
        self.assertIn("shard K 4 is out of range (allowed: 1 to 3)", str(e.exception))

    def test_versions(self):
        def other(problem):
            return dlt(problem)

        a, b = pnpbench.PythonSolver(dlt), pnpbench.PythonSolver(dlt)
        self.assertRegex(a.version, r"^code [0-9a-f]{16}$")
        self.assertEqual(a.version, b.version)
        self.assertNotEqual(a.version, pnpbench.PythonSolver(other).version)
        self.assertEqual(pnpbench.PythonSolver(dlt, version="v2").version, "version v2")
        self.assertEqual(pnpbench.PythonSolver(len).version, "unversioned")
        with self.assertRaises(TypeError):
            pnpbench.PythonSolver(3)

    def test_exceptions_and_none_are_failures_with_messages(self):
        def flaky(problem):
            if problem.seed % 3 == 0:
                raise ValueError("no pose for seed %d" % problem.seed)
            if problem.seed % 3 == 1:
                return None
            return dlt(problem)

        estimates = pnpbench.solve("flaky", self.problems, solvers={"flaky": flaky})
        raised = [p.seed % 3 == 0 for p in self.problems]
        nones = [p.seed % 3 == 1 for p in self.problems]
        self.assertTrue(any(raised) and any(nones) and not all(a or b for a, b in zip(raised, nones)))
        for p, e, r, n in zip(self.problems, estimates, raised, nones):
            self.assertEqual(e.success, not (r or n))
            if r:
                self.assertEqual(e.message, "ValueError: no pose for seed %d" % p.seed)
            if n:
                self.assertEqual(e.message, "the Python solver returned None")
        import warnings
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            rows = pnpbench.sweep(self.config, solvers={"flaky": flaky})
        flaky_rows = self.rows_of(rows, "flaky")
        self.assertEqual([r["failures"] for r in flaky_rows],
                         [sum(a or b for a, b, p in zip(raised, nones, self.problems) if p.level["level"] == l)
                          for l in (0, 1)])
        messages = [str(w.message) for w in caught if issubclass(w.category, RuntimeWarning)]
        self.assertEqual(len(messages), 1, messages)
        self.assertIn("Python solvers raised on %d problem(s)" % sum(raised), messages[0])
        self.assertIn("flaky: ValueError: no pose for seed", messages[0])
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            with self.assertRaises(RuntimeWarning):
                pnpbench.sweep(self.config, solvers={"flaky": flaky})
        # A batch that raises fails all its problems with the message.
        def broken(problems):
            raise RuntimeError("out of ideas")
        estimates = pnpbench.solve("b", self.problems[:3], solvers={"b": pnpbench.PythonSolver(broken, batch=True)})
        self.assertEqual([(e.success, e.message) for e in estimates], [(False, "RuntimeError: out of ideas")] * 3)
        # ... and a sweep's warning counts those problems, not the calls of the batches.
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            rows = pnpbench.sweep(self.config, solvers={"b": pnpbench.PythonSolver(broken, batch=True)})
        failed = sum(r["failures"] for r in self.rows_of(rows, "b"))
        self.assertGreater(failed, len(self.rows_of(rows, "b")))  # more problems than batches
        messages = [str(w.message) for w in caught if issubclass(w.category, RuntimeWarning)]
        self.assertEqual(len(messages), 1, messages)
        self.assertIn("Python solvers raised on %d problem(s)" % failed, messages[0])

    def test_an_estimate_returned_keeps_its_inliers_and_message(self):
        def with_inliers(problem):
            R, t = dlt(problem)
            return pnpbench.Estimate(R=R, t=t, inliers=8, message="mine")
        e = pnpbench.solve("e", self.problems[:1], solvers={"e": with_inliers})[0]
        self.assertEqual((e.success, e.inliers, e.message, e.solver), (True, 8, "mine", "e"))

    def test_a_solver_gets_no_ground_truth(self):
        # Issue 38: the problem handed to a solver carried its true pose, and `lambda p: p.pose` scored 0.
        estimates = pnpbench.solve("peek", self.problems, solvers={"peek": lambda p: p.pose})
        self.assertEqual(len(estimates), 14)
        for e in estimates:
            self.assertFalse(e.success)
            self.assertEqual(e.message, "AttributeError: 'pnpbench.SolverInput' object has no attribute 'pose'")
        import warnings
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            rows = self.rows_of(pnpbench.sweep(self.config, solvers={"peek": lambda p: p.pose}), "peek")
        self.assertEqual([(r["samples"], r["failures"]) for r in rows], [(7, 7), (7, 7)])
        # What it gets instead: the problem's inputs, equal to the Problem's, and none of its truth.
        seen = []

        def look(p):
            seen.append(p)
            return dlt(p)

        pnpbench.solve("look", self.problems, solvers={"look": look})
        batched = []
        pnpbench.sweep(self.config, solvers={"look": pnpbench.PythonSolver(lambda ps: batched.extend(ps) or
                                                                           dlt_batch(ps), batch=True)})
        self.assertEqual((len(seen), len(batched)), (14, 14))
        for given, p in zip(seen + batched, self.problems + self.problems):
            self.assertIs(type(given), pnpbench.SolverInput)
            for attr in ("pose", "id", "level", "is_outlier", "outliers", "record"):
                self.assertFalse(hasattr(given, attr), attr)
            for attr in ("keypoints", "cells", "offsets"):
                np.testing.assert_array_equal(getattr(given, attr), getattr(p, attr))
            for attr in ("corr_type", "camera", "diameter", "seed"):
                self.assertEqual(getattr(given, attr), getattr(p, attr))
        self.assertRegex(repr(seen[0]), r"^<pnpbench.SolverInput n=8 correspondences=\d+ point>$")
        # A solver may hand its input on to a built-in solver; scoring it needs the truth it lacks.
        ransac = pnpbench.solve("ransac-epnp", seen)
        for a, b in zip(ransac, pnpbench.solve("ransac-epnp", self.problems)):
            np.testing.assert_array_equal(a.R, b.R)
        with self.assertRaises(TypeError) as e:
            pnpbench.score(seen, ransac)
        self.assertIn("problems[0] is not a pnpbench.Problem but pnpbench.SolverInput", str(e.exception))
        with self.assertRaises(TypeError):
            pnpbench.SolverInput()

    def test_bad_returns_and_interrupts_end_the_call(self):
        cases = [
            (lambda p: (np.eye(3)[:2], np.zeros(3)), "returned (array([[1., 0., 0.]"),
            (lambda p: (np.eye(3)[:2], np.zeros(3)), "its pose R must have shape (3, 3), got (2, 3)"),
            (lambda p: (np.eye(3), np.zeros(2)), "its pose t must have shape (3,), got (2,)"),
            (lambda p: "pose", "returned 'pose': it must return (R, t)"),
            (lambda p: np.eye(4), "it must return (R, t) (R of shape (3, 3), t of shape (3,)), None for a failure"),
        ]
        for fn, message in cases:
            for call in (lambda: pnpbench.sweep(self.config, solvers={"bad": fn}),
                         lambda: pnpbench.solve("bad", self.problems, solvers={"bad": fn})):
                with self.assertRaises(ValueError, msg=message) as e:
                    call()
                self.assertIn("solver 'bad' (a PythonSolver) ", str(e.exception))
                self.assertIn(message, str(e.exception))
        with self.assertRaises(ValueError) as e:
            pnpbench.sweep(self.config, solvers={"b": pnpbench.PythonSolver(lambda ps: [], batch=True)})
        self.assertIn("solver 'b' (a batch PythonSolver) returned [] for a batch of 7 problems", str(e.exception))

        class NoLength(list):
            def __len__(self):
                raise OSError("no length")

        with self.assertRaises(OSError) as e:  # Python's own error around the call is the caller's
            pnpbench.sweep(self.config, solvers={"b": pnpbench.PythonSolver(lambda ps: NoLength(), batch=True)})
        self.assertIn("no length", str(e.exception))

        calls = []

        def interrupted(problem):
            calls.append(1)
            raise KeyboardInterrupt()

        with self.assertRaises(KeyboardInterrupt):
            pnpbench.sweep(self.config, solvers={"i": interrupted})
        self.assertEqual(len(calls), 1)  # the first ended the sweep

    def test_names(self):
        for name in ("ransac-epnp", "epnp-all+lm"):
            with self.assertRaises(ValueError) as e:
                pnpbench.sweep(self.config, solvers={name: dlt})
            self.assertIn("'%s' is the name of a built-in solver" % name, str(e.exception))
        with self.assertRaises(ValueError) as e:
            pnpbench.solve("my-dlt", self.problems, solvers={"my-dlt": dlt}, iterations=3)
        self.assertIn("solver 'my-dlt' is a Python solver, which takes no options", str(e.exception))
        with self.assertRaises(ValueError) as e:
            pnpbench.sweep(self.config, solvers={"#x": dlt})
        self.assertIn("starts with '#'", str(e.exception))
        with self.assertRaises(TypeError):
            pnpbench.sweep(self.config, solvers=[dlt])
        # Nothing is left behind: the name is unknown again after the calls.
        self.assertNotIn("my-dlt", pnpbench.solvers())
        with self.assertRaises(ValueError) as e:
            pnpbench.solve("my-dlt", self.problems)
        self.assertIn("unknown solver 'my-dlt'", str(e.exception))
        # A config that lists the Python solver keeps it in its place.
        listed = self.write("listed.toml", PY_CONFIG.replace('["ransac-epnp"]', '["my-dlt", "ransac-epnp"]'))
        rows = pnpbench.sweep(listed, solvers={"my-dlt": dlt})
        self.assertEqual([r["solver"] for r in rows], ["my-dlt"] * 2 + ["ransac-epnp"] * 2)
        for a, b in zip(rows, self.rows[2:] + self.rows[:2]):
            self.assertRowsEqual(a, b)


class ConfigNameTest(TempDirTest):
    def test_shipped_configs_by_name_from_any_directory(self):
        by_path = pnpbench.generate(os.path.join(ROOT, "experiments", "noiseless.toml"), samples=3)
        cwd = os.getcwd()
        os.chdir(self.tmp)
        try:
            by_name = pnpbench.generate("noiseless", samples=3)
            with self.assertRaises(RuntimeError) as e:
                pnpbench.generate("experiments/noiseless.toml")  # a path is the working directory's
            self.assertIn("experiments/noiseless.toml: cannot open config file", str(e.exception))
            with self.assertRaises(RuntimeError) as e:
                pnpbench.sweep("no_such_config")
            self.assertIn("no_such_config: no such config file, nor a shipped config of that name "
                          "(no_such_config.toml in ", str(e.exception))
            rows = pnpbench.sweep("noiseless", samples=2, seed=1)
            nested = pnpbench.generate("paper/ransac_noise", samples=1)  # experiments/paper/ransac_noise.toml
        finally:
            os.chdir(cwd)
        self.assertEqual([p.seed for p in by_name], [p.seed for p in by_path])
        for a, b in zip(by_name, by_path):
            np.testing.assert_array_equal(a.offsets, b.offsets)
        self.assertEqual([r["solver"] for r in rows], ["ransac-epnp", "ransac-p3p", "epnp-all"])
        self.assertEqual(len(nested), len(pnpbench.generate(os.path.join(ROOT, "experiments", "paper",
                                                                          "ransac_noise.toml"), samples=1)))

    def test_readme_example_runs_from_another_directory(self):
        """The README's Python section, run from a directory that is not the repository's; the config named
        as a shipped config ("noiseless") where the README still gives its repository path."""
        with open(os.path.join(ROOT, "README.md")) as f:
            readme = f.read()
        start = readme.index("```python\n", readme.index("## Python")) + len("```python\n")
        code = readme[start:readme.index("```", start)].replace('"experiments/noiseless.toml"', '"noiseless"')
        r = subprocess.run([sys.executable, "-c", code], cwd=self.tmp, capture_output=True, text=True,
                           env=dict(os.environ))
        self.assertEqual(r.returncode, 0, r.stderr)
        for name in ("ransac-epnp", "epnp-all"):
            self.assertRegex(r.stdout, r"(?m)^%s +err3d" % name)


# Issue 28, item 7: nothing a caller does from Python without touching memory by hand crashes the interpreter.
ROBUSTNESS_CHILD = r"""
import math, os, random, shutil, sys, tempfile
import numpy as np
import pnpbench
rng = random.Random(int(sys.argv[1]))
# The calls that write files write them here, whatever path the pool gives them.
tmp = tempfile.mkdtemp(prefix="pnpbench_robust_")
os.chdir(tmp)
config = {"seed": 1, "samples": 1, "solvers": ["epnp-all"],
          "sweep": {"variable": "noise_px", "values": [1.0], "outlier_ratio": 0.1}}
good = pnpbench.generate(config)[0]
estimate = pnpbench.solve("epnp-all", [good])[0]
row = pnpbench.score([good], [estimate])
seen = []
pnpbench.solve("py", [good], solvers={"py": lambda p: seen.append(p)})
kp = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
cells = np.full((8, 5, 2), 100.0) + np.arange(80).reshape(8, 5, 2)
pool = [None, True, 0, -1, 1, 3, 2 ** 70, -2 ** 70, 1.5, math.nan, math.inf, "", "x", "point", "vector",
        "epnp-all", "ransac-epnp", "net-grouped", [], [1, 2], [[1.0, 2.0, 3.0]] * 8, {}, {"seed": 1},
        {"sweep": 3}, dict(config, samples=-1), dict(config, solvers=["nope"]), np.zeros((0, 3)),
        np.zeros((8, 3)), np.ones((8, 5, 2)), np.full((8, 5, 2), np.nan), np.zeros((8, 3), dtype=np.int8),
        np.zeros((2, 2, 2, 2)), kp * 1e300, object(), good, [good], [good, None], estimate, [estimate],
        [estimate, estimate], lambda *a, **k: None, lambda *a: 1 / 0, (1, 2), (800, 800, 320, 240, 640, 480),
        (0, 0, 0, 0, 0, 0), b"bytes", (np.eye(3), np.zeros(3)), (np.eye(3) * 2, np.ones(3)),
        (np.eye(3), np.array([0, 0, math.nan])), row, [row], [dict(row, solver=3)], seen[0], [seen[0]]]
# Each entry point with arguments that work; every call replaces one to three of them by values of the
# pool (or drops them), so that most calls reach far into the argument handling before anything fails.
entry = [(pnpbench.Problem, dict(keypoints=kp, cells=cells, offsets=np.ones((8, 5, 2)), corr_type="point",
                                 camera=(800, 800, 320, 240, 640, 480), pose=(np.eye(3), np.array([0, 0, 6.0])),
                                 diameter=2.0, seed=0)),
         (pnpbench.Estimate, dict(solver="x", success=True, R=np.eye(3), t=np.zeros(3), inliers=3, ms=1.0,
                                  invalid=False, message="m")),
         (pnpbench.PythonSolver, dict(fn=lambda p: None, batch=False, version="1")),
         (pnpbench.generate, dict(config_path=config, samples=1, seed=1)),
         (pnpbench.solve, dict(name="epnp-all", problems=[good], threads=1)),
         (pnpbench.score, dict(problems=[good], estimates=[estimate], failure_policy="exclude", solver="s")),
         (pnpbench.score_rows, dict(problems=[good], estimates=[estimate], failure_policy="count", solver="s")),
         (pnpbench.sweep, dict(config_path=config, samples=1, threads=1, seed=2,
                               solvers={"py": pnpbench.PythonSolver(lambda p: None)})),
         (pnpbench.sweep, dict(config_path=config, samples=1, threads=1, errors="e.csv", progress=False)),
         (pnpbench.write_csv, dict(rows=[row], path="rows.csv")),
         (pnpbench.load_problems, dict(path="/nonexistent")), (pnpbench.merge, dict(parts=[], errors=None)),
         (pnpbench.load_plugin, dict(path="/nonexistent.so")), (pnpbench.solvers, dict())]
calls = succeeded = 0
for _ in range(int(sys.argv[2])):
    fn, valid = rng.choice(entry)
    kwargs = dict(valid)
    for key in rng.sample(sorted(kwargs), min(len(kwargs), rng.randint(1, 3))):
        if rng.random() < 0.2:
            del kwargs[key]
        else:
            kwargs[key] = rng.choice(pool)
    try:
        result = fn(**kwargs)
        repr(result)
        for x in (result if isinstance(result, list) else [result])[:3]:
            for attr in dir(x):
                if not attr.startswith("_"):
                    getattr(x, attr)
        succeeded += 1
    except Exception:
        pass
    calls += 1
for cls in (pnpbench.Problem, pnpbench.SolverInput, pnpbench.Estimate, pnpbench.PythonSolver):
    try:
        cls.__new__(cls)
        print("created", cls)
        sys.exit(3)
    except TypeError:
        pass
os.chdir("/")
shutil.rmtree(tmp)
print("done", calls, "succeeded", succeeded)
"""


class RobustnessTest(unittest.TestCase):
    def test_random_arguments_and_bare_new_never_crash_the_interpreter(self):
        # A child interpreter makes 600 calls of random arguments (fixed seeds) to every entry point and
        # reads every attribute of what comes back; an exception is fine, a crash is what this looks for.
        # pnpbench.Problem.__new__(pnpbench.Problem) made an object without its C++ value, and reading it
        # crashed: it is a TypeError now.
        for seed in (1, 2):
            r = subprocess.run([sys.executable, "-c", ROBUSTNESS_CHILD, str(seed), "300"], capture_output=True,
                               text=True, timeout=300)
            self.assertEqual(r.returncode, 0, f"seed {seed}: exit {r.returncode}\n{r.stderr[-2000:]}")
            self.assertIn("done 300", r.stdout)
            self.assertGreater(int(r.stdout.split()[-1]), 20, "some calls must get through: " + r.stdout)


if __name__ == "__main__":
    unittest.main()
