//! The thin-slice model and the load sharing at every mesh position.
//!
//! ```text
//! mesh position θ ∈ [0, 2π): one transverse base pitch of roll, θ = 0 when pair 0 enters
//!     contact (at A) on the face end z = 0
//! slice j: z ∈ [j Δz, (j+1) Δz], Δz = b / S
//! pair k (k = 0, 1, …; the pair that entered k cycles ago) at face coordinate z:
//!     s_k(θ, z) = (θ/2π + k) p_bt − z tan β_b        (path coordinate from A; helix shift)
//! element (k, j): the part of the slice with 0 ≤ s_k < g_α, of length ℓ (exact: the ends of
//!     the path cut the slice), evaluated at its midpoint (s_m, z_m):
//!     k_e = c(s_m) ℓ          (N/µm)       m_e = m_profile(s_m) + m_lead(z_m)   (µm)
//! load sharing at the transmitted force W (N along the transverse line of action):
//!     Σ_e k_e (δ − m_e)⁺ = W        δ(θ): the loaded transmission error (µm)
//!     piecewise linear and increasing in δ: with the m_e sorted ascending, the first i with
//!     δ_i = (W + Σ_{e≤i} k_e m_e) / Σ_{e≤i} k_e ≤ m_{i+1} is the exact solution
//!     k(θ) = dW/dδ = Σ_{m_e<δ} k_e      (the closed elements only)
//!     unloaded TE δ₀(θ) = min_e m_e     (the first element to touch; 0 without modifications)
//!     element load F_e = k_e (δ − m_e)⁺, pair load P_k = Σ_j F_(k,j), line load F_e / Δz
//! ```
//!
//! The profile modifications are functions of the path coordinate (pinion tip relief and
//! gear root relief measured back from E, gear tip relief and pinion root relief from A), the
//! lead modifications of the face coordinate (crowning C_β (2z/b − 1)², end relief from each
//! face end); pinion and gear amounts add.

use crate::geometry::Geometry;
use crate::input::{FlankModification, MeshInput, Relief};
use crate::pair::PairStiffness;
use serde::Serialize;
use std::f64::consts::PI;
use strutt_model::{Harmonic, MeshStiffness, ModelError};

/// Harmonics listed in a result (stiffness κ_j and TE).
pub const HARMONICS_REPORTED: usize = 10;
/// Relative tolerance of Σ F_e = W checked after every solve (rounding of a sum of ~100
/// terms is ~1e-15; a larger residual is a numerical failure).
pub const LOAD_BALANCE_TOL: f64 = 1e-9;
/// Elements shorter than this fraction of a slice are dropped (a path end exactly on a slice
/// edge leaves a zero-length piece by rounding).
const MIN_FRACTION: f64 = 1e-12;

/// Why a mesh analysis failed.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    /// Bad input: the message names the key.
    #[error(transparent)]
    Input(#[from] ModelError),
    /// A numerical failure.
    #[error("{0}")]
    Numerical(String),
}

/// One slice of one tooth pair at one mesh position.
#[derive(Debug, Clone, Copy)]
struct Element {
    pair: usize,
    slice: usize,
    /// ℓ (mm).
    len: f64,
    /// s_m (mm).
    s: f64,
    /// m_e (µm).
    m: f64,
}

/// The pair, its geometry and its slice elements at every mesh position (load independent).
#[derive(Debug, Clone)]
pub struct Mesh {
    /// The input as given.
    pub input: MeshInput,
    /// The geometry.
    pub geometry: Geometry,
    /// The input's transmitted force W (N).
    pub load_n: f64,
    /// Tooth pairs tracked per position, ⌈ε_γ⌉.
    pub pairs: usize,
    elements: Vec<Vec<Element>>,
}

/// The solution at every mesh position.
#[derive(Debug, Clone, Serialize)]
pub struct MeshResult {
    /// The geometry.
    pub geometry: Geometry,
    /// The pair stiffness at this load.
    pub pair_stiffness: PairStiffness,
    /// Transmitted force W (N, along the transverse line of action).
    pub load_n: f64,
    /// Mesh positions N.
    pub positions: usize,
    /// Slices S.
    pub slices: usize,
    /// θ_i = 2π i / N (rad).
    pub theta_rad: Vec<f64>,
    /// k(θ_i) = dW/dδ (N/m).
    pub stiffness_n_per_m: Vec<f64>,
    /// Loaded transmission error δ(θ_i) (µm along the transverse line of action).
    pub te_loaded_um: Vec<f64>,
    /// Unloaded (geometric) transmission error δ₀(θ_i) (µm).
    pub te_unloaded_um: Vec<f64>,
    /// Load on tooth pair k at position i, `[i][k]` (N).
    pub pair_load_n: Vec<Vec<f64>>,
    /// Midpoints of the slices (mm from the face end z = 0).
    pub slice_z_mm: Vec<f64>,
    /// Line load (N/mm, slice average) of pair k in slice j at position i, `[i][k][j]`.
    pub face_load_n_per_mm: Vec<Vec<Vec<f64>>>,
    /// Headline numbers.
    pub summary: Summary,
    /// The mesh shape k(θ)/k_m for every analysis (`[model] stiffness = …`).
    pub shape: MeshStiffness,
    /// κ_j, φ_j of the shape (orders ≤ 10), the excitation of the j-th tongues.
    pub stiffness_harmonics: Vec<Harmonic>,
    /// Loaded TE harmonics E_j (µm), TE = mean + Σ E_j sin(jθ + ψ_j) (orders ≤ 10).
    pub te_harmonics_um: Vec<Harmonic>,
}

