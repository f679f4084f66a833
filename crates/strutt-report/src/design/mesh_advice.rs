//! The design report's answer to the source article's mesh advice for the case's own gear
//! pair: "using helical gears instead of spur gears … provides more overlapping teeth
//! contact" and "tip and root relief can optimize the load sharing", evaluated with the
//! slice model (strutt-mesh) at the case's load, spur and helical, with and without relief,
//! side by side.
//!
//! The four variants of the case's `[mesh]` design, everything else as written:
//!
//! ```text
//! spur:     β = 0
//! helical:  β of the case if it is helical, else β* = asin(π m_n / b) (ε_β = 1: the face
//!           overlap that makes the contact-line length constant), capped at MAX_ADVICE_HELIX_DEG
//! without relief: tip and root relief removed on both gears (crowning and end relief kept)
//! with relief:    the case's tip/root reliefs if it has any; else the classic long linear tip
//!                 relief on both gears, C_a = W / (c′ b) (the deflection of one tooth pair
//!                 at the load, ISO c′ of that variant), L_a = (ε_α − 1) p_bt
//! ```
//!
//! and the case as designed. Per variant: ε_α, ε_β, ε_γ, k̄, Δk_pp, κ_1, κ_2, loaded TE
//! peak-to-peak and its first harmonic, largest line load. Pitch and profile errors (the
//! article's third advice) are not in the slice model: the design is the ideal flank.

use crate::doc::Doc;
use crate::error::ReportError;
use serde::Serialize;
use strutt_mesh::{Mesh, MeshError, MeshInput, MeshResult, Relief, ReliefShape};
use strutt_model::view::sig4;
use strutt_plot::{Chart, LegendPosition, LineChart, LineStyle, Series};

/// Largest helix angle the helical variant takes when the case is spur (degrees).
pub const MAX_ADVICE_HELIX_DEG: f64 = 30.0;
/// Helix angle of the helical variant when ε_β = 1 would need more than the cap (degrees).
pub const FALLBACK_HELIX_DEG: f64 = 20.0;

/// One variant of the advice table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AdviceVariant {
    /// Label ("spur, no relief", …).
    pub label: String,
    /// β (degrees).
    pub helix_angle_deg: f64,
    /// Tip-relief amount on the pinion (µm; 0 without).
    pub tip_relief_um: f64,
    /// Tip-relief length (mm; 0 without).
    pub tip_relief_length_mm: f64,
    /// ε_α, ε_β, ε_γ.
    pub contact_ratios: [f64; 3],
    /// k̄ (N/m).
    pub mean_stiffness_n_per_m: f64,
    /// Δk_pp (%).
    pub variation_pp_percent: f64,
    /// κ_1, κ_2.
    pub kappa: [f64; 2],
    /// Loaded TE peak-to-peak (µm).
    pub te_pp_um: f64,
    /// First loaded-TE harmonic (µm).
    pub te_first_harmonic_um: f64,
    /// Largest line load (N/mm).
    pub max_line_load_n_per_mm: f64,
    /// TE(θ) loaded (µm) over one cycle, for the chart.
    #[serde(skip)]
    pub te_um: Vec<f64>,
    /// k(θ)/k̄ over one cycle, for the chart.
    #[serde(skip)]
    pub shape: Vec<f64>,
}

/// The mesh-advice section's data.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MeshAdvice {
    /// Transmitted force W (N).
    pub load_n: f64,
    /// The case as designed, then spur/helical × without/with relief.
    pub variants: Vec<AdviceVariant>,
    /// Whether the relief of the "with relief" variants is the case's own (else sized).
    pub relief_from_case: bool,
    /// How the helical variant's β was chosen.
    pub helix_rule: String,
}

fn solve(input: &MeshInput) -> Result<MeshResult, ReportError> {
    let mesh = Mesh::new(input, "mesh")?;
    mesh.solve().map_err(|e| match e {
        MeshError::Input(m) => ReportError::Input(m.to_string()),
        MeshError::Numerical(s) => ReportError::Numerical(format!("mesh advice: {s}")),
    })
}

