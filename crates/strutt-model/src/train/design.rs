//! Meshes given by their tooth design (`[train.mesh.design]`): the mean stiffness, the shape
//! and the equivalent STE of each such mesh computed at that mesh's own static load.
//!
//! The slice model lives outside this crate (strutt-mesh, which depends on it), so a
//! [`MeshDesigner`] is passed in. The load and the stiffness depend on each other in a
//! statically indeterminate train (the split between two pre-loaded chains depends on the
//! mesh stiffnesses), hence the fixed point
//!
//! ```text
//! W_m⁰ = the designer's nominal load;   repeat:  (k̄_m, k̂_m, e_m) = design_m(W_m^i)
//!        train^i = the case with those meshes;   W_m^{i+1} = |F_m| of the statics of train^i
//! until max_m |W_m^{i+1}/W_m^i − 1| ≤ DESIGN_TOLERANCE
//! ```
//!
//! relaxed from the third iterate on (W ← W + ω (W_stat − W), ω halved whenever the residual
//! does not fall, down to MIN_RELAXATION): a relief that starts to open near the static load
//! makes k̄(W) steep, and the plain iteration then cycles.
//!
//! (one iteration for a statically determinate train: its loads do not depend on k̄). A
//! reversal ([`TrainInput::reversed`]) flips every external torque; its designed meshes are
//! then recomputed at the reversed static loads (for the dual-pinion drive the loaded and
//! the lightly loaded mesh swap).

use super::GearTrain;
use super::input::{MeshInput, TrainInput};
use super::statics::statics;
use crate::error::ModelError;
use crate::params::Harmonic;
use crate::physical::StiffnessInput;
use crate::stiffness::MeshStiffness;
use serde::Serialize;

/// Most fixed-point iterations of the designed meshes' loads.
pub const DESIGN_ITERATIONS: usize = 200;
/// Smallest relaxation factor ω of the fixed point.
pub const MIN_RELAXATION: f64 = 1.0 / 64.0;
/// Relative change of every designed mesh's static load at which the iteration stops.
pub const DESIGN_TOLERANCE: f64 = 1e-10;

/// A mesh computed from its tooth design at one load.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DesignedMesh {
    /// Mean mesh stiffness k̄ (N/m).
    pub mesh_stiffness: f64,
    /// The shape k(θ_i)/k̄ at θ_i = 2π i / N (mean 1): validated as a tabulated shape, then
    /// used as the Fourier series of its interpolant (the series every engine takes of a
    /// tabulated shape).
    pub samples: Vec<f64>,
    /// The equivalent STE of the linearised mesh (m, sine convention, orders of this mesh).
    pub ste: Vec<Harmonic>,
    /// Transverse base radii [r_b1, r_b2] (mm) of the designed pair.
    pub base_radii_mm: [f64; 2],
}

/// Computes a designed mesh (implemented by strutt-study with strutt-mesh's slice model).
pub trait MeshDesigner {
    /// The mesh `mesh` (key path `field`, e.g. `train.mesh[1]`) from its `design` at the
    /// transmitted force `load_n` (N along the line of action); `None`: the designer's
    /// nominal load (the first iterate).
    fn design(
        &self,
        field: &str,
        mesh: &MeshInput,
        load_n: Option<f64>,
    ) -> Result<DesignedMesh, ModelError>;
}

/// A train with designed meshes, and what the fixed point found.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignedTrain {
    /// The train.
    pub train: GearTrain,
    /// Per mesh: the static load (N) its design was computed at, and the result (`None` for
    /// a mesh not given by its design).
    pub designs: Vec<Option<(f64, DesignedMesh)>>,
    /// Fixed-point iterations used.
    pub iterations: usize,
}

impl TrainInput {
    /// The same train with every external torque reversed (the drive turned the other way
    /// under the same load).
    pub fn reversed(&self) -> TrainInput {
        let mut t = self.clone();
        for q in &mut t.torques {
            q.torque = -q.torque;
        }
        t
    }

    /// The input with each designed mesh replaced by its result (`None`: built as written).
    fn substituted(&self, designs: &[Option<DesignedMesh>]) -> TrainInput {
        let mut t = self.clone();
        for (m, d) in t.meshes.iter_mut().zip(designs) {
            if let Some(d) = d {
                m.design = None;
                m.mesh_stiffness = Some(d.mesh_stiffness);
                m.stiffness = Some(StiffnessInput::Tabulated {
                    values: d.samples.clone(),
                });
                m.ste.extend(d.ste.iter().copied());
                // The designed pair's transverse base radii (a helical pair's differ from
                // m_n Z cos α_n / 2).
                m.module_mm = None;
                m.pressure_angle_deg = None;
                m.pinion_base_radius_mm = Some(d.base_radii_mm[0]);
                m.gear_base_radius_mm = Some(d.base_radii_mm[1]);
            }
        }
        t
    }

