//! The train's homogeneous linear periodic system in Floquet form.
//!
//! With the engaged meshes in contact, mass-normalised coordinates x = M^{1/2} q and the
//! non-dimensional time τ = ω_ref t:
//!
//! ```text
//! x'' + Ĉ x' + K̂(τ) x = 0
//! Ĉ = M^{-1/2} C M^{-1/2} / ω_ref,   K̂_s = M^{-1/2} K_springs M^{-1/2} / ω_ref²
//! K̂(τ) = K̂_s + Σ_m k̂_m(Ω_m τ − 2πγ_m) w_m w_mᵀ,   w_m = sqrt(k̄_m) M^{-1/2} g_m / ω_ref
//! ```
//!
//! (each mesh rank one, k̂_m its shape with mean 1). When the train turns freely as a whole
//! (no grounded body) its kinematic rotation z satisfies K z = C z = 0 at every instant; the
//! system is then written on the orthonormal complement of ẑ = M^{1/2} z / |M^{1/2} z|
//! (x = B x_r, BᵀB = I, Bᵀẑ = 0, B from one Householder reflector), where it decouples
//! exactly: the free rotation's multipliers (1, 1) are no stability information.

// Matrix code: index loops mirror the formulas.
#![allow(clippy::needless_range_loop)]

use super::FloquetTrainError;
use std::f64::consts::PI;
use strutt_model::train::linalg::jacobi;
use strutt_model::train::{GearTrain, modes, statics};
use strutt_model::{Harmonic, MeshStiffness};

/// How one engaged mesh's stiffness shape enters the Floquet kernels.
#[derive(Debug, Clone, PartialEq)]
pub enum MeshProfile {
    /// k̂ = value at all times (κ = 0, or a rectangular wave with ε_α = 2).
    Constant(f64),
    /// Piecewise constant over one mesh cycle (the rectangular wave, exact): piece j holds
    /// `values[j]` on θ ∈ [starts[j], starts[j] + lengths[j]) (mod 2π); adjacent pieces
    /// differ (equal neighbours merged across θ = 0).
    Pieces {
        /// Start of each piece (rad, ascending in [0, 2π)).
        starts: Vec<f64>,
        /// Stiffness on each piece (mean-1 shape).
        values: Vec<f64>,
        /// Length of each piece (rad).
        lengths: Vec<f64>,
    },
    /// k̂(θ) = 1 + Σ_j a_j cos(jθ + φ_j) (cosine, Fourier, and a tabulated shape through
    /// its kept series).
    Harmonics(Vec<Harmonic>),
}

impl MeshProfile {
    /// The profile of a stiffness shape.
    pub fn of(shape: &MeshStiffness) -> MeshProfile {
        if let Some(p) = shape.pieces() {
            // (start, value) of each piece, equal neighbours merged; then the piece that
            // wraps through θ = 0 (last and first equal) merged into the last.
            let mut starts: Vec<f64> = Vec::new();
            let mut values: Vec<f64> = Vec::new();
            for (j, &v) in p.values.iter().enumerate() {
                if values.last() != Some(&v) {
                    starts.push(p.breaks[j]);
                    values.push(v);
                }
            }
            if values.len() > 1 && values[0] == values[values.len() - 1] {
                starts.remove(0);
                values.remove(0);
            }
            if values.len() == 1 {
                return MeshProfile::Constant(values[0]);
            }
            let k = starts.len();
            let lengths = (0..k)
                .map(|j| {
                    if j + 1 < k {
                        starts[j + 1] - starts[j]
                    } else {
                        2.0 * PI - starts[j] + starts[0]
                    }
                })
                .collect();
            return MeshProfile::Pieces {
                starts,
                values,
                lengths,
            };
        }
        let h: Vec<Harmonic> = shape
            .harmonics(0)
            .into_iter()
            .filter(|h| h.amplitude != 0.0)
            .collect();
        if h.is_empty() {
            MeshProfile::Constant(1.0)
        } else {
            MeshProfile::Harmonics(h)
        }
    }