fn variant(label: &str, input: &MeshInput) -> Result<AdviceVariant, ReportError> {
    let r = solve(input)?;
    let g = &r.geometry;
    let kappa = |j: u32| {
        r.stiffness_harmonics
            .iter()
            .find(|h| h.order == j)
            .map_or(0.0, |h| h.amplitude)
    };
    let tip = input.pinion.tip_relief.or(input.gear.tip_relief);
    Ok(AdviceVariant {
        label: label.into(),
        helix_angle_deg: input.helix_angle_deg,
        tip_relief_um: tip.map_or(0.0, |t| t.amount_um),
        tip_relief_length_mm: tip.map_or(0.0, |t| t.length_mm),
        contact_ratios: [g.eps_alpha, g.eps_beta, g.eps_gamma],
        mean_stiffness_n_per_m: r.summary.mean_stiffness_n_per_m,
        variation_pp_percent: r.summary.variation_pp_percent,
        kappa: [kappa(1), kappa(2)],
        te_pp_um: r.summary.te_pp_loaded_um,
        te_first_harmonic_um: r.te_harmonics_um.first().map_or(0.0, |h| h.amplitude),
        max_line_load_n_per_mm: r.summary.max_line_load_n_per_mm,
        te_um: r.te_loaded_um.clone(),
        shape: r
            .stiffness_n_per_m
            .iter()
            .map(|k| k / r.summary.mean_stiffness_n_per_m)
            .collect(),
    })
}

/// The advice for the design `input` (a `[mesh]` table, key path `mesh`).
pub fn mesh_advice(input: &MeshInput) -> Result<MeshAdvice, ReportError> {
    let base = Mesh::new(input, "mesh")?;
    let w = base.load_n;
    let (helix, helix_rule) = if input.helix_angle_deg > 0.0 {
        (input.helix_angle_deg, "the case's".to_string())
    } else {
        // ε_β = b sin β / (π m_n) = 1.
        let s = std::f64::consts::PI * input.module_mm / input.face_width_mm;
        if s < MAX_ADVICE_HELIX_DEG.to_radians().sin() {
            (
                s.asin().to_degrees(),
                "ε_β = 1, the face overlap that keeps the contact-line length constant".into(),
            )
        } else {
            let need = if s < 1.0 {
                format!("{}°", sig4(s.asin().to_degrees()))
            } else {
                "more than 90°".into()
            };
            (
                FALLBACK_HELIX_DEG,
                format!(
                    "ε_β = 1 would need β = {need} at this face width, beyond {MAX_ADVICE_HELIX_DEG}°: a common {FALLBACK_HELIX_DEG}° instead"
                ),
            )
        }
    };
    let relief_from_case = [&input.pinion, &input.gear]
        .iter()
        .any(|f| f.tip_relief.is_some() || f.root_relief.is_some());
    let mut out = vec![variant("as designed", input)?];
    for (kind, beta) in [("spur", 0.0), ("helical", helix)] {
        let mut bare = input.clone();
        bare.helix_angle_deg = beta;
        for f in [&mut bare.pinion, &mut bare.gear] {
            f.tip_relief = None;
            f.root_relief = None;
        }
        out.push(variant(&format!("{kind}, no relief"), &bare)?);
        let mut with = input.clone();
        with.helix_angle_deg = beta;
        if !relief_from_case {
            let m = Mesh::new(&bare, "mesh")?;
            let g = &m.geometry;
            let c = m.pair_stiffness(w)?;
            // C_a = W / (c′ b): the deflection of one tooth pair at the load (µm).
            let relief = Relief {
                amount_um: w / (c.c_prime * input.face_width_mm),
                length_mm: g.path_of_contact_mm - g.base_pitch_mm,
                shape: ReliefShape::Linear,
            };
            with.pinion.tip_relief = Some(relief);
            with.gear.tip_relief = Some(relief);
        }
        out.push(variant(&format!("{kind}, with relief"), &with)?);
    }
    Ok(MeshAdvice {
        load_n: w,
        variants: out,
        relief_from_case,
        helix_rule,
    })
}

fn pct(a: f64, b: f64) -> String {
    format!("{} %", sig4(100.0 * (b / a - 1.0)))
}

