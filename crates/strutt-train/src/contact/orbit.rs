//! Periodic orbits of a gear train with contact loss: shooting on the exact period map, the
//! monodromy with saltation, Floquet multipliers and per-mesh contact reports.
//!
//! Newton on R(y₀) = P(y₀) − y₀ with the Jacobian Φ − I (Φ the exact monodromy of the
//! event-located flow: segment exponentials times saltation matrices), step halved until
//! ‖R‖_∞ decreases. Start: the all-closed linear orbit y = (I − Φ_lin)⁻¹ P_lin(0); if
//! Newton fails from there, the flow is run forward (as a simulation settles) and Newton
//! restarted where it settles.
//!
//! Reports per mesh, from the pieces of the converged orbit (each in one contact state and
//! within one subinterval of the closed form): the contact timeline, the fractions of the
//! period on the working flank, open and on the back flank, the impacts (a flank closing
//! from open), the releases, and the located extrema of the working-flank contact force
//! (≥ 0, zero while not on the working flank), of the back-flank contact force (its
//! magnitude, ≥ 0) and of the deflection u: both ends of every piece (so both sides of every
//! event and stiffness switch) and every zero of the derivative, bracketed on eight samples
//! per piece and bisected; means by 8-point Gauss–Legendre quadrature on each piece.

// Matrix code: index loops mirror the formulas.
#![allow(clippy::needless_range_loop)]

use super::ContactError;
use super::flow::{ContactEvent, ContactModel, ContactOptions, MeshPoly, Piece, WalkMode};
use super::linalg::Lu;
use crate::forced::Extrema;
use num_complex::Complex64;
use serde::{Deserialize, Serialize};
use strutt_floquet::{FloquetOptions, Verdict, analyze_monodromy, entry_accuracy};
use strutt_model::train::GearTrain;
use strutt_model::train::statics::ContactState;

/// Samples of a piece's derivative that bracket the extrema.
const EXTREMA_SAMPLES: usize = 8;
/// Bisection steps on a derivative bracket (2^-60 of a piece).
const EXTREMA_BISECT: usize = 60;
/// Gauss–Legendre nodes on [−1, 1] (8 points, positive half).
const GL8_X: [f64; 4] = [
    0.183_434_642_495_649_8,
    0.525_532_409_916_329,
    0.796_666_477_413_626_7,
    0.960_289_856_497_536_3,
];
const GL8_W: [f64; 4] = [
    0.362_683_783_378_362,
    0.313_706_645_877_887_3,
    0.222_381_034_453_374_5,
    0.101_228_536_290_376_3,
];

/// Options of the periodic solve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ShootingOptions {
    /// Newton stops when ‖P(y₀) − y₀‖_∞ ≤ tolerance × ‖y₀‖_∞ (default 1e-12).
    pub tolerance: f64,
    /// Most Newton iterations (default 40).
    pub max_iterations: usize,
    /// Most periods run forward to settle when Newton fails from the linear orbit
    /// (default 400).
    pub settle_periods: usize,
}

impl Default for ShootingOptions {
    fn default() -> Self {
        ShootingOptions {
            tolerance: 1e-12,
            max_iterations: 40,
            settle_periods: 400,
        }
    }
}

/// A stretch of the period in one contact state.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StateInterval {
    /// Start (s, in the period).
    pub t0: f64,
    /// End (s).
    pub t1: f64,
    /// State.
    pub state: ContactState,
}

/// The contact report of one mesh over the periodic orbit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MeshContact {
    /// Mesh name.
    pub name: String,
    /// Contact timeline over the period.
    pub timeline: Vec<StateInterval>,
    /// Fraction of the period on the working flank.
    pub contact_fraction: f64,
    /// Fraction of the period separated (open).
    pub separation_fraction: f64,
    /// Fraction of the period on the back flank.
    pub back_fraction: f64,
    /// Working-flank impacts (closing from open) per period.
    pub impacts: usize,
    /// Back-flank impacts per period.
    pub back_impacts: usize,
    /// Releases of the working flank (its force reaching zero) per period.
    pub releases: usize,
    /// Largest closing speed |u'| of an impact on either flank (m/s; 0 without impacts).
    pub impact_speed: f64,
    /// Working-flank contact force (N, ≥ 0; 0 while open or on the back flank).
    pub force: Extrema,
    /// Back-flank contact force magnitude (N, ≥ 0; 0 off the back flank).
    pub back_force: Extrema,
    /// Deflection u (m).
    pub deflection: Extrema,
}

