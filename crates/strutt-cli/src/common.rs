//! Shared CLI plumbing: errors and exit codes, case + flag resolution, atomic output,
//! JSON envelopes, progress bars.

use serde::Serialize;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use strutt_model::case::{CaseFile, ModelBlock};
use strutt_model::{Case, Harmonic, MeshStiffness, ModelError};

/// The first stdout write failure of the run (later writes are skipped).
static STDOUT_FAILURE: std::sync::Mutex<Option<std::io::Error>> = std::sync::Mutex::new(None);

/// How writing stdout failed.
#[derive(Debug)]
pub enum StdoutError {
    /// The reader went away (broken pipe): end quietly.
    Closed,
    /// Any other write error (e.g. no space left on device).
    Failed(std::io::Error),
}

/// Write to stdout for the crate-wide `print!`/`println!`; the first failure is recorded
/// (see [`finish_stdout`]) and later output is dropped.
pub fn stdout_write(args: std::fmt::Arguments<'_>) {
    let mut failure = STDOUT_FAILURE.lock().unwrap_or_else(|p| p.into_inner());
    if failure.is_some() {
        return;
    }
    if let Err(e) = std::io::stdout().lock().write_fmt(args) {
        *failure = Some(e);
    }
}

/// Write to stderr for the crate-wide `eprintln!`, ignoring failures.
pub fn stderr_write(args: std::fmt::Arguments<'_>) {
    let _ = std::io::stderr().lock().write_fmt(args);
}

/// Flush stdout and return the run's first stdout failure, if any.
pub fn finish_stdout() -> Result<(), StdoutError> {
    let mut failure = STDOUT_FAILURE.lock().unwrap_or_else(|p| p.into_inner());
    let err = match failure.take() {
        Some(e) => Some(e),
        None => std::io::stdout().flush().err(),
    };
    match err {
        None => Ok(()),
        Some(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Err(StdoutError::Closed),
        Some(e) => Err(StdoutError::Failed(e)),
    }
}

/// A CLI failure, mapped to an exit code.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// Bad input (exit 2): nothing has been written.
    #[error("{0}")]
    Input(String),
    /// A numerical failure (exit 3).
    #[error("numerical failure: {0}")]
    Numerical(String),
    /// An I/O failure (exit 3).
    #[error("{0}")]
    Io(String),
}

impl CliError {
    /// Process exit code.
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::Input(_) => 2,
            CliError::Numerical(_) | CliError::Io(_) => 3,
        }
    }
}

impl From<ModelError> for CliError {
    fn from(e: ModelError) -> Self {
        match e {
            ModelError::Io { .. } => CliError::Input(e.to_string()),
            _ => CliError::Input(e.to_string()),
        }
    }
}

/// The case file and the parameter flags that every analysis command accepts.
#[derive(Debug, Clone, clap::Args)]
pub struct CaseArgs {
    /// Case file (TOML, or JSON by extension). Without it, flags give the parameters.
    pub case: Option<PathBuf>,
    /// Damping ratio ζ ≥ 0.
    #[arg(long, allow_hyphen_values = true)]
    pub zeta: Option<f64>,
    /// Stiffness variation κ of the cosine stiffness k = 1 + κ cos Ωτ, in [0, 1].
    #[arg(long, allow_hyphen_values = true)]
    pub kappa: Option<f64>,
    /// Mesh frequency ratio Ω = ω_e / ω_n > 0.
    #[arg(long, allow_hyphen_values = true)]
    pub omega: Option<f64>,
    /// Pinion speed in rpm (needs gear data); instead of --omega.
    #[arg(long, conflicts_with = "omega", allow_hyphen_values = true)]
    pub rpm: Option<f64>,
    /// Mean force F̄ (default 0 without a case).
    #[arg(long, allow_hyphen_values = true)]
    pub fbar: Option<f64>,
    /// Amplitude η of the first STE harmonic (forcing η Ω² sin Ωτ).
    #[arg(long, allow_hyphen_values = true)]
    pub eta: Option<f64>,
    /// Backlash half-width b̄ ≥ 0 (0: zero-backlash drive).
    #[arg(long, allow_hyphen_values = true)]
    pub backlash: Option<f64>,
}

impl CaseArgs {
    /// Just a case file, no parameter flags (commands whose only input is the case).
    pub fn file_only(case: PathBuf) -> Self {
        CaseArgs {
            case: Some(case),
            zeta: None,
            kappa: None,
            omega: None,
            rpm: None,
            fbar: None,
            eta: None,
            backlash: None,
        }
    }

