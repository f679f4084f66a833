//! Reversal of the whole drive (issue 12): load torque T_L → −T_L over a ramp, motor speed
//! +n → −n through zero (trapezoidal profile), the nonlinear drive of [`crate::drive_contact`]
//! with one-sided contact at both meshes. Lost motion = the jump of the mean bull-gear
//! position error across the reversal.

// Small dense vectors and matrices indexed as in the formulas.
#![allow(clippy::needless_range_loop)]

use crate::drive_contact::{DriveContact, DriveHistory, Reversal, default_step_at, run};
use crate::drive_forced::{
    ARCSEC_PER_RAD, DriveForcedError, DriveLinear, PeriodicOptions, periodic_parts,
};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use strutt_model::drive::{DOF, DriveModel, STATE};

/// Options of a reversal run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ReverseOptions {
    /// Pinion speed before the reversal (rpm).
    pub speed_rpm: f64,
    /// Start of the reversal (s).
    pub start: f64,
    /// Speed ramp (s).
    pub speed_ramp: f64,
    /// Load ramp t_r (s).
    pub load_ramp: f64,
    /// Simulated time (s).
    pub duration: f64,
    /// RK4 step as h ω_max (default 0.1).
    pub wh: f64,
    /// Samples kept in the history (about; default 4000).
    pub samples: usize,
}

impl ReverseOptions {
    /// Validate.
    pub fn validate(&self) -> Result<(), DriveForcedError> {
        let bad = |field: &'static str, v: f64, allowed: &str| DriveForcedError::Invalid {
            field,
            value: format!("{v}"),
            allowed: allowed.into(),
        };
        for (f, v) in [
            ("speed_rpm", self.speed_rpm),
            ("start", self.start),
            ("speed_ramp", self.speed_ramp),
            ("load_ramp", self.load_ramp),
            ("duration", self.duration),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(f, v, "finite and > 0"));
            }
        }
        let end = self.start + self.speed_ramp.max(self.load_ramp);
        if self.duration <= end {
            return Err(bad(
                "duration",
                self.duration,
                &format!("> start + longest ramp = {end} s"),
            ));
        }
        if !(self.wh > 0.0 && self.wh <= 0.5) {
            return Err(bad("wh", self.wh, "in (0, 0.5]"));
        }
        if !(2..=10_000_000).contains(&self.samples) {
            return Err(bad("samples", self.samples as f64, "in [2, 10000000]"));
        }
        Ok(())
    }
}

/// One reversal run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReverseRun {
    /// What was run ("drive", "drive, half the required pre-load", "single pinion").
    pub label: String,
    /// Pre-load torque used (N m).
    pub preload_torque: f64,
    /// Mean position error over the window before the reversal (arcsec).
    pub before_arcsec: f64,
    /// Mean position error over the window at the end (arcsec).
    pub after_arcsec: f64,
    /// Lost motion |after − before| (arcsec).
    pub lost_motion_arcsec: f64,
    /// Elastic windup expected from the static compliance of the chains in contact along
    /// the static contact path, [`elastic_windup`] (arcsec).
    pub elastic_windup_arcsec: f64,
    /// Backlash seen at the bull gear, 2b / R_G (arcsec), of mesh A.
    pub backlash_arcsec: f64,
    /// Averaging window (s).
    pub window: f64,
    /// Time history.
    pub history: DriveHistory,
}

/// The three runs of `strutt reverse`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReverseStudyResult {
    /// Options.
    pub options: ReverseOptions,
    /// Required pre-load at the reversal speed (N m).
    pub required_preload: f64,
    /// The drive with its pre-load; with half the required pre-load; a single pinion
    /// (mesh B removed, no pre-load) with the same backlash.
    pub runs: Vec<ReverseRun>,
    /// Statics of the drive (case pre-load) at rest before the reversal (load T_L).
    pub at_rest_before: strutt_model::drive::Statics,
    /// Statics of the drive at rest after the reversal (load −T_L): which meshes then carry
    /// the load and which open.
    pub at_rest_after: strutt_model::drive::Statics,
}