/// Append the section to `doc` (heading level 2) with the figure stems `mesh_advice_te` and
/// `mesh_advice_k`.
pub fn append(doc: &mut Doc, a: &MeshAdvice) {
    doc.h(2, "Mesh advice: spur vs helical, with and without relief");
    doc.p(format!(
        "The article's advice on the mesh excitation, evaluated for this case's gear pair with the slice model (thin slices across the face, ISO 6336-1 c′ shaped along the path of contact, exact load sharing) at its load W = {} N along the line of action. Spur: β = 0; helical: β = {}° ({}); without relief: tip and root reliefs removed; with relief: {}.",
        sig4(a.load_n),
        sig4(a.variants[3].helix_angle_deg),
        a.helix_rule,
        if a.relief_from_case {
            "the case's own reliefs".to_string()
        } else {
            "the classic long linear tip relief on both gears, amount W/(c′ b) (one pair's deflection at the load) over (ε_α − 1) p_bt".to_string()
        }
    ));
    let rows = a
        .variants
        .iter()
        .map(|v| {
            vec![
                v.label.clone(),
                sig4(v.helix_angle_deg),
                if v.tip_relief_um > 0.0 {
                    format!(
                        "{} µm / {} mm",
                        sig4(v.tip_relief_um),
                        sig4(v.tip_relief_length_mm)
                    )
                } else {
                    "–".into()
                },
                format!(
                    "{} / {} / {}",
                    sig4(v.contact_ratios[0]),
                    sig4(v.contact_ratios[1]),
                    sig4(v.contact_ratios[2])
                ),
                sig4(v.mean_stiffness_n_per_m * 1e-6),
                sig4(v.variation_pp_percent),
                sig4(v.kappa[0]),
                sig4(v.kappa[1]),
                sig4(v.te_pp_um),
                sig4(v.te_first_harmonic_um),
                sig4(v.max_line_load_n_per_mm),
            ]
        })
        .collect();
    doc.table(
        &[
            "variant",
            "β (°)",
            "tip relief",
            "ε_α / ε_β / ε_γ",
            "k̄ (N/µm)",
            "Δk_pp (%)",
            "κ_1",
            "κ_2",
            "TE p-p (µm)",
            "TE E_1 (µm)",
            "max line load (N/mm)",
        ],
        rows,
    );
    let v = &a.variants;
    let (sn, sr, hn, hr) = (&v[1], &v[2], &v[3], &v[4]);
    doc.list(vec![
        format!(
            "Helical instead of spur (no relief): ε_γ {} → {}, stiffness variation {} % → {} % peak-to-peak, κ_1 {} → {}, loaded TE {} → {} µm peak-to-peak ({}). {}",
            sig4(sn.contact_ratios[2]),
            sig4(hn.contact_ratios[2]),
            sig4(sn.variation_pp_percent),
            sig4(hn.variation_pp_percent),
            sig4(sn.kappa[0]),
            sig4(hn.kappa[0]),
            sig4(sn.te_pp_um),
            sig4(hn.te_pp_um),
            pct(sn.te_pp_um, hn.te_pp_um),
            match (hn.te_pp_um < sn.te_pp_um, hn.kappa[0] < sn.kappa[0]) {
                (true, true) => "The advice holds for this pair: more overlapping contact, a smaller TE and a smaller first stiffness harmonic (the primary tongue narrows).",
                (true, false) => "The advice holds for the TE only: the first stiffness harmonic κ_1, which sets the width of the primary tongue, does not fall at this overlap (a non-integer ε_β leaves a variation).",
                (false, true) => "The advice holds for κ_1 but not for the TE at this load.",
                (false, false) => "The advice does not hold for this pair at this load: the helical variant excites no less.",
            }
        ),
        format!(
            "Tip relief on the spur pair: loaded TE {} → {} µm peak-to-peak ({}), κ_1 {} → {}. {}",
            sig4(sn.te_pp_um),
            sig4(sr.te_pp_um),
            pct(sn.te_pp_um, sr.te_pp_um),
            sig4(sn.kappa[0]),
            sig4(sr.kappa[0]),
            if sr.te_pp_um < sn.te_pp_um {
                "The relief smooths the load hand-over at this load."
            } else {
                "At this load the relief does not reduce the TE: it is sized for another load (the TE minimum lies near the load whose pair deflection equals the relief amount)."
            }
        ),
        format!(
            "Tip relief on the helical pair: loaded TE {} → {} µm peak-to-peak ({}). The stiffness variation also changes with load once a relief is there ({} % → {} %): the excitation of a modified pair belongs to its load.",
            sig4(hn.te_pp_um),
            sig4(hr.te_pp_um),
            pct(hn.te_pp_um, hr.te_pp_um),
            sig4(hn.variation_pp_percent),
            sig4(hr.variation_pp_percent)
        ),
        "Pitch and profile errors (the article's third advice) are not in this table: the slice model evaluates the ideal flank with its designed modifications.".into(),
    ]);
    doc.figure(
        "mesh_advice_te",
        "Loaded transmission error over one mesh cycle of the four variants and the case as designed (slice model at the case's load).",
    );
    doc.figure(
        "mesh_advice_k",
        "Mesh stiffness k(θ)/k̄ over one mesh cycle of the four variants and the case as designed.",
    );
}

