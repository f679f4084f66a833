//! The period split into segments on which the Hill coefficient is either a trigonometric
//! polynomial (integrated by Taylor series) or constant (rectangular-wave pieces, switched-off
//! contact, κ = 0: closed-form exponentials). Allocation-free.

use std::f64::consts::PI;
use strutt_model::stiffness::rect_levels;
use strutt_model::{Harmonic, MeshStiffness, Params};

/// Allocation-free view of the stiffness k(τ).
#[derive(Debug, Clone, Copy)]
pub(crate) enum Stiff<'a> {
    /// k = 1 + Σ_j κ_j cos(jΩτ + φ_j) with at least one κ_j ≠ 0.
    Trig {
        /// Ω.
        omega: f64,
        /// Harmonics.
        harms: &'a [Harmonic],
    },
    /// Piecewise constant on at most 3 pieces of [0, T): `breaks[0..=count]` (τ), `values`.
    Pieces {
        breaks: [f64; 4],
        values: [f64; 3],
        count: usize,
    },
}

/// A segment kind: the stiffness on [t0, t1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Seg {
    /// Trigonometric stiffness (the `Stiff::Trig` of the problem).
    Trig,
    /// Constant stiffness k (a rectangular piece, κ = 0, or 0 when contact is switched off).
    Const(f64),
}

impl<'a> Stiff<'a> {
    /// View of `params.stiffness`; `one` is caller storage for the single cosine harmonic.
    pub(crate) fn of(params: &'a Params, one: &'a mut [Harmonic; 1]) -> Stiff<'a> {
        let omega = params.omega;
        let period = params.period();
        let constant = |k: f64| Stiff::Pieces {
            breaks: [0.0, period, period, period],
            values: [k, k, k],
            count: 1,
        };
        match &params.stiffness {
            MeshStiffness::Cosine { kappa, phase } => {
                if *kappa == 0.0 {
                    return constant(1.0);
                }
                one[0] = Harmonic {
                    order: 1,
                    amplitude: *kappa,
                    phase: *phase,
                };
                Stiff::Trig { omega, harms: one }
            }
            MeshStiffness::Fourier { harmonics } => {
                if harmonics.iter().all(|h| h.amplitude == 0.0) {
                    constant(1.0)
                } else {
                    Stiff::Trig {
                        omega,
                        harms: harmonics,
                    }
                }
            }
            // The tabulated shape as its kept Fourier series (the first ⌊N/2⌋ harmonics).
            MeshStiffness::Tabulated(t) if !t.cached_harmonics().is_empty() => Stiff::Trig {
                omega,
                harms: t.cached_harmonics(),
            },
            MeshStiffness::Tabulated(_) => constant(1.0),
            MeshStiffness::Rectangular {
                contact_ratio,
                stiffness_ratio,
                phase,
            } => {
                let (kd, ks) = rect_levels(*contact_ratio, *stiffness_ratio);
                let two_pi = 2.0 * PI;
                // Double contact on θ ∈ [a, a + 2·half) mod 2π, half = π(ε_α − 1), centred on
                // θ = −φ (strutt_model::MeshStiffness::Rectangular).
                let half = PI * (contact_ratio - 1.0);
                if half >= PI {
                    return constant(kd);
                }
                let a = (-phase - half).rem_euclid(two_pi);
                let b = a + 2.0 * half;
                let (th, values) = if b <= two_pi {
                    ([0.0, a, b, two_pi], [ks, kd, ks])
                } else {
                    ([0.0, b - two_pi, a, two_pi], [kd, ks, kd])
                };
                let mut breaks = th.map(|t| t / omega);
                breaks[3] = period;
                Stiff::Pieces {
                    breaks,
                    values,
                    count: 3,
                }
            }
        }
    }

    /// max |k| bound and the highest excitation frequency jΩ (0 for constant pieces).
    pub(crate) fn scales(&self) -> (f64, f64) {
        match self {
            Stiff::Trig { omega, harms } => {
                let kmax = 1.0 + harms.iter().map(|h| h.amplitude.abs()).sum::<f64>();
                let jmax = harms
                    .iter()
                    .filter(|h| h.amplitude != 0.0)
                    .map(|h| h.order)
                    .max()
                    .unwrap_or(0);
                (kmax, jmax as f64 * omega)
            }
            Stiff::Pieces { values, count, .. } => (
                values[..*count].iter().fold(0.0f64, |m, v| m.max(v.abs())),
                0.0,
            ),
        }
    }

    /// Call `f(t0, t1, seg)` for the segments of [lo, hi) with contact on.
    fn on_segments<F: FnMut(f64, f64, Seg)>(&self, lo: f64, hi: f64, f: &mut F) {
        if hi <= lo {
            return;
        }
        match self {
            Stiff::Trig { .. } => f(lo, hi, Seg::Trig),
            Stiff::Pieces {
                breaks,
                values,
                count,
            } => {
                for i in 0..*count {
                    let (a, b) = (breaks[i].max(lo), breaks[i + 1].min(hi));
                    if b > a {
                        f(a, b, Seg::Const(values[i]));
                    }
                }
            }
        }
    }

    /// Call `f(t0, t1, seg)` for the segments of [0, end), in order, with contact switched
    /// off (k = 0) on the `switches` intervals (validated: sorted, disjoint, inside [0, end]).
    pub(crate) fn for_each_segment<F: FnMut(f64, f64, Seg)>(
        &self,
        end: f64,
        switches: &[(f64, f64)],
        mut f: F,
    ) {
        let mut t = 0.0;
        for &(a, b) in switches {
            self.on_segments(t, a, &mut f);
            if b > a {
                f(a, b, Seg::Const(0.0));
            }
            t = b;
        }
        self.on_segments(t, end, &mut f);
    }
}
