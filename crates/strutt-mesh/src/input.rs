//! The `[mesh]` table of a case file: the gear pair as a designer specifies it, its load,
//! its flank modifications and the resolution of the slice model. Unknown keys are errors;
//! every check names its key (`mesh.…`) and the allowed range.

use serde::{Deserialize, Serialize};
use strutt_model::ModelError;
use strutt_model::error::check;

/// Fewest teeth accepted on either gear.
pub const MIN_TEETH: u32 = 6;
/// Most teeth accepted on either gear.
pub const MAX_TEETH: u32 = 10_000;
/// Accepted normal pressure angles (degrees): the range of ISO 6336-1's basic-rack factor.
pub const PRESSURE_ANGLE_RANGE_DEG: (f64, f64) = (10.0, 35.0);
/// Largest accepted helix angle (degrees).
pub const MAX_HELIX_DEG: f64 = 45.0;
/// Accepted profile-shift coefficients.
pub const PROFILE_SHIFT_RANGE: (f64, f64) = (-1.5, 2.5);
/// Mesh positions over one mesh cycle: accepted range (the default is 64).
pub const POSITIONS_RANGE: (usize, usize) = (8, 8192);
/// Slices across the face width: accepted range (the default is 30).
pub const SLICES_RANGE: (usize, usize) = (1, 2000);
/// Largest accepted modification amount (µm).
pub const MAX_MODIFICATION_UM: f64 = 1000.0;
/// Young's modulus of steel in ISO 6336-1 (GPa): c′ is scaled by E / E_st for other materials.
pub const E_STEEL_GPA: f64 = 206.0;

/// The gear pair, its load and its modifications (`[mesh]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshInput {
    /// Numbers of teeth [z1 pinion, z2 gear] (external pair).
    pub teeth: [u32; 2],
    /// Normal module m_n (mm).
    pub module_mm: f64,
    /// Normal pressure angle α_n (degrees), default 20.
    #[serde(default = "default_pressure_angle")]
    pub pressure_angle_deg: f64,
    /// Helix angle β at the reference circle (degrees), default 0 (spur).
    #[serde(default)]
    pub helix_angle_deg: f64,
    /// Common face width b (mm).
    pub face_width_mm: f64,
    /// Profile-shift coefficients [x1, x2], default [0, 0]. The working centre distance
    /// follows from them (zero backlash).
    #[serde(default)]
    pub profile_shift: [f64; 2],
    /// Tip diameters [d_a1, d_a2] (mm); default d + 2 m_n (h_aP/m_n + x − k).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tip_diameter_mm: Option<[f64; 2]>,
    /// Tip-shortening coefficients [k1, k2] (multiples of m_n), default [0, 0]; not with
    /// `tip_diameter_mm`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tip_shortening: Option<[f64; 2]>,
    /// Basic-rack addendum h_aP / m_n, default 1.
    #[serde(default = "one")]
    pub addendum: f64,
    /// Basic-rack dedendum h_fP / m_n, default 1.25 (ISO 6336-1's factor C_B).
    #[serde(default = "default_dedendum")]
    pub dedendum: f64,
    /// Basic-rack root radius ρ_fP / m_n, default 0.38 (the involute form circle).
    #[serde(default = "default_root_radius")]
    pub root_radius: f64,
    /// Young's moduli [E1, E2] (GPa), default steel [206, 206].
    #[serde(default = "default_modulus")]
    pub youngs_modulus_gpa: [f64; 2],
    /// Transmitted force along the transverse line of action W (N); or `pinion_torque_nm`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub load_n: Option<f64>,
    /// Pinion torque T1 (N m): W = T1 / r_b1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pinion_torque_nm: Option<f64>,
    /// Single-tooth-pair stiffness model along the path of contact, default `iso6336`.
    #[serde(default)]
    pub stiffness_model: PairModel,
    /// ISO 6336-1 correction factor C_M (theoretical vs measured), default 0.8.
    #[serde(default = "default_cm")]
    pub c_m: f64,
    /// ISO 6336-1 gear-blank factor C_R, default 1 (solid blanks).
    #[serde(default = "one")]
    pub c_r: f64,
    /// Apply ISO 6336-1's line-load factor (F_t/b / 100 N/mm)^0.25 below 100 N/mm, default true.
    #[serde(default = "yes")]
    pub line_load_factor: bool,
    /// Mesh positions over one mesh cycle, default 64.
    #[serde(default = "default_positions")]
    pub positions: usize,
    /// Slices across the face width, default 30.
    #[serde(default = "default_slices")]
    pub slices: usize,
    /// Modifications of the pinion's loaded flank.
    #[serde(default)]
    pub pinion: FlankModification,
    /// Modifications of the gear's loaded flank.
    #[serde(default)]
    pub gear: FlankModification,
}

