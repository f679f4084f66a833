//! The gear train: one lumped torsional model for every drive strutt analyses — the single
//! mesh, the dual-pinion drive, four pinions with motor torque bias, multi-stage reducers,
//! worm stages with their own mesh stiffness, unequal chains.
//!
//! Bodies i = 1..N with inertia I_i turn by φ_i about the kinematic motion set by one input
//! speed. Mesh m between pinion body p and gear body g, base radii r_p, r_g, loaded flank
//! s_m = ±1:
//!
//! ```text
//! u_m = g_m·q − e_m(t),   g_m = s_m (r_p e_p − r_g e_g)         mesh deflection (m)
//! F_m = k_m(t) f_m(u_m) + c_m u_m'                               mesh force (N)
//! f_m(u) = u (u ≥ 0), 0 (−2b_m < u < 0), u + 2b_m (u ≤ −2b_m)   one-sided contact, clearance 2b_m
//! torque −s_m r_p F_m on p, +s_m r_g F_m on g                    (= −g_m F_m)
//! k_m(t) = k̄_m k̂_m(θ_m),  θ_m = ω_m t − 2π γ_m,  ω_m = 2π Z_p n_p / 60
//! ```
//!
//! Springs between two bodies (a shaft) or between a body and its imposed kinematic motion
//! (`ground`: a worm stage seen at its wheel, a servo's stiffness): k_s, c_s. External
//! torques T and the pre-load P p̂ (a pattern of torques scaled by one magnitude). With the
//! engaged meshes in contact the train is the linear periodic system
//!
//! ```text
//! M q'' + C q' + K(t) q = Q(t)
//! M = diag(I),  C = Σ_s c_s d_s d_sᵀ + Σ_m c_m g_m g_mᵀ,  K(t) = Σ_s k_s d_s d_sᵀ + Σ_m k_m(t) g_m g_mᵀ
//! Q(t) = T + P p̂ + Σ_m g_m (k_m(t) e_m(t) + c_m e_m'(t) − [back flank] k_m(t) 2b_m)
//! ```
//!
//! (d_s = e_a − e_b, or e_a for a grounded spring). Every mesh frequency is a rational
//! multiple of the input speed ([`kinematics`]), so the system has an exact common period.

// Matrix code: index loops mirror the formulas.
#![allow(clippy::needless_range_loop)]

pub mod build;
pub mod design;
pub mod input;
pub mod kinematics;
pub mod linalg;
pub mod modes;
pub mod statics;

pub use input::{Flank, TrainInput};
pub use kinematics::Ratio;

use crate::iso6336::Iso6336Stiffness;
use crate::params::Harmonic;
use crate::stiffness::MeshStiffness;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Most bodies a train may have (the dense solvers are O(N³) per step).
pub const MAX_BODIES: usize = 32;
/// Most meshes a train may have.
pub const MAX_MESHES: usize = 32;
/// Most mesh cycles of any one mesh in the common period: the exact Floquet and forced
/// solvers cross every stiffness switch of every mesh, so their work grows with it.
pub const MAX_CYCLES_PER_PERIOD: u64 = 100_000;

/// A rigid body of the train.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Body {
    /// Name.
    pub name: String,
    /// Polar moment of inertia (kg m²).
    pub inertia: f64,
    /// Speed ratio to the input body (n_b / n_in).
    pub speed_ratio: Ratio,
}

/// A mesh of the validated train.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainMesh {
    /// Name.
    pub name: String,
    /// Index of the pinion body.
    pub pinion: usize,
    /// Index of the gear body.
    pub gear: usize,
    /// Pinion teeth.
    pub pinion_teeth: u32,
    /// Gear teeth.
    pub gear_teeth: u32,
    /// Pinion base radius (m).
    pub r_p: f64,
    /// Gear base radius (m).
    pub r_g: f64,
    /// Pressure angle (degrees), when the base radii came from the module.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pressure_angle_deg: Option<f64>,
    /// Module (mm), when given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub module_mm: Option<f64>,
    /// Loaded flank.
    pub flank: Flank,
    /// Mean stiffness k̄_m (N/m).
    pub stiffness_mean: f64,
    /// Stiffness shape (mean 1).
    pub shape: MeshStiffness,
    /// Damping ratio ζ_m.
    pub damping_ratio: f64,
    /// Damping coefficient c_m = 2 ζ_m sqrt(k̄_m m_e) (N s/m).
    pub damping: f64,
    /// STE harmonics (m).
    pub ste: Vec<Harmonic>,
    /// Total clearance 2b along the line of action (m).
    pub clearance: f64,
    /// Mesh phase γ in [0, 1) (mesh cycles).
    pub phase: f64,
    /// Mesh cycles per input revolution (Z_p ρ_p).
    pub cycles_per_rev: Ratio,
    /// Mesh cycles in the train's common period.
    pub cycles_per_period: u64,
    /// The ISO 6336-1 stiffness at this mesh's static load, when `iso6336` gave it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub iso6336: Option<Iso6336Stiffness>,
}

