//! Physical gear data → non-dimensional parameters (docs/theory.md §1).
//!
//! r_i = m Z_i cos α / 2 (base radii), m_e = I1 I2 / (I1 r2² + I2 r1²), ω_n = sqrt(k_m / m_e),
//! ω_e = Z1 Ω1 (mesh frequency), Ω = ω_e / ω_n, F_m = T1 / r1, ζ = c / (2 m_e ω_n),
//! F̄ = F_m / (k_m l_c), η_n = E_n / l_c, b̄ = b / l_c; default l_c = F_m / k_m.

use crate::error::{ModelError, check};
use crate::params::Harmonic;
use crate::stiffness::MeshStiffness;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Physical data of one spur mesh (pinion 1, gear 2). SI units unless the key says otherwise.
///
/// Read from a case file through [`GearInput`] (the designer's forms: the stiffness as a
/// peak-to-peak variation or as k_max/k_min, the mean stiffness from ISO 6336-1, the total
/// backlash with its direction); this is the resolved form every solver uses.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, try_from = "GearInput")]
pub struct GearData {
    /// Pinion teeth Z1.
    pub pinion_teeth: u32,
    /// Gear (bull gear) teeth Z2.
    pub gear_teeth: u32,
    /// Module (mm).
    pub module_mm: f64,
    /// Pressure angle (degrees), default 20.
    #[serde(default = "default_pressure_angle")]
    pub pressure_angle_deg: f64,
    /// Pinion polar moment of inertia I1 (kg m²).
    pub pinion_inertia: f64,
    /// Gear polar moment of inertia I2 (kg m²).
    pub gear_inertia: f64,
    /// Mean mesh stiffness k_m (N/m).
    pub mesh_stiffness: f64,
    /// Stiffness variation shape (non-dimensional, mean 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stiffness: Option<MeshStiffness>,
    /// Damping ratio ζ (give this or `damping_coefficient`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping_ratio: Option<f64>,
    /// Mesh damping coefficient c (N s/m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping_coefficient: Option<f64>,
    /// Pinion torque T1 (N m); the mean mesh force is F_m = T1 / r1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub torque: Option<f64>,
    /// Pinion speed (rpm).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pinion_speed_rpm: Option<f64>,
    /// STE harmonics with amplitudes E_n in metres.
    #[serde(default)]
    pub ste: Vec<Harmonic>,
    /// Backlash half-width b (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub backlash: Option<f64>,
    /// Length scale l_c (m); default the static deflection F_m / k_m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub length_scale: Option<f64>,
    /// The ISO 6336-1 intermediates (q′, c′, c_γα, ε_α) when `[gear.iso6336]` gave the mean
    /// stiffness (derived, for display; not part of the case's serialised form).
    #[serde(skip)]
    pub iso6336: Option<crate::iso6336::Iso6336Stiffness>,
}

fn default_pressure_angle() -> f64 {
    20.0
}

/// The mesh-stiffness shape as a designer states it (`[gear] stiffness = { kind = … }`):
/// the cosine and Fourier shapes as in [`MeshStiffness`]; the rectangular wave with exactly
/// one of `stiffness_ratio` (k_s/k_d), `variation_pp` (peak-to-peak variation about the
/// mean, %), or `k_max`/`k_min` (double- and single-contact stiffness, N/m: they also give
/// the mean stiffness k_m = (ε_α − 1) k_max + (2 − ε_α) k_min).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum StiffnessInput {
    /// k = 1 + κ cos(θ + φ).
    Cosine {
        /// κ in [0, 1].
        kappa: f64,
        /// φ (rad).
        #[serde(default)]
        phase: f64,
    },
    /// k = 1 + Σ κ_j cos(jθ + φ_j).
    Fourier {
        /// Harmonics.
        harmonics: Vec<Harmonic>,
    },
    /// The rectangular wave of a spur mesh.
    Rectangular {
        /// Contact ratio ε_α in (1, 2] (default: with `[gear.iso6336]`, the geometric one).
        #[serde(default)]
        contact_ratio: Option<f64>,
        /// k_s / k_d in (0, 1].
        #[serde(default)]
        stiffness_ratio: Option<f64>,
        /// (k_d − k_s) / k_m in %, in [0, 100/(ε_α − 1)).
        #[serde(default)]
        variation_pp: Option<f64>,
        /// Double-contact stiffness k_d (N/m).
        #[serde(default)]
        k_max: Option<f64>,
        /// Single-contact stiffness k_s (N/m).
        #[serde(default)]
        k_min: Option<f64>,
        /// Phase φ (rad) of the centre of the double-contact zone.
        #[serde(default)]
        phase: f64,
    },
    /// k(θ_i) tabulated at θ_i = 2π i / N over one mesh period (any positive scale, e.g. the
    /// `result.shape.values` of `strutt mesh` or its k in N/m), normalised to mean 1 and
    /// interpolated linearly; the mean stiffness comes from `mesh_stiffness`.
    Tabulated {
        /// The samples (N in [4, 8192], all > 0).
        values: Vec<f64>,
    },
}

