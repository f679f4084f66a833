//! Meshes of a gear train given by their tooth design, and the design study of a train
//! against one design variable.
//!
//! [`SliceDesigner`] is the [`MeshDesigner`] of the case loader: a `[train.mesh.design]`
//! table is the `[mesh]` table of `strutt mesh` without the keys the train already holds
//! (`teeth`, `module_mm`, `pressure_angle_deg` of the mesh) and without the load (the
//! mesh's own static force, found by fixed point with the statics in
//! [`strutt_model::train::design`]). The slice model (strutt-mesh) gives k̄, the shape and
//! the equivalent STE e = δ_W − W/k of the mesh linearised at that load.
//!
//! [`design_study`] varies one design variable of every designed mesh and, per value:
//! the excitation of each designed mesh at its own static load (k̄, Δk_pp, κ_1…κ_4, loaded TE
//! peak-to-peak), the dynamic factor K_v = max F / static F of each mesh at the operating
//! speed (periodic forced response), the stability headroom over the speed range (the margin
//! 1 − ρ, ρ the Floquet spectral radius, its minimum over the speed grid and where), and for a
//! train with a pre-load pattern the largest required pre-load over the range.

use crate::StudyError;
use crate::speed::check_rpm;
use rayon::prelude::*;
use serde::Serialize;
use strutt_mesh::{Mesh, MeshError, Variable};
use strutt_model::case::CaseFile;
use strutt_model::error::ModelError;
use strutt_model::train::GearTrain;
use strutt_model::train::design::{DesignedMesh, DesignedTrain, MeshDesigner};
use strutt_model::train::input::{MeshInput as TrainMeshInput, TrainInput};
use strutt_train::floquet::{FloquetOptions, FloquetSystem, FloquetWorkspace, Verdict, point};
use strutt_train::forced::{Engagement, ForcedOptions, forced_response};
use strutt_train::preload::{PreloadOptions, preload_sweep};

/// ISO 6336-1's line load (N/mm) at which its line-load factor is 1: the nominal load of the
/// fixed point's first iterate.
pub const NOMINAL_LINE_LOAD_N_PER_MM: f64 = 100.0;
/// Speeds of the stability and pre-load grid over the range, default.
pub const DEFAULT_SPEEDS: usize = 41;
/// Accepted speed-grid sizes.
pub const SPEEDS_RANGE: (usize, usize) = (2, 2001);
/// Keys of a `[train.mesh.design]` table that the mesh itself holds.
const HELD_BY_THE_MESH: [&str; 5] = [
    "teeth",
    "module_mm",
    "pressure_angle_deg",
    "load_n",
    "pinion_torque_nm",
];

/// The slice-model designer, optionally with one design variable set on every designed
/// mesh (`vary`: the variable, its value and the option that gave it, for errors).
#[derive(Debug, Clone, Copy, Default)]
pub struct SliceDesigner<'a> {
    /// (variable, value, option name).
    pub vary: Option<(Variable, f64, &'a str)>,
}

fn mesh_error(e: MeshError, field: &str) -> ModelError {
    match e {
        MeshError::Input(m) => m,
        MeshError::Numerical(s) => ModelError::OutOfRange {
            field: format!("{field}.design"),
            value: "(as given)".into(),
            allowed: format!("a design the slice model can solve ({s})"),
        },
    }
}

