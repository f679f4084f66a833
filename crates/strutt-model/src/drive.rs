//! The whole drive (docs/theory.md §5): two pinions pre-loaded against opposite flanks of one bull
//! gear, each held by its own worm stage.
//!
//! Coordinates q = (φ_A, φ_B, φ_G): rotations of pinion A, pinion B and the bull gear away from
//! the kinematic motion the motor imposes through the worm stages. SI units.
//!
//! ```text
//! u_A = r_p φ_A − R_G φ_G − e_A(t) = g_A·q − e_A,  g_A = ( r_p,    0, −R_G)
//! u_B = R_G φ_G − r_p φ_B − e_B(t) = g_B·q − e_B,  g_B = (   0, −r_p,  R_G)
//! F_c = k_c(t) f_c(u_c) + c_m u_c'                  (f_c(u) = u while mesh c is in contact)
//! I_A φ_A'' + c_w φ_A' + k_w (φ_A − δ_A) = − r_p F_A
//! I_B φ_B'' + c_w φ_B' + k_w (φ_B + δ_B) = + r_p F_B
//! I_G φ_G''                              =   R_G (F_A − F_B) − T_L
//! ```
//!
//! With both meshes in contact this is the linear periodic system
//! `M q'' + C q' + K(t) q = Q(t)`:
//!
//! ```text
//! M = diag(I_A, I_B, I_G)
//! C = diag(c_w, c_w, 0) + Σ_c c_m,c g_c g_cᵀ
//! K(t) = diag(k_w, k_w, 0) + Σ_c k_m,c k̂_c(θ_c) g_c g_cᵀ,   θ_A = ω_e t, θ_B = ω_e t − 2πγ
//! Q(t) = (k_w δ_A, −k_w δ_B, −T_L) + Σ_c g_c (k_c(t) e_c(t) + c_m,c e_c'(t))
//! ```
//!
//! k̂_c is the mean-1 stiffness shape of `[gear]` ([`MeshStiffness`]); mesh B lags mesh A by
//! the mesh phase γ (a fraction of a mesh cycle), the same shift applies to its STE.
//! Damping ratios: c_m = 2 ζ_m sqrt(k_m m_e) (m_e of one mesh, docs/theory.md §1) and
//! c_w = 2 ζ_w sqrt(k_w I_pinion).
//!
//! Non-dimensional form used by the Floquet solver ([`DriveSystem`]): τ = ω_n t with ω_n the
//! natural frequency of mesh A alone (sqrt(k_m,A / m_e), the single-mesh ω_n, so that
//! Ω = ω_e / ω_n means the same as for one mesh), mass-normalised x = M^{1/2} q:
//!
//! ```text
//! x'' + Ĉ x' + K̂(τ) x = 0,  K̂(τ) = K̂_w + Σ_c k̂_c(Ωτ − 2πγ_c) w_c w_cᵀ,
//! w_c = sqrt(k_m,c) M^{−1/2} g_c / ω_n,  Ĉ = M^{−1/2} C M^{−1/2} / ω_n
//! ```
//!
//! Liouville: det Φ(T) = exp(−T tr Ĉ) = exp(−T_phys tr(M⁻¹C)).

// Matrix code: index loops mirror the formulas.
#![allow(clippy::needless_range_loop)]

use crate::case::CaseFile;
use crate::error::{ModelError, check};
use crate::params::Harmonic;
use crate::stiffness::MeshStiffness;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::path::Path;

/// Degrees of freedom of the drive (φ_A, φ_B, φ_G).
pub const DOF: usize = 3;
/// State dimension (q, q').
pub const STATE: usize = 2 * DOF;

/// A 3-vector.
pub type V3 = [f64; DOF];
/// A 3×3 matrix, row-major.
pub type M3 = [[f64; DOF]; DOF];

/// Largest tooth count of a pinion or the bull gear (a hunting-tooth period of larger counts
/// is beyond any analysis; real gears stay below a few thousand teeth).
pub const MAX_TEETH: u32 = 100_000;
/// Module range (mm): watch gears (≈ 0.05 mm) to the largest mill and kiln girth gears.
pub const MODULE_MM_RANGE: (f64, f64) = (0.01, 1000.0);
/// Pressure-angle range (degrees): involute gears are cut at 14.5–30°.
pub const PRESSURE_ANGLE_DEG_RANGE: (f64, f64) = (5.0, 45.0);
/// Inertia range (kg m²) of a pinion chain or the bull gear.
pub const INERTIA_RANGE: (f64, f64) = (1e-12, 1e12);
/// Mean mesh-stiffness range (N/m): plastic micro gears to the stiffest steel meshes.
pub const MESH_STIFFNESS_RANGE: (f64, f64) = (1e3, 1e13);
/// Worm-stage torsional-stiffness range (N m/rad).
pub const WORM_STIFFNESS_RANGE: (f64, f64) = (1e-3, 1e13);
/// Largest pre-load or load torque magnitude (N m).
pub const MAX_TORQUE: f64 = 1e9;
/// Largest pinion speed (rpm).
pub const MAX_RPM: f64 = 1e6;
/// Largest backlash 2b and STE amplitude, in modules (a tooth is π/2 modules thick: a
/// clearance or a transmission error of a whole module is no longer a gear mesh).
pub const MAX_CLEARANCE_MODULES: f64 = 1.0;
/// Largest number of periods of the drive's fastest free vibration that one mesh period may
/// hold: the single-mesh bound 1 / [`crate::MIN_OMEGA`] (every solver's work per mesh period
/// grows with it), applied to the fastest mode instead of the one mesh's ω_n.
pub const MAX_FAST_CYCLES_PER_MESH_PERIOD: f64 = 1.0 / crate::MIN_OMEGA;
/// Work bound of the drive's harmonic-balance solves (pre-load sizing and the response
/// cross-check of cosine, Fourier and tabulated meshes), in 3×3 block operations per speed:
/// the banded solve with H = 4 (J + N) harmonics and band J costs (8 (J + N) + 1) J²
/// (J the highest stiffness order, N the highest STE order). 4.2e6 is J = 64 with N = 64,
/// about 0.4 s per speed on the build machine (J = 200, N = 1 measured 6.7 s per speed).
pub const MAX_HB_BLOCK_WORK: f64 = 4.2e6;
/// Relative tolerance of the statics' contact-state consistency (deflections within this
/// fraction of the static deflection of zero count as contact: exactly at the release load
/// the unloaded mesh's deflection is zero up to rounding).
pub const STATICS_CONTACT_TOL: f64 = 1e-9;
/// Smallest equilibrated determinant of the statics' stiffness matrix (below: singular).
pub const STATICS_SINGULAR_DET: f64 = 1e-12;

/// `v` in `[lo, hi]` (finite), or the range error naming `field` and `why`.
fn in_range(field: &str, v: f64, (lo, hi): (f64, f64), why: &str) -> Result<f64, ModelError> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(v)
    } else {
        Err(ModelError::range(
            field,
            v,
            format!(
                "in [{}, {}]{why}",
                crate::fmt_value(lo),
                crate::fmt_value(hi)
            ),
        ))
    }
}

/// A positive `v` at most `max` (in `unit`).
fn at_most(field: &str, v: f64, max: f64, unit: &str) -> Result<f64, ModelError> {
    if v <= max {
        Ok(v)
    } else {
        Err(ModelError::range(
            field,
            v,
            format!("> 0 and ≤ {} {unit}", crate::fmt_value(max)),
        ))
    }
}

/// A tooth count in `[1, MAX_TEETH]`.
fn check_teeth(field: &str, z: u32) -> Result<(), ModelError> {
    if (1..=MAX_TEETH).contains(&z) {
        Ok(())
    } else {
        Err(ModelError::range(
            field,
            f64::from(z),
            format!("an integer in [1, {MAX_TEETH}]"),
        ))
    }
}

/// The highest harmonic order of a stiffness shape that the harmonic balance resolves
/// (0 for a constant or piecewise-constant shape, which take the exact flow instead) and
/// the key that sets it.
fn stiffness_order(shape: &MeshStiffness, field: &str) -> (u32, String) {
    match shape {
        MeshStiffness::Rectangular { .. } => (0, field.to_string()),
        MeshStiffness::Fourier { harmonics } => harmonics
            .iter()
            .enumerate()
            .filter(|(_, h)| h.amplitude != 0.0)
            .map(|(i, h)| (h.order, format!("{field}.harmonics[{i}].order")))
            .max_by_key(|(o, _)| *o)
            .unwrap_or((0, field.to_string())),
        s => (
            s.harmonics(0).iter().map(|h| h.order).max().unwrap_or(0),
            field.to_string(),
        ),
    }
}

/// Per-mesh overrides of the `[drive]` mesh data (`[drive.mesh_a]`, `[drive.mesh_b]`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshOverride {
    /// Mean mesh stiffness k_m (N/m).
    pub mesh_stiffness: Option<f64>,
    /// Stiffness shape (mean 1).
    pub stiffness: Option<MeshStiffness>,
    /// Mesh damping ratio ζ_m.
    pub mesh_damping_ratio: Option<f64>,
    /// STE harmonics (amplitudes in metres).
    pub ste: Option<Vec<Harmonic>>,
    /// Total backlash 2b_c (m).
    pub backlash: Option<f64>,
}