/// Headline numbers of a [`MeshResult`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// k_m, the mean of k over the positions (= the mean of the tabulated shape) (N/m).
    pub mean_stiffness_n_per_m: f64,
    /// min k (N/m).
    pub min_stiffness_n_per_m: f64,
    /// max k (N/m).
    pub max_stiffness_n_per_m: f64,
    /// (k_max − k_min)/k_m (%).
    pub variation_pp_percent: f64,
    /// k_m / b (N/(mm µm)), to compare with ISO's c_γα.
    pub mean_stiffness_per_width: f64,
    /// ISO's k_m = c_γα b (N/m).
    pub iso_mesh_stiffness_n_per_m: f64,
    /// Peak-to-peak loaded TE (µm).
    pub te_pp_loaded_um: f64,
    /// Peak-to-peak unloaded TE (µm).
    pub te_pp_unloaded_um: f64,
    /// Mean loaded TE (µm).
    pub te_mean_loaded_um: f64,
    /// Largest slice line load (N/mm).
    pub max_line_load_n_per_mm: f64,
    /// Largest tooth-pair load (N).
    pub max_pair_load_n: f64,
    /// Largest |Σ F_e / W − 1| over the positions.
    pub load_balance_residual: f64,
}

/// The solution at one mesh position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Position {
    /// δ (µm).
    pub delta: f64,
    /// δ₀ (µm).
    pub delta0: f64,
    /// k = Σ closed k_e (N/µm).
    pub stiffness: f64,
}

fn flank_profile(f: &FlankModification, tip_d: f64, root_d: f64) -> f64 {
    let r = |x: &Option<Relief>, d: f64| x.as_ref().map_or(0.0, |r| r.at(d));
    r(&f.tip_relief, tip_d) + r(&f.root_relief, root_d)
}

impl Mesh {
    /// Validate `input` (`field`: the table's key path, `mesh`) and lay out the elements.
    pub fn new(input: &MeshInput, field: &str) -> Result<Mesh, ModelError> {
        input.validate(field)?;
        let geometry = Geometry::new(input, field)?;
        let g = geometry.path_of_contact_mm;
        for (name, f) in [("pinion", &input.pinion), ("gear", &input.gear)] {
            for (what, r) in [
                ("tip_relief", &f.tip_relief),
                ("root_relief", &f.root_relief),
            ] {
                if let Some(r) = r
                    && r.length_mm > g
                {
                    return Err(ModelError::range(
                        format!("{field}.{name}.{what}.length_mm"),
                        r.length_mm,
                        format!("in (0, g_α] = (0, {g:.4}] mm (the path of contact)"),
                    ));
                }
            }
        }
        let load_n = match (input.load_n, input.pinion_torque_nm) {
            (Some(w), _) => w,
            // W = T1 / r_b1 (r_b1 in m).
            (None, Some(t)) => t / (geometry.pinion_base_radius_mm() * 1e-3),
            (None, None) => unreachable!("validated: one of load_n, pinion_torque_nm"),
        };
        // Check the ISO model's limits once, here.
        PairStiffness::new(input, &geometry, load_n, field)?;
        let pbt = geometry.base_pitch_mm;
        let t = geometry.tan_base_helix();
        let b = input.face_width_mm;
        let dz = b / input.slices as f64;
        let pairs = (geometry.eps_gamma - 1e-12).ceil() as usize;
        let crown = input.pinion.crowning_um + input.gear.crowning_um;
        let lead = |z: f64| {
            let e = 2.0 * z / b - 1.0;
            let d = z.min(b - z);
            let end = |f: &FlankModification| f.end_relief.as_ref().map_or(0.0, |r| r.at(d));
            crown * e * e + end(&input.pinion) + end(&input.gear)
        };
        let profile = |s: f64| {
            // Pinion: tip at E (g − s), root at A (s); gear: tip at A, root at E.
            flank_profile(&input.pinion, g - s, s) + flank_profile(&input.gear, s, g - s)
        };
        let n = input.positions;
        let elements = (0..n)
            .map(|i| {
                let mut v = Vec::with_capacity(pairs * input.slices);
                for k in 0..pairs {
                    let u = (i as f64 / n as f64 + k as f64) * pbt;
                    for j in 0..input.slices {
                        let (z0, z1) = (j as f64 * dz, (j + 1) as f64 * dz);
                        // The part of the slice with 0 ≤ u − z t < g.
                        let (lo, hi) = if t > 0.0 {
                            (z0.max((u - g) / t), z1.min(u / t))
                        } else if (0.0..g).contains(&u) {
                            (z0, z1)
                        } else {
                            (z0, z0)
                        };
                        let len = hi - lo;
                        if len <= MIN_FRACTION * dz {
                            continue;
                        }
                        let zm = 0.5 * (lo + hi);
                        let s = (u - zm * t).clamp(0.0, g);
                        v.push(Element {
                            pair: k,
                            slice: j,
                            len,
                            s,
                            m: profile(s) + lead(zm),
                        });
                    }
                }
                v
            })
            .collect();
        Ok(Mesh {
            input: input.clone(),
            geometry,
            load_n,
            pairs,
            elements,
        })
    }

