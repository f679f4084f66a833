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
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use strutt_model::MeshStiffness;
use strutt_model::error::ModelError;
use strutt_model::train::GearTrain;
use strutt_train::floquet::{
    DriveInstability, FloquetOptions, FloquetPoint, FloquetSystem, FloquetWorkspace, TrainTongue,
    Verdict, analyze_system, check_work, point,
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
    /// The peak-to-peak stiffness variation (% of the mean) of the named meshes, each shape
    /// scaled about its mean.
    Variation {
        /// Mesh names.
        meshes: Vec<String>,
    },
    /// κ of the named cosine meshes (k = k̄ (1 + κ cos θ)).
    Kappa {
        /// Mesh names.
        meshes: Vec<String>,
    },
    /// The stiffness (N m/rad) of the named springs (their damping coefficients kept).
    SpringStiffness {
        /// Spring names.
        springs: Vec<String>,
    },
}

impl MapParameter {
    /// Axis label.
    pub fn label(&self) -> String {
        match self {
            MapParameter::MeshPhase { mesh } => format!("phase γ of mesh {mesh} (mesh cycles)"),
            MapParameter::Variation { meshes } => format!(
                "stiffness variation of mesh {} (% peak-to-peak)",
                meshes.join(", ")
            ),
            MapParameter::Kappa { meshes } => {
                format!("stiffness variation κ of mesh {}", meshes.join(", "))
            }
            MapParameter::SpringStiffness { springs } => {
                format!("stiffness of spring {} (N m/rad)", springs.join(", "))
            }
        }
    }

    /// The flag that gives the axis.
    pub fn flag(&self) -> &'static str {
        match self {
            MapParameter::MeshPhase { .. } => "--mesh-phase",
            MapParameter::Variation { .. } => "--variation",
            MapParameter::Kappa { .. } => "--kappa",
            MapParameter::SpringStiffness { .. } => "--spring-stiffness",
        }
    }
}

/// A boundary ρ = 1 between two grid speeds of one row, refined by bisection.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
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
    /// The tongue entered: the Floquet analysis at the unstable end of the final bracket
    /// (the modes, order and mesh of its dominant Floquet solution).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tongue: Option<TrainTongue>,
}