    /// Load the case (or build one from the flags) and apply the flag overrides, for a
    /// command that analyses the operating point: a case that states no speed needs
    /// `--omega` or `--rpm`.
    pub fn resolve(&self) -> Result<Case, CliError> {
        let case = self.resolve_range()?;
        if !case.speed_given {
            return Err(strutt_model::case::missing_speed().into());
        }
        Ok(case)
    }

    /// As [`CaseArgs::resolve`], for a command over a speed range (map, frc, margin,
    /// campbell, sweep, bifurcation): a case without an operating speed loads, with
    /// `speed_given = false` and a placeholder Ω the command must not report as the
    /// operating point.
    pub fn resolve_range(&self) -> Result<Case, CliError> {
        let mut case = match &self.case {
            Some(path) => Case::load(path)?,
            None if self.rpm.is_some() => {
                return Err(CliError::Input(
                    "`--rpm` needs gear data (a case file with a [gear] table); without one give `--omega`".into(),
                ));
            }
            None => {
                let model = ModelBlock {
                    zeta: Some(self.zeta.ok_or_else(|| {
                        CliError::Input("missing `--zeta` (or give a case file)".into())
                    })?),
                    omega: Some(self.omega.ok_or_else(|| {
                        CliError::Input("missing `--omega` (or give a case file)".into())
                    })?),
                    ..Default::default()
                };
                Case::from_file(
                    CaseFile {
                        model: Some(model),
                        ..Default::default()
                    },
                    "flags",
                )
                .map_err(|e| CliError::Input(e.to_string().replace("`model.", "`--")))?
            }
        };
        if self.omega.is_some() || self.rpm.is_some() {
            case.speed_given = true;
        }
        let p = &mut case.params;
        if let Some(z) = self.zeta {
            p.zeta = z;
        }
        if let Some(w) = self.omega {
            p.omega = w;
        }
        if let Some(rpm) = self.rpm {
            p.omega = rpm_to_omega(case.conversion.as_ref(), rpm, "--rpm")?;
        }
        if let Some(f) = self.fbar {
            p.fbar = f;
        }
        if let Some(b) = self.backlash {
            p.backlash = b;
        }
        if let Some(k) = self.kappa {
            p.stiffness = match &p.stiffness {
                MeshStiffness::Cosine { phase, .. } => MeshStiffness::Cosine {
                    kappa: k,
                    phase: *phase,
                },
                _ => {
                    return Err(CliError::Input(
                        "`--kappa` applies to the cosine stiffness; this case has another shape (edit its [model.stiffness])".into(),
                    ));
                }
            };
        }
        if let Some(eta) = self.eta {
            match p.ste.iter_mut().find(|h| h.order == 1) {
                Some(h) => h.amplitude = eta,
                None => p.ste.push(Harmonic {
                    order: 1,
                    amplitude: eta,
                    phase: 0.0,
                }),
            }
        }
        // Name the field as the user wrote it: the flag when a flag set it, else the case
        // file's key (`model.zeta`).
        let given: Vec<&str> = [
            ("zeta", self.zeta.is_some()),
            ("omega", self.omega.is_some()),
            ("fbar", self.fbar.is_some()),
            ("backlash", self.backlash.is_some()),
            ("stiffness.kappa", self.kappa.is_some()),
            ("ste[0].amplitude", self.eta.is_some()),
        ]
        .iter()
        .filter(|(_, g)| *g || self.case.is_none())
        .map(|(f, _)| *f)
        .collect();
        p.validate("model.").map_err(|e| {
            let mut m = e.to_string();
            for f in given {
                if let Some(flag) = flag_for(f) {
                    m = m.replace(&format!("`model.{f}`"), &format!("`{flag}`"));
                }
            }
            CliError::Input(m)
        })?;
        Ok(case)
    }
}

/// The one table from library field names (as typed errors name them) to the command-line
/// flags that set them. Fields without a flag are left as the library names them.
pub const FLAG_TABLE: &[(&str, &str)] = &[
    ("zeta", "--zeta"),
    ("omega", "--omega"),
    ("fbar", "--fbar"),
    ("backlash", "--backlash"),
    ("stiffness.kappa", "--kappa"),
    ("ste[0].amplitude", "--eta"),
    ("tolerance", "--tolerance"),
    ("steps", "--steps"),
    ("step", "--step"),
    ("tau_end", "--tau-end"),
    ("initial", "--initial"),
    ("initial[0]", "--initial"),
    ("initial[1]", "--initial"),
    ("settle_fraction", "--settle-fraction"),
    ("window", "--window"),
    ("sweep_points", "--points"),
    ("floquet_omegas", "--floquet-omegas"),
    ("orbit_omega", "--orbit-omega"),
    ("record_periods", "--record-periods"),
    ("transient_periods", "--transient-periods"),
    ("steps_per_period", "--steps-per-period"),
    ("chunks", "--chunks"),
    ("threads", "--threads"),
];

