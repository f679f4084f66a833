//! `strutt report`: the design report of a case (Markdown, HTML, figures, results.json).
use crate::common::{CaseArgs, CliError, to_json, write_atomic};
use std::path::PathBuf;
use strutt_report::ReportError;

/// Write the design report of a case: DIR/report.md, DIR/index.html (figures beside it in
/// DIR/figures/*.svg and *.png, every figure checked by an inline script), and
/// DIR/results.json with every number the report states.
///
/// Sections: the drive and its physical ↔ non-dimensional conversion; Floquet stability at
/// the operating point (with the Liouville check); stability charts over (Ω, κ) and (Ω, ζ)
/// with traced tongues, the operating point and the speed range; the RK4 time response;
/// the harmonic-balance steady state; the parametric studies over ζ and κ ([report]
/// zeta_values / kappa_values); the conventional pair with backlash ([report] backlash);
/// the cross-check; the Campbell diagram (with gear data); and the findings, each with its
/// numbers. A summary at the top states the verdict, the resonances in the speed range,
/// failed cross-checks and anything that could not be computed. Every table of the report
/// is also written as CSV: DIR/tables/NN_<section>.csv; the steady response over the speed
/// range (the curve `strutt frc` traces, with rpm, Hz, µm, N and K_v columns when the case
/// has gear data) as DIR/tables/steady_range.csv. Default DIR: reports/out/<case name>/.
///
/// A `[drive]` case gets the whole-drive report instead (statics, modes, Campbell, the
/// (speed, mesh phase) map, the pre-load section with its margin check, the reversal).
///
/// Exit codes: 0 the report is written and every cross-check row passes (a drive: its
/// pre-load margin check passes); 1 the report is written but a cross-check (a drive: the
/// margin check) failed — its summary and stderr say which; 2 bad input (nothing written);
/// 3 a numerical or I/O failure.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    case: CaseArgs,
    /// Output directory (default reports/out/<case name>/).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print results.json on stdout instead of the summary.
    #[arg(long)]
    json: bool,
}

/// Run.
pub fn run(args: Args) -> Result<u8, CliError> {
    if let Some(dc) = crate::cmd::drive::load(&args.case)? {
        crate::cmd::drive::reject_single_mesh_flags(&args.case)?;
        return crate::cmd::report_drive::run(dc, args.out.clone(), args.json);
    }
    let case = args.case.resolve()?;
    let pb = crate::common::progress(9, "report");
    let report = strutt_report::build(&case, &|stage| {
        pb.set_message(stage.to_string());
        pb.inc(1);
    })
    .map_err(|e| match e {
        ReportError::Input(m) => CliError::Input(m),
        ReportError::Numerical(m) => CliError::Numerical(m),
    })?;
    pb.finish_and_clear();
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("reports/out").join(&case.name));
    let json = to_json(&report.results)?;
    let figdir = out.join("figures");
    std::fs::create_dir_all(&figdir)
        .map_err(|e| CliError::Io(format!("cannot create {}: {e}", figdir.display())))?;
    // Render in parallel (each figure independent); write each atomically.
    use rayon::prelude::*;
    report
        .figures
        .par_iter()
        .map(|(stem, chart)| {
            let (w, h) = chart.default_size();
            strutt_plot::save(chart, &figdir.join(stem), w, h)
                .map_err(|e| CliError::Io(format!("figure {stem}: {e}")))
        })
        .collect::<Result<Vec<()>, CliError>>()?;
    write_atomic(&out.join("results.json"), json.as_bytes())?;
    for (name, csv) in table_csvs(&report.doc) {
        write_atomic(&out.join("tables").join(name), csv.as_bytes())?;
    }
    for t in &report.data_tables {
        let mut csv = crate::common::Csv::new(&t.header);
        for row in &t.rows {
            csv.row(row.clone());
        }
        write_atomic(&out.join("tables").join(&t.file), csv.to_text().as_bytes())?;
    }
    write_atomic(&out.join("report.md"), report.doc.markdown().as_bytes())?;
    let index = out.join("index.html");
    write_atomic(&index, report.doc.html().as_bytes())?;
    let r = &report.results;
    let code = if r.crosscheck.pass == Some(false) {
        1
    } else {
        0
    };
    if args.json {
        print!("{json}");
        return Ok(code);
    }
    if code == 1 {
        for line in strutt_report::design::text::summary(r)
            .iter()
            .filter(|l| l.starts_with("CROSS-CHECK FAILED"))
        {
            eprintln!("error: {line}");
        }
    }
    eprintln!(
        "case {}: ρ = {} ({}), {} figures, {} findings{}",
        r.case,
        strutt_model::view::sig4(r.stability.floquet.spectral_radius),
        match r.stability.floquet.verdict {
            strutt_floquet::Verdict::Stable => "stable",
            _ => "unstable",
        },
        report.figures.len(),
        r.findings.len(),
        if r.missing.is_empty() {
            String::new()
        } else {
            format!(
                ", {} item(s) not included (see the report)",
                r.missing.len()
            )
        }
    );
    println!("{}", index.display());
    Ok(code)
}

/// Every table of the report as CSV, named by its position and section heading.
pub fn table_csvs(doc: &strutt_report::doc::Doc) -> Vec<(String, String)> {
    use strutt_report::doc::Block;
    let mut out = Vec::new();
    let mut section = String::from("report");
    for b in &doc.blocks {
        match b {
            Block::Heading(1, t) => section = t.clone(),
            Block::Table(t) => {
                let slug: String = section
                    .chars()
                    .map(|c| {
                        if c.is_ascii_alphanumeric() {
                            c.to_ascii_lowercase()
                        } else {
                            '_'
                        }
                    })
                    .collect::<String>()
                    .split('_')
                    .filter(|w| !w.is_empty())
                    .collect::<Vec<_>>()
                    .join("_");
                let mut csv = crate::common::Csv::new(&t.header);
                for row in &t.rows {
                    csv.row(row.clone());
                }
                out.push((format!("{:02}_{slug}.csv", out.len() + 1), csv.to_text()));
            }
            _ => {}
        }
    }
    out
}
