//! The `[train]` table of a case file as written: bodies, meshes, springs, torques and the
//! pre-load pattern of any lumped torsional gear train. SI units unless a key says otherwise;
//! every key is documented in `reports/cases/README.md`. Validation is in
//! [`super::GearTrain::build`]; every error names the key as written
//! (`train.mesh[1].stiffness.variation_pp`).

use crate::iso6336::Iso6336Input;
use crate::params::Harmonic;
use crate::physical::{StiffnessInput, TotalBacklash};
use serde::{Deserialize, Serialize};

/// `[train]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainInput {
    /// Body whose speed is the case's speed (default: the pinion of the first mesh).
    #[serde(default)]
    pub input: Option<String>,
    /// Operating speed of the input body (rpm).
    #[serde(default)]
    pub speed_rpm: Option<f64>,
    /// Bodies (at least one).
    #[serde(default, rename = "body")]
    pub bodies: Vec<BodyInput>,
    /// Meshes (at least one).
    #[serde(default, rename = "mesh")]
    pub meshes: Vec<MeshInput>,
    /// Torsional springs (shafts, couplings, worm stages, servo stiffness).
    #[serde(default, rename = "spring")]
    pub springs: Vec<SpringInput>,
    /// Constant external torques (load, drive torques).
    #[serde(default, rename = "torque")]
    pub torques: Vec<TorqueInput>,
    /// The pre-load: a pattern of torques scaled by one magnitude.
    #[serde(default)]
    pub preload: Option<PreloadInput>,
}

/// `[[train.body]]`: a rigid rotating body.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyInput {
    /// Name (unique; used by meshes, springs and torques).
    pub name: String,
    /// Polar moment of inertia (kg m²) about its own axis, everything that turns with it.
    pub inertia: f64,
}

/// Which flank of the gear carries the load in a mesh.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Flank {
    /// The pinion presses the gear's right flanks (s = +1): u = r_p φ_p − r_g φ_g − e.
    Right,
    /// The pinion presses the gear's left flanks (s = −1): u = r_g φ_g − r_p φ_p − e.
    Left,
}

impl Flank {
    /// The sign s of the mesh deflection.
    pub fn sign(self) -> f64 {
        match self {
            Flank::Right => 1.0,
            Flank::Left => -1.0,
        }
    }
}