/// Direction in which a total backlash is measured.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BacklashDirection {
    /// Circumferential backlash j_t on the pitch (reference) circle: along the line of
    /// action it is j_t cos α.
    Circumferential,
    /// Normal backlash j_n, i.e. along the line of action (spur gears).
    Normal,
}

/// `[gear] backlash_total = { value = 60e-6, direction = "circumferential" }`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TotalBacklash {
    /// Total backlash (m), ≥ 0.
    pub value: f64,
    /// Where it is measured.
    pub direction: BacklashDirection,
}

impl TotalBacklash {
    /// The half-width along the line of action, b = j_n / 2 with j_n = j_t cos α for a
    /// circumferential backlash.
    pub fn half_width(&self, pressure_angle_deg: f64) -> f64 {
        let jn = match self.direction {
            BacklashDirection::Normal => self.value,
            BacklashDirection::Circumferential => {
                self.value * pressure_angle_deg.to_radians().cos()
            }
        };
        0.5 * jn
    }
}

/// The `[gear]` table as written: [`GearData`] with the designer's alternatives
/// (`mesh_stiffness` optional when `stiffness.k_max/k_min` or `iso6336` give it;
/// `backlash_total` instead of `backlash`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GearInput {
    /// Pinion teeth Z1.
    pub pinion_teeth: u32,
    /// Gear teeth Z2.
    pub gear_teeth: u32,
    /// Module (mm).
    pub module_mm: f64,
    /// Pressure angle (degrees), default 20.
    #[serde(default = "default_pressure_angle")]
    pub pressure_angle_deg: f64,
    /// I1 (kg m²).
    pub pinion_inertia: f64,
    /// I2 (kg m²).
    pub gear_inertia: f64,
    /// Mean mesh stiffness k_m (N/m).
    #[serde(default)]
    pub mesh_stiffness: Option<f64>,
    /// Mean mesh stiffness from the geometry by ISO 6336-1 (see [`crate::iso6336`]).
    #[serde(default)]
    pub iso6336: Option<crate::iso6336::Iso6336Input>,
    /// Stiffness shape.
    #[serde(default)]
    pub stiffness: Option<StiffnessInput>,
    /// ζ.
    #[serde(default)]
    pub damping_ratio: Option<f64>,
    /// c (N s/m).
    #[serde(default)]
    pub damping_coefficient: Option<f64>,
    /// T1 (N m).
    #[serde(default)]
    pub torque: Option<f64>,
    /// Pinion rpm.
    #[serde(default)]
    pub pinion_speed_rpm: Option<f64>,
    /// STE (m).
    #[serde(default)]
    pub ste: Vec<Harmonic>,
    /// Backlash half-width along the line of action (m).
    #[serde(default)]
    pub backlash: Option<f64>,
    /// Total backlash with its direction (instead of `backlash`).
    #[serde(default)]
    pub backlash_total: Option<TotalBacklash>,
    /// l_c (m).
    #[serde(default)]
    pub length_scale: Option<f64>,
}

