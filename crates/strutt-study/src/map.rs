//! `map` of any gear train: Floquet stability over input speed × one parameter — the phase
//! of a mesh, the stiffness variation of a mesh (every shape, scaled about its mean), or the
//! stiffness of a spring — with the boundaries ρ = 1 refined along the speed axis.
//!
//! Rows (one parameter value each) run in parallel (rayon, one Floquet workspace per
//! worker); each row is computed sequentially, so the result is the same bits for any number
//! of threads.

use crate::StudyError;
use crate::case::TrainCase;
use crate::floquet::floquet_error;
use crate::speed::check_rpm;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use strutt_model::MeshStiffness;
use strutt_model::error::ModelError;
use strutt_model::train::GearTrain;
use strutt_train::floquet::{
    DriveInstability, FloquetOptions, FloquetPoint, FloquetSystem, FloquetWorkspace, Verdict,
    check_work, point,
};

/// Most grid points of one map (memory and work bound).
pub const MAX_POINTS: usize = 4_000_000;
/// Bisection steps of a boundary (relative bracket 2^−40 of the grid step).
const REFINE_STEPS: usize = 40;

/// The second axis of a map.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum MapParameter {
    /// The phase γ (mesh cycles, in [0, 1)) of one mesh.
    MeshPhase {
        /// Mesh name.
        mesh: String,
    },
    /// The peak-to-peak stiffness variation (% of the mean) of one mesh, its shape scaled
    /// about the mean.
    Variation {
        /// Mesh name.
        mesh: String,
    },
    /// The stiffness (N m/rad) of one spring (its damping coefficient kept).
    SpringStiffness {
        /// Spring name.
        spring: String,
    },
}

impl MapParameter {
    /// Axis label.
    pub fn label(&self) -> String {
        match self {
            MapParameter::MeshPhase { mesh } => format!("phase γ of mesh {mesh} (mesh cycles)"),
            MapParameter::Variation { mesh } => {
                format!("stiffness variation of mesh {mesh} (% peak-to-peak)")
            }
            MapParameter::SpringStiffness { spring } => {
                format!("stiffness of spring {spring} (N m/rad)")
            }
        }
    }
}

/// A boundary ρ = 1 between two grid speeds of one row, refined by bisection.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Boundary {
    /// Parameter value of the row.
    pub value: f64,
    /// Input speed (rpm) where ρ = 1.
    pub rpm: f64,
    /// Final bracket width (rpm).
    pub rpm_error: f64,
    /// true: stable below this speed, unstable above.
    pub entering: bool,
    /// Instability type on the unstable side.
    #[serde(with = "strutt_floquet::drive::drive_instability_field")]
    pub instability: Option<DriveInstability>,
}

/// The map.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainMap {
    /// The parameter of the rows.
    pub parameter: MapParameter,
    /// Input speeds (rpm).
    pub rpm: Vec<f64>,
    /// Parameter values (rows).
    pub values: Vec<f64>,
    /// ρ[row][column].
    pub spectral_radius: Vec<Vec<f64>>,
    /// δρ.
    pub spectral_radius_error: Vec<Vec<f64>>,
    /// ln ρ / T (per unit τ = ω_ref t).
    pub exponent: Vec<Vec<f64>>,
    /// Verdicts.
    pub verdict: Vec<Vec<Verdict>>,
    /// Instability types (`"none"` where not unstable).
    pub instability: Vec<Vec<String>>,
    /// Refined boundaries.
    pub boundaries: Vec<Boundary>,
    /// Fraction of stable points.
    pub stable_fraction: f64,
    /// Largest Liouville residual.
    pub liouville_residual_max: f64,
}

fn peak_to_peak(shape: &MeshStiffness) -> f64 {
    let (lo, hi) = shape.bounds();
    hi - lo
}