/// `[[train.mesh]]`: one gear mesh (spur or helical pair, or a worm stage given by its
/// effective radii) between a pinion body and a gear body.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshInput {
    /// Name (unique).
    pub name: String,
    /// The body carrying the pinion (the member whose teeth set the mesh frequency
    /// f_m = Z_p × its rotation frequency).
    pub pinion: String,
    /// The body carrying the gear.
    pub gear: String,
    /// Pinion teeth Z_p (starts of a worm).
    pub pinion_teeth: u32,
    /// Gear teeth Z_g.
    pub gear_teeth: u32,
    /// Module (mm); with the pressure angle it gives the base radii r = m Z cos α / 2.
    #[serde(default)]
    pub module_mm: Option<f64>,
    /// Pressure angle (degrees), default 20.
    #[serde(default)]
    pub pressure_angle_deg: Option<f64>,
    /// Pinion base radius (mm), instead of the module (a worm: lead / 2π times cos α).
    #[serde(default)]
    pub pinion_base_radius_mm: Option<f64>,
    /// Gear base radius (mm), instead of the module.
    #[serde(default)]
    pub gear_base_radius_mm: Option<f64>,
    /// Which flank of the gear the pinion presses (default right).
    #[serde(default)]
    pub flank: Option<Flank>,
    /// Mean mesh stiffness k_m (N/m) (or `stiffness.k_max/k_min`, or `[…iso6336]`).
    #[serde(default)]
    pub mesh_stiffness: Option<f64>,
    /// Mean stiffness by ISO 6336-1 (face width, profile shift…), at this mesh's static load.
    #[serde(default)]
    pub iso6336: Option<Iso6336Input>,
    /// The tooth design (`[train.mesh.design]`): the `[mesh]` keys of `strutt mesh` except
    /// `teeth`, `module_mm`, `pressure_angle_deg` (this mesh's) and the load (this mesh's own
    /// static force). The slice model gives k_m, the shape and the equivalent STE at that
    /// load, by fixed point with the statics ([`super::design`]); instead of
    /// `mesh_stiffness`, `iso6336` and `stiffness`. Kept as written: strutt-mesh reads it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub design: Option<serde_json::Value>,
    /// Stiffness shape (the `[gear] stiffness` forms: cosine, Fourier, rectangular with
    /// `stiffness_ratio`, `variation_pp` or `k_max`/`k_min`); default constant.
    #[serde(default)]
    pub stiffness: Option<StiffnessInput>,
    /// Mesh damping ratio ζ_m: c_m = 2 ζ_m sqrt(k_m m_e) with m_e of this mesh alone.
    #[serde(default)]
    pub damping_ratio: Option<f64>,
    /// STE harmonics, amplitudes in metres, orders in multiples of this mesh's frequency.
    #[serde(default)]
    pub ste: Vec<Harmonic>,
    /// Backlash half-width b along the line of action (m), as `[gear] backlash`.
    #[serde(default)]
    pub backlash: Option<f64>,
    /// Total backlash with its direction (instead of `backlash`), as `[gear] backlash_total`.
    #[serde(default)]
    pub backlash_total: Option<TotalBacklash>,
    /// Mesh phase γ in [0, 1): this mesh's stiffness and STE lag their reference by γ
    /// mesh cycles.
    #[serde(default)]
    pub phase: Option<f64>,
    /// Angle (degrees) of this pinion's centre about the gear axis from the pinion of the
    /// first mesh on the same gear (instead of `phase`): γ = frac(Z_g · angle / 360°), plus
    /// `flank_offset` when the two press opposite flanks.
    #[serde(default)]
    pub placement_deg: Option<f64>,
    /// With `placement_deg` on a pinion that presses the opposite flank from the reference
    /// pinion: the phase between a right- and a left-flank contact of one gear tooth, in
    /// mesh cycles (the tooth-thickness part of γ).
    #[serde(default)]
    pub flank_offset: Option<f64>,
}

/// `[[train.spring]]`: a torsional spring between two bodies on one shaft, or between a
/// body and the kinematic motion imposed on it (`ground`: a worm stage seen at its wheel,
/// a servo's position stiffness).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpringInput {
    /// Name (unique).
    pub name: String,
    /// The two ends: `[body, body]` or `[body, "ground"]`.
    pub between: [String; 2],
    /// Torsional stiffness (N m/rad).
    pub stiffness: f64,
    /// Damping ratio: c = 2 ζ sqrt(k I_r), I_r the reduced inertia of the two ends (the
    /// body's inertia for a grounded spring).
    #[serde(default)]
    pub damping_ratio: Option<f64>,
    /// Damping coefficient (N m s/rad), instead of the ratio.
    #[serde(default)]
    pub damping: Option<f64>,
}

/// `[[train.torque]]`: a constant external torque on a body (N m, positive in the body's
/// positive sense: the sense in which the drive turns it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TorqueInput {
    /// Name (unique).
    pub name: String,
    /// The body it acts on.
    pub body: String,
    /// Torque (N m).
    pub torque: f64,
}

/// `[train.preload]`: the pre-load P and the pattern of torques it applies.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PreloadInput {
    /// Pre-load magnitude P (N m): with `reference`, the torque r_p F that the pre-load puts
    /// on that mesh's pinion with no external torque; without, the scale of the pattern.
    pub torque: f64,
    /// Torques per unit P: on bodies (`{ body, torque }`, motor torque bias) or as the
    /// pre-twist of springs (`{ spring, torque }`: the spring's ends get ±torque, the
    /// torque the pre-twist gives when the ends are held).
    pub pattern: Vec<PatternEntry>,
    /// The mesh whose no-load pinion torque the magnitude is (the pattern is scaled by the
    /// statics to make it so).
    #[serde(default)]
    pub reference: Option<String>,
}

/// One entry of a pre-load pattern.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PatternEntry {
    /// A body (motor torque bias).
    #[serde(default)]
    pub body: Option<String>,
    /// A spring (pre-twist).
    #[serde(default)]
    pub spring: Option<String>,
    /// Torque per unit P (N m per N m).
    pub torque: f64,
}
