//! The nonlinear whole drive with one-sided contact at both meshes (docs/theory.md §5, issue 12),
//! in the time domain with the workspace's classic RK4 ([`strutt_ode::Rk4`]).
//!
//! ```text
//! u_c  = g_c·q − e_c(θ_e),  u_c' = g_c·q' − e_c'(θ_e)
//! F_c  = k_c(θ_e)·u_c + c_m u_c'            u_c ≥ 0            (working flank)
//!      = 0                                  −2b_c < u_c < 0    (open: teeth separated)
//!      = k_c(θ_e)·(u_c + 2b_c) + c_m u_c'   u_c ≤ −2b_c        (back flank)
//! I_A φ_A'' + c_w φ_A' + k_w (φ_A − δ_A) = − r_p F_A − I_A α_p
//! I_B φ_B'' + c_w φ_B' + k_w (φ_B + δ_B) = + r_p F_B − I_B α_p
//! I_G φ_G''                              =   R_G (F_A − F_B) − T_L(t) − I_G α_p r_p / R_G
//! ```
//!
//! q are the rotations away from the kinematic motion the motor imposes: the pinions turn
//! by the kinematic angle θ_p(t) (speed ω_p, acceleration α_p) and the bull gear by
//! θ_p r_p / R_G; the mesh angle is θ_e = Z_p θ_p, so stiffness and STE follow the pinion
//! angle (their frequency passes through zero in a reversal). The inertial terms −I α are
//! the d'Alembert forces of the kinematic acceleration.
//!
//! Switching functions (four): u_c and u_c + 2b_c of each mesh. RK4 locates every crossing
//! and restarts there, so the order is kept across contact changes.

// Small dense vectors and matrices indexed as in the formulas.
#![allow(clippy::needless_range_loop)]

use crate::drive_forced::ARCSEC_PER_RAD;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use strutt_model::System;
use strutt_model::drive::{ContactState, DOF, DriveModel, STATE, V3, mesh_vectors};
use strutt_ode::{Rk4, StepStats};

/// The imposed kinematic motion and the load.
pub trait Kinematics {
    /// Pinion kinematic angle θ_p (rad), speed ω_p (rad/s), acceleration α_p (rad/s²).
    fn pinion(&self, t: f64) -> (f64, f64, f64);
    /// Load torque T_L(t) on the bull gear (N m).
    fn load(&self, t: f64) -> f64;
    /// Times where the profile has corners (acceleration or load-rate jumps), ascending.
    fn corners(&self) -> Vec<f64> {
        Vec::new()
    }
}

/// Constant pinion speed and load.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ConstantSpeed {
    /// Pinion speed (rad/s).
    pub omega_p: f64,
    /// Load torque (N m).
    pub load: f64,
}

impl ConstantSpeed {
    /// From the pinion speed in rpm and the load torque.
    pub fn rpm(rpm: f64, load: f64) -> Self {
        ConstantSpeed {
            omega_p: rpm * 2.0 * PI / 60.0,
            load,
        }
    }
}

impl Kinematics for ConstantSpeed {
    fn pinion(&self, t: f64) -> (f64, f64, f64) {
        (self.omega_p * t, self.omega_p, 0.0)
    }
    fn load(&self, _t: f64) -> f64 {
        self.load
    }
}

/// A reversal: constant speed ω₀ until `start`, then the speed ramps linearly to −ω₀ over
/// `speed_ramp` (trapezoidal profile through zero speed), and the load ramps linearly from
/// T_L to −T_L over `load_ramp`, both starting at `start`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Reversal {
    /// Initial pinion speed ω₀ (rad/s).
    pub omega0: f64,
    /// Initial load torque T_L (N m).
    pub load0: f64,
    /// Start of the reversal (s).
    pub start: f64,
    /// Speed ramp duration (s), > 0.
    pub speed_ramp: f64,
    /// Load ramp duration t_r (s), > 0.
    pub load_ramp: f64,
}

impl Kinematics for Reversal {
    fn pinion(&self, t: f64) -> (f64, f64, f64) {
        let (w0, ts, ta) = (self.omega0, self.start, self.speed_ramp);
        let a = -2.0 * w0 / ta;
        if t <= ts {
            (w0 * t, w0, 0.0)
        } else if t <= ts + ta {
            let s = t - ts;
            (w0 * ts + w0 * s + 0.5 * a * s * s, w0 + a * s, a)
        } else {
            // Angle at the end of the ramp: w0 ts + w0 ta − w0 ta = w0 ts.
            let th = w0 * ts;
            (th - w0 * (t - ts - ta), -w0, 0.0)
        }
    }
    fn load(&self, t: f64) -> f64 {
        let x = ((t - self.start) / self.load_ramp).clamp(0.0, 1.0);
        self.load0 * (1.0 - 2.0 * x)
    }
    fn corners(&self) -> Vec<f64> {
        let mut c = vec![
            self.start,
            self.start + self.speed_ramp,
            self.start + self.load_ramp,
        ];
        c.sort_by(|a, b| a.total_cmp(b));
        c.dedup();
        c
    }
}

