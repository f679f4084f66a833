//! Mean mesh stiffness of a spur pair from its geometry, ISO 6336-1 (method B).
//!
//! ```text
//! q′    = C1 + C2/z_n1 + C3/z_n2 + C4 x1 + C5 x1/z_n1 + C6 x2 + C7 x2/z_n2 + C8 x1² + C9 x2²
//!         (mm µm / N; z_n = z for spur gears)
//!         C1…C9 = 0.04723, 0.15551, 0.25791, −0.00635, −0.11654, −0.00193, −0.24188,
//!                 0.00529, 0.00182
//! c′_th = 1 / q′                                        theoretical single-tooth stiffness
//! C_B   = [1 + 0.5 (1.2 − h_fP/m)] [1 − 0.02 (20° − α)]  basic-rack factor
//! c′    = c′_th C_M C_R C_B cos β                        single-tooth stiffness (β = 0, spur)
//!         × (F_t/b / 100)^0.25 when the line load F_t/b < 100 N/mm
//! c_γα  = c′ (0.75 ε_α + 0.25)                           mesh stiffness (mean over a mesh cycle)
//! k_m   = c_γα b                                         (N/(mm µm) × mm = 10⁶ N/m)
//! ```
//!
//! C_M = 0.8 (theoretical vs measured), C_R = 1 for solid gear blanks. The regression for q′
//! holds for x1 ≥ x2 and −0.5 ≤ x1 + x2 ≤ 2 (ISO 6336-1); outside it the method is refused.
//! The transverse contact ratio ε_α, when not given, is the geometric one of the pair on its
//! working centre distance (tip radii r + m(h_aP/m + x), no tip shortening):
//! inv α_w = inv α + 2 tan α (x1 + x2)/(z1 + z2),
//! ε_α = [√(r_a1² − r_b1²) + √(r_a2² − r_b2²) − a_w sin α_w] / (π m cos α).

use crate::error::{ModelError, check};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// The regression coefficients C1…C9 of q′ (ISO 6336-1, method B).
pub const C: [f64; 9] = [
    0.04723, 0.15551, 0.25791, -0.00635, -0.11654, -0.00193, -0.24188, 0.00529, 0.00182,
];

/// `[gear.iso6336]`: what the ISO 6336-1 stiffness needs beyond the teeth and the module.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Iso6336Input {
    /// Face width b (mm).
    pub face_width_mm: f64,
    /// Profile-shift coefficients [x1, x2] (default [0, 0]).
    #[serde(default)]
    pub profile_shift: [f64; 2],
    /// Correction factor C_M (default 0.8).
    #[serde(default = "default_cm")]
    pub c_m: f64,
    /// Gear-blank factor C_R (default 1: solid blanks).
    #[serde(default = "one")]
    pub c_r: f64,
    /// Basic-rack dedendum h_fP / m (default 1.25).
    #[serde(default = "default_dedendum")]
    pub dedendum: f64,
    /// Basic-rack addendum h_aP / m for the geometric contact ratio (default 1).
    #[serde(default = "one")]
    pub addendum: f64,
}

fn default_cm() -> f64 {
    0.8
}
fn one() -> f64 {
    1.0
}
fn default_dedendum() -> f64 {
    1.25
}

/// The ISO 6336-1 stiffness of a pair, with its intermediate values.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Iso6336Stiffness {
    /// q′ (mm µm / N).
    pub q_prime: f64,
    /// c′_th = 1/q′ (N/(mm µm)).
    pub c_th: f64,
    /// Basic-rack factor C_B.
    pub c_b: f64,
    /// Line-load factor (F_t/b / 100)^0.25, 1 above 100 N/mm or without a load.
    pub load_factor: f64,
    /// Single-tooth stiffness c′ (N/(mm µm)).
    pub c_prime: f64,
    /// Transverse contact ratio ε_α used.
    pub contact_ratio: f64,
    /// Mesh stiffness c_γα (N/(mm µm)).
    pub c_gamma_alpha: f64,
    /// Mean mesh stiffness k_m = c_γα b (N/m).
    pub mesh_stiffness: f64,
    /// Single-tooth-pair stiffness c′ b (N/m).
    pub single_tooth_stiffness: f64,
}

/// inv α = tan α − α.
fn involute(a: f64) -> f64 {
    a.tan() - a
}

/// α with inv α = v (Newton from α = (3v)^(1/3), converges for 0 < v < 1).
fn inverse_involute(v: f64) -> f64 {
    let mut a = (3.0 * v).cbrt().min(1.4);
    for _ in 0..60 {
        let t = a.tan();
        let f = t - a - v;
        let d = t * t; // d/dα (tan α − α) = tan² α
        let step = f / d;
        a -= step;
        if step.abs() < 1e-15 {
            break;
        }
    }
    a
}

