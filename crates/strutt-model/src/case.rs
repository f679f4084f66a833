//! Case files: one declarative TOML (or JSON) file describing the gear, physically and/or
//! non-dimensionally, and the studies to run. Unknown keys are errors. The schema is
//! documented key by key in `reports/cases/README.md`.
//!
//! Each non-dimensional quantity must come from exactly one source: the `[model]` table, or
//! the physical `[gear]` table (damping, stiffness shape, pinion speed, torque, STE,
//! backlash). Geometry and inertias in `[gear]` without operating data still give the
//! physical conversion (m_e, ω_n, pinion speed ↔ Ω).

use crate::error::ModelError;
use crate::params::{Harmonic, Params};
use crate::physical::{Conversion, GearData};
use crate::stiffness::MeshStiffness;
use serde::{Deserialize, Serialize};
use std::path::Path;

mod locate;
pub mod studies;
pub use studies::*;

/// Non-dimensional parameters as written in a case file (every key optional; see
/// `Params` for meaning).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelBlock {
    /// ζ.
    pub zeta: Option<f64>,
    /// Mesh stiffness shape.
    pub stiffness: Option<MeshStiffness>,
    /// Ω.
    pub omega: Option<f64>,
    /// F̄.
    pub fbar: Option<f64>,
    /// STE harmonics η_n.
    pub ste: Option<Vec<Harmonic>>,
    /// b̄.
    pub backlash: Option<f64>,
}

/// The case file as written.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaseFile {
    /// Case name (default: the file stem).
    pub name: Option<String>,
    /// Free text shown in reports.
    pub description: Option<String>,
    /// Physical gear data.
    pub gear: Option<GearData>,
    /// Non-dimensional parameters.
    pub model: Option<ModelBlock>,
    /// The whole drive: two pre-loaded pinions on one bull gear (docs/theory.md §5).
    pub drive: Option<crate::drive::DriveData>,
    /// Any gear train: bodies, meshes, springs, torques, pre-load ([`crate::train`]).
    pub train: Option<crate::train::TrainInput>,
    /// The tooth design of the case's gear pair (the `[mesh]` table of `strutt mesh`), kept as
    /// written: strutt-mesh reads it (the design report's mesh advice).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mesh: Option<serde_json::Value>,
    /// `strutt simulate` options.
    pub simulate: Option<SimulateStudy>,
    /// `strutt floquet` options.
    pub floquet: Option<FloquetStudy>,
    /// `strutt map` options.
    pub map: Option<MapStudy>,
    /// `strutt response` / `strutt frc` options.
    pub frc: Option<FrcStudy>,
    /// `strutt sweep` / `strutt bifurcation` options.
    pub sweep: Option<SweepStudy>,
    /// `strutt margin` options.
    pub margin: Option<MarginStudy>,
    /// `strutt reverse` options ([drive] cases).
    pub reverse: Option<ReverseStudy>,
    /// `strutt report` options.
    pub report: Option<ReportStudy>,
}

/// A validated case: the parameters, the conversion (when gear data is given) and the
/// study options (defaults filled in).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Case {
    /// Case name.
    pub name: String,
    /// Description.
    pub description: String,
    /// Operating point, non-dimensional.
    pub params: Params,
    /// Physical conversion, if `[gear]` was given.
    pub conversion: Option<Conversion>,
    /// The case file as written (for provenance).
    pub file: CaseFile,
    /// Whether the case states its operating speed (`model.omega` or `gear.pinion_speed_rpm`).
    /// Without one the case still loads (range commands — map, frc, margin, campbell, sweep —
    /// need no operating point) with `params.omega` = [`PLACEHOLDER_OMEGA`]; commands that
    /// analyse the operating point refuse it unless `--omega`/`--rpm` gives one.
    #[serde(default = "speed_given_default")]
    pub speed_given: bool,
}

fn speed_given_default() -> bool {
    true
}