/// The `[drive]` table as written. SI units unless the key says otherwise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriveData {
    /// Pinion teeth Z_p (both pinions).
    pub pinion_teeth: u32,
    /// Bull-gear teeth Z_G.
    pub gear_teeth: u32,
    /// Module (mm).
    pub module_mm: f64,
    /// Pressure angle (degrees), default 20.
    #[serde(default = "default_pressure_angle")]
    pub pressure_angle_deg: f64,
    /// Inertia of each pinion with its worm wheel, worm and motor reflected (kg m²).
    pub pinion_inertia: Option<f64>,
    /// Inertia of pinion A (instead of `pinion_inertia`).
    pub pinion_a_inertia: Option<f64>,
    /// Inertia of pinion B (instead of `pinion_inertia`).
    pub pinion_b_inertia: Option<f64>,
    /// Bull gear with table and load (kg m²).
    pub gear_inertia: f64,
    /// Mean mesh stiffness k_m (N/m), both meshes unless overridden.
    pub mesh_stiffness: Option<f64>,
    /// Stiffness shape (mean 1), both meshes unless overridden; default constant.
    pub stiffness: Option<MeshStiffness>,
    /// Mesh damping ratio ζ_m: c_m = 2 ζ_m sqrt(k_m m_e).
    pub mesh_damping_ratio: Option<f64>,
    /// Mesh phase γ in [0, 1): mesh B lags mesh A by γ mesh cycles.
    pub mesh_phase: Option<f64>,
    /// Angle between the two pinion centres about the bull-gear axis (degrees), from which
    /// γ = frac(Z_G · angle / 360°) (instead of `mesh_phase`).
    pub pinion_angle_deg: Option<f64>,
    /// Torsional stiffness of one worm stage seen at its pinion (N m/rad).
    pub worm_stiffness: f64,
    /// Worm-stage damping ratio ζ_w: c_w = 2 ζ_w sqrt(k_w I_pinion).
    pub worm_damping_ratio: f64,
    /// Pre-load torque at each pinion with no load (N m).
    pub preload_torque: f64,
    /// Load torque on the bull gear (N m), default 0.
    #[serde(default)]
    pub load_torque: f64,
    /// STE harmonics (amplitudes in metres), both meshes unless overridden.
    #[serde(default)]
    pub ste: Vec<Harmonic>,
    /// Total backlash 2b per mesh (m), default 0.
    pub backlash: Option<f64>,
    /// Pinion speed (rpm).
    pub pinion_speed_rpm: Option<f64>,
    /// Mesh-A overrides.
    pub mesh_a: Option<MeshOverride>,
    /// Mesh-B overrides.
    pub mesh_b: Option<MeshOverride>,
}

fn default_pressure_angle() -> f64 {
    20.0
}

/// One mesh of the validated drive.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Mesh {
    /// Mean stiffness k_m (N/m).
    pub stiffness_mean: f64,
    /// Stiffness shape (mean 1).
    pub shape: MeshStiffness,
    /// Damping ratio ζ_m.
    pub damping_ratio: f64,
    /// Damping coefficient c_m = 2 ζ_m sqrt(k_m m_e) (N s/m).
    pub damping: f64,
    /// STE harmonics (m).
    pub ste: Vec<Harmonic>,
    /// Total backlash 2b (m).
    pub backlash: f64,
}

/// Contact state of one mesh at rest.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactState {
    /// Working flank in contact (F ≥ 0).
    Contact,
    /// Teeth separated inside the backlash (F = 0): the mesh carries no stiffness.
    Open,
    /// Back flank in contact (u ≤ −2b, F < 0).
    BackFlank,
}

impl ContactState {
    /// Whether the mesh carries stiffness in this state.
    pub fn engaged(self) -> bool {
        !matches!(self, ContactState::Open)
    }
}

/// Statics at mean stiffness with the contact state that makes them consistent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Statics {
    /// Worm-wheel pre-twists δ_A, δ_B (rad) that give the pre-load with no load.
    pub delta: [f64; 2],
    /// Static rotations q = (φ_A, φ_B, φ_G) (rad).
    pub q: V3,
    /// Mesh deflections u_A, u_B (m).
    pub deflection: [f64; 2],
    /// Mesh forces F_A, F_B (N).
    pub force: [f64; 2],
    /// Contact states of meshes A and B.
    pub state: [ContactState; 2],
    /// Pre-load force F_pre = T_pre / r_p (N).
    pub preload_force: f64,
    /// The load torque at which mesh B lets go, 2 R_G F_pre·(share) (N m): the load at which
    /// F_B reaches 0 with both meshes in contact (linear in T_L).
    pub load_at_b_release: f64,
}

impl Statics {
    /// Whether both meshes are in working-flank contact (the design state).
    pub fn both_in_contact(&self) -> bool {
        self.state == [ContactState::Contact, ContactState::Contact]
    }
    /// Sentence describing the contact state, for every output.
    pub fn describe(&self) -> String {
        let w = |s: ContactState| match s {
            ContactState::Contact => "in contact",
            ContactState::Open => "OPEN (teeth separated)",
            ContactState::BackFlank => "on its BACK flank",
        };
        let mut s = format!(
            "at rest mesh A is {} (F_A = {} N), mesh B is {} (F_B = {} N)",
            w(self.state[0]),
            crate::view::sig4(self.force[0]),
            w(self.state[1]),
            crate::view::sig4(self.force[1])
        );
        if !self.both_in_contact() {
            s.push_str(
                "; the pre-load is too small for the load: the linear analyses use this contact state",
            );
        }
        s
    }
}

/// The validated whole-drive model (physical units).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DriveModel {
    /// Pinion teeth.
    pub pinion_teeth: u32,
    /// Bull-gear teeth.
    pub gear_teeth: u32,
    /// Pinion base radius r_p (m).
    pub r_p: f64,
    /// Bull-gear base radius R_G (m).
    pub r_g: f64,
    /// Inertias (I_A, I_B, I_G) (kg m²).
    pub inertia: V3,
    /// Worm stiffness k_w (N m/rad).
    pub worm_stiffness: f64,
    /// Worm damping ratio ζ_w.
    pub worm_damping_ratio: f64,
    /// Worm damping c_w of chains A and B (N m s/rad).
    pub worm_damping: [f64; 2],
    /// Meshes A and B; `None`: the mesh is absent (single-pinion reduction).
    pub meshes: [Option<Mesh>; 2],
    /// Mesh phase γ in [0, 1).
    pub mesh_phase: f64,
    /// Pre-load torque T_pre at each pinion (N m).
    pub preload_torque: f64,
    /// Load torque T_L (N m).
    pub load_torque: f64,
    /// Pinion speed (rpm), if given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pinion_speed_rpm: Option<f64>,
}

/// Mesh-deflection vectors g_A, g_B.
pub fn mesh_vectors(r_p: f64, r_g: f64) -> [V3; 2] {
    [[r_p, 0.0, -r_g], [0.0, -r_p, r_g]]
}

