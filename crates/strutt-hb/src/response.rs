//! The periodic response at one operating point: the orbit's statistics, harmonics, contact
//! state, Floquet stability (from `strutt-floquet`, the one source of truth), and the checks
//! that every converged orbit must pass (mean-force identity, Liouville).

use crate::balance::{HarmonicBalance, NewtonOptions, Piece};
use crate::error::HbError;
use crate::fourier::{self, amplitude_phase, harmonics_of, rms_about_mean};
use crate::piecewise::{PiecewiseMesh, SolverMethod, periodic_response_exact};
use crate::truncation::Harmonics;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use strutt_floquet::{FloquetOptions, Instability, analyze_hill_pieces};
use strutt_model::Params;
use strutt_model::backlash::{Backlash, Contact};

/// Contact state of a periodic orbit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactState {
    /// Teeth in drive-side contact all period (x > b everywhere).
    NoImpact,
    /// The teeth separate (|x| ≤ b) during part of the period, never touching the back side.
    SingleSided,
    /// Back-side contact (x < −b) during part of the period.
    DoubleSided,
}

/// One harmonic of the response: a_k cos kθ + b_k sin kθ = amplitude · sin(kθ + phase).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HarmonicAmplitude {
    /// Order k (multiples of the mesh frequency).
    pub order: usize,
    /// Amplitude sqrt(a_k² + b_k²).
    pub amplitude: f64,
    /// Phase (rad).
    pub phase: f64,
}

/// Floquet stability of an orbit (the linearisation about it, with contact switched off
/// where the teeth are separated).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OrbitStability {
    /// Asymptotically stable (ρ < 1, `verdict` stable).
    pub stable: bool,
    /// The Floquet verdict with its error estimate: stable, marginal (|ρ − 1| within δρ, e.g.
    /// every orbit of an undamped mesh) or unstable.
    pub verdict: strutt_floquet::Verdict,
    /// Multipliers (serialized as [re, im]), descending modulus.
    pub multipliers: Vec<strutt_floquet::Complex64>,
    /// Spectral radius ρ.
    pub spectral_radius: f64,
    /// How stability is lost (`Some` exactly when unstable; JSON `"none"` otherwise).
    #[serde(with = "strutt_floquet::instability_field")]
    pub instability: Option<Instability>,
    /// tr Φ(T).
    pub trace: f64,
    /// det Φ(T).
    pub det: f64,
    /// Liouville residual |det Φ / e^{−2ζT} − 1| reported by the Floquet solver.
    pub liouville_residual: f64,
}

impl OrbitStability {
    /// Period-doubling indicator (1 + μ₁)(1 + μ₂) = 1 + tr Φ + det Φ: negative iff one real
    /// multiplier is beyond −1.
    pub fn flip_indicator(&self) -> f64 {
        1.0 + self.trace + self.det
    }
    /// Fold indicator (1 − μ₁)(1 − μ₂) = 1 − tr Φ + det Φ: negative iff one real multiplier
    /// is beyond +1.
    pub fn fold_indicator(&self) -> f64 {
        1.0 - self.trace + self.det
    }
}

/// The periodic response at one Ω.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PeriodicResponse {
    /// Ω.
    pub omega: f64,
    /// Number of harmonics H.
    pub harmonics: usize,
    /// Mean a₀.
    pub mean: f64,
    /// min x over the period.
    pub min: f64,
    /// max x over the period.
    pub max: f64,
    /// Peak-to-peak max − min.
    pub peak_to_peak: f64,
    /// Half peak-to-peak.
    pub amplitude: f64,
    /// min x' = dx/dτ over the period (located: the exact flow at the segment ends and the
    /// zeros of x''; harmonic balance at the zeros of the series' x'').
    #[serde(default)]
    pub velocity_min: f64,
    /// max x' = dx/dτ over the period (located as `velocity_min`).
    #[serde(default)]
    pub velocity_max: f64,
    /// RMS about the mean, sqrt(Σ (a_k² + b_k²)/2).
    pub rms: f64,
    /// Harmonic amplitudes and phases, k = 1..H.
    pub harmonic_amplitudes: Vec<HarmonicAmplitude>,
    /// Contact state.
    pub contact: ContactState,
    /// Fraction of the period with the teeth separated (|x| ≤ b).
    pub separated_fraction: f64,
    /// Fraction of the period in back-side contact (x < −b).
    pub back_contact_fraction: f64,
    /// Contact pieces over one period, in θ = Ωτ.
    pub pieces: Vec<Piece>,
    /// Floquet stability.
    pub stability: OrbitStability,
    /// ⟨k(τ) f(x(τ))⟩ by independent Gauss–Legendre quadrature on the contact pieces.
    pub mean_force: f64,
    /// |⟨k f(x)⟩ − F̄| (the mean-force identity; ≈ Newton tolerance).
    pub mean_force_residual: f64,
    /// Estimated relative truncation error of H harmonics (see [`crate::truncation`]).
    pub truncation_error: f64,
    /// Mesh-force statistics F / (k_m l_c) over the period (see `strutt_model::view`),
    /// sampled at [`force_samples`] equal steps.
    pub force: strutt_model::ForceStats,
    /// Coefficients z = [a₀, a₁, b₁, …] (for the exact flow: the Fourier coefficients of
    /// the exact orbit by quadrature, `harmonics` of them, a description, not a truncation).
    pub coefficients: Vec<f64>,
    /// How the orbit was computed.
    #[serde(default)]
    pub method: SolverMethod,
    /// State (x, x') at τ = 0 of the exact orbit (exact flow only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial_state: Option<[f64; 2]>,
}