/// Static ∂φ_G/∂T_L (rad per N m) with the present meshes in contact.
pub fn gear_compliance(model: &DriveModel) -> f64 {
    let lin = DriveLinear::new(model, 1.0).expect("1 rpm");
    let k = model.stiffness(lin.present(), 0.0, None);
    // Solve K q = (0, 0, −1) by Cramer's rule on the 3×3.
    let det = |m: &[[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let mut m2 = k;
    for row in m2.iter_mut() {
        row[2] = 0.0;
    }
    m2[2][2] = -1.0;
    det(&m2) / det(&k)
}

/// Elastic windup (rad) of a static load reversal +T_L → −T_L along the actual static
/// contact path (piecewise linear): ∫ |∂φ_G/∂T| dT over [−|T_L|, |T_L|], with both chains
/// in contact between the loads at which mesh B (T > 0) and mesh A (T < 0) let go, and the
/// one chain that carries the load beyond (a back-flank contact counts as contact; the
/// backlash crossed is not elastic and is reported separately). A drive with one mesh
/// has one chain throughout.
pub fn elastic_windup(model: &DriveModel) -> f64 {
    let tl = model.load_torque.abs();
    let present = [model.meshes[0].is_some(), model.meshes[1].is_some()];
    if present != [true, true] {
        return 2.0 * tl * gear_compliance(model).abs();
    }
    // Mesh forces with both in contact are linear in T: F_c(T) = F_c(0) + T dF_c/dT.
    let forces = |t: f64| {
        let mut m = model.clone();
        m.load_torque = t;
        let lin = DriveLinear::new(&m, 1.0).expect("1 rpm");
        crate::drive_forced::static_forces(&lin, m.preload_torque)
    };
    let (f0, f1) = (forces(0.0), forces(1.0));
    // Release loads: T_B > 0 where F_B = 0, T_A < 0 where F_A = 0 (both linear in T).
    let release = |c: usize| {
        let d = f1[c] - f0[c];
        if d == 0.0 { f64::NAN } else { -f0[c] / d }
    };
    let (t_b, t_a) = (release(1), release(0));
    let both = gear_compliance(model).abs();
    let a_only = gear_compliance(&model.without_mesh_b()).abs();
    let mut mb = model.clone();
    mb.meshes[0] = None;
    let b_only = gear_compliance(&mb).abs();
    // Both chains on [max(−T_L, T_A), min(T_L, T_B)] (empty if the pre-load is ≤ 0).
    let lo = if t_a.is_finite() && t_a < 0.0 {
        (-tl).max(t_a)
    } else {
        -tl
    };
    let hi = if t_b.is_finite() && t_b > 0.0 {
        tl.min(t_b)
    } else {
        tl
    };
    let (lo, hi) = if f0[0] > 0.0 && f0[1] > 0.0 {
        (lo, hi)
    } else {
        (0.0, 0.0)
    };
    (hi - lo) * both + (tl - hi) * a_only + (lo + tl) * b_only
}

/// One reversal run of `model` (its pre-load and meshes as given).
pub fn reverse_one(
    model: &DriveModel,
    opts: &ReverseOptions,
    label: &str,
) -> Result<ReverseRun, DriveForcedError> {
    opts.validate()?;
    let w0 = opts.speed_rpm * 2.0 * PI / 60.0;
    let kin = Reversal {
        omega0: w0,
        load0: model.load_torque,
        start: opts.start,
        speed_ramp: opts.speed_ramp,
        load_ramp: opts.load_ramp,
    };
    // Start on the linear periodic orbit at the initial speed (the steady state when both
    // meshes stay closed; otherwise a start whose transient decays before the reversal).
    let pp = periodic_parts(model, opts.speed_rpm, &PeriodicOptions::sweep())?;
    let tp = model.preload_torque;
    let mut y0 = [0.0; STATE];
    for i in 0..STATE {
        y0[i] = pp.y[0][i] * tp + pp.y[0][STATE + i];
    }
    let sys = DriveContact::new(model, kin);
    // The step resolves the free vibrations and the mesh excitation at the initial speed
    // (the fastest of the run: the reversal passes through lower speeds).
    let h0 = default_step_at(model, opts.wh, opts.speed_rpm);
    let n = (opts.duration / h0).ceil() as usize;
    let h = opts.duration / n as f64;
    let every = (n / opts.samples).max(1);
    let hist = run(&sys, 0.0, y0, h, n, every);
    if hist.final_state.iter().any(|v| !v.is_finite()) {
        return Err(DriveForcedError::Numerical {
            rpm: opts.speed_rpm,
            what: "reversal run diverged".into(),
        });
    }
    // Averaging windows: a whole number of mesh periods at the initial speed, at most a
    // third of the quiet time before the reversal and after the ramps.
    let te = 60.0 / (model.pinion_teeth as f64 * opts.speed_rpm);
    let quiet = opts
        .start
        .min(opts.duration - opts.start - opts.speed_ramp.max(opts.load_ramp));
    let nper = ((quiet / 3.0) / te).floor().max(1.0);
    let window = nper * te;
    let mean_over = |a: f64, b: f64| {
        let mut s = 0.0;
        let mut w = 0.0;
        for i in 1..hist.t.len() {
            let (t0, t1) = (hist.t[i - 1], hist.t[i]);
            let lo = t0.max(a);
            let hi = t1.min(b);
            if hi > lo {
                let f = 0.5 * (hist.position_error_arcsec[i - 1] + hist.position_error_arcsec[i]);
                s += f * (hi - lo);
                w += hi - lo;
            }
        }
        s / w
    };
    let before = mean_over(opts.start - window, opts.start);
    let after = mean_over(opts.duration - window, opts.duration);
    let b = model.meshes[0].as_ref().map_or(0.0, |m| m.backlash);
    let _ = DOF;
    Ok(ReverseRun {
        label: label.into(),
        preload_torque: tp,
        before_arcsec: before,
        after_arcsec: after,
        lost_motion_arcsec: (after - before).abs(),
        elastic_windup_arcsec: elastic_windup(model) * ARCSEC_PER_RAD,
        backlash_arcsec: b / model.r_g * ARCSEC_PER_RAD,
        window,
        history: hist,
    })
}

/// The drive, the drive at half its required pre-load, and a single pinion with the same
/// backlash (no pre-load), reversed with the same profile (parallel, deterministic).
pub fn reverse_study(
    model: &DriveModel,
    opts: &ReverseOptions,
) -> Result<ReverseStudyResult, DriveForcedError> {
    opts.validate()?;
    let req = periodic_parts(model, opts.speed_rpm, &PeriodicOptions::sweep())?
        .required_preload()
        .required;
    let mut half = model.clone();
    half.preload_torque = 0.5 * req;
    let mut single = model.without_mesh_b();
    single.preload_torque = 0.0;
    let cases = [
        (model.clone(), "drive (case pre-load)".to_string()),
        (
            half,
            format!(
                "drive, half the required pre-load ({} N m)",
                strutt_model::view::sig4(0.5 * req)
            ),
        ),
        (single, "single pinion, same backlash".to_string()),
    ];
    use rayon::prelude::*;
    let runs = cases
        .par_iter()
        .map(|(m, l)| reverse_one(m, opts, l))
        .collect::<Result<Vec<_>, _>>()?;
    let mut reversed = model.clone();
    reversed.load_torque = -model.load_torque;
    let statics_of = |m: &DriveModel| {
        m.statics().map_err(|e| DriveForcedError::Numerical {
            rpm: opts.speed_rpm,
            what: format!("statics: {e}"),
        })
    };
    Ok(ReverseStudyResult {
        options: *opts,
        required_preload: req,
        runs,
        at_rest_before: statics_of(model)?,
        at_rest_after: statics_of(&reversed)?,
    })
}
