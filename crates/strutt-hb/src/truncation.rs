//! The number of harmonics H: fixed, or chosen automatically from an estimate of the
//! truncation error ([`crate::HarmonicBalance::truncation_error`]).
//!
//! Estimate: the residual of the H-solution z in the 2H-system, i.e. the harmonics
//! H+1..2H of k f(x) that the H-system drops, r_p (exact, from the contact pieces). Harmonic p of the response error is
//! then ≈ r_p / |1 − p²Ω² + 2iζpΩ| (the diagonal of the operator, exact for κ = 0, b = 0),
//! and the estimate is ‖δ‖₂ / ‖z_dyn‖₂, the error relative to the dynamic part of x.
//! For the linear drive the coefficients decay geometrically and so does the estimate; with
//! impacts k f(x) has kinks and the decay is algebraic (∝ p⁻²).

use crate::balance::HarmonicBalance;
use crate::error::HbError;
use serde::{Deserialize, Serialize};
use strutt_model::Params;

/// How H is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Harmonics {
    /// Exactly this H.
    Fixed(usize),
    /// The smallest H (from `min`, growing) whose estimated relative truncation error is at
    /// most `tolerance`; an error if `max` is not enough.
    Auto {
        /// Relative truncation tolerance.
        tolerance: f64,
        /// Smallest H tried.
        min: usize,
        /// Largest H allowed.
        max: usize,
    },
}

/// Default tolerance of the automatic H for the linear (b = 0) drive.
pub const LINEAR_TOLERANCE: f64 = 1e-12;
/// Default tolerance of the automatic H with backlash (impacts: algebraic decay).
pub const BACKLASH_TOLERANCE: f64 = 1e-4;
/// Default smallest automatic H.
pub const AUTO_MIN: usize = 3;
/// Default largest automatic H.
pub const AUTO_MAX: usize = 120;

impl Harmonics {
    /// The default automatic choice for `params` (tighter for the linear drive).
    pub fn auto_for(params: &Params) -> Self {
        Harmonics::Auto {
            tolerance: if params.backlash == 0.0 {
                LINEAR_TOLERANCE
            } else {
                BACKLASH_TOLERANCE
            },
            min: AUTO_MIN,
            max: AUTO_MAX,
        }
    }

    /// Validate the ranges.
    pub fn validate(&self) -> Result<(), HbError> {
        let bad = |field, value: String, allowed: String| HbError::InvalidOption {
            field,
            value,
            allowed,
        };
        match *self {
            Harmonics::Fixed(h) => {
                if h == 0 || h > crate::balance::MAX_HARMONICS {
                    return Err(bad(
                        "harmonics",
                        h.to_string(),
                        format!("in [1, {}]", crate::balance::MAX_HARMONICS),
                    ));
                }
            }
            Harmonics::Auto {
                tolerance,
                min,
                max,
            } => {
                if !(tolerance.is_finite() && tolerance > 0.0 && tolerance < 1.0) {
                    return Err(bad(
                        "harmonics.tolerance",
                        tolerance.to_string(),
                        "in (0, 1)".into(),
                    ));
                }
                if min == 0 || max < min || max > crate::balance::MAX_HARMONICS {
                    return Err(bad(
                        "harmonics.max",
                        format!("{min}..{max}"),
                        format!("1 ≤ min ≤ max ≤ {}", crate::balance::MAX_HARMONICS),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// The linear (b = 0) harmonic-balance solution at one Ω.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LinearSolution {
    /// Coefficients [a₀, a₁, b₁, …].
    pub z: Vec<f64>,
    /// H used.
    pub harmonics: usize,
    /// Estimated relative truncation error.
    pub truncation_error: f64,
}

/// Periodic response of the linear drive (the backlash of `params` is ignored: b = 0) at Ω,
/// with H fixed or chosen automatically.
pub fn solve_linear(
    params: &Params,
    omega: f64,
    harmonics: Harmonics,
) -> Result<LinearSolution, HbError> {
    harmonics.validate()?;
    let p = Params {
        backlash: 0.0,
        omega,
        ..params.clone()
    };
    let max_order = p.ste.iter().map(|s| s.order as usize).max().unwrap_or(1);
    let solve_at = |h: usize| -> Result<LinearSolution, HbError> {
        let mut hb = HarmonicBalance::new(&p, h)?;
        let mut z = vec![0.0; hb.dim()];
        hb.full_contact_solution(omega, &mut z)?;
        let truncation_error = hb.truncation_error(&z, omega);
        Ok(LinearSolution {
            z,
            harmonics: h,
            truncation_error,
        })
    };
    match harmonics {
        Harmonics::Fixed(h) => solve_at(h),
        Harmonics::Auto {
            tolerance,
            min,
            max,
        } => {
            let mut h = min.max(max_order);
            loop {
                let s = solve_at(h)?;
                if s.truncation_error <= tolerance {
                    return Ok(s);
                }
                if h >= max {
                    return Err(HbError::TruncationNotReached {
                        omega,
                        harmonics: h,
                        error: s.truncation_error,
                        tolerance,
                    });
                }
                h = (h + 1 + h / 4).min(max);
            }
        }
    }
}