/// The nonlinear drive under a kinematic profile; y = (q, q') ∈ R⁶.
#[derive(Debug, Clone)]
pub struct DriveContact<'a, K: Kinematics> {
    /// The model (its pre-load torque sets δ_A, δ_B).
    pub model: &'a DriveModel,
    /// The imposed motion and load.
    pub kin: K,
    pub(crate) minv: V3,
    pub(crate) g: [V3; 2],
    q_pre: V3,
    pub(crate) present: [bool; 2],
    period: f64,
}

/// Forces, deflections and contact states of both meshes at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshState {
    /// Mesh forces (N).
    pub force: [f64; 2],
    /// Mesh deflections u_c (m).
    pub deflection: [f64; 2],
    /// Contact states.
    pub state: [ContactState; 2],
}

impl<'a, K: Kinematics> DriveContact<'a, K> {
    /// The nonlinear drive of `model` (pre-load `model.preload_torque`) under `kin`.
    pub fn new(model: &'a DriveModel, kin: K) -> Self {
        let kw = model.worm_stiffness;
        let tp = model.preload_torque;
        let mut q_pre = [0.0; 3];
        for (c, m) in model.meshes.iter().enumerate() {
            if let Some(m) = m {
                let fpre = tp / model.r_p;
                let d = fpre * (1.0 / m.stiffness_mean + model.r_p * model.r_p / kw) / model.r_p;
                q_pre[c] = if c == 0 { kw * d } else { -kw * d };
            }
        }
        let (_, w, _) = kin.pinion(0.0);
        let we = (model.pinion_teeth as f64 * w).abs();
        DriveContact {
            model,
            kin,
            minv: model.inertia.map(|i| 1.0 / i),
            g: mesh_vectors(model.r_p, model.r_g),
            q_pre,
            present: [model.meshes[0].is_some(), model.meshes[1].is_some()],
            period: if we > 0.0 { 2.0 * PI / we } else { 1.0 },
        }
    }

    /// Mesh forces, deflections and states at (t, y).
    #[inline]
    pub fn mesh_state(&self, t: f64, y: &[f64; STATE]) -> MeshState {
        self.mesh_state_in(t, y, None)
    }

    /// As [`Self::mesh_state`], with the contact states imposed (`Some(mode)`: the force
    /// law of each mesh's mode, extended smoothly beyond its boundary, as the event-located
    /// integration needs) or taken from the deflections (`None`).
    #[inline]
    pub fn mesh_state_in(
        &self,
        t: f64,
        y: &[f64; STATE],
        mode: Option<[ContactState; 2]>,
    ) -> MeshState {
        let (th, w, _) = self.kin.pinion(t);
        let zp = self.model.pinion_teeth as f64;
        let (the, we) = (zp * th, zp * w);
        let mut out = MeshState {
            force: [0.0; 2],
            deflection: [0.0; 2],
            state: [ContactState::Open; 2],
        };
        for c in 0..2 {
            let Some(m) = &self.model.meshes[c] else {
                continue;
            };
            let thc = the - 2.0 * PI * self.model.phase_of(c);
            let k = m.stiffness_mean * m.shape.eval(thc);
            let (mut e, mut de) = (0.0, 0.0);
            for h in &m.ste {
                let n = h.order as f64;
                let (s, co) = (n * thc + h.phase).sin_cos();
                e += h.amplitude * s;
                de += h.amplitude * n * we * co;
            }
            let g = &self.g[c];
            let u = g[0] * y[0] + g[1] * y[1] + g[2] * y[2] - e;
            let ud = g[0] * y[3] + g[1] * y[4] + g[2] * y[5] - de;
            out.deflection[c] = u;
            let st = match mode {
                Some(md) => md[c],
                None if u >= 0.0 => ContactState::Contact,
                None if u <= -m.backlash => ContactState::BackFlank,
                None => ContactState::Open,
            };
            out.state[c] = st;
            out.force[c] = match st {
                ContactState::Contact => k * u + m.damping * ud,
                ContactState::BackFlank => k * (u + m.backlash) + m.damping * ud,
                ContactState::Open => 0.0,
            };
        }
        out
    }

    /// Bull-gear position error (arcsec).
    pub fn position_error_arcsec(y: &[f64; STATE]) -> f64 {
        y[2] * ARCSEC_PER_RAD
    }

    /// Total mechanical energy (J) of the unforced system: kinetic + worm springs + mesh
    /// contact potentials (½k u² on the working flank, ½k (u + 2b)² on the back flank).
    /// Conserved when damping, STE, load, stiffness variation and acceleration are zero.
    pub fn energy(&self, t: f64, y: &[f64; STATE]) -> f64 {
        let m = self.model;
        let mut e = 0.0;
        for i in 0..DOF {
            e += 0.5 * m.inertia[i] * y[DOF + i] * y[DOF + i];
        }
        let kw = m.worm_stiffness;
        // k_w (φ − δ) with k_w δ = Q_pre.
        e += 0.5 * kw * (y[0] - self.q_pre[0] / kw).powi(2);
        e += 0.5 * kw * (y[1] - self.q_pre[1] / kw).powi(2);
        let s = self.mesh_state(t, y);
        let (th, _, _) = self.kin.pinion(t);
        for c in 0..2 {
            if let Some(mc) = &m.meshes[c] {
                let k = mc.stiffness_mean
                    * mc.shape
                        .eval(m.pinion_teeth as f64 * th - 2.0 * PI * m.phase_of(c));
                let u = s.deflection[c];
                if u >= 0.0 {
                    e += 0.5 * k * u * u;
                } else if u <= -mc.backlash {
                    e += 0.5 * k * (u + mc.backlash).powi(2);
                }
            }
        }
        e
    }
}