/// The single-tooth-pair stiffness per unit face width along the path of contact.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum PairModel {
    /// ISO 6336-1 c′ in the middle of the path, falling linearly to 0.75 c′ at both ends over
    /// the double-contact lengths (ε_α − 1) p_bt: its mean over a cycle is c_γα exactly.
    #[default]
    Iso6336,
    /// Constant c_γα / ε_α along the path (same mean): k(θ) then follows the contact-line
    /// length.
    Constant,
}

/// The modifications of one flank (material removed, measured along the transverse line of
/// action, µm).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlankModification {
    /// Tip relief: `length_mm` is the roll length along the path of contact from the tip.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tip_relief: Option<Relief>,
    /// Root relief: `length_mm` is the roll length from the start of the active profile.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub root_relief: Option<Relief>,
    /// Lead crowning C_β (µm at each face end, parabolic, 0 in the middle), default 0.
    #[serde(default)]
    pub crowning_um: f64,
    /// End relief at both face ends: `length_mm` along the face from each end.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub end_relief: Option<Relief>,
}

/// A relief: `amount_um` at the edge, falling to 0 over `length_mm`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Relief {
    /// Amount at the edge (µm).
    pub amount_um: f64,
    /// Length of the modified zone (mm).
    pub length_mm: f64,
    /// Linear (default) or parabolic.
    #[serde(default)]
    pub shape: ReliefShape,
}

/// How a relief falls from its amount to 0.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ReliefShape {
    /// C (1 − d/L).
    #[default]
    Linear,
    /// C (1 − d/L)².
    Parabolic,
}

impl Relief {
    /// Material removed at distance `d` (mm) from the edge: C (1 − d/L) or C (1 − d/L)².
    #[inline]
    pub fn at(&self, d: f64) -> f64 {
        if d >= self.length_mm {
            return 0.0;
        }
        let u = 1.0 - d.max(0.0) / self.length_mm;
        match self.shape {
            ReliefShape::Linear => self.amount_um * u,
            ReliefShape::Parabolic => self.amount_um * u * u,
        }
    }

    fn validate(&self, field: &str) -> Result<(), ModelError> {
        let a = check::non_negative(&format!("{field}.amount_um"), self.amount_um)?;
        if a > MAX_MODIFICATION_UM {
            return Err(ModelError::range(
                format!("{field}.amount_um"),
                a,
                format!("in [0, {MAX_MODIFICATION_UM}] µm"),
            ));
        }
        check::positive(&format!("{field}.length_mm"), self.length_mm)?;
        Ok(())
    }
}

fn default_pressure_angle() -> f64 {
    20.0
}
fn one() -> f64 {
    1.0
}
fn yes() -> bool {
    true
}
fn default_dedendum() -> f64 {
    1.25
}
fn default_root_radius() -> f64 {
    0.38
}
fn default_modulus() -> [f64; 2] {
    [E_STEEL_GPA, E_STEEL_GPA]
}
fn default_cm() -> f64 {
    0.8
}
fn default_positions() -> usize {
    64
}
fn default_slices() -> usize {
    30
}

