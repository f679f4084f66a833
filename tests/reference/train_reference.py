"""Independent reference for the gear-train cases, computed with NumPy and SciPy.

Reads the `[train]` table of reports/cases/{robot_joint, azimuth_4pinion, two_stage,
dual_pinion_worm}.toml, and dual_pinion.toml (a `[drive]` case) converted by hand below to the
same train equations, and builds the lumped torsional model from the equations alone (nothing
here calls or transcribes strutt's numerics; only the case-file schema is shared):

    bodies i, inertia I_i, rotation q_i about the kinematic motion; speed ratio rho_i (exact
    fractions: rho_g = rho_p Z_p / Z_g across a mesh, equal across a shaft spring)
    mesh m (pinion p, gear g, base radii r = m_n Z cos(alpha) / 2, flank s = +1 right / -1 left):
        g_m = s (r_p e_p - r_g e_g),  u_m = g_m.q - e_m(t),  F_m = k_m(t) u_m + c_m u_m'
        k_m(t) = kbar_m k^(theta_m),  theta_m = w_m t - 2 pi gamma_m,  w_m = 2 pi Z_p rho_p rpm / 60
        c_m = 2 zeta_m sqrt(kbar_m m_e),  m_e = I_p I_g / (I_p r_g^2 + I_g r_p^2)
        e_m = sum A sin(n theta_m + psi)
    spring (a, b | ground): d = e_a - e_b | e_a,  k_s,  c_s = 2 zeta sqrt(k_s I_r)
        (I_r = I_a I_b / (I_a + I_b), or I_a when grounded)
    M q'' + C q' + K(t) q = Q(t),   C = sum c_s d d^T + sum c_m g g^T,
    K(t) = sum k_s d d^T + sum k_m(t) g g^T,  Q(t) = T + P p^ + sum g_m (k_m e_m + c_m e_m')
    pre-load pattern p^: body torques, or a spring pre-twist (+t on a, -t on b); with a
    reference mesh it is scaled so that, every mesh closed and no external torque, the
    reference mesh's pinion torque r_p F is P.

Shapes of k^: cosine 1 + kappa cos(theta + phi); rectangular (contact ratio eps, peak-to-peak
variation v): k_d = 1 + v (2 - eps) on the double-contact fraction eps - 1 of each cycle
centred on theta = -phi, k_s = 1 - v (eps - 1) elsewhere (mean 1).

What it computes (see tests/reference/README.md for every key of the JSON and its accuracy):
periods and speed ratios (exact fractions); statics at mean stiffness (every mesh closed,
contact check) and release factors; undamped modes (scipy.linalg.eigh); modal damping ratios
(eigenvalues of the damped state matrix at mean stiffness); Floquet multipliers over the common
period at three speeds (exact expm products on piecewise-constant meshes, DOP853 at
rtol = atol = 1e-12 restarted at every stiffness switch, and on smooth meshes a 4th-order Magnus
integrator with Richardson extrapolation as the second method); the required pre-load at three
speeds by brute force (periodic response with every mesh closed, F_m = F0_m + P s_m, the largest
-F0/s over >= 20 000 samples per period refined with scipy.optimize.minimize_scalar).

Regenerate: python3 tests/reference/train_reference.py   (writes train_reference.json here)
Requires numpy and scipy (benches/peers/requirements.txt); `make test` does not: the Rust test
reads the committed JSON.
"""

import json
import math
import sys
import time
import tomllib
from fractions import Fraction
from pathlib import Path

import numpy as np
import scipy
import scipy.linalg as sla
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, minimize_scalar

SCRIPT_VERSION = "6"
ROOT = Path(__file__).resolve().parents[2]
CASES = ["robot_joint", "azimuth_4pinion", "two_stage", "dual_pinion_worm", "dual_pinion"]
# Three speeds (rpm of the input body) per case for Floquet and the pre-load.
SPEEDS = {
    "robot_joint": [480.0, 720.0, 1000.0],
    "azimuth_4pinion": [6.0, 120.0, 360.0],
    "two_stage": [300.0, 1300.0, 3000.0],
    "dual_pinion_worm": [20.0, 60.0, 160.0],
    "dual_pinion": [20.0, 60.0, 160.0],
}
# Floquet at speeds whose common period is long enough that the damping shift e^{sigma T} of
# a shifted (traceless) monodromy leaves the double range (two_stage: sigma T = 467 and 389;
# dual_pinion_worm at 5 rpm): a check that the engine's scaled product gives the multipliers
# there. The reference's unshifted products decay and need no scaling.
LONG_PERIOD_SPEEDS = {
    "two_stage": [500.0, 600.0],
    "dual_pinion_worm": [5.0],
}
RTOL = ATOL = 1e-12           # DOP853 tolerances
SAMPLES = 24000               # samples per period of the forced response (at least)
MAGNUS_STEPS = 4096           # Magnus steps per period (and twice that for Richardson)
RIGID_TOL = 1e-12             # |omega^2| below this fraction of the largest: free rotation

# dual_pinion.toml ([drive]) written by hand as the same train: bodies pinion_a, pinion_b,
# bull; mesh A right flank, mesh B left flank (phase = mesh_phase); worm stages as grounded
# springs 5e5 N m/rad, damping ratio 0.02 on the pinion inertia; the pre-load as the two worm
# pre-twists with P = 100 N m the no-load pinion torque of mesh A (for two equal chains this
# is the drive's F_pre = T_pre / r_p on both meshes); load 1000 N m against the drive; the
# [drive] backlash 5e-5 is the total 2b, so the half-width is 2.5e-5.
DUAL_PINION_TRAIN = {
    "input": "pinion_a", "speed_rpm": 60.0,
    "body": [{"name": "pinion_a", "inertia": 3.255e-2}, {"name": "pinion_b", "inertia": 3.255e-2},
             {"name": "bull", "inertia": 46.101}],
    "mesh": [
        {"name": "A", "pinion": "pinion_a", "gear": "bull", "flank": "right", "pinion_teeth": 24,
         "gear_teeth": 192, "module_mm": 6.0, "pressure_angle_deg": 20.0, "mesh_stiffness": 1e8,
         "stiffness": {"kind": "cosine", "kappa": 0.1, "phase": 0.0}, "damping_ratio": 0.05,
         "ste": [{"order": 1, "amplitude": 5e-6, "phase": 0.0}], "backlash": 2.5e-5},
        {"name": "B", "pinion": "pinion_b", "gear": "bull", "flank": "left", "pinion_teeth": 24,
         "gear_teeth": 192, "module_mm": 6.0, "pressure_angle_deg": 20.0, "mesh_stiffness": 1e8,
         "stiffness": {"kind": "cosine", "kappa": 0.1, "phase": 0.0}, "damping_ratio": 0.05,
         "ste": [{"order": 1, "amplitude": 5e-6, "phase": 0.0}], "backlash": 2.5e-5,
         "phase": 0.0},
    ],
    "spring": [{"name": "worm_a", "between": ["pinion_a", "ground"], "stiffness": 5e5,
                "damping_ratio": 0.02},
               {"name": "worm_b", "between": ["pinion_b", "ground"], "stiffness": 5e5,
                "damping_ratio": 0.02}],
    "torque": [{"name": "load", "body": "bull", "torque": -1000.0}],
    "preload": {"torque": 100.0, "reference": "A",
                "pattern": [{"spring": "worm_a", "torque": 1.0},
                            {"spring": "worm_b", "torque": -1.0}]},
}