impl<K: Kinematics> DriveContact<'_, K> {
    #[inline]
    pub(crate) fn rhs_in(
        &self,
        t: f64,
        y: &[f64; STATE],
        dy: &mut [f64; STATE],
        mode: Option<[ContactState; 2]>,
    ) {
        let s = self.mesh_state_in(t, y, mode);
        let (_, _, alpha) = self.kin.pinion(t);
        let m = self.model;
        let kw = m.worm_stiffness;
        let cw = m.worm_damping;
        let mut f = [
            self.q_pre[0] - kw * y[0] - cw[0] * y[3] - m.inertia[0] * alpha,
            self.q_pre[1] - kw * y[1] - cw[1] * y[4] - m.inertia[1] * alpha,
            -self.kin.load(t) - m.inertia[2] * alpha * m.r_p / m.r_g,
        ];
        for c in 0..2 {
            if self.present[c] {
                for i in 0..DOF {
                    f[i] -= self.g[c][i] * s.force[c];
                }
            }
        }
        for i in 0..DOF {
            dy[i] = y[DOF + i];
            dy[DOF + i] = f[i] * self.minv[i];
        }
    }
}

impl<K: Kinematics> System<STATE> for DriveContact<'_, K> {
    fn period(&self) -> f64 {
        self.period
    }
    #[inline]
    fn rhs(&self, t: f64, y: &[f64; STATE], dy: &mut [f64; STATE]) {
        self.rhs_in(t, y, dy, None);
    }
    fn jacobian(&self, _t: f64, _y: &[f64; STATE], jac: &mut [[f64; STATE]; STATE]) {
        // Not used by the fixed-step integrator.
        for r in jac.iter_mut() {
            r.fill(0.0);
        }
    }
    fn switch_count(&self) -> usize {
        4
    }
    #[inline]
    fn switch_value(&self, i: usize, t: f64, y: &[f64; STATE]) -> f64 {
        let c = i / 2;
        let Some(m) = &self.model.meshes[c] else {
            return 1.0;
        };
        let s = self.mesh_state(t, y);
        if i.is_multiple_of(2) {
            s.deflection[c]
        } else {
            s.deflection[c] + m.backlash
        }
    }
}

/// The drive with its contact modes frozen: a smooth vector field for one RK4 step.
struct Frozen<'s, 'a, K: Kinematics> {
    sys: &'s DriveContact<'a, K>,
    mode: [ContactState; 2],
}

impl<K: Kinematics> System<STATE> for Frozen<'_, '_, K> {
    fn period(&self) -> f64 {
        self.sys.period
    }
    #[inline]
    fn rhs(&self, t: f64, y: &[f64; STATE], dy: &mut [f64; STATE]) {
        self.sys.rhs_in(t, y, dy, Some(self.mode));
    }
    fn jacobian(&self, _t: f64, _y: &[f64; STATE], jac: &mut [[f64; STATE]; STATE]) {
        for r in jac.iter_mut() {
            r.fill(0.0);
        }
    }
}

/// A located contact change.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transition {
    /// Time (s).
    pub t: f64,
    /// Mesh (0 = A, 1 = B).
    pub mesh: usize,
    /// State before.
    pub from: ContactState,
    /// State after.
    pub to: ContactState,
}

const MAX_EVENTS_PER_STEP: usize = 16;
const LOCATE_ITERS: usize = 80;

