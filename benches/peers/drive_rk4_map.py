#!/usr/bin/env python3
"""The vectorized-numpy RK4 (rpm, mesh phase) stability map of the whole drive.

The drive of docs/theory.md section 8 (two pinions phi_A, phi_B on one bull gear phi_G, worm
springs, two cosine meshes, mesh B lagging mesh A by gamma mesh cycles), in the same
non-dimensional mass-normalised form strutt uses: x = M^(1/2) q, tau = omega_n t (omega_n of
mesh A alone), x'' + C x' + K(tau) x = 0 with

    K(tau) = K_w + k_A(Omega tau) w_A w_A^T + k_B(Omega tau - 2 pi gamma) w_B w_B^T,
    k(theta) = 1 + kappa cos(theta),  w_c = sqrt(k_m) M^(-1/2) g_c / omega_n,
    C = M^(-1/2) (diag(c_w, c_w, 0) + sum_c c_m g_c g_c^T) M^(-1/2) / omega_n.

Every grid point integrated at once: six fundamental solutions (6x6 monodromies of the whole
grid as one (P, 3, 6) array pair), classic RK4 with N steps per mesh period (so k_A is one
scalar cosine per stage for all points, k_B one array), multipliers by numpy's batched
eigvals, rho = max |mu|. The grid is split between WORKERS processes, and each worker
integrates its points BLOCK at a time (default 1024: the arrays of a block stay in cache;
integrating a worker's whole share at once made every stage memory bound).

Usage:
  drive_rk4_map.py CASE.toml --rpm 560:720:200 --mesh-phase 0:1:200 --steps 1500
                   [--kappa K] [--workers 2] [--block 1024] [--reference map.json]
Prints one JSON line: shape, steps, compute seconds (no start-up), and with --reference
(strutt's map.json on the same grid) the max relative error of rho.
"""

import argparse
import json
import math
import sys
import time
import tomllib
from multiprocessing import Pool

import numpy as np


def rpm_axis(s):
    lo, hi, n = s.split(":")
    lo, hi, n = float(lo), float(hi), int(n)
    v = lo + (hi - lo) * np.arange(n, dtype=np.float64) / (n - 1)
    v[-1] = hi
    return v


def phase_axis(s):
    lo, hi, n = s.split(":")
    lo, hi, n = float(lo), float(hi), int(n)
    return lo + (hi - lo) * np.arange(n, dtype=np.float64) / n  # periodic: MAX excluded


def drive_system(d, kappa):
    alpha = math.radians(d.get("pressure_angle_deg", 20.0))
    m = d["module_mm"] * 1e-3
    rp = 0.5 * m * d["pinion_teeth"] * math.cos(alpha)
    rg = 0.5 * m * d["gear_teeth"] * math.cos(alpha)
    ip, ig = d["pinion_inertia"], d["gear_inertia"]
    km, kw = d["mesh_stiffness"], d["worm_stiffness"]
    me = ip * ig / (ip * rg * rg + ig * rp * rp)
    wn = math.sqrt(km / me)
    cm = 2.0 * d["mesh_damping_ratio"] * math.sqrt(km * me)
    cw = 2.0 * d["worm_damping_ratio"] * math.sqrt(kw * ip)
    g = np.array([[rp, 0.0, -rg], [0.0, -rp, rg]])
    s = np.sqrt(np.array([ip, ip, ig]))
    w = np.sqrt(km) * g / s / wn  # (2, 3)
    kwh = np.diag([kw / (ip * wn * wn), kw / (ip * wn * wn), 0.0])
    c = np.diag([cw, cw, 0.0]) + cm * (np.outer(g[0], g[0]) + np.outer(g[1], g[1]))
    c = c / np.outer(s, s) / wn
    if kappa is None:
        kappa = d["stiffness"]["kappa"]
    return kwh, c, w, kappa, wn, d["pinion_teeth"]


def chunk(args):
    """rho of the points (omega, gamma), integrated BLOCK points at a time: the arrays of a
    block stay in cache (whole-grid arrays made every RK4 stage memory bound)."""
    kwh, c, w, kappa, omega, gamma, steps, block = args
    out = [
        integrate(kwh, c, w, kappa, omega[s : s + block], gamma[s : s + block], steps)
        for s in range(0, omega.size, block)
    ]
    return np.concatenate(out) if out else np.zeros(0)


def integrate(kwh, c, w, kappa, omega, gamma, steps):
    p = omega.size
    h = (2.0 * math.pi / omega / steps)[:, None, None]
    x = np.zeros((p, 3, 6))
    v = np.zeros((p, 3, 6))
    for i in range(3):
        x[:, i, i] = 1.0
        v[:, i, 3 + i] = 1.0
    wa, wb = w[0], w[1]
    shift = 2.0 * math.pi * gamma[:, None]

    def acc(x, v, ka, kb):
        pa = np.einsum("j,pjk->pk", wa, x)
        pb = np.einsum("j,pjk->pk", wb, x)
        f = -np.matmul(c, v) - np.matmul(kwh, x)
        f -= (ka * pa)[:, None, :] * wa[None, :, None]
        f -= (kb * pb)[:, None, :] * wb[None, :, None]
        return f

    dphi = 2.0 * math.pi / steps
    for k in range(steps):
        th = [dphi * k, dphi * (k + 0.5), dphi * (k + 1)]
        ka = [1.0 + kappa * math.cos(t) for t in th]
        kb = [1.0 + kappa * np.cos(t - shift) for t in th]
        a1, b1 = v, acc(x, v, ka[0], kb[0])
        a2 = v + 0.5 * h * b1
        b2 = acc(x + 0.5 * h * a1, a2, ka[1], kb[1])
        a3 = v + 0.5 * h * b2
        b3 = acc(x + 0.5 * h * a2, a3, ka[1], kb[1])
        a4 = v + h * b3
        b4 = acc(x + h * a3, a4, ka[2], kb[2])
        x = x + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        v = v + h / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
    phi = np.concatenate([x, v], axis=1)  # (P, 6, 6)
    return np.max(np.abs(np.linalg.eigvals(phi)), axis=1)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("case")
    ap.add_argument("--rpm", type=rpm_axis, required=True)
    ap.add_argument("--mesh-phase", type=phase_axis, required=True)
    ap.add_argument("--steps", type=int, required=True)
    ap.add_argument("--kappa", type=float)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--block", type=int, default=1024, help="points integrated together (cache-sized)")
    ap.add_argument("--reference")
    a = ap.parse_args()
    with open(a.case, "rb") as f:
        d = tomllib.load(f)["drive"]
    kwh, c, w, kappa, wn, zp = drive_system(d, a.kappa)
    om = zp * a.rpm * 2.0 * math.pi / 60.0 / wn
    G, W = np.meshgrid(a.mesh_phase, om, indexing="ij")  # rows: gamma (as strutt's map.json)
    G, W = G.ravel(), W.ravel()
    parts = np.array_split(np.arange(W.size), a.workers)
    jobs = [(kwh, c, w, kappa, W[i], G[i], a.steps, a.block) for i in parts]
    t0 = time.perf_counter()
    if a.workers > 1:
        with Pool(a.workers) as pool:
            res = pool.map(chunk, jobs)
    else:
        res = [chunk(j) for j in jobs]
    secs = time.perf_counter() - t0
    rho = np.concatenate(res).reshape(len(a.mesh_phase), len(a.rpm))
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