# ----------------------------------------------------------------------------- the model

class Shape:
    """Mesh stiffness shape k^(theta), mean 1."""

    def __init__(self, spec):
        kind = spec.get("kind", "constant") if spec else "constant"
        self.kind = kind
        self.phase = float(spec.get("phase", 0.0)) if spec else 0.0
        if kind == "cosine":
            self.kappa = float(spec["kappa"])
        elif kind == "rectangular":
            eps = float(spec["contact_ratio"])
            if "variation_pp" in spec:
                v = float(spec["variation_pp"]) / 100.0
                self.kd, self.ks = 1.0 + v * (2.0 - eps), 1.0 - v * (eps - 1.0)
            elif "stiffness_ratio" in spec:
                r = float(spec["stiffness_ratio"])
                self.kd = 1.0 / ((eps - 1.0) + (2.0 - eps) * r)   # mean (eps-1) kd + (2-eps) r kd = 1
                self.ks = r * self.kd
            else:
                raise ValueError("rectangular shape needs variation_pp or stiffness_ratio here")
            self.eps = eps
        elif kind != "constant":
            raise ValueError(f"shape {kind} not supported by the reference")

    @property
    def piecewise(self):
        return self.kind in ("rectangular", "constant")

    def eval(self, theta):
        if self.kind == "cosine":
            return 1.0 + self.kappa * math.cos(theta + self.phase)
        if self.kind == "rectangular":
            # psi in [-pi, pi): distance to the centre of the double-contact zone at -phi
            psi = (theta + self.phase + math.pi) % (2.0 * math.pi) - math.pi
            return self.kd if abs(psi) < math.pi * (self.eps - 1.0) else self.ks
        return 1.0

    def switch_thetas(self):
        """Mesh angles (mod 2 pi) where a rectangular shape switches."""
        if self.kind != "rectangular":
            return []
        h = math.pi * (self.eps - 1.0)
        return [-self.phase - h, -self.phase + h]


def refine_qep(Kr, Cr, lam, iters=6):
    """Refine an eigenvalue of (lam^2 + lam Cr + Kr) v = 0 (from the state matrix, whose
    eigenvalues carry absolute errors ~ eps |Kr|, large for the slow modes' real parts):
    inverse iteration on v, lam from the quadratic v^T (lam^2 + lam Cr + Kr) v = 0 (the
    matrices are symmetric, so the two-sided functional uses v^T, not v^H)."""
    n = Kr.shape[0]
    eye = np.eye(n)
    _, _, vh = np.linalg.svd(lam * lam * eye + lam * Cr + Kr)
    v = vh[-1].conj()
    for _ in range(iters):
        a, b, c = v @ v, v @ Cr @ v, v @ Kr @ v
        roots = np.roots([a, b, c])
        lam = roots[np.argmin(np.abs(roots - lam))]
        Q = lam * lam * eye + lam * Cr + Kr
        try:
            w = np.linalg.solve(Q, v)
        except np.linalg.LinAlgError:
            break
        if not np.all(np.isfinite(w)):
            break
        v = w / np.linalg.norm(w)
    return complex(lam)