/// A periodic orbit of the train with its contact events.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ContactOrbit {
    /// Input speed (rpm).
    pub rpm: f64,
    /// Common period (s).
    pub period_s: f64,
    /// Pre-load (N m).
    pub preload: f64,
    /// Scaled state y(0) = (r, dr/dτ) (the engine's coordinates).
    pub y0: Vec<f64>,
    /// Body rotations q(0) about the kinematic motion (rad).
    pub q0: Vec<f64>,
    /// Body rates q'(0) (rad/s).
    pub qdot0: Vec<f64>,
    /// ‖P(y₀) − y₀‖_∞ / ‖y₀‖_∞ at the solution.
    pub residual: f64,
    /// Newton iterations.
    pub iterations: usize,
    /// Periods run forward before Newton converged (0: converged from the linear orbit).
    pub settled_periods: usize,
    /// Floquet multipliers (descending modulus).
    pub multipliers: Vec<Complex64>,
    /// ρ.
    pub spectral_radius: f64,
    /// δρ (from the Liouville residual).
    pub spectral_radius_error: f64,
    /// Liouville residual |det Φ / e^{∫ tr A} − 1| (on the steps' determinants where the
    /// multipliers span more than the train Floquet engine's `LIOUVILLE_RANGE`).
    pub liouville_residual: f64,
    /// Verdict (the train's one verdict on ρ ± δρ).
    pub verdict: Verdict,
    /// Monodromy Φ (row-major, scaled coordinates).
    pub monodromy: Vec<f64>,
    /// Contact events over the period.
    pub events: Vec<ContactEvent>,
    /// Per mesh.
    pub meshes: Vec<MeshContact>,
    /// Every mesh on its working flank all period (the linear orbit is valid).
    pub all_closed: bool,
    /// Subintervals of the closed form in one period.
    pub subintervals: usize,
}

/// The periodic orbit of `train` at `rpm` with pre-load magnitude `preload`, from the
/// all-closed linear orbit.
pub fn periodic_orbit(
    train: &GearTrain,
    rpm: f64,
    preload: f64,
    opts: &ContactOptions,
    shooting: &ShootingOptions,
) -> Result<ContactOrbit, ContactError> {
    let mut model = ContactModel::new(train, rpm, preload, opts)?;
    periodic_orbit_from(train, &mut model, None, shooting)
}

fn validate(s: &ShootingOptions) -> Result<(), ContactError> {
    if !(s.tolerance.is_finite() && s.tolerance > 0.0 && s.tolerance < 1.0) {
        return Err(ContactError::invalid(
            "tolerance",
            s.tolerance,
            "finite in (0, 1)",
        ));
    }
    if s.max_iterations == 0 {
        return Err(ContactError::invalid("max_iterations", 0, "≥ 1"));
    }
    Ok(())
}

fn norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |a, x| a.max(x.abs()))
}

/// The all-closed linear orbit's scaled state at τ = 0: (I − Φ)⁻¹ P(0).
pub fn linear_start(model: &mut ContactModel) -> Result<Vec<f64>, ContactError> {
    let ns = model.state_dim();
    let fixed = WalkMode::Fixed(vec![ContactState::Contact; model.meshes()]);
    let w = model.walk(&vec![0.0; ns], &fixed, true, false)?;
    let phi = w.phi.expect("asked for");
    let mut ima: Vec<f64> = phi.iter().map(|v| -v).collect();
    for i in 0..ns {
        ima[i * ns + i] += 1.0;
    }
    let lu = Lu::new(&ima, ns).ok_or_else(|| ContactError::Numerical {
        rpm: model.rpm,
        what: "I − Φ of the all-closed train is singular (a multiplier at +1)".into(),
    })?;
    let mut y = w.y;
    lu.solve(&mut y);
    Ok(y)
}