impl SliceDesigner<'_> {
    /// The `[mesh]` input of the designed mesh `mesh` (key path `field`) at `load_n` (N;
    /// `None`: the nominal load).
    pub fn input(
        &self,
        field: &str,
        mesh: &TrainMeshInput,
        load_n: Option<f64>,
    ) -> Result<strutt_mesh::MeshInput, ModelError> {
        let at = format!("{field}.design");
        let Some(serde_json::Value::Object(table)) = &mesh.design else {
            return Err(ModelError::OutOfRange {
                field: at,
                value: "(not a table)".into(),
                allowed: "a table of the [mesh] keys of strutt mesh".into(),
            });
        };
        for key in HELD_BY_THE_MESH {
            if table.contains_key(key) {
                return Err(ModelError::Conflict {
                    field: format!("{at}.{key}"),
                    first: format!("{at}.{key}"),
                    second: format!(
                        "{field} (the mesh gives teeth, module_mm and pressure_angle_deg; the load is its static force)"
                    ),
                });
            }
        }
        let module = mesh.module_mm.ok_or_else(|| ModelError::Missing {
            field: format!("{field}.module_mm"),
            hint: "a designed mesh needs the normal module (and pressure_angle_deg, default 20)"
                .into(),
        })?;
        let mut t = table.clone();
        t.insert(
            "teeth".into(),
            serde_json::json!([mesh.pinion_teeth, mesh.gear_teeth]),
        );
        t.insert("module_mm".into(), serde_json::json!(module));
        t.insert(
            "pressure_angle_deg".into(),
            serde_json::json!(mesh.pressure_angle_deg.unwrap_or(20.0)),
        );
        // A placeholder load for the parse; set below.
        t.insert("load_n".into(), serde_json::json!(1.0));
        let mut input: strutt_mesh::MeshInput =
            serde_json::from_value(serde_json::Value::Object(t)).map_err(|e| {
                ModelError::OutOfRange {
                    field: at.clone(),
                    value: "(as written)".into(),
                    allowed: format!(
                        "the [mesh] keys of strutt mesh (reports/cases/README.md): {e}"
                    ),
                }
            })?;
        if let Some((var, value, option)) = self.vary {
            if matches!(var, Variable::LoadN | Variable::PinionTorqueNm) {
                return Err(ModelError::OutOfRange {
                    field: option.into(),
                    value: var.name().into(),
                    allowed: "a design variable (helix_angle_deg, face_width_mm, tip_relief_um, tip_relief_length_mm, crowning_um): a train mesh's load is its static force".into(),
                });
            }
            input = var.apply(&input, value, option)?;
        }
        let w = match load_n {
            Some(w) => w,
            None => {
                let g = strutt_mesh::Geometry::new(&input, &at)?;
                // W = (F_t/b) b / cos α_t at the nominal line load.
                NOMINAL_LINE_LOAD_N_PER_MM * input.face_width_mm / g.alpha_t().cos()
            }
        };
        input.load_n = Some(w);
        Ok(input)
    }

    /// The slice-model solution of the designed mesh at `load_n`.
    pub fn solve(
        &self,
        field: &str,
        mesh: &TrainMeshInput,
        load_n: Option<f64>,
    ) -> Result<strutt_mesh::MeshResult, ModelError> {
        let input = self.input(field, mesh, load_n)?;
        let m = Mesh::new(&input, &format!("{field}.design"))?;
        m.solve().map_err(|e| mesh_error(e, field))
    }
}

impl MeshDesigner for SliceDesigner<'_> {
    fn design(
        &self,
        field: &str,
        mesh: &TrainMeshInput,
        load_n: Option<f64>,
    ) -> Result<DesignedMesh, ModelError> {
        let ex = self.solve(field, mesh, load_n)?.excitation();
        Ok(DesignedMesh {
            mesh_stiffness: ex.mesh_stiffness,
            samples: ex.shape_samples,
            ste: ex.ste_m,
            base_radii_mm: ex.base_radii_mm,
        })
    }
}

/// The excitation of one designed mesh at its static load.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DesignedExcitation {
    /// Mesh name.
    pub mesh: String,
    /// Static load W (N along the line of action).
    pub load_n: f64,
    /// k̄ (N/m).
    pub mean_stiffness_n_per_m: f64,
    /// (k_max − k_min)/k̄ (%).
    pub variation_pp_percent: f64,
    /// κ_1 … κ_4 of k/k̄.
    pub kappa: Vec<f64>,
    /// Loaded TE peak-to-peak (µm).
    pub te_pp_loaded_um: f64,
    /// Equivalent STE peak-to-peak e = δ_W − W/k (µm).
    pub ste_pp_um: f64,
    /// ε_α, ε_β, ε_γ.
    pub contact_ratios: [f64; 3],
}

/// One point of a train design study.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DesignPoint {
    /// The variable's value.
    pub value: f64,
    /// Each designed mesh at its own static load.
    pub meshes: Vec<DesignedExcitation>,
    /// Fixed-point iterations of the loads.
    pub iterations: usize,
    /// K_v = max F / static F of each mesh at the operating speed (`None`: no static force).
    pub dynamic_factor: Vec<Option<f64>>,
    /// K_v of the mesh with the largest static force.
    pub dynamic_factor_loaded: Option<f64>,
    /// Every engaged mesh stays closed over the period at the operating speed.
    pub contact_kept: bool,
    /// min over the speed grid of 1 − ρ (the stability headroom; < 0: unstable somewhere).
    pub min_stability_margin: f64,
    /// Where it is smallest (rpm).
    pub min_margin_rpm: f64,
    /// Grid speeds where the train is unstable.
    pub unstable_speeds: usize,
    /// The largest required pre-load over the range (N m; `None`: no pre-load pattern, or no
    /// pre-load works anywhere).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub required_preload: Option<f64>,
    /// Speeds of the grid inside bands where no pre-load works.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub empty_preload_bands: Option<usize>,
}

