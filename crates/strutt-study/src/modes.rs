//! `modes` and `campbell` of any gear train: statics and release loads, the undamped modes
//! with their modal damping, and every resonance in the speed range ranked by how strongly
//! the meshes excite it (first order in the excitation, from the mass-normalised modes ψ_i,
//! the mesh vectors g_m and the harmonics of each mesh).
//!
//! Mesh m with stiffness k̄_m (1 + Σ_n κ_{m,n} cos(nθ_m + φ_{m,n})), θ_m = ω_m t − 2πγ_m, and
//! STE Σ_n E_{m,n} sin(nθ_m + ψ_{m,n}):
//!
//! - forced resonance n ω_m = ω_i: the modal force of harmonic n is the complex sum
//!   f_i = Σ_m (ψ_i·g_m) [k̄_m E_{m,n} e^{iψ} + κ_{m,n} F̄_m e^{iφ}] e^{−2πinγ_m} over the meshes
//!   running at that frequency (STE, and the stiffness variation under the static force F̄_m);
//!   at resonance the modal amplitude is |f_i| / (2 ζ_i ω_i²) and the dynamic mesh
//!   deflection (ψ_i·g_m) |f_i| / (2 ζ_i ω_i²): the rank is the largest over the meshes (m);
//! - parametric resonance n ω_m = ω_i + ω_j (primary when i = j, sum combination otherwise):
//!   ε_ij = |Σ_m κ_{m,n} k̄_m (ψ_i·g_m)(ψ_j·g_m) e^{i(φ_{m,n} − 2πnγ_m)}| / (2 ω_i ω_j) against
//!   the damping 2 sqrt(ζ_i ζ_j): the ratio r = ε_ij / (2 sqrt(ζ_i ζ_j)) > 1 means the tongue
//!   opens (first order; for one mesh r = κ_n / (4ζ), the classic κ ≈ 4ζ). Difference
//!   combinations do not destabilise a train whose stiffness is symmetric at every instant.

use crate::StudyError;
use crate::case::TrainCase;
use num_complex::Complex64;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use strutt_model::train::GearTrain;
use strutt_model::train::linalg::dot;
use strutt_model::train::modes::{TrainMode, modes};
use strutt_model::train::statics::TrainStatics;
use strutt_train::floquet::{FloquetSystem, modal_damping};

/// Highest harmonic order of the ranked resonances.
pub const MAX_ORDER: u32 = 64;
/// Harmonics of a non-trigonometric shape kept for the ranking.
const SHAPE_HARMONICS: usize = 64;

/// A mode with its damping.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModeRow {
    /// The undamped mode.
    #[serde(flatten)]
    pub mode: TrainMode,
    /// Modal damping ratio from the damped eigenvalues.
    pub damping_ratio: f64,
}

/// What kind of resonance.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ResonanceKind {
    /// n ω_m = ω_i (STE and stiffness variation under load).
    Forced,
    /// n ω_m = 2 ω_i (primary parametric).
    Primary,
    /// n ω_m = ω_i + ω_j (sum combination).
    Sum,
}

/// One resonance speed with its first-order strength.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Resonance {
    /// Kind.
    pub kind: ResonanceKind,
    /// Mode indices (one, or two for a sum combination).
    pub modes: Vec<usize>,
    /// The meshes that excite it (those running at this frequency).
    pub meshes: Vec<String>,
    /// Harmonic order n.
    pub order: u32,
    /// Input speed (rpm).
    pub rpm: f64,
    /// Frequency of the exciting harmonic (Hz).
    pub excitation_hz: f64,
    /// Forced: the largest dynamic mesh deflection at resonance (m). Parametric: the ratio
    /// r = ε / (2 sqrt(ζ_i ζ_j)) (> 1: the tongue opens, to first order).
    pub strength: f64,
    /// Whether the speed lies in the case's `rpm_range`.
    pub in_range: bool,
}

/// The result of `modes`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModesResult {
    /// Statics at the case's pre-load: forces, contact states, release factors.
    pub statics: TrainStatics,
    /// Modes at mean stiffness in the static contact state.
    pub modes: Vec<ModeRow>,
    /// Forced resonances, strongest first.
    pub forced: Vec<Resonance>,
    /// Parametric resonances (primary and sum), strongest first.
    pub parametric: Vec<Resonance>,
}

/// Complex harmonic n of mesh m's stiffness variation, κ e^{iφ}.
fn stiffness_harmonic(train: &GearTrain, m: usize, n: u32) -> Complex64 {
    let shape = &train.meshes[m].shape;
    shape
        .harmonics(SHAPE_HARMONICS.max(n as usize))
        .iter()
        .filter(|h| h.order == n)
        .map(|h| Complex64::from_polar(h.amplitude, h.phase))
        .sum()
}

/// Complex STE harmonic n of mesh m, E e^{iψ} (m).
fn ste_harmonic(train: &GearTrain, m: usize, n: u32) -> Complex64 {
    train.meshes[m]
        .ste
        .iter()
        .filter(|h| h.order == n)
        .map(|h| Complex64::from_polar(h.amplitude, h.phase))
        .sum()
}

