#!/usr/bin/env python3
"""The plain vectorized-numpy RK4 stability map a skilled Python user would write.

x'' + 2 zeta x' + (1 + kappa cos(Omega tau)) x = 0 over a grid of (Omega, kappa): all grid
points integrated at once as numpy arrays, classic RK4 with a fixed number of steps N per
excitation period T = 2 pi / Omega, two fundamental solutions (1, 0) and (0, 1) whose values
at T are the columns of the monodromy Phi(T). Multipliers from the 2x2 closed form
mu = (tr +- sqrt(tr^2 - 4 det)) / 2, spectral radius rho = max |mu|.

Because every point takes N steps per its own period, the mesh phase Omega tau_k = 2 pi k / N
is the same at step k for all points: the stiffness is 1 + kappa cos(2 pi k / N) with a scalar
cosine per stage (a skilled user's shortcut: no array-valued cos in the loop).

Usage:
  rk4_map.py --omega 0.2:4:200 --kappa 0:1:200 --zeta 0.05 --steps 4000 [--reference map.json]

Prints one JSON line: grid shape, steps, seconds of compute (numpy only, no start-up), and
with --reference (a strutt map.json on the same grid) the max relative error of rho.
"""

import argparse
import json
import math
import sys
import time

import numpy as np


def axis(s):
    lo, hi, n = s.split(":")
    lo, hi, n = float(lo), float(hi), int(n)
    if n < 2 or not lo < hi:
        raise argparse.ArgumentTypeError(f"{s}: need MIN < MAX and N >= 2")
    # Same values as strutt's Axis::value: min + (max - min) i / (n - 1), exact endpoints.
    v = lo + (hi - lo) * np.arange(n, dtype=np.float64) / (n - 1)
    v[-1] = hi
    return v


def rk4_map(omega, kappa, zeta, steps):
    """rho on the grid (rows per omega), plus trace and det of the monodromy."""
    W, K = np.meshgrid(omega, kappa, indexing="ij")
    W = W.ravel()
    K = K.ravel()
    h = (2.0 * math.pi / W) / steps  # per-point step, T / N
    c2z = 2.0 * zeta
    # Two fundamental solutions, state (x, v) each.
    x1 = np.ones_like(W)
    v1 = np.zeros_like(W)
    x2 = np.zeros_like(W)
    v2 = np.ones_like(W)
    half = 0.5 * h
    sixth = h / 6.0
    dphi = 2.0 * math.pi / steps
    for k in range(steps):
        # Stiffness at tau_k, tau_k + h/2, tau_k + h (same phase for all points).
        s0 = 1.0 + K * math.cos(dphi * k)
        sm = 1.0 + K * math.cos(dphi * (k + 0.5))
        s1 = 1.0 + K * math.cos(dphi * (k + 1))
        for x, v in ((x1, v1), (x2, v2)):
            # y' = (v, -2 zeta v - k(tau) x)
            a1 = v
            b1 = -c2z * v - s0 * x
            xa = x + half * a1
            va = v + half * b1
            a2 = va
            b2 = -c2z * va - sm * xa
            xb = x + half * a2
            vb = v + half * b2
            a3 = vb
            b3 = -c2z * vb - sm * xb
            xc = x + h * a3
            vc = v + h * b3
            a4 = vc
            b4 = -c2z * vc - s1 * xc
            x += sixth * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
            v += sixth * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
    tr = x1 + v2
    det = x1 * v2 - x2 * v1
    disc = tr * tr - 4.0 * det
    sq = np.sqrt(np.abs(disc))
    rho_real = 0.5 * (np.abs(tr) + sq)
    rho_cplx = np.sqrt(np.abs(det))
    rho = np.where(disc >= 0.0, rho_real, rho_cplx)
    shape = (len(omega), len(kappa))
    return rho.reshape(shape), tr.reshape(shape), det.reshape(shape)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--omega", type=axis, required=True)
    p.add_argument("--kappa", type=axis, required=True)
    p.add_argument("--zeta", type=float, required=True)
    p.add_argument("--steps", type=int, required=True, help="RK4 steps per period T")
    p.add_argument("--reference", help="strutt map.json on the same grid")
    a = p.parse_args()
    t0 = time.perf_counter()
    rho, _, _ = rk4_map(a.omega, a.kappa, a.zeta, a.steps)
    secs = time.perf_counter() - t0
    out = {"shape": list(rho.shape), "steps": a.steps, "seconds": secs}
    if a.reference:
        with open(a.reference) as f:
            ref = np.array(json.load(f)["spectral_radius"], dtype=np.float64)
        if ref.shape != rho.shape:
            sys.exit(f"reference grid {ref.shape} != {rho.shape}")
        out["max_rel_error_rho"] = float(np.max(np.abs(rho - ref) / ref))
    print(json.dumps(out))


if __name__ == "__main__":
    main()