/// The flag of a library field, from [`FLAG_TABLE`].
pub fn flag_for(field: &str) -> Option<&'static str> {
    FLAG_TABLE
        .iter()
        .find(|(f, _)| *f == field)
        .map(|(_, flag)| *flag)
}

/// A library error message with every back-quoted field of [`FLAG_TABLE`] renamed to its
/// flag (`invalid `orbit_omega` = -1` → `invalid `--orbit-omega` = -1`); other names stay.
pub fn flag_message(message: &str) -> String {
    let mut out = String::with_capacity(message.len());
    let mut rest = message;
    while let Some(a) = rest.find('`') {
        out.push_str(&rest[..a]);
        let after = &rest[a + 1..];
        match after.find('`') {
            Some(b) => {
                let name = &after[..b];
                out.push('`');
                out.push_str(flag_for(name).unwrap_or(name));
                out.push('`');
                rest = &after[b + 1..];
            }
            None => {
                out.push_str(&rest[a..]);
                rest = "";
            }
        }
    }
    out.push_str(rest);
    out
}

/// Ω for a pinion speed given by `flag` (rpm): needs the case's gear data (exit 2 otherwise,
/// naming the flag); the speed must be finite and > 0.
pub fn rpm_to_omega(
    conversion: Option<&strutt_model::Conversion>,
    rpm: f64,
    flag: &str,
) -> Result<f64, CliError> {
    let c = conversion.ok_or_else(|| {
        CliError::Input(format!(
            "`{flag}` needs gear data (a [gear] table in the case) to convert rpm to Ω; give the Ω form instead"
        ))
    })?;
    if !(rpm.is_finite() && rpm > 0.0) {
        return Err(CliError::Input(format!(
            "invalid `{flag}` = {rpm}: a pinion speed in rpm must be finite and > 0"
        )));
    }
    let w = c.omega_from_rpm(rpm);
    if w < strutt_model::MIN_OMEGA {
        return Err(CliError::Input(format!(
            "invalid `{flag}` = {rpm}: below the lowest speed strutt analyses, {} rpm (Ω = {} = mesh frequency / natural frequency; here Ω = {})",
            strutt_model::view::sig4(c.rpm_from_omega(strutt_model::MIN_OMEGA)),
            strutt_model::MIN_OMEGA,
            strutt_model::view::sig4(w)
        )));
    }
    Ok(w)
}

/// The Ω grid equivalent to a pinion-speed grid in rpm (Ω is proportional to rpm, so the
/// grid stays uniform): needs gear data (exit 2 otherwise, naming `flag`).
pub fn rpm_axis_to_omega(
    conversion: Option<&strutt_model::Conversion>,
    axis: strutt_model::case::Axis,
    flag: &str,
) -> Result<strutt_model::case::Axis, CliError> {
    axis.validate(flag)
        .map_err(|e| CliError::Input(e.to_string()))?;
    let min = rpm_to_omega(conversion, axis.min, flag)?;
    let max = rpm_to_omega(conversion, axis.max, flag)?;
    Ok(strutt_model::case::Axis {
        min,
        max: if axis.n == 1 { min } else { max },
        n: axis.n,
    })
}

/// The CLI error of a drive solve: an invalid input (exit 2) or a numerical failure (exit 3).
pub fn drive_err(e: strutt_sim::drive_forced::DriveForcedError) -> CliError {
    match e {
        strutt_sim::drive_forced::DriveForcedError::Invalid { .. } => {
            CliError::Input(e.to_string())
        }
        strutt_sim::drive_forced::DriveForcedError::Numerical { .. } => {
            CliError::Numerical(e.to_string())
        }
    }
}

/// Write `bytes` to `path` atomically: a temporary file in the same directory, then rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), CliError> {
    write_atomic_with(path, |f| f.write_all(bytes))
}

/// Stream into a temporary file beside `path` (synced), then rename it over `path`; on any
/// error the temporary file is removed and `path` is untouched (strutt-io's writer).
pub fn write_atomic_with(
    path: &Path,
    write: impl FnOnce(&mut std::fs::File) -> std::io::Result<()>,
) -> Result<(), CliError> {
    strutt_io::write_atomic_with(path, true, write).map_err(|e| {
        if e.kind() == std::io::ErrorKind::NotADirectory {
            // The output directory the user gave cannot be one: bad input (exit 2), and
            // nothing can have been written into it.
            CliError::Input(format!("invalid output directory: {e}"))
        } else {
            CliError::Io(format!("cannot write {}: {e}", path.display()))
        }
    })
}

