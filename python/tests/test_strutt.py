"""Tests of the Python package against the CLI and its error contract.

The CLI binary is the independent reference for the numbers: the Python results must equal
the CLI's JSON bit for bit (parsed floats compared with ==, and the text itself), on the
shipped cases. The binary is $STRUTT_BIN, else target/test-opt/strutt, else
target/release/strutt (`make test-python` builds the first).
"""

import json
import os
import subprocess
import tempfile
import threading
import time
import unittest

import numpy as np

import strutt

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CASES = os.path.join(ROOT, "reports", "cases")


def _binary():
    for p in (
        os.environ.get("STRUTT_BIN"),
        os.path.join(ROOT, "target", "test-opt", "strutt"),
        os.path.join(ROOT, "target", "release", "strutt"),
    ):
        if p and os.path.exists(p):
            return p
    raise unittest.SkipTest("no strutt binary: run `make test-python`")


def cli(*args):
    """Run the CLI; (exit code, stdout)."""
    r = subprocess.run([_binary(), *args], cwd=ROOT, capture_output=True, text=True, timeout=600)
    return r.returncode, r.stdout, r.stderr


def case_path(name):
    return os.path.join(CASES, name + ".toml")


def same_bits(a, b):
    """Exact equality of float64 data (NaN-free), element by element."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    return a.shape == b.shape and a.tobytes() == b.tobytes()


TRAIN_CASES = ("robot_joint", "azimuth_4pinion")
# Cases whose commands the CLI may route through the gear-train engine (a [drive], a [gear]):
# compared where its JSON is the gear-train form (has "form"), skipped where it is not.
OTHER_CASES = ("dual_pinion", "baseline")


class MatchesCli(unittest.TestCase):
    """Every study of the Python package equals the CLI's JSON (text and parsed numbers)."""

    def check_text(self, py_text, cli_text):
        # Text first (bytes); if that fails, the parsed objects give the first difference.
        if py_text != cli_text:
            self.assertEqual(json.loads(py_text), json.loads(cli_text))
            self.fail("same values but different JSON text")

    def test_modes(self):
        for name in TRAIN_CASES + OTHER_CASES:
            with self.subTest(case=name):
                p = case_path(name)
                code, out, err = cli("modes", p, "--json")
                self.assertEqual(code, 0, err)
                doc = json.loads(out)
                if "form" not in doc:
                    self.skipTest(f"the CLI does not route {name} through the gear-train modes")
                r = strutt.modes(strutt.load_case(p))
                self.check_text(r.to_json(), out)
                self.assertTrue(same_bits(r.frequency_hz, [m["frequency_hz"] for m in doc["modes"]]))
                self.assertTrue(same_bits(r.damping_ratio, [m["damping_ratio"] for m in doc["modes"]]))
                self.assertTrue(same_bits(r.shapes, [m["shape"] for m in doc["modes"]]))
                self.assertEqual(r.to_dict(), doc)

    def test_floquet(self):
        for name in TRAIN_CASES + OTHER_CASES:
            for rpm in (480.0, 726.0):
                with self.subTest(case=name, rpm=rpm):
                    p = case_path(name)
                    code, out, err = cli("floquet", p, "--rpm", repr(rpm), "--json")
                    self.assertEqual(code, 0, err)
                    doc = json.loads(out)
                    if "form" not in doc:
                        self.skipTest(f"the CLI does not route {name} through the gear-train floquet")
                    r = strutt.floquet(strutt.load_case(p), rpm)
                    self.check_text(r.to_json(), out)
                    mu = np.array([complex(a, b) for a, b in doc["multipliers"]])
                    self.assertEqual(r.multipliers.dtype, np.complex128)
                    self.assertTrue(same_bits(r.multipliers.real, mu.real))
                    self.assertTrue(same_bits(r.multipliers.imag, mu.imag))
                    self.assertTrue(same_bits(r.multiplier_errors, doc["multiplier_errors"]))
                    self.assertEqual(r.spectral_radius, doc["spectral_radius"])
                    self.assertEqual(r.spectral_radius_error, doc["spectral_radius_error"])
                    self.assertEqual(r.verdict, doc["verdict"])
                    self.assertTrue(same_bits(r.monodromy, doc["monodromy"]))

    def test_response(self):
        for name in TRAIN_CASES + OTHER_CASES:
            with self.subTest(case=name):
                p = case_path(name)
                code, out, err = cli("response", p, "--rpm", "480", "--json")
                self.assertIn(code, (0, 1), err)
                doc = json.loads(out)
                if "form" not in doc:
                    self.skipTest(f"the CLI does not route {name} through the gear-train response")
                case = strutt.load_case(p)
                if code == 1:
                    # The CLI's exit 1 is CheckFailed, with the result attached.
                    with self.assertRaises(strutt.CheckFailed) as cm:
                        strutt.response(case, 480)
                    r = cm.exception.result
                    self.assertFalse(r.valid)
                else:
                    r = strutt.response(case, 480)
                    self.assertTrue(r.valid)
                self.check_text(r.to_json(), out)
                self.assertTrue(same_bits(r.force_min, [m["force"]["min"] for m in doc["meshes"]]))
                self.assertTrue(same_bits(r.force_max, [m["force"]["max"] for m in doc["meshes"]]))
                self.check_text(strutt.response(case, 480, check=False).to_json(), out)

    def test_map(self):
        # (case, second-axis flag, its axis, mesh) — axes as the CLI's MIN:MAX:N.
        runs = [
            ("robot_joint", "--mesh-phase", (0.0, 1.0, 6), None),
            ("azimuth_4pinion", "--variation", (0.0, 60.0, 4), "mesh_1"),
        ]
        for name, flag, (lo, hi, n), mesh in runs:
            with self.subTest(case=name, axis=flag):
                p = case_path(name)
                with tempfile.TemporaryDirectory() as d:
                    args = ["map", p, "--rpm", "100:900:25", flag, f"{lo}:{hi}:{n}", "--no-plots", "--out", d]
                    if mesh:
                        args += ["--mesh", mesh]
                    code, out, err = cli(*args)
                    self.assertEqual(code, 0, err)
                    with open(os.path.join(d, "map.json")) as f:
                        text = f.read()
                doc = json.loads(text)
                periodic = flag == "--mesh-phase"
                axis = strutt.grid(lo, hi, n, periodic=periodic)
                kw = {flag[2:].replace("-", "_"): axis}
                r = strutt.map(strutt.load_case(p), strutt.grid(100, 900, 25), mesh=mesh, threads=2, **kw)
                self.check_text(r.to_json(), text)
                self.assertTrue(same_bits(r.rpm, doc["rpm"]))
                self.assertTrue(same_bits(r.values, doc["values"]))
                self.assertTrue(same_bits(r.spectral_radius, doc["spectral_radius"]))
                self.assertTrue(same_bits(r.exponent, doc["exponent"]))
                codes = np.array([[strutt.VERDICTS.index(v) for v in row] for row in doc["verdict"]])
                self.assertTrue(np.array_equal(r.verdict, codes))
                codes = np.array([[strutt.INSTABILITIES.index(v) for v in row] for row in doc["instability"]])
                self.assertTrue(np.array_equal(r.instability, codes))
                self.assertTrue(same_bits(r.boundaries["rpm"], [b["rpm"] for b in doc["boundaries"]]))
                self.assertEqual(r.stable_fraction, doc["stable_fraction"])

    def test_map_threads_do_not_change_bits(self):
        # The rows are computed independently: one thread and two give the same bits.
        case = strutt.load_case(case_path("robot_joint"))
        rpm, g = strutt.grid(100, 900, 15), strutt.grid(0, 1, 4, periodic=True)
        a = strutt.map(case, rpm, mesh_phase=g, threads=1)
        b = strutt.map(case, rpm, mesh_phase=g, threads=2)
        self.assertEqual(a.to_json(), b.to_json())

    def test_preload(self):
        for name in TRAIN_CASES:
            p = case_path(name)
            case = strutt.load_case(p)
            with self.subTest(case=name, kind="sweep"), tempfile.TemporaryDirectory() as d:
                code, out, err = cli("preload", p, "--rpm", "100:900:20", "--json", "--out", d)
                self.assertIn(code, (0, 1), err)
                if code == 1:
                    with self.assertRaises(strutt.CheckFailed) as cm:
                        strutt.preload(case, strutt.grid(100, 900, 20))
                    r = cm.exception.result
                    self.assertFalse(r.case_preload_sufficient)
                else:
                    r = strutt.preload(case, strutt.grid(100, 900, 20))
                self.check_text(r.to_json(), out)
                doc = json.loads(out)
                req = [pt.get("required", float("nan")) for pt in doc["points"]]
                np.testing.assert_array_equal(r.required, np.array(req, dtype=float))
            with self.subTest(case=name, kind="map"), tempfile.TemporaryDirectory() as d:
                mesh = case.meshes[1]
                code, out, err = cli(
                    "preload", p, "--rpm", "100:900:10", "--mesh-phase", "0:1:4", "--mesh", mesh, "--json", "--out", d
                )
                self.assertEqual(code, 0, err)
                r = strutt.preload(case, strutt.grid(100, 900, 10), mesh_phase=strutt.grid(0, 1, 4, periodic=True), mesh=mesh)
                self.check_text(r.to_json(), out)
                self.assertEqual(r.required.shape, (4, 10))

    def test_case_from_toml_and_dict_equal_file(self):
        # The same case through the three doors gives the same train and the same numbers.
        p = case_path("robot_joint")
        with open(p) as f:
            text = f.read()
        a = strutt.load_case(p)
        b = strutt.case_from_toml(text)
        self.assertEqual(a.to_dict(), b.to_dict())
        try:
            import tomllib
        except ImportError:  # Python < 3.11: the dict door is tested by the error tests only
            return
        c = strutt.case_from_dict(tomllib.loads(text))
        self.assertEqual(a.to_dict(), c.to_dict())
        fa, fc = strutt.floquet(a, 480), strutt.floquet(c, 480)
        self.assertTrue(same_bits(fa.multipliers.view(np.float64), fc.multipliers.view(np.float64)))


