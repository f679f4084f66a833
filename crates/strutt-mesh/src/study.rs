//! A design study: the mesh excitation (stiffness harmonics κ_j, variation, TE peak-to-peak,
//! contact ratios) against one design variable, each point a full solve of the slice model.

use crate::input::{MeshInput, Relief, ReliefShape};
use crate::solve::{Mesh, MeshError};
use serde::Serialize;
use strutt_model::ModelError;

/// Stiffness harmonic orders listed per study point (κ_1 … κ_4: the strongest tongues).
pub const STUDY_ORDERS: usize = 4;
/// Most points in one study.
pub const MAX_STUDY_POINTS: usize = 1001;

/// The design variables a study can vary.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Variable {
    /// W along the transverse line of action (N).
    LoadN,
    /// Pinion torque T1 (N m).
    PinionTorqueNm,
    /// Helix angle β (degrees).
    HelixAngleDeg,
    /// Face width b (mm).
    FaceWidthMm,
    /// Amount of every tip relief of the case (µm); a case without tip relief gets a linear
    /// long relief ((ε_α − 1) p_bt) on both gears.
    TipReliefUm,
    /// Length of every tip relief of the case (mm along the path of contact).
    TipReliefLengthMm,
    /// The pinion's lead crowning C_β (µm).
    CrowningUm,
}

impl Variable {
    /// Every variable with its name on the command line.
    pub const ALL: [(Variable, &'static str); 7] = [
        (Variable::LoadN, "load_n"),
        (Variable::PinionTorqueNm, "pinion_torque_nm"),
        (Variable::HelixAngleDeg, "helix_angle_deg"),
        (Variable::FaceWidthMm, "face_width_mm"),
        (Variable::TipReliefUm, "tip_relief_um"),
        (Variable::TipReliefLengthMm, "tip_relief_length_mm"),
        (Variable::CrowningUm, "crowning_um"),
    ];

    /// The variable called `name`.
    pub fn parse(name: &str) -> Option<Variable> {
        Self::ALL.iter().find(|(_, n)| *n == name).map(|(v, _)| *v)
    }

    /// Its name.
    pub fn name(self) -> &'static str {
        Self::ALL
            .iter()
            .find(|(v, _)| *v == self)
            .map_or("", |(_, n)| n)
    }

    /// `input` with this variable set to `value` (`field` names the study option in errors).
    pub fn apply(
        self,
        input: &MeshInput,
        value: f64,
        field: &str,
    ) -> Result<MeshInput, ModelError> {
        let mut m = input.clone();
        match self {
            Variable::LoadN => {
                m.load_n = Some(value);
                m.pinion_torque_nm = None;
            }
            Variable::PinionTorqueNm => {
                m.pinion_torque_nm = Some(value);
                m.load_n = None;
            }
            Variable::HelixAngleDeg => m.helix_angle_deg = value,
            Variable::FaceWidthMm => m.face_width_mm = value,
            Variable::TipReliefUm => {
                let has = m.pinion.tip_relief.is_some() || m.gear.tip_relief.is_some();
                if has {
                    for r in [&mut m.pinion.tip_relief, &mut m.gear.tip_relief]
                        .into_iter()
                        .flatten()
                    {
                        r.amount_um = value;
                    }
                } else {
                    // Long relief: the whole double-contact zone of this geometry.
                    let g = crate::geometry::Geometry::new(&m, "mesh")?;
                    let relief = Relief {
                        amount_um: value,
                        length_mm: g.path_of_contact_mm - g.base_pitch_mm,
                        shape: ReliefShape::Linear,
                    };
                    m.pinion.tip_relief = Some(relief);
                    m.gear.tip_relief = Some(relief);
                }
            }
            Variable::TipReliefLengthMm => {
                let mut any = false;
                for r in [&mut m.pinion.tip_relief, &mut m.gear.tip_relief]
                    .into_iter()
                    .flatten()
                {
                    r.length_mm = value;
                    any = true;
                }
                if !any {
                    return Err(ModelError::Missing {
                        field: "mesh.pinion.tip_relief".into(),
                        hint: format!(
                            "{field} tip_relief_length_mm varies the length of the case's tip reliefs: give one in [mesh.pinion] or [mesh.gear]"
                        ),
                    });
                }
            }
            Variable::CrowningUm => m.pinion.crowning_um = value,
        }
        Ok(m)
    }
}