/// Newton on P(y) = y from `y`; Ok(iterations) or Err(last residual).
fn newton(
    model: &mut ContactModel,
    y: &mut Vec<f64>,
    s: &ShootingOptions,
) -> Result<(usize, f64), ContactError> {
    let ns = model.state_dim();
    let mut w = model.walk(y, &WalkMode::Events, true, false)?;
    let mut r: Vec<f64> = (0..ns).map(|i| w.y[i] - y[i]).collect();
    let scale = |y: &[f64]| norm(y).max(f64::MIN_POSITIVE);
    for it in 0..s.max_iterations {
        let rn = norm(&r);
        if rn <= s.tolerance * scale(y) {
            return Ok((it, rn / scale(y)));
        }
        let phi = w.phi.as_ref().expect("asked for");
        let mut jac = phi.clone();
        for i in 0..ns {
            jac[i * ns + i] -= 1.0;
        }
        let Some(lu) = Lu::new(&jac, ns) else {
            return Err(ContactError::Numerical {
                rpm: model.rpm,
                what: "Φ − I is singular (a multiplier at +1: a fold)".into(),
            });
        };
        let mut dx: Vec<f64> = r.iter().map(|v| -v).collect();
        lu.solve(&mut dx);
        let mut lam = 1.0;
        let mut accepted = None;
        for _ in 0..30 {
            let trial: Vec<f64> = (0..ns).map(|i| y[i] + lam * dx[i]).collect();
            if let Ok(wt) = model.walk(&trial, &WalkMode::Events, true, false) {
                let rt: Vec<f64> = (0..ns).map(|i| wt.y[i] - trial[i]).collect();
                if norm(&rt) < rn || norm(&rt) <= s.tolerance * scale(&trial) {
                    accepted = Some((trial, wt, rt));
                    break;
                }
            }
            lam *= 0.5;
        }
        let Some((trial, wt, rt)) = accepted else {
            return Err(ContactError::Numerical {
                rpm: model.rpm,
                what: format!("Newton stalled at residual {:.3e}", rn / scale(y)),
            });
        };
        *y = trial;
        w = wt;
        r = rt;
    }
    let rn = norm(&r) / scale(y);
    if rn <= s.tolerance {
        return Ok((s.max_iterations, rn));
    }
    Err(ContactError::Numerical {
        rpm: model.rpm,
        what: format!(
            "Newton did not converge in {} iterations (residual {rn:.3e})",
            s.max_iterations
        ),
    })
}

/// The periodic orbit from the guess `y` (scaled state at τ = 0; `None`: the all-closed
/// linear orbit), analysed.
pub fn periodic_orbit_from(
    train: &GearTrain,
    model: &mut ContactModel,
    guess: Option<&[f64]>,
    shooting: &ShootingOptions,
) -> Result<ContactOrbit, ContactError> {
    validate(shooting)?;
    let start = match guess {
        Some(g) => g.to_vec(),
        None => linear_start(model)?,
    };
    let mut y = start.clone();
    let mut settled = 0usize;
    let (iterations, residual) = match newton(model, &mut y, shooting) {
        Ok(v) => v,
        Err(first) => {
            // Run the flow forward until successive periods agree to 1e-6, then Newton.
            y = start;
            let mut ok = false;
            for k in 0..shooting.settle_periods {
                let w = model.walk(&y, &WalkMode::Events, false, false)?;
                let d = (0..y.len()).fold(0.0f64, |a, i| a.max((w.y[i] - y[i]).abs()));
                y = w.y;
                settled = k + 1;
                if d <= 1e-6 * norm(&y) {
                    ok = true;
                    break;
                }
            }
            if !ok {
                return Err(first);
            }
            newton(model, &mut y, shooting)?
        }
    };
    analyze(train, model, &y, iterations, residual, settled)
}