impl DriveData {
    /// Validate and build the model. Every error names the `drive.` key.
    pub fn build(&self) -> Result<DriveModel, ModelError> {
        // Every key is checked against its own range before anything is derived from it.
        check_teeth("drive.pinion_teeth", self.pinion_teeth)?;
        check_teeth("drive.gear_teeth", self.gear_teeth)?;
        in_range("drive.module_mm", self.module_mm, MODULE_MM_RANGE, " mm")?;
        in_range(
            "drive.pressure_angle_deg",
            self.pressure_angle_deg,
            PRESSURE_ANGLE_DEG_RANGE,
            "° (involute gears are cut at 14.5–30°)",
        )?;
        let inertia = |f: &str, v: f64| in_range(f, v, INERTIA_RANGE, " kg m²");
        let (ia, ib) = match (
            self.pinion_inertia,
            self.pinion_a_inertia,
            self.pinion_b_inertia,
        ) {
            (Some(i), None, None) => {
                inertia("drive.pinion_inertia", i)?;
                (i, i)
            }
            (None, Some(a), Some(b)) => (
                inertia("drive.pinion_a_inertia", a)?,
                inertia("drive.pinion_b_inertia", b)?,
            ),
            (Some(_), _, _) => {
                return Err(ModelError::Conflict {
                    field: "pinion inertia".into(),
                    first: "drive.pinion_inertia".into(),
                    second: "drive.pinion_a_inertia / drive.pinion_b_inertia".into(),
                });
            }
            _ => {
                return Err(ModelError::Missing {
                    field: "drive.pinion_inertia".into(),
                    hint: "give drive.pinion_inertia, or both drive.pinion_a_inertia and drive.pinion_b_inertia".into(),
                });
            }
        };
        let ig = inertia("drive.gear_inertia", self.gear_inertia)?;
        let kw = in_range(
            "drive.worm_stiffness",
            self.worm_stiffness,
            WORM_STIFFNESS_RANGE,
            " N m/rad",
        )?;
        let zw = check_damping_ratio("drive.worm_damping_ratio", self.worm_damping_ratio)?;
        check::positive("drive.preload_torque", self.preload_torque)?;
        at_most(
            "drive.preload_torque",
            self.preload_torque,
            MAX_TORQUE,
            "N m",
        )?;
        in_range(
            "drive.load_torque",
            self.load_torque,
            (-MAX_TORQUE, MAX_TORQUE),
            " N m",
        )?;
        if let Some(n) = self.pinion_speed_rpm {
            check::positive("drive.pinion_speed_rpm", n)?;
            at_most("drive.pinion_speed_rpm", n, MAX_RPM, "rpm")?;
        }
        // Clearances and errors of more than a module are not a gear mesh (module in m).
        let clearance_max = MAX_CLEARANCE_MODULES * self.module_mm * 1e-3;
        let gamma = match (self.mesh_phase, self.pinion_angle_deg) {
            (Some(_), Some(_)) => {
                return Err(ModelError::Conflict {
                    field: "mesh phase".into(),
                    first: "drive.mesh_phase".into(),
                    second: "drive.pinion_angle_deg".into(),
                });
            }
            (Some(g), None) => check_phase("drive.mesh_phase", g)?,
            (None, Some(a)) => {
                check::finite("drive.pinion_angle_deg", a)?;
                (self.gear_teeth as f64 * a / 360.0).rem_euclid(1.0)
            }
            (None, None) => 0.0,
        };
        let alpha = self.pressure_angle_deg.to_radians();
        let m = self.module_mm * 1e-3;
        let r_p = 0.5 * m * self.pinion_teeth as f64 * alpha.cos();
        let r_g = 0.5 * m * self.gear_teeth as f64 * alpha.cos();
        let mut meshes: [Option<Mesh>; 2] = [None, None];
        for (c, ov, inertia) in [(0usize, &self.mesh_a, ia), (1, &self.mesh_b, ib)] {
            let name = ["mesh_a", "mesh_b"][c];
            let ov = ov.clone().unwrap_or_default();
            let pick =
                |o: Option<f64>, d: Option<f64>, key: &str| -> Result<(f64, String), ModelError> {
                    match (o, d) {
                        (Some(v), _) => Ok((v, format!("drive.{name}.{key}"))),
                        (None, Some(v)) => Ok((v, format!("drive.{key}"))),
                        (None, None) => Err(ModelError::Missing {
                            field: format!("drive.{key}"),
                            hint: format!("give drive.{key} (both meshes) or drive.{name}.{key}"),
                        }),
                    }
                };
            let (km, f) = pick(ov.mesh_stiffness, self.mesh_stiffness, "mesh_stiffness")?;
            in_range(&f, km, MESH_STIFFNESS_RANGE, " N/m")?;
            let (zm, f) = pick(
                ov.mesh_damping_ratio,
                self.mesh_damping_ratio,
                "mesh_damping_ratio",
            )?;
            check_damping_ratio(&f, zm)?;
            let (shape, shape_key) = match (&ov.stiffness, &self.stiffness) {
                (Some(s), _) => (s.clone(), format!("drive.{name}.stiffness")),
                (None, Some(s)) => (s.clone(), "drive.stiffness".into()),
                (None, None) => (MeshStiffness::constant(), "drive.stiffness".into()),
            };
            shape.validate(&shape_key)?;
            let (ste, ste_key) = match &ov.ste {
                Some(s) => (s.clone(), format!("drive.{name}.ste")),
                None => (self.ste.clone(), "drive.ste".into()),
            };
            for (i, h) in ste.iter().enumerate() {
                let f = format!("{ste_key}[{i}]");
                h.validate(&f)?;
                in_range(
                    &format!("{f}.amplitude"),
                    h.amplitude,
                    (0.0, clearance_max),
                    " m (at most one module)",
                )?;
            }
            check_hb_work(&shape, &shape_key, &ste, &ste_key)?;
            let (b, f) = pick(ov.backlash, self.backlash.or(Some(0.0)), "backlash")?;
            in_range(
                &f,
                b,
                (0.0, clearance_max),
                " m (total 2b, at most one module)",
            )?;
            let me = inertia * ig / (inertia * r_g * r_g + ig * r_p * r_p);
            meshes[c] = Some(Mesh {
                stiffness_mean: km,
                shape,
                damping_ratio: zm,
                damping: 2.0 * zm * (km * me).sqrt(),
                ste,
                backlash: b,
            });
        }
        Ok(DriveModel {
            pinion_teeth: self.pinion_teeth,
            gear_teeth: self.gear_teeth,
            r_p,
            r_g,
            inertia: [ia, ib, ig],
            worm_stiffness: kw,
            worm_damping_ratio: zw,
            worm_damping: [2.0 * zw * (kw * ia).sqrt(), 2.0 * zw * (kw * ib).sqrt()],
            meshes,
            mesh_phase: gamma,
            preload_torque: self.preload_torque,
            load_torque: self.load_torque,
            pinion_speed_rpm: self.pinion_speed_rpm,
        })
    }
}

/// A damping ratio in [0, [`crate::MAX_ZETA`]] (the single mesh's range).
fn check_damping_ratio(field: &str, z: f64) -> Result<f64, ModelError> {
    in_range(
        field,
        z,
        (0.0, crate::MAX_ZETA),
        " (ten times critical damping at most)",
    )
}

/// Refuse a mesh whose harmonic-balance solve would exceed [`MAX_HB_BLOCK_WORK`]: with J the
/// highest stiffness order and N the highest STE order, the banded solve costs
/// (8 (J + N) + 1) J² block operations per speed. The error names the key that sets J (or
/// the STE key when the STE order tips it over).
fn check_hb_work(
    shape: &MeshStiffness,
    shape_key: &str,
    ste: &[Harmonic],
    ste_key: &str,
) -> Result<(), ModelError> {
    let (j, j_key) = stiffness_order(shape, shape_key);
    let (n, n_key) = ste
        .iter()
        .enumerate()
        .map(|(i, h)| (h.order, format!("{ste_key}[{i}].order")))
        .max_by_key(|(o, _)| *o)
        .unwrap_or((0, ste_key.to_string()));
    let (jf, nf) = (f64::from(j), f64::from(n));
    // W = (8 (J + N) + 1) J²
    let work = (8.0 * (jf + nf) + 1.0) * jf * jf;
    if work <= MAX_HB_BLOCK_WORK {
        return Ok(());
    }
    let without_ste = (8.0 * jf + 1.0) * jf * jf;
    let (key, value) = if without_ste <= MAX_HB_BLOCK_WORK {
        (n_key, nf)
    } else {
        (j_key, jf)
    };
    Err(ModelError::range(
        key,
        value,
        format!(
            "such that the drive's harmonic-balance solve stays within its work bound: (8 (J + N) + 1) J² ≤ {} block operations per speed, J the highest stiffness order, N the highest STE order (here J = {j}, N = {n}: {}); with first-order STE J ≤ 80",
            crate::fmt_value(MAX_HB_BLOCK_WORK),
            crate::fmt_value(work)
        ),
    ))
}

/// Check a mesh phase γ ∈ [0, 1); `field` names the key or flag.
pub fn check_phase(field: &str, g: f64) -> Result<f64, ModelError> {
    if g.is_finite() && (0.0..1.0).contains(&g) {
        Ok(g)
    } else {
        Err(ModelError::range(
            field,
            g,
            "in [0, 1) (a fraction of a mesh cycle)",
        ))
    }
}

/// A natural mode of the drive at mean stiffness (undamped, in the static contact state).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Mode {
    /// Label: "bull gear", "pinions opposed: meshes alike (symmetric)", "pinions together:
    /// meshes opposed (antisymmetric)", "pinion A", "pinion B" or "mode i".
    pub label: String,
    /// Natural frequency (Hz).
    pub frequency_hz: f64,
    /// Natural frequency, non-dimensional ω_i / ω_n.
    pub omega: f64,
    /// Mode shape (φ_A, φ_B, φ_G), mass-normalised (qᵀ M q = 1 kg m²·rad²), sign fixed so
    /// that the largest |component| is positive.
    pub shape: V3,
    /// Mesh deflections (u_A, u_B) = g_c·q of the mass-normalised shape (m).
    pub mesh_deflection: [f64; 2],
    /// Fractions of the modal strain energy in mesh A, mesh B and the two worm stages.
    pub energy_share: [f64; 4],
}

/// Conversion between pinion speed and the non-dimensional Ω of the drive.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DriveScales {
    /// Reference natural frequency ω_n = sqrt(k_m,A / m_e,A) (rad/s).
    pub omega_n: f64,
    /// Pinion teeth.
    pub pinion_teeth: u32,
}

impl DriveScales {
    /// Ω for a pinion speed (rpm).
    pub fn omega_from_rpm(&self, rpm: f64) -> f64 {
        self.pinion_teeth as f64 * rpm * 2.0 * PI / 60.0 / self.omega_n
    }
    /// Pinion speed (rpm) for Ω.
    pub fn rpm_from_omega(&self, omega: f64) -> f64 {
        omega * self.omega_n * 60.0 / (2.0 * PI * self.pinion_teeth as f64)
    }
    /// Pinion speed (rpm) at which the mesh frequency is `f_e` Hz.
    pub fn rpm_from_mesh_hz(&self, f_e: f64) -> f64 {
        60.0 * f_e / self.pinion_teeth as f64
    }
}