/// q′ (mm µm / N) of ISO 6336-1 method B for the virtual numbers of teeth z_n and the
/// profile-shift coefficients x (z_n = z for spur gears; z / (cos² β_b cos β) for helical
/// ones, which strutt's spur model does not use but the standard's worked examples do).
pub fn q_prime(zn: [f64; 2], x: [f64; 2]) -> f64 {
    let [zn1, zn2] = zn;
    let [x1, x2] = x;
    C[0] + C[1] / zn1
        + C[2] / zn2
        + C[3] * x1
        + C[4] * x1 / zn1
        + C[5] * x2
        + C[6] * x2 / zn2
        + C[7] * x1 * x1
        + C[8] * x2 * x2
}

/// The basic-rack factor C_B = [1 + 0.5 (1.2 − h_fP/m)] [1 − 0.02 (20° − α)] for the
/// dedendum h_fP/m and the (normal) pressure angle α in degrees.
pub fn basic_rack_factor(dedendum: f64, alpha_deg: f64) -> f64 {
    (1.0 + 0.5 * (1.2 - dedendum)) * (1.0 - 0.02 * (20.0 - alpha_deg))
}

/// The geometric transverse contact ratio of a spur pair (see the module doc).
pub fn contact_ratio(
    z: [u32; 2],
    module_mm: f64,
    alpha_deg: f64,
    x: [f64; 2],
    addendum: f64,
) -> f64 {
    let m = module_mm;
    let a = alpha_deg.to_radians();
    let (z1, z2) = (z[0] as f64, z[1] as f64);
    let aw = inverse_involute(involute(a) + 2.0 * a.tan() * (x[0] + x[1]) / (z1 + z2));
    let a0 = 0.5 * m * (z1 + z2);
    let a_w = a0 * a.cos() / aw.cos();
    let (r1, r2) = (0.5 * m * z1, 0.5 * m * z2);
    let (rb1, rb2) = (r1 * a.cos(), r2 * a.cos());
    let (ra1, ra2) = (r1 + m * (addendum + x[0]), r2 + m * (addendum + x[1]));
    ((ra1 * ra1 - rb1 * rb1).sqrt() + (ra2 * ra2 - rb2 * rb2).sqrt() - a_w * aw.sin())
        / (PI * m * a.cos())
}

impl Iso6336Input {
    /// Validate (`field` is the key path, e.g. `gear.iso6336`).
    pub fn validate(&self, field: &str) -> Result<(), ModelError> {
        check::positive(&format!("{field}.face_width_mm"), self.face_width_mm)?;
        let [x1, x2] = self.profile_shift;
        check::finite(&format!("{field}.profile_shift[0]"), x1)?;
        check::finite(&format!("{field}.profile_shift[1]"), x2)?;
        if x1 < x2 || !(-0.5..=2.0).contains(&(x1 + x2)) {
            return Err(ModelError::OutOfRange {
                field: format!("{field}.profile_shift"),
                value: format!("[{x1}, {x2}]"),
                allowed: "x1 ≥ x2 and −0.5 ≤ x1 + x2 ≤ 2 (range of the ISO 6336-1 q′ regression)"
                    .into(),
            });
        }
        check::in_left_open(&format!("{field}.c_m"), self.c_m, 0.0, 1.0)?;
        check::in_left_open(&format!("{field}.c_r"), self.c_r, 0.0, 1.0)?;
        check::positive(&format!("{field}.dedendum"), self.dedendum)?;
        check::positive(&format!("{field}.addendum"), self.addendum)?;
        Ok(())
    }

