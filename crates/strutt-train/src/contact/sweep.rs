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

/// Speed scale (rpm) of the arclength: the unknowns are (y / ‖y₀‖, rpm / this).
pub const ARC_RPM_SCALE: f64 = 100.0;
/// Samples of the Hermite interpolant of rpm(s) across a fold.
const FOLD_SAMPLES: usize = 10_000;
/// Relative speed step of the central difference ∂P/∂rpm.
const RPM_DIFF: f64 = 1e-7;

/// Options of the pseudo-arclength continuation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ArcOptions {
    /// First step (scaled arclength, default 0.05).
    pub step: f64,
    /// Largest step (default 0.2).
    pub max_step: f64,
    /// Smallest step before the continuation gives up (default 1e-6).
    pub min_step: f64,
    /// Most points (default 2000).
    pub max_points: usize,
    /// Corrector iterations per step (default 8).
    pub max_corrector: usize,
}

impl Default for ArcOptions {
    fn default() -> Self {
        ArcOptions {
            step: 0.05,
            max_step: 0.2,
            min_step: 1e-6,
            max_points: 2000,
            max_corrector: 8,
        }
    }
}

/// A fold located on the arclength branch (the sign change of d rpm / ds).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Fold {
    /// Speed (rpm), interpolated between the two points where d rpm / ds changes sign.
    pub rpm: f64,
    /// Index of the point after the fold.
    pub point: usize,
}

/// The branch of the pseudo-arclength continuation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArcBranch {
    /// Converged orbits along the arclength.
    pub points: Vec<ContactOrbit>,
    /// Folds.
    pub folds: Vec<Fold>,
    /// Why it stopped before the end speed, if it did.
    pub stop: Option<String>,
}

/// P(y), Φ and ∂P/∂rpm.
type MapJacobian = (Vec<f64>, Vec<f64>, Vec<f64>);

/// P(y) and its Jacobian (Φ, ∂P/∂rpm) at `rpm`.
fn map_and_jacobian(
    train: &GearTrain,
    rpm: f64,
    preload: f64,
    y: &[f64],
    opts: &ContactOptions,
) -> Result<MapJacobian, ContactError> {
    use super::flow::WalkMode;
    let mut model = ContactModel::new(train, rpm, preload, opts)?;
    let w = model.walk(y, &WalkMode::Events, true, false)?;
    let h = RPM_DIFF * rpm;
    let mut mp = ContactModel::new(train, rpm + h, preload, opts)?;
    let mut mm = ContactModel::new(train, rpm - h, preload, opts)?;
    let yp = mp.walk(y, &WalkMode::Events, false, false)?.y;
    let ym = mm.walk(y, &WalkMode::Events, false, false)?.y;
    let dp: Vec<f64> = yp
        .iter()
        .zip(&ym)
        .map(|(a, b)| (a - b) / (2.0 * h))
        .collect();
    Ok((w.y, w.phi.expect("asked for"), dp))
}

/// Solve the (ns+1) square system a x = b (row-major) in place.
fn solve_square(a: &[f64], b: &mut [f64]) -> bool {
    let n = b.len();
    match super::linalg::Lu::new(a, n) {
        Some(lu) => {
            lu.solve(b);
            b.iter().all(|v| v.is_finite())
        }
        None => false,
    }
}