/// The single/double-contact ratio r = k_s/k_d giving a peak-to-peak variation
/// v = (k_d − k_s)/k_m about the mean k_m = (ε−1) k_d + (2−ε) k_s:
/// r = (1 − v(ε−1)) / (1 + v(2−ε)).
pub fn ratio_from_variation(contact_ratio: f64, variation: f64) -> f64 {
    (1.0 - variation * (contact_ratio - 1.0)) / (1.0 + variation * (2.0 - contact_ratio))
}

/// The stiffness shape and the mean mesh stiffness of one mesh from the designer's forms
/// (shared by `[gear]` and every `[[train.mesh]]`): `prefix` is the key path of the mesh's
/// table (`gear`, `train.mesh[1]`), `iso` the ISO 6336-1 stiffness when its table is given.
/// Exactly one of `mesh_stiffness`, `stiffness.k_max/k_min` and `iso6336` must give the mean.
pub fn resolve_stiffness(
    prefix: &str,
    stiffness_input: Option<&StiffnessInput>,
    mesh_stiffness_given: Option<f64>,
    iso: Option<&crate::iso6336::Iso6336Stiffness>,
) -> Result<(Option<MeshStiffness>, f64), ModelError> {
    let f = format!("{prefix}.stiffness");
    let f = f.as_str();
    let iso = iso.copied();
    let mut mean_from_levels = None;
    let stiffness = match stiffness_input.cloned() {
        None => None,
        Some(StiffnessInput::Cosine { kappa, phase }) => {
            Some(MeshStiffness::Cosine { kappa, phase })
        }
        Some(StiffnessInput::Fourier { harmonics }) => Some(MeshStiffness::Fourier { harmonics }),
        Some(StiffnessInput::Tabulated { values }) => {
            Some(MeshStiffness::tabulated(&values, &format!("{f}.values"))?)
        }
        Some(StiffnessInput::Rectangular {
            contact_ratio,
            stiffness_ratio,
            variation_pp,
            k_max,
            k_min,
            phase,
        }) => {
            let eps = contact_ratio
                    .or(iso.map(|s| s.contact_ratio))
                    .ok_or_else(|| ModelError::Missing {
                        field: format!("{f}.contact_ratio"),
                        hint: format!("give the contact ratio ε_α in (1, 2] (or [{prefix}.iso6336] to compute it from the geometry)"),
                    })?;
            check::in_left_open(&format!("{f}.contact_ratio"), eps, 1.0, 2.0)?;
            let given = [
                stiffness_ratio.is_some(),
                variation_pp.is_some(),
                k_max.is_some() || k_min.is_some(),
            ];
            if given.iter().filter(|&&b| b).count() != 1 {
                let names: Vec<&str> = ["stiffness_ratio", "variation_pp", "k_max/k_min"]
                    .iter()
                    .zip(given)
                    .filter(|(_, g)| *g)
                    .map(|(n, _)| *n)
                    .collect();
                return Err(ModelError::OutOfRange {
                    field: f.into(),
                    value: if names.is_empty() {
                        "none of them".into()
                    } else {
                        format!("{} (both given)", names.join(" and "))
                    },
                    allowed: "one of stiffness_ratio, variation_pp (%), k_max with k_min (N/m)"
                        .into(),
                });
            }
            let r = if let Some(r) = stiffness_ratio {
                r
            } else if let Some(v) = variation_pp {
                let vmax = 100.0 / (eps - 1.0);
                check::non_negative(&format!("{f}.variation_pp"), v)?;
                if v >= vmax {
                    return Err(ModelError::range(
                        format!("{f}.variation_pp"),
                        v,
                        format!(
                            "< 100/(ε_α − 1) = {} % (the single-contact stiffness must stay > 0)",
                            crate::view::sig4(vmax)
                        ),
                    ));
                }
                ratio_from_variation(eps, v / 100.0)
            } else {
                let kmax = k_max.ok_or_else(|| ModelError::Missing {
                    field: format!("{f}.k_max"),
                    hint: "k_min needs k_max (double-contact stiffness, N/m)".into(),
                })?;
                let kmin = k_min.ok_or_else(|| ModelError::Missing {
                    field: format!("{f}.k_min"),
                    hint: "k_max needs k_min (single-contact stiffness, N/m)".into(),
                })?;
                check::positive(&format!("{f}.k_max"), kmax)?;
                check::positive(&format!("{f}.k_min"), kmin)?;
                if kmin > kmax {
                    return Err(ModelError::range(
                        format!("{f}.k_min"),
                        kmin,
                        format!("≤ {f}.k_max = {kmax}"),
                    ));
                }
                mean_from_levels = Some((eps - 1.0) * kmax + (2.0 - eps) * kmin);
                kmin / kmax
            };
            Some(MeshStiffness::Rectangular {
                contact_ratio: eps,
                stiffness_ratio: r,
                phase,
            })
        }
    };
    let sources = [
        (format!("{prefix}.mesh_stiffness"), mesh_stiffness_given),
        (format!("{prefix}.stiffness.k_max/k_min"), mean_from_levels),
        (format!("{prefix}.iso6336"), iso.map(|s| s.mesh_stiffness)),
    ];
    let given: Vec<_> = sources.iter().filter(|(_, v)| v.is_some()).collect();
    let mesh_stiffness = match given.as_slice() {
        [(_, Some(k))] => *k,
        [] => {
            return Err(ModelError::Missing {
                field: format!("{prefix}.mesh_stiffness"),
                hint: format!(
                    "give the mean mesh stiffness (N/m), or stiffness k_max/k_min, or a [{prefix}.iso6336] table"
                ),
            });
        }
        [a, b, ..] => {
            return Err(ModelError::Conflict {
                field: "mean mesh stiffness".into(),
                first: a.0.clone(),
                second: b.0.clone(),
            });
        }
        _ => unreachable!("filtered on Some"),
    };
    Ok((stiffness, mesh_stiffness))
}