/// Refuse an output directory that cannot be one (an existing file, a device such as
/// /dev/null, a dangling symbolic link, on the path), before any work: exit 2 naming `flag`.
pub fn check_out_dir(dir: &Path, flag: &str) -> Result<(), CliError> {
    strutt_io::check_dir(dir)
        .map_err(|e| CliError::Input(format!("invalid `{flag}` = {}: {e}", dir.display())))
}

/// Serialize to pretty JSON (deterministic: shortest round-trip floats, fixed key order).
pub fn to_json<T: Serialize>(value: &T) -> Result<String, CliError> {
    ensure_finite(value)?;
    let mut s = serde_json::to_string_pretty(value)
        .map_err(|e| CliError::Io(format!("cannot serialize result: {e}")))?;
    s.push('\n');
    Ok(s)
}

/// Every number in `value` finite, or a numerical failure (exit 3) naming the first that is
/// not (JSON would carry it as `null`).
pub fn ensure_finite<T: Serialize + ?Sized>(value: &T) -> Result<(), CliError> {
    match crate::finite::first_non_finite(value) {
        None => Ok(()),
        Some(what) => Err(CliError::Numerical(format!(
            "the result holds a non-finite number, `{what}` (nothing written for it)"
        ))),
    }
}

/// Provenance recorded in every result file: tool, version, case, full parameter set.
#[derive(Debug, Clone, Serialize)]
pub struct Provenance<'a> {
    /// "strutt".
    pub tool: &'static str,
    /// Tool version.
    pub version: &'static str,
    /// Case name.
    pub case: &'a str,
    /// Case file path (absent when the parameters come from flags only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub case_file: Option<String>,
    /// Non-dimensional parameters actually used.
    pub params: &'a strutt_model::Params,
    /// Physical conversion, if the case has gear data (absent otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub conversion: Option<&'a strutt_model::Conversion>,
}

impl<'a> Provenance<'a> {
    /// Provenance of a resolved case.
    pub fn of(case: &'a Case, args: &CaseArgs) -> Self {
        Provenance {
            tool: "strutt",
            version: strutt_model::VERSION,
            case: &case.name,
            case_file: args.case.as_ref().map(|p| p.display().to_string()),
            params: &case.params,
            conversion: case.conversion.as_ref(),
        }
    }
}

/// A progress bar on stderr, only when stderr is a terminal (hidden otherwise).
pub fn progress(len: u64, what: &str) -> indicatif::ProgressBar {
    if std::io::stderr().is_terminal() {
        let pb = indicatif::ProgressBar::new(len);
        pb.set_style(
            indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} ({eta})")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        pb.set_message(what.to_string());
        pb
    } else {
        indicatif::ProgressBar::hidden()
    }
}

/// Default output directory `reports/out/<case>/<command>`.
pub fn default_out(case: &Case, command: &str) -> PathBuf {
    default_out_named(&case.name, command)
}

/// reports/out/<name>/<command>: the default output directory of a case called `name`.
pub fn default_out_named(name: &str, command: &str) -> PathBuf {
    PathBuf::from("reports/out").join(name).join(command)
}

/// What the DTE x l_c holds besides the vibration: its mean over the period and the static
/// position x = F̄ + b sign F̄ (the static deflection F_m/k_m plus, with backlash, the
/// half-width b the teeth travel before they touch), all in µm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DteParts {
    /// Mean DTE over the period (µm).
    pub mean_um: f64,
    /// Static deflection F_m / k_m = F̄ l_c (µm).
    pub static_um: f64,
    /// Backlash half-width b l_c on the loaded side (µm; 0 without backlash).
    pub backlash_um: f64,
}

impl DteParts {
    /// The parts of an orbit whose mean x is `mean_x`.
    pub fn new(sc: &strutt_model::Scales, params: &strutt_model::Params, mean_x: f64) -> Self {
        let side = if params.fbar < 0.0 { -1.0 } else { 1.0 };
        DteParts {
            mean_um: sc.micrometres(mean_x),
            static_um: sc.micrometres(params.fbar),
            backlash_um: sc.micrometres(side * params.backlash),
        }
    }
}