impl<K: Kinematics> DriveContact<'_, K> {
    /// Guards of mesh c in `mode` (positive while the mode holds) with the mode each leads
    /// to: (value, next) pairs; at most two.
    #[inline]
    fn guards(&self, c: usize, u: f64, mode: ContactState) -> [(f64, ContactState); 2] {
        let b = self.model.meshes[c].as_ref().map_or(0.0, |m| m.backlash);
        let none = (1.0, mode);
        match mode {
            ContactState::Contact => [
                (
                    u,
                    if b > 0.0 {
                        ContactState::Open
                    } else {
                        ContactState::BackFlank
                    },
                ),
                none,
            ],
            ContactState::Open => [
                (-u, ContactState::Contact),
                (u + b, ContactState::BackFlank),
            ],
            ContactState::BackFlank => [
                (
                    -(u + b),
                    if b > 0.0 {
                        ContactState::Open
                    } else {
                        ContactState::Contact
                    },
                ),
                none,
            ],
        }
    }

    /// The contact modes implied by the deflections at (t, y).
    pub fn modes_at(&self, t: f64, y: &[f64; STATE]) -> [ContactState; 2] {
        self.mesh_state(t, y).state
    }

    /// One grid step of size h from (t, y) in `mode`, with every contact change inside the
    /// step located (Illinois regula falsi on the guard of the mode-frozen RK4 sub-step)
    /// and the integration restarted there in the new mode. Pushes the transitions.
    pub fn advance(
        &self,
        t: f64,
        y: &mut [f64; STATE],
        mode: &mut [ContactState; 2],
        h: f64,
        stats: &mut StepStats,
        transitions: &mut Vec<Transition>,
    ) {
        let t_end = t + h;
        let mut tc = t;
        let mut out = [0.0; STATE];
        stats.steps += 1;
        for _ in 0..MAX_EVENTS_PER_STEP {
            let hh = t_end - tc;
            if hh <= 0.0 {
                return;
            }
            let fr = Frozen {
                sys: self,
                mode: *mode,
            };
            Rk4::step(&fr, tc, y, hh, &mut out);
            stats.rhs_evals += 4;
            let s1 = self.mesh_state_in(t_end, &out, Some(*mode));
            // Earliest guard crossing.
            let mut best: Option<(f64, usize, ContactState, [f64; STATE])> = None;
            for c in 0..2 {
                if !self.present[c] {
                    continue;
                }
                let u1 = s1.deflection[c];
                for (gi, (g1, next)) in self.guards(c, u1, mode[c]).into_iter().enumerate() {
                    if g1 >= 0.0 || next == mode[c] {
                        continue;
                    }
                    let guard = |yy: &[f64; STATE], tt: f64| {
                        let u = self.mesh_state_in(tt, yy, Some(*mode)).deflection[c];
                        self.guards(c, u, mode[c])[gi].0
                    };
                    let g0 = guard(y, tc).max(0.0);
                    let (mut a, mut ga) = (0.0f64, g0);
                    let (mut b, mut gb) = (1.0f64, g1);
                    let mut yb = out;
                    let mut side = 0i8;
                    for _ in 0..LOCATE_ITERS {
                        if b - a <= 4.0 * f64::EPSILON {
                            break;
                        }
                        let mut x = (a * gb - b * ga) / (gb - ga);
                        if !(x > a && x < b) {
                            x = 0.5 * (a + b);
                        }
                        let mut yx = [0.0; STATE];
                        Rk4::step(&fr, tc, y, x * hh, &mut yx);
                        stats.rhs_evals += 4;
                        let gx = guard(&yx, tc + x * hh);
                        if gx <= 0.0 {
                            b = x;
                            gb = gx;
                            yb = yx;
                            if side == 1 {
                                ga *= 0.5;
                            }
                            side = 1;
                            if gx == 0.0 {
                                break;
                            }
                        } else {
                            a = x;
                            ga = gx;
                            if side == -1 {
                                gb *= 0.5;
                            }
                            side = -1;
                        }
                    }
                    if best.as_ref().is_none_or(|bb| b < bb.0) {
                        best = Some((b, c, next, yb));
                    }
                }
            }
            match best {
                None => {
                    *y = out;
                    return;
                }
                Some((theta, c, next, yb)) => {
                    stats.crossings += 1;
                    *y = yb;
                    tc += theta * hh;
                    transitions.push(Transition {
                        t: tc,
                        mesh: c,
                        from: mode[c],
                        to: next,
                    });
                    mode[c] = next;
                    if theta >= 1.0 {
                        return;
                    }
                }
            }
        }
        // Chattering: finish the step in the current mode.
        let hh = t_end - tc;
        if hh > 0.0 {
            let fr = Frozen {
                sys: self,
                mode: *mode,
            };
            Rk4::step(&fr, tc, y, hh, &mut out);
            stats.rhs_evals += 4;
            *y = out;
        }
    }
}

/// A time interval of one contact state.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Interval {
    /// Start (s), interpolated between grid points.
    pub from: f64,
    /// End (s); the run's end if still open.
    pub to: f64,
}

/// Contact events of one mesh over a run.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MeshEvents {
    /// Intervals with the teeth separated (open) or on the back flank: working-flank
    /// contact lost.
    pub separations: Vec<Interval>,
    /// Back-flank impacts (entries into back-flank contact), times (s).
    pub back_flank_impacts: Vec<f64>,
    /// Fraction of the run with working-flank contact lost.
    pub lost_fraction: f64,
    /// Minimum force over the run (N).
    pub min_force: f64,
    /// Maximum force over the run (N).
    pub max_force: f64,
}

