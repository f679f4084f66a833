//! Physical gear data → non-dimensional parameters (design.md §1).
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
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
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
    #[serde(default)]
    pub stiffness: Option<MeshStiffness>,
    /// Damping ratio ζ (give this or `damping_coefficient`).
    #[serde(default)]
    pub damping_ratio: Option<f64>,
    /// Mesh damping coefficient c (N s/m).
    #[serde(default)]
    pub damping_coefficient: Option<f64>,
    /// Pinion torque T1 (N m); the mean mesh force is F_m = T1 / r1.
    #[serde(default)]
    pub torque: Option<f64>,
    /// Pinion speed (rpm).
    #[serde(default)]
    pub pinion_speed_rpm: Option<f64>,
    /// STE harmonics with amplitudes E_n in metres.
    #[serde(default)]
    pub ste: Vec<Harmonic>,
    /// Backlash half-width b (m).
    #[serde(default)]
    pub backlash: Option<f64>,
    /// Length scale l_c (m); default the static deflection F_m / k_m.
    #[serde(default)]
    pub length_scale: Option<f64>,
}

fn default_pressure_angle() -> f64 {
    20.0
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
    /// Mean mesh force F_m (N), if the torque is given.
    pub mean_force: Option<f64>,
    /// Length scale l_c (m), if determined.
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
        // design.md §1: m_e ≈ 6.80 kg, ω_n ≈ 3.83e3 rad/s (≈ 610 Hz). The published values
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
        // Ω = 0.043 is a slow drive: pinion ≈ 66 rpm (design.md).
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