/// The shape with its variation about the mean scaled by `s` (mean 1 kept).
fn scaled(shape: &MeshStiffness, s: f64) -> MeshStiffness {
    match shape {
        MeshStiffness::Cosine { kappa, phase } => MeshStiffness::Cosine {
            kappa: kappa * s,
            phase: *phase,
        },
        MeshStiffness::Fourier { harmonics } => MeshStiffness::Fourier {
            harmonics: harmonics
                .iter()
                .map(|h| strutt_model::Harmonic {
                    amplitude: h.amplitude * s,
                    ..*h
                })
                .collect(),
        },
        MeshStiffness::Rectangular {
            contact_ratio,
            stiffness_ratio,
            phase,
        } => {
            let (kd, ks) = strutt_model::stiffness::rect_levels(*contact_ratio, *stiffness_ratio);
            let (kd2, ks2) = (1.0 + s * (kd - 1.0), 1.0 + s * (ks - 1.0));
            MeshStiffness::Rectangular {
                contact_ratio: *contact_ratio,
                stiffness_ratio: ks2 / kd2,
                phase: *phase,
            }
        }
        MeshStiffness::Tabulated(t) => {
            MeshStiffness::Tabulated(strutt_model::stiffness::TabulatedShape::new(
                t.values().iter().map(|v| 1.0 + s * (v - 1.0)).collect(),
            ))
        }
    }
}

/// The system of one row.
fn row_system(
    train: &GearTrain,
    base: &FloquetSystem,
    p: &MapParameter,
    index: usize,
    value: f64,
) -> Result<FloquetSystem, StudyError> {
    let mut sys = base.clone();
    match p {
        MapParameter::MeshPhase { .. } => sys.set_mesh_phase(index, value),
        MapParameter::Variation { .. } => {
            let shape = &train.meshes[index].shape;
            let pp = peak_to_peak(shape);
            let new = if pp > 0.0 {
                scaled(shape, value / 100.0 / pp)
            } else {
                MeshStiffness::Cosine {
                    kappa: value / 200.0,
                    phase: 0.0,
                }
            };
            sys.set_mesh_shape(index, &new);
        }
        MapParameter::SpringStiffness { .. } => {
            let mut t = train.clone();
            t.springs[index].stiffness = value;
            sys = FloquetSystem::with_engaged(&t, &base.engaged)
                .map_err(|e| floquet_error(e, "--spring"))?;
        }
    }
    Ok(sys)
}

fn instability_name(i: Option<DriveInstability>) -> String {
    match i {
        None => "none",
        Some(DriveInstability::Flip) => "flip",
        Some(DriveInstability::Divergence) => "divergence",
        Some(DriveInstability::NeimarkSacker) => "neimark_sacker",
    }
    .into()
}

/// Validate the parameter against the train: its index and the allowed values.
fn resolve(train: &GearTrain, p: &MapParameter, values: &[f64]) -> Result<usize, StudyError> {
    let (index, field) = match p {
        MapParameter::MeshPhase { mesh } | MapParameter::Variation { mesh } => (
            train.mesh_index(mesh),
            if matches!(p, MapParameter::MeshPhase { .. }) {
                "--mesh-phase"
            } else {
                "--variation"
            },
        ),
        MapParameter::SpringStiffness { spring } => (
            train.springs.iter().position(|s| &s.name == spring),
            "--spring-stiffness",
        ),
    };
    let names: Vec<&str> = match p {
        MapParameter::SpringStiffness { .. } => {
            train.springs.iter().map(|s| s.name.as_str()).collect()
        }
        _ => train.meshes.iter().map(|m| m.name.as_str()).collect(),
    };
    let index = index.ok_or_else(|| ModelError::OutOfRange {
        field: format!("{field} (the name before =)"),
        value: format!("{p:?}"),
        allowed: format!("one of {}", names.join(", ")),
    })?;
    for &v in values {
        let ok = match p {
            MapParameter::MeshPhase { .. } => v.is_finite() && (0.0..1.0).contains(&v),
            MapParameter::Variation { mesh } => {
                let m = &train.meshes[train.mesh_index(mesh).expect("resolved")];
                let max = match &m.shape {
                    MeshStiffness::Rectangular { contact_ratio, .. } => {
                        100.0 / (contact_ratio - 1.0).max(2.0 - contact_ratio)
                    }
                    _ => 200.0,
                };
                v.is_finite() && v >= 0.0 && v < max
            }
            MapParameter::SpringStiffness { .. } => v.is_finite() && (1e-3..=1e15).contains(&v),
        };
        if !ok {
            return Err(ModelError::range(
                field,
                v,
                match p {
                    MapParameter::MeshPhase { .. } => "in [0, 1) (mesh cycles)".to_string(),
                    MapParameter::Variation { .. } => {
                        "≥ 0 and below the variation at which a stiffness level reaches 0 (%)"
                            .to_string()
                    }
                    MapParameter::SpringStiffness { .. } => "in [1e-3, 1e15] N m/rad".to_string(),
                },
            )
            .into());
        }
    }
    Ok(index)
}

