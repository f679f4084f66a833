//! The physical view of a result (docs/theory.md): what a gear designer reads.
//!
//! For a case with gear data and a length scale l_c:
//!
//! ```text
//! DTE                 u = x l_c                                  (µm)
//! mesh force          F = k_m l_c [k(θ) f(x) + 2ζ x']   in contact (|x| > b)
//!                     F = 0                              teeth separated (|x| ≤ b)
//! mean mesh force     F_m = F̄ k_m l_c                            (N)
//! dynamic factor      K_v = max F / F_m
//! pinion speed        rpm = 60 Ω ω_n / (2π Z1)
//! mesh frequency      f_e = Z1 rpm / 60 = Ω ω_n / 2π             (Hz)
//! ```
//!
//! The damping term: c u' = c l_c ω_n x' and c = 2 ζ m_e ω_n, k_m = m_e ω_n², so
//! c u' / (k_m l_c) = 2ζ x'. It acts through the teeth only while they touch, hence the
//! contact condition. The non-dimensional force statistics ([`ForceStats`]) are computed by
//! the solvers from the orbit; [`Scales`] turns them (and x) into N and µm.

use crate::params::Params;
use crate::physical::Conversion;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Non-dimensional mesh force F / (k_m l_c) = k(θ) f(x) + 2ζ x' in contact, 0 when the
/// teeth are separated (f(x) = 0). θ = Ωτ is the mesh phase.
#[inline]
pub fn mesh_force(params: &Params, theta: f64, x: f64, xdot: f64) -> f64 {
    let fx = params.backlash_fn().f(x);
    if fx == 0.0 && params.backlash > 0.0 {
        0.0
    } else {
        params.stiffness.eval(theta) * fx + 2.0 * params.zeta * xdot
    }
}

/// Non-dimensional mesh-force statistics over one period of a periodic orbit (or over a
/// recorded window of a time history), sampled at equal time steps.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ForceStats {
    /// Smallest F / (k_m l_c) (negative: back-flank contact).
    pub min: f64,
    /// Time mean of F / (k_m l_c).
    pub mean: f64,
    /// Largest F / (k_m l_c).
    pub max: f64,
    /// Fraction of the samples with the teeth separated (|x| ≤ b, b > 0).
    pub separation_fraction: f64,
    /// Number of samples.
    pub samples: usize,
}

impl ForceStats {
    /// Statistics of equally spaced samples (θ, x, x'); the caller gives each instant once
    /// (a periodic orbit without the duplicated end point). `None` for no samples.
    pub fn from_samples(
        params: &Params,
        samples: impl IntoIterator<Item = (f64, f64, f64)>,
    ) -> Option<ForceStats> {
        let b = params.backlash_fn();
        let (mut min, mut max, mut sum, mut sep, mut n) =
            (f64::INFINITY, f64::NEG_INFINITY, 0.0, 0usize, 0usize);
        for (theta, x, xdot) in samples {
            let f = mesh_force(params, theta, x, xdot);
            min = min.min(f);
            max = max.max(f);
            sum += f;
            if params.backlash > 0.0 && b.f(x) == 0.0 {
                sep += 1;
            }
            n += 1;
        }
        (n > 0).then(|| ForceStats {
            min,
            mean: sum / n as f64,
            max,
            separation_fraction: sep as f64 / n as f64,
            samples: n,
        })
    }
}

/// The scales that turn non-dimensional results into physical ones.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Scales {
    /// Length scale l_c (m).
    pub length_scale: f64,
    /// Mean mesh stiffness k_m (N/m).
    pub mesh_stiffness: f64,
    /// Natural frequency ω_n (rad/s).
    pub omega_n: f64,
    /// Pinion teeth Z1.
    pub pinion_teeth: u32,
    /// Mean mesh force F_m = F̄ k_m l_c (N) of the parameters in use.
    pub mean_force: f64,
}