    /// The largest value of k̂ over a cycle (exact for constant and pieces, 1 + Σ a_j for a
    /// series).
    pub fn max_value(&self) -> f64 {
        match self {
            MeshProfile::Constant(v) => *v,
            MeshProfile::Pieces { values, .. } => values.iter().copied().fold(0.0, f64::max),
            MeshProfile::Harmonics(h) => 1.0 + h.iter().map(|h| h.amplitude).sum::<f64>(),
        }
    }

    /// Highest harmonic order (0 unless a series).
    pub fn max_order(&self) -> u32 {
        match self {
            MeshProfile::Harmonics(h) => h.iter().map(|h| h.order).max().unwrap_or(0),
            _ => 0,
        }
    }
}

/// One engaged mesh of the Floquet system.
#[derive(Debug, Clone, PartialEq)]
pub struct FloquetMesh {
    /// Index of the mesh in the train.
    pub index: usize,
    /// w_m in the (reduced) mass-normalised coordinates, length `n`.
    pub w: Vec<f64>,
    /// Mesh phase γ_m (mesh cycles).
    pub phase: f64,
    /// Mesh cycles in the common period (Ω_m = 2π c_m / T).
    pub cycles: u64,
    /// Its stiffness shape as the kernels use it.
    pub profile: MeshProfile,
}

/// An undamped mode at mean stiffness in the system's coordinates (for labels and damping).
#[derive(Debug, Clone, PartialEq)]
pub struct ModeRef {
    /// ω_i / ω_ref.
    pub omega: f64,
    /// Natural frequency (Hz).
    pub frequency_hz: f64,
    /// Unit shape ψ_i in the reduced coordinates (ψ = Bᵀ M^{1/2} φ_i).
    pub psi: Vec<f64>,
    /// The model's label in words.
    pub label: String,
}

/// The train's linear periodic system with a fixed engaged set, ready for the Floquet
/// kernels: speed-independent; the speed enters as the common period T(rpm).
#[derive(Debug, Clone, PartialEq)]
pub struct FloquetSystem {
    /// Degrees of freedom of the train (bodies).
    pub bodies: usize,
    /// Degrees of freedom of the system (bodies, less one for a free rotation).
    pub n: usize,
    /// Which meshes carry stiffness.
    pub engaged: Vec<bool>,
    /// ω_ref = sqrt(k̄_1 / m_e,1) (rad/s): τ = ω_ref t.
    pub omega_ref: f64,
    /// Input revolutions in the common period.
    pub period_revs: f64,
    /// Mesh cycles per input revolution of the first mesh (Ω of the first mesh ↔ rpm).
    pub cycles_per_rev: f64,
    /// Basis B (rows: train bodies, columns: system coordinates) when the free rotation is
    /// removed.
    pub basis: Option<Vec<Vec<f64>>>,
    /// K̂_s (n × n, row-major rows).
    pub k_springs: Vec<Vec<f64>>,
    /// Ĉ (n × n).
    pub c: Vec<Vec<f64>>,
    /// Engaged meshes.
    pub meshes: Vec<FloquetMesh>,
    /// Undamped modes at mean stiffness, ascending (free rotation left out).
    pub modes: Vec<ModeRef>,
    /// [`FloquetSystem::lambda_max_shifted`], kept (speed-independent; updated by
    /// [`FloquetSystem::set_mesh_shape`]).
    pub lambda_max: f64,
}

impl FloquetSystem {
    /// The system of `train` with the static contact state at its pre-load (meshes open at
    /// rest carry no stiffness); see [`FloquetSystem::with_engaged`].
    pub fn new(train: &GearTrain) -> Result<FloquetSystem, FloquetTrainError> {
        let st = statics::statics(train, train.preload_magnitude())
            .map_err(|e| FloquetTrainError::Statics(format!("{e:?}")))?;
        Self::with_engaged(train, &st.engaged())
    }