/// A recorded time history of the nonlinear drive.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DriveHistory {
    /// Sample times (s).
    pub t: Vec<f64>,
    /// Bull-gear position error φ_G (arcsec).
    pub position_error_arcsec: Vec<f64>,
    /// Mesh forces [F_A, F_B] (N).
    pub force: Vec<[f64; 2]>,
    /// Contact state codes per mesh: 1 contact, 0 open, −1 back flank.
    pub contact: Vec<[i8; 2]>,
    /// Pinion kinematic speed (rpm).
    pub pinion_rpm: Vec<f64>,
    /// Load torque (N m).
    pub load_torque: Vec<f64>,
    /// Events per mesh (A, B).
    pub events: [MeshEvents; 2],
    /// Final state (q, q').
    pub final_state: [f64; STATE],
    /// RK4 step (s).
    pub step: f64,
    /// Work counters: grid steps, rhs evaluations, located crossings.
    pub steps: u64,
    /// Right-hand-side evaluations.
    pub rhs_evals: u64,
    /// Contact changes located inside steps.
    pub crossings: u64,
}

fn code(s: ContactState) -> i8 {
    match s {
        ContactState::Contact => 1,
        ContactState::Open => 0,
        ContactState::BackFlank => -1,
    }
}

/// Integrate `n_steps` RK4 steps of size `h` from (t0, y), recording every `record_every`-th
/// grid point, and collect the contact events of every grid step.
pub fn run<K: Kinematics>(
    sys: &DriveContact<'_, K>,
    t0: f64,
    y0: [f64; STATE],
    h: f64,
    n_steps: usize,
    record_every: usize,
) -> DriveHistory {
    let mut y = y0;
    let mut stats = StepStats::default();
    let every = record_every.max(1);
    let mut hist = DriveHistory {
        t: Vec::new(),
        position_error_arcsec: Vec::new(),
        force: Vec::new(),
        contact: Vec::new(),
        pinion_rpm: Vec::new(),
        load_torque: Vec::new(),
        events: Default::default(),
        final_state: y0,
        step: h,
        steps: 0,
        rhs_evals: 0,
        crossings: 0,
    };
    let mut ev: [MeshEvents; 2] = Default::default();
    for e in &mut ev {
        e.min_force = f64::INFINITY;
        e.max_force = f64::NEG_INFINITY;
    }
    let mut mode = sys.modes_at(t0, &y);
    let mut open_since: [Option<f64>; 2] = [None, None];
    let mut lost_time = [0.0; 2];
    for c in 0..2 {
        if sys.present[c] && mode[c] != ContactState::Contact {
            open_since[c] = Some(t0);
        }
    }
    let record = |hist: &mut DriveHistory, t: f64, y: &[f64; STATE], s: &MeshState| {
        hist.t.push(t);
        hist.position_error_arcsec.push(y[2] * ARCSEC_PER_RAD);
        hist.force.push(s.force);
        hist.contact.push([code(s.state[0]), code(s.state[1])]);
        let (_, w, _) = sys.kin.pinion(t);
        hist.pinion_rpm.push(w * 60.0 / (2.0 * PI));
        hist.load_torque.push(sys.kin.load(t));
    };
    let s0 = sys.mesh_state_in(t0, &y, Some(mode));
    record(&mut hist, t0, &y, &s0);
    let mut trans = Vec::new();
    // Profile corners on the grid are not needed for correctness (the field is continuous
    // in t there); they are stepped over.
    for k in 0..n_steps {
        let t = t0 + k as f64 * h;
        trans.clear();
        sys.advance(t, &mut y, &mut mode, h, &mut stats, &mut trans);
        for tr in &trans {
            let c = tr.mesh;
            if tr.to == ContactState::BackFlank {
                ev[c].back_flank_impacts.push(tr.t);
            }
            if tr.from == ContactState::Contact {
                open_since[c] = Some(tr.t);
            }
            if tr.to == ContactState::Contact
                && let Some(t1) = open_since[c].take()
            {
                ev[c].separations.push(Interval { from: t1, to: tr.t });
                lost_time[c] += tr.t - t1;
            }
        }
        let tn = t0 + (k + 1) as f64 * h;
        let s = sys.mesh_state_in(tn, &y, Some(mode));
        for c in 0..2 {
            if sys.present[c] {
                ev[c].min_force = ev[c].min_force.min(s.force[c]);
                ev[c].max_force = ev[c].max_force.max(s.force[c]);
            }
        }
        if (k + 1) % every == 0 || k + 1 == n_steps {
            record(&mut hist, tn, &y, &s);
        }
    }
    let t_end = t0 + n_steps as f64 * h;
    for c in 0..2 {
        if let Some(t1) = open_since[c] {
            ev[c].separations.push(Interval {
                from: t1,
                to: t_end,
            });
            lost_time[c] += t_end - t1;
        }
        let span = (t_end - t0).max(f64::MIN_POSITIVE);
        ev[c].lost_fraction = lost_time[c] / span;
        if !sys.present[c] {
            ev[c].min_force = 0.0;
            ev[c].max_force = 0.0;
        }
    }
    hist.events = ev;
    hist.final_state = y;
    hist.steps = stats.steps;
    hist.rhs_evals = stats.rhs_evals;
    hist.crossings = stats.crossings;
    hist
}

/// RK4 step (s) for the nonlinear drive: h ω_max = `wh` (ω_max of the stiffest state).
/// Natural frequencies only: a run at speed also needs [`default_step_at`].
pub fn default_step(model: &DriveModel, wh: f64) -> f64 {
    let lin = crate::drive_forced::DriveLinear::new(model, 1.0).expect("1 rpm is valid");
    wh / lin.omega_max()
}