/// Statics, modes with damping, and ranked resonances up to order `orders`, over `range`
/// (rpm; resonances outside it are kept but marked) or every speed.
pub fn modes_study(
    case: &TrainCase,
    orders: u32,
    range: Option<[f64; 2]>,
) -> Result<ModesResult, StudyError> {
    if orders == 0 || orders > MAX_ORDER {
        return Err(strutt_model::error::ModelError::range(
            "--orders",
            orders as f64,
            format!("an integer in [1, {MAX_ORDER}]"),
        )
        .into());
    }
    let train = &case.train;
    let engaged = case.statics.engaged();
    let n = train.dof();
    let ms = modes(train, &engaged);
    let sys = FloquetSystem::with_engaged(train, &engaged)
        .map_err(|e| StudyError::Numerical(e.to_string()))?;
    let damp = modal_damping(&sys).map_err(|e| StudyError::Numerical(e.to_string()))?;
    if damp.len() != ms.len() {
        return Err(StudyError::Numerical(format!(
            "{} damped modes for {} undamped ones",
            damp.len(),
            ms.len()
        )));
    }
    let rows: Vec<ModeRow> = ms
        .iter()
        .zip(&damp)
        .map(|(m, d)| ModeRow {
            mode: m.clone(),
            damping_ratio: d.zeta,
        })
        .collect();
    // Meshes grouped by frequency (cycles per input revolution): only meshes at one
    // frequency excite a resonance coherently.
    let mut groups: Vec<(f64, Vec<usize>)> = Vec::new();
    for (m, mesh) in train.meshes.iter().enumerate() {
        if !engaged[m] {
            continue;
        }
        let c = mesh.cycles_per_rev;
        match groups
            .iter_mut()
            .find(|g| train.meshes[g.1[0]].cycles_per_rev == c)
        {
            Some(g) => g.1.push(m),
            None => groups.push((c.value(), vec![m])),
        }
    }
    let psi_g: Vec<Vec<f64>> = ms
        .iter()
        .map(|md| {
            train
                .meshes
                .iter()
                .map(|mesh| dot(&mesh.vector(n), &md.shape))
                .collect()
        })
        .collect();
    let w: Vec<f64> = ms.iter().map(|m| 2.0 * PI * m.frequency_hz).collect();
    let in_range = |rpm: f64| range.is_some_and(|[a, b]| rpm >= a && rpm <= b);
    let mut forced = Vec::new();
    let mut parametric = Vec::new();
    for (cpr, meshes) in &groups {
        let names: Vec<String> = meshes
            .iter()
            .map(|&m| train.meshes[m].name.clone())
            .collect();
        for order in 1..=orders {
            let kap: Vec<Complex64> = meshes
                .iter()
                .map(|&m| {
                    stiffness_harmonic(train, m, order)
                        * Complex64::from_polar(
                            1.0,
                            -2.0 * PI * order as f64 * train.meshes[m].phase,
                        )
                })
                .collect();
            let ste: Vec<Complex64> = meshes
                .iter()
                .map(|&m| {
                    ste_harmonic(train, m, order)
                        * Complex64::from_polar(
                            1.0,
                            -2.0 * PI * order as f64 * train.meshes[m].phase,
                        )
                })
                .collect();
            // rpm at which harmonic `order` of this group has angular frequency Ω:
            // order · cpr · rpm / 60 · 2π = Ω.
            let rpm_of = |omega: f64| omega * 60.0 / (2.0 * PI * order as f64 * cpr);
            for i in 0..ms.len() {
                let zi = rows[i].damping_ratio;
                // Forced.
                let f: Complex64 = meshes
                    .iter()
                    .enumerate()
                    .map(|(k, &m)| {
                        let mesh = &train.meshes[m];
                        psi_g[i][m]
                            * (mesh.stiffness_mean * ste[k] + kap[k] * case.statics.force[m])
                    })
                    .sum();
                if f.norm() > 0.0 && zi > 0.0 {
                    let a = f.norm() / (2.0 * zi * w[i] * w[i]);
                    let defl = meshes
                        .iter()
                        .map(|&m| (psi_g[i][m] * a).abs())
                        .fold(0.0, f64::max);
                    let rpm = rpm_of(w[i]);
                    forced.push(Resonance {
                        kind: ResonanceKind::Forced,
                        modes: vec![i],
                        meshes: names.clone(),
                        order,
                        rpm,
                        excitation_hz: w[i] / (2.0 * PI),
                        strength: defl,
                        in_range: in_range(rpm),
                    });
                }
                // Parametric: primary (j = i) and sum (j > i).
                for j in i..ms.len() {
                    let zj = rows[j].damping_ratio;
                    let e: Complex64 = meshes
                        .iter()
                        .enumerate()
                        .map(|(k, &m)| {
                            kap[k] * train.meshes[m].stiffness_mean * psi_g[i][m] * psi_g[j][m]
                        })
                        .sum::<Complex64>()
                        / (2.0 * w[i] * w[j]);
                    if e.norm() == 0.0 {
                        continue;
                    }
                    let damping = 2.0 * (zi * zj).sqrt();
                    let strength = if damping > 0.0 {
                        e.norm() / damping
                    } else {
                        f64::INFINITY
                    };
                    let rpm = rpm_of(w[i] + w[j]);
                    parametric.push(Resonance {
                        kind: if i == j {
                            ResonanceKind::Primary
                        } else {
                            ResonanceKind::Sum
                        },
                        modes: if i == j { vec![i] } else { vec![i, j] },
                        meshes: names.clone(),
                        order,
                        rpm,
                        excitation_hz: (w[i] + w[j]) / (2.0 * PI),
                        strength,
                        in_range: in_range(rpm),
                    });
                }
            }
        }
    }
    // Strongest first; ties by speed (deterministic order).
    let rank = |v: &mut Vec<Resonance>| {
        v.sort_by(|a, b| {
            b.strength
                .total_cmp(&a.strength)
                .then(a.rpm.total_cmp(&b.rpm))
        })
    };
    rank(&mut forced);
    rank(&mut parametric);
    Ok(ModesResult {
        statics: case.statics.clone(),
        modes: rows,
        forced,
        parametric,
    })
}
