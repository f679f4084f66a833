//! Natural-parameter continuation of a periodic orbit with contact over the input speed.
//!
//! From the first speed (the all-closed linear orbit as the start, or a given state) each
//! speed of the list is solved by Newton from the previous orbit's state. A step that fails,
//! or whose orbit changes contact structure (number of events) or moves more than
//! [`SweepOptions::max_change`] of its size, is halved (up to
//! [`SweepOptions::max_halvings`] times). Along the branch the multipliers locate
//!
//! - a flip (period doubling): a sign change of det(I + Φ) = Π (1 + μ_i);
//! - a Neimark–Sacker point: a change in the number of complex multipliers outside the unit
//!   circle;
//! - a contact change (grazing): a change in the number of contact events per period;
//!
//! each bracketed by two converged speeds and refined by bisection of its test function to
//! [`SweepOptions::locate_rpm`]. A fold (a real multiplier reaching +1, where the branch turns
//! back in speed) cannot be passed by a natural-parameter step: the sweep stops there and
//! says so, with the multiplier closest to +1 at the last converged speed.

use super::ContactError;
use super::flow::{ContactModel, ContactOptions};
use super::orbit::{ContactOrbit, ShootingOptions, periodic_orbit_from};
use serde::{Deserialize, Serialize};
use strutt_model::train::GearTrain;

/// Options of the sweep.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SweepOptions {
    /// Most halvings of a step (default 8).
    pub max_halvings: usize,
    /// Largest accepted change of the state between two speeds, relative to its size
    /// (default 0.5): a larger one is taken as a jump to another branch and the step halved.
    pub max_change: f64,
    /// Width (rpm) to which flip, Neimark–Sacker and contact-change points are located
    /// (default 1e-3).
    pub locate_rpm: f64,
}

impl Default for SweepOptions {
    fn default() -> Self {
        SweepOptions {
            max_halvings: 8,
            max_change: 0.5,
            locate_rpm: 1e-3,
        }
    }
}

/// What happens between two speeds of the branch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Crossing {
    /// A real multiplier through −1.
    Flip,
    /// A complex pair through the unit circle.
    NeimarkSacker,
    /// The number of contact events per period changes (a grazing contact).
    ContactChange,
}

/// A located crossing.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Located {
    /// Kind.
    pub kind: Crossing,
    /// Speed (rpm), the middle of the final bracket.
    pub rpm: f64,
    /// Final bracket width (rpm).
    pub width: f64,
}

/// Why the sweep stopped before the last speed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Stop {
    /// Last converged speed (rpm).
    pub rpm: f64,
    /// Speed that could not be reached (rpm).
    pub target: f64,
    /// The real multiplier closest to +1 at the last converged speed (a fold when near 1).
    pub mu_nearest_one: f64,
    /// Why.
    pub reason: String,
}

/// The continued branch.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Branch {
    /// Converged orbits in sweep order (the requested speeds and any halved steps).
    pub points: Vec<ContactOrbit>,
    /// Located crossings.
    pub crossings: Vec<Located>,
    /// Where and why the sweep stopped, if it did.
    pub stop: Option<Stop>,
}

fn det_sign(o: &ContactOrbit, shift: f64) -> f64 {
    // Π (1 + shift μ_i), real for a real matrix.
    let p = o
        .multipliers
        .iter()
        .fold(num_complex::Complex64::new(1.0, 0.0), |a, m| {
            a * (1.0 + shift * m)
        });
    p.re.signum()
}

fn unstable_pairs(o: &ContactOrbit) -> usize {
    o.multipliers
        .iter()
        .filter(|m| m.im.abs() > 1e-12 * m.norm() && m.norm() > 1.0)
        .count()
}

fn mu_nearest_one(o: &ContactOrbit) -> f64 {
    o.multipliers
        .iter()
        .filter(|m| m.im.abs() <= 1e-12 * m.norm())
        .map(|m| m.re)
        .fold(f64::NAN, |a, r| {
            if a.is_nan() || (r - 1.0).abs() < (a - 1.0).abs() {
                r
            } else {
                a
            }
        })
}

fn signature(o: &ContactOrbit, kind: Crossing) -> i64 {
    match kind {
        Crossing::Flip => det_sign(o, 1.0) as i64,
        Crossing::NeimarkSacker => unstable_pairs(o) as i64,
        Crossing::ContactChange => o.events.len() as i64,
    }
}