/// Highest harmonic order of the mesh excitation (stiffness and STE) of any engaged mesh:
/// a Fourier stiffness's or the STE's largest order with a non-zero amplitude; 1 for a
/// cosine, and for piecewise shapes (their jumps are not harmonics; the mesh frequency is
/// still to be resolved).
pub fn excitation_order(model: &DriveModel) -> f64 {
    let mut j: u32 = 1;
    for m in model.meshes.iter().flatten() {
        if let strutt_model::MeshStiffness::Fourier { harmonics } = &m.shape {
            for h in harmonics.iter().filter(|h| h.amplitude != 0.0) {
                j = j.max(h.order);
            }
        }
        for h in m.ste.iter().filter(|h| h.amplitude != 0.0) {
            j = j.max(h.order);
        }
    }
    f64::from(j)
}

/// Fastest frequency (rad/s) a run at pinion speeds up to `rpm_max` must resolve: the largest
/// natural frequency ω_max and the highest excitation harmonic j_max ω_e, ω_e = 2π z_p n/60
/// the mesh frequency (at high speed the excitation is faster than any free vibration).
pub fn fastest_frequency(model: &DriveModel, rpm_max: f64) -> f64 {
    let lin = crate::drive_forced::DriveLinear::new(model, 1.0).expect("1 rpm is valid");
    let we = 2.0 * PI * f64::from(model.pinion_teeth) * rpm_max / 60.0;
    lin.omega_max().max(excitation_order(model) * we)
}

/// RK4 step (s) for a nonlinear run at pinion speeds up to `rpm_max`: h ω = `wh` with ω the
/// [`fastest_frequency`].
pub fn default_step_at(model: &DriveModel, wh: f64, rpm_max: f64) -> f64 {
    wh / fastest_frequency(model, rpm_max)
}

/// One speed of a nonlinear speed sweep.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SweepPoint {
    /// Pinion speed (rpm).
    pub rpm: f64,
    /// Mesh-force range over the recorded periods [min, max] per mesh (N).
    pub force: [[f64; 2]; 2],
    /// Fraction of the recorded time with working-flank contact lost, per mesh.
    pub lost_fraction: [f64; 2],
    /// Back-flank impacts per mesh period, per mesh.
    pub impacts_per_period: [f64; 2],
    /// Position error peak-to-peak over the recorded periods (arcsec).
    pub position_error_ptp_arcsec: f64,
    /// Poincaré spread: max |y(kT) − y((k−1)T)| over the recorded periods relative to the
    /// state's size (0 for a period-1 orbit; large for subharmonic or chaotic motion).
    pub poincare_spread: f64,
}

/// Direction of a sweep.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    /// Increasing speed.
    Up,
    /// Decreasing speed.
    Down,
}

/// Options of the nonlinear sweep.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SweepOptions {
    /// Largest number of transient mesh periods per speed (state carried over from the
    /// previous speed).
    pub transient_periods: usize,
    /// Largest number of recorded mesh periods per speed.
    pub record_periods: usize,
    /// Transient time per speed (s): the periods actually run are
    /// clamp(ceil(transient_time / T), 4, transient_periods) — the transient decays in
    /// physical time, not in mesh periods.
    pub transient_time: f64,
    /// Recorded time per speed (s): clamp(ceil(record_time / T), 2, record_periods) periods.
    pub record_time: f64,
    /// RK4 step as h ω_max.
    pub wh: f64,
    /// Settling: after the transient, further periods are run until the state changes over
    /// one period by less than `settle_tolerance` relative (a settled period-1 orbit) or
    /// `settle_time` seconds have been added (slowly decaying transients near folds and
    /// near ρ ≈ 1; a quasi-periodic or chaotic motion never settles and costs the cap).
    pub settle_time: f64,
    /// Relative one-period change below which a speed counts as settled.
    pub settle_tolerance: f64,
}

impl Default for SweepOptions {
    fn default() -> Self {
        SweepOptions {
            transient_periods: 40,
            record_periods: 10,
            transient_time: 0.25,
            record_time: 0.05,
            wh: 0.1,
            settle_time: 2.0,
            settle_tolerance: 1e-6,
        }
    }
}

impl SweepOptions {
    /// (transient, recorded) mesh periods at mesh period `t` (s).
    pub fn periods_at(&self, t: f64) -> (usize, usize) {
        let c =
            |time: f64, lo: usize, hi: usize| ((time / t).ceil() as usize).clamp(lo.min(hi), hi);
        (
            c(self.transient_time, 4, self.transient_periods),
            c(self.record_time, 2, self.record_periods.max(1)),
        )
    }
}