/// Analyse the periodic orbit through y(0) = `y`: monodromy, Floquet, contact reports.
pub fn analyze(
    train: &GearTrain,
    model: &mut ContactModel,
    y: &[f64],
    iterations: usize,
    residual: f64,
    settled: usize,
) -> Result<ContactOrbit, ContactError> {
    let ns = model.state_dim();
    let w = model.walk(y, &WalkMode::Events, true, true)?;
    let phi = w.phi.clone().expect("asked for");
    let rows: Vec<Vec<f64>> = (0..ns)
        .map(|i| phi[i * ns..(i + 1) * ns].to_vec())
        .collect();
    let fl = analyze_monodromy(
        &rows,
        model.tau_period(),
        w.trace_integral,
        &FloquetOptions::default(),
    )
    .map_err(|e| ContactError::Numerical {
        rpm: model.rpm,
        what: format!("Floquet analysis of the monodromy: {e}"),
    })?;
    // Liouville on the period's det Φ, or on the steps where the multipliers span more than
    // LIOUVILLE_RANGE (the smallest then carry no digits); δρ = ρ ε as for every N > 2.
    let small = fl
        .multipliers
        .iter()
        .fold(f64::INFINITY, |a, m| a.min(m.norm()));
    let range = fl.spectral_radius / small;
    let liouville = if range.is_nan() || range >= crate::floquet::LIOUVILLE_RANGE {
        (w.log_det_steps - w.trace_integral).exp_m1().abs()
    } else {
        fl.liouville_residual
    };
    let rho_err =
        fl.spectral_radius * entry_accuracy(FloquetOptions::default().tolerance, liouville, 1.0);
    let verdict = crate::floquet::verdict(fl.spectral_radius, rho_err);
    let (q0, qdot0) = model.physical(y);
    let meshes = (0..model.meshes())
        .map(|m| mesh_report(train, model, &w.pieces, &w.events, m))
        .collect::<Vec<_>>();
    let all_closed = w.events.is_empty() && w.start.iter().all(|s| *s == ContactState::Contact);
    Ok(ContactOrbit {
        rpm: model.rpm,
        period_s: model.period_s,
        preload: model.preload,
        y0: y.to_vec(),
        q0,
        qdot0,
        residual,
        iterations,
        settled_periods: settled,
        multipliers: fl.multipliers.clone(),
        spectral_radius: fl.spectral_radius,
        spectral_radius_error: rho_err,
        liouville_residual: liouville,
        verdict,
        monodromy: phi,
        events: w.events,
        meshes,
        all_closed,
        subintervals: w.subintervals,
    })
}

/// Which signal of a mesh.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Signal {
    Force,
    BackForce,
    Deflection,
}

struct Acc {
    min: f64,
    t_min: f64,
    max: f64,
    t_max: f64,
    integral: f64,
}

impl Acc {
    fn new() -> Acc {
        Acc {
            min: f64::INFINITY,
            t_min: 0.0,
            max: f64::NEG_INFINITY,
            t_max: 0.0,
            integral: 0.0,
        }
    }
    fn add(&mut self, v: f64, t: f64) {
        if v < self.min {
            self.min = v;
            self.t_min = t;
        }
        if v > self.max {
            self.max = v;
            self.t_max = t;
        }
    }
}

fn mesh_report(
    train: &GearTrain,
    model: &ContactModel,
    pieces: &[Piece],
    events: &[ContactEvent],
    m: usize,
) -> MeshContact {
    let ws = model.omega_s;
    let t_per = model.period_s;
    let mut timeline: Vec<StateInterval> = Vec::new();
    for p in pieces {
        let s = p.state[m];
        let (t0, t1) = (p.tau0 / ws, p.tau1 / ws);
        match timeline.last_mut() {
            Some(last) if last.state == s => last.t1 = t1,
            _ => timeline.push(StateInterval { t0, t1, state: s }),
        }
    }
    let frac = |s: ContactState| {
        timeline
            .iter()
            .filter(|i| i.state == s)
            .map(|i| i.t1 - i.t0)
            .sum::<f64>()
            .max(0.0)
            / t_per
    };
    let mine = events.iter().filter(|e| e.mesh == m);
    let impacts = mine
        .clone()
        .filter(|e| e.to == ContactState::Contact && e.from == ContactState::Open)
        .count();
    let back_impacts = mine
        .clone()
        .filter(|e| e.to == ContactState::BackFlank)
        .count();
    let releases = mine
        .clone()
        .filter(|e| e.from == ContactState::Contact)
        .count();
    let impact_speed = mine
        .filter(|e| e.from == ContactState::Open)
        .fold(0.0f64, |a, e| a.max(e.rate.abs()));
    let mut accs = [Acc::new(), Acc::new(), Acc::new()];
    for p in pieces {
        for (k, sig) in [Signal::Force, Signal::BackForce, Signal::Deflection]
            .into_iter()
            .enumerate()
        {
            piece_extrema(model, p, m, sig, &mut accs[k]);
        }
    }
    let ext = |a: &Acc| Extrema {
        min: a.min,
        t_min: a.t_min,
        max: a.max,
        t_max: a.t_max,
        mean: a.integral / t_per,
    };
    MeshContact {
        name: train.meshes[m].name.clone(),
        contact_fraction: frac(ContactState::Contact),
        separation_fraction: frac(ContactState::Open),
        back_fraction: frac(ContactState::BackFlank),
        timeline,
        impacts,
        back_impacts,
        releases,
        impact_speed,
        force: ext(&accs[0]),
        back_force: ext(&accs[1]),
        deflection: ext(&accs[2]),
    }
}