/// `params.omega` of a case that states no operating speed (see [`Case::speed_given`]).
pub const PLACEHOLDER_OMEGA: f64 = 1.0;

/// The error for a command that needs the operating point of a case without one.
pub fn missing_speed() -> ModelError {
    ModelError::Missing {
        field: "model.omega".into(),
        hint: "give model.omega or gear.pinion_speed_rpm in the case, or --omega / --rpm".into(),
    }
}

fn pick<T: Clone>(
    field: &str,
    model: Option<T>,
    gear: Option<T>,
    gear_key: &str,
) -> Result<Option<T>, ModelError> {
    match (model, gear) {
        (Some(_), Some(_)) => Err(ModelError::Conflict {
            field: field.into(),
            first: format!("model.{field}"),
            second: format!("gear.{gear_key}"),
        }),
        (m, g) => Ok(m.or(g)),
    }
}

impl Case {
    /// Read, parse and validate a case file (`.json` is read as JSON, anything else as TOML).
    pub fn load(path: &Path) -> Result<Case, ModelError> {
        let text = read_capped(path)?;
        let is_json = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("json"));
        let file = if is_json {
            CaseFile::from_json(&text)
        } else {
            CaseFile::from_toml(&text)
        }
        .map_err(|message| ModelError::Parse {
            path: path.display().to_string(),
            message: excerpt(&message),
        })?;
        let stem = path
            .file_stem()
            .map(|s| safe_name(&s.to_string_lossy()))
            .unwrap_or_else(|| "case".into());
        Case::from_file(file, &stem)
    }

    /// Validate a parsed case file; `default_name` is used when it has no `name`.
    pub fn from_file(file: CaseFile, default_name: &str) -> Result<Case, ModelError> {
        if file.train.is_some() {
            return Err(ModelError::Missing {
                field: "[model] or [gear] table".into(),
                hint: "this is a [train] case (a gear train); this command analyses a single mesh — the commands that take a [train] case are modes, floquet, response, map, preload, campbell and study".into(),
            });
        }
        if file.drive.is_some() {
            return Err(ModelError::Missing {
                field: "[model] or [gear] table".into(),
                hint: "this is a [drive] case (whole drive); this command analyses a single mesh — the commands that take a [drive] case are modes, floquet, map, response, frc, preload, margin, simulate, sweep, reverse and report".into(),
            });
        }
        if file.mesh.is_some() && file.gear.is_none() && file.model.is_none() {
            return Err(ModelError::Missing {
                field: "gear / model".into(),
                hint: "this is a [mesh] case (a tooth design alone); the commands that take it are mesh and study — give it [gear]/[model] for the single-mesh analyses, or make it a [train.mesh.design]".into(),
            });
        }
        let model = file.model.clone().unwrap_or_default();
        let conversion = match &file.gear {
            Some(g) => {
                g.validate()?;
                let c = g.conversion();
                check_conversion(&c)?;
                Some(c)
            }
            None => None,
        };
        if let Some(name) = &file.name {
            check_name(name)?;
        }
        let gear = file.gear.as_ref();
        let need_lc = |what: &str| -> Result<f64, ModelError> {
            conversion
                .as_ref()
                .and_then(|c| c.length_scale)
                .ok_or_else(|| ModelError::Missing {
                    field: "gear.length_scale".into(),
                    hint: format!(
                        "{what} in metres needs a length scale: give gear.torque (l_c = F_m/k_m) or gear.length_scale"
                    ),
                })
        };
        let zeta = pick(
            "zeta",
            model.zeta,
            gear.and_then(|g| g.zeta(conversion.as_ref().unwrap())),
            "damping_ratio / damping_coefficient",
        )?;
        let stiffness = pick(
            "stiffness",
            model.stiffness.clone(),
            gear.and_then(|g| g.stiffness.clone()),
            "stiffness",
        )?;
        let omega = pick(
            "omega",
            model.omega,
            gear.and_then(|g| g.pinion_speed_rpm)
                .map(|rpm| conversion.as_ref().unwrap().omega_from_rpm(rpm)),
            "pinion_speed_rpm",
        )?;
        let fbar_gear = match gear.and_then(|g| g.torque) {
            Some(_) => {
                let c = conversion.as_ref().unwrap();
                Some(c.mean_force.unwrap() / (c.mesh_stiffness * need_lc("the mean force")?))
            }
            None => None,
        };
        let fbar = pick("fbar", model.fbar, fbar_gear, "torque")?;
        let ste_gear = match gear {
            Some(g) if !g.ste.is_empty() => {
                let lc = need_lc("the STE amplitudes")?;
                Some(
                    g.ste
                        .iter()
                        .map(|h| Harmonic {
                            amplitude: h.amplitude / lc,
                            ..*h
                        })
                        .collect(),
                )
            }
            _ => None,
        };
        let ste = pick("ste", model.ste.clone(), ste_gear, "ste")?;
        let backlash_gear = match gear.and_then(|g| g.backlash) {
            Some(b) => Some(b / need_lc("the backlash")?),
            None => None,
        };
        let backlash = pick("backlash", model.backlash, backlash_gear, "backlash")?;

        let zeta = zeta.ok_or_else(|| ModelError::Missing {
            field: "model.zeta".into(),
            hint: "give model.zeta, gear.damping_ratio or gear.damping_coefficient".into(),
        })?;
        let speed_given = omega.is_some();
        let omega = omega.unwrap_or(PLACEHOLDER_OMEGA);
        let params = Params {
            zeta,
            stiffness: stiffness.unwrap_or_else(MeshStiffness::constant),
            omega,
            fbar: fbar.unwrap_or(0.0),
            ste: ste.unwrap_or_default(),
            backlash: backlash.unwrap_or(0.0),
        };
        params.validate("model.")?;
        file.validate_studies()?;
        if conversion.is_none() {
            file.require_gear_for_rpm()?;
        }
        Ok(Case {
            name: file
                .name
                .clone()
                .unwrap_or_else(|| default_name.to_string()),
            description: file.description.clone().unwrap_or_default(),
            params,
            conversion,
            file,
            speed_given,
        })
    }
}