impl DriveModel {
    /// The drive with mesh B removed (single-pinion reduction; tests and comparisons).
    pub fn without_mesh_b(&self) -> DriveModel {
        let mut d = self.clone();
        d.meshes[1] = None;
        d
    }

    /// Equivalent mass of mesh c alone, m_e = I_c I_G / (I_c R_G² + I_G r_p²) (kg).
    pub fn equivalent_mass(&self, c: usize) -> f64 {
        let (i, ig) = (self.inertia[c], self.inertia[2]);
        i * ig / (i * self.r_g * self.r_g + ig * self.r_p * self.r_p)
    }

    /// Speed scales: ω_n of mesh A alone (or of the worm stage when mesh A is absent).
    pub fn scales(&self) -> DriveScales {
        let omega_n = match &self.meshes[0] {
            Some(m) => (m.stiffness_mean / self.equivalent_mass(0)).sqrt(),
            None => (self.worm_stiffness / self.inertia[0]).sqrt(),
        };
        DriveScales {
            omega_n,
            pinion_teeth: self.pinion_teeth,
        }
    }

    /// Fastest free-vibration rate of the drive (rad/s) with every present mesh closed: the
    /// largest undamped natural frequency with each mesh at the upper bound of its stiffness,
    /// ω_fast = sqrt(λ_max(M^{−1/2} K_max M^{−1/2})). Damping is left out, as in the single
    /// mesh's bound on Ω: the damping ratios are at most [`crate::MAX_ZETA`], so the damped
    /// rates stay within a fixed factor of it (and a heavily damped drive is not refused).
    pub fn fastest_rate(&self) -> f64 {
        let mut k = [[0.0; 3]; 3];
        k[0][0] = self.worm_stiffness;
        k[1][1] = self.worm_stiffness;
        for (c, m) in self.meshes.iter().enumerate() {
            if let Some(m) = m {
                add(
                    &mut k,
                    &self.gg(c, m.stiffness_mean * m.shape.bounds().1.max(0.0)),
                );
            }
        }
        let sq = self.inertia.map(f64::sqrt);
        let mut kh = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                kh[i][j] = k[i][j] / (sq[i] * sq[j]);
            }
        }
        jacobi3(&kh).0.iter().copied().fold(0.0, f64::max).sqrt()
    }

    /// Lowest pinion speed (rpm) the drive's solvers accept: one mesh period holds at most
    /// [`MAX_FAST_CYCLES_PER_MESH_PERIOD`] periods of the fastest free vibration,
    /// ω_e = Z_p 2π rpm / 60 ≥ ω_fast / MAX, i.e. rpm ≥ 60 ω_fast / (2π Z_p MAX).
    pub fn lowest_rpm(&self) -> f64 {
        60.0 * self.fastest_rate()
            / (2.0 * PI * self.pinion_teeth as f64 * MAX_FAST_CYCLES_PER_MESH_PERIOD)
    }

    /// Refuse a pinion speed `rpm` that is not finite, ≤ 0, above [`MAX_RPM`] or below
    /// [`DriveModel::lowest_rpm`] (the work bound of every drive solve). `field` names the
    /// key or flag that gave it and `given` its value as written (rpm, or Ω for `--omega`).
    pub fn check_speed(&self, field: &str, given: f64, rpm: f64) -> Result<f64, ModelError> {
        let lowest = self.lowest_rpm();
        if rpm.is_finite() && rpm >= lowest && rpm <= MAX_RPM {
            return Ok(rpm);
        }
        let fast_hz = self.fastest_rate() / (2.0 * PI);
        let mut allowed = format!(
            "a pinion speed of at least {} rpm, the lowest speed strutt analyses for this drive (one mesh period may hold at most {} periods of its fastest free vibration, {} Hz",
            crate::view::sig4(lowest),
            MAX_FAST_CYCLES_PER_MESH_PERIOD,
            crate::view::sig4(fast_hz)
        );
        if rpm.is_finite() && rpm > 0.0 && rpm < lowest {
            // cycles = f_fast / f_e, f_e = Z_p rpm / 60
            let cycles = fast_hz * 60.0 / (self.pinion_teeth as f64 * rpm);
            allowed += &format!(
                "; at {} rpm it would hold {}",
                crate::fmt_value(rpm),
                crate::view::sig4(cycles)
            );
        }
        allowed += &format!("), and at most {} rpm", crate::fmt_value(MAX_RPM));
        Err(ModelError::range(field, given, allowed))
    }

    /// Mass matrix M = diag(I_A, I_B, I_G).
    pub fn mass(&self) -> V3 {
        self.inertia
    }

    fn gg(&self, c: usize, s: f64) -> M3 {
        let g = mesh_vectors(self.r_p, self.r_g)[c];
        let mut m = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                m[i][j] = s * g[i] * g[j];
            }
        }
        m
    }

    /// Damping matrix C = diag(c_w, c_w, 0) + Σ_c c_m g_c g_cᵀ over the engaged meshes.
    pub fn damping(&self, engaged: [bool; 2]) -> M3 {
        let mut c = [[0.0; 3]; 3];
        c[0][0] = self.worm_damping[0];
        c[1][1] = self.worm_damping[1];
        for (k, m) in self.meshes.iter().enumerate() {
            if let (Some(m), true) = (m, engaged[k]) {
                add(&mut c, &self.gg(k, m.damping));
            }
        }
        c
    }

    /// Stiffness matrix K(t) at time t (s) and pinion speed `rpm` over the engaged meshes;
    /// `t = None` gives the mean stiffness K̄.
    pub fn stiffness(&self, engaged: [bool; 2], rpm: f64, t: Option<f64>) -> M3 {
        let mut k = [[0.0; 3]; 3];
        k[0][0] = self.worm_stiffness;
        k[1][1] = self.worm_stiffness;
        let we = self.pinion_teeth as f64 * rpm * 2.0 * PI / 60.0;
        for (c, m) in self.meshes.iter().enumerate() {
            if let (Some(m), true) = (m, engaged[c]) {
                let shape = match t {
                    Some(t) => m.shape.eval(we * t - 2.0 * PI * self.phase_of(c)),
                    None => 1.0,
                };
                add(&mut k, &self.gg(c, m.stiffness_mean * shape));
            }
        }
        k
    }

    /// Mesh phase of mesh c: 0 for A, γ for B.
    pub fn phase_of(&self, c: usize) -> f64 {
        if c == 0 { 0.0 } else { self.mesh_phase }
    }

    /// STE e_c(t) and its derivative (m, m/s) at pinion speed `rpm`.
    pub fn ste(&self, c: usize, rpm: f64, t: f64) -> (f64, f64) {
        let Some(m) = &self.meshes[c] else {
            return (0.0, 0.0);
        };
        let we = self.pinion_teeth as f64 * rpm * 2.0 * PI / 60.0;
        let th = we * t - 2.0 * PI * self.phase_of(c);
        let mut e = (0.0, 0.0);
        for h in &m.ste {
            let n = h.order as f64;
            let (s, co) = (n * th + h.phase).sin_cos();
            e.0 += h.amplitude * s;
            e.1 += h.amplitude * n * we * co;
        }
        e
    }

    /// Generalised force Q(t) = (k_w δ_A, −k_w δ_B, −T_L) + Σ_c g_c (k_c(t) e_c + c_m e_c')
    /// with the statics' pre-twists, over the engaged meshes (issue 12 builds on this).
    pub fn forcing(&self, statics: &Statics, rpm: f64, t: f64) -> V3 {
        let kw = self.worm_stiffness;
        let mut q = [
            kw * statics.delta[0],
            -kw * statics.delta[1],
            -self.load_torque,
        ];
        let g = mesh_vectors(self.r_p, self.r_g);
        let we = self.pinion_teeth as f64 * rpm * 2.0 * PI / 60.0;
        for (c, m) in self.meshes.iter().enumerate() {
            if let (Some(m), true) = (m, statics.state[c].engaged()) {
                let (e, de) = self.ste(c, rpm, t);
                let k = m.stiffness_mean * m.shape.eval(we * t - 2.0 * PI * self.phase_of(c));
                let mut f = k * e + m.damping * de;
                if statics.state[c] == ContactState::BackFlank {
                    f -= k * m.backlash;
                }
                for i in 0..3 {
                    q[i] += g[c][i] * f;
                }
            }
        }
        q
    }

    /// Mesh forces (F_A, F_B) (N) for state (q, q') at time t, with the contact states of
    /// `statics` (linear in contact; one-sided contact f_c is added by issue 12's solvers).
    pub fn mesh_forces(&self, statics: &Statics, rpm: f64, t: f64, q: &V3, qd: &V3) -> [f64; 2] {
        let g = mesh_vectors(self.r_p, self.r_g);
        let we = self.pinion_teeth as f64 * rpm * 2.0 * PI / 60.0;
        let mut out = [0.0; 2];
        for (c, m) in self.meshes.iter().enumerate() {
            if let (Some(m), true) = (m, statics.state[c].engaged()) {
                let (e, de) = self.ste(c, rpm, t);
                let u = dot(&g[c], q) - e;
                let ud = dot(&g[c], qd) - de;
                let k = m.stiffness_mean * m.shape.eval(we * t - 2.0 * PI * self.phase_of(c));
                let f = if statics.state[c] == ContactState::BackFlank {
                    u + m.backlash
                } else {
                    u
                };
                out[c] = k * f + m.damping * ud;
            }
        }
        out
    }

    /// Statics at mean stiffness. The pre-twists δ_c = F_pre (1/k_m,c + r_p²/k_w) / r_p give
    /// F_A = F_B = F_pre = T_pre / r_p with no load (φ_G = 0); the load is then applied with
    /// the contact state of each mesh (contact / open inside the backlash / back flank)
    /// chosen so that the solution is consistent (all 9 combinations are tried in a fixed
    /// order, the first consistent one is returned).
    pub fn statics(&self) -> Result<Statics, ModelError> {
        let fpre = self.preload_torque / self.r_p;
        let kw = self.worm_stiffness;
        let mut delta = [0.0; 2];
        for (c, m) in self.meshes.iter().enumerate() {
            if let Some(m) = m {
                delta[c] = fpre * (1.0 / m.stiffness_mean + self.r_p * self.r_p / kw) / self.r_p;
            }
        }
        let g = mesh_vectors(self.r_p, self.r_g);
        let states = [
            ContactState::Contact,
            ContactState::Open,
            ContactState::BackFlank,
        ];
        let solve_with = |st: [ContactState; 2], tl: f64| -> Option<(V3, [f64; 2], [f64; 2])> {
            let engaged = [
                st[0].engaged() && self.meshes[0].is_some(),
                st[1].engaged() && self.meshes[1].is_some(),
            ];
            let k = self.stiffness(engaged, 0.0, None);
            let mut rhs = [kw * delta[0], -kw * delta[1], -tl];
            for c in 0..2 {
                if let (Some(m), ContactState::BackFlank) = (&self.meshes[c], st[c]) {
                    for i in 0..3 {
                        rhs[i] -= g[c][i] * m.stiffness_mean * m.backlash;
                    }
                }
            }
            let q = solve3(&k, &rhs)?;
            let mut u = [0.0; 2];
            let mut f = [0.0; 2];
            for c in 0..2 {
                if let Some(m) = &self.meshes[c] {
                    u[c] = dot(&g[c], &q);
                    f[c] = match st[c] {
                        ContactState::Contact => m.stiffness_mean * u[c],
                        ContactState::Open => 0.0,
                        ContactState::BackFlank => m.stiffness_mean * (u[c] + m.backlash),
                    };
                }
            }
            Some((q, u, f))
        };
        // Deflection scale of mesh c: the static deflection of the pre-load plus the load
        // share, (F_pre + |T_L| / R_G) / k_m; deflections within STATICS_CONTACT_TOL of it
        // are zero up to rounding (exactly at the release load T_L = 2 R_G F_pre).
        let u_tol = |m: &Mesh| {
            STATICS_CONTACT_TOL * (fpre.abs() + self.load_torque.abs() / self.r_g)
                / m.stiffness_mean
        };
        let consistent = |st: [ContactState; 2], u: &[f64; 2]| {
            (0..2).all(|c| match &self.meshes[c] {
                None => st[c] == ContactState::Open,
                Some(m) => match st[c] {
                    ContactState::Contact => u[c] >= -u_tol(m),
                    ContactState::Open => u[c] < 0.0 && u[c] > -m.backlash,
                    ContactState::BackFlank => u[c] <= -m.backlash,
                },
            })
        };
        // Load at which F_B reaches zero with both in contact (linear in T_L).
        let load_at_b_release = match (
            solve_with([ContactState::Contact; 2], 0.0),
            solve_with([ContactState::Contact; 2], 1.0),
        ) {
            (Some((_, _, f0)), Some((_, _, f1))) if f0[1] != f1[1] => f0[1] / (f0[1] - f1[1]),
            _ => f64::INFINITY,
        };
        for sa in states {
            for sb in states {
                let st = [sa, sb];
                if let Some((q, u, f)) = solve_with(st, self.load_torque)
                    && consistent(st, &u)
                {
                    return Ok(Statics {
                        delta,
                        q,
                        deflection: u,
                        force: f,
                        state: st,
                        preload_force: fpre,
                        load_at_b_release,
                    });
                }
            }
        }
        if solve_with([ContactState::Contact; 2], self.load_torque).is_none() {
            // Not even the closed drive has a static solution: its stiffness matrix is
            // singular in double precision (the worm springs are all that holds the chains
            // against rotating as a rigid body, and they are too soft for the meshes).
            let kr2 = self
                .meshes
                .iter()
                .flatten()
                .map(|m| m.stiffness_mean * self.r_p * self.r_p)
                .fold(0.0, f64::max);
            return Err(ModelError::range(
                "drive.worm_stiffness",
                kw,
                format!(
                    "such that the statics' stiffness matrix is not singular: at least {} of the mesh stiffness × r_p² = {} N m/rad",
                    crate::fmt_value(STATICS_SINGULAR_DET),
                    crate::view::sig4(kr2)
                ),
            ));
        }
        Err(ModelError::range(
            "drive.load_torque",
            self.load_torque,
            "a load the drive can hold at rest (no static equilibrium: both meshes open)",
        ))
    }

    /// Natural modes at mean stiffness over the engaged meshes, ascending frequency.
    pub fn modes(&self, engaged: [bool; 2]) -> Vec<Mode> {
        let s = self.scales();
        let kbar = self.stiffness(engaged, 0.0, None);
        let sq = self.inertia.map(f64::sqrt);
        let mut kh = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                kh[i][j] = kbar[i][j] / (sq[i] * sq[j]);
            }
        }
        let (vals, vecs) = jacobi3(&kh);
        let mut idx: Vec<usize> = (0..3).collect();
        idx.sort_by(|&a, &b| vals[a].total_cmp(&vals[b]));
        let g = mesh_vectors(self.r_p, self.r_g);
        idx.iter()
            .enumerate()
            .map(|(rank, &k)| {
                let lam = vals[k].max(0.0);
                let mut shape = [0.0; 3];
                for i in 0..3 {
                    shape[i] = vecs[i][k] / sq[i];
                }
                let big = shape
                    .iter()
                    .copied()
                    .max_by(|a, b| a.abs().total_cmp(&b.abs()))
                    .unwrap_or(1.0);
                if big < 0.0 {
                    shape = shape.map(|v| -v);
                }
                let u = [dot(&g[0], &shape), dot(&g[1], &shape)];
                let mut e = [0.0; 4];
                for c in 0..2 {
                    if let (Some(m), true) = (&self.meshes[c], engaged[c]) {
                        e[c] = m.stiffness_mean * u[c] * u[c];
                    }
                }
                e[2] = self.worm_stiffness * shape[0] * shape[0];
                e[3] = self.worm_stiffness * shape[1] * shape[1];
                let tot: f64 = e.iter().sum();
                if tot > 0.0 {
                    e = e.map(|v| v / tot);
                }
                let label = mode_label(&self.inertia, &shape, &u, rank);
                Mode {
                    label,
                    frequency_hz: lam.sqrt() / (2.0 * PI),
                    omega: lam.sqrt() / s.omega_n,
                    shape,
                    mesh_deflection: u,
                    energy_share: e,
                }
            })
            .collect()
    }

    /// The non-dimensional linear periodic system at Ω with the engaged meshes.
    pub fn system(&self, omega: f64, engaged: [bool; 2]) -> DriveSystem {
        let s = self.scales();
        let wn = s.omega_n;
        let sq = self.inertia.map(f64::sqrt);
        let mut kw = [[0.0; 3]; 3];
        kw[0][0] = self.worm_stiffness / (self.inertia[0] * wn * wn);
        kw[1][1] = self.worm_stiffness / (self.inertia[1] * wn * wn);
        let cfull = self.damping(engaged);
        let mut c = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                c[i][j] = cfull[i][j] / (sq[i] * sq[j] * wn);
            }
        }
        let g = mesh_vectors(self.r_p, self.r_g);
        let mut meshes = Vec::new();
        for (k, m) in self.meshes.iter().enumerate() {
            if let (Some(m), true) = (m, engaged[k]) {
                let a = m.stiffness_mean.sqrt() / wn;
                meshes.push(SysMesh {
                    index: k,
                    w: [
                        a * g[k][0] / sq[0],
                        a * g[k][1] / sq[1],
                        a * g[k][2] / sq[2],
                    ],
                    shape: m.shape.clone(),
                    phase: self.phase_of(k),
                });
            }
        }
        DriveSystem {
            omega,
            k_worm: kw,
            c,
            meshes,
        }
    }

    /// Resonance speeds (pinion rpm) implied by the modes: forced j f_e = f_i (j ≤ `orders`),
    /// primary parametric f_e = 2 f_i / n, sum combinations f_e = (f_i + f_j) / n (n ≤ `orders`).
    pub fn resonances(&self, modes: &[Mode], orders: u32) -> Vec<Resonance> {
        let s = self.scales();
        let mut out = Vec::new();
        for (i, m) in modes.iter().enumerate() {
            for j in 1..=orders {
                out.push(Resonance {
                    kind: ResonanceKind::Forced,
                    modes: vec![i],
                    order: j,
                    mesh_hz: m.frequency_hz / j as f64,
                    rpm: s.rpm_from_mesh_hz(m.frequency_hz / j as f64),
                });
            }
        }
        for (i, m) in modes.iter().enumerate() {
            for n in 1..=orders {
                let f = 2.0 * m.frequency_hz / n as f64;
                out.push(Resonance {
                    kind: ResonanceKind::Primary,
                    modes: vec![i],
                    order: n,
                    mesh_hz: f,
                    rpm: s.rpm_from_mesh_hz(f),
                });
            }
        }
        for i in 0..modes.len() {
            for j in i + 1..modes.len() {
                for n in 1..=orders {
                    let f = (modes[i].frequency_hz + modes[j].frequency_hz) / n as f64;
                    out.push(Resonance {
                        kind: ResonanceKind::Sum,
                        modes: vec![i, j],
                        order: n,
                        mesh_hz: f,
                        rpm: s.rpm_from_mesh_hz(f),
                    });
                }
            }
        }
        out
    }
}