    /// The system of `train` with the meshes of `engaged` in contact.
    pub fn with_engaged(
        train: &GearTrain,
        engaged: &[bool],
    ) -> Result<FloquetSystem, FloquetTrainError> {
        let nb = train.dof();
        if engaged.len() != train.meshes.len() {
            return Err(FloquetTrainError::invalid(
                "engaged",
                engaged.len(),
                format!("one flag per mesh ({})", train.meshes.len()),
            ));
        }
        if train.meshes.is_empty() {
            return Err(FloquetTrainError::invalid(
                "train.mesh",
                0,
                "at least one mesh",
            ));
        }
        let scales = train.scales();
        let wr = scales.omega_ref;
        if !(wr.is_finite() && wr > 0.0) {
            return Err(FloquetTrainError::invalid(
                "train.mesh[0].mesh_stiffness",
                wr,
                "a finite positive reference frequency sqrt(k̄/m_e)",
            ));
        }
        let mass = train.mass();
        let sq: Vec<f64> = mass.iter().map(|m| m.sqrt()).collect();
        let ks = train.spring_stiffness();
        let cf = train.damping(engaged);
        // Full mass-normalised matrices.
        let khat: Vec<Vec<f64>> = (0..nb)
            .map(|i| {
                (0..nb)
                    .map(|j| ks[i][j] / (sq[i] * sq[j] * wr * wr))
                    .collect()
            })
            .collect();
        let chat: Vec<Vec<f64>> = (0..nb)
            .map(|i| (0..nb).map(|j| cf[i][j] / (sq[i] * sq[j] * wr)).collect())
            .collect();
        let free = statics::free_rotation(train)
            .map_err(|e| FloquetTrainError::Statics(format!("{e:?}")))?;
        let basis = free.map(|z| complement_basis(&z, &sq));
        let n = basis.as_ref().map_or(nb, |b| b[0].len());
        let project_mat = |a: &Vec<Vec<f64>>| -> Vec<Vec<f64>> {
            match &basis {
                None => a.clone(),
                Some(b) => {
                    // Bᵀ A B.
                    let ab: Vec<Vec<f64>> = (0..nb)
                        .map(|i| {
                            (0..n)
                                .map(|j| (0..nb).map(|k| a[i][k] * b[k][j]).sum())
                                .collect()
                        })
                        .collect();
                    (0..n)
                        .map(|i| {
                            (0..n)
                                .map(|j| (0..nb).map(|k| b[k][i] * ab[k][j]).sum())
                                .collect()
                        })
                        .collect()
                }
            }
        };
        let project_vec = |v: &[f64]| -> Vec<f64> {
            match &basis {
                None => v.to_vec(),
                Some(b) => (0..n)
                    .map(|j| (0..nb).map(|k| b[k][j] * v[k]).sum())
                    .collect(),
            }
        };
        let k_springs = symmetrise(project_mat(&khat));
        let c = symmetrise(project_mat(&chat));
        let mut meshes = Vec::new();
        for (m, mesh) in train.meshes.iter().enumerate() {
            if !engaged[m] {
                continue;
            }
            let g = mesh.vector(nb);
            let a = mesh.stiffness_mean.sqrt() / wr;
            let wfull: Vec<f64> = (0..nb).map(|i| a * g[i] / sq[i]).collect();
            meshes.push(FloquetMesh {
                index: m,
                w: project_vec(&wfull),
                phase: mesh.phase,
                cycles: mesh.cycles_per_period,
                profile: MeshProfile::of(&mesh.shape),
            });
        }
        let modes = modes::modes(train, engaged)
            .into_iter()
            .map(|md| {
                let x: Vec<f64> = (0..nb).map(|i| md.shape[i] * sq[i]).collect();
                let mut psi = project_vec(&x);
                let nrm = psi.iter().map(|v| v * v).sum::<f64>().sqrt();
                if nrm > 0.0 {
                    psi.iter_mut().for_each(|v| *v /= nrm);
                }
                ModeRef {
                    omega: md.omega,
                    frequency_hz: md.frequency_hz,
                    psi,
                    label: md.label,
                }
            })
            .collect();
        let mut sys = FloquetSystem {
            bodies: nb,
            n,
            engaged: engaged.to_vec(),
            omega_ref: wr,
            period_revs: train.period_revs.value(),
            cycles_per_rev: scales.cycles_per_rev,
            basis,
            k_springs,
            c,
            meshes,
            modes,
            lambda_max: 0.0,
        };
        sys.validate()?;
        sys.lambda_max = sys.lambda_max_shifted();
        Ok(sys)
    }