class Train:
    def __init__(self, name, tr):
        self.name = name
        self.body_names = [b["name"] for b in tr["body"]]
        idx = {n: i for i, n in enumerate(self.body_names)}
        n = len(self.body_names)
        self.n = n
        self.I = np.array([float(b["inertia"]) for b in tr["body"]])
        self.M = np.diag(self.I)
        self.input = idx[tr.get("input", tr["mesh"][0]["pinion"])]
        self.speed_rpm = tr.get("speed_rpm")
        # meshes
        self.meshes = []
        for m in tr["mesh"]:
            p, g = idx[m["pinion"]], idx[m["gear"]]
            zp, zg = int(m["pinion_teeth"]), int(m["gear_teeth"])
            if "module_mm" in m:
                ca = math.cos(math.radians(float(m.get("pressure_angle_deg", 20.0))))
                rp = 0.5e-3 * float(m["module_mm"]) * zp * ca
                rg = 0.5e-3 * float(m["module_mm"]) * zg * ca
            else:
                rp = 1e-3 * float(m["pinion_base_radius_mm"])
                rg = 1e-3 * float(m["gear_base_radius_mm"])
            s = 1.0 if m.get("flank", "right") == "right" else -1.0
            if "phase" in m:
                gamma = float(m["phase"])
            elif "placement_deg" in m:
                gamma = (zg * float(m["placement_deg"]) / 360.0 + float(m.get("flank_offset", 0.0))) % 1.0
            else:
                gamma = 0.0
            kbar = float(m["mesh_stiffness"])
            me = self.I[p] * self.I[g] / (self.I[p] * rg ** 2 + self.I[g] * rp ** 2)
            gv = np.zeros(n)
            gv[p] += s * rp
            gv[g] -= s * rg
            self.meshes.append(dict(
                name=m["name"], p=p, g=g, zp=zp, zg=zg, rp=rp, rg=rg, s=s, gamma=gamma,
                kbar=kbar, shape=Shape(m.get("stiffness")), zeta=float(m["damping_ratio"]),
                c=2.0 * float(m["damping_ratio"]) * math.sqrt(kbar * me), me=me, vec=gv,
                ste=[(int(h["order"]), float(h["amplitude"]), float(h.get("phase", 0.0)))
                     for h in m.get("ste", [])],
                clearance=2.0 * float(m.get("backlash", 0.0))))
        # springs
        self.springs = []
        for sp in tr.get("spring", []):
            a_name, b_name = sp["between"]
            if a_name == "ground":
                a_name, b_name = b_name, a_name
            a = idx[a_name]
            b = None if b_name == "ground" else idx[b_name]
            d = np.zeros(n)
            d[a] += 1.0
            if b is not None:
                d[b] -= 1.0
            k = float(sp["stiffness"])
            ir = self.I[a] if b is None else self.I[a] * self.I[b] / (self.I[a] + self.I[b])
            c = float(sp["damping"]) if "damping" in sp else 2.0 * float(sp["damping_ratio"]) * math.sqrt(k * ir)
            self.springs.append(dict(name=sp["name"], a=a, b=b, k=k, c=c, vec=d))
        # kinematics: exact speed ratios by propagation
        rho = [None] * n
        rho[self.input] = Fraction(1)
        changed = True
        while changed:
            changed = False
            for m in self.meshes:
                for fr, to, zf, zt in ((m["p"], m["g"], m["zp"], m["zg"]), (m["g"], m["p"], m["zg"], m["zp"])):
                    if rho[fr] is not None and rho[to] is None:
                        rho[to] = rho[fr] * zf / zt
                        changed = True
            for sp in self.springs:
                if sp["b"] is not None:
                    for x, y in ((sp["a"], sp["b"]), (sp["b"], sp["a"])):
                        if rho[x] is not None and rho[y] is None:
                            rho[y] = rho[x]
                            changed = True
        self.rho = rho
        cyc = [m["zp"] * rho[m["p"]] for m in self.meshes]   # mesh cycles per input revolution
        lcm_den = 1
        gcd_num = 0
        for c in cyc:
            lcm_den = lcm_den * c.denominator // math.gcd(lcm_den, c.denominator)
            gcd_num = math.gcd(gcd_num, c.numerator)
        self.period_revs = Fraction(lcm_den, gcd_num)
        for m, c in zip(self.meshes, cyc):
            m["cycles_per_rev"] = c
            k = self.period_revs * c
            assert k.denominator == 1
            m["cycles_per_period"] = int(k)
        # matrices
        self.C = np.zeros((n, n))
        self.Ks = np.zeros((n, n))
        for sp in self.springs:
            self.C += sp["c"] * np.outer(sp["vec"], sp["vec"])
            self.Ks += sp["k"] * np.outer(sp["vec"], sp["vec"])
        for m in self.meshes:
            self.C += m["c"] * np.outer(m["vec"], m["vec"])
        self.Kbar = self.Ks + sum(m["kbar"] * np.outer(m["vec"], m["vec"]) for m in self.meshes)
        self.T = np.zeros(n)
        for t in tr.get("torque", []):
            self.T[idx[t["body"]]] += float(t["torque"])
        # free rotation: no grounded spring -> z = speed ratios (K z = C z = 0)
        grounded = any(sp["b"] is None for sp in self.springs)
        if grounded:
            self.z = None
            self.V = np.diag(1.0 / np.sqrt(self.I))          # q = V y, V^T M V = 1
        else:
            z = np.array([float(r) for r in rho])
            assert np.linalg.norm(self.Kbar @ z) < 1e-9 * np.linalg.norm(self.Kbar) * np.linalg.norm(z)
            self.z = z
            w = np.sqrt(self.I) * z                            # M^(1/2) z
            u, _, _ = np.linalg.svd(w.reshape(-1, 1))
            comp = u[:, 1:]                                    # orthonormal complement of M^(1/2) z
            self.V = comp / np.sqrt(self.I)[:, None]
        # pre-load pattern
        self.preload = None
        pl = tr.get("preload")
        if pl:
            pat = np.zeros(n)
            for e in pl["pattern"]:
                if "body" in e:
                    pat[idx[e["body"]]] += float(e["torque"])
                else:
                    sp = next(s for s in self.springs if s["name"] == e["spring"])
                    pat[sp["a"]] += float(e["torque"])     # k (d.q - delta) -> +k delta d
                    if sp["b"] is not None:
                        pat[sp["b"]] -= float(e["torque"])
            ref = None
            if pl.get("reference"):
                ref = [m["name"] for m in self.meshes].index(pl["reference"])
                f = self.closed_forces(pat)[ref]
                pat = pat / (self.meshes[ref]["rp"] * f)
            self.preload = dict(P=float(pl["torque"]), pattern=pat, reference=ref)

    # -- statics ------------------------------------------------------------------------
    def solve_static(self, K, rhs):
        if self.z is None:
            return np.linalg.solve(K, rhs)
        n = self.n
        mz = self.M @ self.z
        A = np.zeros((n + 1, n + 1))
        A[:n, :n] = K
        A[:n, n] = mz
        A[n, :n] = mz
        x = np.linalg.solve(A, np.append(rhs, 0.0))
        return x[:n]

    def closed_forces(self, rhs):
        q = self.solve_static(self.Kbar, rhs)
        return np.array([m["kbar"] * m["vec"] @ q for m in self.meshes])

    def constant_torque(self, P):
        q = self.T.copy()
        if self.preload is not None:
            q = q + P * self.preload["pattern"]
        return q

    def statics(self):
        P = self.preload["P"] if self.preload else 0.0
        rhs = self.constant_torque(P)
        if self.z is not None:
            net = self.z @ rhs
            assert abs(net) <= 1e-9 * np.sum(np.abs(self.z * rhs)), net
        q = self.solve_static(self.Kbar, rhs)
        u = np.array([m["vec"] @ q for m in self.meshes])
        F = np.array([m["kbar"] for m in self.meshes]) * u
        state = ["contact" if x >= 0 else "not_contact" for x in u]
        f_pre = self.closed_forces(P * self.preload["pattern"]) if self.preload else np.zeros(len(self.meshes))
        f_load = self.closed_forces(self.T)
        release = []
        for a, b in zip(f_pre, f_load):
            release.append(dict(preload_force=float(a), load_force=float(b),
                                factor=(float(-a / b) if b != 0.0 else None)))
        return dict(q=q.tolist(), deflection=u.tolist(), force=F.tolist(), state=state,
                    all_in_contact=bool(np.all(u >= 0)), release=release)

    # -- modes ----------------------------------------------------------------------------
    def modes(self):
        w2, vec = sla.eigh(self.Kbar, self.M)                # v^T M v = 1
        keep = [i for i in range(self.n) if abs(w2[i]) > RIGID_TOL * abs(w2).max()]
        if self.z is None:
            assert len(keep) == self.n
        else:
            assert len(keep) == self.n - 1
        m0 = self.meshes[0]
        omega_ref = math.sqrt(m0["kbar"] / m0["me"])
        out = []
        for i in keep:
            v = vec[:, i].copy()
            if v[np.argmax(np.abs(v))] < 0:
                v = -v
            w = math.sqrt(w2[i])
            strain = 0.5 * w2[i]                              # (1/2) v^T K v with v^T M v = 1
            out.append(dict(
                frequency_hz=w / (2 * math.pi), omega=w / omega_ref, shape=v.tolist(),
                mesh_deflection=[float(m["vec"] @ v) for m in self.meshes],
                mesh_energy=[0.5 * m["kbar"] * float(m["vec"] @ v) ** 2 / strain for m in self.meshes],
                spring_energy=[0.5 * s["k"] * float(s["vec"] @ v) ** 2 / strain for s in self.springs],
                body_energy=(self.I * v * v).tolist()))
        # clusters of (near-)equal frequencies: shapes there are not unique
        cl = 0
        for k, md in enumerate(out):
            if k > 0 and md["frequency_hz"] - out[k - 1]["frequency_hz"] > 1e-6 * md["frequency_hz"]:
                cl += 1
            md["cluster"] = cl
        # modal damping: eigenvalues of the damped state matrix at mean stiffness
        r = self.V.shape[1]
        A = np.zeros((2 * r, 2 * r))
        A[:r, r:] = np.eye(r)
        A[r:, :r] = -self.V.T @ self.Kbar @ self.V
        A[r:, r:] = -self.V.T @ self.C @ self.V
        lam = np.linalg.eigvals(A)
        up = sorted([l for l in lam if l.imag > 0], key=abs)
        assert len(up) == len(out), "an overdamped mode"
        Kr = self.V.T @ self.Kbar @ self.V
        Cr = self.V.T @ self.C @ self.V
        for md, l0 in zip(out, up):
            l = refine_qep(Kr, Cr, l0)
            md["damped_eigenvalue"] = [l.real, l.imag]
            md["damped_eigenvalue_unrefined"] = [l0.real, l0.imag]
            md["modal_damping_ratio"] = -l.real / abs(l)
            md["damped_frequency_hz"] = l.imag / (2 * math.pi)
        return out, omega_ref

    # -- time-varying parts ---------------------------------------------------------------
    def mesh_omega(self, m, rpm):
        return float(m["cycles_per_rev"]) * rpm * 2.0 * math.pi / 60.0

    def period(self, rpm):
        return float(self.period_revs) * 60.0 / rpm

    def k_at(self, m, rpm, t):
        th = self.mesh_omega(m, rpm) * t - 2.0 * math.pi * m["gamma"]
        return m["kbar"] * m["shape"].eval(th)

    def ste(self, m, rpm, t):
        w = self.mesh_omega(m, rpm)
        th = w * t - 2.0 * math.pi * m["gamma"]
        e = ed = 0.0
        for n_, a, psi in m["ste"]:
            e += a * math.sin(n_ * th + psi)
            ed += a * n_ * w * math.cos(n_ * th + psi)
        return e, ed

    def K_at(self, rpm, t):
        K = self.Ks.copy()
        for m in self.meshes:
            K += self.k_at(m, rpm, t) * np.outer(m["vec"], m["vec"])
        return K

    def piecewise(self):
        return all(m["shape"].piecewise for m in self.meshes)

    def switch_times(self, rpm):
        """Sorted stiffness switching instants in [0, T] (with 0 and T)."""
        T = self.period(rpm)
        ts = {0.0, T}
        for m in self.meshes:
            w = self.mesh_omega(m, rpm)
            for th0 in m["shape"].switch_thetas():
                # w t - 2 pi gamma = th0 + 2 pi j
                base = (th0 + 2.0 * math.pi * m["gamma"]) / w
                step = 2.0 * math.pi / w
                j0 = math.floor(-base / step) - 1
                for j in range(j0, j0 + m["cycles_per_period"] + 3):
                    t = base + j * step
                    if 0.0 < t < T:
                        ts.add(t)
        ts = sorted(ts)
        # merge instants closer than rounding
        out = [ts[0]]
        for t in ts[1:]:
            if t - out[-1] > 1e-13 * T:
                out.append(t)
            else:
                out[-1] = t if t == T else out[-1]
        out[-1] = T
        return out

    def state_matrix(self, K):
        r = self.V.shape[1]
        A = np.zeros((2 * r, 2 * r))
        A[:r, r:] = np.eye(r)
        A[r:, :r] = -self.V.T @ K @ self.V
        A[r:, r:] = -self.V.T @ self.C @ self.V
        return A

    def log_liouville(self, rpm):
        """log det Phi(T) = -T tr(V^T C V) (= -T tr(M^-1 C) without a free rotation)."""
        return float(-self.period(rpm) * np.trace(self.V.T @ self.C @ self.V))


