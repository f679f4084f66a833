//! `strutt report` on a `[drive]` case: the whole-drive report (report.md, index.html,
//! figures, results.json), built by `strutt_report::drive`.
use crate::common::{CliError, to_json, write_atomic};
use std::path::PathBuf;
use strutt_model::DriveCase;
use strutt_report::ReportError;

/// Run on a drive case.
pub fn run(case: DriveCase, out: Option<PathBuf>, json: bool) -> Result<u8, CliError> {
    if let Some(o) = &out {
        crate::common::check_out_dir(o, "--out")?;
    }
    let report = strutt_report::drive::build_drive(&case).map_err(|e| match e {
        ReportError::Input(m) => CliError::Input(m),
        ReportError::Numerical(m) => CliError::Numerical(m),
    })?;
    let limit = crate::cmd::floquet_train::LIOUVILLE_FACTOR * strutt_floquet::DEFAULT_TOLERANCE;
    let lr = report.results.liouville_residual_max;
    if lr.is_nan() || lr > limit {
        return Err(CliError::Numerical(format!(
            "Liouville check failed on the drive map: {:.3e} > {limit:.1e}; nothing written",
            report.results.liouville_residual_max
        )));
    }
    let out = out.unwrap_or_else(|| PathBuf::from("reports/out").join(&case.name));
    let text = to_json(&report.results)?;
    // Render every figure before writing anything.
    let mut rendered = Vec::new();
    for (stem, chart) in &report.figures {
        let (w, h) = chart.default_size();
        let svg = strutt_plot::render_svg(chart, w, h)
            .map_err(|e| CliError::Io(format!("figure {stem}: {e}")))?;
        let png = strutt_plot::render_png(chart, w, h)
            .map_err(|e| CliError::Io(format!("figure {stem}: {e}")))?;
        rendered.push((stem.clone(), svg, png));
    }
    let figdir = out.join("figures");
    for (stem, svg, png) in &rendered {
        write_atomic(&figdir.join(format!("{stem}.svg")), svg.as_bytes())?;
        write_atomic(&figdir.join(format!("{stem}.png")), png)?;
    }
    write_atomic(&out.join("results.json"), text.as_bytes())?;
    write_atomic(&out.join("report.md"), report.doc.markdown().as_bytes())?;
    write_atomic(&out.join("index.html"), report.doc.html().as_bytes())?;
    // A failed check of the report's own (the pre-load margin check) makes the run fail
    // after everything is written, as the single-mesh report does for its cross-checks.
    let code = if report.results.failed_checks.is_empty() {
        0
    } else {
        1
    };
    for f in &report.results.failed_checks {
        eprintln!("error: {f}; the report is written (its summary says so), exit 1");
    }
    if json {
        print!("{text}");
    } else {
        eprintln!(
            "case {} (whole drive): {} modes, {} boundaries, {} clear mesh phases; wrote {}",
            case.name,
            report.results.modes.len(),
            report.results.boundaries.len(),
            report.results.clear_mesh_phases.len(),
            out.display()
        );
    }
    Ok(code)
}