/// Kind of resonance speed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ResonanceKind {
    /// Forced (STE) resonance: j f_e = f_i.
    Forced,
    /// Primary parametric resonance: f_e = 2 f_i / n.
    Primary,
    /// Sum-combination parametric resonance: f_e = (f_i + f_j) / n.
    Sum,
}

/// A resonance speed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Resonance {
    /// Kind.
    pub kind: ResonanceKind,
    /// Mode indices (ascending frequency order) involved.
    pub modes: Vec<usize>,
    /// Order j or n.
    pub order: u32,
    /// Mesh frequency (Hz).
    pub mesh_hz: f64,
    /// Pinion speed (rpm).
    pub rpm: f64,
}

/// Label a mass-normalised mode from its kinetic-energy split and mesh deflections:
/// "bull gear" when the bull gear carries most of the kinetic energy; otherwise by the
/// symmetry of the two mesh deflections (φ_A = −φ_B loads both meshes alike: symmetric).
fn mode_label(inertia: &V3, shape: &V3, u: &[f64; 2], rank: usize) -> String {
    let ke: Vec<f64> = (0..3).map(|i| inertia[i] * shape[i] * shape[i]).collect();
    let tot: f64 = ke.iter().sum();
    if tot > 0.0 && ke[2] > 0.5 * tot {
        return "bull gear".into();
    }
    let (a, b) = (u[0].abs(), u[1].abs());
    if a.max(b) > 0.0 && (a - b).abs() < 0.2 * a.max(b) {
        if u[0] * u[1] > 0.0 {
            "pinions opposed: meshes alike (symmetric)".into()
        } else {
            "pinions together: meshes opposed (antisymmetric)".into()
        }
    } else if a > b {
        "pinion A".into()
    } else if b > a {
        "pinion B".into()
    } else {
        format!("mode {}", rank + 1)
    }
}