def load(name):
    if name == "dual_pinion":
        return Train(name, DUAL_PINION_TRAIN), {"note": "dual_pinion.toml's [drive] converted by hand (DUAL_PINION_TRAIN in the script)"}
    with open(ROOT / "reports" / "cases" / f"{name}.toml", "rb") as f:
        case = tomllib.load(f)
    return Train(name, case["train"]), {}


# ----------------------------------------------------------------------------- Floquet

def monodromy_expm(tr, rpm):
    """Exact monodromy of a piecewise-constant train: product of expm over the segments."""
    ts = tr.switch_times(rpm)
    r2 = 2 * tr.V.shape[1]
    phi = np.eye(r2)
    for a, b in zip(ts[:-1], ts[1:]):
        A = tr.state_matrix(tr.K_at(rpm, 0.5 * (a + b)))
        phi = sla.expm(A * (b - a)) @ phi
    return phi, len(ts) - 1


def monodromy_dop853(tr, rpm):
    """DOP853 (rtol = atol = 1e-12) on the matrix ODE; restarted at every stiffness switch of
    a piecewise-constant train (K held at the segment's value), over the whole period
    otherwise."""
    r2 = 2 * tr.V.shape[1]
    T = tr.period(rpm)
    pw = tr.piecewise()
    ts = tr.switch_times(rpm) if pw else [0.0, T]
    phi = np.eye(r2)
    nfev = 0
    for a, b in zip(ts[:-1], ts[1:]):
        if pw:
            A = tr.state_matrix(tr.K_at(rpm, 0.5 * (a + b)))
            f = lambda t, y, A=A: (A @ y.reshape(r2, r2)).ravel()
        else:
            f = lambda t, y: (tr.state_matrix(tr.K_at(rpm, t)) @ y.reshape(r2, r2)).ravel()
        sol = solve_ivp(f, (a, b), phi.ravel(), method="DOP853", rtol=RTOL, atol=ATOL)
        assert sol.success, sol.message
        nfev += sol.nfev
        phi = sol.y[:, -1].reshape(r2, r2)
    return phi, nfev


def monodromy_magnus(tr, rpm, steps):
    """4th-order Magnus (two Gauss points) with `steps` equal steps over the period."""
    T = tr.period(rpm)
    h = T / steps
    c1, c2 = 0.5 - math.sqrt(3) / 6, 0.5 + math.sqrt(3) / 6
    r2 = 2 * tr.V.shape[1]
    phi = np.eye(r2)
    for k in range(steps):
        t = k * h
        A1 = tr.state_matrix(tr.K_at(rpm, t + c1 * h))
        A2 = tr.state_matrix(tr.K_at(rpm, t + c2 * h))
        om = 0.5 * h * (A1 + A2) + (math.sqrt(3) / 12) * h * h * (A2 @ A1 - A1 @ A2)
        phi = sla.expm(om) @ phi
    return phi


def multipliers(phi):
    mu = np.linalg.eigvals(phi)
    mu = sorted(mu, key=lambda z: (-abs(z), -z.imag))
    return mu


def max_omega(tr):
    w2 = sla.eigh(tr.Kbar, tr.M, eigvals_only=True)
    return math.sqrt(max(w2))