impl MeshInput {
    /// The checks that need no geometry (`field` is the table's key path, `mesh`).
    pub fn validate(&self, field: &str) -> Result<(), ModelError> {
        for (i, z) in self.teeth.iter().enumerate() {
            if !(MIN_TEETH..=MAX_TEETH).contains(z) {
                return Err(ModelError::range(
                    format!("{field}.teeth[{i}]"),
                    f64::from(*z),
                    format!("an integer in [{MIN_TEETH}, {MAX_TEETH}]"),
                ));
            }
        }
        check::positive(&format!("{field}.module_mm"), self.module_mm)?;
        let (lo, hi) = PRESSURE_ANGLE_RANGE_DEG;
        check::in_open(
            &format!("{field}.pressure_angle_deg"),
            self.pressure_angle_deg,
            lo,
            hi,
        )?;
        let b = self.helix_angle_deg;
        if !(b.is_finite() && (0.0..MAX_HELIX_DEG).contains(&b)) {
            return Err(ModelError::range(
                format!("{field}.helix_angle_deg"),
                b,
                format!("in [0, {MAX_HELIX_DEG}) degrees (0: spur)"),
            ));
        }
        check::positive(&format!("{field}.face_width_mm"), self.face_width_mm)?;
        let (xl, xh) = PROFILE_SHIFT_RANGE;
        for (i, x) in self.profile_shift.iter().enumerate() {
            if !(x.is_finite() && (xl..=xh).contains(x)) {
                return Err(ModelError::range(
                    format!("{field}.profile_shift[{i}]"),
                    *x,
                    format!("in [{xl}, {xh}]"),
                ));
            }
        }
        if self.tip_diameter_mm.is_some() && self.tip_shortening.is_some() {
            return Err(ModelError::Conflict {
                field: format!("{field} tip"),
                first: format!("{field}.tip_diameter_mm"),
                second: format!("{field}.tip_shortening"),
            });
        }
        if let Some(d) = self.tip_diameter_mm {
            for (i, v) in d.iter().enumerate() {
                check::positive(&format!("{field}.tip_diameter_mm[{i}]"), *v)?;
            }
        }
        if let Some(k) = self.tip_shortening {
            for (i, v) in k.iter().enumerate() {
                check::non_negative(&format!("{field}.tip_shortening[{i}]"), *v)?;
            }
        }
        check::positive(&format!("{field}.addendum"), self.addendum)?;
        check::positive(&format!("{field}.dedendum"), self.dedendum)?;
        check::non_negative(&format!("{field}.root_radius"), self.root_radius)?;
        for (i, e) in self.youngs_modulus_gpa.iter().enumerate() {
            check::positive(&format!("{field}.youngs_modulus_gpa[{i}]"), *e)?;
        }
        match (self.load_n, self.pinion_torque_nm) {
            (Some(_), Some(_)) => {
                return Err(ModelError::Conflict {
                    field: format!("{field} load"),
                    first: format!("{field}.load_n"),
                    second: format!("{field}.pinion_torque_nm"),
                });
            }
            (None, None) => {
                return Err(ModelError::Missing {
                    field: format!("{field}.load_n"),
                    hint: format!(
                        "give the transmitted force along the line of action `{field}.load_n` (N) or `{field}.pinion_torque_nm`"
                    ),
                });
            }
            (Some(w), None) => {
                check::positive(&format!("{field}.load_n"), w)?;
            }
            (None, Some(t)) => {
                check::positive(&format!("{field}.pinion_torque_nm"), t)?;
            }
        }
        check::in_left_open(&format!("{field}.c_m"), self.c_m, 0.0, 1.0)?;
        check::in_left_open(&format!("{field}.c_r"), self.c_r, 0.0, 1.0)?;
        let (pl, ph) = POSITIONS_RANGE;
        if !(pl..=ph).contains(&self.positions) {
            return Err(ModelError::range(
                format!("{field}.positions"),
                self.positions as f64,
                format!("an integer in [{pl}, {ph}]"),
            ));
        }
        let (sl, sh) = SLICES_RANGE;
        if !(sl..=sh).contains(&self.slices) {
            return Err(ModelError::range(
                format!("{field}.slices"),
                self.slices as f64,
                format!("an integer in [{sl}, {sh}]"),
            ));
        }
        for (name, f) in [("pinion", &self.pinion), ("gear", &self.gear)] {
            let at = format!("{field}.{name}");
            if let Some(r) = &f.tip_relief {
                r.validate(&format!("{at}.tip_relief"))?;
            }
            if let Some(r) = &f.root_relief {
                r.validate(&format!("{at}.root_relief"))?;
            }
            if let Some(r) = &f.end_relief {
                r.validate(&format!("{at}.end_relief"))?;
                if r.length_mm > 0.5 * self.face_width_mm {
                    return Err(ModelError::range(
                        format!("{at}.end_relief.length_mm"),
                        r.length_mm,
                        format!(
                            "in (0, b/2] = (0, {}] mm (the two ends' zones must not overlap)",
                            0.5 * self.face_width_mm
                        ),
                    ));
                }
            }
            let c = check::non_negative(&format!("{at}.crowning_um"), f.crowning_um)?;
            if c > MAX_MODIFICATION_UM {
                return Err(ModelError::range(
                    format!("{at}.crowning_um"),
                    c,
                    format!("in [0, {MAX_MODIFICATION_UM}] µm"),
                ));
            }
        }
        Ok(())
    }
}
