//! Poincaré sections at τ = kT and the detection of periodicity from them.
//!
//! The RK4 grid is aligned to the excitation period (h = T/m), so the section points
//! P_j = y(jT) are grid samples: no interpolation error.
//!
//! **Periodicity criterion** (stated in every result). A sequence P_0 … P_{n−1} of section
//! points is period-k (k = 1, 2, 3, …, up to `max_period`) when every point repeats k
//! periods later to the tolerance, relative to the orbit size:
//!
//! ```text
//! r_k = max_{k ≤ j < n} max( |x_j − x_{j−k}| / s_x , |v_j − v_{j−k}| / s_v ) ≤ tolerance
//! ```
//!
//! with s_x, s_v the peak-to-peak of x and x' over the continuous orbit (floored at
//! [`SCALE_FLOOR`] so that a steady equilibrium is period 1). At least k comparisons are
//! needed (n ≥ 2k). The reported period is the smallest such k; "not periodic within the
//! horizon" when none up to `max_period` qualifies (quasi-periodic or chaotic motion, or a
//! transient that has not decayed).

use serde::{Deserialize, Serialize};

/// Default tolerance on repeating Poincaré points, relative to the orbit size.
pub const DEFAULT_TOLERANCE: f64 = 1e-6;
/// Default largest period tested (in excitation periods).
pub const DEFAULT_MAX_PERIOD: usize = 16;
/// Absolute floor of the orbit scale (a steady equilibrium has zero peak-to-peak).
pub const SCALE_FLOOR: f64 = 1e-12;

/// Options of the periodicity test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PeriodicityOptions {
    /// Tolerance on repeating section points relative to the orbit's peak-to-peak
    /// (default [`DEFAULT_TOLERANCE`] = 1e-6).
    pub tolerance: f64,
    /// Largest period tested, in excitation periods (default [`DEFAULT_MAX_PERIOD`] = 16).
    pub max_period: usize,
}

impl Default for PeriodicityOptions {
    fn default() -> Self {
        PeriodicityOptions {
            tolerance: DEFAULT_TOLERANCE,
            max_period: DEFAULT_MAX_PERIOD,
        }
    }
}

impl PeriodicityOptions {
    /// Validate: tolerance in (0, 1), max_period ≥ 1. Returns the offending field.
    pub fn validate(&self) -> Result<(), (&'static str, f64, &'static str)> {
        if !(self.tolerance.is_finite() && self.tolerance > 0.0 && self.tolerance < 1.0) {
            return Err(("periodicity.tolerance", self.tolerance, "in (0, 1)"));
        }
        if self.max_period == 0 {
            return Err(("periodicity.max_period", 0.0, "≥ 1"));
        }
        Ok(())
    }

    /// The criterion in words (recorded in results).
    pub fn definition(&self) -> String {
        format!(
            "period k = smallest k ≤ {} with max_j |P_j − P_(j−k)| ≤ {:.1e} × peak-to-peak of the orbit (x and x' separately), P_j = y(jT) on the recorded periods",
            self.max_period, self.tolerance
        )
    }
}

/// Result of the periodicity test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Periodicity {
    /// Period-k: the points repeat every `period` excitation periods.
    Periodic {
        /// k (in excitation periods).
        period: usize,
        /// r_k reached (relative).
        residual: f64,
    },
    /// No period up to the maximum qualifies within the recorded points.
    NotPeriodic {
        /// Smallest r_k over the tested k (relative; infinite if too few points).
        residual: f64,
    },
}

impl Periodicity {
    /// The period, if periodic.
    pub fn period(&self) -> Option<usize> {
        match self {
            Periodicity::Periodic { period, .. } => Some(*period),
            Periodicity::NotPeriodic { .. } => None,
        }
    }
    /// The residual r_k reached (best over k when not periodic).
    pub fn residual(&self) -> f64 {
        match self {
            Periodicity::Periodic { residual, .. } | Periodicity::NotPeriodic { residual } => {
                *residual
            }
        }
    }
}

/// Orbit scale (peak-to-peak of x, peak-to-peak of x') of a set of states, floored.
pub fn orbit_scale<'a>(states: impl IntoIterator<Item = &'a [f64; 2]>) -> [f64; 2] {
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for s in states {
        for i in 0..2 {
            lo[i] = lo[i].min(s[i]);
            hi[i] = hi[i].max(s[i]);
        }
    }
    [
        (hi[0] - lo[0]).max(SCALE_FLOOR),
        (hi[1] - lo[1]).max(SCALE_FLOOR),
    ]
}

/// r_k of the section points (see the module docs); infinite when n < 2k.
pub fn repeat_residual(points: &[[f64; 2]], scale: [f64; 2], k: usize) -> f64 {
    let n = points.len();
    if k == 0 || n < 2 * k {
        return f64::INFINITY;
    }
    let (sx, sv) = (scale[0].max(SCALE_FLOOR), scale[1].max(SCALE_FLOOR));
    let mut r = 0.0f64;
    for j in k..n {
        let dx = (points[j][0] - points[j - k][0]).abs() / sx;
        let dv = (points[j][1] - points[j - k][1]).abs() / sv;
        r = r.max(dx).max(dv);
        if !r.is_finite() {
            return f64::INFINITY;
        }
    }
    r
}

/// Detect the period of the section points `points` (oldest first) with the orbit scale
/// `scale` (peak-to-peak of x and x' of the continuous orbit, e.g. from [`orbit_scale`]).
pub fn detect_period(
    points: &[[f64; 2]],
    scale: [f64; 2],
    opts: &PeriodicityOptions,
) -> Periodicity {
    let mut best = f64::INFINITY;
    for k in 1..=opts.max_period {
        let r = repeat_residual(points, scale, k);
        if r <= opts.tolerance {
            return Periodicity::Periodic {
                period: k,
                residual: r,
            };
        }
        best = best.min(r);
    }
    Periodicity::NotPeriodic { residual: best }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equilibrium_is_period_one() {
        let p = vec![[1.0, 0.0]; 10];
        let s = orbit_scale(&p);
        assert_eq!(
            detect_period(&p, s, &PeriodicityOptions::default()).period(),
            Some(1)
        );
    }

    #[test]
    fn too_few_points_is_not_periodic() {
        let p = vec![[1.0, 0.0]; 1];
        let r = detect_period(&p, [1.0, 1.0], &PeriodicityOptions::default());
        assert_eq!(r.period(), None);
        assert!(r.residual().is_infinite());
    }
}