/// Value and τ-rate of a signal on a piece at x ∈ [0, 1].
fn signal_at(
    model: &ContactModel,
    p: &Piece,
    w: &[MeshPoly],
    m: usize,
    sig: Signal,
    x: f64,
) -> (f64, f64) {
    let len = p.tau1 - p.tau0;
    let (u, du, ddu) = model.piece_signal(p, w, len, x, m);
    let l = model.law(m, p.seg);
    let ws = model.omega_s;
    let elastic_only = l.law == super::DampingLaw::Viscous;
    let c = if elastic_only { 0.0 } else { l.c };
    match sig {
        Signal::Deflection => (u, du),
        // F = k u + c u' (u' = ω_s u_τ)
        // (≥ 0 by the law; the clamp only removes rounding at a release, where F = 0)
        Signal::Force if p.state[m] == ContactState::Contact => {
            ((l.k * u + c * ws * du).max(0.0), l.k * du + c * ws * ddu)
        }
        // |F_back| = −(k v + c v'), v = u + 2b
        Signal::BackForce if p.state[m] == ContactState::BackFlank => (
            (-(l.k * (u + l.clearance) + c * ws * du)).max(0.0),
            -(l.k * du + c * ws * ddu),
        ),
        _ => (0.0, 0.0),
    }
}

fn piece_extrema(model: &ContactModel, p: &Piece, m: usize, sig: Signal, acc: &mut Acc) {
    let len = p.tau1 - p.tau0;
    if len <= 0.0 {
        return;
    }
    let ws = model.omega_s;
    let w = model.piece_polys(p, len);
    let t_of = |x: f64| (p.tau0 + x * len) / ws;
    let (va, ra) = signal_at(model, p, &w, m, sig, 0.0);
    acc.add(va, t_of(0.0));
    let mut prev = (0.0, ra);
    for i in 1..=EXTREMA_SAMPLES {
        let x = i as f64 / EXTREMA_SAMPLES as f64;
        let (v, r) = signal_at(model, p, &w, m, sig, x);
        if i == EXTREMA_SAMPLES {
            acc.add(v, t_of(x));
        }
        if (prev.1 > 0.0) != (r > 0.0) && prev.1 != 0.0 && r != 0.0 {
            let (mut a, mut b) = (prev.0, x);
            let sa = prev.1 > 0.0;
            for _ in 0..EXTREMA_BISECT {
                let mid = 0.5 * (a + b);
                if (signal_at(model, p, &w, m, sig, mid).1 > 0.0) == sa {
                    a = mid;
                } else {
                    b = mid;
                }
            }
            let xm = 0.5 * (a + b);
            acc.add(signal_at(model, p, &w, m, sig, xm).0, t_of(xm));
        }
        prev = (x, r);
    }
    // ∫ over the piece (s): 8-point Gauss–Legendre.
    let mut s = 0.0;
    for k in 0..4 {
        for sgn in [-1.0, 1.0] {
            let x = 0.5 * (1.0 + sgn * GL8_X[k]);
            s += GL8_W[k] * signal_at(model, p, &w, m, sig, x).0;
        }
    }
    acc.integral += 0.5 * s * len / ws;
}
