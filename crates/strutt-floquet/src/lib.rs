//! strutt-floquet — Floquet stability of the parametrically excited gear mesh.
//!
//! For the homogeneous linear mesh x'' + 2ζx' + k(Ωτ) x = 0 (state (x, x'), period
//! T = 2π/Ω) the monodromy Φ(T) decides stability: its eigenvalues, the Floquet
//! multipliers μ, must all lie inside the unit circle (ρ = max |μ| < 1). For this 2×2 system
//! det Φ = e^{−2ζT} (Liouville), so stability is |tr Φ| < 1 + det Φ and is lost only through
//! μ = −1 (flip, period-2T response, odd tongues Ω ≈ 2/n) or μ = +1 (divergence, even
//! tongues). See docs/theory.md §2.
//!
//! Method ([`Method::HighOrder`], the default):
//! 1. exact damping shift x = e^{−ζτ} y to the Hill equation y'' + (k − ζ²) y = 0
//!    ([`hill`](crate) module docs);
//! 2. half-period symmetry Φ_y(T) = R Φ_y(T/2)⁻¹ R Φ_y(T/2) for even stiffness;
//! 3. a variable-order Taylor-series integrator for trigonometric stiffness (one sin/cos pair
//!    per harmonic per step; step from the natural and the excitation frequency, order from
//!    the tolerance), closed-form exponentials on constant pieces (rectangular wave, κ = 0,
//!    contact switched off).
//!
//! [`Method::Rk4`] integrates the original damped system with the workspace's classic RK4
//! (`strutt_ode::Rk4`), the independent cross-check.
//!
//! Entry points: [`analyze`] (full result), [`trace_det`] (allocation-free fast path for
//! maps), [`analyze_hill_pieces`] (linearisation about a periodic orbit with tooth
//! separation), [`analyze_monodromy`] (verdict for a monodromy computed elsewhere, any N),
//! [`monodromy`] (generic N-dimensional monodromy).
//!
//! The whole drive (two pinions on one bull gear, docs/theory.md §5): [`drive`] — the 6×6
//! monodromy by an N-DOF Taylor recurrence with an exact scalar damping shift and exact
//! exponentials on constant pieces ([`drive_monodromy`]), the classic-RK4 cross-check
//! ([`drive_monodromy_rk4`]), and [`analyze_drive`] (multipliers by faer, flip / divergence /
//! Neimark–Sacker, the tongue's mode or mode pair, Liouville residual).

mod dense;
pub mod drive;
pub mod eig_small;
mod error;
mod hill;
mod options;
mod result;
mod rk4path;
mod segments;
mod taylor;

pub use drive::{
    DriveFloquetResult, DriveInstability, DrivePoint, DriveWorkspace, TongueKind, TongueLabel,
    analyze_drive, drive_monodromy, drive_monodromy_in, drive_monodromy_rk4, drive_point,
};
pub use error::FloquetError;
pub use options::{
    DEFAULT_TOLERANCE, FloquetOptions, MAX_STEPS, MAX_TOLERANCE, MIN_TOLERANCE, Method,
};
pub use result::{
    Complex64, FloquetResult, Instability, RESIDUAL_FLOOR, ROUNDING_FLOOR, Verdict,
    analyze_monodromy, boundary_functions, entry_accuracy, instability_field, is_stable_2x2,
    multipliers_2x2, residual_ok, rho_bounds_2x2, verdict_2x2, verdict_from_bounds,
};

/// One map point: (tr, det) of Φ(T), ρ, the method's own Liouville residual and its
/// rounding amplification, and the verdict — the per-point kernel of every stability map
/// (raster and shards), equal bit for bit to what [`analyze`] decides at the same point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapPoint {
    /// tr Φ(T).
    pub trace: f64,
    /// det Φ(T).
    pub det: f64,
    /// ρ = max |μ| from the closed-form 2×2 multipliers of (tr, det).
    pub spectral_radius: f64,
    /// The method's Liouville residual (as [`FloquetResult::liouville_residual`]).
    pub residual: f64,
    /// Its rounding amplification (as [`FloquetResult::det_condition`]).
    pub det_condition: f64,
    /// The verdict ([`verdict_2x2`] with [`entry_accuracy`]).
    pub verdict: Verdict,
}

impl MapPoint {
    /// Whether the point passes its accuracy check ([`residual_ok`]).
    pub fn accurate(&self, tolerance: f64) -> bool {
        residual_ok(tolerance, self.residual, self.det_condition)
    }
}