impl Scales {
    /// Scales of a case with gear data and a length scale (`None` otherwise); F_m from the
    /// F̄ actually used (a `--fbar` override included).
    pub fn new(conversion: Option<&Conversion>, params: &Params) -> Option<Scales> {
        let c = conversion?;
        let lc = c.length_scale?;
        Some(Scales {
            length_scale: lc,
            mesh_stiffness: c.mesh_stiffness,
            omega_n: c.omega_n,
            pinion_teeth: c.pinion_teeth,
            mean_force: params.fbar * c.mesh_stiffness * lc,
        })
    }
    /// x → µm.
    #[inline]
    pub fn micrometres(&self, x: f64) -> f64 {
        x * self.length_scale * 1e6
    }
    /// F / (k_m l_c) → N.
    #[inline]
    pub fn newtons(&self, f: f64) -> f64 {
        f * self.mesh_stiffness * self.length_scale
    }
    /// Pinion rpm for Ω: 60 Ω ω_n / (2π Z1).
    #[inline]
    pub fn rpm(&self, omega: f64) -> f64 {
        60.0 * omega * self.omega_n / (2.0 * PI * self.pinion_teeth as f64)
    }
    /// Mesh frequency (Hz) for Ω: Ω ω_n / 2π (= Z1 rpm / 60).
    #[inline]
    pub fn mesh_hz(&self, omega: f64) -> f64 {
        omega * self.omega_n / (2.0 * PI)
    }
    /// Ω for a pinion speed (rpm).
    #[inline]
    pub fn omega(&self, rpm: f64) -> f64 {
        rpm * 2.0 * PI * self.pinion_teeth as f64 / (60.0 * self.omega_n)
    }
    /// The physical values of one operating point: Ω, the DTE extremes (x), the
    /// non-dimensional force statistics.
    pub fn point(&self, omega: f64, xmin: f64, xmax: f64, force: &ForceStats) -> PhysicalPoint {
        PhysicalPoint {
            rpm: self.rpm(omega),
            mesh_hz: self.mesh_hz(omega),
            dte_amplitude_um: self.micrometres(0.5 * (xmax - xmin)),
            dte_max_um: self.micrometres(xmax),
            dte_min_um: self.micrometres(xmin),
            force_min_n: self.newtons(force.min),
            force_mean_n: self.newtons(force.mean),
            force_max_n: self.newtons(force.max),
            dynamic_factor: (self.mean_force > 0.0)
                .then(|| self.newtons(force.max) / self.mean_force),
            separation_fraction: force.separation_fraction,
        }
    }
}

/// One operating point in physical units (beside the non-dimensional result).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PhysicalPoint {
    /// Pinion speed (rpm).
    pub rpm: f64,
    /// Mesh frequency f_e (Hz).
    pub mesh_hz: f64,
    /// Half peak-to-peak dynamic transmission error (µm).
    pub dte_amplitude_um: f64,
    /// Largest DTE (µm).
    pub dte_max_um: f64,
    /// Smallest DTE (µm).
    pub dte_min_um: f64,
    /// Smallest mesh force (N).
    pub force_min_n: f64,
    /// Mean mesh force (N).
    pub force_mean_n: f64,
    /// Largest mesh force (N).
    pub force_max_n: f64,
    /// Dynamic factor K_v = max F / F_m (absent when the mean force F_m is 0).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dynamic_factor: Option<f64>,
    /// Fraction of the period with the teeth separated.
    pub separation_fraction: f64,
}

/// The stiffness shape in words (four significant figures), for text output.
impl std::fmt::Display for crate::MeshStiffness {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        use crate::MeshStiffness as K;
        match self {
            K::Cosine { kappa, phase } => {
                write!(f, "cosine, κ = {}", sig4(*kappa))?;
                if *phase != 0.0 {
                    write!(f, ", φ = {} rad", sig4(*phase))?;
                }
                Ok(())
            }
            K::Fourier { harmonics } => {
                write!(f, "Fourier series")?;
                for h in harmonics {
                    write!(f, ", κ_{} = {}", h.order, sig4(h.amplitude))?;
                    if h.phase != 0.0 {
                        write!(f, " (φ = {} rad)", sig4(h.phase))?;
                    }
                }
                Ok(())
            }
            K::Rectangular {
                contact_ratio,
                stiffness_ratio,
                phase,
            } => {
                let (lo, hi) = (0..4096).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), i| {
                    let k = self.eval(2.0 * PI * i as f64 / 4096.0);
                    (a.min(k), b.max(k))
                });
                write!(
                    f,
                    "rectangular, contact ratio ε_α = {}, single/double stiffness ratio {} ({} % peak-to-peak)",
                    sig4(*contact_ratio),
                    sig4(*stiffness_ratio),
                    sig4(100.0 * (hi - lo))
                )?;
                if *phase != 0.0 {
                    write!(f, ", φ = {} rad", sig4(*phase))?;
                }
                Ok(())
            }
            K::Tabulated(t) => {
                let (lo, hi) = t.bounds();
                write!(
                    f,
                    "tabulated, {} samples ({} % peak-to-peak), κ_1 = {}",
                    t.values().len(),
                    sig4(100.0 * (hi - lo)),
                    sig4(self.kappa1())
                )
            }
        }
    }
}

