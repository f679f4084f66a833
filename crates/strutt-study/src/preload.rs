//! `preload` of any gear train: the pre-load magnitude that keeps every mesh closed, per
//! speed an interval [P_lo, P_hi] (possibly empty: then no number, the band with its edges and
//! the reason), over a speed range the largest required outside the empty bands, and over
//! speed × the phase of one mesh the map with the best placement. Exact on piecewise-constant
//! meshes (the superposition F_m(t) = F_m⁰(t) + P s_m(t) of two exact periodic orbits, the
//! extrema of the ratio −F⁰/s located on the flow).

use crate::StudyError;
use crate::case::TrainCase;
use crate::floquet::floquet_error;
use serde::{Deserialize, Serialize};
use strutt_model::error::ModelError;
use strutt_train::floquet::{
    FloquetOptions, FloquetSystem, FloquetWorkspace, Verdict, check_work, point,
};
use strutt_train::forced::ForcedError;
use strutt_train::preload::{
    PhaseAxis, PreloadMap, PreloadOptions, PreloadSweep, preload_map, preload_sweep,
};

/// Most (speed × phase) points of one pre-load study.
pub const MAX_POINTS: usize = 1_000_000;

/// The result of `preload`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum PreloadResult {
    /// One speed sweep at the case's phases.
    Sweep {
        /// The sweep.
        #[serde(flatten)]
        sweep: PreloadSweep,
        /// The case's pre-load keeps every mesh closed at every speed of the sweep.
        case_preload_sufficient: bool,
        /// Floquet stability of the all-closed linear orbit at each speed (at the case's
        /// pre-load: stability does not depend on it while every mesh stays closed). Where it
        /// is unstable (parametric resonance) the drive does not follow the orbit the
        /// pre-load is sized on.
        stability: Vec<OrbitStability>,
    },
    /// The (speed × mesh phase) map.
    Map(PreloadMap),
}

/// Stability of the linear orbit at one speed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OrbitStability {
    /// Input speed (rpm).
    pub rpm: f64,
    /// ρ.
    pub spectral_radius: f64,
    /// δρ.
    pub spectral_radius_error: f64,
    /// Verdict from ρ ± δρ.
    pub verdict: Verdict,
    /// How stability is lost (`"none"` when not unstable).
    #[serde(with = "strutt_floquet::drive::drive_instability_field")]
    pub instability: Option<strutt_train::floquet::DriveInstability>,
}

impl OrbitStability {
    /// Unstable: the orbit is not followed.
    pub fn unstable(&self) -> bool {
        self.verdict == Verdict::Unstable
    }
}

/// The stability of the all-closed orbit at every speed, parallel over speeds (each point
/// independent: the same bits for any number of threads).
fn stability(
    train: &strutt_model::train::GearTrain,
    rpms: &[f64],
) -> Result<Vec<OrbitStability>, StudyError> {
    use rayon::prelude::*;
    let opts = FloquetOptions::default();
    let sys = FloquetSystem::new(train).map_err(|e| floquet_error(e, "--rpm"))?;
    check_work(&sys, rpms[0], &opts).map_err(|e| floquet_error(e, "--rpm"))?;
    rpms.par_iter()
        .map_init(FloquetWorkspace::default, |ws, &r| {
            let p = point(&sys, r, &opts, ws).map_err(|e| floquet_error(e, "--rpm"))?;
            Ok(OrbitStability {
                rpm: r,
                spectral_radius: p.spectral_radius,
                spectral_radius_error: p.spectral_radius_error,
                verdict: p.verdict,
                instability: p.instability,
            })
        })
        .collect()
}

fn forced_error(e: ForcedError) -> StudyError {
    match e {
        ForcedError::Invalid {
            field,
            value,
            allowed,
        } => StudyError::Input(ModelError::OutOfRange {
            field,
            value,
            allowed,
        }),
        ForcedError::Unsupported(s) => StudyError::Input(ModelError::OutOfRange {
            field: "train.preload".into(),
            value: "(as given)".into(),
            allowed: s,
        }),
        other => StudyError::Numerical(other.to_string()),
    }
}

/// Pre-load sizing over `rpms`, at the case's phases or over `phase` (a mesh and its γ values).
pub fn preload_study(
    case: &TrainCase,
    rpms: &[f64],
    phase: Option<(usize, Vec<f64>)>,
) -> Result<PreloadResult, StudyError> {
    let train = &case.train;
    if train.preload.is_none() {
        return Err(ModelError::Missing {
            field: "train.preload".into(),
            hint: "pre-load sizing needs the pre-load pattern: a [train.preload] table".into(),
        }
        .into());
    }
    if rpms.is_empty() {
        return Err(ModelError::range("--rpm", 0.0, "at least one speed").into());
    }
    for w in rpms.windows(2) {
        if w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater) {
            return Err(ModelError::range("--rpm", w[1], "strictly increasing speeds").into());
        }
    }
    crate::speed::check_rpms(train, "--rpm", rpms)?;
    let opts = PreloadOptions::default();
    match phase {
        None => {
            let sweep = preload_sweep(train, rpms, &opts).map_err(forced_error)?;
            let p = train.preload_magnitude();
            let ok = sweep.bands.is_empty() && sweep.points.iter().all(|s| s.feasible(p));
            let stability = stability(train, rpms)?;
            Ok(PreloadResult::Sweep {
                sweep,
                case_preload_sufficient: ok,
                stability,
            })
        }
        Some((mesh, gammas)) => {
            if rpms.len().saturating_mul(gammas.len()) > MAX_POINTS {
                return Err(ModelError::range(
                    "--mesh-phase",
                    gammas.len() as f64,
                    format!("at most {MAX_POINTS} speed × phase points"),
                )
                .into());
            }
            for &g in &gammas {
                strutt_model::drive::check_phase("--mesh-phase", g)?;
            }
            let axis = PhaseAxis::Phase { mesh, gammas };
            Ok(PreloadResult::Map(
                preload_map(train, rpms, &axis, &opts).map_err(forced_error)?,
            ))
        }
    }
}
