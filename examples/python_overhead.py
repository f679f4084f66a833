"""The Python layer's overhead, measured (not asserted): run after `make python` from the
repository root,

    .venv-py/bin/python examples/python_overhead.py [CLI binary]

1. 10 000 `strutt.floquet` calls on the single mesh (reports/cases/baseline.toml, a [gear]
   case: a two-body train with one mesh) from a Python loop, against the same 10 000 study
   calls inside Rust with no Python between them: the difference is the overhead.
2. A 200 × 200 map (robot_joint, --rpm 20:1000:200 --mesh-phase 0:1:200) through Python
   against `strutt map … --no-plots` (the CLI binary, default target/release/strutt), each the
   best of three runs.
"""

import os
import subprocess
import sys
import tempfile
import time

import strutt
from strutt import _strutt

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
N_CALLS = 10_000
REPEATS = 3


def best(f):
    times = []
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> int:
    binary = sys.argv[1] if len(sys.argv) > 1 else os.path.join(ROOT, "target", "release", "strutt")
    single = strutt.load_case(os.path.join(ROOT, "reports", "cases", "baseline.toml"))
    rpm = single.speed_rpm

    def loop():
        for _ in range(N_CALLS):
            strutt.floquet(single, rpm)

    t_py = best(loop)
    t_rust = min(_strutt._time_floquet(single, rpm, N_CALLS, None) for _ in range(REPEATS))
    print(f"floquet × {N_CALLS} on the single mesh at {rpm:.6g} rpm: Python loop {t_py:.3f} s,"
          f" the same calls inside Rust {t_rust:.3f} s, overhead {t_py - t_rust:.3f} s"
          f" ({1e6 * (t_py - t_rust) / N_CALLS:.2f} µs per call)")

    path = os.path.join(ROOT, "reports", "cases", "robot_joint.toml")
    case = strutt.load_case(path)
    r, g = strutt.grid(20, 1000, 200), strutt.grid(0, 1, 200, periodic=True)
    t_map = best(lambda: strutt.map(case, r, mesh_phase=g))
    with tempfile.TemporaryDirectory() as d:
        cmd = [binary, "map", path, "--rpm", "20:1000:200", "--mesh-phase", "0:1:200", "--no-plots", "--out", d]
        t_cli = best(lambda: subprocess.run(cmd, check=True, capture_output=True))
    print(f"map 200 × 200 (robot_joint, speed × γ of mesh B): Python {t_map:.3f} s, CLI --no-plots {t_cli:.3f} s"
          f" (Python / CLI = {t_map / t_cli:.3f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
