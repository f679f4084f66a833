//! Forced periodic response of the whole drive with both meshes in contact, and pre-load
//! sizing from superposition (docs/theory.md §5, issue 12).
//!
//! With both meshes in working-flank contact the drive is the linear periodic system
//! `M q'' + C q' + K(t) q = Q(t)` of [`strutt_model::drive`], and its forcing is linear in
//! the pre-load torque T_pre:
//!
//! ```text
//! Q(t) = T_pre Q_pre + Q_0(t),   Q_pre = (k_w δ_A, −k_w δ_B, 0) per N m of pre-load,
//! Q_0(t) = (0, 0, −T_L) + Σ_c g_c (k_c(t) e_c(t) + c_m e_c'(t))      (load and STE)
//! ```
//!
//! The periodic response over one mesh period T is found exactly (no transient run): with
//! y = (q, q'), y' = A(t) y + b(t), the monodromy Φ = Φ(T) and the particular solution
//! y_p(T) from y_p(0) = 0, the periodic initial state is
//! `y₀ = (I − Φ)⁻¹ y_p(T)`. Φ's six columns and the particular solutions of the two forcing
//! parts are integrated together with the workspace's classic RK4 ([`strutt_ode::Rk4`]) on
//! one 48-dimensional system, split at the breaks of rectangular stiffness waves. The mesh
//! forces then superpose:
//!
//! ```text
//! F_c(t) = F_c⁰(t) + T_pre s_c(t),   u_c(t) = u_c⁰(t) + T_pre v_c(t)
//! ```
//!
//! and the pre-load that keeps mesh c closed over the period is
//! `max_t [−F_c⁰(t) / s_c(t)]` (force criterion, F_c ≥ 0) and `max_t [−u_c⁰(t) / v_c(t)]`
//! (deflection criterion u_c ≥ 0, the contact condition of the nonlinear model); the required
//! pre-load is the larger over both meshes and both criteria. The maxima over t are
//! located on the RK4 grid and refined by golden-section search on the RK4 sub-step from
//! the preceding grid point (the same fourth-order accuracy between grid points).
//!
//! Step size: h ω_max = `wh` (default 0.05), ω_max = sqrt(λ_max(M⁻¹K_max)) with K_max the
//! stiffness at the upper bound of every mesh; at least 64 steps per period.

// Small dense vectors and matrices indexed as in the formulas.
#![allow(clippy::needless_range_loop)]

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use strutt_model::System;
use strutt_model::drive::{DOF, DriveModel, M3, STATE, V3, dot, jacobi3, mesh_vectors};
use strutt_ode::Rk4;

/// Arcseconds per radian.
pub const ARCSEC_PER_RAD: f64 = 180.0 / PI * 3600.0;

/// Errors of the drive forced-response solvers.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DriveForcedError {
    /// Invalid option or input.
    #[error("invalid `{field}` = {value}: must be {allowed}")]
    Invalid {
        /// Option name.
        field: &'static str,
        /// Value as written.
        value: String,
        /// Allowed range.
        allowed: String,
    },
    /// The periodic solve failed (I − Φ singular: a multiplier at 1, or a non-finite state).
    #[error("periodic solve failed at {rpm} rpm: {what}")]
    Numerical {
        /// Pinion speed.
        rpm: f64,
        /// What failed.
        what: String,
    },
}

/// Options of the periodic solve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PeriodicOptions {
    /// RK4 step as h ω_max (default 0.05).
    pub wh: f64,
    /// Fixed number of RK4 steps per mesh period (overrides `wh`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub steps: Option<usize>,
}

impl Default for PeriodicOptions {
    fn default() -> Self {
        PeriodicOptions {
            wh: 0.05,
            steps: None,
        }
    }
}

impl PeriodicOptions {
    /// The step of speed sweeps (`strutt preload`, `margin`, `frc`): h ω_max = 0.1; the test
    /// `sweep_step_agrees_with_default` holds it to 1e-8 relative of the default step.
    pub fn sweep() -> Self {
        PeriodicOptions {
            wh: 0.1,
            steps: None,
        }
    }

    /// Validate.
    pub fn validate(&self) -> Result<(), DriveForcedError> {
        if !(self.wh.is_finite() && self.wh > 0.0 && self.wh <= 1.0) {
            return Err(DriveForcedError::Invalid {
                field: "wh",
                value: format!("{}", self.wh),
                allowed: "in (0, 1]".into(),
            });
        }
        if let Some(n) = self.steps
            && !(16..=50_000_000).contains(&n)
        {
            return Err(DriveForcedError::Invalid {
                field: "steps",
                value: format!("{n}"),
                allowed: "in [16, 50000000]".into(),
            });
        }
        Ok(())
    }
}

/// The linear drive with both meshes (those present) in contact at one pinion speed.
#[derive(Debug, Clone)]
pub struct DriveLinear<'a> {
    /// The model.
    pub model: &'a DriveModel,
    /// Pinion speed (rpm).
    pub rpm: f64,
    /// Mesh circular frequency ω_e (rad/s).
    pub we: f64,
    minv: V3,
    c: M3,
    g: [V3; 2],
    present: [bool; 2],
    /// Q_pre: generalised force per N m of pre-load torque.
    pub q_pre: V3,
    /// Pre-load (N m) included in the load/STE part Q_0 (0 for the superposition split; the
    /// direct solve of a given pre-load puts it here).
    pub direct_preload: f64,
}

impl<'a> DriveLinear<'a> {
    /// The linear drive at `rpm` (> 0).
    pub fn new(model: &'a DriveModel, rpm: f64) -> Result<Self, DriveForcedError> {
        Self::with_engaged(model, rpm, [true, true])
    }

    /// The linear drive at `rpm` with only the meshes of `engaged` carrying stiffness,
    /// damping and STE (an open mesh contributes nothing; its pinion hangs on its worm).
    pub fn with_engaged(
        model: &'a DriveModel,
        rpm: f64,
        engaged: [bool; 2],
    ) -> Result<Self, DriveForcedError> {
        if !(rpm.is_finite() && rpm > 0.0) {
            return Err(DriveForcedError::Invalid {
                field: "rpm",
                value: format!("{rpm}"),
                allowed: "finite and > 0".into(),
            });
        }
        let present = [
            model.meshes[0].is_some() && engaged[0],
            model.meshes[1].is_some() && engaged[1],
        ];
        let kw = model.worm_stiffness;
        let mut q_pre = [0.0; 3];
        let fpre = 1.0 / model.r_p;
        for (c, m) in model.meshes.iter().enumerate() {
            if let Some(m) = m {
                // δ_c = F_pre (1/k_m,c + r_p²/k_w) / r_p (drive.rs statics), per N m.
                let d = fpre * (1.0 / m.stiffness_mean + model.r_p * model.r_p / kw) / model.r_p;
                q_pre[c] = if c == 0 { kw * d } else { -kw * d };
            }
        }
        Ok(DriveLinear {
            model,
            rpm,
            we: model.pinion_teeth as f64 * rpm * 2.0 * PI / 60.0,
            minv: model.inertia.map(|i| 1.0 / i),
            c: model.damping(present),
            g: mesh_vectors(model.r_p, model.r_g),
            present,
            q_pre,
            direct_preload: 0.0,
        })
    }

    /// Mesh period T = 2π/ω_e (s).
    pub fn period(&self) -> f64 {
        2.0 * PI / self.we
    }

    /// Meshes present.
    pub fn present(&self) -> [bool; 2] {
        self.present
    }