/// Samples per period of the mesh-force statistics of an orbit with H harmonics:
/// max(512, 8H) (at least 8 per period of the highest harmonic).
pub fn force_samples(h: usize) -> usize {
    (8 * h).max(512)
}

/// Mesh-force statistics of the orbit with coefficients `z` at Ω.
pub fn orbit_force(params: &Params, z: &[f64], omega: f64) -> strutt_model::ForceStats {
    let n = force_samples(harmonics_of(z.len()));
    let p = params.with_omega(omega);
    strutt_model::ForceStats::from_samples(
        &p,
        (0..n).map(|i| {
            let theta = 2.0 * PI * i as f64 / n as f64;
            let d = fourier::eval(z, theta);
            (theta, d[0], d[1] * omega)
        }),
    )
    .expect("n ≥ 512 samples")
}

impl PeriodicResponse {
    /// The orbit's state (x, x') at the times `taus`: from the exact flow for the piecewise
    /// solver (`params` are the orbit's), from the Fourier series for harmonic balance.
    pub fn states_at(&self, params: &Params, taus: &[f64]) -> Result<Vec<[f64; 2]>, HbError> {
        if let (SolverMethod::PiecewiseExact, Some(y0)) = (self.method, self.initial_state) {
            return PiecewiseMesh::new(params)?.states_at(self.omega, y0, taus);
        }
        Ok(taus
            .iter()
            .map(|&t| {
                let d = fourier::eval(&self.coefficients, self.omega * t);
                [d[0], d[1] * self.omega]
            })
            .collect())
    }

    /// The orbit sampled at `n` equally spaced times over one period: (τ, x, x').
    pub fn orbit(&self, n: usize) -> Vec<[f64; 3]> {
        let t = 2.0 * PI / self.omega;
        (0..=n)
            .map(|i| {
                let tau = t * i as f64 / n as f64;
                let d = fourier::eval(&self.coefficients, self.omega * tau);
                [tau, d[0], d[1] * self.omega]
            })
            .collect()
    }
}

/// Gauss–Legendre nodes and weights on [−1, 1] (Newton on P_n, Golub–Welsch-free).
pub(crate) fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut x = vec![0.0; n];
    let mut w = vec![0.0; n];
    for i in 0..n.div_ceil(2) {
        let mut t = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 0.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, t);
            for k in 2..=n {
                let p2 = ((2 * k - 1) as f64 * t * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            dp = n as f64 * (t * p1 - p0) / (t * t - 1.0);
            let dt = p1 / dp;
            t -= dt;
            if dt.abs() < 1e-16 {
                break;
            }
        }
        x[i] = -t;
        x[n - 1 - i] = t;
        w[i] = 2.0 / ((1.0 - t * t) * dp * dp);
        w[n - 1 - i] = w[i];
    }
    (x, w)
}

/// Nodes of the mean-force quadrature per sub-interval.
const GL_NODES: usize = 16;