impl TryFrom<GearInput> for GearData {
    type Error = ModelError;
    fn try_from(g: GearInput) -> Result<Self, ModelError> {
        let iso = match &g.iso6336 {
            Some(i) => {
                i.validate("gear.iso6336")?;
                let eps = match &g.stiffness {
                    Some(StiffnessInput::Rectangular { contact_ratio, .. }) => *contact_ratio,
                    _ => None,
                };
                let line_load = g.torque.map(|t| {
                    // F_t = 2 T1 / d1 at the reference circle, per mm of face width.
                    2.0 * t / (g.module_mm * 1e-3 * g.pinion_teeth as f64) / i.face_width_mm
                });
                Some(i.stiffness(
                    [g.pinion_teeth, g.gear_teeth],
                    g.module_mm,
                    g.pressure_angle_deg,
                    eps,
                    line_load,
                ))
            }
            None => None,
        };
        let (stiffness, mesh_stiffness) =
            resolve_stiffness("gear", g.stiffness.as_ref(), g.mesh_stiffness, iso.as_ref())?;
        if g.backlash.is_some() && g.backlash_total.is_some() {
            return Err(ModelError::Conflict {
                field: "backlash".into(),
                first: "gear.backlash".into(),
                second: "gear.backlash_total".into(),
            });
        }
        let backlash = match g.backlash_total {
            Some(t) => {
                check::non_negative("gear.backlash_total.value", t.value)?;
                Some(t.half_width(g.pressure_angle_deg))
            }
            None => g.backlash,
        };
        Ok(GearData {
            pinion_teeth: g.pinion_teeth,
            gear_teeth: g.gear_teeth,
            module_mm: g.module_mm,
            pressure_angle_deg: g.pressure_angle_deg,
            pinion_inertia: g.pinion_inertia,
            gear_inertia: g.gear_inertia,
            mesh_stiffness,
            stiffness,
            damping_ratio: g.damping_ratio,
            damping_coefficient: g.damping_coefficient,
            torque: g.torque,
            pinion_speed_rpm: g.pinion_speed_rpm,
            ste: g.ste,
            backlash,
            length_scale: g.length_scale,
            iso6336: iso,
        })
    }
}