    /// k_c(t) (N/m) of mesh c (0 if absent).
    #[inline]
    pub fn mesh_k(&self, c: usize, t: f64) -> f64 {
        match &self.model.meshes[c] {
            Some(m) if self.present[c] => {
                m.stiffness_mean
                    * m.shape
                        .eval(self.we * t - 2.0 * PI * self.model.phase_of(c))
            }
            _ => 0.0,
        }
    }

    /// STE (e_c, e_c') at t.
    #[inline]
    pub fn ste(&self, c: usize, t: f64) -> (f64, f64) {
        self.model.ste(c, self.rpm, t)
    }

    /// Mesh damping c_m of mesh c (0 if absent).
    #[inline]
    pub fn mesh_c(&self, c: usize) -> f64 {
        self.model.meshes[c].as_ref().map_or(0.0, |m| m.damping)
    }

    /// K(t) and the load/STE forcing Q_0(t).
    #[inline]
    fn k_and_q0(&self, t: f64) -> (M3, V3) {
        let m = self.model;
        let mut k = [[0.0; 3]; 3];
        k[0][0] = m.worm_stiffness;
        k[1][1] = m.worm_stiffness;
        let dp = self.direct_preload;
        let mut q = [dp * self.q_pre[0], dp * self.q_pre[1], -m.load_torque];
        for c in 0..2 {
            if !self.present[c] {
                continue;
            }
            let kc = self.mesh_k(c, t);
            let g = &self.g[c];
            for i in 0..3 {
                for j in 0..3 {
                    k[i][j] += kc * g[i] * g[j];
                }
            }
            let (e, de) = self.ste(c, t);
            let f = kc * e + self.mesh_c(c) * de;
            for i in 0..3 {
                q[i] += g[i] * f;
            }
        }
        (k, q)
    }

    #[inline]
    fn accel(&self, k: &M3, q: &[f64], v: &[f64], f: &V3, out: &mut [f64]) {
        for i in 0..DOF {
            let mut s = f[i];
            for j in 0..DOF {
                s -= k[i][j] * q[j] + self.c[i][j] * v[j];
            }
            out[i] = s * self.minv[i];
        }
    }

    /// Largest undamped natural frequency over the period (rad/s), with every mesh at the
    /// upper bound of its stiffness.
    pub fn omega_max(&self) -> f64 {
        let m = self.model;
        let mut k = [[0.0; 3]; 3];
        k[0][0] = m.worm_stiffness;
        k[1][1] = m.worm_stiffness;
        for c in 0..2 {
            if let (Some(mc), true) = (&m.meshes[c], self.present[c]) {
                let kc = mc.stiffness_mean * mc.shape.bounds().1.max(0.0);
                for i in 0..3 {
                    for j in 0..3 {
                        k[i][j] += kc * self.g[c][i] * self.g[c][j];
                    }
                }
            }
        }
        let sq = m.inertia.map(f64::sqrt);
        let mut kh = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                kh[i][j] = k[i][j] / (sq[i] * sq[j]);
            }
        }
        let (l, _) = jacobi3(&kh);
        l.iter().copied().fold(0.0, f64::max).sqrt()
    }

    /// Segment breaks of one period (s): 0, the rectangular-wave breaks of each mesh, T.
    pub fn breaks(&self) -> Vec<f64> {
        let t = self.period();
        let mut b = vec![0.0, t];
        for c in 0..2 {
            if let Some(m) = &self.model.meshes[c]
                && self.present[c]
                && let Some(p) = m.shape.pieces()
            {
                for &th in &p.breaks {
                    // θ = ω_e t − 2πγ_c ≡ th (mod 2π)
                    let tt = ((th + 2.0 * PI * self.model.phase_of(c)) / self.we).rem_euclid(t);
                    if tt > 1e-12 * t && tt < t * (1.0 - 1e-12) {
                        b.push(tt);
                    }
                }
            }
        }
        b.sort_by(|x, y| x.total_cmp(y));
        b.dedup_by(|x, y| (*x - *y).abs() <= 1e-12 * t);
        b
    }

    /// Time grid over one period (segment breaks on the grid).
    pub fn grid(&self, opts: &PeriodicOptions) -> Vec<f64> {
        let t = self.period();
        // Steps resolve the fastest free vibration and the highest excitation harmonic
        // j_max ω_e (ω_e T = 2π): n ≥ max(ω_max, j_max ω_e) T / wh, at least 64.
        let n_total = opts
            .steps
            .unwrap_or_else(|| {
                let exc = crate::drive_contact::excitation_order(self.model) * 2.0 * PI;
                ((self.omega_max() * t).max(exc) / opts.wh).ceil() as usize
            })
            .max(if opts.steps.is_some() { 1 } else { 64 });
        let b = self.breaks();
        let mut grid = vec![0.0];
        for w in b.windows(2) {
            let n = ((n_total as f64 * (w[1] - w[0]) / t).round() as usize).max(1);
            let h = (w[1] - w[0]) / n as f64;
            for i in 1..n {
                grid.push(w[0] + i as f64 * h);
            }
            grid.push(w[1]);
        }
        grid
    }

    /// Mesh forces of the pre-load part (s_c, per N m) and of the load/STE part (F_c⁰), and
    /// the deflections (v_c per N m, u_c⁰), at t from the two states.
    #[inline]
    pub fn parts(&self, t: f64, y_pre: &[f64], y_0: &[f64]) -> PartValues {
        let mut p = PartValues::default();
        for c in 0..2 {
            if !self.present[c] {
                continue;
            }
            let g = &self.g[c];
            let k = self.mesh_k(c, t);
            let cm = self.mesh_c(c);
            let (e, de) = self.ste(c, t);
            let v = g[0] * y_pre[0] + g[1] * y_pre[1] + g[2] * y_pre[2];
            let vd = g[0] * y_pre[3] + g[1] * y_pre[4] + g[2] * y_pre[5];
            let u = g[0] * y_0[0] + g[1] * y_0[1] + g[2] * y_0[2] - e;
            let ud = g[0] * y_0[3] + g[1] * y_0[4] + g[2] * y_0[5] - de;
            p.s[c] = k * v + cm * vd;
            p.v[c] = v;
            p.f0[c] = k * u + cm * ud;
            p.u0[c] = u;
        }
        p.phi_g = [y_pre[2], y_0[2]];
        p
    }
}

/// Superposition parts at one instant (see [`DriveLinear::parts`]).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PartValues {
    /// s_c: mesh force per N m of pre-load (N/(N m)).
    pub s: [f64; 2],
    /// v_c: mesh deflection per N m of pre-load (m/(N m)).
    pub v: [f64; 2],
    /// F_c⁰: mesh force with no pre-load (N).
    pub f0: [f64; 2],
    /// u_c⁰: mesh deflection with no pre-load (m).
    pub u0: [f64; 2],
    /// φ_G per N m of pre-load and with no pre-load (rad).
    pub phi_g: [f64; 2],
}

impl PartValues {
    /// Mesh forces at pre-load `tp`.
    pub fn force(&self, tp: f64) -> [f64; 2] {
        [self.f0[0] + tp * self.s[0], self.f0[1] + tp * self.s[1]]
    }
    /// Mesh deflections at pre-load `tp`.
    pub fn deflection(&self, tp: f64) -> [f64; 2] {
        [self.u0[0] + tp * self.v[0], self.u0[1] + tp * self.v[1]]
    }
    /// Bull-gear rotation at pre-load `tp` (rad).
    pub fn phi_g(&self, tp: f64) -> f64 {
        self.phi_g[1] + tp * self.phi_g[0]
    }
}

/// Φ columns, the pre-load particular solution and the load/STE particular solution.
struct Augmented<'a, 'b> {
    lin: &'b DriveLinear<'a>,
}

const AUG: usize = STATE * (STATE + 2);