/// Pseudo-arclength continuation of the periodic orbit from `rpm_start` towards `rpm_end`
/// in (y, rpm): tangent predictor, Newton corrector on [P(y) − y; tᵀ(x − x_pred)] with the
/// exact monodromy and ∂P/∂rpm by central differences of the exact map; the step grows after
/// an easy corrector and halves after a failed one; folds where d rpm/ds changes sign.
#[allow(clippy::too_many_arguments)]
pub fn continue_arclength(
    train: &GearTrain,
    preload: f64,
    rpm_start: f64,
    rpm_end: f64,
    start: Option<&[f64]>,
    opts: &ContactOptions,
    shooting: &ShootingOptions,
    arc: &ArcOptions,
) -> Result<ArcBranch, ContactError> {
    if !(arc.step > 0.0 && arc.max_step >= arc.step && arc.min_step > 0.0) {
        return Err(ContactError::invalid(
            "arclength options",
            format!("{arc:?}"),
            "0 < min_step, 0 < step ≤ max_step",
        ));
    }
    let first = solve(train, rpm_start, preload, start, opts, shooting)?;
    let ns = first.y0.len();
    let ys = first
        .y0
        .iter()
        .fold(0.0f64, |a, v| a.max(v.abs()))
        .max(f64::MIN_POSITIVE);
    let dir = (rpm_end - rpm_start).signum();
    // Scaled unknowns x = (y / ys, rpm / rs).
    let mut x: Vec<f64> = first.y0.iter().map(|v| v / ys).collect();
    x.push(rpm_start / ARC_RPM_SCALE);
    let mut t = vec![0.0; ns + 1];
    t[ns] = dir;
    let mut branch = ArcBranch {
        points: vec![first],
        folds: vec![],
        stop: None,
    };
    let mut s = arc.step;
    let bordered = |jy: &[f64], jr: &[f64], tv: &[f64]| {
        // [[Φ − I, ∂P/∂r̃pm]; tᵀ]
        let m = ns + 1;
        let mut a = vec![0.0; m * m];
        for i in 0..ns {
            for j in 0..ns {
                a[i * m + j] = jy[i * ns + j] - f64::from(u8::from(i == j));
            }
            a[i * m + ns] = jr[i];
        }
        a[ns * m..].copy_from_slice(tv);
        a
    };
    // The tangent at the first point: [J; tᵀ_prev] t = [0; 1].
    let tangent = |x: &[f64], t_prev: &[f64]| -> Result<Vec<f64>, ContactError> {
        let y: Vec<f64> = x[..ns].iter().map(|v| v * ys).collect();
        let (_, phi, dp) = map_and_jacobian(train, x[ns] * ARC_RPM_SCALE, preload, &y, opts)?;
        let jr: Vec<f64> = dp.iter().map(|v| v * ARC_RPM_SCALE / ys).collect();
        let a = bordered(&phi, &jr, t_prev);
        let mut b = vec![0.0; ns + 1];
        b[ns] = 1.0;
        if !solve_square(&a, &mut b) {
            return Err(ContactError::Numerical {
                rpm: x[ns] * ARC_RPM_SCALE,
                what: "the bordered Jacobian is singular (a branch point)".into(),
            });
        }
        let n = b.iter().map(|v| v * v).sum::<f64>().sqrt();
        Ok(b.iter().map(|v| v / n).collect())
    };
    t = tangent(&x, &t)?;
    while branch.points.len() < arc.max_points {
        let rpm_now = x[ns] * ARC_RPM_SCALE;
        if (rpm_end - rpm_now) * dir <= 0.0 {
            break;
        }
        // Predictor and corrector.
        let xp: Vec<f64> = x.iter().zip(&t).map(|(a, b)| a + s * b).collect();
        let mut xc = xp.clone();
        let mut ok = false;
        let mut iters = 0;
        let mut residual = 0.0;
        for it in 0..arc.max_corrector {
            iters = it + 1;
            let rpm = xc[ns] * ARC_RPM_SCALE;
            if !(rpm.is_finite() && rpm > 0.0) {
                break;
            }
            let y: Vec<f64> = xc[..ns].iter().map(|v| v * ys).collect();
            let Ok((py, phi, dp)) = map_and_jacobian(train, rpm, preload, &y, opts) else {
                break;
            };
            let jr: Vec<f64> = dp.iter().map(|v| v * ARC_RPM_SCALE / ys).collect();
            let mut rhs: Vec<f64> = (0..ns).map(|i| -(py[i] - y[i]) / ys).collect();
            let rn = rhs.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            rhs.push(-(0..=ns).map(|i| t[i] * (xc[i] - xp[i])).sum::<f64>());
            let xn = xc[..ns].iter().fold(0.0f64, |a, v| a.max(v.abs()));
            if rn <= shooting.tolerance * xn && it > 0 {
                residual = rn / xn;
                ok = true;
                break;
            }
            let a = bordered(&phi, &jr, &t);
            if !solve_square(&a, &mut rhs) {
                break;
            }
            for i in 0..=ns {
                xc[i] += rhs[i];
            }
        }
        if !ok {
            s *= 0.5;
            if s < arc.min_step {
                branch.stop = Some(format!(
                    "the corrector failed with the step at its minimum {} near {rpm_now:.4} rpm",
                    arc.min_step
                ));
                return Ok(branch);
            }
            continue;
        }
        let rpm = xc[ns] * ARC_RPM_SCALE;
        let y: Vec<f64> = xc[..ns].iter().map(|v| v * ys).collect();
        let mut model = ContactModel::new(train, rpm, preload, opts)?;
        let o = super::orbit::analyze(train, &mut model, &y, iters, residual, 0)?;
        let t_new = tangent(&xc, &t)?;
        if t_new[ns] * t[ns] < 0.0 {
            // d rpm/ds changed sign: a fold between the two points, at the extremum of the
            // cubic Hermite interpolant of rpm(s) (values and slopes d rpm/ds at both ends).
            let h = x
                .iter()
                .zip(&xc)
                .map(|(a, b)| (a - b) * (a - b))
                .sum::<f64>()
                .sqrt();
            let (r0, r1) = (x[ns], xc[ns]);
            let (d0, d1) = (t[ns] * h, t_new[ns] * h);
            let herm = |u: f64| {
                let (u2, u3) = (u * u, u * u * u);
                (2.0 * u3 - 3.0 * u2 + 1.0) * r0
                    + (u3 - 2.0 * u2 + u) * d0
                    + (-2.0 * u3 + 3.0 * u2) * r1
                    + (u3 - u2) * d1
            };
            let ext = (0..=FOLD_SAMPLES)
                .map(|k| herm(k as f64 / FOLD_SAMPLES as f64))
                .fold(if d0 > 0.0 { f64::MIN } else { f64::MAX }, |a, v| {
                    if d0 > 0.0 { a.max(v) } else { a.min(v) }
                });
            branch.folds.push(Fold {
                rpm: ext * ARC_RPM_SCALE,
                point: branch.points.len(),
            });
        }
        branch.points.push(o);
        x = xc;
        t = t_new;
        if iters <= 3 {
            s = (1.5 * s).min(arc.max_step);
        }
    }
    if branch.points.len() >= arc.max_points {
        branch.stop = Some(format!("{} points reached (max_points)", arc.max_points));
    }
    Ok(branch)
}