/// Largest case file read (1 MiB): a case is a few kilobytes; anything larger (or a device
/// such as /dev/zero) is refused before it is parsed.
pub const MAX_CASE_BYTES: u64 = 1 << 20;
/// Longest case name (it becomes a directory name under the output root).
pub const MAX_NAME_LEN: usize = 64;

/// Read a case file of at most [`MAX_CASE_BYTES`] as UTF-8.
pub fn read_capped(path: &Path) -> Result<String, ModelError> {
    use std::io::Read;
    let io = |message: String| ModelError::Io {
        path: path.display().to_string(),
        message,
    };
    let f = std::fs::File::open(path).map_err(|e| io(e.to_string()))?;
    let mut bytes = Vec::new();
    f.take(MAX_CASE_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| io(e.to_string()))?;
    if bytes.len() as u64 > MAX_CASE_BYTES {
        return Err(io(format!(
            "larger than the case-file cap of {MAX_CASE_BYTES} bytes (1 MiB)"
        )));
    }
    String::from_utf8(bytes).map_err(|e| io(format!("not UTF-8 text ({e})")))
}

/// A parser message cut to a short excerpt: each line at most 160 characters, at most 12
/// lines (a 50 MB one-line file must not be echoed to the terminal).
pub fn excerpt(message: &str) -> String {
    const LINE: usize = 160;
    const LINES: usize = 12;
    let mut out: Vec<String> = message
        .lines()
        .take(LINES)
        .map(|l| {
            if l.chars().count() > LINE {
                let mut t: String = l.chars().take(LINE).collect();
                t.push_str(" …");
                t
            } else {
                l.to_string()
            }
        })
        .collect();
    if message.lines().count() > LINES {
        out.push("…".into());
    }
    out.join("\n")
}