impl System<AUG> for Augmented<'_, '_> {
    fn period(&self) -> f64 {
        self.lin.period()
    }
    #[inline]
    fn rhs(&self, t: f64, y: &[f64; AUG], dy: &mut [f64; AUG]) {
        let (k, q0) = self.lin.k_and_q0(t);
        for b in 0..STATE + 2 {
            let o = b * STATE;
            let f = if b < STATE {
                [0.0; 3]
            } else if b == STATE {
                self.lin.q_pre
            } else {
                q0
            };
            dy[o..o + DOF].copy_from_slice(&y[o + DOF..o + STATE]);
            let (qs, vs) = y[o..o + STATE].split_at(DOF);
            let mut a = [0.0; DOF];
            self.lin.accel(&k, qs, vs, &f, &mut a);
            dy[o + DOF..o + STATE].copy_from_slice(&a);
        }
    }
    fn jacobian(&self, _t: f64, _y: &[f64; AUG], jac: &mut [[f64; AUG]; AUG]) {
        // Not used: fixed-step integration of a linear system.
        for r in jac.iter_mut() {
            r.fill(0.0);
        }
    }
}

/// The two particular solutions (pre-load part, load/STE part): y ∈ R¹².
struct Pair<'a, 'b> {
    lin: &'b DriveLinear<'a>,
}

/// State of [`Pair`]: (y_pre, y_0).
pub const PAIR: usize = 2 * STATE;

impl System<PAIR> for Pair<'_, '_> {
    fn period(&self) -> f64 {
        self.lin.period()
    }
    #[inline]
    fn rhs(&self, t: f64, y: &[f64; PAIR], dy: &mut [f64; PAIR]) {
        let (k, q0) = self.lin.k_and_q0(t);
        for b in 0..2 {
            let o = b * STATE;
            let f = if b == 0 { self.lin.q_pre } else { q0 };
            dy[o..o + DOF].copy_from_slice(&y[o + DOF..o + STATE]);
            let (qs, vs) = y[o..o + STATE].split_at(DOF);
            let mut a = [0.0; DOF];
            self.lin.accel(&k, qs, vs, &f, &mut a);
            dy[o + DOF..o + STATE].copy_from_slice(&a);
        }
    }
    fn jacobian(&self, _t: f64, _y: &[f64; PAIR], jac: &mut [[f64; PAIR]; PAIR]) {
        for r in jac.iter_mut() {
            r.fill(0.0);
        }
    }
}

/// Solve the 6×6 system a x = b by Gaussian elimination with partial pivoting.
pub(crate) fn solve6(a: &[[f64; STATE]; STATE], b: &[f64; STATE]) -> Option<[f64; STATE]> {
    let mut m = *a;
    let mut x = *b;
    let scale = a.iter().flatten().map(|v| v.abs()).fold(0.0, f64::max);
    for k in 0..STATE {
        let p = (k..STATE).max_by(|&i, &j| m[i][k].abs().total_cmp(&m[j][k].abs()))?;
        if m[p][k].abs() <= 1e-14 * scale {
            return None;
        }
        m.swap(p, k);
        x.swap(p, k);
        for i in k + 1..STATE {
            let f = m[i][k] / m[k][k];
            for j in k..STATE {
                m[i][j] -= f * m[k][j];
            }
            x[i] -= f * x[k];
        }
    }
    for k in (0..STATE).rev() {
        let mut s = x[k];
        for j in k + 1..STATE {
            s -= m[k][j] * x[j];
        }
        x[k] = s / m[k][k];
    }
    Some(x)
}

/// The periodic orbit of both superposition parts over one mesh period.
#[derive(Debug, Clone)]
pub struct PeriodicParts<'a> {
    /// The linear drive.
    pub lin: DriveLinear<'a>,
    /// Time grid t_0 = 0 … t_n = T (s).
    pub t: Vec<f64>,
    /// States (y_pre, y_0) on the grid.
    pub y: Vec<[f64; PAIR]>,
    /// Monodromy Φ(T) of y = (q, q').
    pub phi: [[f64; STATE]; STATE],
    /// Superposition values on the grid.
    pub parts: Vec<PartValues>,
    /// Closure check: ‖y(T) − y(0)‖ / ‖y(0)‖ (max norms) after integrating one period from
    /// the periodic state (rounding level when the solve is right).
    pub closure: f64,
}

/// The periodic orbit of the two superposition parts at `rpm`.
pub fn periodic_parts<'a>(
    model: &'a DriveModel,
    rpm: f64,
    opts: &PeriodicOptions,
) -> Result<PeriodicParts<'a>, DriveForcedError> {
    periodic_parts_direct(model, rpm, opts, 0.0)
}

/// As [`periodic_parts`], with `direct_preload` N m of pre-load put into the load/STE part
/// (so that `f0`/`u0` are the forces/deflections at that pre-load from one direct solve).
pub fn periodic_parts_direct<'a>(
    model: &'a DriveModel,
    rpm: f64,
    opts: &PeriodicOptions,
    direct_preload: f64,
) -> Result<PeriodicParts<'a>, DriveForcedError> {
    periodic_parts_in(model, rpm, opts, direct_preload, [true, true])
}

/// As [`periodic_parts_direct`], with only the meshes of `engaged` in contact (the static
/// contact state of a drive whose pre-load is too small for its load).
pub fn periodic_parts_in<'a>(
    model: &'a DriveModel,
    rpm: f64,
    opts: &PeriodicOptions,
    direct_preload: f64,
    engaged: [bool; 2],
) -> Result<PeriodicParts<'a>, DriveForcedError> {
    opts.validate()?;
    let mut lin = DriveLinear::with_engaged(model, rpm, engaged)?;
    lin.direct_preload = direct_preload;
    let grid = lin.grid(opts);
    let aug = Augmented { lin: &lin };
    let mut y = [0.0; AUG];
    for i in 0..STATE {
        y[i * STATE + i] = 1.0;
    }
    let mut out = [0.0; AUG];
    for w in grid.windows(2) {
        Rk4::step(&aug, w[0], &y, w[1] - w[0], &mut out);
        y = out;
    }
    let mut phi = [[0.0; STATE]; STATE];
    for (col, ph) in (0..STATE).map(|c| (c, &y[c * STATE..(c + 1) * STATE])) {
        for r in 0..STATE {
            phi[r][col] = ph[r];
        }
    }
    let mut ia = [[0.0; STATE]; STATE];
    for r in 0..STATE {
        for c in 0..STATE {
            ia[r][c] = if r == c { 1.0 } else { 0.0 } - phi[r][c];
        }
    }
    let fail = |what: &str| DriveForcedError::Numerical {
        rpm,
        what: what.into(),
    };
    let mut y0 = [0.0; PAIR];
    for b in 0..2 {
        let o = (STATE + b) * STATE;
        let mut yp = [0.0; STATE];
        yp.copy_from_slice(&y[o..o + STATE]);
        let s = solve6(&ia, &yp)
            .ok_or_else(|| fail("I − Φ is singular (a Floquet multiplier at +1)"))?;
        y0[b * STATE..(b + 1) * STATE].copy_from_slice(&s);
    }
    if y0.iter().any(|v| !v.is_finite()) {
        return Err(fail("non-finite periodic state"));
    }
    let pair = Pair { lin: &lin };
    let mut ys = Vec::with_capacity(grid.len());
    let mut cur = y0;
    ys.push(cur);
    let mut o2 = [0.0; PAIR];
    for w in grid.windows(2) {
        Rk4::step(&pair, w[0], &cur, w[1] - w[0], &mut o2);
        cur = o2;
        ys.push(cur);
    }
    let mut num = 0.0f64;
    let mut den = 0.0f64;
    for b in 0..2 {
        for i in 0..STATE {
            let k = b * STATE + i;
            num = num.max((cur[k] - y0[k]).abs());
            den = den.max(y0[k].abs());
        }
    }
    let closure = if den > 0.0 { num / den } else { num };
    if !closure.is_finite() {
        return Err(fail("non-finite orbit"));
    }
    let parts = grid
        .iter()
        .zip(&ys)
        .map(|(&t, y)| lin.parts(t, &y[..STATE], &y[STATE..]))
        .collect();
    Ok(PeriodicParts {
        lin,
        t: grid,
        y: ys,
        phi,
        parts,
        closure,
    })
}

