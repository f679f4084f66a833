//! The one JSON form of every study's result: what `strutt <command> --json` prints (and
//! `map.json` / `preload.json` hold) and what the Python package's `to_json()` returns are
//! built here, by the same function, so that they are the same bytes.
//!
//! Each document is the provenance (tool, version, case, case file, form, the validated
//! train, ω_ref) followed by the study's result, flattened into one object. The documents
//! are `Serialize` values: the field order is the order written here (a `serde_json::Value`
//! would sort the keys).

use crate::case::{CaseForm, TrainCase};
use crate::map::TrainMap;
use crate::modes::ModesResult;
use crate::preload::PreloadResult;
use crate::response::ResponseResult;
use serde::Serialize;
use strutt_floquet::FloquetOptions;
use strutt_model::train::GearTrain;
use strutt_train::floquet::TrainFloquetResult;

/// Provenance of every gear-train result.
#[derive(Debug, Clone, Serialize)]
pub struct Provenance<'a> {
    /// "strutt".
    pub tool: &'static str,
    /// Version.
    pub version: &'static str,
    /// Case name.
    pub case: &'a str,
    /// Case file, as the caller named it.
    pub case_file: String,
    /// The case form the train came from.
    pub form: CaseForm,
    /// The validated train.
    pub train: &'a GearTrain,
    /// Statics at the case's pre-load: mesh forces, deflections, contact state of every mesh
    /// (`contact`, `open`, `back_flank`) and release factors (absent from `modes`, whose
    /// result carries them).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub statics: Option<&'a strutt_model::train::statics::TrainStatics>,
    /// Reference natural frequency ω_ref (rad/s) of the first mesh alone: τ = ω_ref t.
    pub omega_ref: f64,
}

impl<'a> Provenance<'a> {
    /// Provenance of `case` read from `case_file`.
    pub fn of(case: &'a TrainCase, case_file: &str) -> Self {
        Provenance {
            tool: "strutt",
            version: strutt_model::VERSION,
            case: &case.name,
            case_file: case_file.to_string(),
            form: case.form,
            train: &case.train,
            statics: Some(&case.statics),
            omega_ref: case.train.scales().omega_ref,
        }
    }
}

/// A provenance followed by one result (both flattened).
#[derive(Debug, Clone, Serialize)]
pub struct Document<'a, R: Serialize> {
    /// Tool, version, case, train.
    #[serde(flatten)]
    pub provenance: Provenance<'a>,
    /// The result.
    #[serde(flatten)]
    pub result: R,
}

/// The `modes` result with the case's speed range.
#[derive(Debug, Clone, Serialize)]
pub struct ModesBody<'a> {
    /// Statics, modes, ranked resonances.
    #[serde(flatten)]
    pub result: &'a ModesResult,
    /// `[margin] rpm_range`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rpm_range: Option<[f64; 2]>,
}

/// The map with the Floquet options it was computed with.
#[derive(Debug, Clone, Serialize)]
pub struct MapBody<'a> {
    /// Options.
    pub options: &'a FloquetOptions,
    /// The map.
    #[serde(flatten)]
    pub map: &'a TrainMap,
}

/// `strutt floquet --json`.
pub fn floquet<'a>(
    case: &'a TrainCase,
    case_file: &str,
    r: &'a TrainFloquetResult,
) -> Document<'a, &'a TrainFloquetResult> {
    Document {
        provenance: Provenance::of(case, case_file),
        result: r,
    }
}

/// `strutt response --json`.
pub fn response<'a>(
    case: &'a TrainCase,
    case_file: &str,
    r: &'a ResponseResult,
) -> Document<'a, &'a ResponseResult> {
    Document {
        provenance: Provenance::of(case, case_file),
        result: r,
    }
}

/// `strutt modes --json` (with the case's `rpm_range`).
pub fn modes<'a>(
    case: &'a TrainCase,
    case_file: &str,
    r: &'a ModesResult,
) -> Document<'a, ModesBody<'a>> {
    Document {
        provenance: Provenance {
            statics: None,
            ..Provenance::of(case, case_file)
        },
        result: ModesBody {
            result: r,
            rpm_range: case.rpm_range,
        },
    }
}

/// `map.json` of `strutt map`.
pub fn map<'a>(
    case: &'a TrainCase,
    case_file: &str,
    options: &'a FloquetOptions,
    m: &'a TrainMap,
) -> Document<'a, MapBody<'a>> {
    Document {
        provenance: Provenance::of(case, case_file),
        result: MapBody { options, map: m },
    }
}

/// `strutt preload --json` (and `preload.json`).
pub fn preload<'a>(
    case: &'a TrainCase,
    case_file: &str,
    r: &'a PreloadResult,
) -> Document<'a, &'a PreloadResult> {
    Document {
        provenance: Provenance::of(case, case_file),
        result: r,
    }
}

/// The pretty text the commands print: `serde_json` pretty form and a final newline.
pub fn pretty<T: Serialize>(doc: &T) -> Result<String, serde_json::Error> {
    let mut s = serde_json::to_string_pretty(doc)?;
    s.push('\n');
    Ok(s)
}

/// The compact text of `map.json`: one line and a final newline.
pub fn compact<T: Serialize>(doc: &T) -> Result<String, serde_json::Error> {
    let mut s = serde_json::to_string(doc)?;
    s.push('\n');
    Ok(s)
}