/// The per-point map kernel: allocation-free, no validation (the caller validates `params`,
/// `opts` and the work once per map).
#[inline]
pub fn map_point(params: &Params, opts: &FloquetOptions) -> MapPoint {
    let (trace, det, residual, det_condition) = match opts.method {
        Method::HighOrder => {
            let h = hill::hill_monodromy(params, opts, &[]);
            let e = (-params.zeta * params.period()).exp();
            // tr Φ_x = e^{L − ζT} tr Φ̃_y (L = 0 unless the Hill product was rescaled).
            let et = (h.log_scale - params.zeta * params.period()).exp();
            (et * h.tr_y, e * e * h.det_y, h.residual, h.det_condition)
        }
        Method::Rk4 => {
            let (phi, _) = rk4path::rk4_monodromy(params, opts, &[]);
            let det = phi[0][0] * phi[1][1] - phi[0][1] * phi[1][0];
            let expected = (-2.0 * params.zeta * params.period()).exp();
            (
                phi[0][0] + phi[1][1],
                det,
                (det / expected - 1.0).abs(),
                hill::det_condition(&phi, expected),
            )
        }
    };
    let mu = multipliers_2x2(trace, det);
    let spectral_radius = mu.iter().map(|m| m.norm()).fold(0.0, f64::max);
    let verdict = verdict_2x2(
        trace,
        det,
        entry_accuracy(opts.tolerance, residual, det_condition),
    );
    MapPoint {
        trace,
        det,
        spectral_radius,
        residual,
        det_condition,
        verdict,
    }
}
pub use rk4path::monodromy;

use strutt_model::Params;

/// Floquet analysis of the homogeneous linear mesh x'' + 2ζx' + k(Ωτ)x = 0 at `params`
/// (forcing and backlash ignored): multipliers, exponents, ρ, margin, monodromy, verdict,
/// instability type and the Liouville residual.
///
/// Errors: invalid parameters or options (the message names the field and its range), or a
/// non-finite monodromy.
pub fn analyze(params: &Params, opts: &FloquetOptions) -> Result<FloquetResult, FloquetError> {
    analyze_hill_pieces(params, &[], opts)
}

/// (tr Φ(T), det Φ(T)) of the homogeneous mesh: the allocation-free fast path for stability
/// maps (with [`boundary_functions`]). No validation: the caller validates `params` and
/// `opts` once per map.
#[inline]
pub fn trace_det(params: &Params, opts: &FloquetOptions) -> (f64, f64) {
    match opts.method {
        Method::HighOrder => {
            let h = hill::hill_monodromy(params, opts, &[]);
            let e = (-params.zeta * params.period()).exp();
            let et = (h.log_scale - params.zeta * params.period()).exp();
            (et * h.tr_y, e * e * h.det_y)
        }
        Method::Rk4 => {
            let (phi, _) = rk4path::rk4_monodromy(params, opts, &[]);
            (
                phi[0][0] + phi[1][1],
                phi[0][0] * phi[1][1] - phi[0][1] * phi[1][0],
            )
        }
    }
}

/// Floquet analysis of the linearisation about a periodic orbit of the backlash system:
/// A(τ) = [[0, 1], [−k(τ) f'(x*(τ)), −2ζ]] with f' = 0 (teeth separated, contact switched
/// off) on the τ-intervals `[a, b)` of `switches` and f' = 1 elsewhere. The intervals must be
/// sorted, disjoint and inside [0, T]; integration splits exactly at the switching times
/// (closed-form exponentials on the switched-off pieces). With no intervals this is
/// [`analyze`]. The Liouville identity det Φ = e^{−2ζT} still holds (tr A = −2ζ).
pub fn analyze_hill_pieces(
    params: &Params,
    switches: &[(f64, f64)],
    opts: &FloquetOptions,
) -> Result<FloquetResult, FloquetError> {
    params.validate("")?;
    opts.validate()?;
    let period = params.period();
    validate_switches(switches, period)?;
    check_work(params, opts)?;
    let zeta = params.zeta;
    let non_finite = |what: &str| FloquetError::NonFinite {
        omega: params.omega,
        zeta,
        what: what.to_string(),
    };
    let res = match opts.method {
        Method::HighOrder => {
            let h = hill::hill_monodromy(params, opts, switches);
            if !(h.tr_y.is_finite() && h.phi_y.iter().flatten().all(|v| v.is_finite())) {
                return Err(non_finite("Hill monodromy overflowed"));
            }
            let phi = hill::unshift(&h.phi_y, zeta, period, h.log_scale);
            result::result_2x2(
                phi,
                h.tr_y,
                h.det_y,
                h.log_scale,
                zeta,
                period,
                h.residual,
                h.det_condition,
                h.steps,
                *opts,
            )
        }
        Method::Rk4 => {
            let (phi, steps) = rk4path::rk4_monodromy(params, opts, switches);
            if !phi.iter().flatten().all(|v| v.is_finite()) {
                return Err(non_finite("RK4 monodromy overflowed"));
            }
            let tr = phi[0][0] + phi[1][1];
            let det = phi[0][0] * phi[1][1] - phi[0][1] * phi[1][0];
            // Liouville: det Φ = exp(∫ tr A) = exp(−2ζT).
            let residual = (det / (-2.0 * zeta * period).exp() - 1.0).abs();
            let cond = hill::det_condition(&phi, (-2.0 * zeta * period).exp());
            result::result_2x2(phi, tr, det, 0.0, 0.0, period, residual, cond, steps, *opts)
        }
    };
    check_result(params, res)
}