def floquet_point(tr, rpm):
    T = tr.period(rpm)
    res = dict(rpm=rpm, period_s=T)
    t0 = time.time()
    phi_d, nfev = monodromy_dop853(tr, rpm)
    res["dop853_seconds"] = time.time() - t0
    res["dop853_nfev"] = nfev
    if tr.piecewise():
        phi_e, nseg = monodromy_expm(tr, rpm)
        res["method"] = "expm product over the piecewise-constant segments (exact); DOP853 segment-wise as the check"
        res["segments"] = nseg
        phi, phi_check = phi_e, phi_d
    else:
        # Magnus 4th order with N and 2N steps, Richardson extrapolation (error ~ h^6)
        n = max(MAGNUS_STEPS, int(math.ceil(24.0 * max_omega(tr) * T / (2 * math.pi))))
        p1 = monodromy_magnus(tr, rpm, n)
        p2 = monodromy_magnus(tr, rpm, 2 * n)
        phi_m = (16.0 * p2 - p1) / 15.0
        res["method"] = "DOP853 over the period (smooth meshes); 4th-order Magnus with Richardson extrapolation as the check"
        res["magnus_steps"] = [n, 2 * n]
        res["magnus_richardson_change"] = float(np.abs(p2 - phi_m).max() / np.abs(phi_m).max())
        phi, phi_check = phi_d, phi_m
    mu = multipliers(phi)
    mu_c = multipliers(phi_check)
    scale = max(abs(mu[0]), 1e-300)
    res["multipliers"] = [[float(z.real), float(z.imag)] for z in mu]
    res["moduli"] = [float(abs(z)) for z in mu]
    res["spectral_radius"] = float(abs(mu[0]))
    res["check_spectral_radius"] = float(abs(mu_c[0]))
    res["check_spectral_radius_rel_diff"] = float(abs(abs(mu[0]) - abs(mu_c[0])) / scale)
    res["check_monodromy_max_abs_diff_rel"] = float(np.abs(phi - phi_check).max() / np.abs(phi).max())
    # multiplier-by-multiplier difference relative to rho (nearest-neighbour matching)
    used = set()
    worst = 0.0
    for z in mu:
        j = min((j for j in range(len(mu_c)) if j not in used), key=lambda j: abs(mu_c[j] - z))
        used.add(j)
        worst = max(worst, abs(mu_c[j] - z) / scale)
    res["check_multipliers_max_diff_over_rho"] = float(worst)
    # Liouville: sum log|mu| = -T tr(Cr); only where the smallest multiplier is resolved
    # (well above rounding of the largest), else the product is rounding.
    log_det = float(sum(math.log(abs(z)) for z in mu)) if min(abs(z) for z in mu) > 0 else None
    res["log_det_phi"] = log_det
    res["liouville_log_det"] = tr.log_liouville(rpm)
    resolved = min(abs(z) for z in mu) > 1e-8 * abs(mu[0])
    res["liouville_resolved"] = bool(resolved)
    res["liouville_log_diff"] = (float(abs(log_det - res["liouville_log_det"])) if resolved else None)
    res["free_rotation_excluded"] = tr.z is not None
    return res


# ----------------------------------------------------------------------------- forced response

def ste_columns(tr, rpm):
    """Harmonics of the STE forcing: list of (frequency, mesh index, amplitude, beta) with
    e_m = A sin(W t + beta), beta = psi - 2 pi n gamma_m."""
    out = []
    for mi, m in enumerate(tr.meshes):
        w = tr.mesh_omega(m, rpm)
        for n_, a, psi in m["ste"]:
            out.append((n_ * w, mi, a, psi - 2 * math.pi * n_ * m["gamma"]))
    return out


def aug_matrix(tr, rpm, kvals, qconst, with_ste):
    """Augmented generator [[A, B], [0, W]] on a segment with mesh stiffnesses kvals: state
    [y, y', 1, cos W1 t, sin W1 t, ...]; the forcing V^T Q(t) = B z(t) exactly."""
    r = tr.V.shape[1]
    harm = ste_columns(tr, rpm) if with_ste else []
    nz = 1 + 2 * len(harm)
    K = tr.Ks.copy()
    for m, k in zip(tr.meshes, kvals):
        K += k * np.outer(m["vec"], m["vec"])
    G = np.zeros((2 * r + nz, 2 * r + nz))
    G[:2 * r, :2 * r] = tr.state_matrix(K)
    G[r:2 * r, 2 * r] = tr.V.T @ qconst
    for j, (W, mi, a, beta) in enumerate(harm):
        m = tr.meshes[mi]
        ic, is_ = 2 * r + 1 + 2 * j, 2 * r + 2 + 2 * j
        # k e = k a (cos(beta) sin Wt + sin(beta) cos Wt); c e' = c a W (cos(beta) cos Wt - sin(beta) sin Wt)
        vg = tr.V.T @ m["vec"]
        G[r:2 * r, ic] += vg * (kvals[mi] * a * math.sin(beta) + m["c"] * a * W * math.cos(beta))
        G[r:2 * r, is_] += vg * (kvals[mi] * a * math.cos(beta) - m["c"] * a * W * math.sin(beta))
        G[ic, is_] = -W      # (cos Wt)' = -W sin Wt
        G[is_, ic] = W
    z0 = np.zeros(nz)
    z0[0] = 1.0
    z0[1::2] = 1.0
    return G, z0


def mesh_forces(tr, rpm, t, y, yd, kvals, with_ste):
    """F_m = k_m (g.V y - e_m) + c_m (g.V y' - e_m')."""
    F = []
    for m, k in zip(tr.meshes, kvals):
        gv = tr.V.T @ m["vec"]
        e, ed = tr.ste(m, rpm, t) if with_ste else (0.0, 0.0)
        F.append(k * (gv @ y - e) + m["c"] * (gv @ yd - ed))
    return np.array(F)


class ExpmResponse:
    """Periodic response with every mesh closed, exact on piecewise-constant meshes."""

    def __init__(self, tr, rpm, qconst, with_ste):
        self.tr, self.rpm, self.with_ste = tr, rpm, with_ste
        self.ts = tr.switch_times(rpm)
        r = tr.V.shape[1]
        self.r = r
        self.segs = []
        for a, b in zip(self.ts[:-1], self.ts[1:]):
            mid = 0.5 * (a + b)
            kv = [tr.k_at(m, rpm, mid) for m in tr.meshes]
            G, z0 = aug_matrix(tr, rpm, kv, qconst, with_ste)
            self.segs.append((a, b, kv, G))
        nz = len(z0)
        big = np.eye(2 * r + nz)
        for a, b, kv, G in self.segs:
            big = sla.expm(G * (b - a)) @ big
        phi = big[:2 * r, :2 * r]
        xp = big[:2 * r, 2 * r:] @ z0
        x0 = np.linalg.solve(np.eye(2 * r) - phi, xp)
        self.x0 = np.concatenate([x0, z0])
        # states at the segment starts
        self.starts = []
        x = self.x0.copy()
        for a, b, kv, G in self.segs:
            self.starts.append(x.copy())
            x = sla.expm(G * (b - a)) @ x
        self.periodicity = float(np.abs(x[:2 * r] - x0).max() / max(np.abs(x0).max(), 1e-300))

    def sample(self, total):
        T = self.ts[-1]
        out_t, out_F, out_seg = [], [], []
        for k, (a, b, kv, G) in enumerate(self.segs):
            n = max(8, int(math.ceil(total * (b - a) / T)))
            h = (b - a) / n
            E = sla.expm(G * h)
            x = self.starts[k].copy()
            for i in range(n + 1):
                t = a + i * h if i < n else b
                out_t.append(t)
                out_F.append(mesh_forces(self.tr, self.rpm, t, x[:self.r], x[self.r:2 * self.r], kv, self.with_ste))
                out_seg.append(k)
                x = E @ x
        return np.array(out_t), np.array(out_F), np.array(out_seg)

    def forces_at(self, k, t):
        a, b, kv, G = self.segs[k]
        x = sla.expm(G * (t - a)) @ self.starts[k]
        return mesh_forces(self.tr, self.rpm, t, x[:self.r], x[self.r:2 * self.r], kv, self.with_ste)