/// The physical values of one operating point as text (four significant figures); the DTE
/// line says once that the DTE includes the static deflection (and the backlash offset).
pub fn physical_table(ph: &strutt_model::PhysicalPoint, dte: &DteParts) -> String {
    use strutt_model::view::sig4;
    let mut s = String::from("in physical units\n");
    s += &format!(
        "  pinion speed     {} rpm   (mesh frequency {} Hz)\n",
        sig4(ph.rpm),
        sig4(ph.mesh_hz)
    );
    s += &format!(
        "  DTE              {} µm amplitude about a mean of {} µm   (min {} µm, max {} µm)\n",
        sig4(ph.dte_amplitude_um),
        sig4(dte.mean_um),
        sig4(ph.dte_min_um),
        sig4(ph.dte_max_um)
    );
    let at_rest = dte.static_um + dte.backlash_um;
    s += &if dte.backlash_um != 0.0 {
        format!(
            "                   the DTE includes the static deflection F_m/k_m = {} µm and the backlash half-width {} µm (at rest {} µm; dynamic mean shift {} µm)\n",
            sig4(dte.static_um),
            sig4(dte.backlash_um),
            sig4(at_rest),
            sig4(dte.mean_um - at_rest)
        )
    } else {
        format!(
            "                   the DTE includes the static deflection F_m/k_m = {} µm (dynamic mean shift {} µm)\n",
            sig4(dte.static_um),
            sig4(dte.mean_um - at_rest)
        )
    };
    s += &format!(
        "  mesh force       min {} N   mean {} N   max {} N\n",
        sig4(ph.force_min_n),
        sig4(ph.force_mean_n),
        sig4(ph.force_max_n)
    );
    if let Some(kv) = ph.dynamic_factor {
        s += &format!("  dynamic factor   K_v = max F / F_m = {}\n", sig4(kv));
    }
    s += &format!(
        "  teeth separated  {} % of the period\n",
        sig4(100.0 * ph.separation_fraction)
    );
    s
}

/// A CSV table (RFC 4180: comma-separated, text fields quoted when they hold a comma,
/// quote or newline; numbers in shortest round-trip form, so they re-parse exactly).
#[derive(Debug, Clone, Default)]
pub struct Csv {
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

impl Csv {
    /// A table with these column names.
    pub fn new<S: AsRef<str>>(header: &[S]) -> Self {
        Csv {
            header: header.iter().map(|h| h.as_ref().to_string()).collect(),
            rows: vec![],
        }
    }
    /// Append a row (as many fields as the header).
    pub fn row(&mut self, fields: Vec<String>) {
        debug_assert_eq!(fields.len(), self.header.len());
        self.rows.push(fields);
    }
    /// The table as text, one line per row, `\n` line ends.
    pub fn to_text(&self) -> String {
        let esc = |f: &String| {
            if f.contains([',', '"', '\n']) {
                format!("\"{}\"", f.replace('"', "\"\""))
            } else {
                f.clone()
            }
        };
        let mut s = String::new();
        for line in std::iter::once(&self.header).chain(&self.rows) {
            let v: Vec<String> = line.iter().map(esc).collect();
            s += &v.join(",");
            s.push('\n');
        }
        s
    }
}

/// A CSV number: shortest round-trip form (an empty field is never written for a finite
/// value; a non-finite one is written as `nan`/`inf` so it cannot pass for a number).
pub fn csv_num(x: f64) -> String {
    format!("{x}")
}

/// A chart over Ω in units of l_c, re-expressed for a case with gear data: pinion rpm on
/// the x axis (Ω along the top), the DTE in µm on the y axis (`y_label`). Unchanged
/// without gear data or for non-line charts.
pub fn physical_chart(
    chart: strutt_plot::Chart,
    scales: Option<&strutt_model::Scales>,
    y_label: &str,
) -> strutt_plot::Chart {
    match (chart, scales) {
        (strutt_plot::Chart::Line(c), Some(sc)) => c
            .rescaled(
                sc.rpm(1.0),
                sc.micrometres(1.0),
                "pinion speed (rpm)",
                y_label,
                "Ω = ω_e / ω_n",
            )
            .into(),
        (c, _) => c,
    }
}

/// The serialized (snake_case) name of a unit enum variant, for text output without Rust
/// debug formatting; `fallback` for anything that does not serialize to a string.
pub fn name_of<T: Serialize>(v: &T) -> String {
    match serde_json::to_value(v) {
        Ok(serde_json::Value::String(s)) => s.replace('_', " "),
        // Internally tagged enums ({"kind": "reached_end", …}): the tag names the variant.
        Ok(serde_json::Value::Object(m)) if m.get("kind").is_some_and(|k| k.is_string()) => {
            m["kind"].as_str().unwrap_or_default().replace('_', " ")
        }
        Ok(serde_json::Value::Object(m)) if m.len() == 1 => m
            .keys()
            .next()
            .cloned()
            .unwrap_or_default()
            .replace('_', " "),
        _ => "?".into(),
    }
}
