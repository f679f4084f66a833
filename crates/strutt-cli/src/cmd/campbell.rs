//! `strutt campbell`: Campbell diagram of the case over its speed range.
use crate::common::{CliError, Csv, Provenance, csv_num as n, default_out, to_json, write_atomic};
use serde::Serialize;
use std::path::PathBuf;
use strutt_model::campbell::{
    Campbell, CampbellOptions, CrossingKind, Mode, RankedCrossing, campbell, rank_crossings,
};
use strutt_model::case::Axis;
use strutt_model::view::sig4;

const LONG_HELP: &str = "\
The mesh frequency is f_e = Z1 · rpm / 60. On a frequency-vs-speed chart each mesh order j
is the line j·f_e; where it meets the natural frequency f_n the drive is in forced
resonance (jΩ = 1, Ω = f_e/f_n): the j-th harmonic of the stiffness variation and of the
transmission error excites the mesh mode. The parametric (Mathieu) resonances sit where the
mesh frequency itself equals 2 f_n / n (Ω = 2/n; the tongues of `strutt map`): the dotted
horizontal lines 2f_n/n meet the first-order line there.

The crossings are ranked by their excitation, each kind separately: a forced order j by
F̄ κ_j + η_j (the stiffness harmonic acting on the mean deflection, and the STE harmonic,
whose forcing η_j j²Ω² is η_j at jΩ = 1; units of l_c), a parametric order n by the stiffness
harmonic κ_n (it sets the width of tongue n to first order). The text lists the 10 most
excited of each kind with rpm, mesh frequency, Ω and the harmonics; campbell.json (with
the whole ranking) and campbell.csv hold every crossing. The chart draws only the 8 most
excited forced orders and the 10 most excited parametric lines (a wide speed range has
a hundred orders or more: all of them are a solid wedge), and the text says how many
crossings it leaves out.

Needs gear data (a [gear] table): Z1 and f_n. The speed range is --rpm, else the case's
[margin] rpm_range, [frc] rpm_min/rpm_max, [sweep] rpm or [map] rpm.

A gear train ([train] or [drive] case): the modes at mean stiffness in the static contact
state against the input speed (--rpm, default [margin] rpm_range), every forced (n f_m = f_i)
and parametric (n f_m = f_i + f_j) resonance up to --orders (default 8) of every mesh in the
range, ranked by its first-order excitation (forced: the dynamic mesh deflection at
resonance; parametric: r = ε / (2 sqrt(ζ_i ζ_j)), r > 1 opens the tongue) — the resonances of
`strutt modes`. The chart draws the modes, the mesh-order lines of the 6 strongest forced
resonances and marks the 10 strongest of each kind (parametric ones at half the exciting
frequency, where n f_m / 2 meets the mode). Writes campbell.json (modes, forced, parametric,
provenance), campbell.csv (kind, order, modes, meshes, rpm, excitation_hz, strength) and
campbell.svg/.png.

Writes into --out (default reports/out/<case>/campbell):
  campbell.json        modes, orders, crossings, excitation per order, ranking, provenance
  campbell.csv         one row per crossing: kind, order, mode, rpm, mesh_hz, hz, omega
  campbell_lines.csv   the drawn lines in long format: line, rpm, hz (N speeds)
  campbell.svg/.png    the chart (rpm below, Ω along the top)

Examples:
  strutt campbell reports/cases/spur_19_87.toml
  strutt campbell reports/cases/spur_19_87.toml --rpm 500:3000:101 --orders 20
  strutt campbell reports/cases/robot_joint.toml";