impl PeriodicParts<'_> {
    /// Superposition values at grid point k.
    pub fn at(&self, k: usize) -> PartValues {
        self.parts[k]
    }

    /// Superposition values at any t in [t_{k}, t_{k+1}] by the RK4 sub-step from grid
    /// point k (fourth-order accurate between grid points).
    pub fn at_time(&self, k: usize, t: f64) -> PartValues {
        let pair = Pair { lin: &self.lin };
        let mut out = [0.0; PAIR];
        Rk4::step(&pair, self.t[k], &self.y[k], t - self.t[k], &mut out);
        self.lin.parts(t, &out[..STATE], &out[STATE..])
    }

    /// Maximum over the period of `f(parts)`, located on the grid and refined by golden
    /// section on the interval of the two neighbouring steps. Returns (t, value).
    pub fn maximize(&self, f: impl Fn(&PartValues) -> f64) -> (f64, f64) {
        let n = self.t.len();
        let mut best = (0usize, f64::NEG_INFINITY);
        for k in 0..n {
            let v = f(&self.at(k));
            if v > best.1 {
                best = (k, v);
            }
        }
        let k = best.0;
        let km = if k == 0 { n - 2 } else { k - 1 };
        // Interval [t_{k−1}, t_{k+1}] with the sub-step from grid point k−1 (periodic wrap).
        let (t0, len) = if k == 0 || k == n - 1 {
            // Around t = 0 ≡ T: search [t_{n−2}, T] ∪ [0, t_1] separately.
            let a = self.golden(km, self.t[km], self.t[n - 1], &f);
            let b = self.golden(0, 0.0, self.t[1], &f);
            return if a.1 >= b.1 { a } else { b };
        } else {
            (self.t[km], self.t[k + 1] - self.t[km])
        };
        let r = self.golden(km, t0, t0 + len, &f);
        if r.1 >= best.1 {
            r
        } else {
            (self.t[k], best.1)
        }
    }

    fn golden(&self, k: usize, a: f64, b: f64, f: &impl Fn(&PartValues) -> f64) -> (f64, f64) {
        let g = 0.5 * (5f64.sqrt() - 1.0);
        let (mut a, mut b) = (a, b);
        let mut x1 = b - g * (b - a);
        let mut x2 = a + g * (b - a);
        let mut f1 = f(&self.at_time(k, x1));
        let mut f2 = f(&self.at_time(k, x2));
        for _ in 0..80 {
            if (b - a) <= 1e-15 * self.lin.period() {
                break;
            }
            if f1 < f2 {
                a = x1;
                x1 = x2;
                f1 = f2;
                x2 = a + g * (b - a);
                f2 = f(&self.at_time(k, x2));
            } else {
                b = x2;
                x2 = x1;
                f2 = f1;
                x1 = b - g * (b - a);
                f1 = f(&self.at_time(k, x1));
            }
        }
        if f1 >= f2 { (x1, f1) } else { (x2, f2) }
    }

    /// Mean over the period of `f(parts)` by the trapezoidal rule on the grid.
    pub fn mean(&self, f: impl Fn(&PartValues) -> f64) -> f64 {
        let mut s = 0.0;
        for w in 0..self.t.len() - 1 {
            s += 0.5 * (f(&self.at(w)) + f(&self.at(w + 1))) * (self.t[w + 1] - self.t[w]);
        }
        s / self.lin.period()
    }

    /// Required pre-load (N m) from superposition and the feasible interval, see
    /// [`RequiredPreload`].
    pub fn required_preload(&self) -> RequiredPreload {
        RequiredPreload::from_parts(self.lin.rpm, self.lin.present(), &|f| self.maximize(f))
    }
}

/// (t, max_t f) over the period of a function of the superposition parts.
pub type PeriodMax<'a> = dyn Fn(&dyn Fn(&PartValues) -> f64) -> (f64, f64) + 'a;

/// Which contact criterion binds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Criterion {
    /// Mesh force F_c ≥ 0.
    Force,
    /// Mesh deflection u_c ≥ 0 (geometric contact).
    Deflection,
}

/// The pre-load needed at one speed (N m at each pinion).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RequiredPreload {
    /// Pinion speed (rpm).
    pub rpm: f64,
    /// max_t [−F_c⁰/s_c] per mesh (A, B) (N m): keeps F_c ≥ 0 (0 for an absent mesh).
    pub force: [f64; 2],
    /// max_t [−u_c⁰/v_c] per mesh (N m): keeps u_c ≥ 0.
    pub deflection: [f64; 2],
    /// Time in the mesh period (s) where the force criterion binds, per mesh.
    pub force_time: [f64; 2],
    /// Required pre-load: the largest of the four (N m).
    pub required: f64,
    /// Mesh that binds (0 = A, 1 = B).
    pub binding_mesh: usize,
    /// Criterion that binds.
    pub binding: Criterion,
    /// Whether a pre-load keeps both meshes closed at this speed: the feasible interval
    /// [`required`, `upper`] is not empty.
    pub sufficient_exists: bool,
    /// Upper end of the feasible interval (N m), when the response to the pre-load (s_c or
    /// v_c) is negative somewhere in the period (near a resonance): above it the pre-load
    /// itself opens the mesh there. Absent: no upper bound.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub upper: Option<f64>,
    /// Mesh and criterion of the upper bound.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub upper_binding: Option<(usize, Criterion)>,
}

impl RequiredPreload {
    /// The feasible interval from superposition at one speed. `max(f)` returns (t, max_t f)
    /// over the period (grid + refinement) of a function of the superposition parts.
    ///
    /// The pre-loads T with F_c⁰(t) + T s_c(t) ≥ 0 and u_c⁰(t) + T v_c(t) ≥ 0 at every t form
    /// an interval: where s_c > 0, T ≥ −F_c⁰/s_c; where s_c < 0, T ≤ −F_c⁰/s_c = F_c⁰/|s_c|
    /// (same for v_c, u_c⁰). So the lower end is max over {s_c > 0} of −F_c⁰/s_c, the upper
    /// end min over {s_c < 0} of −F_c⁰/s_c (none when s_c > 0 throughout), over both meshes
    /// and both criteria; empty when lower > upper (or unbounded below where F_c⁰ < 0 at a
    /// zero of s_c). The lower end is `required`.
    pub fn from_parts(rpm: f64, present: [bool; 2], max: &PeriodMax<'_>) -> RequiredPreload {
        let mut out = RequiredPreload {
            rpm,
            force: [0.0; 2],
            deflection: [0.0; 2],
            force_time: [0.0; 2],
            required: f64::NEG_INFINITY,
            binding_mesh: 0,
            binding: Criterion::Force,
            sufficient_exists: true,
            upper: None,
            upper_binding: None,
        };
        let mut upper = f64::INFINITY;
        for c in 0..2 {
            if !present[c] {
                continue;
            }
            // Lower ends (constraints where the response to the pre-load is positive).
            let (tf, rf) = max(&|p| {
                if p.s[c] > 0.0 {
                    -p.f0[c] / p.s[c]
                } else {
                    f64::NEG_INFINITY
                }
            });
            let (_, ru) = max(&|p| {
                if p.v[c] > 0.0 {
                    -p.u0[c] / p.v[c]
                } else {
                    f64::NEG_INFINITY
                }
            });
            out.force[c] = rf;
            out.force_time[c] = tf;
            out.deflection[c] = ru;
            // Upper ends (where it is negative): min of −F⁰/s = −max of F⁰/s.
            let (_, uf) = max(&|p| {
                if p.s[c] < 0.0 {
                    p.f0[c] / p.s[c]
                } else {
                    f64::NEG_INFINITY
                }
            });
            let (_, uu) = max(&|p| {
                if p.v[c] < 0.0 {
                    p.u0[c] / p.v[c]
                } else {
                    f64::NEG_INFINITY
                }
            });
            for (v, crit) in [(-uf, Criterion::Force), (-uu, Criterion::Deflection)] {
                if v < upper {
                    upper = v;
                    out.upper_binding = Some((c, crit));
                }
            }
        }
        out.choose_binding();
        if upper.is_finite() {
            out.upper = Some(upper);
        } else if upper == f64::NEG_INFINITY {
            out.upper = Some(f64::MIN);
        } else {
            out.upper_binding = None;
        }
        out.sufficient_exists = out.required.is_finite() && out.required <= upper;
        if !out.required.is_finite() {
            // No lower constraint anywhere cannot happen for a loaded drive (s_c > 0 on
            // average); an unbounded one (+∞) means no pre-load suffices.
            out.required = if out.required > 0.0 { f64::MAX } else { 0.0 };
            out.sufficient_exists &= out.required < f64::MAX;
        }
        out
    }