/// One engaged mesh of the non-dimensional system.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SysMesh {
    /// Mesh index (0 = A, 1 = B).
    pub index: usize,
    /// w_c = sqrt(k_m,c) M^{−1/2} g_c / ω_n: K̂ contribution k̂_c(θ) w_c w_cᵀ.
    pub w: V3,
    /// Stiffness shape (mean 1).
    pub shape: MeshStiffness,
    /// Phase lag γ_c (mesh cycles): θ_c = Ωτ − 2πγ_c.
    pub phase: f64,
}

/// The homogeneous non-dimensional drive x'' + Ĉ x' + K̂(τ) x = 0 (x = M^{1/2} q, τ = ω_n t).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DriveSystem {
    /// Ω = ω_e / ω_n.
    pub omega: f64,
    /// K̂_w: worm stages.
    pub k_worm: M3,
    /// Ĉ (symmetric).
    pub c: M3,
    /// Engaged meshes.
    pub meshes: Vec<SysMesh>,
}

impl DriveSystem {
    /// Period T = 2π/Ω.
    pub fn period(&self) -> f64 {
        2.0 * PI / self.omega
    }
    /// tr Ĉ (Liouville: det Φ(T) = exp(−T tr Ĉ)).
    pub fn trace_c(&self) -> f64 {
        self.c[0][0] + self.c[1][1] + self.c[2][2]
    }
    /// K̂(τ).
    pub fn stiffness_at(&self, tau: f64) -> M3 {
        let mut k = self.k_worm;
        for m in &self.meshes {
            let s = m.shape.eval(self.omega * tau - 2.0 * PI * m.phase);
            for i in 0..3 {
                for j in 0..3 {
                    k[i][j] += s * m.w[i] * m.w[j];
                }
            }
        }
        k
    }
    /// The same system with mesh B's phase set to γ.
    pub fn with_phase(&self, gamma: f64) -> DriveSystem {
        let mut s = self.clone();
        for m in &mut s.meshes {
            if m.index == 1 {
                m.phase = gamma;
            }
        }
        s
    }
}

/// A drive case: the case file with its validated `[drive]`.
#[derive(Debug, Clone, PartialEq)]
pub struct DriveCase {
    /// Case name.
    pub name: String,
    /// Description.
    pub description: String,
    /// Validated model.
    pub model: DriveModel,
    /// Statics and contact state at rest.
    pub statics: Statics,
    /// The file as written.
    pub file: CaseFile,
}

impl DriveCase {
    /// Read a case file; `Ok(None)` when it has no `[drive]` table.
    pub fn load(path: &Path) -> Result<Option<DriveCase>, ModelError> {
        let text = read_capped(path)?;
        let is_json = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("json"));
        let file = if is_json {
            CaseFile::from_json(&text)
        } else {
            CaseFile::from_toml(&text)
        }
        .map_err(|message| ModelError::Parse {
            path: path.display().to_string(),
            message: crate::case::excerpt(&message),
        })?;
        if file.drive.is_none() {
            return Ok(None);
        }
        // The default name is the file stem made one safe path component.
        let stem = path
            .file_stem()
            .map(|s| crate::case::safe_name(&s.to_string_lossy()))
            .unwrap_or_else(|| "case".into());
        DriveCase::from_file(file, &stem).map(Some)
    }

    /// Validate a parsed file with a `[drive]` table.
    pub fn from_file(file: CaseFile, default_name: &str) -> Result<DriveCase, ModelError> {
        let data = file.drive.as_ref().ok_or_else(|| ModelError::Missing {
            field: "drive".into(),
            hint: "this command needs a [drive] table".into(),
        })?;
        if file.gear.is_some() || file.model.is_some() {
            return Err(ModelError::Conflict {
                field: "model".into(),
                first: "[drive]".into(),
                second: "[gear] / [model]".into(),
            });
        }
        // The name becomes a directory under the output root: one safe path component,
        // as for every case form.
        if let Some(name) = &file.name {
            crate::case::check_name(name)?;
        }
        let model = data.build()?;
        let statics = model.statics()?;
        if let Some(m) = &file.margin {
            m.validate()?;
        }
        for (key, rpm) in case_speeds(&file) {
            model.check_speed(&key, rpm, rpm)?;
        }
        Ok(DriveCase {
            name: file
                .name
                .clone()
                .unwrap_or_else(|| default_name.to_string()),
            description: file.description.clone().unwrap_or_default(),
            model,
            statics,
            file,
        })
    }

    /// Engaged meshes (stiffness-carrying) in the static contact state.
    pub fn engaged(&self) -> [bool; 2] {
        [
            self.model.meshes[0].is_some() && self.statics.state[0].engaged(),
            self.model.meshes[1].is_some() && self.statics.state[1].engaged(),
        ]
    }

    /// The drive's natural frequencies (Hz) with labels, ascending: for a Campbell diagram.
    pub fn natural_frequencies(&self) -> Vec<(String, f64)> {
        self.model
            .modes(self.engaged())
            .into_iter()
            .map(|m| (m.label, m.frequency_hz))
            .collect()
    }
}

/// Read a case file of at most [`crate::case::MAX_CASE_BYTES`] as UTF-8: the single-mesh
/// loader's cap (a device such as /dev/zero is refused before it is parsed).
fn read_capped(path: &Path) -> Result<String, ModelError> {
    use std::io::Read;
    let cap = crate::case::MAX_CASE_BYTES;
    let io = |message: String| ModelError::Io {
        path: path.display().to_string(),
        message,
    };
    let f = std::fs::File::open(path).map_err(|e| io(e.to_string()))?;
    let mut bytes = Vec::new();
    f.take(cap + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| io(e.to_string()))?;
    if bytes.len() as u64 > cap {
        return Err(io(format!(
            "larger than the case-file cap of {cap} bytes (1 MiB)"
        )));
    }
    String::from_utf8(bytes).map_err(|e| io(format!("not UTF-8 text ({e})")))
}