/// Largest ω·h accepted for a forced `Rk4` step count (the step the default choice never
/// exceeds; ω the largest natural or excitation frequency).
pub const RK4_MAX_FORCED_WH: f64 = 0.5;
/// Largest ω·h accepted for a forced `HighOrder` step count (a Taylor step converges to
/// 1e-16 within the order cap up to about ω·h = 10).
pub const HIGH_ORDER_MAX_FORCED_WH: f64 = 8.0;

/// ω·L over the integrated span and the number of steps it needs, for `params` and `opts`
/// (forced or chosen from the tolerance): the work estimate checked before integrating.
fn work(params: &Params, opts: &FloquetOptions) -> (f64, f64, f64) {
    let mut one = [hill::NO_HARMONIC];
    let stiff = segments::Stiff::of(params, &mut one);
    let period = params.period();
    match opts.method {
        Method::HighOrder => {
            let w = taylor::omega_eff(&stiff, params.zeta);
            let trig = matches!(stiff, segments::Stiff::Trig { .. });
            let span = if opts.symmetry && trig && params.stiffness.is_even() {
                0.5 * period
            } else {
                period
            };
            let wl = w * span;
            let n = if trig {
                (wl / taylor::RHO_TARGET).ceil()
            } else {
                3.0
            };
            (wl, n, HIGH_ORDER_MAX_FORCED_WH)
        }
        Method::Rk4 => {
            let theta = rk4path::rk4_scale(params, &stiff);
            let n = rk4path::default_rk4_steps_f(theta, opts.tolerance);
            (theta, n, RK4_MAX_FORCED_WH)
        }
    }
}

/// Check the work of an analysis at `params` before integrating: the step count (forced or
/// chosen) within [`MAX_STEPS`], and a forced count not coarser than ω·h ≤
/// [`RK4_MAX_FORCED_WH`] / [`HIGH_ORDER_MAX_FORCED_WH`].
pub fn check_work(params: &Params, opts: &FloquetOptions) -> Result<(), FloquetError> {
    let (wl, n, max_wh) = work(params, opts);
    let cap = MAX_STEPS as f64;
    let needed = match opts.steps {
        Some(s) => s as f64,
        None => n,
    };
    if needed.is_nan() || needed > cap {
        // n grows like 1/Ω (RK4: like Ω^(-5/4)); the Ω where it meets the cap.
        let p = if opts.method == Method::Rk4 {
            1.25
        } else {
            1.0
        };
        return Err(FloquetError::TooMuchWork {
            omega: params.omega,
            needed,
            cap,
            min_omega: params.omega * (needed / cap).powf(1.0 / p),
        });
    }
    if let Some(s) = opts.steps {
        let wh = wl / s as f64;
        if wh > max_wh {
            return Err(FloquetError::TooFewSteps {
                steps: s,
                minimum: (wl / max_wh).ceil() as u64,
                method: match opts.method {
                    Method::HighOrder => "high-order",
                    Method::Rk4 => "rk4",
                },
                omega: params.omega,
                wh,
                max_wh,
            });
        }
    }
    Ok(())
}

/// The accuracy check of a computed result: every number finite and the Liouville residual
/// within max(tolerance, [`RESIDUAL_FLOOR`]).
fn check_result(params: &Params, r: FloquetResult) -> Result<FloquetResult, FloquetError> {
    let finite = r.spectral_radius.is_finite()
        && r.trace.is_finite()
        && r.det.is_finite()
        && r.liouville_residual.is_finite()
        && r.spectral_radius_error.is_finite()
        && r.det_condition.is_finite()
        && r.multipliers.iter().all(|v| v.is_finite())
        && r.exponents.iter().all(|v| v.is_finite())
        && r.monodromy.iter().flatten().all(|v| v.is_finite());
    if !finite {
        return Err(FloquetError::NonFinite {
            omega: params.omega,
            zeta: params.zeta,
            what: format!(
                "a multiplier, exponent or monodromy entry is not finite (ρ = {}, δρ = {}, cond = {}, exponents {:?})",
                r.spectral_radius, r.spectral_radius_error, r.det_condition, r.exponents
            ),
        });
    }
    if !result::residual_ok(r.options.tolerance, r.liouville_residual, r.det_condition) {
        let limit = r.options.tolerance.max(RESIDUAL_FLOOR) * r.det_condition.max(1.0);
        return Err(FloquetError::Inaccurate {
            residual: r.liouville_residual,
            tolerance: limit,
            omega: params.omega,
            zeta: params.zeta,
            steps: r.steps,
        });
    }
    Ok(r)
}

fn validate_switches(switches: &[(f64, f64)], period: f64) -> Result<(), FloquetError> {
    let mut prev = 0.0;
    for (index, &(a, b)) in switches.iter().enumerate() {
        let bad = |reason: String| FloquetError::Switches {
            index,
            a,
            b,
            reason,
        };
        if !(a.is_finite() && b.is_finite()) {
            return Err(bad("bounds must be finite".into()));
        }
        if a >= b {
            return Err(bad("need a < b".into()));
        }
        if a < prev {
            return Err(bad(format!(
                "intervals must be sorted, disjoint and inside [0, T]; this one starts before {prev}"
            )));
        }
        if b > period {
            return Err(bad(format!("must end by T = {period}")));
        }
        prev = b;
    }
    Ok(())
}