/// The two charts of the section.
pub fn charts(a: &MeshAdvice, case: &str) -> Vec<(String, Chart)> {
    let cycle = |v: &[f64]| -> Vec<(f64, f64)> {
        let n = v.len();
        (0..=n).map(|i| (i as f64 / n as f64, v[i % n])).collect()
    };
    let style = |i: usize| {
        if i == 0 {
            LineStyle::Dotted
        } else if i % 2 == 1 {
            LineStyle::Dashed
        } else {
            LineStyle::Solid
        }
    };
    let series = |f: &dyn Fn(&AdviceVariant) -> &Vec<f64>| -> Vec<Series> {
        a.variants
            .iter()
            .enumerate()
            .map(|(i, v)| Series {
                name: v.label.clone(),
                points: cycle(f(v)),
                style: style(i),
                color: Some(i),
            })
            .collect()
    };
    let te = LineChart {
        title: format!(
            "{case}: loaded TE, spur vs helical, with and without relief (W = {} N)",
            sig4(a.load_n)
        ),
        x_label: "mesh position θ/2π (mesh cycles)".into(),
        y_label: "loaded TE (µm)".into(),
        x_range: Some((0.0, 1.0)),
        series: series(&|v| &v.te_um),
        legend: LegendPosition::Right,
        ..Default::default()
    };
    let k = LineChart {
        title: format!("{case}: mesh stiffness k/k̄, spur vs helical, with and without relief"),
        x_label: "mesh position θ/2π (mesh cycles)".into(),
        y_label: "k(θ)/k̄".into(),
        x_range: Some((0.0, 1.0)),
        series: series(&|v| &v.shape),
        legend: LegendPosition::Right,
        ..Default::default()
    };
    vec![
        ("mesh_advice_te".into(), te.into()),
        ("mesh_advice_k".into(), k.into()),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spur() -> MeshInput {
        let mut m: MeshInput = serde_json::from_value(serde_json::json!({
            "teeth": [24, 192], "module_mm": 6.0, "face_width_mm": 40.0, "pinion_torque_nm": 300.0
        }))
        .unwrap();
        m.positions = 64;
        m
    }

    /// A spur case without relief: the helical variant takes β* with ε_β = 1 (to 1e-9: the
    /// closed form b sin β / (π m_n) of the geometry), the sized relief is W/(c′ b) over
    /// (ε_α − 1) p_bt (ISO c′ of that variant, 1e-12), and — the article's first advice — the
    /// helical pair excites less: smaller variation and loaded TE than the spur pair.
    #[test]
    fn spur_case_gets_its_helical_and_relieved_variants() {
        let a = mesh_advice(&spur()).unwrap();
        assert_eq!(a.variants.len(), 5);
        assert!(!a.relief_from_case);
        let hel = &a.variants[3];
        assert!(
            (hel.contact_ratios[1] - 1.0).abs() < 1e-9,
            "{}",
            hel.contact_ratios[1]
        );
        let bare = Mesh::new(&spur(), "mesh").unwrap();
        let c = bare.pair_stiffness(a.load_n).unwrap();
        let ca = a.load_n / (c.c_prime * 40.0);
        assert!((a.variants[2].tip_relief_um / ca - 1.0).abs() < 1e-12);
        let g = &bare.geometry;
        assert!(
            (a.variants[2].tip_relief_length_mm - (g.path_of_contact_mm - g.base_pitch_mm)).abs()
                < 1e-12
        );
        let sp = &a.variants[1];
        assert!(hel.variation_pp_percent < sp.variation_pp_percent);
        assert!(hel.te_pp_um < sp.te_pp_um);
        let mut doc = Doc::default();
        append(&mut doc, &a);
        assert_eq!(doc.figure_stems(), ["mesh_advice_te", "mesh_advice_k"]);
        assert_eq!(charts(&a, "x").len(), 2);
    }
}