class Dop853Response:
    """Periodic response with every mesh closed by DOP853 (rtol = atol = 1e-12), restarted
    at every stiffness switch of a piecewise-constant train; dense output for evaluation."""

    def __init__(self, tr, rpm, qconst, with_ste):
        self.tr, self.rpm, self.with_ste = tr, rpm, with_ste
        T = tr.period(rpm)
        self.pw = tr.piecewise()
        self.ts = tr.switch_times(rpm) if self.pw else [0.0, T]
        r = tr.V.shape[1]
        self.r = r
        harm = ste_columns(tr, rpm) if with_ste else []
        vq = tr.V.T @ qconst

        def forcing(t, kv):
            f = vq.copy()
            for mi, m in enumerate(tr.meshes):
                e, ed = tr.ste(m, rpm, t) if with_ste else (0.0, 0.0)
                if e != 0.0 or ed != 0.0:
                    f += (tr.V.T @ m["vec"]) * (kv[mi] * e + m["c"] * ed)
            return f

        def rhs_factory(a, b):
            if self.pw:
                mid = 0.5 * (a + b)
                kv = [tr.k_at(m, rpm, mid) for m in tr.meshes]
                A = tr.state_matrix(tr.K_at(rpm, mid))
                return (lambda t, x: A @ x + np.concatenate([np.zeros(r), forcing(t, kv)])), (lambda t: kv)
            def f(t, x):
                kv = [tr.k_at(m, rpm, t) for m in tr.meshes]
                return tr.state_matrix(tr.K_at(rpm, t)) @ x + np.concatenate([np.zeros(r), forcing(t, kv)])
            return f, (lambda t: [tr.k_at(m, rpm, t) for m in tr.meshes])

        self.rhs = [rhs_factory(a, b) for a, b in zip(self.ts[:-1], self.ts[1:])]
        phi, _ = monodromy_dop853(tr, rpm)

        # The response is linear in the forcing and far from O(1) (rad, rad/s scaled by
        # M^(1/2)): absolute tolerances per component scaled to its size, so that rtol = atol
        # = 1e-12 mean 1e-12 of the solution. Size: the static response to the constant
        # torques plus that to each STE harmonic's k e term, velocities x the fastest
        # forcing or modal frequency.
        Kr = tr.V.T @ tr.Kbar @ tr.V
        size = np.abs(np.linalg.solve(Kr, vq))
        wmax = max([w for w, *_ in harm] + [math.sqrt(np.linalg.eigvalsh(Kr).max())])
        for w, mi, a, beta in harm:
            m = tr.meshes[mi]
            size = size + np.abs(np.linalg.solve(Kr, (tr.V.T @ m["vec"]) * m["kbar"] * a))
        ymax = max(size.max(), 1e-300)
        self.atol = ATOL * np.concatenate([np.full(r, ymax), np.full(r, ymax * wmax)])

        def run(x0, dense):
            x = x0
            sols = []
            for (a, b), (f, _) in zip(zip(self.ts[:-1], self.ts[1:]), self.rhs):
                s = solve_ivp(f, (a, b), x, method="DOP853", rtol=RTOL, atol=self.atol, dense_output=dense)
                assert s.success, s.message
                sols.append(s)
                x = s.y[:, -1]
            return x, sols

        xp, _ = run(np.zeros(2 * r), False)
        x0 = np.linalg.solve(np.eye(2 * r) - phi, xp)
        xT, self.sols = run(x0, True)
        self.periodicity = float(np.abs(xT - x0).max() / max(np.abs(x0).max(), 1e-300))

    def sample(self, total):
        T = self.ts[-1]
        out_t, out_F, out_seg = [], [], []
        for k, ((a, b), s) in enumerate(zip(zip(self.ts[:-1], self.ts[1:]), self.sols)):
            n = max(8, int(math.ceil(total * (b - a) / T)))
            tt = np.linspace(a, b, n + 1)
            X = s.sol(tt)
            kvf = self.rhs[k][1]
            for i, t in enumerate(tt):
                out_t.append(t)
                out_F.append(mesh_forces(self.tr, self.rpm, t, X[:self.r, i], X[self.r:, i], kvf(t), self.with_ste))
                out_seg.append(k)
        return np.array(out_t), np.array(out_F), np.array(out_seg)

    def forces_at(self, k, t):
        x = self.sols[k].sol(t)
        return mesh_forces(self.tr, self.rpm, t, x[:self.r], x[self.r:], self.rhs[k][1](t), self.with_ste)


CANDIDATE_WINDOW = 1e-2       # refine every local extreme sample within this of the best
MAX_CANDIDATES = 40
SAMPLES_PER_OSCILLATION = 64  # and at least this many per period of the fastest mode


def refine_extreme(v, t, seg, ts, T, fun_at, n_samp):
    """The largest value of a piecewise-smooth function from its samples v (at t, in
    segments seg of the breakpoints ts): every local maximum sample within CANDIDATE_WINDOW
    (relative) of the best is refined by bounded Brent within its segment, +-1.5 sample
    spacings. Returns (value, t, sampled value, segment)."""
    ok = np.isfinite(v)
    if not ok.any():
        return None
    i_best = int(np.argmax(np.where(ok, v, -np.inf)))
    vmax = v[i_best]
    cut = vmax - CANDIDATE_WINDOW * max(abs(vmax), 1e-300)
    cand = [i for i in range(len(v)) if ok[i] and v[i] >= cut
            and (i == 0 or not ok[i - 1] or v[i] >= v[i - 1])
            and (i == len(v) - 1 or not ok[i + 1] or v[i] >= v[i + 1])]
    cand = sorted(cand, key=lambda i: -v[i])[:MAX_CANDIDATES]
    h = 1.5 * T / n_samp
    best = (float(vmax), float(t[i_best]), float(vmax), int(seg[i_best]))
    for i in cand:
        k = int(seg[i])
        lo, hi = max(ts[k], t[i] - h), min(ts[k + 1], t[i] + h)
        if hi <= lo:
            continue
        opt = minimize_scalar(lambda x: -fun_at(k, x), bounds=(lo, hi), method="bounded",
                              options={"xatol": 1e-13 * T, "maxiter": 200})
        if -opt.fun > best[0]:
            best = (float(-opt.fun), float(opt.x), float(vmax), k)
    return best