    /// The pair stiffness at the transmitted force `load_n`.
    pub fn pair_stiffness(&self, load_n: f64) -> Result<PairStiffness, ModelError> {
        PairStiffness::new(&self.input, &self.geometry, load_n, "mesh")
    }

    /// The load sharing at position i into `loads` (element loads F_e, N, in element order).
    fn solve_position(
        &self,
        i: usize,
        c: &PairStiffness,
        w: f64,
        order: &mut Vec<usize>,
        k: &mut Vec<f64>,
        loads: &mut Vec<f64>,
    ) -> Result<Position, MeshError> {
        let el = &self.elements[i];
        if el.is_empty() {
            return Err(MeshError::Numerical(format!(
                "no tooth pair in contact at mesh position {i}"
            )));
        }
        k.clear();
        k.extend(el.iter().map(|e| c.at(e.s) * e.len));
        order.clear();
        order.extend(0..el.len());
        order.sort_by(|&a, &b| el[a].m.total_cmp(&el[b].m));
        let (mut ks, mut km) = (0.0, 0.0);
        let mut delta = f64::NAN;
        for (r, &e) in order.iter().enumerate() {
            ks += k[e];
            km += k[e] * el[e].m;
            // δ = (W + Σ k m)/Σ k with the r + 1 lowest elements closed.
            let d = (w + km) / ks;
            if r + 1 == order.len() || d <= el[order[r + 1]].m {
                delta = d;
                break;
            }
        }
        let delta0 = el[order[0]].m;
        loads.clear();
        let mut stiffness = 0.0;
        for (e, ke) in el.iter().zip(k.iter()) {
            let gap = delta - e.m;
            if gap > 0.0 {
                stiffness += ke;
                loads.push(ke * gap);
            } else {
                loads.push(0.0);
            }
        }
        if !(delta.is_finite() && stiffness > 0.0) {
            return Err(MeshError::Numerical(format!(
                "load sharing at mesh position {i}: δ = {delta}, k = {stiffness}"
            )));
        }
        Ok(Position {
            delta,
            delta0,
            stiffness,
        })
    }

    /// δ, δ₀ and k at every position for the transmitted force `load_n` (N), without the
    /// per-element tables (for load sweeps).
    pub fn positions_at(&self, load_n: f64) -> Result<Vec<Position>, MeshError> {
        let c = self.pair_stiffness(load_n)?;
        let (mut order, mut k, mut loads) = (vec![], vec![], vec![]);
        (0..self.elements.len())
            .map(|i| self.solve_position(i, &c, load_n, &mut order, &mut k, &mut loads))
            .collect()
    }

    /// The full solution at the input's load.
    pub fn solve(&self) -> Result<MeshResult, MeshError> {
        self.solve_at(self.load_n)
    }