impl TrainMesh {
    /// Equivalent mass of this mesh alone, m_e = I_p I_g / (I_p r_g² + I_g r_p²) (kg), with
    /// the two bodies' inertias; a grounded gear (no body) is not possible: both are bodies.
    pub fn equivalent_mass(&self, bodies: &[Body]) -> f64 {
        let (ip, ig) = (bodies[self.pinion].inertia, bodies[self.gear].inertia);
        ip * ig / (ip * self.r_g * self.r_g + ig * self.r_p * self.r_p)
    }

    /// The mesh-deflection vector g_m (u_m = g_m·q − e_m).
    pub fn vector(&self, n: usize) -> Vec<f64> {
        let mut g = vec![0.0; n];
        let s = self.flank.sign();
        g[self.pinion] += s * self.r_p;
        g[self.gear] -= s * self.r_g;
        g
    }
}

/// A torsional spring.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Spring {
    /// Name.
    pub name: String,
    /// First end.
    pub a: usize,
    /// Second end (`None`: ground, the imposed kinematic motion; absent in JSON).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub b: Option<usize>,
    /// Stiffness (N m/rad).
    pub stiffness: f64,
    /// Damping (N m s/rad).
    pub damping: f64,
    /// Damping ratio, when given as one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping_ratio: Option<f64>,
}

impl Spring {
    /// The twist vector d_s (twist = d_s·q).
    pub fn vector(&self, n: usize) -> Vec<f64> {
        let mut d = vec![0.0; n];
        d[self.a] += 1.0;
        if let Some(b) = self.b {
            d[b] -= 1.0;
        }
        d
    }
}

/// A constant external torque.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Torque {
    /// Name.
    pub name: String,
    /// Body.
    pub body: usize,
    /// Torque (N m).
    pub torque: f64,
}

/// The pre-load: generalised torques P p̂.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Preload {
    /// Magnitude P (N m).
    pub magnitude: f64,
    /// Generalised torque per unit P on each body (p̂), already scaled so that, with
    /// `reference`, P is the no-load pinion torque of that mesh.
    pub pattern: Vec<f64>,
    /// The reference mesh, if the magnitude is its no-load pinion torque.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference: Option<usize>,
}

/// The validated gear train (physical units).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GearTrain {
    /// Bodies.
    pub bodies: Vec<Body>,
    /// Meshes.
    pub meshes: Vec<TrainMesh>,
    /// Springs.
    pub springs: Vec<Spring>,
    /// External torques.
    pub torques: Vec<Torque>,
    /// Pre-load, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preload: Option<Preload>,
    /// Input body.
    pub input: usize,
    /// Operating speed of the input body (rpm), if given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed_rpm: Option<f64>,
    /// The common period in input revolutions.
    pub period_revs: Ratio,
}

/// Conversion between the input speed and the non-dimensional time of the solvers.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrainScales {
    /// Reference natural frequency ω_ref = sqrt(k̄_1 / m_e,1) of the first mesh alone (rad/s):
    /// τ = ω_ref t, and Ω = ω_1 / ω_ref is the single-mesh Ω of that mesh.
    pub omega_ref: f64,
    /// Mesh cycles of the first mesh per input revolution.
    pub cycles_per_rev: f64,
}

impl TrainScales {
    /// Ω (first mesh) at input speed `rpm`.
    pub fn omega_from_rpm(&self, rpm: f64) -> f64 {
        self.cycles_per_rev * rpm * 2.0 * PI / 60.0 / self.omega_ref
    }
    /// Input speed (rpm) at Ω.
    pub fn rpm_from_omega(&self, omega: f64) -> f64 {
        omega * self.omega_ref * 60.0 / (2.0 * PI * self.cycles_per_rev)
    }
}

/// Which meshes carry stiffness (working or back flank in contact) in a linear analysis.
pub type Engaged = Vec<bool>;

impl GearTrain {
    /// Number of bodies (degrees of freedom).
    pub fn dof(&self) -> usize {
        self.bodies.len()
    }

    /// Every mesh engaged.
    pub fn all_engaged(&self) -> Engaged {
        vec![true; self.meshes.len()]
    }

    /// Index of a body by name.
    pub fn body_index(&self, name: &str) -> Option<usize> {
        self.bodies.iter().position(|b| b.name == name)
    }

    /// Index of a mesh by name.
    pub fn mesh_index(&self, name: &str) -> Option<usize> {
        self.meshes.iter().position(|m| m.name == name)
    }

    /// Speed scales (first mesh).
    pub fn scales(&self) -> TrainScales {
        let m = &self.meshes[0];
        TrainScales {
            omega_ref: (m.stiffness_mean / m.equivalent_mass(&self.bodies)).sqrt(),
            cycles_per_rev: m.cycles_per_rev.value(),
        }
    }

