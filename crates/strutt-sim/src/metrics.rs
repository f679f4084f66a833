//! Metrics of a time history: settling time, steady-state statistics, harmonics,
//! amplitude spectrum, start-up overshoot, and the mean-force identity.
//!
//! Definitions (also stated in every output):
//! - periodic reference x_p: the last simulated excitation period, extended periodically
//!   (the RK4 grid is aligned to T, so x_p(τ_k) = x(τ_{N − m + ((k − N + m) mod m)})).
//! - settling time: the last grid time at which |x − x_p| exceeds `settle_fraction` × the
//!   steady peak-to-peak (default 2 %). Reported only if the history is settled, i.e. the
//!   last two periods agree to a tenth of that threshold.
//! - steady statistics: over the last period (mean, min, max, peak-to-peak, RMS about the
//!   mean).
//! - harmonics: x ≈ a₀ + Σ A_k cos(kΩτ + φ_k) from the DFT of the last period.
//! - overshoot: max x over the whole history minus the steady max (≥ 0).
//! - mean-force identity: averaging the equation over a period of a periodic orbit gives
//!   ⟨k(τ) f(x)⟩ = F̄; the relative residual is reported.

use serde::Serialize;
use std::f64::consts::PI;
use strutt_model::Params;

use crate::simulate::TimeHistory;

/// Harmonics reported (orders 1..=this).
pub const HARMONICS: usize = 10;
/// Periods in the steady window of the spectrum.
pub const SPECTRUM_PERIODS: usize = 8;
/// Highest spectrum frequency, in units of ω_n (and at least 3 Ω).
pub const SPECTRUM_MAX_FREQ: f64 = 3.0;
/// Cap on spectrum lines.
pub const SPECTRUM_MAX_LINES: usize = 4000;

/// Statistics of the steady state (last period).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SteadyStats {
    /// Mean.
    pub mean: f64,
    /// Minimum.
    pub min: f64,
    /// Maximum.
    pub max: f64,
    /// max − min.
    pub peak_to_peak: f64,
    /// RMS about the mean.
    pub rms: f64,
}

/// One harmonic of the steady state, x ≈ a₀ + Σ A_k cos(kΩτ + φ_k).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HarmonicAmplitude {
    /// Order k (multiples of the mesh frequency).
    pub order: usize,
    /// Amplitude A_k.
    pub amplitude: f64,
    /// Phase φ_k (rad).
    pub phase: f64,
}

/// One line of the amplitude spectrum.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SpectrumLine {
    /// Frequency ω/ω_n (non-dimensional).
    pub frequency: f64,
    /// One-sided amplitude.
    pub amplitude: f64,
}

/// All metrics of a history.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Metrics {
    /// Settling time (None if not settled within the horizon: absent from the JSON, and
    /// `not_settled` says why).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub settling_time: Option<f64>,
    /// Why there is no settling time (present exactly when `settling_time` is absent).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub not_settled: Option<String>,
    /// Threshold fraction of the steady peak-to-peak used for the settling time.
    pub settle_fraction: f64,
    /// The settling-time definition, in words.
    pub settle_definition: String,
    /// Whether the last two periods agree to a tenth of the settling threshold.
    pub settled: bool,
    /// max |x(last period) − x(previous period)| / peak-to-peak.
    pub periodicity_residual: f64,
    /// Steady statistics (last period).
    pub steady: SteadyStats,
    /// Mean a₀ and harmonics 1..=10 of the last period.
    pub harmonics: Vec<HarmonicAmplitude>,
    /// Amplitude spectrum of the steady window (up to 8 periods).
    pub spectrum: Vec<SpectrumLine>,
    /// Start-up overshoot: max x over the history − steady max (≥ 0).
    pub overshoot: f64,
    /// Overshoot relative to the steady peak-to-peak.
    pub overshoot_ratio: f64,
    /// |⟨k(τ) f(x)⟩ − F̄| / max(|F̄|, peak-to-peak) over the last period.
    pub mean_force_residual: f64,
}