/// `x` to `n` significant figures, for text and tables (JSON keeps full precision):
/// plain decimals for 1e-3 ≤ |x| < 1e6, scientific notation otherwise; `-0` prints as `0`.
pub fn sig(x: f64, n: usize) -> String {
    let n = n.max(1);
    if !x.is_finite() {
        return format!("{x}");
    }
    if x == 0.0 {
        return "0".into();
    }
    let e = x.abs().log10().floor() as i32;
    // Rounding can carry into the next decade (9.9996 → 10.00): recompute from the
    // rounded scientific form.
    let s = format!("{:.*e}", n - 1, x);
    let (mant, exp) = s.split_once('e').unwrap_or((&s, "0"));
    let exp: i32 = exp.parse().unwrap_or(e);
    if (-3..6).contains(&exp) {
        let decimals = (n as i32 - 1 - exp).max(0) as usize;
        // Round to n figures first (5040.842 → 5.04e3 → "5040" with 3 figures).
        let rounded: f64 = s.parse().unwrap_or(x);
        let mut t = format!("{:.*}", decimals, rounded);
        if t.starts_with("-0") && t.trim_start_matches(['-', '0', '.']).is_empty() {
            t.remove(0);
        }
        t
    } else {
        format!("{mant}e{exp}")
    }
}