/// Whether `c` may appear in a case name.
fn name_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.')
}

/// Refuse a `name` that is not one safe path component: 1–64 characters of
/// `A–Z a–z 0–9 _ - .`, not starting with `.` (so never `.`, `..`, hidden, or a path).
pub fn check_name(name: &str) -> Result<(), ModelError> {
    let ok = !name.is_empty()
        && name.len() <= MAX_NAME_LEN
        && !name.starts_with('.')
        && name.chars().all(name_char);
    if ok {
        Ok(())
    } else {
        Err(ModelError::OutOfRange {
            field: "name".into(),
            value: format!("{:?}", excerpt(&name.chars().take(80).collect::<String>())),
            allowed: format!(
                "1–{MAX_NAME_LEN} characters of A–Z a–z 0–9 _ - . not starting with `.` (it names the output directory)"
            ),
        })
    }
}

/// A default name (the file stem) made one safe path component: other characters become
/// `_`, a leading `.` is dropped, at most 64 characters, `case` if nothing is left.
pub fn safe_name(stem: &str) -> String {
    let s: String = stem
        .trim_start_matches('.')
        .chars()
        .map(|c| if name_char(c) { c } else { '_' })
        .take(MAX_NAME_LEN)
        .collect();
    if s.is_empty() { "case".into() } else { s }
}

/// The derived physical quantities must be finite and positive (extreme gear data such as
/// `module_mm = 1e308` overflow them); the error names the gear keys they come from.
fn check_conversion(c: &crate::Conversion) -> Result<(), ModelError> {
    let geometry = "gear.module_mm, gear.pinion_teeth, gear.gear_teeth, gear.pressure_angle_deg";
    let inertia = "gear.pinion_inertia, gear.gear_inertia";
    let quantities = [
        ("base radius r1 (m)", c.r1, geometry.to_string()),
        ("base radius r2 (m)", c.r2, geometry.to_string()),
        (
            "equivalent mass m_e (kg)",
            c.equivalent_mass,
            format!("{inertia}, {geometry}"),
        ),
        (
            "natural frequency ω_n (rad/s)",
            c.omega_n,
            format!("gear.mesh_stiffness, {inertia}, {geometry}"),
        ),
    ];
    for (what, v, from) in quantities {
        if !(v.is_finite() && v > 0.0) {
            return Err(ModelError::OutOfRange {
                field: from,
                value: "(as given)".into(),
                allowed: format!(
                    "such that the derived {what} is finite and > 0 (it is {})",
                    crate::fmt_value(v)
                ),
            });
        }
    }
    for (what, v) in [
        ("length scale l_c (m)", c.length_scale),
        ("mean force F_m (N)", c.mean_force),
    ] {
        if let Some(v) = v
            && !v.is_finite()
        {
            return Err(ModelError::OutOfRange {
                field: "gear.torque, gear.length_scale".into(),
                value: "(as given)".into(),
                allowed: format!("such that the derived {what} is finite (it is {v})"),
            });
        }
    }
    Ok(())
}