    /// Whether pre-load `tp` keeps both meshes closed (inside the feasible interval).
    pub fn feasible(&self, tp: f64) -> bool {
        self.sufficient_exists && tp >= self.required && self.upper.is_none_or(|u| tp <= u)
    }

    /// The required pre-load is the largest of the per-mesh, per-criterion values: set
    /// `required`, `binding_mesh` and `binding` from `force` and `deflection` (a value must
    /// exceed the current `required` to bind; ties keep mesh A and the force criterion).
    pub(crate) fn choose_binding(&mut self) {
        for c in 0..2 {
            for (v, crit) in [
                (self.force[c], Criterion::Force),
                (self.deflection[c], Criterion::Deflection),
            ] {
                if v > self.required {
                    self.required = v;
                    self.binding_mesh = c;
                    self.binding = crit;
                }
            }
        }
    }
}

/// Required pre-load at each speed (parallel over speeds, deterministic): harmonic balance
/// ([`crate::drive_hb`]) when every mesh stiffness is a finite Fourier series (cosine,
/// fourier), else the time-domain periodic solve with `opts`.
pub fn required_preload_sweep(
    model: &DriveModel,
    rpms: &[f64],
    opts: &PeriodicOptions,
) -> Result<Vec<RequiredPreload>, DriveForcedError> {
    if crate::drive_hb::applies(model) {
        return crate::drive_hb::required_preload_sweep_hb(model, rpms);
    }
    rpms.par_iter()
        .map(|&r| periodic_parts(model, r, opts).map(|p| p.required_preload()))
        .collect()
}

/// Statistics of one periodic quantity.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Stats {
    /// Minimum over the period (refined).
    pub min: f64,
    /// Mean over the period.
    pub mean: f64,
    /// Maximum over the period (refined).
    pub max: f64,
}

/// The forced periodic response of the drive at its pre-load, both meshes in contact.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DriveResponse {
    /// Pinion speed (rpm).
    pub rpm: f64,
    /// Mesh frequency (Hz).
    pub mesh_hz: f64,
    /// Pre-load torque used (N m).
    pub preload_torque: f64,
    /// Mesh forces F_A, F_B over the period (N).
    pub force: [Stats; 2],
    /// Static mesh forces at mean stiffness, both in contact (N).
    pub static_force: [f64; 2],
    /// Dynamic factor K_v = max F / static F of the loaded mesh ([`Self::loaded_mesh`]).
    pub dynamic_factor: f64,
    /// The mesh K_v refers to: the one with the larger static force ('A', or 'B' when the
    /// load torque is reversed far enough to open mesh A at rest).
    pub loaded_mesh: char,
    /// Bull-gear position error φ_G (arcsec) over the period (includes the static windup).
    pub position_error_arcsec: Stats,
    /// Its peak-to-peak (arcsec).
    pub position_error_ptp_arcsec: f64,
    /// Whether both meshes stay closed over the period (min F_c > 0 and min u_c > 0).
    pub both_closed: bool,
    /// Required pre-load at this speed (superposition).
    pub required: RequiredPreload,
    /// RK4 steps per period.
    pub steps: usize,
    /// Closure of the integrated orbit ‖y(T) − y(0)‖/‖y(0)‖ (check; ideally rounding).
    pub closure: f64,
    /// Spectral radius of the monodromy by Gelfand's formula (k = 2^40; < 1: the periodic
    /// orbit attracts). Matches the drive Floquet solver to 1e-8 (tested).
    pub spectral_radius_bound: f64,
    /// Meshes analysed in contact (A, B): the static contact state; an open mesh carries
    /// no stiffness, damping or STE and its force is 0.
    pub engaged: [bool; 2],
    /// Whether every mesh of the analysed state stays closed over the period (the linear
    /// orbit is then a valid orbit of the one-sided-contact drive, if stable).
    pub contact_kept: bool,
    /// Stability of this linear periodic orbit from the drive's Floquet multipliers
    /// ([`orbit_stability`]); set by [`drive_response`] (omitted when not computed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stability: Option<OrbitStability>,
}

/// Stability of the linear periodic orbit at one speed: the multipliers of the drive's
/// monodromy in the analysed contact state by `strutt_floquet::analyze_drive` (Taylor scheme,
/// tolerance 1e-10), with the error estimate δρ = ρ · max(1e-10, Liouville residual) (the
/// step tolerance, or the measured global error of det Φ when larger). Verdict: stable when ρ + δρ < 1, unstable
/// when ρ − δρ > 1, else marginal. Where the orbit is not stable it is not what the drive
/// does (a free vibration grows on it: parametric resonance), so its mesh forces and the
/// pre-load required to keep it closed are not claimed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OrbitStability {
    /// Pinion speed (rpm).
    pub rpm: f64,
    /// ρ = max |μ|.
    pub spectral_radius: f64,
    /// δρ, the error estimate of ρ.
    pub spectral_radius_error: f64,
    /// Verdict from ρ and δρ.
    pub verdict: strutt_floquet::Verdict,
    /// Instability type (flip, divergence, neimark_sacker; `None` — JSON "none" — unless the
    /// verdict is unstable).
    #[serde(with = "strutt_floquet::drive::drive_instability_field")]
    pub instability: Option<strutt_floquet::DriveInstability>,
    /// The tongue held responsible (not stable points).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tongue: Option<strutt_floquet::TongueLabel>,
    /// Natural frequencies (Hz) of the tongue's modes.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub tongue_modes_hz: Vec<f64>,
    /// Liouville residual of the monodromy.
    pub liouville_residual: f64,
}

impl OrbitStability {
    /// True unless the verdict is stable (marginal points count as not stable).
    pub fn unstable(&self) -> bool {
        self.verdict != strutt_floquet::Verdict::Stable
    }