/// A nonlinear speed sweep in one direction with the state carried over from speed to speed
/// (the first speed starts on the linear periodic orbit): jumps and hysteresis show as the
/// difference between the up and down sweeps.
pub fn sweep(
    model: &DriveModel,
    rpms: &[f64],
    dir: Direction,
    opts: &SweepOptions,
) -> Result<Vec<SweepPoint>, crate::drive_forced::DriveForcedError> {
    let mut order: Vec<f64> = rpms.to_vec();
    if dir == Direction::Down {
        order.reverse();
    }
    let wmax = crate::drive_forced::DriveLinear::new(model, 1.0)?.omega_max();
    let mut out = Vec::with_capacity(order.len());
    let mut y: Option<[f64; STATE]> = None;
    let mut ylin_prev: Option<[f64; STATE]> = None;
    for &rpm in &order {
        let lin = crate::drive_forced::DriveLinear::new(model, rpm)?;
        let t = lin.period();
        let n = ((wmax * t / opts.wh).ceil() as usize).max(64);
        let h = t / n as f64;
        // Predictor: the carried-over state shifted by the change of the linear periodic
        // orbit between the two speeds (exact where both meshes stay closed; a close start
        // on a nonlinear branch otherwise).
        let pp = crate::drive_forced::periodic_parts(
            model,
            rpm,
            &crate::drive_forced::PeriodicOptions::sweep(),
        )?;
        let tp = model.preload_torque;
        let mut ylin = [0.0; STATE];
        for (i, x) in ylin.iter_mut().enumerate() {
            *x = pp.y[0][i] * tp + pp.y[0][STATE + i];
        }
        let y0 = match (y, ylin_prev) {
            (Some(v), Some(lp)) => {
                let mut w = [0.0; STATE];
                for i in 0..STATE {
                    w[i] = v[i] + ylin[i] - lp[i];
                }
                w
            }
            _ => ylin,
        };
        ylin_prev = Some(ylin);
        let sys = DriveContact::new(model, ConstantSpeed::rpm(rpm, model.load_torque));
        let (n_tr, n_rec) = opts.periods_at(t);
        let tr = run(&sys, 0.0, y0, h, n * n_tr, usize::MAX);
        let mut ys = tr.final_state;
        // Settle: period by period until the one-period change is below the tolerance.
        let extra = (opts.settle_time / t).ceil() as usize;
        let sc = ys.iter().map(|v| v.abs()).fold(f64::MIN_POSITIVE, f64::max);
        for _ in 0..extra {
            let r = run(&sys, 0.0, ys, h, n, usize::MAX).final_state;
            let d = (0..STATE).map(|i| (r[i] - ys[i]).abs()).fold(0.0, f64::max);
            ys = r;
            if d.partial_cmp(&(opts.settle_tolerance * sc)) != Some(std::cmp::Ordering::Greater) {
                break;
            }
        }
        let mut spread = 0.0f64;
        let mut fr = [[f64::INFINITY, f64::NEG_INFINITY]; 2];
        let mut lost = [0.0; 2];
        let mut imp = [0.0; 2];
        let (mut pmin, mut pmax) = (f64::INFINITY, f64::NEG_INFINITY);
        let scale = ys.iter().map(|v| v.abs()).fold(f64::MIN_POSITIVE, f64::max);
        for _ in 0..n_rec {
            let r = run(&sys, 0.0, ys, h, n, 1);
            for c in 0..2 {
                if model.meshes[c].is_some() {
                    fr[c][0] = fr[c][0].min(r.events[c].min_force);
                    fr[c][1] = fr[c][1].max(r.events[c].max_force);
                    lost[c] += r.events[c].lost_fraction / n_rec as f64;
                    imp[c] += r.events[c].back_flank_impacts.len() as f64 / n_rec as f64;
                } else {
                    fr[c] = [0.0, 0.0];
                }
            }
            for &p in &r.position_error_arcsec {
                pmin = pmin.min(p);
                pmax = pmax.max(p);
            }
            let d = (0..STATE)
                .map(|i| (r.final_state[i] - ys[i]).abs())
                .fold(0.0, f64::max);
            spread = spread.max(d / scale);
            ys = r.final_state;
        }
        if ys.iter().any(|v| !v.is_finite()) {
            return Err(crate::drive_forced::DriveForcedError::Numerical {
                rpm,
                what: "nonlinear sweep diverged".into(),
            });
        }
        y = Some(ys);
        out.push(SweepPoint {
            rpm,
            force: fr,
            lost_fraction: lost,
            impacts_per_period: imp,
            position_error_ptp_arcsec: pmax - pmin,
            poincare_spread: spread,
        });
    }
    if dir == Direction::Down {
        out.reverse();
    }
    Ok(out)
}

/// A periodic orbit of the nonlinear drive at constant speed found by shooting.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShootResult {
    /// Pinion speed (rpm).
    pub rpm: f64,
    /// State (q, q') at t = 0 (mesh angle 0) on the orbit.
    pub y0: [f64; STATE],
    /// Newton iterations.
    pub iterations: usize,
    /// Final residual ‖P(y0) − y0‖ / ‖y0‖ (max norms).
    pub residual: f64,
    /// Converged to the tolerance.
    pub converged: bool,
    /// Spectral radius of the finite-difference monodromy of the period map (includes the
    /// jumps of the piecewise vector field at the contact changes); < 1: stable orbit.
    pub spectral_radius: f64,
    /// Contact events over one period of the orbit.
    pub events: [MeshEvents; 2],
    /// RK4 steps per mesh period.
    pub steps_per_period: usize,
}