/// A train design study.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DesignStudy {
    /// The variable.
    pub variable: Variable,
    /// Operating speed (rpm) of K_v.
    pub operating_rpm: f64,
    /// The speed grid of the stability headroom and the pre-load (rpm).
    pub rpm_grid: Vec<f64>,
    /// The points.
    pub points: Vec<DesignPoint>,
}

/// Options of [`design_study`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DesignStudyOptions {
    /// Speed range (rpm); `None`: the operating speed alone.
    pub rpm_range: Option<[f64; 2]>,
    /// Grid speeds over the range.
    pub speeds: usize,
}

impl Default for DesignStudyOptions {
    fn default() -> Self {
        DesignStudyOptions {
            rpm_range: None,
            speeds: DEFAULT_SPEEDS,
        }
    }
}

/// The train of `input` with its designed meshes set to `vary` (and the error naming the
/// study point).
pub fn designed_train(
    input: &TrainInput,
    vary: Option<(Variable, f64, &str)>,
) -> Result<DesignedTrain, StudyError> {
    let d = SliceDesigner { vary };
    input.build_designed(&d).map_err(|e| {
        let Some((var, v, option)) = vary else {
            return StudyError::Input(e);
        };
        let point = |f: String| format!("{option} {} = {v} → {f}", var.name());
        StudyError::Input(match e {
            ModelError::OutOfRange {
                field,
                value,
                allowed,
            } => ModelError::OutOfRange {
                field: point(field),
                value,
                allowed,
            },
            ModelError::Missing { field, hint } => ModelError::Missing {
                field: point(field),
                hint,
            },
            other => other,
        })
    })
}

fn excitations(
    input: &TrainInput,
    d: &DesignedTrain,
    vary: Option<(Variable, f64, &str)>,
) -> Result<Vec<DesignedExcitation>, StudyError> {
    let designer = SliceDesigner { vary };
    let mut out = vec![];
    for (i, (m, des)) in input.meshes.iter().zip(&d.designs).enumerate() {
        let Some((w, _)) = des else { continue };
        let r = designer.solve(&format!("train.mesh[{i}]"), m, Some(*w))?;
        let ex = r.excitation();
        let fold = |v: &[f64]| {
            v.iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                    (a.min(x), b.max(x))
                })
        };
        let (lo, hi) = fold(&ex.ste_um);
        let kappa = (1..=strutt_mesh::study::STUDY_ORDERS)
            .map(|j| {
                r.stiffness_harmonics
                    .iter()
                    .find(|h| h.order as usize == j)
                    .map_or(0.0, |h| h.amplitude)
            })
            .collect();
        out.push(DesignedExcitation {
            mesh: m.name.clone(),
            load_n: *w,
            mean_stiffness_n_per_m: r.summary.mean_stiffness_n_per_m,
            variation_pp_percent: r.summary.variation_pp_percent,
            kappa,
            te_pp_loaded_um: r.summary.te_pp_loaded_um,
            ste_pp_um: hi - lo,
            contact_ratios: [
                r.geometry.eps_alpha,
                r.geometry.eps_beta,
                r.geometry.eps_gamma,
            ],
        });
    }
    Ok(out)
}

fn numerical(what: &str, e: impl std::fmt::Display) -> StudyError {
    StudyError::Numerical(format!("{what}: {e}"))
}

/// What [`dynamics`] finds for one designed train.
struct Dynamics {
    kv: Vec<Option<f64>>,
    loaded: Option<f64>,
    kept: bool,
    worst: f64,
    worst_rpm: f64,
    unstable: usize,
    /// (largest required pre-load, grid speeds inside empty bands), with a pre-load pattern.
    preload: Option<(Option<f64>, usize)>,
}