/// Campbell diagram: mesh orders against the natural frequency, with every forced and
/// parametric resonance in the speed range.
#[derive(Debug, clap::Args)]
#[command(after_long_help = LONG_HELP)]
pub struct Args {
    /// Case file with a [gear] table, or a gear train ([train] or [drive]).
    case: PathBuf,
    /// Pinion-speed range MIN:MAX:N in rpm (N: speeds sampled in campbell_lines.csv).
    #[arg(long, value_name = "MIN:MAX:N", value_parser = Axis::parse)]
    rpm: Option<Axis>,
    /// Mesh orders j = 1..=J (default: every order with a crossing in the range; a gear
    /// train: forced and parametric orders ≤ J, default 8, every mesh).
    #[arg(long, value_name = "J")]
    orders: Option<usize>,
    /// Parametric orders n = 1..=N (default: every order with a crossing in the range).
    #[arg(long, value_name = "N")]
    parametric: Option<usize>,
    /// Output directory (default reports/out/<case>/campbell).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Skip the charts.
    #[arg(long)]
    no_plots: bool,
    /// Print campbell.json on stdout instead of the table.
    #[arg(long)]
    json: bool,
}

/// Excitation carried by mesh order j.
#[derive(Debug, Clone, Serialize)]
pub struct OrderExcitation {
    /// j.
    pub order: usize,
    /// Stiffness harmonic κ_j (relative to the mean stiffness).
    pub stiffness: f64,
    /// STE harmonic η_j (units of l_c).
    pub ste: f64,
}

#[derive(Serialize)]
struct Output<'a> {
    #[serde(flatten)]
    provenance: Provenance<'a>,
    campbell: &'a Campbell,
    excitation: Vec<OrderExcitation>,
    /// Every crossing ranked by excitation, each kind separately.
    ranking: Vec<RankedCrossing>,
}

/// Crossings of each kind listed in the text (the most excited; all in campbell.json).
const TEXT_CROSSINGS: usize = 10;

/// The speed range from the flag or the case's tables (needs gear data).
pub fn speed_range(case: &strutt_model::Case, flag: Option<Axis>) -> Result<Axis, CliError> {
    let f = &case.file;
    let from_case = f
        .margin
        .as_ref()
        .and_then(|m| m.rpm_range)
        .map(|[a, b]| Axis {
            min: a,
            max: b,
            n: 101,
        })
        .or_else(|| {
            f.frc.as_ref().and_then(|r| match (r.rpm_min, r.rpm_max) {
                (Some(a), Some(b)) => Some(Axis {
                    min: a,
                    max: b,
                    n: 101,
                }),
                _ => None,
            })
        })
        .or_else(|| f.sweep.as_ref().and_then(|s| s.rpm))
        .or_else(|| f.map.as_ref().and_then(|m| m.rpm));
    let axis = flag.or(from_case).ok_or_else(|| {
        CliError::Input(
            "missing `--rpm MIN:MAX:N` (or a speed range in rpm in the case: [margin] rpm_range, [frc] rpm_min/rpm_max, [sweep] rpm, [map] rpm)".into(),
        )
    })?;
    axis.validate("--rpm")
        .map_err(|e| CliError::Input(e.to_string()))?;
    if axis.n < 2 || axis.min <= 0.0 {
        return Err(CliError::Input(format!(
            "invalid `--rpm` = {}:{}:{}: must be 0 < MIN < MAX with N ≥ 2",
            axis.min, axis.max, axis.n
        )));
    }
    Ok(axis)
}