/// A mesh phase whose row is stable at every grid speed inside the operating range.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ClearPhase {
    /// γ (mesh cycles).
    pub value: f64,
    /// The row's largest ρ inside the range.
    pub worst_spectral_radius: f64,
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
    /// Mesh-phase maps over a case with an operating range that some grid speed lies in: the
    /// phases whose row is stable at every grid speed inside `rpm_range` (empty when none is).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clear_phases: Option<Vec<ClearPhase>>,
    /// The operating range the clear phases refer to (rpm).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rpm_range: Option<[f64; 2]>,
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
    indices: &[usize],
    value: f64,
) -> Result<FloquetSystem, StudyError> {
    let mut sys = base.clone();
    match p {
        MapParameter::MeshPhase { .. } => sys.set_mesh_phase(indices[0], value),
        MapParameter::Variation { .. } => {
            for &index in indices {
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
        }
        MapParameter::Kappa { .. } => {
            for &index in indices {
                if let MeshStiffness::Cosine { phase, .. } = train.meshes[index].shape {
                    sys.set_mesh_shape(
                        index,
                        &MeshStiffness::Cosine {
                            kappa: value,
                            phase,
                        },
                    );
                }
            }
        }
        MapParameter::SpringStiffness { .. } => {
            let mut t = train.clone();
            for &index in indices {
                t.springs[index].stiffness = value;
            }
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

fn variation_max(shape: &MeshStiffness) -> f64 {
    match shape {
        MeshStiffness::Rectangular { contact_ratio, .. } => {
            100.0 / (contact_ratio - 1.0).max(2.0 - contact_ratio)
        }
        _ => 200.0,
    }
}

/// Validate the parameter against the train: the indices of its meshes or springs and the
/// allowed values.
fn resolve(train: &GearTrain, p: &MapParameter, values: &[f64]) -> Result<Vec<usize>, StudyError> {
    let field = p.flag();
    let (names, known): (Vec<&String>, Vec<&str>) = match p {
        MapParameter::MeshPhase { mesh } => (
            vec![mesh],
            train.meshes.iter().map(|m| m.name.as_str()).collect(),
        ),
        MapParameter::Variation { meshes } | MapParameter::Kappa { meshes } => (
            meshes.iter().collect(),
            train.meshes.iter().map(|m| m.name.as_str()).collect(),
        ),
        MapParameter::SpringStiffness { springs } => (
            springs.iter().collect(),
            train.springs.iter().map(|s| s.name.as_str()).collect(),
        ),
    };
    let what = if matches!(p, MapParameter::SpringStiffness { .. }) {
        "--spring"
    } else {
        "--mesh"
    };
    if names.is_empty() {
        return Err(ModelError::Missing {
            field: what.into(),
            hint: format!("name at least one of {}", known.join(", ")),
        }
        .into());
    }
    let mut indices = Vec::with_capacity(names.len());
    for n in names {
        let i =
            known
                .iter()
                .position(|k| *k == n.as_str())
                .ok_or_else(|| ModelError::OutOfRange {
                    field: what.into(),
                    value: format!("{n:?}"),
                    allowed: format!("one of {}", known.join(", ")),
                })?;
        if indices.contains(&i) {
            return Err(ModelError::range(what, i as f64, "each name once").into());
        }
        indices.push(i);
    }
    if let MapParameter::Kappa { .. } = p {
        for &i in &indices {
            let m = &train.meshes[i];
            if !matches!(m.shape, MeshStiffness::Cosine { .. }) {
                return Err(ModelError::OutOfRange {
                    field: "--kappa".into(),
                    value: m.name.clone(),
                    allowed: format!(
                        "cosine meshes only: mesh {} is {}; map any shape with `--variation` (% peak-to-peak)",
                        m.name,
                        m.shape.kind_name()
                    ),
                }
                .into());
            }
        }
    }
    for &v in values {
        let (ok, allowed) = match p {
            MapParameter::MeshPhase { .. } => (
                v.is_finite() && (0.0..1.0).contains(&v),
                "in [0, 1) (mesh cycles)".to_string(),
            ),
            MapParameter::Variation { .. } => {
                let max = indices
                    .iter()
                    .map(|&i| variation_max(&train.meshes[i].shape))
                    .fold(f64::INFINITY, f64::min);
                (
                    v.is_finite() && v >= 0.0 && v < max,
                    format!(
                        "≥ 0 and below {} % (where a stiffness level reaches 0)",
                        strutt_model::view::sig4(max)
                    ),
                )
            }
            MapParameter::Kappa { .. } => (
                v.is_finite() && (0.0..=crate::overrides::KAPPA_MAX).contains(&v),
                "in [0, 1]".to_string(),
            ),
            MapParameter::SpringStiffness { .. } => (
                v.is_finite() && (1e-3..=1e15).contains(&v),
                "in [1e-3, 1e15] N m/rad".to_string(),
            ),
        };
        if !ok {
            return Err(ModelError::range(field, v, allowed).into());
        }
    }
    Ok(indices)
}

/// The map over `rpm` × `values` of `parameter`, boundaries refined and labelled.
pub fn map_study(
    case: &TrainCase,
    rpm: &[f64],
    parameter: MapParameter,
    values: &[f64],
    opts: &FloquetOptions,
) -> Result<TrainMap, StudyError> {
    map_study_with(case, rpm, parameter, values, opts, true)
}

/// The map; `refine`: refine and label the boundaries ρ = 1 along the speed axis (else the
/// grid only, `boundaries` empty).
pub fn map_study_with(
    case: &TrainCase,
    rpm: &[f64],
    parameter: MapParameter,
    values: &[f64],
    opts: &FloquetOptions,
    refine: bool,
) -> Result<TrainMap, StudyError> {
    let job = MapJob::new(case, "", rpm, parameter, values, opts, refine)?;
    let rows = map_rows(&job, 0..job.values.len())?;
    Ok(assemble(&job, rows))
}

/// The serialized study of a map: everything its numbers depend on (the validated train,
/// the axes, the options), so that a shard's identity is the study, not the command line
/// that made it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MapJob {
    /// Case name.
    pub case: String,
    /// Case file as the caller named it (recorded in map.json).
    pub case_file: String,
    /// Case description.
    pub description: String,
    /// Case form.
    pub form: crate::case::CaseForm,
    /// The operating range (rpm) of the case.
    pub rpm_range: Option<[f64; 2]>,
    /// The train (with every override applied).
    pub train: GearTrain,
    /// Row parameter.
    pub parameter: MapParameter,
    /// Input speeds (rpm).
    pub rpm: Vec<f64>,
    /// Row values.
    pub values: Vec<f64>,
    /// Floquet options.
    pub options: FloquetOptions,
    /// Boundaries refined and labelled.
    pub refine: bool,
}

/// One computed row of a map.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MapRow {
    /// Row index (into `values`).
    pub index: usize,
    /// Points, one per speed.
    pub points: Vec<FloquetPoint>,
    /// ln ρ / T per unit τ = ω_ref t, one per speed.
    pub exponent: Vec<f64>,
    /// Refined boundaries of the row.
    pub boundaries: Vec<Boundary>,
}

impl MapJob {
    /// The checked job of `case` over `rpm` × `values` of `parameter`.
    pub fn new(
        case: &TrainCase,
        case_file: &str,
        rpm: &[f64],
        parameter: MapParameter,
        values: &[f64],
        opts: &FloquetOptions,
        refine: bool,
    ) -> Result<MapJob, StudyError> {
        let job = MapJob {
            case: case.name.clone(),
            case_file: case_file.to_string(),
            description: case.description.clone(),
            form: case.form,
            rpm_range: case.rpm_range,
            train: case.train.clone(),
            parameter,
            rpm: rpm.to_vec(),
            values: values.to_vec(),
            options: *opts,
            refine,
        };
        job.check()?;
        Ok(job)
    }

    /// Validate the axes and the work before any solve.
    pub fn check(&self) -> Result<Vec<usize>, StudyError> {
        let (rpm, values, train) = (&self.rpm, &self.values, &self.train);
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
        crate::speed::check_rpms(train, "--rpm", rpm)?;
        let indices = resolve(train, &self.parameter, values)?;
        let base = FloquetSystem::new(train).map_err(|e| floquet_error(e, "--rpm"))?;
        // The work of the slowest speed bounds every row's (spring rows: checked per row).
        check_work(&base, rpm[0], &self.options).map_err(|e| floquet_error(e, "--rpm"))?;
        Ok(indices)
    }

    /// The case of the study (for the provenance of its outputs): the train as recorded,
    /// its statics recomputed.
    pub fn case(&self) -> Result<TrainCase, StudyError> {
        let statics =
            strutt_model::train::statics::statics(&self.train, self.train.preload_magnitude())
                .map_err(|e| {
                    StudyError::Input(ModelError::OutOfRange {
                        field: "train.torque".into(),
                        value: format!("{e:?}"),
                        allowed: "loads the train can hold at rest".into(),
                    })
                })?;
        Ok(TrainCase {
            name: self.case.clone(),
            description: self.description.clone(),
            form: self.form,
            train: self.train.clone(),
            statics,
            rpm_range: self.rpm_range,
            file: Default::default(),
        })
    }

    /// The identity of the study: FNV-1a 64 of its JSON (hex).
    pub fn fingerprint(&self) -> String {
        let bytes = serde_json::to_vec(self).expect("a map job serializes");
        format!("{:016x}", fnv1a64(&bytes))
    }
}

/// FNV-1a 64 of `bytes`.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    const OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
    const PRIME: u64 = 0x0000_0100_0000_01b3;
    bytes
        .iter()
        .fold(OFFSET, |h, &b| (h ^ u64::from(b)).wrapping_mul(PRIME))
}

/// The rows `range` of `job`, parallel over rows (one Floquet workspace per worker; each row
/// sequential, so the same bits for any number of threads).
pub fn map_rows(job: &MapJob, range: std::ops::Range<usize>) -> Result<Vec<MapRow>, StudyError> {
    let indices = job.check()?;
    let (train, rpm, opts, parameter) = (&job.train, &job.rpm, &job.options, &job.parameter);
    if range.end > job.values.len() || range.start > range.end {
        return Err(ModelError::range("rows", range.end as f64, "within the map's rows").into());
    }
    let base = FloquetSystem::new(train).map_err(|e| floquet_error(e, "--rpm"))?;
    let refine = job.refine;
    // Each row is computed from its source row: itself, or on a symmetric drive its mirror
    // γ ↔ 1 − γ (the same multipliers, docs/theory.md §5.2), whichever comes first on the
    // axis — the same in a shard as in one run, so shards merge to the same bytes.
    let symmetric = symmetric_drive(job);
    let source: Vec<usize> = range
        .clone()
        .map(|iy| if symmetric { mirror_of(job, iy) } else { iy })
        .collect();
    let mut sources: Vec<usize> = source.clone();
    sources.sort_unstable();
    sources.dedup();
    let computed: Vec<MapRow> = sources
        .into_par_iter()
        .map_init(FloquetWorkspace::default, |ws, iy| {
            let v = job.values[iy];
            let sys = row_system(train, &base, parameter, &indices, v)?;
            if matches!(parameter, MapParameter::SpringStiffness { .. }) {
                check_work(&sys, rpm[0], opts).map_err(|e| floquet_error(e, "--rpm"))?;
            }
            let pts: Vec<FloquetPoint> = rpm
                .iter()
                .map(|&r| point(&sys, r, opts, ws).map_err(|e| floquet_error(e, "--rpm")))
                .collect::<Result<_, _>>()?;
            let mut bounds = Vec::new();
            for k in 0..if refine {
                pts.len().saturating_sub(1)
            } else {
                0
            } {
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
                // The tongue entered: the full analysis at the grid speed on the unstable
                // side (no boundary lies between it and this one; at the bracket's own end
                // ρ is within δρ of 1, where the verdict is marginal and no tongue is named).
                let unstable_grid = if ua { rpm[k] } else { rpm[k + 1] };
                let tongue = analyze_system(&sys, unstable_grid, opts)
                    .map_err(|e| floquet_error(e, "--rpm"))?
                    .tongue;
                bounds.push(Boundary {
                    value: v,
                    rpm: 0.5 * (lo + hi),
                    rpm_error: hi - lo,
                    entering: !ua,
                    instability: if ua { a.instability } else { b.instability },
                    tongue,
                });
            }
            let exponent = pts
                .iter()
                .zip(rpm)
                .map(|(p, &r)| p.ln_rho / base.period(r))
                .collect();
            Ok(MapRow {
                index: iy,
                points: pts,
                exponent,
                boundaries: bounds,
            })
        })
        .collect::<Result<_, StudyError>>()?;
    Ok(range
        .zip(source)
        .map(|(iy, src)| {
            let mut row = computed
                .iter()
                .find(|r| r.index == src)
                .expect("every source computed")
                .clone();
            if src != iy {
                row.index = iy;
                for b in &mut row.boundaries {
                    b.value = job.values[iy];
                }
            }
            row
        })
        .collect())
}

/// Largest |γ_j − (1 − γ_i)| for two rows to be mirrors.
const MIRROR_TOLERANCE: f64 = 1e-12;

/// Whether `job` is a mesh-phase map of a symmetric two-mesh drive (equal pinions, equal
/// springs, equal meshes, both closed at rest), where ρ(γ) = ρ(1 − γ).
fn symmetric_drive(job: &MapJob) -> bool {
    let t = &job.train;
    let MapParameter::MeshPhase { mesh } = &job.parameter else {
        return false;
    };
    job.form == crate::case::CaseForm::Drive
        && t.meshes.len() == 2
        && t.bodies.len() == 3
        && t.springs.len() == 2
        && t.mesh_index(mesh) == Some(1)
        && t.meshes[0].phase == 0.0
        && t.bodies[0].inertia == t.bodies[1].inertia
        && t.springs[0].stiffness == t.springs[1].stiffness
        && t.springs[0].damping == t.springs[1].damping
        && t.meshes[0].stiffness_mean == t.meshes[1].stiffness_mean
        && t.meshes[0].shape == t.meshes[1].shape
        && t.meshes[0].damping == t.meshes[1].damping
        && t.meshes[0].r_p == t.meshes[1].r_p
        && t.meshes[0].r_g == t.meshes[1].r_g
        && strutt_model::train::statics::statics(t, t.preload_magnitude())
            .is_ok_and(|st| st.engaged().iter().all(|e| *e))
}

/// On a symmetric drive, the row whose computation gives row `iy`: the first row whose γ is
/// 1 − γ_iy when it comes before `iy`; else `iy` itself.
fn mirror_of(job: &MapJob, iy: usize) -> usize {
    let want = 1.0 - job.values[iy];
    job.values[..iy]
        .iter()
        .position(|g| (g - want).abs() <= MIRROR_TOLERANCE)
        .unwrap_or(iy)
}

/// The map from all its rows (in row order, each once).
pub fn assemble(job: &MapJob, rows: Vec<MapRow>) -> TrainMap {
    let (rpm, values) = (&job.rpm, &job.values);
    let mut out = TrainMap {
        parameter: job.parameter.clone(),
        rpm: rpm.clone(),
        values: values.clone(),
        spectral_radius: vec![],
        spectral_radius_error: vec![],
        exponent: vec![],
        verdict: vec![],
        instability: vec![],
        boundaries: vec![],
        stable_fraction: 0.0,
        liouville_residual_max: 0.0,
        clear_phases: None,
        rpm_range: None,
    };
    let mut stable = 0usize;
    for row in rows {
        let (pts, b) = (row.points, row.boundaries);
        out.exponent.push(row.exponent);
        stable += pts.iter().filter(|p| p.verdict == Verdict::Stable).count();
        out.liouville_residual_max = pts.iter().fold(out.liouville_residual_max, |m, p| {
            m.max(p.liouville_residual)
        });
        out.spectral_radius
            .push(pts.iter().map(|p| p.spectral_radius).collect());
        out.spectral_radius_error
            .push(pts.iter().map(|p| p.spectral_radius_error).collect());
        out.verdict.push(pts.iter().map(|p| p.verdict).collect());
        out.instability.push(
            pts.iter()
                .map(|p| instability_name(p.instability))
                .collect(),
        );
        out.boundaries.extend(b);
    }
    out.stable_fraction = stable as f64 / (rpm.len() * values.len()) as f64;
    if let (MapParameter::MeshPhase { .. }, Some(range)) = (&out.parameter, job.rpm_range) {
        out.rpm_range = Some(range);
        // A map with no grid speed inside the range says nothing about it.
        if out.rpm.iter().any(|r| *r >= range[0] && *r <= range[1]) {
            out.clear_phases = Some(clear_phases(&out, range));
        }
    }
    out
}

/// The rows of a mesh-phase map stable at every grid speed inside `range` (rpm), with each
/// row's largest ρ there; empty when no grid speed lies inside.
pub fn clear_phases(map: &TrainMap, range: [f64; 2]) -> Vec<ClearPhase> {
    map.values
        .iter()
        .zip(&map.spectral_radius)
        .zip(&map.verdict)
        .filter_map(|((&g, rho), verdict)| {
            let inside: Vec<(f64, Verdict)> = map
                .rpm
                .iter()
                .zip(rho.iter().zip(verdict))
                .filter(|(r, _)| **r >= range[0] && **r <= range[1])
                .map(|(_, (r, v))| (*r, *v))
                .collect();
            let clear = !inside.is_empty() && inside.iter().all(|(_, v)| *v == Verdict::Stable);
            clear.then(|| ClearPhase {
                value: g,
                worst_spectral_radius: inside.iter().map(|p| p.0).fold(0.0, f64::max),
            })
        })
        .collect()
}