def samples_for(tr, rpm):
    """Samples per period: SAMPLES, or SAMPLES_PER_OSCILLATION per period of the fastest
    mode if that is more."""
    return max(SAMPLES, int(math.ceil(SAMPLES_PER_OSCILLATION * max_omega(tr) * tr.period(rpm) / (2 * math.pi))))


def required_preload(tr, rpm, solver):
    """F_m(t) = F0_m(t) + P s_m(t) with every mesh closed: per mesh the lower bound
    max_{s>0} -F0/s and upper bound min_{s<0} -F0/s over the period, and the extremes of F_m
    at the case's P, from SAMPLES samples refined by `refine_extreme`."""
    P = tr.preload["P"] if tr.preload else 0.0
    T = tr.period(rpm)
    r0 = solver(tr, rpm, tr.T, True)                      # load + STE, no pre-load
    n_samp = samples_for(tr, rpm)
    t, F0, seg = r0.sample(n_samp)
    res = dict(rpm=rpm, samples=int(len(t)), periodicity_residual_load=r0.periodicity)
    if tr.preload is None:
        rs, S = None, np.zeros_like(F0)
    else:
        rs = solver(tr, rpm, tr.preload["pattern"], False)     # unit pre-load, no STE
        res["periodicity_residual_preload"] = rs.periodicity
        t2, S, _ = rs.sample(n_samp)
        assert np.array_equal(t, t2)

    def force(k, x, mi):
        f = r0.forces_at(k, x)[mi]
        return f + P * rs.forces_at(k, x)[mi] if rs is not None else f

    Fc = F0 + P * S
    fmin, fmax, tmin, tmax, smin, smax = [], [], [], [], [], []
    for mi in range(len(tr.meshes)):
        hi_ = refine_extreme(Fc[:, mi], t, seg, r0.ts, T, lambda k, x: force(k, x, mi), n_samp)
        lo_ = refine_extreme(-Fc[:, mi], t, seg, r0.ts, T, lambda k, x: -force(k, x, mi), n_samp)
        fmax.append(hi_[0]); tmax.append(hi_[1]); smax.append(hi_[2])
        fmin.append(-lo_[0]); tmin.append(lo_[1]); smin.append(-lo_[2])
    res["force_min_N"], res["force_max_N"] = fmin, fmax
    res["force_min_t_s"], res["force_max_t_s"] = tmin, tmax
    res["force_min_sampled_N"], res["force_max_sampled_N"] = smin, smax
    if tr.preload is None:
        return res
    meshes = []
    empty = []
    for mi, m in enumerate(tr.meshes):
        d = dict(mesh=m["name"], s_min=float(S[:, mi].min()), s_max=float(S[:, mi].max()))
        # Where s_m crosses zero continuously (inside a segment) at t*, -F0/s runs to +-inf on
        # either side: with F0(t*) < 0 no pre-load keeps the mesh closed there (the feasible
        # set is empty); with F0(t*) > 0 the crossing bounds nothing.
        crossings = []
        sm = S[:, mi]
        for i in range(len(t) - 1):
            if seg[i] == seg[i + 1] and t[i + 1] > t[i] and sm[i] * sm[i + 1] < 0:
                k = int(seg[i])
                tz = brentq(lambda x: rs.forces_at(k, x)[mi], t[i], t[i + 1], xtol=1e-15 * T, rtol=1e-15)
                f0 = float(r0.forces_at(k, tz)[mi])
                crossings.append(dict(t_s=float(tz), t_over_period=float(tz / T), f0_N=f0))
        d["s_zero_crossings"] = crossings
        if any(c["f0_N"] < 0 for c in crossings):
            empty.append(m["name"])
        for kind, sign in (("lower", 1.0), ("upper", -1.0)):
            mask = sign * S[:, mi] > 0
            if not mask.any():
                d[kind] = None
                continue
            # maximise sign * (-F0/s) over the samples with sign * s > 0
            v = np.where(mask, sign * (-F0[:, mi] / np.where(mask, S[:, mi], 1.0)), -np.inf)

            def fun(k, x, mi=mi, sign=sign):
                s_ = rs.forces_at(k, x)[mi]
                if sign * s_ <= 0:
                    return -np.inf
                return sign * (-r0.forces_at(k, x)[mi] / s_)

            val, tb, sampled, k = refine_extreme(v, t, seg, r0.ts, T, fun, n_samp)
            d[kind] = dict(sampled=sign * sampled, refined=sign * val, t_s=tb, t_over_period=tb / T,
                           segment=[r0.ts[k], r0.ts[k + 1]])
        meshes.append(d)
    res["meshes"] = meshes
    if empty:
        res["required_preload_Nm"] = None
        res["upper_bound_Nm"] = None
        res["feasible"] = False
        res["empty_reason"] = (f"s crosses zero where F0 < 0 on mesh(es) {', '.join(empty)}: "
                               "no pre-load keeps every mesh closed at this speed")
        return res
    lows = [d["lower"]["refined"] for d in meshes if d["lower"]]
    ups = [d["upper"]["refined"] for d in meshes if d["upper"]]
    res["required_preload_Nm"] = max(lows) if lows else None
    res["upper_bound_Nm"] = min(ups) if ups else None
    res["feasible"] = (res["upper_bound_Nm"] is None or res["required_preload_Nm"] is None
                       or res["required_preload_Nm"] <= res["upper_bound_Nm"])
    if not res["feasible"]:
        res["empty_reason"] = "the largest lower bound exceeds the smallest upper bound"
    return res


# ----------------------------------------------------------------------------- main

def frac(f):
    return {"num": f.numerator, "den": f.denominator}


def case_summary(tr):
    return dict(
        bodies=[dict(name=n, inertia=float(i), speed_ratio=frac(r))
                for n, i, r in zip(tr.body_names, tr.I, tr.rho)],
        input=tr.body_names[tr.input],
        period_revs=frac(tr.period_revs),
        free_rotation=(tr.z.tolist() if tr.z is not None else None),
        meshes=[dict(name=m["name"], r_p=m["rp"], r_g=m["rg"], flank_sign=m["s"], phase=m["gamma"],
                     stiffness_mean=m["kbar"], damping=m["c"], equivalent_mass=m["me"],
                     cycles_per_rev=frac(m["cycles_per_rev"]),
                     cycles_per_period=m["cycles_per_period"],
                     shape=({"kind": "rectangular", "k_double": m["shape"].kd, "k_single": m["shape"].ks,
                             "contact_ratio": m["shape"].eps} if m["shape"].kind == "rectangular"
                            else {"kind": m["shape"].kind}))
                for m in tr.meshes],
        springs=[dict(name=s["name"], stiffness=s["k"], damping=s["c"]) for s in tr.springs],
        preload=(None if tr.preload is None else dict(
            magnitude=tr.preload["P"], pattern=tr.preload["pattern"].tolist(),
            reference=(tr.meshes[tr.preload["reference"]]["name"] if tr.preload["reference"] is not None else None))),
        mass=tr.I.tolist(), damping_matrix=tr.C.tolist(), mean_stiffness_matrix=tr.Kbar.tolist(),
        constant_torque=tr.constant_torque(tr.preload["P"] if tr.preload else 0.0).tolist(),
    )