    /// The stiffness of the pair Z1/Z2, module m (mm), pressure angle α (°); `contact_ratio`
    /// ε_α if known (else geometric), `line_load` F_t/b (N/mm) if known.
    pub fn stiffness(
        &self,
        z: [u32; 2],
        module_mm: f64,
        alpha_deg: f64,
        contact_ratio_given: Option<f64>,
        line_load: Option<f64>,
    ) -> Iso6336Stiffness {
        // Spur gears: the virtual numbers of teeth are the numbers of teeth, cos β = 1.
        let q = q_prime([z[0] as f64, z[1] as f64], self.profile_shift);
        let c_th = 1.0 / q;
        let c_b = basic_rack_factor(self.dedendum, alpha_deg);
        let load_factor = match line_load {
            Some(w) if w < 100.0 => (w / 100.0).powf(0.25),
            _ => 1.0,
        };
        let c_prime = c_th * self.c_m * self.c_r * c_b * load_factor;
        let eps = contact_ratio_given.unwrap_or_else(|| {
            contact_ratio(z, module_mm, alpha_deg, self.profile_shift, self.addendum)
        });
        let c_ga = c_prime * (0.75 * eps + 0.25);
        Iso6336Stiffness {
            q_prime: q,
            c_th,
            c_b,
            load_factor,
            c_prime,
            contact_ratio: eps,
            c_gamma_alpha: c_ga,
            mesh_stiffness: c_ga * self.face_width_mm * 1e6,
            single_tooth_stiffness: c_prime * self.face_width_mm * 1e6,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input(b: f64) -> Iso6336Input {
        Iso6336Input {
            face_width_mm: b,
            profile_shift: [0.0, 0.0],
            c_m: 0.8,
            c_r: 1.0,
            dedendum: 1.25,
            addendum: 1.0,
        }
    }

    /// Hand calculation for the spur_19_87 pair (19/87, m = 4 mm, α = 20°, b = 15 mm,
    /// x = 0, ε_α = 1.6): q′ = 0.04723 + 0.15551/19 + 0.25791/87 = 0.0583792 mm µm/N,
    /// c′_th = 17.1294, C_B = 1 + 0.5 (1.2 − 1.25) = 0.975, c′ = 17.1294 · 0.8 · 0.975 =
    /// 13.3609 N/(mm µm), c_γα = 13.3609 · (0.75 · 1.6 + 0.25) = 19.3733 N/(mm µm),
    /// k_m = 19.3733 · 15 · 1e6 = 2.9060e8 N/m. The ISO 6336-1 approximate values for
    /// solid steel spur gears, c′ ≈ 14 and c_γα ≈ 20 N/(mm µm), are within 5 % of these.
    #[test]
    fn spur_19_87_by_hand() {
        let s = input(15.0).stiffness([19, 87], 4.0, 20.0, Some(1.6), None);
        let q = 0.04723 + 0.15551 / 19.0 + 0.25791 / 87.0;
        assert!((s.q_prime - q).abs() < 1e-15);
        assert!((q - 0.058_379_2).abs() < 1e-7, "{q}");
        assert!((s.c_b - 0.975).abs() < 1e-15);
        assert!((s.c_prime - 13.3609).abs() < 1e-4, "{}", s.c_prime);
        assert!(
            (s.c_gamma_alpha - 19.3733).abs() < 1e-4,
            "{}",
            s.c_gamma_alpha
        );
        assert!(
            (s.mesh_stiffness - 2.9060e8).abs() < 1e4,
            "{}",
            s.mesh_stiffness
        );
        assert!((s.c_prime / 14.0 - 1.0).abs() < 0.05);
        assert!((s.c_gamma_alpha / 20.0 - 1.0).abs() < 0.05);
        assert_eq!(s.load_factor, 1.0);
        // Light line load 50 N/mm: factor (0.5)^0.25.
        let l = input(15.0).stiffness([19, 87], 4.0, 20.0, Some(1.6), Some(50.0));
        assert!((l.c_prime / s.c_prime - 0.5f64.powf(0.25)).abs() < 1e-14);
    }

    /// ε_α of 19/87, m = 4, α = 20°, x = 0 by hand: r_a = 42, 178 mm; r_b = 35.7083,
    /// 163.5065 mm; √(42² − 35.7083²) = 22.1117, √(178² − 163.5065²) = 70.3547,
    /// a sin α = 212 · 0.342020 = 72.5083; ε_α = 19.9581 / (π · 4 · cos 20°) = 1.6901.
    #[test]
    fn geometric_contact_ratio_by_hand() {
        let e = contact_ratio([19, 87], 4.0, 20.0, [0.0, 0.0], 1.0);
        assert!((e - 1.6901).abs() < 1e-4, "{e}");
        // inv/inverse involute round trip, and x1 + x2 = 0 keeps a_w = a.
        let a = 0.4;
        assert!((inverse_involute(involute(a)) - a).abs() < 1e-13);
        let e2 = contact_ratio([19, 87], 4.0, 20.0, [0.3, -0.3], 1.0);
        assert!(e2.is_finite() && (e2 - e).abs() < 0.1);
    }

    /// ε_α of a profile-shifted pair against an independent implementation of the same
    /// geometry (ISO 21771 / DIN 3960 as coded in the open-source `din3990` Python package,
    /// its test case 1): 19/104, m = 4 mm, α = 20°, x = (0.5, 0.15), no tip shortening
    /// (k = 0): ε_α = 1.5363235945832296 (its α_wt = 21.531902292465457°, a_w = 248.506843355171
    /// mm, d_a = 88, 425.2 mm). Both are the same closed form evaluated in f64, so they must
    /// agree to rounding (1e-12; the inverse involute is iterated to 1e-15 in α).
    #[test]
    fn profile_shifted_contact_ratio_matches_an_independent_implementation() {
        let e = contact_ratio([19, 104], 4.0, 20.0, [0.5, 0.15], 1.0);
        assert!((e - 1.536_323_594_583_229_6).abs() < 1e-12, "{e}");
        let inv = |a: f64| a.tan() - a;
        let a = 20f64.to_radians();
        let aw = inverse_involute(inv(a) + 2.0 * a.tan() * 0.65 / 123.0);
        assert!((aw.to_degrees() - 21.531_902_292_465_457).abs() < 1e-10);
    }

    /// The standard's worked example: ISO/TR 6336-30:2017, example 1 (single helical
    /// carburised pair: z = 17/103, m_n = 8 mm, α_n = 20°, β = 15.8°, x = 0.145/0, basic
    /// rack h_fP = 1.4 m_n, solid blanks, C_M = 0.8, line load above 100 N/mm), whose
    /// published values we take as transcribed with the example's inputs in the open-source
    /// MATLAB class `MATISO_6336` (`example_01`): c′_th = 17.85584, c′ = 12.37047,
    /// c_γα = 17.46485 N/(mm µm), z_n = 18.905 / 114.543. The example is helical, so the
    /// chain is evaluated with its virtual numbers of teeth z_n = z / (cos² β_b cos β) and
    /// c′ = c′_th C_M C_R C_B cos β; the regression and C_B are the ones `stiffness` uses.
    /// Tolerance 1e-6 relative: the published values carry seven significant figures
    /// (half a unit of the last is 3e-7 of c′_th). c_γα = c′ (0.75 ε_α + 0.25) needs the
    /// example's ε_α, which the transcription does not give; the geometric ε_α at a_w = 500 mm
    /// without tip shortening (1.54934) reproduces the published c_γα to 1.3e-4, and the ε_α the
    /// published c_γα / c′ implies (1.54909) lies 0.016 % below it — the example's tip
    /// diameters are not available to us, so that last step is checked to 1e-3 only.
    #[test]
    fn iso_tr_6336_30_example_1() {
        let (alpha_n, beta) = (20f64.to_radians(), 15.8f64.to_radians());
        let alpha_t = (alpha_n.tan() / beta.cos()).atan();
        let beta_b = (beta.tan() * alpha_t.cos()).atan();
        let zn = [17.0, 103.0].map(|z| z / (beta_b.cos().powi(2) * beta.cos()));
        assert!(
            (zn[0] - 18.905).abs() < 5e-4 && (zn[1] - 114.543).abs() < 5e-4,
            "{zn:?}"
        );
        let c_th = 1.0 / q_prime(zn, [0.145, 0.0]);
        assert!((c_th / 17.85584 - 1.0).abs() < 1e-6, "c′_th {c_th}");
        let c_b = basic_rack_factor(1.4, 20.0);
        assert!((c_b - 0.9).abs() < 1e-15);
        let c_prime = c_th * 0.8 * 1.0 * c_b * beta.cos();
        assert!((c_prime / 12.37047 - 1.0).abs() < 1e-6, "c′ {c_prime}");
        // Transverse geometry at a_w = 500 mm, tips d + 2 m_n (1 + x).
        let m_t = 8.0 / beta.cos();
        let inv = |a: f64| a.tan() - a;
        let a0 = 0.5 * m_t * 120.0;
        let alpha_wt = (a0 * alpha_t.cos() / 500.0).acos();
        let r = [17.0, 103.0].map(|z| 0.5 * m_t * z);
        let rb = r.map(|r| r * alpha_t.cos());
        let ra = [r[0] + 8.0 * 1.145, r[1] + 8.0];
        let eps = ((ra[0] * ra[0] - rb[0] * rb[0]).sqrt() + (ra[1] * ra[1] - rb[1] * rb[1]).sqrt()
            - 500.0 * alpha_wt.sin())
            / (PI * m_t * alpha_t.cos());
        // The working angle from the profile shift agrees with the given centre distance.
        let aw_shift = inverse_involute(inv(alpha_t) + 2.0 * alpha_n.tan() * 0.145 / 120.0);
        assert!((a0 * alpha_t.cos() / aw_shift.cos() - 500.0).abs() < 0.01);
        let c_ga = c_prime * (0.75 * eps + 0.25);
        assert!(
            (c_ga / 17.46485 - 1.0).abs() < 1e-3,
            "c_γα {c_ga} (ε_α {eps})"
        );
    }

    #[test]
    fn out_of_regression_range_is_refused() {
        let mut i = input(15.0);
        i.profile_shift = [0.0, 0.5];
        let e = i.validate("gear.iso6336").unwrap_err();
        assert!(e.to_string().contains("gear.iso6336.profile_shift"), "{e}");
        i.profile_shift = [0.0, 0.0];
        i.face_width_mm = 0.0;
        assert!(i.validate("gear.iso6336").is_err());
    }
}