/// The dynamics of one designed train: K_v at `rpm`, the stability margin over `grid`, the
/// required pre-load over `grid`.
fn dynamics(train: &GearTrain, rpm: f64, grid: &[f64]) -> Result<Dynamics, StudyError> {
    let fr = forced_response(
        train,
        rpm,
        train.preload_magnitude(),
        Engagement::Static,
        &ForcedOptions::default(),
    )
    .map_err(|e| numerical("forced response at the operating speed", e))?;
    let kv: Vec<Option<f64>> = fr.meshes.iter().map(|m| m.dynamic_factor).collect();
    let loaded = fr
        .meshes
        .iter()
        .filter(|m| m.engaged)
        .max_by(|a, b| a.static_force.total_cmp(&b.static_force))
        .and_then(|m| m.dynamic_factor);
    let kept = fr.meshes.iter().filter(|m| m.engaged).all(|m| m.closed);
    let sys = FloquetSystem::new(train).map_err(|e| numerical("Floquet system", e))?;
    let opts = FloquetOptions::default();
    let mut ws = FloquetWorkspace::default();
    let (mut worst, mut worst_rpm, mut unstable) = (f64::INFINITY, grid[0], 0);
    for &n in grid {
        let p = point(&sys, n, &opts, &mut ws).map_err(|e| numerical("Floquet", e))?;
        let margin = 1.0 - p.spectral_radius;
        if margin < worst {
            worst = margin;
            worst_rpm = n;
        }
        if p.verdict == Verdict::Unstable {
            unstable += 1;
        }
    }
    let pre = if train.preload.is_some() {
        let s = preload_sweep(train, grid, &PreloadOptions::default())
            .map_err(|e| numerical("pre-load sweep", e))?;
        let inside = grid
            .iter()
            .filter(|&&n| s.bands.iter().any(|b| n >= b.from_rpm && n <= b.to_rpm))
            .count();
        Some((s.largest.map(|l| l.required), inside))
    } else {
        None
    };
    Ok(Dynamics {
        kv,
        loaded,
        kept,
        worst,
        worst_rpm,
        unstable,
        preload: pre,
    })
}

/// The design study of the `[train]` case `file` over `values` of `variable` (`option`: the
/// flag that gave them, for errors).
pub fn design_study(
    file: &CaseFile,
    variable: Variable,
    values: &[f64],
    option: &str,
    opts: &DesignStudyOptions,
) -> Result<DesignStudy, StudyError> {
    let input = file.train.as_ref().ok_or_else(|| ModelError::Missing {
        field: "train".into(),
        hint: "a design study with dynamics needs a [train] case with a [train.mesh.design] table"
            .into(),
    })?;
    if !input.meshes.iter().any(|m| m.design.is_some()) {
        return Err(ModelError::Missing {
            field: "train.mesh.design".into(),
            hint: "the study varies the tooth design: give at least one mesh a [train.mesh.design] table".into(),
        }
        .into());
    }
    if values.is_empty() || values.len() > strutt_mesh::study::MAX_STUDY_POINTS {
        return Err(ModelError::range(
            format!("{option} (number of points)"),
            values.len() as f64,
            format!(
                "an integer in [1, {}]",
                strutt_mesh::study::MAX_STUDY_POINTS
            ),
        )
        .into());
    }
    let (sl, sh) = SPEEDS_RANGE;
    if !(sl..=sh).contains(&opts.speeds) {
        return Err(ModelError::range(
            "--speeds",
            opts.speeds as f64,
            format!("an integer in [{sl}, {sh}]"),
        )
        .into());
    }
    let base = designed_train(input, None)?;
    let rpm = match base.train.speed_rpm {
        Some(r) => check_rpm(&base.train, "train.speed_rpm", r)?,
        None => {
            return Err(ModelError::Missing {
                field: "train.speed_rpm".into(),
                hint: "the dynamic factor is taken at the operating speed: give train.speed_rpm"
                    .into(),
            }
            .into());
        }
    };
    let grid: Vec<f64> = match opts.rpm_range {
        Some([a, b]) => {
            check_rpm(&base.train, "margin.rpm_range[0]", a)?;
            check_rpm(&base.train, "margin.rpm_range[1]", b)?;
            if b <= a {
                return Err(ModelError::range(
                    "margin.rpm_range[1]",
                    b,
                    format!("> margin.rpm_range[0] = {a}"),
                )
                .into());
            }
            let n = opts.speeds;
            (0..n)
                .map(|i| a + (b - a) * i as f64 / (n - 1) as f64)
                .collect()
        }
        None => vec![rpm],
    };
    // Every point is independent: parallel over points, collected in order.
    let points: Vec<DesignPoint> = values
        .par_iter()
        .map(|&v| {
            let vary = Some((variable, v, option));
            let d = designed_train(input, vary)?;
            for &n in &grid {
                check_rpm(&d.train, "margin.rpm_range", n)?;
            }
            let meshes = excitations(input, &d, vary)?;
            let dy = dynamics(&d.train, rpm, &grid)?;
            Ok(DesignPoint {
                value: v,
                meshes,
                iterations: d.iterations,
                dynamic_factor: dy.kv,
                dynamic_factor_loaded: dy.loaded,
                contact_kept: dy.kept,
                min_stability_margin: dy.worst,
                min_margin_rpm: dy.worst_rpm,
                unstable_speeds: dy.unstable,
                required_preload: dy.preload.and_then(|p| p.0),
                empty_preload_bands: dy.preload.map(|p| p.1),
            })
        })
        .collect::<Result<_, StudyError>>()?;
    Ok(DesignStudy {
        variable,
        operating_rpm: rpm,
        rpm_grid: grid,
        points,
    })
}
