//! The single-tooth-pair stiffness per unit face width c(s) along the path of contact.
//!
//! Model: ISO 6336-1 (method B) c′, distributed along the path with a stated shape. ISO gives
//! the single stiffness c′ (the stiffness of one pair in the single-contact zone) and the
//! mesh stiffness c_γα = c′ (0.75 ε_α + 0.25), but no shape. strutt uses the shape that
//! reproduces that mean exactly:
//!
//! ```text
//! z_n   = z / (cos² β_b cos β)                           virtual numbers of teeth
//! q′    = C1 + C2/z_n1 + … (ISO 6336-1 regression)     c′_th = 1/q′
//! c′    = c′_th C_M C_R C_B cos β · (E/E_st) · f_w       E = 2E1E2/(E1+E2), E_st = 206 GPa
//! f_w   = (F_t/b / 100 N/mm)^0.25 below 100 N/mm, else 1   (F_t = W cos α_t, the case's load)
//! L_d   = g_α − p_bt = (ε_α − 1) p_bt                     (length of each double-contact zone)
//! c(s)  = c′ [R + (1 − R) min(1, s/L_d, (g_α − s)/L_d)],   R = 0.75
//! (1/p_bt) ∫₀^{g_α} c ds = c′ [ε_α − (1 − R)(ε_α − 1)] = c′ (0.75 ε_α + 0.25) = c_γα
//! ```
//!
//! For a spur pair the entering and the leaving pair add to c′ (1 + R) = 1.75 c′ at every
//! point of double contact, so the unmodified k(θ) is the rectangular wave with the single/
//! double ratio 1/1.75 and ISO's mean. The shape needs ε_α ≤ 2 (the end ramps meet in the
//! middle). Why this model: it keeps the mesh's mean stiffness equal to the ISO 6336 value the
//! project already uses for k_m (with ISO's correction C_M = 0.8 of theory to measurement and
//! its line-load dependence, which a theoretical compliance model — Weber/Banaschek bending,
//! shear and foundation in series with Hertz — lacks and overestimates by about that much),
//! and it costs nothing per slice. Its limit: the shape along the path is strutt's choice,
//! not the standard's.
//!
//! `constant`: c(s) = c_γα / ε_α everywhere (same mean); then k(θ) is c times the total
//! contact-line length projected on the face, the classic check.

use crate::geometry::Geometry;
use crate::input::{E_STEEL_GPA, MeshInput, PairModel};
use serde::Serialize;
use strutt_model::ModelError;
use strutt_model::iso6336::{basic_rack_factor, q_prime};

/// R = c(end of path) / c′ of the ISO shape.
pub const END_RATIO: f64 = 0.75;
/// ISO 6336-1's line load (N/mm) above which the line-load factor is 1.
pub const ISO_LINE_LOAD_N_PER_MM: f64 = 100.0;
/// ISO 6336-1's ratio c_γβ / c_γα (the stiffness for the face load factor, shown beside).
pub const C_GAMMA_BETA_RATIO: f64 = 0.85;

/// The pair stiffness at one load, with ISO's intermediates (N/(mm µm) unless stated).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PairStiffness {
    /// The model.
    pub model: PairModel,
    /// Virtual numbers of teeth z_n.
    pub virtual_teeth: [f64; 2],
    /// q′ (mm µm/N).
    pub q_prime: f64,
    /// c′_th = 1/q′.
    pub c_th: f64,
    /// Basic-rack factor C_B.
    pub c_b: f64,
    /// E / E_st.
    pub material_factor: f64,
    /// Tangential line load F_t/b (N/mm) at the reference circle.
    pub line_load_n_per_mm: f64,
    /// Line-load factor f_w.
    pub load_factor: f64,
    /// Single stiffness c′.
    pub c_prime: f64,
    /// ISO mesh stiffness c_γα = c′ (0.75 ε_α + 0.25).
    pub c_gamma_alpha: f64,
    /// ISO c_γβ = 0.85 c_γα (not the mean mesh stiffness; for comparison only).
    pub c_gamma_beta: f64,
    /// Path of contact g_α (mm).
    path_mm: f64,
    /// Double-contact length L_d (mm).
    ramp_mm: f64,
    /// ε_α.
    eps_alpha: f64,
}