    /// "parametric instability, flip, n = 1 primary tongue of mode 0 (128.0 Hz), ρ = 1.016".
    pub fn describe(&self) -> String {
        use strutt_floquet::{DriveInstability as D, TongueKind};
        let ty = match self.instability {
            None => "none",
            Some(D::Flip) => "flip",
            Some(D::Divergence) => "divergence",
            Some(D::NeimarkSacker) => "Neimark–Sacker",
        };
        let verdict = match self.verdict {
            strutt_floquet::Verdict::Stable => "stable",
            strutt_floquet::Verdict::Marginal => "marginal (|ρ − 1| ≤ δρ)",
            strutt_floquet::Verdict::Unstable => "parametric instability",
        };
        // "stable" alone when there is no instability (not "stable, none").
        let mut s = if self.instability.is_some() {
            format!("{verdict}, {ty}")
        } else {
            verdict.to_string()
        };
        if let Some(t) = &self.tongue {
            let hz: Vec<String> = self
                .tongue_modes_hz
                .iter()
                .map(|f| format!("{} Hz", strutt_model::view::sig4(*f)))
                .collect();
            let _ = std::fmt::Write::write_fmt(
                &mut s,
                format_args!(
                    ", n = {} {} tongue of mode{} {} ({})",
                    t.order,
                    match t.kind {
                        TongueKind::Primary => "primary",
                        TongueKind::Sum => "sum",
                    },
                    if t.modes.len() > 1 { "s" } else { "" },
                    t.modes
                        .iter()
                        .map(|m| m.to_string())
                        .collect::<Vec<_>>()
                        .join(" + "),
                    hz.join(" + ")
                ),
            );
        }
        let _ = std::fmt::Write::write_fmt(
            &mut s,
            format_args!(
                ", ρ = {} ± {}",
                strutt_model::view::sig4(self.spectral_radius),
                strutt_model::view::sig(self.spectral_radius_error, 2)
            ),
        );
        s
    }
}

/// Floquet stability of the linear periodic orbit at `rpm` with the meshes of `engaged`
/// in contact (see [`OrbitStability`]). Errors name the speed.
pub fn orbit_stability(
    model: &DriveModel,
    rpm: f64,
    engaged: [bool; 2],
) -> Result<OrbitStability, DriveForcedError> {
    use strutt_floquet::{FloquetOptions, Verdict, analyze_drive};
    if !(rpm.is_finite() && rpm > 0.0) {
        return Err(DriveForcedError::Invalid {
            field: "rpm",
            value: format!("{rpm}"),
            allowed: "finite and > 0".into(),
        });
    }
    let engaged = [
        engaged[0] && model.meshes[0].is_some(),
        engaged[1] && model.meshes[1].is_some(),
    ];
    let fail = |what: String| DriveForcedError::Numerical { rpm, what };
    let modes = model.modes(engaged);
    let omegas: Vec<f64> = modes.iter().map(|m| m.omega).collect();
    let sys = model.system(model.scales().omega_from_rpm(rpm), engaged);
    let tight = FloquetOptions::default();
    let r = analyze_drive(&sys, &omegas, &tight)
        .map_err(|e| fail(format!("Floquet multipliers of the linear orbit: {e}")))?;
    let rho = r.spectral_radius;
    // δρ = ρ · max(tolerance, Liouville residual): the Taylor steps hold their truncation to
    // the tolerance, and the Liouville residual is the measured global error of det Φ (the
    // product of all multipliers). A second solve at 1e3 × the tolerance changed ρ by
    // rounding only (2e-16 at 641 rpm) at twice the cost, so it is not made.
    let d_rho = rho * tight.tolerance.max(r.liouville_residual);
    if !(rho.is_finite() && d_rho.is_finite()) {
        return Err(fail("non-finite Floquet multipliers".into()));
    }
    if r.liouville_residual > 1e3 * tight.tolerance {
        return Err(fail(format!(
            "Liouville check of the monodromy failed: residual {:.2e} > {:.1e}",
            r.liouville_residual,
            1e3 * tight.tolerance
        )));
    }
    let verdict = if rho + d_rho < 1.0 {
        Verdict::Stable
    } else if rho - d_rho > 1.0 {
        Verdict::Unstable
    } else {
        Verdict::Marginal
    };
    let tongue = if verdict == Verdict::Stable {
        None
    } else {
        r.tongue.clone()
    };
    let tongue_modes_hz = tongue
        .as_ref()
        .map(|t| t.modes.iter().map(|&i| modes[i].frequency_hz).collect())
        .unwrap_or_default();
    Ok(OrbitStability {
        rpm,
        spectral_radius: rho,
        spectral_radius_error: d_rho,
        verdict,
        instability: if verdict == Verdict::Unstable {
            r.instability
        } else {
            None
        },
        tongue,
        tongue_modes_hz,
        liouville_residual: r.liouville_residual,
    })
}

/// The forced response of the drive at its pre-load in the contact state its statics give
/// (docs/theory.md §5, issue 11): both meshes when the pre-load holds the load, else the meshes
/// in contact at rest (an open mesh carries nothing). `required` is always the pre-load
/// that keeps both meshes closed, from the both-closed drive (superposition). The orbit's
/// Floquet stability is attached. Every error names the speed.
pub fn drive_response(
    model: &DriveModel,
    rpm: f64,
    opts: &PeriodicOptions,
) -> Result<DriveResponse, DriveForcedError> {
    let engaged = static_engaged(model);
    let pp = periodic_parts_in(model, rpm, opts, 0.0, engaged)?;
    let mut r = pp.response(model.preload_torque);
    if pp.lin.present != [model.meshes[0].is_some(), model.meshes[1].is_some()] {
        r.required = periodic_parts(model, rpm, opts)?.required_preload();
    }
    r.stability = Some(orbit_stability(model, rpm, engaged)?);
    Ok(r)
}

/// Meshes in contact at rest (statics at mean stiffness; a back-flank contact carries
/// stiffness but is not modelled by the linear tools and counts as engaged). Both meshes
/// when the statics have no solution.
pub fn static_engaged(model: &DriveModel) -> [bool; 2] {
    match model.statics() {
        Ok(st) => [
            model.meshes[0].is_some() && st.state[0].engaged(),
            model.meshes[1].is_some() && st.state[1].engaged(),
        ],
        Err(_) => [model.meshes[0].is_some(), model.meshes[1].is_some()],
    }
}

/// An orbit sample: [t (s), F_A (N), F_B (N), u_A (m), u_B (m), φ_G (arcsec)].
pub type OrbitSample = [f64; 6];