/// One point of a study.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StudyPoint {
    /// The variable's value.
    pub value: f64,
    /// W (N).
    pub load_n: f64,
    /// k_m (N/m).
    pub mean_stiffness_n_per_m: f64,
    /// (k_max − k_min)/k_m (%).
    pub variation_pp_percent: f64,
    /// κ_1 … κ_4 of k/k_m.
    pub kappa: Vec<f64>,
    /// Loaded TE peak-to-peak (µm).
    pub te_pp_loaded_um: f64,
    /// Unloaded TE peak-to-peak (µm).
    pub te_pp_unloaded_um: f64,
    /// First loaded TE harmonic E_1 (µm).
    pub te_first_harmonic_um: f64,
    /// ε_α.
    pub eps_alpha: f64,
    /// ε_β.
    pub eps_beta: f64,
    /// ε_γ.
    pub eps_gamma: f64,
    /// Largest line load (N/mm).
    pub max_line_load_n_per_mm: f64,
}

/// The study of `variable` over `values` (a bad value names `field`, e.g. `--vary`).
pub fn study(
    input: &MeshInput,
    variable: Variable,
    values: &[f64],
    field: &str,
) -> Result<Vec<StudyPoint>, MeshError> {
    if values.is_empty() || values.len() > MAX_STUDY_POINTS {
        return Err(ModelError::range(
            format!("{field} (number of points)"),
            values.len() as f64,
            format!("an integer in [1, {MAX_STUDY_POINTS}]"),
        )
        .into());
    }
    values
        .iter()
        .map(|&v| {
            // Name the study point in the key: `--vary helix_angle_deg = 50 → mesh.helix_angle_deg`.
            let at = |e: ModelError| -> MeshError {
                let point = |f: String| format!("{field} {} = {v} → {f}", variable.name());
                match e {
                    ModelError::OutOfRange {
                        field: f,
                        value,
                        allowed,
                    } => ModelError::OutOfRange {
                        field: point(f),
                        value,
                        allowed,
                    },
                    ModelError::Missing { field: f, hint } => ModelError::Missing {
                        field: point(f),
                        hint,
                    },
                    other => other,
                }
                .into()
            };
            let m = variable.apply(input, v, field).map_err(at)?;
            let mesh = Mesh::new(&m, "mesh").map_err(at)?;
            let r = mesh.solve()?;
            let kappa = (1..=STUDY_ORDERS)
                .map(|j| {
                    r.stiffness_harmonics
                        .iter()
                        .find(|h| h.order as usize == j)
                        .map_or(0.0, |h| h.amplitude)
                })
                .collect();
            Ok(StudyPoint {
                value: v,
                load_n: r.load_n,
                mean_stiffness_n_per_m: r.summary.mean_stiffness_n_per_m,
                variation_pp_percent: r.summary.variation_pp_percent,
                kappa,
                te_pp_loaded_um: r.summary.te_pp_loaded_um,
                te_pp_unloaded_um: r.summary.te_pp_unloaded_um,
                te_first_harmonic_um: r.te_harmonics_um.first().map_or(0.0, |h| h.amplitude),
                eps_alpha: r.geometry.eps_alpha,
                eps_beta: r.geometry.eps_beta,
                eps_gamma: r.geometry.eps_gamma,
                max_line_load_n_per_mm: r.summary.max_line_load_n_per_mm,
            })
        })
        .collect()
}