impl CaseFile {
    /// Parse TOML; the error names the key and its line and column (a value checked after
    /// parsing is located at its key, a duplicate key is named with both lines).
    pub fn from_toml(text: &str) -> Result<CaseFile, String> {
        toml::from_str(text).map_err(|e| locate::toml_error(text, &e))
    }
    /// Parse JSON; the error names the key and the line.
    pub fn from_json(text: &str) -> Result<CaseFile, String> {
        serde_json::from_str(text).map_err(|e| e.to_string())
    }
    /// Speed ranges in rpm need `[gear]` to convert to Ω: the error names the first such key.
    fn require_gear_for_rpm(&self) -> Result<(), ModelError> {
        let keys = [
            (
                "map.rpm",
                self.map.as_ref().is_some_and(|m| m.rpm.is_some()),
            ),
            (
                "frc.rpm_min",
                self.frc.as_ref().is_some_and(|f| f.rpm_min.is_some()),
            ),
            (
                "frc.rpm_max",
                self.frc.as_ref().is_some_and(|f| f.rpm_max.is_some()),
            ),
            (
                "sweep.rpm",
                self.sweep.as_ref().is_some_and(|s| s.rpm.is_some()),
            ),
            (
                "margin.rpm_range",
                self.margin.as_ref().is_some_and(|m| m.rpm_range.is_some()),
            ),
        ];
        match keys.iter().find(|(_, set)| *set) {
            Some((key, _)) => Err(ModelError::Missing {
                field: "gear".into(),
                hint: format!(
                    "`{key}` is a pinion speed in rpm and needs the [gear] table (teeth, module, inertias, mesh stiffness) to convert it to Ω; or give the Ω form"
                ),
            }),
            None => Ok(()),
        }
    }