fn stats(x: &[f64]) -> SteadyStats {
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let (min, max) = x
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let rms = (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();
    SteadyStats {
        mean,
        min,
        max,
        peak_to_peak: max - min,
        rms,
    }
}

/// DFT coefficient of `x` (uniform samples over `periods` periods) at `k` cycles per window:
/// returns (amplitude, phase) with x ≈ A cos(2π k t/L + φ).
fn dft(x: &[f64], k: f64) -> (f64, f64) {
    let n = x.len();
    let (mut re, mut im) = (0.0, 0.0);
    let w = 2.0 * PI * k / n as f64;
    // rotating phasor by recurrence (re-seeded every 1024 samples to bound rounding drift)
    let (mut c, mut s) = (1.0f64, 0.0f64);
    let (cw, sw) = (w.cos(), w.sin());
    for (i, &v) in x.iter().enumerate() {
        if i % 1024 == 0 {
            let a = w * i as f64;
            c = a.cos();
            s = a.sin();
        }
        re += v * c;
        im -= v * s;
        let c2 = c * cw - s * sw;
        s = s * cw + c * sw;
        c = c2;
    }
    let scale = if k == 0.0 { 1.0 } else { 2.0 } / n as f64;
    ((re * re + im * im).sqrt() * scale, im.atan2(re))
}

/// Compute the metrics of a history (see the module docs for the definitions).
pub fn compute_metrics(params: &Params, h: &TimeHistory, settle_fraction: f64) -> Metrics {
    let m = h.steps_per_period;
    let n = h.x.len() - 1; // last index
    let periods = n / m;
    let last = if periods >= 1 {
        &h.x[n - m..n]
    } else {
        &h.x[..]
    };
    let steady = stats(last);
    let pp = steady.peak_to_peak;
    let threshold = settle_fraction * pp;
    // Periodicity of the last two periods.
    let periodicity_residual = if periods >= 2 {
        let d = (0..m)
            .map(|i| (h.x[n - m + i] - h.x[n - 2 * m + i]).abs())
            .fold(0.0, f64::max);
        if pp > 0.0 { d / pp } else { d }
    } else {
        f64::INFINITY
    };
    let settled =
        periods >= 2 && periodicity_residual * pp <= 0.1 * threshold.max(f64::MIN_POSITIVE);
    let settling_time = if settled {
        let base = (n - m) as isize;
        let mut last_exceed: Option<usize> = None;
        for k in (0..=n).rev() {
            let j = (k as isize - base).rem_euclid(m as isize) as usize;
            if (h.x[k] - h.x[n - m + j]).abs() > threshold {
                last_exceed = Some(k);
                break;
            }
        }
        Some(last_exceed.map_or(0.0, |k| h.tau[k]))
    } else {
        None
    };
    // Harmonics of the last period.
    let mut harmonics = Vec::with_capacity(HARMONICS + 1);
    if periods >= 1 {
        for k in 0..=HARMONICS {
            let (a, ph) = dft(last, k as f64);
            harmonics.push(HarmonicAmplitude {
                order: k,
                amplitude: a,
                phase: if k == 0 { 0.0 } else { ph },
            });
        }
    }
    // Spectrum of the steady window.
    let sp = periods.clamp(1, SPECTRUM_PERIODS).min(periods.max(1));
    let window = if periods >= 1 {
        &h.x[n - sp * m..n]
    } else {
        &h.x[..]
    };
    let df = params.omega / sp as f64;
    let fmax = SPECTRUM_MAX_FREQ.max(3.0 * params.omega);
    let lines = ((fmax / df).floor() as usize).min(SPECTRUM_MAX_LINES);
    let spectrum = (0..=lines)
        .map(|j| SpectrumLine {
            frequency: j as f64 * df,
            amplitude: dft(window, j as f64).0,
        })
        .collect();
    let peak = h.x.iter().fold(f64::NEG_INFINITY, |a, &b| a.max(b));
    let overshoot = (peak - steady.max).max(0.0);
    // Mean-force identity over the last period.
    let f = params.backlash_fn();
    let mean_kf = if periods >= 1 {
        (0..m)
            .map(|i| params.stiffness_at(h.tau[n - m + i]) * f.f(h.x[n - m + i]))
            .sum::<f64>()
            / m as f64
    } else {
        f64::NAN
    };
    let scale = params.fbar.abs().max(pp).max(f64::MIN_POSITIVE);
    Metrics {
        not_settled: settling_time.is_none().then(|| {
            format!(
                "|x − x_p| still exceeds {:.3} % of the steady peak-to-peak near the end of the run (last two periods differ by {:.3e} of it): not settled within τ_end",
                100.0 * settle_fraction,
                periodicity_residual
            )
        }),
        settling_time,
        settle_fraction,
        settle_definition: format!(
            "last time |x − x_p| exceeds {:.3} % of the steady peak-to-peak, x_p = last simulated period extended periodically",
            100.0 * settle_fraction
        ),
        settled,
        periodicity_residual,
        steady,
        harmonics,
        spectrum,
        overshoot,
        overshoot_ratio: if pp > 0.0 { overshoot / pp } else { 0.0 },
        mean_force_residual: (mean_kf - params.fbar).abs() / scale,
    }
}