    /// Mesh frequency ω_m (rad/s) of mesh m at input speed `rpm`.
    pub fn mesh_omega(&self, m: usize, rpm: f64) -> f64 {
        self.meshes[m].cycles_per_rev.value() * rpm * 2.0 * PI / 60.0
    }

    /// The common period (s) at input speed `rpm`.
    pub fn period_s(&self, rpm: f64) -> f64 {
        self.period_revs.value() * 60.0 / rpm
    }

    /// Mesh phase angle θ_m(t) = ω_m t − 2π γ_m.
    pub fn mesh_angle(&self, m: usize, rpm: f64, t: f64) -> f64 {
        self.mesh_omega(m, rpm) * t - 2.0 * PI * self.meshes[m].phase
    }

    /// Stiffness k_m(t) of mesh m (N/m).
    pub fn mesh_stiffness_at(&self, m: usize, rpm: f64, t: f64) -> f64 {
        let mesh = &self.meshes[m];
        mesh.stiffness_mean * mesh.shape.eval(self.mesh_angle(m, rpm, t))
    }

    /// STE e_m(t) and its derivative (m, m/s).
    pub fn ste(&self, m: usize, rpm: f64, t: f64) -> (f64, f64) {
        let w = self.mesh_omega(m, rpm);
        let th = self.mesh_angle(m, rpm, t);
        let mut e = (0.0, 0.0);
        for h in &self.meshes[m].ste {
            let n = h.order as f64;
            let (s, c) = (n * th + h.phase).sin_cos();
            e.0 += h.amplitude * s;
            e.1 += h.amplitude * n * w * c;
        }
        e
    }

    /// Mass matrix diagonal (kg m²).
    pub fn mass(&self) -> Vec<f64> {
        self.bodies.iter().map(|b| b.inertia).collect()
    }

    fn add_outer(mat: &mut [Vec<f64>], v: &[f64], s: f64) {
        for i in 0..v.len() {
            if v[i] == 0.0 {
                continue;
            }
            for j in 0..v.len() {
                mat[i][j] += s * v[i] * v[j];
            }
        }
    }

    /// Spring stiffness matrix Σ_s k_s d_s d_sᵀ.
    pub fn spring_stiffness(&self) -> Vec<Vec<f64>> {
        let n = self.dof();
        let mut k = vec![vec![0.0; n]; n];
        for s in &self.springs {
            Self::add_outer(&mut k, &s.vector(n), s.stiffness);
        }
        k
    }

    /// Damping matrix C over the engaged meshes.
    pub fn damping(&self, engaged: &[bool]) -> Vec<Vec<f64>> {
        let n = self.dof();
        let mut c = vec![vec![0.0; n]; n];
        for s in &self.springs {
            Self::add_outer(&mut c, &s.vector(n), s.damping);
        }
        for (m, mesh) in self.meshes.iter().enumerate() {
            if engaged[m] {
                Self::add_outer(&mut c, &mesh.vector(n), mesh.damping);
            }
        }
        c
    }

    /// Stiffness matrix K(t) over the engaged meshes at input speed `rpm`; `t = None` gives
    /// the mean stiffness K̄.
    pub fn stiffness(&self, engaged: &[bool], rpm: f64, t: Option<f64>) -> Vec<Vec<f64>> {
        let n = self.dof();
        let mut k = self.spring_stiffness();
        for (m, mesh) in self.meshes.iter().enumerate() {
            if engaged[m] {
                let km = match t {
                    Some(t) => self.mesh_stiffness_at(m, rpm, t),
                    None => mesh.stiffness_mean,
                };
                Self::add_outer(&mut k, &mesh.vector(n), km);
            }
        }
        k
    }

    /// The constant generalised torque T + P p̂ (N m) with pre-load magnitude `preload`.
    pub fn constant_torque(&self, preload: f64) -> Vec<f64> {
        let mut q = vec![0.0; self.dof()];
        for t in &self.torques {
            q[t.body] += t.torque;
        }
        if let Some(p) = &self.preload {
            for i in 0..q.len() {
                q[i] += preload * p.pattern[i];
            }
        }
        q
    }

    /// The pre-load magnitude of the case (0 without a pre-load).
    pub fn preload_magnitude(&self) -> f64 {
        self.preload.as_ref().map_or(0.0, |p| p.magnitude)
    }

    /// A copy with another pre-load magnitude.
    pub fn with_preload(&self, magnitude: f64) -> GearTrain {
        let mut t = self.clone();
        if let Some(p) = &mut t.preload {
            p.magnitude = magnitude;
        }
        t
    }

    /// A copy with mesh `m`'s phase set to γ.
    pub fn with_mesh_phase(&self, m: usize, gamma: f64) -> GearTrain {
        let mut t = self.clone();
        t.meshes[m].phase = gamma;
        t
    }
}

#[cfg(test)]
mod tests;