/// The map over `rpm` × `values` of `parameter`.
pub fn map_study(
    case: &TrainCase,
    rpm: &[f64],
    parameter: MapParameter,
    values: &[f64],
    opts: &FloquetOptions,
) -> Result<TrainMap, StudyError> {
    let train = &case.train;
    if rpm.is_empty() || values.is_empty() {
        return Err(ModelError::range("--rpm", 0.0, "at least one speed and one value").into());
    }
    if rpm.len().saturating_mul(values.len()) > MAX_POINTS {
        return Err(ModelError::range(
            "--rpm",
            (rpm.len() * values.len()) as f64,
            format!("at most {MAX_POINTS} grid points"),
        )
        .into());
    }
    for w in rpm.windows(2) {
        if w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater) {
            return Err(ModelError::range("--rpm", w[1], "strictly increasing speeds").into());
        }
    }
    for &r in rpm {
        check_rpm(train, "--rpm", r)?;
    }
    let index = resolve(train, &parameter, values)?;
    let base = FloquetSystem::new(train).map_err(|e| floquet_error(e, "--rpm"))?;
    // The work of the slowest speed bounds every row's (spring stiffness rows: checked per row).
    check_work(&base, rpm[0], opts).map_err(|e| floquet_error(e, "--rpm"))?;
    type Row = (Vec<FloquetPoint>, Vec<Boundary>);
    let rows: Vec<Result<Row, StudyError>> = values
        .par_iter()
        .map_init(FloquetWorkspace::default, |ws, &v| {
            let sys = row_system(train, &base, &parameter, index, v)?;
            if matches!(parameter, MapParameter::SpringStiffness { .. }) {
                check_work(&sys, rpm[0], opts).map_err(|e| floquet_error(e, "--rpm"))?;
            }
            let pts: Vec<FloquetPoint> = rpm
                .iter()
                .map(|&r| point(&sys, r, opts, ws).map_err(|e| floquet_error(e, "--rpm")))
                .collect::<Result<_, _>>()?;
            let mut bounds = Vec::new();
            for k in 0..pts.len().saturating_sub(1) {
                let (a, b) = (&pts[k], &pts[k + 1]);
                let ua = a.verdict == Verdict::Unstable;
                let ub = b.verdict == Verdict::Unstable;
                if ua == ub {
                    continue;
                }
                // Bisection on ln ρ (ρ − 1 changes sign between the two speeds).
                let (mut lo, mut hi) = (rpm[k], rpm[k + 1]);
                let f_lo = a.ln_rho;
                for _ in 0..REFINE_STEPS {
                    let mid = 0.5 * (lo + hi);
                    let p = point(&sys, mid, opts, ws).map_err(|e| floquet_error(e, "--rpm"))?;
                    if (p.ln_rho > 0.0) == (f_lo > 0.0) {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                bounds.push(Boundary {
                    value: v,
                    rpm: 0.5 * (lo + hi),
                    rpm_error: hi - lo,
                    entering: !ua,
                    instability: if ua { a.instability } else { b.instability },
                });
            }
            Ok((pts, bounds))
        })
        .collect();
    let mut out = TrainMap {
        parameter,
        rpm: rpm.to_vec(),
        values: values.to_vec(),
        spectral_radius: vec![],
        spectral_radius_error: vec![],
        exponent: vec![],
        verdict: vec![],
        instability: vec![],
        boundaries: vec![],
        stable_fraction: 0.0,
        liouville_residual_max: 0.0,
    };
    let mut stable = 0usize;
    for row in rows {
        let (pts, b) = row?;
        stable += pts.iter().filter(|p| p.verdict == Verdict::Stable).count();
        out.liouville_residual_max = pts.iter().fold(out.liouville_residual_max, |m, p| {
            m.max(p.liouville_residual)
        });
        out.spectral_radius
            .push(pts.iter().map(|p| p.spectral_radius).collect());
        out.spectral_radius_error
            .push(pts.iter().map(|p| p.spectral_radius_error).collect());
        out.exponent.push(
            pts.iter()
                .zip(rpm)
                .map(|(p, &r)| p.ln_rho / base.period(r))
                .collect(),
        );
        out.verdict.push(pts.iter().map(|p| p.verdict).collect());
        out.instability.push(
            pts.iter()
                .map(|p| instability_name(p.instability))
                .collect(),
        );
        out.boundaries.extend(b);
    }
    out.stable_fraction = stable as f64 / (rpm.len() * values.len()) as f64;
    Ok(out)
}