/// The Campbell diagram of a case (its mesh mode), with the excitation per order.
pub fn case_campbell(
    case: &strutt_model::Case,
    axis: Axis,
    orders: Option<usize>,
    parametric: Option<usize>,
) -> Result<(Campbell, Vec<OrderExcitation>), CliError> {
    let conv = case.conversion.as_ref().ok_or_else(|| {
        CliError::Input(
            "`strutt campbell` needs gear data (a [gear] table: teeth, module, inertias, mesh stiffness)".into(),
        )
    })?;
    let modes = [Mode {
        label: "mesh mode".into(),
        hz: conv.natural_hz(),
    }];
    let c = campbell(
        &modes,
        conv.pinion_teeth,
        &CampbellOptions {
            rpm: [axis.min, axis.max],
            mesh_orders: orders,
            parametric_orders: parametric,
        },
    )
    .map_err(|e| {
        CliError::Input(
            e.to_string()
                .replace("`rpm.", "`--rpm ")
                .replace("`mesh_orders`", "`--orders`")
                .replace("`parametric_orders`", "`--parametric`"),
        )
    })?;
    let kappa = case.params.stiffness.harmonics(c.mesh_orders);
    let excitation = (1..=c.mesh_orders)
        .map(|j| OrderExcitation {
            order: j,
            stiffness: kappa
                .iter()
                .find(|h| h.order as usize == j)
                .map_or(0.0, |h| h.amplitude)
                // A harmonic that vanishes analytically (sin(jπ(ε_α − 1)) = 0) comes out at
                // rounding level: report it as 0.
                .max(0.0)
                * f64::from(u8::from(
                    kappa
                        .iter()
                        .find(|h| h.order as usize == j)
                        .is_some_and(|h| h.amplitude > 1e-12),
                )),
            ste: case
                .params
                .ste
                .iter()
                .filter(|h| h.order as usize == j)
                .map(|h| h.amplitude)
                .sum(),
        })
        .collect();
    Ok((c, excitation))
}

/// The crossings as a CSV table.
pub fn crossings_csv(c: &Campbell) -> String {
    let mut csv = Csv::new(&["kind", "order", "mode", "rpm", "mesh_hz", "hz", "omega"]);
    for x in &c.crossings {
        csv.row(vec![
            kind_name(x.kind).into(),
            x.order.to_string(),
            x.mode_label.clone(),
            n(x.rpm),
            n(x.mesh_hz),
            n(x.hz),
            n(x.omega),
        ]);
    }
    csv.to_text()
}

/// `forced` or `parametric`.
pub fn kind_name(k: CrossingKind) -> &'static str {
    match k {
        CrossingKind::Forced => "forced",
        CrossingKind::Parametric => "parametric",
    }
}

/// The `listed` crossings as a text table, in their order (4 significant figures).
pub fn crossings_table(
    c: &Campbell,
    exc: &[OrderExcitation],
    listed: &[&RankedCrossing],
) -> String {
    let mut s = String::new();
    s += "  kind        resonance      rpm      mesh Hz   at Hz     Ω        weight     excitation\n";
    for r in listed {
        let x = &c.crossings[r.index];
        let (what, e) = match x.kind {
            CrossingKind::Forced => {
                let e = exc.iter().find(|e| e.order == x.order);
                (
                    format!("{}× f_e = f", x.order),
                    e.map_or(String::new(), |e| {
                        format!(
                            "κ_{} = {}, η_{} = {}",
                            x.order,
                            sig4(e.stiffness),
                            x.order,
                            sig4(e.ste)
                        )
                    }),
                )
            }
            CrossingKind::Parametric => (format!("f_e = 2f/{}", x.order), "parametric".into()),
        };
        s += &format!(
            "  {:<11} {:<14} {:<8} {:<9} {:<9} {:<8} {:<10} {}\n",
            kind_name(x.kind),
            what,
            sig4(x.rpm),
            sig4(x.mesh_hz),
            sig4(x.hz),
            sig4(x.omega),
            sig4(r.excitation),
            e
        );
    }
    s
}