class Errors(unittest.TestCase):
    """Every error class, with its field."""

    def setUp(self):
        self.case = strutt.load_case(case_path("robot_joint"))

    def test_unknown_key_in_dict(self):
        d = {"name": "x", "train": {"input": "a", "body": [{"name": "a", "inertia": 1.0, "bogus": 2}]}}
        with self.assertRaises(strutt.InputError) as cm:
            strutt.case_from_dict(d)
        e = cm.exception
        self.assertEqual(e.field, "bogus")
        self.assertEqual(e.path, "train.body[0].bogus")
        self.assertIn("name", e.allowed)
        self.assertEqual(e.exit_code, 2)

    def test_unknown_key_in_toml(self):
        with self.assertRaises(strutt.InputError) as cm:
            strutt.case_from_toml('name = "x"\n[train]\nfoo = 1\n')
        self.assertEqual(cm.exception.field, "foo")

    def test_out_of_range_names_argument(self):
        with self.assertRaises(strutt.InputError) as cm:
            strutt.floquet(self.case, -1.0)
        e = cm.exception
        self.assertEqual((e.field, e.value), ("rpm", "-1"))
        self.assertIn("rpm", e.allowed)
        self.assertNotIn("--", str(e))

    def test_out_of_range_case_key(self):
        with open(case_path("robot_joint")) as f:
            text = f.read().replace("inertia = 6.0", "inertia = -6.0")
        with self.assertRaises(strutt.InputError) as cm:
            strutt.case_from_toml(text)
        self.assertIn("inertia", cm.exception.field)
        self.assertEqual(cm.exception.value, "-6")

    def test_overrides_as_the_cli(self):
        # case.with_overrides(mesh_phase=γ) is the CLI's `--mesh-phase γ` on the same case.
        p = case_path("robot_joint")
        code, out, err = cli("floquet", p, "--rpm", "480", "--mesh-phase", "0.25", "--json")
        if code == 2 and "mesh-phase" in err:
            self.skipTest("this CLI does not take --mesh-phase on a [train] case")
        self.assertEqual(code, 0, err)
        r = strutt.floquet(self.case.with_overrides(mesh_phase=0.25), 480)
        self.assertEqual(r.to_json(), out)
        with self.assertRaises(strutt.InputError) as cm:
            self.case.with_overrides(mesh_phase=1.0)
        self.assertEqual(cm.exception.field, "mesh_phase")
        with self.assertRaises(strutt.InputError) as cm:
            self.case.with_overrides(kappa=0.1)  # rectangular meshes: --kappa is refused
        self.assertEqual(cm.exception.field, "kappa")

    def test_tolerance(self):
        with self.assertRaises(strutt.InputError) as cm:
            strutt.floquet(self.case, 480, tolerance=0.5)
        self.assertEqual(cm.exception.field, "tolerance")

    def test_missing_file(self):
        with self.assertRaises(strutt.InputError) as cm:
            strutt.load_case(os.path.join(CASES, "no_such_case.toml"))
        self.assertEqual(cm.exception.field, "path")

    def test_map_axis_and_mesh(self):
        rpm = strutt.grid(100, 900, 5)
        with self.assertRaises(strutt.InputError) as cm:
            strutt.map(self.case, rpm, mesh_phase=[0.0, 1.5])
        self.assertEqual(cm.exception.field, "mesh_phase")
        self.assertEqual(cm.exception.value, "1.5")
        with self.assertRaises(strutt.InputError) as cm:
            strutt.map(self.case, rpm, variation=[0.0, 10.0], mesh="nope")
        self.assertEqual(cm.exception.field, "mesh")
        with self.assertRaises(strutt.InputError) as cm:
            strutt.map(self.case, rpm[::-1], mesh_phase=[0.0])
        self.assertEqual(cm.exception.field, "rpm")
        with self.assertRaises(strutt.InputError):
            strutt.map(self.case, rpm)
        with self.assertRaises(strutt.InputError) as cm:
            strutt.map(self.case, rpm, mesh_phase=[0.0], threads=0)
        self.assertEqual(cm.exception.field, "threads")

    def test_check_failed(self):
        with self.assertRaises(strutt.CheckFailed) as cm:
            strutt.preload(self.case, strutt.grid(20, 1000, 30))
        self.assertEqual(cm.exception.exit_code, 1)
        self.assertIsInstance(cm.exception.result, strutt.PreloadResult)
        r = strutt.preload(self.case, strutt.grid(20, 1000, 30), check=False)
        self.assertFalse(r.case_preload_sufficient)

    def test_numerical_error(self):
        # An undamped three-body chain whose STE harmonic (order 1 of mesh m1, 10 mesh cycles
        # per input revolution) meets a natural frequency f_i exactly at rpm = 60 f_i / 10:
        # (K − Ω² M) is singular there and the periodic response does not exist.
        case = strutt.case_from_dict(_undamped_chain())
        f = strutt.modes(case).frequency_hz
        for fi in f:
            with self.subTest(mode_hz=fi):
                with self.assertRaises(strutt.NumericalError) as cm:
                    strutt.response(case, 60.0 * fi / 10.0)
                self.assertEqual(cm.exception.exit_code, 3)
                self.assertIn("undamped natural frequency", str(cm.exception))
        # Away from the resonances the same case has a response.
        self.assertTrue(np.isfinite(strutt.response(case, 0.5 * 60.0 * f[0] / 10.0, check=False).force_max).all())