/// The derived physical quantities, and the conversion between speed and Ω.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Conversion {
    /// Pinion base radius r1 (m).
    pub r1: f64,
    /// Gear base radius r2 (m).
    pub r2: f64,
    /// Equivalent mass m_e (kg).
    pub equivalent_mass: f64,
    /// Natural frequency ω_n (rad/s).
    pub omega_n: f64,
    /// Pinion teeth (for speed ↔ Ω).
    pub pinion_teeth: u32,
    /// Gear ratio Z2 / Z1.
    pub ratio: f64,
    /// Mean mesh stiffness (N/m).
    pub mesh_stiffness: f64,
    /// Mean mesh force F_m (N), if the torque is given (absent otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mean_force: Option<f64>,
    /// Length scale l_c (m), if determined (absent otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub length_scale: Option<f64>,
}

impl Conversion {
    /// Natural frequency in Hz.
    pub fn natural_hz(&self) -> f64 {
        self.omega_n / (2.0 * PI)
    }
    /// Ω for a pinion speed in rpm: Ω = Z1 (2π rpm / 60) / ω_n.
    pub fn omega_from_rpm(&self, rpm: f64) -> f64 {
        self.pinion_teeth as f64 * rpm * 2.0 * PI / 60.0 / self.omega_n
    }
    /// Pinion speed (rpm) for Ω.
    pub fn rpm_from_omega(&self, omega: f64) -> f64 {
        omega * self.omega_n * 60.0 / (2.0 * PI * self.pinion_teeth as f64)
    }
    /// Mesh frequency (Hz) for Ω.
    pub fn mesh_hz(&self, omega: f64) -> f64 {
        omega * self.omega_n / (2.0 * PI)
    }
    /// Rows (quantity, symbol, value, unit) of the conversion table.
    pub fn table(&self) -> Vec<(String, String, f64, String)> {
        let mut rows = vec![
            (
                "pinion base radius".into(),
                "r1".into(),
                self.r1,
                "m".into(),
            ),
            ("gear base radius".into(), "r2".into(), self.r2, "m".into()),
            (
                "equivalent mass".into(),
                "m_e".into(),
                self.equivalent_mass,
                "kg".into(),
            ),
            (
                "natural frequency".into(),
                "ω_n".into(),
                self.omega_n,
                "rad/s".into(),
            ),
            (
                "natural frequency".into(),
                "f_n".into(),
                self.natural_hz(),
                "Hz".into(),
            ),
            (
                "mean mesh stiffness".into(),
                "k_m".into(),
                self.mesh_stiffness,
                "N/m".into(),
            ),
        ];
        if let Some(f) = self.mean_force {
            rows.push(("mean mesh force".into(), "F_m".into(), f, "N".into()));
        }
        if let Some(l) = self.length_scale {
            rows.push(("length scale".into(), "l_c".into(), l, "m".into()));
        }
        rows
    }
}

impl GearData {
    /// The article's gear set: Z = 24/192, module 6 mm, I1 = 3.255e-2, I2 = 46.101 kg m²,
    /// k_m = 1e8 N/m, 20° pressure angle.
    pub fn article() -> Self {
        GearData {
            pinion_teeth: 24,
            gear_teeth: 192,
            module_mm: 6.0,
            pressure_angle_deg: 20.0,
            pinion_inertia: 3.255e-2,
            gear_inertia: 46.101,
            mesh_stiffness: 1e8,
            stiffness: None,
            damping_ratio: None,
            damping_coefficient: None,
            torque: None,
            pinion_speed_rpm: None,
            ste: vec![],
            backlash: None,
            length_scale: None,
            iso6336: None,
        }
    }