fn solve(
    train: &GearTrain,
    rpm: f64,
    preload: f64,
    guess: Option<&[f64]>,
    opts: &ContactOptions,
    shooting: &ShootingOptions,
) -> Result<ContactOrbit, ContactError> {
    let mut model = ContactModel::new(train, rpm, preload, opts)?;
    periodic_orbit_from(train, &mut model, guess, shooting)
}

/// Continue the periodic orbit over `rpms` (in the given order) at pre-load `preload`,
/// starting from `start` (a scaled state at the first speed; `None`: the linear orbit).
pub fn continue_in_speed(
    train: &GearTrain,
    preload: f64,
    rpms: &[f64],
    start: Option<&[f64]>,
    opts: &ContactOptions,
    shooting: &ShootingOptions,
    sweep: &SweepOptions,
) -> Result<Branch, ContactError> {
    if rpms.is_empty() {
        return Err(ContactError::invalid("rpms", "[]", "at least one speed"));
    }
    if !(sweep.max_change > 0.0 && sweep.locate_rpm > 0.0) {
        return Err(ContactError::invalid(
            "sweep options",
            format!("{sweep:?}"),
            "max_change > 0 and locate_rpm > 0",
        ));
    }
    let first = solve(train, rpms[0], preload, start, opts, shooting)?;
    let mut branch = Branch {
        points: vec![first],
        crossings: vec![],
        stop: None,
    };
    let accept = |prev: &ContactOrbit, o: &ContactOrbit| {
        let size = prev.y0.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let change = prev
            .y0
            .iter()
            .zip(&o.y0)
            .fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
        change <= sweep.max_change * size
    };
    for &target in &rpms[1..] {
        loop {
            let prev = branch.points.last().expect("non-empty").clone();
            let mut step = target - prev.rpm;
            let mut got = None;
            let mut last_err = String::new();
            for _ in 0..=sweep.max_halvings {
                let rpm = prev.rpm + step;
                match solve(train, rpm, preload, Some(&prev.y0), opts, shooting) {
                    // (a contact change inside the step is accepted, then located)
                    Ok(o) if accept(&prev, &o) => {
                        got = Some(o);
                        break;
                    }
                    Ok(_) => last_err = "the orbit jumped (another branch)".into(),
                    Err(e) => last_err = e.to_string(),
                }
                step *= 0.5;
            }
            let Some(o) = got else {
                branch.stop = Some(Stop {
                    rpm: prev.rpm,
                    target,
                    mu_nearest_one: mu_nearest_one(&prev),
                    reason: format!(
                        "no orbit within {} halvings of the step ({last_err}); a fold when the \
                         multiplier nearest +1 is close to it",
                        sweep.max_halvings
                    ),
                });
                return Ok(branch);
            };
            for kind in [
                Crossing::Flip,
                Crossing::NeimarkSacker,
                Crossing::ContactChange,
            ] {
                if signature(&prev, kind) != signature(&o, kind) {
                    branch.crossings.push(locate(
                        train, preload, &prev, &o, kind, opts, shooting, sweep,
                    ));
                }
            }
            let reached = o.rpm == target;
            branch.points.push(o);
            if reached {
                break;
            }
        }
    }
    Ok(branch)
}

/// Bisect the bracket [a, b] of a change of `kind` to `locate_rpm`.
#[allow(clippy::too_many_arguments)]
fn locate(
    train: &GearTrain,
    preload: f64,
    a: &ContactOrbit,
    b: &ContactOrbit,
    kind: Crossing,
    opts: &ContactOptions,
    shooting: &ShootingOptions,
    sweep: &SweepOptions,
) -> Located {
    let (mut lo, mut hi) = (a.clone(), b.clone());
    let sig_lo = signature(&lo, kind);
    while (hi.rpm - lo.rpm).abs() > sweep.locate_rpm {
        let mid = 0.5 * (lo.rpm + hi.rpm);
        match solve(train, mid, preload, Some(&lo.y0), opts, shooting) {
            Ok(o) if signature(&o, kind) == sig_lo => lo = o,
            Ok(o) => hi = o,
            Err(_) => break,
        }
    }
    Located {
        kind,
        rpm: 0.5 * (lo.rpm + hi.rpm),
        width: (hi.rpm - lo.rpm).abs(),
    }
}