def _undamped_chain():
    def mesh(name, p, g, ste):
        return {
            "name": name,
            "pinion": p,
            "gear": g,
            "pinion_teeth": 10,
            "gear_teeth": 20,
            "pinion_base_radius_mm": 50.0,
            "gear_base_radius_mm": 100.0,
            "mesh_stiffness": 1e8,
            "damping_ratio": 0.0,
            "ste": ste,
        }

    return {
        "name": "undamped_chain",
        "train": {
            "input": "a",
            "body": [{"name": n, "inertia": 0.01} for n in "abc"],
            "mesh": [mesh("m1", "a", "b", [{"order": 1, "amplitude": 1e-6, "phase": 0.0}]), mesh("m2", "b", "c", [])],
        },
    }


class Gil(unittest.TestCase):
    def test_gil_released_during_a_study(self):
        # While a map runs in another thread, this thread keeps executing Python: with the
        # GIL held by the study it could not. Measured here: a spinning Python loop runs
        # ~2e6 iterations/s beside a map, ~2e4/s beside `sorted` of 3e6 ints (a C call that
        # holds the GIL). The bound, 2e5/s, sits a decade from each.
        min_rate = 2e5
        case = strutt.load_case(case_path("robot_joint"))
        rpm, g = strutt.grid(20, 1000, 200), strutt.grid(0, 1, 12, periodic=True)
        done = threading.Event()

        def run():
            strutt.map(case, rpm, mesh_phase=g, threads=1)
            done.set()

        t = threading.Thread(target=run)
        t0 = time.perf_counter()
        t.start()
        n = 0
        while not done.is_set():
            n += 1
        elapsed = time.perf_counter() - t0
        t.join()
        self.assertGreater(n / elapsed, min_rate)

    def test_studies_in_threads_give_the_same_bits(self):
        case = strutt.load_case(case_path("robot_joint"))
        rpm, g = strutt.grid(100, 900, 15), strutt.grid(0, 1, 3, periodic=True)
        ref = strutt.map(case, rpm, mesh_phase=g, threads=1).to_json()
        out = [None, None]

        def run(i):
            out[i] = strutt.map(case, rpm, mesh_phase=g, threads=1).to_json()

        ts = [threading.Thread(target=run, args=(i,)) for i in range(2)]
        for t in ts:
            t.start()
        for t in ts:
            t.join()
        self.assertEqual(out, [ref, ref])


if __name__ == "__main__":
    unittest.main()