impl PairStiffness {
    /// The pair stiffness of `input` on `geom` at the transmitted force `load_n` (N, along
    /// the transverse line of action).
    pub fn new(
        input: &MeshInput,
        geom: &Geometry,
        load_n: f64,
        field: &str,
    ) -> Result<PairStiffness, ModelError> {
        let [x1, x2] = input.profile_shift;
        if x1 < x2 || !(-0.5..=2.0).contains(&(x1 + x2)) {
            return Err(ModelError::OutOfRange {
                field: format!("{field}.profile_shift"),
                value: format!("[{x1}, {x2}]"),
                allowed: "x1 ≥ x2 and −0.5 ≤ x1 + x2 ≤ 2 (range of the ISO 6336-1 q′ regression)"
                    .into(),
            });
        }
        if input.stiffness_model == PairModel::Iso6336 && geom.eps_alpha > 2.0 {
            return Err(ModelError::range(
                format!("{field}.stiffness_model"),
                geom.eps_alpha,
                "\"iso6336\" for ε_α ≤ 2 only (its end ramps span the double-contact zones); \
                 use stiffness_model = \"constant\" for this pair (value: its ε_α)",
            ));
        }
        let beta = geom.helix_angle_deg.to_radians();
        let beta_b = geom.base_helix_angle_deg.to_radians();
        // z_n = z / (cos² β_b cos β).
        let zn = geom
            .teeth
            .map(|z| f64::from(z) / (beta_b.cos().powi(2) * beta.cos()));
        let q = q_prime(zn, input.profile_shift);
        let c_th = 1.0 / q;
        let c_b = basic_rack_factor(input.dedendum, input.pressure_angle_deg);
        let [e1, e2] = input.youngs_modulus_gpa;
        // E = 2 E1 E2 / (E1 + E2), relative to steel.
        let material_factor = 2.0 * e1 * e2 / (e1 + e2) / E_STEEL_GPA;
        // F_t = W cos α_t (tangential force at the reference circle), per unit face width.
        let w = load_n * geom.alpha_t().cos() / geom.face_width_mm;
        let load_factor = if input.line_load_factor && w < ISO_LINE_LOAD_N_PER_MM {
            (w / ISO_LINE_LOAD_N_PER_MM).powf(0.25)
        } else {
            1.0
        };
        let c_prime =
            c_th * input.c_m * input.c_r * c_b * beta.cos() * material_factor * load_factor;
        let c_ga = c_prime * (0.75 * geom.eps_alpha + 0.25);
        Ok(PairStiffness {
            model: input.stiffness_model,
            virtual_teeth: zn,
            q_prime: q,
            c_th,
            c_b,
            material_factor,
            line_load_n_per_mm: w,
            load_factor,
            c_prime,
            c_gamma_alpha: c_ga,
            c_gamma_beta: C_GAMMA_BETA_RATIO * c_ga,
            path_mm: geom.path_of_contact_mm,
            ramp_mm: geom.path_of_contact_mm - geom.base_pitch_mm,
            eps_alpha: geom.eps_alpha,
        })
    }

    /// c(s) (N/(mm µm)) at the path coordinate s ∈ [0, g_α] (see the module doc).
    #[inline]
    pub fn at(&self, s: f64) -> f64 {
        match self.model {
            // c_γα / ε_α, ε_α = g_α / p_bt.
            PairModel::Constant => self.c_gamma_alpha / self.eps_alpha,
            PairModel::Iso6336 => {
                let u = (s / self.ramp_mm)
                    .min((self.path_mm - s) / self.ramp_mm)
                    .clamp(0.0, 1.0);
                self.c_prime * (END_RATIO + (1.0 - END_RATIO) * u)
            }
        }
    }
}