def run_case(name, only_fast=False):
    tr, note = load(name)
    out = dict(note=note.get("note", f"reports/cases/{name}.toml [train]"))
    out["model"] = case_summary(tr)
    out["statics"] = tr.statics()
    modes, omega_ref = tr.modes()
    out["omega_ref"] = omega_ref
    out["modes"] = modes
    fl = []
    for rpm in SPEEDS[name]:
        t0 = time.time()
        fl.append(floquet_point(tr, rpm))
        print(f"  {name} floquet {rpm} rpm: rho {fl[-1]['spectral_radius']:.15g}  check diff "
              f"{fl[-1]['check_spectral_radius_rel_diff']:.2e}  {time.time() - t0:.1f} s", file=sys.stderr)
    out["floquet"] = fl
    if name in LONG_PERIOD_SPEEDS:
        out["floquet_long_period"] = run_long_period(name, tr)
    out["preload"] = run_preload(name, tr)
    return out


def run_long_period(name, tr=None):
    if tr is None:
        tr, _ = load(name)
    fl = []
    for rpm in LONG_PERIOD_SPEEDS[name]:
        t0 = time.time()
        fl.append(floquet_point(tr, rpm))
        print(f"  {name} floquet (long period) {rpm} rpm: rho {fl[-1]['spectral_radius']:.15g}  check diff "
              f"{fl[-1]['check_spectral_radius_rel_diff']:.2e}  {time.time() - t0:.1f} s", file=sys.stderr)
    return fl


def run_preload(name, tr=None):
    if tr is None:
        tr, _ = load(name)
    pre = []
    for rpm in SPEEDS[name]:
        t0 = time.time()
        if tr.piecewise():
            a = required_preload(tr, rpm, ExpmResponse)
            a["method"] = "exact expm flow of the augmented system (stiffness segments, STE harmonics as states)"
            b = required_preload(tr, rpm, Dop853Response)
            a["check_method"] = "DOP853 rtol = atol = 1e-12 restarted at every switch, dense output"
            a["check"] = {k: b[k] for k in ("required_preload_Nm", "upper_bound_Nm", "feasible", "force_min_N",
                                            "force_max_N", "periodicity_residual_load") if k in b}
        else:
            a = required_preload(tr, rpm, Dop853Response)
            a["method"] = "DOP853 rtol = atol = 1e-12 over the period, dense output"
            global RTOL, ATOL
            keep = (RTOL, ATOL)
            RTOL = ATOL = 1e-10
            try:
                b = required_preload(tr, rpm, Dop853Response)
            finally:
                RTOL, ATOL = keep
            a["check_method"] = "the same at rtol = atol = 1e-10 (tolerance sensitivity)"
            a["check"] = {k: b[k] for k in ("required_preload_Nm", "upper_bound_Nm", "feasible", "force_min_N",
                                            "force_max_N", "periodicity_residual_load") if k in b}
        pre.append(a)
        print(f"  {name} preload {rpm} rpm: {a.get('required_preload_Nm')} check "
              f"{a['check'].get('required_preload_Nm')}  {time.time() - t0:.1f} s", file=sys.stderr)
    return pre


def main():
    names = sys.argv[1:] or CASES
    result = dict(
        source="tests/reference/train_reference.py",
        script_version=SCRIPT_VERSION,
        numpy=np.__version__, scipy=scipy.__version__, python=sys.version.split()[0],
        settings=dict(dop853_rtol=RTOL, dop853_atol=ATOL, samples_per_period_min=SAMPLES,
                      samples_per_fastest_oscillation=SAMPLES_PER_OSCILLATION, candidate_window=CANDIDATE_WINDOW,
                      magnus_min_steps=MAGNUS_STEPS, rigid_tolerance=RIGID_TOL),
        how=dict(
            kinematics="exact fractions: rho_g = rho_p Z_p / Z_g, shafts equal; period = lcm(den c_m) / gcd(num c_m) input revolutions, c_m = Z_p rho_p",
            statics="mean stiffness, every mesh closed: Kbar q = T + P p (free train: [K Mz; (Mz)^T 0]); contact = every u_m >= 0; release factor = -F_pre / F_load (closed meshes)",
            modes="scipy.linalg.eigh(Kbar, M), M-normalised, sign: largest |component| > 0; free rotation left out; energies = fractions of v^T Kbar v (strain) and v^T M v (kinetic)",
            modal_damping="eigenvalues lambda of [[0, 1], [-Kr, -Cr]] (reduced, V^T M V = 1) at mean stiffness, upper half-plane, ascending |lambda|: zeta = -Re lambda / |lambda|",
            floquet="monodromy of the reduced first-order system over the common period; piecewise meshes: expm product (exact) vs DOP853 restarted at every switch; smooth meshes: DOP853 vs 4th-order Magnus + Richardson",
            preload="periodic response with every mesh closed, F_m = F0_m + P s_m; required = max over meshes of max_{s>0} -F0/s, upper bound = min_{s<0} -F0/s; samples then bounded Brent refinement",
        ),
        cases={},
    )
    out_path = Path(__file__).with_name("train_reference.json")
    if out_path.exists() and sys.argv[1:]:
        result["cases"] = json.loads(out_path.read_text())["cases"]
    if names == ["--preload-only"]:
        # the pre-load section only; everything else kept from the file
        for name in CASES:
            print(f"{name} ...", file=sys.stderr)
            result["cases"][name]["preload"] = run_preload(name)
        out_path.write_text(json.dumps(result, indent=1) + "\n")
        return
    if names == ["--long-period-only"]:
        # the long-period Floquet points only; everything else kept from the file
        for name in LONG_PERIOD_SPEEDS:
            print(f"{name} ...", file=sys.stderr)
            result["cases"][name]["floquet_long_period"] = run_long_period(name)
        out_path.write_text(json.dumps(result, indent=1) + "\n")
        return
    if names == ["--static-only"]:
        # model, statics and modes only (fast); Floquet and pre-load kept from the file
        for name in CASES:
            tr, _ = load(name)
            c = result["cases"][name]
            c["model"] = case_summary(tr)
            c["statics"] = tr.statics()
            c["modes"], c["omega_ref"] = tr.modes()
        out_path.write_text(json.dumps(result, indent=1) + "\n")
        return
    for name in names:
        t0 = time.time()
        print(f"{name} ...", file=sys.stderr)
        result["cases"][name] = run_case(name)
        print(f"{name}: {time.time() - t0:.1f} s", file=sys.stderr)
    out_path.write_text(json.dumps(result, indent=1) + "\n")


if __name__ == "__main__":
    main()