/// Every pinion speed (rpm) a drive case file states, with its key: the operating speed and
/// the ends of its speed ranges (each is checked against the drive's work bound at load).
fn case_speeds(file: &CaseFile) -> Vec<(String, f64)> {
    let mut v = Vec::new();
    if let Some(r) = file.drive.as_ref().and_then(|d| d.pinion_speed_rpm) {
        v.push(("drive.pinion_speed_rpm".to_string(), r));
    }
    if let Some([a, b]) = file.margin.as_ref().and_then(|m| m.rpm_range) {
        v.push(("margin.rpm_range[0]".into(), a));
        v.push(("margin.rpm_range[1]".into(), b));
    }
    if let Some(r) = file.reverse.as_ref().and_then(|r| r.speed_rpm) {
        v.push(("reverse.speed_rpm".into(), r));
    }
    if let Some(f) = &file.frc {
        if let Some(r) = f.rpm_min {
            v.push(("frc.rpm_min".into(), r));
        }
        if let Some(r) = f.rpm_max {
            v.push(("frc.rpm_max".into(), r));
        }
    }
    for (key, axis) in [
        ("map.rpm", file.map.as_ref().and_then(|m| m.rpm)),
        ("sweep.rpm", file.sweep.as_ref().and_then(|s| s.rpm)),
    ] {
        if let Some(a) = axis {
            v.push((format!("{key}.min"), a.min));
            v.push((format!("{key}.max"), a.max));
        }
    }
    v
}

fn add(a: &mut M3, b: &M3) {
    for i in 0..3 {
        for j in 0..3 {
            a[i][j] += b[i][j];
        }
    }
}

/// Dot product.
#[inline]
pub fn dot(a: &V3, b: &V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Solve the symmetric 3×3 system by Cramer's rule on its equilibrated form
/// (D A D) y = D b, x = D y with D = diag(1/sqrt|a_ii|), so that the singularity test
/// det(D A D) ≤ [`STATICS_SINGULAR_DET`] does not depend on the units or on the spread of
/// the entries (a module of 1 m or a worm spring 1e6 times softer than the mesh); `None`
/// if singular.
fn solve3(a: &M3, b: &V3) -> Option<V3> {
    let det = |m: &M3| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let mut dg = [0.0; 3];
    for i in 0..3 {
        let d = a[i][i].abs();
        if !(d.is_finite() && d > 0.0) {
            return None;
        }
        dg[i] = 1.0 / d.sqrt();
    }
    let mut e = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            e[i][j] = dg[i] * a[i][j] * dg[j];
        }
    }
    let d = det(&e);
    if d.is_nan() || d.abs() <= STATICS_SINGULAR_DET {
        return None;
    }
    let mut x = [0.0; 3];
    for (k, xk) in x.iter_mut().enumerate() {
        let mut m = e;
        for i in 0..3 {
            m[i][k] = dg[i] * b[i];
        }
        *xk = dg[k] * det(&m) / d;
    }
    Some(x)
}