impl PeriodicParts<'_> {
    /// Static mesh forces at mean stiffness with both meshes in contact at pre-load `tp`.
    pub fn static_forces(&self, tp: f64) -> [f64; 2] {
        static_forces(&self.lin, tp)
    }

    /// The response at pre-load `tp`.
    pub fn response(&self, tp: f64) -> DriveResponse {
        let mut force = [Stats {
            min: 0.0,
            mean: 0.0,
            max: 0.0,
        }; 2];
        let mut closed = true;
        for c in 0..2 {
            if !self.lin.present[c] {
                continue;
            }
            let (_, mx) = self.maximize(|p| p.force(tp)[c]);
            let (_, mn) = self.maximize(|p| -p.force(tp)[c]);
            let (_, umn) = self.maximize(|p| -p.deflection(tp)[c]);
            force[c] = Stats {
                min: -mn,
                mean: self.mean(|p| p.force(tp)[c]),
                max: mx,
            };
            closed &= -mn > 0.0 && -umn > 0.0;
        }
        let mut kept = closed;
        // A mesh the analysed state leaves open must stay inside its backlash over the orbit
        // (−2b < u_c < 0 on the grid), or the linear orbit is not an orbit of the drive.
        for c in 0..2 {
            if let (Some(m), false) = (&self.lin.model.meshes[c], self.lin.present[c]) {
                let g = &self.lin.g[c];
                for (t, y) in self.t.iter().zip(&self.y) {
                    let q: f64 = (0..DOF).map(|i| g[i] * (tp * y[i] + y[STATE + i])).sum();
                    let u = q - self.lin.ste(c, *t).0;
                    kept &= u < 0.0 && u > -m.backlash;
                }
            }
        }
        // A mesh of the drive that the analysed state leaves open is not closed.
        closed &= (0..2).all(|c| self.lin.present[c] || self.lin.model.meshes[c].is_none());
        let (_, pmax) = self.maximize(|p| p.phi_g(tp));
        let (_, pmin) = self.maximize(|p| -p.phi_g(tp));
        let pe = Stats {
            min: -pmin * ARCSEC_PER_RAD,
            mean: self.mean(|p| p.phi_g(tp)) * ARCSEC_PER_RAD,
            max: pmax * ARCSEC_PER_RAD,
        };
        let st = self.static_forces(tp);
        let rho = spectral_radius_bound(&self.phi);
        DriveResponse {
            rpm: self.lin.rpm,
            mesh_hz: self.lin.we / (2.0 * PI),
            preload_torque: tp,
            force,
            static_force: st,
            dynamic_factor: force[loaded_index(st)].max / st[loaded_index(st)],
            loaded_mesh: ['A', 'B'][loaded_index(st)],
            position_error_arcsec: pe,
            position_error_ptp_arcsec: pe.max - pe.min,
            both_closed: closed,
            required: self.required_preload(),
            steps: self.t.len() - 1,
            closure: self.closure,
            spectral_radius_bound: rho,
            engaged: self.lin.present,
            contact_kept: kept,
            stability: None,
        }
    }

    /// The orbit at pre-load `tp` sampled at `n` equally spaced times over the period.
    pub fn orbit(&self, tp: f64, n: usize) -> Vec<OrbitSample> {
        let tper = self.lin.period();
        let mut out = Vec::with_capacity(n);
        let mut k = 0;
        for i in 0..n {
            let t = tper * i as f64 / n as f64;
            while k + 2 < self.t.len() && self.t[k + 1] <= t {
                k += 1;
            }
            let p = self.at_time(k, t);
            let f = p.force(tp);
            let u = p.deflection(tp);
            out.push([t, f[0], f[1], u[0], u[1], p.phi_g(tp) * ARCSEC_PER_RAD]);
        }
        out
    }
}

/// The spectral radius of Φ by Gelfand's formula ρ = lim ‖Φ^k‖^{1/k}, k = 2^40 by repeated
/// squaring with rescaling: an upper bound that exceeds ρ by a factor ≤ cond(V)^{1/k}
/// (V the eigenvectors), i.e. by ~1e-10 relative for any realistic conditioning.
pub fn spectral_radius_bound(phi: &[[f64; STATE]; STATE]) -> f64 {
    let mut m = *phi;
    let mut log_scale = 0.0f64;
    for _ in 0..40 {
        let mut r = [[0.0; STATE]; STATE];
        for i in 0..STATE {
            for j in 0..STATE {
                let mut s = 0.0;
                for k in 0..STATE {
                    s += m[i][k] * m[k][j];
                }
                r[i][j] = s;
            }
        }
        log_scale *= 2.0;
        let n = r.iter().flatten().map(|v| v.abs()).fold(0.0, f64::max);
        if n == 0.0 {
            return 0.0;
        }
        for row in &mut r {
            for v in row.iter_mut() {
                *v /= n;
            }
        }
        log_scale += n.ln();
        m = r;
    }
    let norm: f64 = (0..STATE)
        .map(|i| m[i].iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max);
    ((log_scale + norm.ln()) / 2f64.powi(40)).exp()
}

/// Static mesh forces (N) at mean stiffness with every present mesh in contact at pre-load
/// `tp`: K̄ q = tp Q_pre + (0, 0, −T_L), F_c = k_m,c g_c·q (linear, also past the release
/// load, where F_B < 0 says the mesh would open).
pub fn static_forces(lin: &DriveLinear<'_>, tp: f64) -> [f64; 2] {
    let m = lin.model;
    let k = m.stiffness(lin.present, 0.0, None);
    let mut a = [[0.0; STATE]; STATE];
    let mut b = [0.0; STATE];
    for i in 0..DOF {
        for j in 0..DOF {
            a[i][j] = k[i][j];
        }
        b[i] = tp * lin.q_pre[i];
        a[DOF + i][DOF + i] = 1.0;
    }
    b[2] -= m.load_torque;
    let Some(q) = solve6(&a, &b) else {
        return [f64::NAN; 2];
    };
    let q3 = [q[0], q[1], q[2]];
    let mut f = [0.0; 2];
    for c in 0..2 {
        if let (Some(mc), true) = (&m.meshes[c], lin.present[c]) {
            f[c] = mc.stiffness_mean * dot(&lin.g[c], &q3);
        }
    }
    f
}

/// The full linear drive (both meshes in contact) at pre-load `tp`, y = (q, q') ∈ R⁶:
/// the long-run reference of the periodic solve.
#[derive(Debug, Clone)]
pub struct FullLinear<'a> {
    lin: DriveLinear<'a>,
}

impl<'a> FullLinear<'a> {
    /// The system at `rpm` and pre-load `tp` (N m).
    pub fn new(model: &'a DriveModel, rpm: f64, tp: f64) -> Result<Self, DriveForcedError> {
        let mut lin = DriveLinear::new(model, rpm)?;
        lin.direct_preload = tp;
        Ok(FullLinear { lin })
    }
}

impl System<STATE> for FullLinear<'_> {
    fn period(&self) -> f64 {
        self.lin.period()
    }
    #[inline]
    fn rhs(&self, t: f64, y: &[f64; STATE], dy: &mut [f64; STATE]) {
        let (k, q0) = self.lin.k_and_q0(t);
        dy[..DOF].copy_from_slice(&y[DOF..]);
        let mut a = [0.0; DOF];
        self.lin.accel(&k, &y[..DOF], &y[DOF..], &q0, &mut a);
        dy[DOF..].copy_from_slice(&a);
    }
    fn jacobian(&self, _t: f64, _y: &[f64; STATE], jac: &mut [[f64; STATE]; STATE]) {
        for r in jac.iter_mut() {
            r.fill(0.0);
        }
    }
}

/// Static required pre-load (N m): the pre-load at which the first mesh reaches zero force
/// at mean stiffness with no STE, both meshes in contact (symmetric chains: r_p |T_L| / (2 R_G),
/// i.e. 2 R_G F_pre = |T_L|): the low-speed limit of the required pre-load without STE.
pub fn static_required_preload(model: &DriveModel) -> f64 {
    let mut m = model.clone();
    m.meshes.iter_mut().flatten().for_each(|x| x.ste.clear());
    let Ok(lin) = DriveLinear::new(&m, 1.0) else {
        return f64::NAN;
    };
    let f0 = static_forces(&lin, 0.0);
    let f1 = static_forces(&lin, 1.0);
    let mut req = f64::NEG_INFINITY;
    for c in 0..2 {
        if m.meshes[c].is_some() {
            let s = f1[c] - f0[c];
            req = req.max(-f0[c] / s);
        }
    }
    req
}

/// Why the pre-load check fails at a speed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FailKind {
    /// Below factor × the lower end of the feasible interval.
    Short,
    /// Above the upper end / factor (near a resonance the pre-load itself opens a mesh).
    Excess,
    /// No pre-load keeps both meshes closed (the feasible interval is empty).
    NoFeasible,
}