    fn validate_studies(&self) -> Result<(), ModelError> {
        if let Some(s) = &self.simulate {
            s.validate()?;
        }
        if let Some(s) = &self.floquet {
            s.validate()?;
        }
        if let Some(s) = &self.map {
            s.validate()?;
        }
        if let Some(s) = &self.frc {
            s.validate()?;
        }
        if let Some(s) = &self.sweep {
            s.validate()?;
        }
        if let Some(s) = &self.margin {
            s.validate()?;
        }
        if let Some(s) = &self.reverse {
            s.validate()?;
        }
        if let Some(s) = &self.report {
            s.validate()?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const BASE: &str = r#"
name = "baseline"
[gear]
pinion_teeth = 24
gear_teeth = 192
module_mm = 6.0
pinion_inertia = 3.255e-2
gear_inertia = 46.101
mesh_stiffness = 1e8
[model]
zeta = 0.05
omega = 0.043
fbar = 512.8
stiffness = { kind = "cosine", kappa = 0.1 }
ste = [{ order = 1, amplitude = 1538.4 }]
"#;

    fn load(text: &str) -> Result<Case, ModelError> {
        let f = CaseFile::from_toml(text).map_err(|m| ModelError::Parse {
            path: "t".into(),
            message: m,
        })?;
        Case::from_file(f, "t")
    }

    #[test]
    fn baseline_parses() {
        let c = load(BASE).unwrap();
        assert_eq!(c.params, Params::article_baseline());
        assert!(c.conversion.is_some());
    }

    #[test]
    fn unknown_key_is_an_error() {
        let e = load(&BASE.replace("zeta = 0.05", "zeta = 0.05\nzetta = 1")).unwrap_err();
        assert!(e.to_string().contains("zetta"), "{e}");
    }

    #[test]
    fn wrong_type_missing_and_conflict() {
        let e = load(&BASE.replace("zeta = 0.05", "zeta = \"high\"")).unwrap_err();
        assert!(e.to_string().contains("zeta"), "{e}");
        // No operating speed: the case loads for range commands, marked as such.
        let c = load(&BASE.replace("omega = 0.043", "")).unwrap();
        assert!(!c.speed_given && c.params.omega == PLACEHOLDER_OMEGA);
        assert!(load(BASE).unwrap().speed_given);
        let e = load(&BASE.replace(
            "mesh_stiffness = 1e8",
            "mesh_stiffness = 1e8\npinion_speed_rpm = 60",
        ))
        .unwrap_err();
        assert!(matches!(e, ModelError::Conflict { .. }), "{e}");
        let e = load(&BASE.replace("zeta = 0.05", "zeta = -0.05")).unwrap_err();
        assert!(e.to_string().contains("model.zeta"), "{e}");
        let e = load(&BASE.replace("omega = 0.043", "omega = 0.0")).unwrap_err();
        assert!(e.to_string().contains("model.omega"), "{e}");
        let e = load(&BASE.replace("zeta = 0.05", "zeta = nan")).unwrap_err();
        assert!(e.to_string().contains("model.zeta"), "{e}");
    }

    #[test]
    fn physical_case_converts() {
        let text = r#"
[gear]
pinion_teeth = 24
gear_teeth = 192
module_mm = 6.0
pinion_inertia = 3.255e-2
gear_inertia = 46.101
mesh_stiffness = 1e8
damping_ratio = 0.05
torque = 100.0
pinion_speed_rpm = 600.0
ste = [{ order = 1, amplitude = 5e-6 }]
backlash = 1e-5
stiffness = { kind = "rectangular", contact_ratio = 1.6, stiffness_ratio = 0.6 }
"#;
        let c = load(text).unwrap();
        let conv = c.conversion.unwrap();
        let lc = conv.length_scale.unwrap();
        assert!((c.params.fbar - 1.0).abs() < 1e-14);
        assert!((c.params.ste[0].amplitude - 5e-6 / lc).abs() < 1e-12);
        assert!((c.params.backlash - 1e-5 / lc).abs() < 1e-12);
        assert!((c.params.omega - conv.omega_from_rpm(600.0)).abs() < 1e-15);
    }

    #[test]
    fn json_accepted() {
        let f: CaseFile = CaseFile::from_json(
            r#"{"model": {"zeta": 0.1, "omega": 1.0, "stiffness": {"kind": "cosine", "kappa": 0.2}}}"#,
        )
        .unwrap();
        let c = Case::from_file(f, "j").unwrap();
        assert_eq!(c.params.zeta, 0.1);
        assert_eq!(c.name, "j");
    }

    const SPUR: &str = r#"
[gear]
pinion_teeth = 19
gear_teeth = 87
module_mm = 4.0
pinion_inertia = 2.0e-3
gear_inertia = 0.35
damping_ratio = 0.05
torque = 180.0
pinion_speed_rpm = 1500.0
"#;

    fn rect(c: &Case) -> (f64, f64) {
        match c.file.gear.as_ref().unwrap().stiffness {
            Some(MeshStiffness::Rectangular {
                contact_ratio,
                stiffness_ratio,
                ..
            }) => (contact_ratio, stiffness_ratio),
            ref s => panic!("{s:?}"),
        }
    }

    #[test]
    fn designer_stiffness_forms() {
        // 25 % peak-to-peak at ε_α = 1.6: r = (1 − 0.25·0.6)/(1 + 0.25·0.4) = 0.85/1.1.
        let c = load(&format!(
            "{SPUR}mesh_stiffness = 2.9e8\nstiffness = {{ kind = \"rectangular\", contact_ratio = 1.6, variation_pp = 25.0 }}\n"
        ))
        .unwrap();
        let (eps, r) = rect(&c);
        assert_eq!(eps, 1.6);
        assert!((r - 0.85 / 1.1).abs() < 1e-15, "{r}");
        // The normalised wave has exactly that peak-to-peak (k_d − k_s) about mean 1.
        let k = &c.params.stiffness;
        let (kd, ks) = (k.eval(0.0), k.eval(std::f64::consts::PI));
        assert!((kd - ks - 0.25).abs() < 1e-14, "{kd} {ks}");
        // k_max / k_min (N/m): r = k_min/k_max and k_m = 0.6 k_max + 0.4 k_min.
        let c = load(&format!(
            "{SPUR}stiffness = {{ kind = \"rectangular\", contact_ratio = 1.6, k_max = 3.4e8, k_min = 2.6e8 }}\n"
        ))
        .unwrap();
        let (_, r) = rect(&c);
        assert!((r - 2.6 / 3.4).abs() < 1e-15);
        let km = c.conversion.as_ref().unwrap().mesh_stiffness;
        assert!((km - (0.6 * 3.4e8 + 0.4 * 2.6e8)).abs() < 1e-6, "{km}");
        // Two sources of the mean stiffness conflict; none is missing.
        let e = load(&format!(
            "{SPUR}mesh_stiffness = 2.9e8\nstiffness = {{ kind = \"rectangular\", contact_ratio = 1.6, k_max = 3.4e8, k_min = 2.6e8 }}\n"
        ))
        .unwrap_err();
        assert!(e.to_string().contains("gear.mesh_stiffness"), "{e}");
        let e = load(SPUR).unwrap_err();
        assert!(e.to_string().contains("gear.mesh_stiffness"), "{e}");
        // Two shape parameters at once, or a variation beyond 100/(ε − 1) %, are refused.
        let e = load(&format!(
            "{SPUR}mesh_stiffness = 2.9e8\nstiffness = {{ kind = \"rectangular\", contact_ratio = 1.6, variation_pp = 25.0, stiffness_ratio = 0.7 }}\n"
        ))
        .unwrap_err();
        assert!(e.to_string().contains("gear.stiffness"), "{e}");
        let e = load(&format!(
            "{SPUR}mesh_stiffness = 2.9e8\nstiffness = {{ kind = \"rectangular\", contact_ratio = 1.6, variation_pp = 170.0 }}\n"
        ))
        .unwrap_err();
        assert!(e.to_string().contains("gear.stiffness.variation_pp"), "{e}");
    }

    #[test]
    fn iso6336_mean_stiffness_and_geometric_contact_ratio() {
        // No contact ratio given: ISO's geometric ε_α = 1.6901 (hand value in iso6336.rs)
        // is used for the shape and for c_γα.
        let c = load(&format!(
            "{SPUR}stiffness = {{ kind = \"rectangular\", variation_pp = 25.0 }}\n[gear.iso6336]\nface_width_mm = 15.0\n"
        ))
        .unwrap();
        let (eps, _) = rect(&c);
        assert!((eps - 1.6901).abs() < 1e-4, "{eps}");
        let km = c.conversion.as_ref().unwrap().mesh_stiffness;
        let cp = 13.36091858258243; // c′ by hand (iso6336.rs), line load 316 N/mm > 100
        assert!((km - cp * (0.75 * eps + 0.25) * 15e6).abs() < 1.0, "{km}");
    }

    #[test]
    fn total_backlash_with_direction() {
        let base = format!("{SPUR}mesh_stiffness = 2.9e8\n");
        let c = load(&format!(
            "{base}backlash_total = {{ value = 60e-6, direction = \"normal\" }}\n"
        ))
        .unwrap();
        assert!((c.file.gear.as_ref().unwrap().backlash.unwrap() - 30e-6).abs() < 1e-20);
        // Circumferential at the pitch circle: b = j_t cos α / 2 = 60 µm · cos 20° / 2.
        let c = load(&format!(
            "{base}backlash_total = {{ value = 60e-6, direction = \"circumferential\" }}\n"
        ))
        .unwrap();
        let b = c.file.gear.as_ref().unwrap().backlash.unwrap();
        assert!((b - 30e-6 * 20f64.to_radians().cos()).abs() < 1e-20, "{b}");
        let lc = c.conversion.as_ref().unwrap().length_scale.unwrap();
        assert!((c.params.backlash - b / lc).abs() < 1e-12);
        let e = load(&format!(
            "{base}backlash = 3e-5\nbacklash_total = {{ value = 60e-6, direction = \"normal\" }}\n"
        ))
        .unwrap_err();
        assert!(e.to_string().contains("backlash_total"), "{e}");
        let e = load(&format!(
            "{base}backlash_total = {{ value = 60e-6, direction = \"radial\" }}\n"
        ))
        .unwrap_err();
        assert!(
            e.to_string().contains("radial") || e.to_string().contains("direction"),
            "{e}"
        );
    }
}