/// Cyclic Jacobi eigen-decomposition of a symmetric 3×3 matrix: (eigenvalues, eigenvectors
/// as columns). Converges quadratically; stopped when the off-diagonal norm is below
/// 1e-15 of the matrix norm.
pub fn jacobi3(a: &M3) -> (V3, M3) {
    let mut a = *a;
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let norm: f64 = a.iter().flatten().map(|x| x * x).sum::<f64>().sqrt();
    for _sweep in 0..50 {
        let off = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
        if off.sqrt() <= 1e-16 * norm {
            break;
        }
        for (p, q) in [(0usize, 1usize), (0, 2), (1, 2)] {
            if a[p][q] == 0.0 {
                continue;
            }
            let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
            let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
            let t = if theta == 0.0 { 1.0 } else { t };
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            for k in 0..3 {
                let (akp, akq) = (a[k][p], a[k][q]);
                a[k][p] = c * akp - s * akq;
                a[k][q] = s * akp + c * akq;
            }
            for k in 0..3 {
                let (apk, aqk) = (a[p][k], a[q][k]);
                a[p][k] = c * apk - s * aqk;
                a[q][k] = s * apk + c * aqk;
            }
            for row in &mut v {
                let (vp, vq) = (row[p], row[q]);
                row[p] = c * vp - s * vq;
                row[q] = s * vp + c * vq;
            }
        }
    }
    ([a[0][0], a[1][1], a[2][2]], v)
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) fn article() -> DriveData {
        DriveData {
            pinion_teeth: 24,
            gear_teeth: 192,
            module_mm: 6.0,
            pressure_angle_deg: 20.0,
            pinion_inertia: Some(3.255e-2),
            pinion_a_inertia: None,
            pinion_b_inertia: None,
            gear_inertia: 46.101,
            mesh_stiffness: Some(1e8),
            stiffness: Some(MeshStiffness::Cosine {
                kappa: 0.1,
                phase: 0.0,
            }),
            mesh_damping_ratio: Some(0.05),
            mesh_phase: Some(0.0),
            pinion_angle_deg: None,
            worm_stiffness: 5e5,
            worm_damping_ratio: 0.02,
            preload_torque: 50.0,
            load_torque: 0.0,
            ste: vec![],
            backlash: Some(2e-5),
            pinion_speed_rpm: Some(60.0),
            mesh_a: None,
            mesh_b: None,
        }
    }

    #[test]
    fn article_modes_match_design_notes() {
        // docs/theory.md §5: ≈128 Hz (bull gear) and a close pair ≈863 / 872 Hz. The published
        // figures have three significant digits: tolerance 0.5 %.
        let d = article().build().unwrap();
        let m = d.modes([true, true]);
        let f: Vec<f64> = m.iter().map(|m| m.frequency_hz).collect();
        assert!((f[0] / 128.0 - 1.0).abs() < 5e-3, "{f:?}");
        assert!((f[1] / 863.0 - 1.0).abs() < 5e-3, "{f:?}");
        assert!((f[2] / 872.0 - 1.0).abs() < 5e-3, "{f:?}");
        assert_eq!(m[0].label, "bull gear");
        assert!(m[1].label.contains("symmetric") && m[2].label.contains("antisymmetric"));
    }

    #[test]
    fn jacobi_reconstructs_matrix() {
        // A = V diag(λ) Vᵀ to 1e-14 relative (orthogonal rotations, rounding only).
        let a = [[4.0, 1.0, -2.0], [1.0, 3.0, 0.5], [-2.0, 0.5, 1.0]];
        let (l, v) = jacobi3(&a);
        for i in 0..3 {
            for j in 0..3 {
                let r: f64 = (0..3).map(|k| v[i][k] * l[k] * v[j][k]).sum();
                assert!((r - a[i][j]).abs() < 1e-14 * 5.0, "{r} {}", a[i][j]);
            }
        }
    }

    #[test]
    fn statics_symmetric_and_release_load() {
        // docs/theory.md §5: F_A = F_pre + T_L/(2R_G), F_B = F_pre − T_L/(2R_G); mesh B lets go
        // at T_L = 2 R_G F_pre. Exact linear algebra: tolerance 1e-9 relative.
        let mut data = article();
        data.load_torque = 400.0;
        let d = data.build().unwrap();
        let s = d.statics().unwrap();
        let fpre = 50.0 / d.r_p;
        assert!(s.both_in_contact());
        assert!((s.force[0] / (fpre + 400.0 / (2.0 * d.r_g)) - 1.0).abs() < 1e-9);
        assert!((s.force[1] / (fpre - 400.0 / (2.0 * d.r_g)) - 1.0).abs() < 1e-9);
        assert!((s.load_at_b_release / (2.0 * d.r_g * fpre) - 1.0).abs() < 1e-9);
        // F_A − F_B = T_L / R_G.
        assert!(((s.force[0] - s.force[1]) * d.r_g / 400.0 - 1.0).abs() < 1e-9);
        // Too much load: mesh B opens (a finding, not an error).
        data.load_torque = 1.5 * s.load_at_b_release;
        let s = data.build().unwrap().statics().unwrap();
        assert_eq!(s.state, [ContactState::Contact, ContactState::Open]);
        assert_eq!(s.force[1], 0.0);
        assert!(s.describe().contains("OPEN"));
    }

    #[test]
    fn exactly_the_release_load_is_held() {
        // T_L = 2 R_G F_pre = 16 T_pre here (R_G = 8 r_p): mesh B carries F_B = 0 up to
        // rounding and stays in contact (it was refused as "both meshes open"); mesh A
        // carries F_A = F_pre + T_L/(2 R_G) = 2 F_pre. Exact linear algebra: 1e-9 relative
        // (F_B against F_pre).
        // The documented release load as a user writes it, T_L = 16 T_pre (1600 N m for the
        // shipped case's 100 N m), and the computed 2 R_G F_pre, for several pre-loads.
        let mut tried = 0;
        for tp in [25.0, 50.0, 75.0, 100.0, 125.0, 300.0, 1234.5] {
            let mut data = article();
            data.preload_torque = tp;
            data.backlash = Some(5e-5);
            let r = data.build().unwrap();
            for tl in [16.0 * tp, 2.0 * r.r_g * tp / r.r_p] {
                tried += 1;
                data.load_torque = tl;
                let d = data.build().unwrap();
                let s = d.statics().unwrap();
                let fpre = tp / d.r_p;
                assert!(s.both_in_contact(), "{tp} {tl}: {:?}", s.state);
                assert!(s.force[1].abs() < 1e-9 * fpre, "{}", s.force[1]);
                assert!((s.force[0] / (2.0 * fpre) - 1.0).abs() < 1e-9);
            }
        }
        assert_eq!(tried, 14);
    }

    #[test]
    fn each_key_has_its_own_range() {
        // Extreme values are refused by the key the user wrote, before the statics (they
        // were all reported as `drive.load_torque` … both meshes open).
        type Edit = fn(&mut DriveData);
        let cases: [(Edit, &str); 14] = [
            (|d| d.pinion_teeth = 100_000_000, "drive.pinion_teeth"),
            (|d| d.gear_teeth = 0, "drive.gear_teeth"),
            (|d| d.module_mm = 1e6, "drive.module_mm"),
            (
                |d| d.pressure_angle_deg = 89.9999999,
                "drive.pressure_angle_deg",
            ),
            (|d| d.mesh_stiffness = Some(1e30), "drive.mesh_stiffness"),
            (|d| d.worm_stiffness = 1e-30, "drive.worm_stiffness"),
            (|d| d.gear_inertia = 1e-300, "drive.gear_inertia"),
            (|d| d.pinion_inertia = Some(1e300), "drive.pinion_inertia"),
            (
                |d| d.mesh_damping_ratio = Some(11.0),
                "drive.mesh_damping_ratio",
            ),
            (|d| d.worm_damping_ratio = 1e9, "drive.worm_damping_ratio"),
            (|d| d.backlash = Some(1e300), "drive.backlash"),
            (|d| d.load_torque = 1e300, "drive.load_torque"),
            (
                |d| d.pinion_speed_rpm = Some(1e12),
                "drive.pinion_speed_rpm",
            ),
            (
                |d| {
                    d.ste = vec![Harmonic {
                        order: 1,
                        amplitude: 1.0,
                        phase: 0.0,
                    }]
                },
                "drive.ste[0].amplitude",
            ),
        ];
        for (edit, key) in cases {
            let mut d = article();
            edit(&mut d);
            let e = d.build().unwrap_err().to_string();
            assert!(e.contains(&format!("`{key}`")), "{key}: {e}");
        }
        // The damping ratio 10 is inside the single mesh's range [0, 10] and accepted.
        let mut d = article();
        d.mesh_damping_ratio = Some(10.0);
        assert!(d.build().unwrap().statics().is_ok());
    }

    #[test]
    fn harmonic_balance_work_is_bounded_by_the_stiffness_order() {
        // (8 (J + N) + 1) J² ≤ 4.2e6: J = 80 passes with first-order STE, 81 and 1000 are
        // refused naming the harmonic's order key; a rectangular shape has no HB (J = 0).
        let fourier = |order: u32| MeshStiffness::Fourier {
            harmonics: vec![
                Harmonic {
                    order: 1,
                    amplitude: 0.05,
                    phase: 0.0,
                },
                Harmonic {
                    order,
                    amplitude: 0.01,
                    phase: 0.0,
                },
            ],
        };
        let ste = vec![Harmonic {
            order: 1,
            amplitude: 5e-6,
            phase: 0.0,
        }];
        let mut d = article();
        d.ste = ste.clone();
        d.stiffness = Some(fourier(80));
        assert!(d.build().is_ok());
        for order in [81, 1000] {
            d.stiffness = Some(fourier(order));
            let e = d.build().unwrap_err().to_string();
            assert!(e.contains("`drive.stiffness.harmonics[1].order`"), "{e}");
        }
        // A high STE order on a J = 64 shape tips it over: the STE key is named.
        d.stiffness = Some(fourier(64));
        d.ste = vec![Harmonic {
            order: 200,
            amplitude: 1e-6,
            phase: 0.0,
        }];
        let e = d.build().unwrap_err().to_string();
        assert!(e.contains("`drive.ste[0].order`"), "{e}");
        d.ste = ste;
        d.stiffness = Some(MeshStiffness::Rectangular {
            contact_ratio: 1.6,
            stiffness_ratio: 0.7,
            phase: 0.0,
        });
        assert!(d.build().is_ok());
    }

    #[test]
    fn the_speed_floor_is_the_single_mesh_bound_on_the_fastest_mode() {
        // Undamped, constant stiffness: the fastest rate is the highest natural frequency
        // (≈ 872 Hz, design notes), and the floor is where a mesh period holds 1000 of its
        // periods, rpm = 60 f / (Z_p · 1000) (closed form). Tolerance: rounding (1e-12).
        let mut data = article();
        data.stiffness = None;
        data.mesh_damping_ratio = Some(0.0);
        data.worm_damping_ratio = 0.0;
        let d = data.build().unwrap();
        let f = d.modes([true, true])[2].frequency_hz;
        assert!((d.fastest_rate() / (2.0 * PI * f) - 1.0).abs() < 1e-12);
        let lowest = d.lowest_rpm();
        assert!(
            (lowest / (60.0 * f / 24_000.0) - 1.0).abs() < 1e-12,
            "{lowest}"
        );
        assert!(
            d.check_speed("--rpm", lowest * 1.001, lowest * 1.001)
                .is_ok()
        );
        let e = d.check_speed("--rpm", 1e-9, 1e-9).unwrap_err().to_string();
        assert!(e.contains("`--rpm` = 1e-9") && e.contains("rpm"), "{e}");
        assert!(d.check_speed("--rpm", f64::NAN, f64::NAN).is_err());
        assert!(d.check_speed("--rpm", 2e6, 2e6).is_err());
        // The stiffness variation raises it (κ = 0.1: by sqrt(1.1) at most); damping does
        // not enter (ζ_m = 10 is accepted at the shipped speeds).
        let varied = article().build().unwrap();
        assert!(varied.lowest_rpm() > lowest && varied.lowest_rpm() <= lowest * 1.1f64.sqrt());
        let mut heavy = article();
        heavy.mesh_damping_ratio = Some(10.0);
        let heavy = heavy.build().unwrap();
        assert_eq!(heavy.lowest_rpm(), varied.lowest_rpm());
        assert!(heavy.check_speed("margin.rpm_range[0]", 5.0, 5.0).is_ok());
    }

    #[test]
    fn validation_names_keys() {
        let mut d = article();
        d.gear_inertia = 0.0;
        assert!(
            d.build()
                .unwrap_err()
                .to_string()
                .contains("drive.gear_inertia")
        );
        let mut d = article();
        d.mesh_phase = Some(1.0);
        assert!(
            d.build()
                .unwrap_err()
                .to_string()
                .contains("drive.mesh_phase")
        );
        let mut d = article();
        d.pinion_inertia = Some(f64::NAN);
        assert!(
            d.build()
                .unwrap_err()
                .to_string()
                .contains("drive.pinion_inertia")
        );
        let mut d = article();
        d.worm_stiffness = -1.0;
        assert!(
            d.build()
                .unwrap_err()
                .to_string()
                .contains("drive.worm_stiffness")
        );
        let mut d = article();
        d.mesh_b = Some(MeshOverride {
            mesh_stiffness: Some(0.0),
            ..Default::default()
        });
        assert!(
            d.build()
                .unwrap_err()
                .to_string()
                .contains("drive.mesh_b.mesh_stiffness")
        );
        let mut d = article();
        d.mesh_phase = None;
        d.pinion_angle_deg = Some(90.0 + 360.0 / 192.0 * 0.25);
        let m = d.build().unwrap();
        // 192 · 90° / 360° = 48 whole cycles, plus a quarter cycle.
        assert!((m.mesh_phase - 0.25).abs() < 1e-12);
    }

    #[test]
    fn forces_recover_statics() {
        // At the static state with no STE and mean stiffness (cosine phase chosen so that
        // k̂(θ) = 1 at t = 0 is not needed: use κ = 0), mesh_forces = statics.force and
        // K̄ q = Q̄ to 1e-9 relative.
        let mut data = article();
        data.stiffness = None;
        data.load_torque = 300.0;
        let d = data.build().unwrap();
        let s = d.statics().unwrap();
        let f = d.mesh_forces(&s, 60.0, 0.3, &s.q, &[0.0; 3]);
        for c in 0..2 {
            assert!((f[c] / s.force[c] - 1.0).abs() < 1e-9);
        }
        let k = d.stiffness([true, true], 60.0, Some(0.3));
        let q = d.forcing(&s, 60.0, 0.3);
        for i in 0..3 {
            let r: f64 = (0..3).map(|j| k[i][j] * s.q[j]).sum();
            assert!((r - q[i]).abs() <= 1e-9 * q.iter().map(|v| v.abs()).fold(0.0, f64::max));
        }
    }
}