    /// Validate the geometric and inertial data.
    pub fn validate(&self) -> Result<(), ModelError> {
        if self.pinion_teeth == 0 {
            return Err(ModelError::range(
                "gear.pinion_teeth",
                0.0,
                "an integer ≥ 1",
            ));
        }
        if self.gear_teeth == 0 {
            return Err(ModelError::range("gear.gear_teeth", 0.0, "an integer ≥ 1"));
        }
        check::positive("gear.module_mm", self.module_mm)?;
        check::in_open(
            "gear.pressure_angle_deg",
            self.pressure_angle_deg,
            0.0,
            90.0,
        )?;
        check::positive("gear.pinion_inertia", self.pinion_inertia)?;
        check::positive("gear.gear_inertia", self.gear_inertia)?;
        check::positive("gear.mesh_stiffness", self.mesh_stiffness)?;
        if let Some(s) = &self.stiffness {
            s.validate("gear.stiffness")?;
        }
        if let Some(z) = self.damping_ratio {
            check::non_negative("gear.damping_ratio", z)?;
        }
        if let Some(c) = self.damping_coefficient {
            check::non_negative("gear.damping_coefficient", c)?;
        }
        if self.damping_ratio.is_some() && self.damping_coefficient.is_some() {
            return Err(ModelError::Conflict {
                field: "damping".into(),
                first: "gear.damping_ratio".into(),
                second: "gear.damping_coefficient".into(),
            });
        }
        if let Some(t) = self.torque {
            check::positive("gear.torque", t)?;
        }
        if let Some(n) = self.pinion_speed_rpm {
            check::positive("gear.pinion_speed_rpm", n)?;
        }
        for (i, h) in self.ste.iter().enumerate() {
            h.validate(&format!("gear.ste[{i}]"))?;
        }
        if let Some(b) = self.backlash {
            check::non_negative("gear.backlash", b)?;
        }
        if let Some(l) = self.length_scale {
            check::positive("gear.length_scale", l)?;
        }
        Ok(())
    }

    /// The conversion quantities (call after `validate`).
    pub fn conversion(&self) -> Conversion {
        let alpha = self.pressure_angle_deg.to_radians();
        let m = self.module_mm * 1e-3;
        let r1 = 0.5 * m * self.pinion_teeth as f64 * alpha.cos();
        let r2 = 0.5 * m * self.gear_teeth as f64 * alpha.cos();
        let (i1, i2) = (self.pinion_inertia, self.gear_inertia);
        let me = i1 * i2 / (i1 * r2 * r2 + i2 * r1 * r1);
        let omega_n = (self.mesh_stiffness / me).sqrt();
        let mean_force = self.torque.map(|t| t / r1);
        let length_scale = self
            .length_scale
            .or_else(|| mean_force.map(|f| f / self.mesh_stiffness));
        Conversion {
            r1,
            r2,
            equivalent_mass: me,
            omega_n,
            pinion_teeth: self.pinion_teeth,
            ratio: self.gear_teeth as f64 / self.pinion_teeth as f64,
            mesh_stiffness: self.mesh_stiffness,
            mean_force,
            length_scale,
        }
    }

    /// Damping ratio from the data, if given (ratio, or c / (2 m_e ω_n)).
    pub fn zeta(&self, c: &Conversion) -> Option<f64> {
        self.damping_ratio.or_else(|| {
            self.damping_coefficient
                .map(|cc| cc / (2.0 * c.equivalent_mass * c.omega_n))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn article_gear_data_gives_published_mass_and_frequency() {
        // docs/theory.md §1: m_e ≈ 6.80 kg, ω_n ≈ 3.83e3 rad/s (≈ 610 Hz). The published values
        // carry three significant figures, hence the 0.5 % tolerance.
        let c = GearData::article().conversion();
        assert!(
            (c.equivalent_mass / 6.80 - 1.0).abs() < 5e-3,
            "{}",
            c.equivalent_mass
        );
        assert!((c.omega_n / 3.83e3 - 1.0).abs() < 5e-3, "{}", c.omega_n);
        assert!((c.natural_hz() / 610.0 - 1.0).abs() < 5e-3);
        // Base radii: r = m Z cos 20° / 2.
        assert!((c.r1 - 0.5 * 0.006 * 24.0 * 20f64.to_radians().cos()).abs() < 1e-15);
        // Ω = 0.043 is a slow drive: pinion ≈ 66 rpm (docs/theory.md).
        let rpm = c.rpm_from_omega(0.043);
        assert!((rpm - 65.6).abs() < 0.5, "{rpm}");
        assert!((c.omega_from_rpm(rpm) - 0.043).abs() < 1e-15);
    }

    #[test]
    fn static_deflection_length_scale_gives_unit_force() {
        let mut g = GearData::article();
        g.torque = Some(200.0);
        let c = g.conversion();
        let fbar = c.mean_force.unwrap() / (g.mesh_stiffness * c.length_scale.unwrap());
        assert!((fbar - 1.0).abs() < 1e-15);
    }
}