/// A contiguous range of speeds where the pre-load check fails.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Shortfall {
    /// First failing speed of the run (rpm).
    pub rpm_from: f64,
    /// Last failing speed of the run (rpm).
    pub rpm_to: f64,
    /// Largest amount by which the case pre-load misses the safe interval in the run (N m):
    /// factor × lower − case (short) or case − upper / factor (excess); 0 for a speed with
    /// no feasible pre-load.
    pub worst_shortfall: f64,
    /// Speed of the worst shortfall (rpm).
    pub worst_rpm: f64,
    /// Why the worst point fails.
    pub kind: FailKind,
    /// Speeds of the run with no feasible pre-load at all.
    pub no_feasible: usize,
}

/// The pre-load check over a speed range.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PreloadCheck {
    /// Method of the periodic solves.
    pub method: String,
    /// The case's pre-load torque (N m).
    pub case_preload: f64,
    /// Safety factor on the required pre-load.
    pub factor: f64,
    /// Static required pre-load (low-speed limit without STE) (N m).
    pub static_required: f64,
    /// Required pre-load per speed.
    pub points: Vec<RequiredPreload>,
    /// Largest required pre-load over the speeds with a feasible pre-load (N m; 0 if none).
    pub max_required: f64,
    /// Speed of `max_required` (rpm).
    pub max_required_rpm: f64,
    /// Smallest ratio case pre-load / required over the range.
    pub min_ratio: f64,
    /// Runs of failing speeds (case pre-load ≤ factor × required, ≥ upper / factor, or no
    /// feasible pre-load), over the speeds where the linear orbit is stable.
    pub shortfalls: Vec<Shortfall>,
    /// Stability of the both-closed linear orbit at every speed (parallel to `points`).
    pub stability: Vec<OrbitStability>,
    /// Runs of speeds where that orbit is not stable (parametric resonance): the required
    /// pre-load is not claimed there and the check fails.
    pub unstable: Vec<UnstableRun>,
    /// Pass: the linear orbit is stable and factor × required < case pre-load < upper /
    /// factor at every speed.
    pub pass: bool,
}

/// A contiguous run of speeds where the linear periodic orbit is not stable.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct UnstableRun {
    /// First speed of the run (rpm).
    pub rpm_from: f64,
    /// Last speed of the run (rpm).
    pub rpm_to: f64,
    /// Largest ρ in the run.
    pub max_spectral_radius: f64,
    /// Its speed (rpm).
    pub worst_rpm: f64,
    /// The reason at the worst speed (type and tongue, [`OrbitStability::describe`]).
    pub reason: String,
}

/// Group the speeds whose orbit is not stable into runs.
pub fn unstable_runs(stability: &[OrbitStability]) -> Vec<UnstableRun> {
    let mut out: Vec<UnstableRun> = Vec::new();
    let mut prev = false;
    for s in stability {
        let bad = s.unstable();
        if bad {
            match (prev, out.last_mut()) {
                (true, Some(r)) => {
                    r.rpm_to = s.rpm;
                    if s.spectral_radius > r.max_spectral_radius {
                        r.max_spectral_radius = s.spectral_radius;
                        r.worst_rpm = s.rpm;
                        r.reason = s.describe();
                    }
                }
                _ => out.push(UnstableRun {
                    rpm_from: s.rpm,
                    rpm_to: s.rpm,
                    max_spectral_radius: s.spectral_radius,
                    worst_rpm: s.rpm,
                    reason: s.describe(),
                }),
            }
        }
        prev = bad;
    }
    out
}

/// Stability of the linear orbit at each speed (parallel over speeds, deterministic).
pub fn stability_sweep(
    model: &DriveModel,
    rpms: &[f64],
    engaged: [bool; 2],
) -> Result<Vec<OrbitStability>, DriveForcedError> {
    rpms.par_iter()
        .map(|&r| orbit_stability(model, r, engaged))
        .collect()
}

/// Check the case's pre-load against `factor` × the required pre-load at every speed.
pub fn preload_check(
    model: &DriveModel,
    rpms: &[f64],
    factor: f64,
    opts: &PeriodicOptions,
) -> Result<PreloadCheck, DriveForcedError> {
    if !(factor.is_finite() && factor >= 1.0) {
        return Err(DriveForcedError::Invalid {
            field: "preload_factor",
            value: format!("{factor}"),
            allowed: "finite and ≥ 1".into(),
        });
    }
    let points = required_preload_sweep(model, rpms, opts)?;
    // The required pre-load is a property of the both-closed drive: its orbit's stability.
    let stability = stability_sweep(model, rpms, [true, true])?;
    let tp = model.preload_torque;
    let mut shortfalls: Vec<Shortfall> = Vec::new();
    let mut prev_fail = false;
    let (mut max_required, mut max_required_rpm, mut min_ratio) =
        (f64::NEG_INFINITY, f64::NAN, f64::INFINITY);
    for (p, st) in points.iter().zip(&stability) {
        if st.unstable() {
            // Not claimed: the linear orbit is not what the drive does here.
            prev_fail = false;
            continue;
        }
        if p.sufficient_exists && p.required > max_required {
            max_required = p.required;
            max_required_rpm = p.rpm;
        }
        if p.sufficient_exists {
            min_ratio = min_ratio.min(tp / p.required.max(f64::MIN_POSITIVE));
        }
        // Safe interval: (factor × lower, upper / factor).
        let need = factor * p.required;
        let verdict = if !p.sufficient_exists {
            Some((FailKind::NoFeasible, 0.0))
        } else if tp.partial_cmp(&need) != Some(std::cmp::Ordering::Greater) {
            Some((FailKind::Short, need - tp))
        } else {
            match p.upper {
                Some(u) if tp >= u / factor => Some((FailKind::Excess, tp - u / factor)),
                _ => None,
            }
        };
        let fail = verdict.is_some();
        if let Some((kind, short)) = verdict {
            let nf = usize::from(kind == FailKind::NoFeasible);
            match (prev_fail, shortfalls.last_mut()) {
                (true, Some(s)) => {
                    s.rpm_to = p.rpm;
                    s.no_feasible += nf;
                    if short > s.worst_shortfall {
                        s.worst_shortfall = short;
                        s.worst_rpm = p.rpm;
                        s.kind = kind;
                    }
                }
                _ => shortfalls.push(Shortfall {
                    rpm_from: p.rpm,
                    rpm_to: p.rpm,
                    worst_shortfall: short,
                    worst_rpm: p.rpm,
                    kind,
                    no_feasible: nf,
                }),
            }
        }
        prev_fail = fail;
    }
    if !max_required.is_finite() {
        // No speed with a stable orbit and a feasible pre-load: nothing is claimed.
        max_required = 0.0;
        max_required_rpm = rpms.first().copied().unwrap_or(0.0);
    }
    if !min_ratio.is_finite() {
        min_ratio = 0.0;
    }
    Ok(PreloadCheck {
        method: if crate::drive_hb::applies(model) {
            "harmonic balance (block-banded, truncation < 1e-14), both meshes in contact".into()
        } else {
            format!(
                "time-domain periodic solve (I − Φ)⁻¹ y_p(T), classic RK4 at h ω_max = {}",
                opts.wh
            )
        },
        case_preload: tp,
        factor,
        static_required: static_required_preload(model),
        pass: shortfalls.is_empty() && !stability.iter().any(|s| s.unstable()),
        unstable: unstable_runs(&stability),
        stability,
        points,
        max_required,
        max_required_rpm,
        min_ratio,
        shortfalls,
    })
}
/// The loaded mesh of a drive: the one with the larger static force (index 0 = A, 1 = B).
/// Mesh A carries the load for a positive load torque; a reversed load beyond the pre-load
/// opens A at rest and B carries it, so the dynamic factor is taken on B.
pub fn loaded_index(static_force: [f64; 2]) -> usize {
    if static_force[1] > static_force[0] {
        1
    } else {
        0
    }
}