/// Four significant figures (the project's default for text and tables).
pub fn sig4(x: f64) -> String {
    sig(x, 4)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::MeshStiffness;
    use crate::physical::GearData;

    #[test]
    fn sig_formats_four_figures() {
        assert_eq!(sig4(1786.0004), "1786");
        assert_eq!(sig4(0.246966), "0.2470");
        assert_eq!(sig4(2290.054), "2290");
        assert_eq!(sig4(9.99996), "10.00");
        assert_eq!(sig4(-0.000123456), "-1.235e-4");
        assert_eq!(sig4(1.5e7), "1.500e7");
        assert_eq!(sig4(0.0), "0");
        assert_eq!(sig4(17.38221), "17.38");
        assert_eq!(sig(5040.842, 3), "5040");
    }

    /// The spur_19_87 case by hand (docs/theory.md §1, §7): r1 = m Z1 cos α / 2 =
    /// 0.004·19·cos 20°/2 = 0.0357083 m, F_m = 180 / r1 = 5040.84 N,
    /// l_c = F_m / k_m = 5040.84 / 2.9e8 = 17.3822 µm.
    fn spur() -> (Conversion, Params) {
        let g = GearData {
            pinion_teeth: 19,
            gear_teeth: 87,
            module_mm: 4.0,
            pinion_inertia: 2.0e-3,
            gear_inertia: 0.35,
            mesh_stiffness: 2.9e8,
            torque: Some(180.0),
            ..GearData::article()
        };
        let c = g.conversion();
        let p = Params {
            zeta: 0.05,
            stiffness: MeshStiffness::Rectangular {
                contact_ratio: 1.6,
                stiffness_ratio: 0.7727,
                phase: 0.0,
            },
            omega: 0.25,
            fbar: 1.0,
            ste: vec![],
            backlash: 30e-6 / c.length_scale.unwrap(),
        };
        (c, p)
    }

    #[test]
    fn conversions_match_hand_calculation() {
        let (c, p) = spur();
        let s = Scales::new(Some(&c), &p).unwrap();
        let r1 = 0.5 * 0.004 * 19.0 * 20f64.to_radians().cos();
        assert!((r1 - 0.035_708_32).abs() < 1e-8, "{r1}");
        let fm = 180.0 / r1;
        assert!((s.mean_force - fm).abs() < 1e-9 * fm, "{}", s.mean_force);
        assert!((s.length_scale - fm / 2.9e8).abs() < 1e-18);
        // x = 1 is the static deflection, 17.38 µm by hand.
        assert!((s.micrometres(1.0) - 17.3822).abs() < 1e-4);
        // rpm ↔ Hz ↔ Ω: f_e = Z1 rpm / 60 and Ω = 2π f_e / ω_n.
        let rpm = 1786.0;
        let fe = 19.0 * rpm / 60.0;
        let omega = s.omega(rpm);
        assert!((s.mesh_hz(omega) - fe).abs() < 1e-10 * fe);
        assert!((omega - 2.0 * PI * fe / c.omega_n).abs() < 1e-15);
        assert!((s.rpm(omega) - rpm).abs() < 1e-10);
        assert!((c.omega_from_rpm(rpm) - omega).abs() < 1e-15);
        // ω_n = sqrt(k_m / m_e), m_e = I1 I2 / (I1 r2² + I2 r1²): f_n ≈ 2.29 kHz (case file).
        let r2 = 0.5 * 0.004 * 87.0 * 20f64.to_radians().cos();
        let me = 2e-3 * 0.35 / (2e-3 * r2 * r2 + 0.35 * r1 * r1);
        let fn_hz = (2.9e8 / me).sqrt() / (2.0 * PI);
        assert!((c.natural_hz() - fn_hz).abs() < 1e-9 * fn_hz);
        assert!((fn_hz - 2290.0).abs() < 1.0, "{fn_hz}");
    }

    #[test]
    fn mesh_force_and_dynamic_factor_by_hand() {
        let (c, p) = spur();
        let s = Scales::new(Some(&c), &p).unwrap();
        let b = p.backlash;
        // Rectangular levels by hand: k_d = 1/((ε−1) + r(2−ε)) = 1/(0.6 + 0.4·0.7727),
        // k_s = 0.7727 k_d; θ = 0 is double contact, θ = π single contact.
        let kd = 1.0 / (0.6 + 0.4 * 0.7727);
        let ks = 0.7727 * kd;
        // In contact at x = b + 2 (2 l_c beyond the flank), x' = 0.3, double contact:
        // F/(k_m l_c) = k_d · 2 + 2·0.05·0.3.
        let f1 = mesh_force(&p, 0.0, b + 2.0, 0.3);
        assert!((f1 - (kd * 2.0 + 0.03)).abs() < 1e-14, "{f1}");
        // Separated: no force, whatever x'.
        assert_eq!(mesh_force(&p, 0.0, 0.5 * b, 5.0), 0.0);
        // Back flank: x = −b − 1, single contact: −k_s.
        assert!((mesh_force(&p, PI, -b - 1.0, 0.0) + ks).abs() < 1e-14);
        // Four samples: 2 in contact (forces k_d·2, k_s·0.5), 2 separated.
        let st = ForceStats::from_samples(
            &p,
            [
                (0.0, b + 2.0, 0.0),
                (PI, b + 0.5, 0.0),
                (PI, 0.0, 1.0),
                (0.0, -0.5 * b, -1.0),
            ],
        )
        .unwrap();
        assert_eq!(st.samples, 4);
        assert!((st.max - 2.0 * kd).abs() < 1e-14);
        assert_eq!(st.min, 0.0);
        assert!((st.mean - (2.0 * kd + 0.5 * ks) / 4.0).abs() < 1e-14);
        assert_eq!(st.separation_fraction, 0.5);
        // K_v = max F / F_m with F_m = F̄ k_m l_c = 5040.84 N: here F̄ = 1, so K_v = 2 k_d.
        let pt = s.point(0.25, -0.5 * b, b + 2.0, &st);
        let kv = pt.dynamic_factor.unwrap();
        assert!((kv - 2.0 * kd).abs() < 1e-12, "{kv}");
        assert!((pt.force_max_n - 2.0 * kd * 5040.842).abs() < 0.01 * kd);
        // DTE in µm: (b + 2) l_c.
        assert!((pt.dte_max_um - (30.0 + 2.0 * 17.38221)).abs() < 1e-3);
        assert!((pt.rpm - c.rpm_from_omega(0.25)).abs() < 1e-9);
    }

    #[test]
    fn no_scales_without_length_scale() {
        let c = GearData::article().conversion();
        assert!(Scales::new(Some(&c), &Params::article_baseline()).is_none());
        assert!(Scales::new(None, &Params::article_baseline()).is_none());
    }
}