/// ⟨k f(x)⟩ = (1/2π) ∫ k(θ) f(x(θ)) dθ by composite 16-point Gauss–Legendre on each contact
/// piece (the integrand is smooth there), with sub-intervals of at most 16 / (H + J) rad:
/// n-point Gauss–Legendre integrates e^{iωt} on [−1, 1] with error ≈ (eω / 4n)^{2n}, which
/// for n = 16 and ω = (H + J)·L/2 ≤ 8 is ≈ 1e-15, so the trigonometric polynomial of
/// degree H + J is integrated to rounding. Independent
/// of the closed-form coefficients used by the residual.
pub fn mean_force(hb: &HarmonicBalance, z: &[f64]) -> f64 {
    let (gx, gw) = gauss_legendre(GL_NODES);
    let f = Backlash::new(hb.backlash());
    let degree = (harmonics_of(z.len()) + hb.stiffness_order()).max(1) as f64;
    let mut total = 0.0;
    for piece in hb.pieces() {
        if piece.region == Contact::Separated {
            continue;
        }
        let len = piece.end - piece.start;
        let m = ((len * degree / 16.0).ceil() as usize).max(1);
        let hl = len / m as f64;
        for j in 0..m {
            let c = piece.start + (j as f64 + 0.5) * hl;
            for (x, w) in gx.iter().zip(&gw) {
                let th = c + 0.5 * hl * x;
                let xv = fourier::eval(z, th)[0];
                total += w * 0.5 * hl * hb.stiffness_at(th) * f.f(xv);
            }
        }
    }
    total / (2.0 * PI)
}

/// The τ-intervals [a, b) ⊂ [0, T) with the teeth separated, sorted (split at the period
/// boundary), for `strutt_floquet::analyze_hill_pieces`.
pub fn separation_intervals(pieces: &[Piece], omega: f64) -> Vec<(f64, f64)> {
    let two_pi = 2.0 * PI;
    let t = two_pi / omega;
    let mut out = Vec::new();
    for p in pieces.iter().filter(|p| p.region == Contact::Separated) {
        let (mut a, mut b) = (p.start, p.end);
        if a < 0.0 {
            a += two_pi;
            b += two_pi;
        }
        if b <= two_pi {
            out.push((a, b));
        } else {
            out.push((a, two_pi));
            out.push((0.0, b - two_pi));
        }
    }
    let mut v: Vec<(f64, f64)> = out
        .into_iter()
        .map(|(a, b)| ((a / omega).max(0.0), (b / omega).min(t)))
        .filter(|(a, b)| b > a)
        .collect();
    v.sort_by(|x, y| x.0.total_cmp(&y.0));
    v
}

/// Everything about the converged orbit `z` of `hb` at Ω (stability included), with the
/// truncation estimate.
pub fn analyze_orbit(
    hb: &mut HarmonicBalance,
    params: &Params,
    z: &[f64],
    omega: f64,
    floquet: &FloquetOptions,
) -> Result<PeriodicResponse, HbError> {
    let truncation_error = hb.truncation_error(z, omega);
    hb.update_pieces(z);
    let (min, _, max, _) = hb.grid().extrema(z);
    let h = harmonics_of(z.len());
    let two_pi = 2.0 * PI;
    let frac = |c: Contact| {
        hb.pieces()
            .iter()
            .filter(|p| p.region == c)
            .fold(0.0, |acc, p| acc + (p.end - p.start))
            / two_pi
    };
    let (separated_fraction, back_contact_fraction) =
        (frac(Contact::Separated), frac(Contact::Back));
    let contact = if back_contact_fraction > 0.0 {
        ContactState::DoubleSided
    } else if separated_fraction > 0.0 {
        ContactState::SingleSided
    } else {
        ContactState::NoImpact
    };
    let switches = separation_intervals(hb.pieces(), omega);
    let p = params.with_omega(omega);
    let fr = analyze_hill_pieces(&p, &switches, floquet).map_err(|e| HbError::Floquet {
        omega,
        message: e.to_string(),
    })?;
    let stability = OrbitStability {
        stable: fr.verdict == strutt_floquet::Verdict::Stable,
        verdict: fr.verdict,
        multipliers: fr.multipliers.clone(),
        spectral_radius: fr.spectral_radius,
        instability: fr.instability,
        trace: fr.trace,
        det: fr.det,
        liouville_residual: fr.liouville_residual,
    };
    let mf = mean_force(hb, z);
    // x' = Ω dx/dθ.
    let (dmin, dmax) = fourier::derivative_extrema(z);
    Ok(PeriodicResponse {
        omega,
        harmonics: h,
        mean: z[0],
        min,
        max,
        peak_to_peak: max - min,
        amplitude: 0.5 * (max - min),
        velocity_min: omega * dmin,
        velocity_max: omega * dmax,
        rms: rms_about_mean(z),
        harmonic_amplitudes: (1..=h)
            .map(|k| {
                let (amplitude, phase) = amplitude_phase(z, k);
                HarmonicAmplitude {
                    order: k,
                    amplitude,
                    phase,
                }
            })
            .collect(),
        contact,
        separated_fraction,
        back_contact_fraction,
        pieces: hb.pieces().to_vec(),
        stability,
        mean_force: mf,
        mean_force_residual: (mf - params.fbar).abs(),
        truncation_error,
        force: orbit_force(params, z, omega),
        coefficients: z.to_vec(),
        method: SolverMethod::HarmonicBalance,
        initial_state: None,
    })
}

