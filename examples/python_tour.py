"""The README tour's gear-train map and pre-load study, from Python.

Run after `make python` (from the repository root):

    .venv-py/bin/python examples/python_tour.py

It reproduces

    strutt map     reports/cases/robot_joint.toml --rpm 20:1000:200 --mesh-phase 0:1:100
    strutt preload reports/cases/robot_joint.toml --rpm 20:1000:100 --mesh-phase 0:1:20
    strutt preload reports/cases/robot_joint.toml --rpm 20:1000:100

with the same numbers (map.to_json() is the CLI's map.json), and prints what a designer reads
off them: the stable fraction, the phases of mesh B that keep the whole operating range
stable, the best placement for the pre-load and the empty band of the case's own phase.
"""

import os
import sys
import time

import numpy as np

import strutt

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def main() -> int:
    case = strutt.load_case(os.path.join(ROOT, "reports", "cases", "robot_joint.toml"))
    print(case, "— input body", case.input_body, "— operating range", case.rpm_range, "rpm")

    # --- the (speed, γ of mesh B) stability map --------------------------------------
    rpm = strutt.grid(20, 1000, 200)  # the CLI's --rpm 20:1000:200
    gamma = strutt.grid(0, 1, 100, periodic=True)  # --mesh-phase 0:1:100 (1 excluded)
    t0 = time.perf_counter()
    m = strutt.map(case, rpm, mesh_phase=gamma)
    dt = time.perf_counter() - t0
    print(f"map {m.values.size} phases × {m.rpm.size} speeds in {dt:.2f} s: stable fraction {100 * m.stable_fraction:.1f} %")
    unstable = m.verdict == strutt.VERDICTS.index("unstable")
    lo, hi = case.rpm_range
    inside = (m.rpm >= lo) & (m.rpm <= hi)
    clear = gamma[~unstable[:, inside].any(axis=1)]
    print(f"  phases γ of mesh B stable at every grid speed in {lo:g}–{hi:g} rpm: {len(clear)} of {gamma.size}", end="")
    print(f" ({', '.join(f'{g:.2f}' for g in clear[:8])}{' …' if len(clear) > 8 else ''})" if len(clear) else "")
    worst = np.unravel_index(np.argmax(m.spectral_radius), m.spectral_radius.shape)
    print(f"  largest ρ = {m.spectral_radius[worst]:.6f} at γ = {gamma[worst[0]]:.2f}, {m.rpm[worst[1]]:.1f} rpm"
          f" ({strutt.INSTABILITIES[m.instability[worst]]})")
    b = m.boundaries
    print(f"  {b['rpm'].size} boundaries ρ = 1 refined along the speed axis (largest bracket {b['rpm_error'].max() if b['rpm'].size else 0:.2e} rpm)")

    # --- pre-load: which placement of mesh B needs the least --------------------------
    rpm_p = strutt.grid(20, 1000, 100)
    p = strutt.preload(case, rpm_p, mesh_phase=strutt.grid(0, 1, 20, periodic=True), mesh="B")
    best = p.largest
    if best is None:
        print("pre-load map: no phase has a feasible pre-load over the whole range")
    else:
        print(f"pre-load map: best placement γ = {best['gamma']:.3f} needs {best['largest']['required']:.4g} N m at most"
              f" (at {best['largest']['rpm']:.1f} rpm){'; it still has an empty band' if best['has_empty_band'] else ''}")
    need = np.nanmax(p.required, axis=1)
    print("  largest required per phase (N m):", " ".join(f"{v:.3g}" for v in need))

    # --- the case's own phase: its pre-load falls short (the CLI's exit 1) -------------
    try:
        strutt.preload(case, rpm_p)
        print(f"the case's pre-load {case.preload:g} N m keeps every mesh closed")
    except strutt.CheckFailed as e:
        s = e.result
        print(e)
        for band in s.bands:
            print(f"  empty band {band['from_rpm']:.1f}–{band['to_rpm']:.1f} rpm: {band['reason']}")
        ok = np.isfinite(s.required)
        print(f"  required pre-load outside the bands: {np.nanmax(s.required):.4g} N m at most on the grid"
              f" ({ok.sum()} of {ok.size} speeds feasible)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