/// Periodic orbit of the nonlinear drive at `rpm` by Newton on the period map P(y) − y = 0,
/// started from `guess` (default: the linear periodic orbit). The Jacobian of P is taken by
/// forward differences (relative step 1e-7 of each coordinate group's size), which follows
/// the contact changes; each Newton step is backtracked until the residual drops; the start
/// is first run for 0.3 s toward the attractor. Tolerance 1e-11 relative, at most 40
/// iterations.
pub fn shoot(
    model: &DriveModel,
    rpm: f64,
    guess: Option<[f64; STATE]>,
    wh: f64,
) -> Result<ShootResult, crate::drive_forced::DriveForcedError> {
    let lin = crate::drive_forced::DriveLinear::new(model, rpm)?;
    let t = lin.period();
    let n = ((lin.omega_max() * t / wh).ceil() as usize).max(64);
    let h = t / n as f64;
    let y_start = match guess {
        Some(g) => g,
        None => {
            let pp = crate::drive_forced::periodic_parts(
                model,
                rpm,
                &crate::drive_forced::PeriodicOptions::sweep(),
            )?;
            let tp = model.preload_torque;
            let mut v = [0.0; STATE];
            for (i, x) in v.iter_mut().enumerate() {
                *x = pp.y[0][i] * tp + pp.y[0][STATE + i];
            }
            v
        }
    };
    let sys = DriveContact::new(model, ConstantSpeed::rpm(rpm, model.load_torque));
    let map = |y: &[f64; STATE]| run(&sys, 0.0, *y, h, n, usize::MAX).final_state;
    let group = |y: &[f64; STATE]| {
        let q = y[..DOF].iter().map(|v| v.abs()).fold(0.0, f64::max);
        let v = y[DOF..].iter().map(|v| v.abs()).fold(0.0, f64::max);
        (
            q.max(f64::MIN_POSITIVE),
            v.max(q * lin.we).max(f64::MIN_POSITIVE),
        )
    };
    let norm = |y: &[f64; STATE], r: &[f64; STATE]| {
        let (sq, sv) = group(y);
        (0..STATE)
            .map(|i| r[i].abs() / if i < DOF { sq } else { sv })
            .fold(0.0, f64::max)
    };
    // Approach the attractor first (0.3 s of running), then Newton with backtracking.
    let settle = ((0.3 / t).ceil() as usize).clamp(2, 400);
    let mut y = run(&sys, 0.0, y_start, h, n * settle, usize::MAX).final_state;
    let mut iterations = 0;
    let mut residual = f64::INFINITY;
    let mut jac = [[0.0; STATE]; STATE];
    for it in 0..40 {
        let p = map(&y);
        let mut g = [0.0; STATE];
        for i in 0..STATE {
            g[i] = p[i] - y[i];
        }
        residual = norm(&y, &g);
        // Jacobian of P at y (also the monodromy at the solution).
        let (sq, sv) = group(&y);
        for j in 0..STATE {
            let e = 1e-7 * if j < DOF { sq } else { sv };
            let mut yj = y;
            yj[j] += e;
            let pj = map(&yj);
            for i in 0..STATE {
                jac[i][j] = (pj[i] - p[i]) / e;
            }
        }
        iterations = it;
        if residual <= 1e-11 {
            break;
        }
        let mut a = [[0.0; STATE]; STATE];
        for i in 0..STATE {
            for j in 0..STATE {
                a[i][j] = jac[i][j] - if i == j { 1.0 } else { 0.0 };
            }
        }
        let mut rhs = [0.0; STATE];
        for i in 0..STATE {
            rhs[i] = -g[i];
        }
        let Some(d) = crate::drive_forced::solve6(&a, &rhs) else {
            break;
        };
        // Backtracking: accept the largest step 2^-m that lowers the residual.
        let mut lam = 1.0;
        let mut accepted = false;
        for _ in 0..12 {
            let mut yt = y;
            for i in 0..STATE {
                yt[i] += lam * d[i];
            }
            let pt = map(&yt);
            let mut gt = [0.0; STATE];
            for i in 0..STATE {
                gt[i] = pt[i] - yt[i];
            }
            if norm(&yt, &gt) < residual {
                y = yt;
                accepted = true;
                break;
            }
            lam *= 0.5;
        }
        iterations = it + 1;
        if !accepted {
            break;
        }
    }
    if y.iter().any(|v| !v.is_finite()) {
        return Err(crate::drive_forced::DriveForcedError::Numerical {
            rpm,
            what: "shooting diverged".into(),
        });
    }
    let orbit = run(&sys, 0.0, y, h, n, usize::MAX);
    Ok(ShootResult {
        rpm,
        y0: y,
        iterations,
        residual,
        converged: residual <= 1e-11,
        spectral_radius: crate::drive_forced::spectral_radius_bound(&jac),
        events: orbit.events,
        steps_per_period: n,
    })
}