    /// The full solution at the transmitted force `load_n` (N).
    pub fn solve_at(&self, load_n: f64) -> Result<MeshResult, MeshError> {
        strutt_model::error::check::positive("mesh.load_n", load_n)?;
        let c = self.pair_stiffness(load_n)?;
        let n = self.elements.len();
        let slices = self.input.slices;
        let dz = self.input.face_width_mm / slices as f64;
        let (mut order, mut k, mut loads) = (vec![], vec![], vec![]);
        let mut theta = Vec::with_capacity(n);
        let (mut stiff, mut te, mut te0) = (vec![], vec![], vec![]);
        let mut pair_load = Vec::with_capacity(n);
        let mut face = Vec::with_capacity(n);
        let mut residual: f64 = 0.0;
        for i in 0..n {
            let p = self.solve_position(i, &c, load_n, &mut order, &mut k, &mut loads)?;
            theta.push(2.0 * PI * i as f64 / n as f64);
            // N/µm → N/m.
            stiff.push(p.stiffness * 1e6);
            te.push(p.delta);
            te0.push(p.delta0);
            let mut pl = vec![0.0; self.pairs];
            let mut fl = vec![vec![0.0; slices]; self.pairs];
            for (e, f) in self.elements[i].iter().zip(&loads) {
                pl[e.pair] += f;
                fl[e.pair][e.slice] += f / dz;
            }
            let total: f64 = loads.iter().sum();
            residual = residual.max((total / load_n - 1.0).abs());
            pair_load.push(pl);
            face.push(fl);
        }
        if residual > LOAD_BALANCE_TOL {
            return Err(MeshError::Numerical(format!(
                "load sharing: Σ F / W − 1 = {residual:e} (tolerance {LOAD_BALANCE_TOL:e})"
            )));
        }
        let shape = MeshStiffness::tabulated(&stiff, "mesh.shape")?;
        let stiffness_harmonics: Vec<Harmonic> = shape
            .harmonics(HARMONICS_REPORTED)
            .into_iter()
            .filter(|h| h.order as usize <= HARMONICS_REPORTED)
            .collect();
        let te_harmonics_um = sine_harmonics(&te, HARMONICS_REPORTED);
        let fold = |v: &[f64]| {
            v.iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                    (a.min(x), b.max(x))
                })
        };
        let mean = stiff.iter().sum::<f64>() / n as f64;
        let (kmin, kmax) = fold(&stiff);
        let (tmin, tmax) = fold(&te);
        let (t0min, t0max) = fold(&te0);
        let max_line = face
            .iter()
            .flatten()
            .flatten()
            .fold(0.0f64, |a, &b| a.max(b));
        let max_pair = pair_load.iter().flatten().fold(0.0f64, |a, &b| a.max(b));
        let b = self.input.face_width_mm;
        let summary = Summary {
            mean_stiffness_n_per_m: mean,
            min_stiffness_n_per_m: kmin,
            max_stiffness_n_per_m: kmax,
            variation_pp_percent: 100.0 * (kmax - kmin) / mean,
            mean_stiffness_per_width: mean / (b * 1e6),
            iso_mesh_stiffness_n_per_m: c.c_gamma_alpha * b * 1e6,
            te_pp_loaded_um: tmax - tmin,
            te_pp_unloaded_um: t0max - t0min,
            te_mean_loaded_um: te.iter().sum::<f64>() / n as f64,
            max_line_load_n_per_mm: max_line,
            max_pair_load_n: max_pair,
            load_balance_residual: residual,
        };
        Ok(MeshResult {
            geometry: self.geometry.clone(),
            pair_stiffness: c,
            load_n,
            positions: n,
            slices,
            theta_rad: theta,
            stiffness_n_per_m: stiff,
            te_loaded_um: te,
            te_unloaded_um: te0,
            pair_load_n: pair_load,
            slice_z_mm: (0..slices).map(|j| (j as f64 + 0.5) * dz).collect(),
            face_load_n_per_mm: face,
            summary,
            shape,
            stiffness_harmonics,
            te_harmonics_um,
        })
    }
}

/// Harmonics of the periodic linear interpolant of `v` (see
/// `strutt_model::stiffness::TabulatedShape`) in the sine convention of the project's STE:
/// v ≈ mean + Σ E_j sin(jθ + ψ_j), orders 1..=n.
pub fn sine_harmonics(v: &[f64], n: usize) -> Vec<Harmonic> {
    let len = v.len();
    let nf = len as f64;
    (1..=n)
        .map(|j| {
            let (mut a, mut b) = (0.0, 0.0);
            for (i, &x) in v.iter().enumerate() {
                let ang = 2.0 * PI * ((i * j) % len) as f64 / nf;
                a += x * ang.cos();
                b += x * ang.sin();
            }
            let xh = PI * j as f64 / nf;
            let hat = (xh.sin() / xh).powi(2);
            // v ≈ … + a_j cos jθ + b_j sin jθ;  E sin(jθ + ψ) = E sin ψ cos jθ + E cos ψ sin jθ.
            let (a, b) = (2.0 * a / nf * hat, 2.0 * b / nf * hat);
            Harmonic {
                order: j as u32,
                amplitude: a.hypot(b),
                phase: a.atan2(b),
            }
        })
        .collect()
}