    fn validate(&self) -> Result<(), FloquetTrainError> {
        let finite = self
            .k_springs
            .iter()
            .chain(&self.c)
            .flatten()
            .chain(self.meshes.iter().flat_map(|m| m.w.iter()))
            .all(|v| v.is_finite());
        if !finite {
            return Err(FloquetTrainError::invalid(
                "train",
                "non-finite",
                "finite mass-normalised stiffness and damping (inertias, stiffnesses and damping in range)",
            ));
        }
        for m in &self.meshes {
            if !(m.phase.is_finite()) {
                return Err(FloquetTrainError::invalid(
                    format!("train.mesh[{}].phase", m.index),
                    m.phase,
                    "finite",
                ));
            }
            if m.cycles == 0 {
                return Err(FloquetTrainError::invalid(
                    format!("train.mesh[{}] cycles_per_period", m.index),
                    0,
                    "≥ 1",
                ));
            }
        }
        Ok(())
    }

    /// tr Ĉ (Liouville: det Φ_x(T) = exp(−T tr Ĉ)).
    pub fn trace_c(&self) -> f64 {
        (0..self.n).map(|i| self.c[i][i]).sum()
    }

    /// The damping shift σ = tr Ĉ / (2n): x = e^{−στ} y makes the damping of y traceless.
    pub fn sigma(&self) -> f64 {
        self.trace_c() / (2.0 * self.n as f64)
    }

    /// The common period T = ω_ref × period_revs × 60 / rpm (non-dimensional).
    pub fn period(&self, rpm: f64) -> f64 {
        self.omega_ref * self.period_revs * 60.0 / rpm
    }

    /// Ω_m = 2π c_m / T of engaged mesh `k` (exactly c_m cycles in the float T).
    pub fn mesh_omega(&self, k: usize, period: f64) -> f64 {
        2.0 * PI * self.meshes[k].cycles as f64 / period
    }

    /// Ω of the first train mesh (the single-mesh Ω) at `rpm`.
    pub fn omega_of_rpm(&self, rpm: f64) -> f64 {
        self.cycles_per_rev * rpm * 2.0 * PI / 60.0 / self.omega_ref
    }

    /// K̂ at mean stiffness (every mesh at k̂ = 1).
    pub fn mean_stiffness(&self) -> Vec<Vec<f64>> {
        let mut k = self.k_springs.clone();
        for m in &self.meshes {
            add_outer(&mut k, &m.w, 1.0);
        }
        k
    }

    /// K̂(τ) at `rpm` (for cross-checks).
    pub fn stiffness_at(&self, rpm: f64, tau: f64) -> Vec<Vec<f64>> {
        let period = self.period(rpm);
        let mut k = self.k_springs.clone();
        for (i, m) in self.meshes.iter().enumerate() {
            let th = self.mesh_omega(i, period) * tau - 2.0 * PI * m.phase;
            add_outer(&mut k, &m.w, profile_eval(&m.profile, th));
        }
        k
    }

