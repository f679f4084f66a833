//! Command-line overrides of a case, applied to its gear train in one place so that every
//! caller (the CLI, the Python package) checks them the same way:
//!
//! - `kappa`: the stiffness variation κ of every cosine mesh (k = k̄ (1 + κ cos θ)), the
//!   single-mesh and `[drive]` flag `--kappa`; a train with a mesh of another shape refuses it
//!   and names `--variation`, which scales every shape;
//! - `mesh_phase`: the phase γ (mesh cycles, [0, 1)) of one mesh — the one named, or the second
//!   mesh of a two-mesh train (the `[drive]` convention: mesh B lags mesh A by γ);
//! - `omega`: the speed as the single-mesh Ω of the first mesh, Ω = ω_1 / ω_ref, converted to
//!   input rpm by the train's scales (the `[drive]` flag `--omega`).
//!
//! The statics do not change: κ and γ leave every mean stiffness as it is.

use crate::StudyError;
use crate::case::TrainCase;
use strutt_model::MeshStiffness;
use strutt_model::error::ModelError;

/// Overrides from the command line (or a Python call).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Overrides {
    /// κ of every cosine mesh.
    pub kappa: Option<f64>,
    /// γ of one mesh.
    pub mesh_phase: Option<f64>,
    /// The mesh of `mesh_phase` (default: the second of a two-mesh train).
    pub mesh: Option<String>,
}

/// Largest accepted κ (k stays ≥ 0 over the cycle).
pub const KAPPA_MAX: f64 = 1.0;

impl TrainCase {
    /// The case with `o` applied (checked: each value names its flag).
    pub fn with_overrides(mut self, o: &Overrides) -> Result<TrainCase, StudyError> {
        if let Some(k) = o.kappa {
            if !(k.is_finite() && (0.0..=KAPPA_MAX).contains(&k)) {
                return Err(ModelError::range("--kappa", k, "in [0, 1]").into());
            }
            for m in &mut self.train.meshes {
                m.shape = match &m.shape {
                    MeshStiffness::Cosine { phase, .. } => MeshStiffness::Cosine {
                        kappa: k,
                        phase: *phase,
                    },
                    other => {
                        return Err(ModelError::OutOfRange {
                            field: "--kappa".into(),
                            value: format!("{k}"),
                            allowed: format!(
                                "cosine meshes only: mesh {} is {}; scale any shape with `--variation` (% peak-to-peak) on `strutt map`, or edit the case",
                                m.name,
                                other.kind_name()
                            ),
                        }
                        .into());
                    }
                };
            }
        }
        if o.mesh.is_some() && o.mesh_phase.is_none() {
            return Err(ModelError::Missing {
                field: "--mesh-phase".into(),
                hint: "`--mesh` names the mesh of `--mesh-phase`".into(),
            }
            .into());
        }
        if let Some(g) = o.mesh_phase {
            let g = strutt_model::drive::check_phase("--mesh-phase", g)?;
            let m = self.phase_mesh(o.mesh.as_deref(), "--mesh")?;
            self.train.meshes[m].phase = g;
        }
        Ok(self)
    }

    /// The mesh a phase flag acts on: `name`, or the second of a two-mesh train.
    pub fn phase_mesh(&self, name: Option<&str>, field: &str) -> Result<usize, StudyError> {
        let names = || {
            self.train
                .meshes
                .iter()
                .map(|m| m.name.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        };
        match name {
            Some(n) => self.train.mesh_index(n).ok_or_else(|| {
                ModelError::OutOfRange {
                    field: field.into(),
                    value: format!("{n:?}"),
                    allowed: format!("one of the meshes {}", names()),
                }
                .into()
            }),
            None if self.train.meshes.len() == 2 => Ok(1),
            None => Err(ModelError::Missing {
                field: field.into(),
                hint: format!(
                    "this train has {} meshes ({}): name the mesh whose phase to set",
                    self.train.meshes.len(),
                    names()
                ),
            }
            .into()),
        }
    }

    /// Input rpm at the single-mesh Ω of the first mesh (`--omega`, checked > 0).
    pub fn rpm_of_omega(&self, omega: f64, field: &str) -> Result<f64, StudyError> {
        if !(omega.is_finite() && omega > 0.0) {
            return Err(ModelError::range(field, omega, "finite and > 0").into());
        }
        Ok(self.train.scales().rpm_from_omega(omega))
    }
}