/// Options of a single-point response.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ResponseOptions {
    /// Number of harmonics (default: automatic, [`Harmonics::auto_for`]; absent from the
    /// JSON when automatic — the response's `harmonics` gives the H used).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub harmonics: Option<Harmonics>,
    /// Newton options.
    pub newton: NewtonOptions,
    /// Floquet options.
    pub floquet: FloquetOptions,
    /// Solver (default: automatic, [`SolverMethod::auto_for`]: the exact piecewise flow for
    /// rectangular or constant stiffness, harmonic balance otherwise). `harmonics` applies to
    /// harmonic balance only. Absent from the JSON when automatic (the response's `method`
    /// gives the solver used).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub method: Option<SolverMethod>,
}

/// The periodic response at `params.omega` by the solver of `opts.method` (automatic by
/// default): the exact piecewise flow ([`periodic_response_exact`]) or harmonic balance
/// ([`periodic_response_hb`]).
pub fn periodic_response(
    params: &Params,
    opts: &ResponseOptions,
) -> Result<PeriodicResponse, HbError> {
    params.validate("")?;
    match opts
        .method
        .unwrap_or_else(|| SolverMethod::auto_for(params))
    {
        SolverMethod::PiecewiseExact if PiecewiseMesh::supports(params) => {
            periodic_response_exact(params, &opts.newton, &opts.floquet).map(|r| r.0)
        }
        SolverMethod::PiecewiseExact => Err(HbError::InvalidOption {
            field: "method",
            value: "piecewise_exact".into(),
            allowed: "harmonic_balance for a smooth (cosine κ > 0 or Fourier) stiffness".into(),
        }),
        SolverMethod::HarmonicBalance => periodic_response_hb(params, opts),
    }
}

/// The periodic response at `params.omega` by harmonic balance: Newton from the full-contact (linear) orbit
/// x = b + y_lin; H fixed or grown until the truncation estimate meets the tolerance (each
/// H warm-started from the previous solution).
///
/// With backlash several periodic orbits may coexist at one Ω (between folds); this returns
/// the one that Newton reaches from the full-contact orbit. `strutt frc` traces them all.
///
/// Truncation: H fixed, or grown (×1.5, from the same start as [`crate::frequency_response`])
/// until the estimate meets the tolerance; at the cap the result is returned with its
/// estimate (`truncation_error` above the tolerance) — the same rule as the curve, whose
/// caller decides (the CLI warns and exits 3 in both commands).
pub fn periodic_response_hb(
    params: &Params,
    opts: &ResponseOptions,
) -> Result<PeriodicResponse, HbError> {
    params.validate("")?;
    opts.newton.validate()?;
    let choice = opts
        .harmonics
        .unwrap_or_else(|| Harmonics::auto_for(params));
    choice.validate()?;
    let omega = params.omega;
    let max_order = params
        .ste
        .iter()
        .map(|s| s.order as usize)
        .max()
        .unwrap_or(1);
    let (mut h, tol, hmax) = match choice {
        Harmonics::Fixed(h) => (h, f64::INFINITY, h),
        Harmonics::Auto {
            tolerance,
            min,
            max,
        } => (crate::frc::auto_start(params, min, max), tolerance, max),
    };
    let _ = max_order;
    let mut prev: Option<Vec<f64>> = None;
    loop {
        let mut hb = HarmonicBalance::new(params, h)?;
        let mut z = vec![0.0; hb.dim()];
        hb.full_contact_solution(omega, &mut z)?;
        let warm = prev.as_ref().map(|p| {
            let mut w = z.clone();
            w.fill(0.0);
            w[..p.len()].copy_from_slice(p);
            w
        });
        let solved = match warm {
            Some(mut w) => match hb.newton(&mut w, omega, &opts.newton) {
                Ok(_) => Ok(w),
                Err(_) => hb.newton(&mut z, omega, &opts.newton).map(|_| z),
            },
            None => hb.newton(&mut z, omega, &opts.newton).map(|_| z),
        }?;
        let r = analyze_orbit(&mut hb, params, &solved, omega, &opts.floquet)?;
        if r.truncation_error <= tol || h >= hmax {
            return Ok(r);
        }
        prev = Some(solved);
        h = crate::frc::auto_next(h, hmax);
    }
}