/// Run.
pub fn run(args: Args) -> Result<u8, CliError> {
    if crate::cmd::train::is_train_case(Some(&args.case)) {
        if args.parametric.is_some() {
            return Err(CliError::Input(
                "`--parametric` applies to a single-mesh case; on a gear train `--orders N` ranks forced and parametric resonances up to order N".into(),
            ));
        }
        return crate::cmd::campbell_train::run(
            &args.case,
            args.rpm,
            args.orders,
            args.out.clone(),
            args.no_plots,
            args.json,
        );
    }
    let ca = crate::common::CaseArgs::file_only(args.case.clone());
    let case = ca.resolve_range()?;
    if case.conversion.is_none() {
        return Err(CliError::Input(
            "`strutt campbell` needs gear data (a [gear] table: teeth, module, inertias, mesh stiffness)".into(),
        ));
    }
    let axis = speed_range(&case, args.rpm)?;
    let (c, excitation) = case_campbell(&case, axis, args.orders, args.parametric)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| default_out(&case, "campbell"));
    let exc = strutt_report::figures::campbell::single_mesh_excitation(
        &case.params,
        c.mesh_orders,
        c.parametric_orders,
    );
    let ranking = rank_crossings(&c, std::slice::from_ref(&exc));
    let doc = Output {
        provenance: Provenance::of(&case, &ca),
        campbell: &c,
        excitation,
        ranking,
    };
    let json = to_json(&doc)?;
    // Lines in long format at N speeds.
    let mut lines = Csv::new(&["line", "rpm", "hz"]);
    for i in 0..axis.n {
        let rpm = axis.value(i);
        for j in 1..=c.mesh_orders {
            lines.row(vec![
                format!("{j}x mesh"),
                n(rpm),
                n(j as f64 * c.mesh_hz(rpm)),
            ]);
        }
        for m in &c.modes {
            lines.row(vec![m.label.clone(), n(rpm), n(m.hz)]);
        }
    }
    let chart = (!args.no_plots).then(|| {
        strutt_plot::Chart::from(strutt_report::figures::campbell::campbell_chart(
            &c,
            &doc.ranking,
            &case.name,
        ))
    });
    write_atomic(&out.join("campbell.json"), json.as_bytes())?;
    write_atomic(&out.join("campbell.csv"), crossings_csv(&c).as_bytes())?;
    write_atomic(&out.join("campbell_lines.csv"), lines.to_text().as_bytes())?;
    if let Some(ch) = &chart {
        let (w, h) = ch.default_size();
        strutt_plot::save(ch, &out.join("campbell"), w, h)
            .map_err(|e| CliError::Io(format!("chart campbell: {e}")))?;
    }
    if args.json {
        print!("{json}");
        return Ok(0);
    }
    println!(
        "case: {}   f_n = {} Hz, Z1 = {}, {}–{} rpm (mesh {}–{} Hz)",
        case.name,
        sig4(c.modes[0].hz),
        c.pinion_teeth,
        sig4(axis.min),
        sig4(axis.max),
        sig4(c.mesh_hz(axis.min)),
        sig4(c.mesh_hz(axis.max))
    );
    let nf = c
        .crossings
        .iter()
        .filter(|x| x.kind == CrossingKind::Forced)
        .count();
    println!(
        "{} crossings in the range: {} forced (jΩ = 1), {} parametric (Ω = 2/n)",
        c.crossings.len(),
        nf,
        c.crossings.len() - nf
    );
    let listed: Vec<&RankedCrossing> = doc
        .ranking
        .iter()
        .filter(|r| r.rank < TEXT_CROSSINGS)
        .collect();
    println!(
        "the most excited (up to {TEXT_CROSSINGS} of each kind; forced: F̄ κ_j + η_j in l_c, parametric: κ_n; every crossing in campbell.json and campbell.csv):"
    );
    print!("{}", crossings_table(&c, &doc.excitation, &listed));
    let shown = strutt_report::figures::campbell::drawn(&doc.ranking);
    if !args.no_plots {
        println!(
            "chart: the {} most excited forced orders and {} parametric lines drawn; {} weaker crossings left out",
            shown
                .iter()
                .filter(|r| r.kind == CrossingKind::Forced)
                .count(),
            shown
                .iter()
                .filter(|r| r.kind == CrossingKind::Parametric)
                .count(),
            c.crossings.len() - shown.len()
        );
    }
    println!("wrote {}", out.display());
    Ok(0)
}