    /// Validate and build a train whose meshes may be given by their tooth design, each
    /// designed at its own static load (the fixed point of the module doc).
    pub fn build_designed(&self, designer: &dyn MeshDesigner) -> Result<DesignedTrain, ModelError> {
        let designed: Vec<bool> = self.meshes.iter().map(|m| m.design.is_some()).collect();
        if !designed.iter().any(|&d| d) {
            return Ok(DesignedTrain {
                train: self.build()?,
                designs: vec![None; self.meshes.len()],
                iterations: 0,
            });
        }
        for (i, m) in self.meshes.iter().enumerate() {
            if m.design.is_none() {
                continue;
            }
            let f = format!("train.mesh[{i}]");
            for (key, given) in [
                ("mesh_stiffness", m.mesh_stiffness.is_some()),
                ("iso6336", m.iso6336.is_some()),
                ("stiffness", m.stiffness.is_some()),
                ("pinion_base_radius_mm", m.pinion_base_radius_mm.is_some()),
                ("gear_base_radius_mm", m.gear_base_radius_mm.is_some()),
            ] {
                if given {
                    return Err(ModelError::Conflict {
                        field: format!("{f} stiffness"),
                        first: format!("{f}.design"),
                        second: format!("{f}.{key}"),
                    });
                }
            }
        }
        let mut loads: Vec<Option<f64>> = vec![None; self.meshes.len()];
        let (mut relax, mut last_change) = (1.0, f64::INFINITY);
        for it in 1..=DESIGN_ITERATIONS {
            let mut designs = Vec::with_capacity(self.meshes.len());
            for (i, m) in self.meshes.iter().enumerate() {
                designs.push(if designed[i] {
                    Some(designer.design(&format!("train.mesh[{i}]"), m, loads[i])?)
                } else {
                    None
                });
            }
            let mut train = self.substituted(&designs).build()?;
            // The validated tabulated shape as the Fourier series of its interpolant (its
            // first ⌊N/2⌋ orders, as the Floquet engine takes it), so that the forced and
            // pre-load engines (finite Fourier series) take it too.
            for (i, m) in train.meshes.iter_mut().enumerate() {
                if designed[i]
                    && let MeshStiffness::Tabulated(t) = &m.shape
                {
                    m.shape = MeshStiffness::Fourier {
                        harmonics: t.cached_harmonics().to_vec(),
                    };
                }
            }
            let st =
                statics(&train, train.preload_magnitude()).map_err(|e| ModelError::OutOfRange {
                    field: "train.torque".into(),
                    value: format!("{e:?}"),
                    allowed: "loads the train can hold at rest".into(),
                })?;
            // Residual r = max |W_stat / W − 1| of the loads the designs were computed at.
            let mut change: f64 = 0.0;
            let mut next = loads.clone();
            for i in (0..self.meshes.len()).filter(|&i| designed[i]) {
                let w = st.force[i].abs();
                if !(w > 0.0 && w.is_finite()) {
                    return Err(ModelError::OutOfRange {
                        field: format!("train.mesh[{i}].design"),
                        value: format!("static force {w} N"),
                        allowed: "a mesh that carries load at rest (the slice model needs its static load); give this mesh mesh_stiffness and stiffness instead, or load it".into(),
                    });
                }
                // The first iterate ran at the nominal load: always iterate once more.
                change = change.max(loads[i].map_or(f64::INFINITY, |old| (w / old - 1.0).abs()));
                // Relaxed update W ← W + ω (W_stat − W) (ω = 1 on the first two iterates).
                next[i] = Some(match loads[i] {
                    Some(old) if it > 2 => old + relax * (w - old),
                    _ => w,
                });
            }
            // A residual that does not fall: halve ω (a stiff load dependence of k̄ — a relief
            // that starts to open — makes the plain iteration overshoot and cycle).
            if it > 2 && change >= last_change {
                relax = (0.5 * relax).max(MIN_RELAXATION);
            }
            last_change = change;
            if change <= DESIGN_TOLERANCE {
                return Ok(DesignedTrain {
                    train,
                    designs: designs
                        .into_iter()
                        .zip(&loads)
                        .map(|(d, w)| d.and_then(|d| w.map(|w| (w, d))))
                        .collect(),
                    iterations: it,
                });
            }
            loads = next;
        }
        Err(ModelError::OutOfRange {
            field: "train.mesh.design".into(),
            value: format!("{DESIGN_ITERATIONS} iterations"),
            allowed: format!(
                "a fixed point of the designed meshes' static loads within {DESIGN_TOLERANCE:e} (not reached: the loads and the designed stiffnesses do not settle)"
            ),
        })
    }
}