    /// The largest eigenvalue of the shifted stiffness at its largest, K̂_s + Σ max k̂_m w wᵀ
    /// − σĈ + σ²I (sets the step of the high-order kernel; speed-independent).
    pub fn lambda_max_shifted(&self) -> f64 {
        let s = self.sigma();
        let mut k = self.k_springs.clone();
        for m in &self.meshes {
            add_outer(&mut k, &m.w, m.profile.max_value().max(0.0));
        }
        for i in 0..self.n {
            for j in 0..self.n {
                k[i][j] -= s * self.c[i][j];
            }
            k[i][i] += s * s;
        }
        let (vals, _) = jacobi(&k);
        vals.iter().copied().fold(0.0, f64::max)
    }

    /// Set the phase γ of train mesh `mesh` (a map over the mesh phase). No-op when the mesh
    /// is not engaged.
    pub fn set_mesh_phase(&mut self, mesh: usize, gamma: f64) {
        for m in &mut self.meshes {
            if m.index == mesh {
                m.phase = gamma;
            }
        }
    }

    /// Set the stiffness shape of train mesh `mesh` (a map over a mesh's variation; the mean
    /// k̄ and so w_m unchanged).
    pub fn set_mesh_shape(&mut self, mesh: usize, shape: &MeshStiffness) {
        for m in &mut self.meshes {
            if m.index == mesh {
                m.profile = MeshProfile::of(shape);
            }
        }
        self.lambda_max = self.lambda_max_shifted();
    }
}

/// k̂(θ) of a profile.
pub fn profile_eval(p: &MeshProfile, theta: f64) -> f64 {
    match p {
        MeshProfile::Constant(v) => *v,
        MeshProfile::Pieces {
            starts,
            values,
            lengths,
        } => {
            let th = theta.rem_euclid(2.0 * PI);
            for j in 0..starts.len() {
                let d = (th - starts[j]).rem_euclid(2.0 * PI);
                if d < lengths[j] {
                    return values[j];
                }
            }
            values[values.len() - 1]
        }
        MeshProfile::Harmonics(h) => {
            1.0 + h
                .iter()
                .map(|h| h.amplitude * (h.order as f64 * theta + h.phase).cos())
                .sum::<f64>()
        }
    }
}

fn add_outer(k: &mut [Vec<f64>], w: &[f64], s: f64) {
    for i in 0..w.len() {
        for j in 0..w.len() {
            k[i][j] += s * w[i] * w[j];
        }
    }
}

fn symmetrise(mut a: Vec<Vec<f64>>) -> Vec<Vec<f64>> {
    let n = a.len();
    for i in 0..n {
        for j in i + 1..n {
            let v = 0.5 * (a[i][j] + a[j][i]);
            a[i][j] = v;
            a[j][i] = v;
        }
    }
    a
}

/// Orthonormal basis (N × (N−1)) of the complement of ẑ = M^{1/2} z / |M^{1/2} z|: the last
/// N − 1 columns of the Householder reflector H = I − 2 v vᵀ / vᵀv, v = ẑ + sign(ẑ_p) e_p
/// (p the largest component), which maps ẑ to ∓e_p.
fn complement_basis(z: &[f64], sq: &[f64]) -> Vec<Vec<f64>> {
    let n = z.len();
    let mut zh: Vec<f64> = (0..n).map(|i| z[i] * sq[i]).collect();
    let nrm = zh.iter().map(|v| v * v).sum::<f64>().sqrt();
    zh.iter_mut().for_each(|v| *v /= nrm);
    let p = (0..n)
        .max_by(|&a, &b| zh[a].abs().total_cmp(&zh[b].abs()))
        .unwrap_or(0);
    let mut v = zh.clone();
    v[p] += zh[p].signum();
    let vv: f64 = v.iter().map(|x| x * x).sum();
    let cols: Vec<usize> = (0..n).filter(|&j| j != p).collect();
    (0..n)
        .map(|i| {
            cols.iter()
                .map(|&j| f64::from(u8::from(i == j)) - 2.0 * v[i] * v[j] / vv)
                .collect()
        })
        .collect()
}
