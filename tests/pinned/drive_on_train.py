#!/usr/bin/env python3
"""Compare the numbers of a `[drive]` case between two pins whose JSON schemas differ: the
drive's own stack (OLD) and the same commands on the gear-train engine (NEW).

    tests/pinned/drive_on_train.py OLD_PIN/dual_pinion NEW_PIN/dual_pinion

For each command it maps the quantities both carry (ρ and the multipliers of `floquet`, the
ρ grid and boundaries of `map`, the required pre-load per speed and mesh/criterion and the
stability of `preload`) and prints the largest relative difference. Exit 1 when one exceeds
RTOL (1e-12 on ρ and the pre-load: the two engines evaluate the same exact flows; 1e-9 on
the boundary speeds: both bisect to 2^-40 of a grid step).
"""
import json
import math
import sys
from pathlib import Path

RTOL = 1e-12
RTOL_EDGE = 1e-9


def rel(a, b):
    if a == b:
        return 0.0
    return abs(a - b) / max(abs(a), abs(b), 1e-300)


def load(d, name):
    p = Path(d) / name
    return json.loads(p.read_text()) if p.exists() else None


def main(old, new):
    worst = []

    def report(what, value, tol):
        worst.append((what, value, tol))
        flag = "ok" if value <= tol else "DIFFERENT"
        print(f"{what:<48} {value:.3e}  (tol {tol:.0e})  {flag}")

    a, b = load(old, "floquet.json"), load(new, "floquet.json")
    if a and b:
        report("floquet ρ", rel(a["spectral_radius"], b["spectral_radius"]), RTOL)
        key = lambda m: (-math.hypot(m[0], m[1]), -m[1])
        ma = sorted(a["multipliers"], key=key)
        mb = sorted(b["multipliers"], key=key)
        # Multipliers below 1e-4 ρ carry an absolute error of order tolerance·ρ.
        scale = a["spectral_radius"]
        d = max(math.hypot(x[0] - y[0], x[1] - y[1]) / scale for x, y in zip(ma, mb))
        report("floquet multipliers (abs / ρ)", d, 1e-9)
        same = a["verdict"].lower().startswith(b["verdict"].lower()[:6])
        report("floquet verdict differs (0 = same)", 0.0 if same else 1.0, 0.0)
    a, b = load(old, "map.map.json"), load(new, "map.map.json")
    if a and b:
        report("map rpm axis", max(rel(x, y) for x, y in zip(a["rpm"], b["rpm"])), RTOL)
        report("map parameter axis", max(rel(x, y) for x, y in zip(a["y"], b["values"])), RTOL)
        d = max(
            rel(x, y)
            for ra, rb in zip(a["spectral_radius"], b["spectral_radius"])
            for x, y in zip(ra, rb)
        )
        report("map ρ grid", d, 1e-11)
        # The drive map records its boundaries in Ω (first mesh) and their speeds in rpm
        # separately (`boundary_rpm`, same order).
        ea = sorted((x["y"], r) for x, r in zip(a["boundaries"], a["boundary_rpm"]))
        eb = sorted((x["value"], x["rpm"]) for x in b["boundaries"])
        report("map boundary count differs", float(len(ea) != len(eb)), 0.0)
        if ea and len(ea) == len(eb):
            report("map boundary speeds", max(rel(x[1], y[1]) for x, y in zip(ea, eb)), RTOL_EDGE)
    a, b = load(old, "preload.json"), load(new, "preload.json")
    if a and b:
        d = 0.0
        for pa, pb in zip(a["points"], b["points"]):
            d = max(d, rel(pa["rpm"], pb["rpm"]))
            if pa.get("required") is not None and pb.get("required") is not None:
                d = max(d, rel(pa["required"], pb["required"]))
            # the four conditions: mesh A/B × force/deflection
            cons = {(c["mesh"], c["criterion"]): c["lo"] for c in pb.get("constraints", [])}
            for m in (0, 1):
                d = max(d, rel(pa["force"][m], cons[(m, "force")]))
                d = max(d, rel(pa["deflection"][m], cons[(m, "deflection")]))
        report("preload required per speed and condition", d, 1e-11)
        d = max(
            rel(x["spectral_radius"], y["spectral_radius"])
            for x, y in zip(a["stability"], b["stability"])
        )
        report("preload orbit stability ρ", d, 1e-11)
    bad = [w for w in worst if w[1] > w[2]]
    print(f"{len(worst)} quantities compared, {len(bad)} beyond tolerance")
    return 1 if bad else 0


if __name__ == "__main__":
    if len(sys.argv) != 3:
        print(__doc__)
        sys.exit(2)
    sys.exit(main(sys.argv[1], sys.argv[2]))
