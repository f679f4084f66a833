//! `strutt._strutt` — the extension module of the Python package `strutt`.
//!
//! A thin layer over the application layer (`strutt-study`): a case is loaded and validated
//! by [`strutt_study::TrainCase`] exactly as the CLI loads it, each analysis is the study
//! function the CLI calls, and each result's `to_json()` is built by [`strutt_study::json`],
//! the function the CLI prints. The GIL is released while a study runs; the numeric fields of
//! the results are numpy arrays made from the engine's `f64` values (no rounding on the way).
//! The public, documented functions are the Python wrappers in `python/strutt/__init__.py`.

use num_complex::Complex64;
use numpy::{PyArray1, PyArray2, PyReadonlyArray1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::PyDict;
use serde::Serialize;
use std::sync::Arc;
use std::time::Instant;
use strutt_floquet::FloquetOptions;
use strutt_model::case::CaseFile;
use strutt_model::error::ModelError;
use strutt_study::map::{MapParameter, TrainMap};
use strutt_study::modes::ModesResult;
use strutt_study::preload::PreloadResult;
use strutt_study::response::ResponseResult;
use strutt_study::{StudyError, TrainCase};
use strutt_train::floquet::{DriveInstability, TrainFloquetResult, Verdict};
use strutt_train::preload::{Feasibility, PreloadSweep};

/// The Liouville check of every Floquet result: residual ≤ LIOUVILLE_FACTOR × tolerance
/// (the CLI's rule: beyond it the multipliers are not trustworthy, a numerical failure).
const LIOUVILLE_FACTOR: f64 = 1e3;

// ---------------------------------------------------------------------------------------
// Errors: StudyError → strutt.InputError / strutt.NumericalError (defined in
// strutt/_errors.py, so that they carry Python docstrings and attributes).

static ERRORS: PyOnceLock<Py<PyModule>> = PyOnceLock::new();

fn errors(py: Python<'_>) -> PyResult<&Bound<'_, PyModule>> {
    Ok(ERRORS
        .get_or_try_init(py, || py.import("strutt._errors").map(|m| m.unbind()))?
        .bind(py))
}

/// `strutt.InputError(message, field, value, allowed)`.
fn input_error(
    py: Python<'_>,
    message: String,
    field: Option<String>,
    value: Option<String>,
    allowed: Option<String>,
) -> PyErr {
    match errors(py).and_then(|m| m.getattr("InputError")) {
        Ok(cls) => match cls.call1((message.clone(), field, value, allowed)) {
            Ok(e) => PyErr::from_value(e),
            Err(e) => e,
        },
        Err(_) => PyValueError::new_err(message),
    }
}

/// `strutt.NumericalError(message)`.
fn numerical_error(py: Python<'_>, message: String) -> PyErr {
    match errors(py).and_then(|m| m.getattr("NumericalError")) {
        Ok(cls) => match cls.call1((message.clone(),)) {
            Ok(e) => PyErr::from_value(e),
            Err(e) => e,
        },
        Err(_) => pyo3::exceptions::PyArithmeticError::new_err(message),
    }
}

/// A parser message "… unknown field `key`, expected one of …": the key and what is allowed.
fn parse_key(message: &str) -> (Option<String>, Option<String>) {
    for lead in ["unknown field `", "missing field `", "unknown variant `"] {
        if let Some(i) = message.find(lead) {
            let rest = &message[i + lead.len()..];
            if let Some(j) = rest.find('`') {
                let key = rest[..j].to_string();
                let allowed = rest[j + 1..]
                    .trim_start_matches(',')
                    .trim()
                    .lines()
                    .next()
                    .map(str::to_string)
                    .filter(|s| !s.is_empty());
                return (Some(key), allowed);
            }
        }
    }
    (None, None)
}

/// A CLI flag in a field or message as the Python argument: `--mesh-phase` → `mesh_phase`.
fn python_name(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    let mut rest = s;
    while let Some(i) = rest.find("--") {
        out.push_str(&rest[..i]);
        let tail = &rest[i + 2..];
        let end = tail
            .find(|c: char| !(c.is_ascii_alphanumeric() || c == '-'))
            .unwrap_or(tail.len());
        if end == 0 {
            out.push_str("--");
        } else {
            out.push_str(&tail[..end].replace('-', "_"));
        }
        rest = &tail[end..];
    }
    out.push_str(rest);
    out
}

fn study_error(py: Python<'_>, e: StudyError) -> PyErr {
    let e = match e {
        StudyError::Input(ModelError::OutOfRange {
            field,
            value,
            allowed,
        }) => StudyError::Input(ModelError::OutOfRange {
            field: python_name(&field),
            value,
            allowed: python_name(&allowed),
        }),
        StudyError::Input(ModelError::Missing { field, hint }) => {
            StudyError::Input(ModelError::Missing {
                field: python_name(&field),
                hint: python_name(&hint),
            })
        }
        other => other,
    };
    let message = e.to_string();
    match e {
        StudyError::Input(m) => match m {
            ModelError::OutOfRange {
                field,
                value,
                allowed,
            } => input_error(py, message, Some(field), Some(value), Some(allowed)),
            ModelError::Missing { field, hint } => {
                input_error(py, message, Some(field), None, Some(hint))
            }
            ModelError::Conflict {
                field,
                first,
                second,
            } => input_error(
                py,
                message,
                Some(field),
                Some(format!("{first} and {second}")),
                Some("exactly one".into()),
            ),
            ModelError::Parse { message: m, .. } => {
                let (key, allowed) = parse_key(&m);
                input_error(py, message, key, None, allowed)
            }
            ModelError::Io { path, .. } => {
                input_error(py, message, Some("path".into()), Some(path), None)
            }
        },
        StudyError::Numerical(s) => numerical_error(py, format!("numerical failure: {s}")),
    }
}

fn json_error(py: Python<'_>, e: serde_json::Error) -> PyErr {
    numerical_error(py, format!("cannot serialize the result: {e}"))
}

// ---------------------------------------------------------------------------------------
// Helpers.

fn f64s<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v)
}

fn grid2<'py>(
    py: Python<'py>,
    rows: &[Vec<f64>],
    width: usize,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    if rows.is_empty() {
        return Ok(PyArray2::zeros(py, [0, width], false));
    }
    PyArray2::from_vec2(py, rows).map_err(|e| PyValueError::new_err(e.to_string()))
}

/// A serializable value as Python objects (through `json.loads`, exact for f64).
fn to_py<'py, T: Serialize + ?Sized>(py: Python<'py>, v: &T) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(v).map_err(|e| json_error(py, e))?;
    py.import("json")?.call_method1("loads", (text,))
}

fn verdict_name(v: Verdict) -> &'static str {
    match v {
        Verdict::Stable => "stable",
        Verdict::Marginal => "marginal",
        Verdict::Unstable => "unstable",
    }
}

fn verdict_code(v: Verdict) -> i8 {
    match v {
        Verdict::Stable => 0,
        Verdict::Marginal => 1,
        Verdict::Unstable => 2,
    }
}

fn instability_name(i: Option<DriveInstability>) -> Option<&'static str> {
    i.map(|i| match i {
        DriveInstability::Flip => "flip",
        DriveInstability::Divergence => "divergence",
        DriveInstability::NeimarkSacker => "neimark_sacker",
    })
}

fn instability_code(s: &str) -> i8 {
    match s {
        "flip" => 1,
        "divergence" => 2,
        "neimark_sacker" => 3,
        _ => 0,
    }
}

fn options(py: Python<'_>, tolerance: Option<f64>) -> PyResult<FloquetOptions> {
    let opts = FloquetOptions {
        tolerance: tolerance.unwrap_or(strutt_floquet::DEFAULT_TOLERANCE),
        ..FloquetOptions::default()
    };
    opts.validate().map_err(|e| {
        input_error(
            py,
            e.to_string(),
            Some("tolerance".into()),
            Some(format!("{}", opts.tolerance)),
            Some("in [1e-14, 1e-2]".into()),
        )
    })?;
    Ok(opts)
}

/// Run `f` with the GIL released; a StudyError becomes the Python exception.
fn detached<T: Send>(
    py: Python<'_>,
    f: impl FnOnce() -> Result<T, StudyError> + Send,
) -> PyResult<T> {
    py.detach(f).map_err(|e| study_error(py, e))
}

// ---------------------------------------------------------------------------------------
// Cases.

/// A validated case: a gear train (from `[train]`, `[drive]` or `[gear]`), its statics and
/// operating range. Made by `strutt.load_case`, `strutt.case_from_toml`, `strutt.case_from_dict`.
#[pyclass(name = "Case", module = "strutt", frozen)]
struct PyCase {
    case: Arc<TrainCase>,
    /// The name recorded as `case_file` in every result's JSON.
    source: String,
}

#[pymethods]
impl PyCase {
    /// Case name.
    #[getter]
    fn name(&self) -> &str {
        &self.case.name
    }
    /// Description.
    #[getter]
    fn description(&self) -> &str {
        &self.case.description
    }
    /// The case form: "train", "drive" or "single_mesh".
    #[getter]
    fn form(&self) -> &'static str {
        match self.case.form {
            strutt_study::CaseForm::Train => "train",
            strutt_study::CaseForm::Drive => "drive",
            strutt_study::CaseForm::SingleMesh => "single_mesh",
        }
    }
    /// Where the case came from (the path as given, "<toml>" or "<dict>"): `case_file` in
    /// every result's JSON.
    #[getter]
    fn source(&self) -> &str {
        &self.source
    }
    /// Body names (one rotational degree of freedom each).
    #[getter]
    fn bodies(&self) -> Vec<String> {
        self.case
            .train
            .bodies
            .iter()
            .map(|b| b.name.clone())
            .collect()
    }
    /// Mesh names.
    #[getter]
    fn meshes(&self) -> Vec<String> {
        self.case
            .train
            .meshes
            .iter()
            .map(|m| m.name.clone())
            .collect()
    }
    /// Spring names.
    #[getter]
    fn springs(&self) -> Vec<String> {
        self.case
            .train
            .springs
            .iter()
            .map(|s| s.name.clone())
            .collect()
    }
    /// The input body (whose speed is `rpm`).
    #[getter]
    fn input_body(&self) -> String {
        self.case.train.bodies[self.case.train.input].name.clone()
    }
    /// The case's input speed (rpm), if it gives one.
    #[getter]
    fn speed_rpm(&self) -> Option<f64> {
        self.case.train.speed_rpm
    }
    /// `[margin] rpm_range` (rpm), if given.
    #[getter]
    fn rpm_range(&self) -> Option<(f64, f64)> {
        self.case.rpm_range.map(|[a, b]| (a, b))
    }
    /// Pre-load magnitude of the case (N m; 0 without a pre-load pattern).
    #[getter]
    fn preload(&self) -> f64 {
        self.case.train.preload_magnitude()
    }
    /// Reference natural frequency ω_ref (rad/s) of the first mesh alone (τ = ω_ref t).
    #[getter]
    fn omega_ref(&self) -> f64 {
        self.case.train.scales().omega_ref
    }
    /// Static mesh forces at mean stiffness and the case's pre-load (N), one per mesh.
    #[getter]
    fn static_force<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        f64s(py, &self.case.statics.force)
    }
    /// The validated train and its statics as plain Python objects.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let d = PyDict::new(py);
        d.set_item("case", &self.case.name)?;
        d.set_item("form", self.form())?;
        d.set_item("train", to_py(py, &self.case.train)?)?;
        d.set_item("statics", to_py(py, &self.case.statics)?)?;
        d.set_item("rpm_range", self.rpm_range())?;
        Ok(d.into_any())
    }
    /// The case with `kappa` (κ of every cosine mesh, [0, 1]) and/or `mesh_phase` (γ of
    /// `mesh`, mesh cycles in [0, 1); default mesh: the second of a two-mesh train) applied,
    /// checked as the CLI's `--kappa`, `--mesh-phase` and `--mesh`.
    #[pyo3(signature = (*, kappa=None, mesh_phase=None, mesh=None))]
    fn with_overrides(
        &self,
        py: Python<'_>,
        kappa: Option<f64>,
        mesh_phase: Option<f64>,
        mesh: Option<String>,
    ) -> PyResult<PyCase> {
        let o = strutt_study::Overrides {
            kappa,
            mesh_phase,
            mesh,
        };
        let case = (*self.case).clone();
        let case = detached(py, || case.with_overrides(&o))?;
        Ok(PyCase {
            case: Arc::new(case),
            source: self.source.clone(),
        })
    }
    fn __repr__(&self) -> String {
        let t = &self.case.train;
        format!(
            "<strutt.Case {:?} ({}): {} bodies, {} meshes, {} springs>",
            self.case.name,
            self.form(),
            t.bodies.len(),
            t.meshes.len(),
            t.springs.len()
        )
    }
}

#[pyfunction]
fn load_case(py: Python<'_>, path: std::path::PathBuf, source: String) -> PyResult<PyCase> {
    let case = detached(py, || TrainCase::load(&path))?;
    Ok(PyCase {
        case: Arc::new(case),
        source,
    })
}

#[pyfunction]
#[pyo3(signature = (text, name, source, is_json))]
fn case_from_text(
    py: Python<'_>,
    text: String,
    name: String,
    source: String,
    is_json: bool,
) -> PyResult<PyCase> {
    let case = detached(py, || {
        let file = if is_json {
            CaseFile::from_json(&text)
        } else {
            CaseFile::from_toml(&text)
        }
        .map_err(|message| ModelError::Parse {
            path: source.clone(),
            message,
        })?;
        TrainCase::from_file(file, &name)
    })?;
    Ok(PyCase {
        case: Arc::new(case),
        source,
    })
}

// ---------------------------------------------------------------------------------------
// modes.

/// Statics, natural modes with modal damping, resonances ranked by their excitation.
#[pyclass(name = "ModesResult", module = "strutt", frozen)]
struct PyModes {
    case: Arc<TrainCase>,
    source: String,
    r: ModesResult,
}

#[pymethods]
impl PyModes {
    /// Natural frequencies (Hz), ascending, at mean stiffness in the static contact state.
    #[getter]
    fn frequency_hz<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let v: Vec<f64> = self.r.modes.iter().map(|m| m.mode.frequency_hz).collect();
        PyArray1::from_vec(py, v)
    }
    /// ω_i / ω_ref (non-dimensional).
    #[getter]
    fn omega<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let v: Vec<f64> = self.r.modes.iter().map(|m| m.mode.omega).collect();
        PyArray1::from_vec(py, v)
    }
    /// Modal damping ratios (from the damped eigenvalues).
    #[getter]
    fn damping_ratio<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let v: Vec<f64> = self.r.modes.iter().map(|m| m.damping_ratio).collect();
        PyArray1::from_vec(py, v)
    }
    /// Mass-normalised mode shapes, one row per mode, one column per body
    /// (rad·sqrt(kg m²)⁻¹).
    #[getter]
    fn shapes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let rows: Vec<Vec<f64>> = self.r.modes.iter().map(|m| m.mode.shape.clone()).collect();
        grid2(py, &rows, self.case.train.bodies.len())
    }
    /// Mode labels.
    #[getter]
    fn labels(&self) -> Vec<String> {
        self.r.modes.iter().map(|m| m.mode.label.clone()).collect()
    }
    /// Forced resonances, strongest first (list of dicts, as in the JSON).
    #[getter]
    fn forced<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.r.forced)
    }
    /// Parametric resonances (primary and sum), strongest first (list of dicts).
    #[getter]
    fn parametric<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.r.parametric)
    }
    /// Statics at the case's pre-load (dict, as in the JSON).
    #[getter]
    fn statics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.r.statics)
    }
    /// The JSON text `strutt modes CASE --json` prints (same bytes for the same case path).
    /// `to_json()` as Python objects (dicts, lists, floats: the same values).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let text = self.to_json(py)?;
        py.import("json")?.call_method1("loads", (text,))
    }
    /// The JSON text of the CLI.
    fn to_json(&self, py: Python<'_>) -> PyResult<String> {
        strutt_study::json::pretty(&strutt_study::json::modes(
            &self.case,
            &self.source,
            &self.r,
        ))
        .map_err(|e| json_error(py, e))
    }
    fn __repr__(&self) -> String {
        format!("<strutt.ModesResult {} modes>", self.r.modes.len())
    }
}

#[pyfunction]
fn modes(py: Python<'_>, case: &PyCase, orders: u32) -> PyResult<PyModes> {
    let c = case.case.clone();
    let r = detached(py, || {
        strutt_study::modes::modes_study(&c, orders, c.rpm_range)
    })?;
    Ok(PyModes {
        case: c,
        source: case.source.clone(),
        r,
    })
}

// ---------------------------------------------------------------------------------------
// floquet.

/// Floquet multipliers over the common period at one speed, ρ ± δρ, verdict.
#[pyclass(name = "FloquetResult", module = "strutt", frozen)]
struct PyFloquet {
    case: Arc<TrainCase>,
    source: String,
    r: TrainFloquetResult,
}

#[pymethods]
impl PyFloquet {
    /// Input speed (rpm).
    #[getter]
    fn rpm(&self) -> f64 {
        self.r.rpm
    }
    /// Floquet multipliers μ (complex128), descending modulus.
    #[getter]
    fn multipliers<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<Complex64>> {
        PyArray1::from_slice(py, &self.r.multipliers)
    }
    /// Error estimate δμ of each multiplier.
    #[getter]
    fn multiplier_errors<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        f64s(py, &self.r.multiplier_errors)
    }
    /// Floquet exponents ln μ / T (complex128, per unit τ = ω_ref t).
    #[getter]
    fn exponents<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<Complex64>> {
        PyArray1::from_slice(py, &self.r.exponents)
    }
    /// Spectral radius ρ = max |μ|.
    #[getter]
    fn spectral_radius(&self) -> f64 {
        self.r.spectral_radius
    }
    /// Error bound δρ of ρ.
    #[getter]
    fn spectral_radius_error(&self) -> f64 {
        self.r.spectral_radius_error
    }
    /// Margin 1 − ρ.
    #[getter]
    fn margin(&self) -> f64 {
        self.r.margin
    }
    /// "stable" (ρ + δρ < 1), "marginal" or "unstable" (ρ − δρ > 1).
    #[getter]
    fn verdict(&self) -> &'static str {
        verdict_name(self.r.verdict)
    }
    /// How stability is lost: "flip", "divergence", "neimark_sacker", or None.
    #[getter]
    fn instability(&self) -> Option<&'static str> {
        instability_name(self.r.instability)
    }
    /// The tongue an unstable point is in (dict, as in the JSON), or None.
    #[getter]
    fn tongue<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.r.tongue.as_ref().map(|t| to_py(py, t)).transpose()
    }
    /// arg μ / T of the dominant multiplier (per unit τ).
    #[getter]
    fn floquet_frequency(&self) -> f64 {
        self.r.floquet_frequency
    }
    /// Liouville residual |det Φ / exp(−T tr Ĉ) − 1|.
    #[getter]
    fn liouville_residual(&self) -> f64 {
        self.r.liouville_residual
    }
    /// Common period T (non-dimensional, τ = ω_ref t).
    #[getter]
    fn period(&self) -> f64 {
        self.r.period
    }
    /// Common period T (s).
    #[getter]
    fn period_s(&self) -> f64 {
        self.r.period_s
    }
    /// The monodromy matrix Φ(T) in the system's state coordinates.
    #[getter]
    fn monodromy<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let n = self.r.monodromy.len();
        grid2(py, &self.r.monodromy, n)
    }
    /// The JSON text `strutt floquet CASE --rpm RPM --json` prints.
    /// `to_json()` as Python objects (dicts, lists, floats: the same values).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let text = self.to_json(py)?;
        py.import("json")?.call_method1("loads", (text,))
    }
    /// The JSON text of the CLI.
    fn to_json(&self, py: Python<'_>) -> PyResult<String> {
        strutt_study::json::pretty(&strutt_study::json::floquet(
            &self.case,
            &self.source,
            &self.r,
        ))
        .map_err(|e| json_error(py, e))
    }
    fn __repr__(&self) -> String {
        format!(
            "<strutt.FloquetResult {} rpm: ρ = {} ± {:.1e}, {}>",
            self.r.rpm,
            self.r.spectral_radius,
            self.r.spectral_radius_error,
            verdict_name(self.r.verdict)
        )
    }
}

fn liouville_check(py: Python<'_>, residual: f64, tolerance: f64, what: &str) -> PyResult<()> {
    let bound = LIOUVILLE_FACTOR * tolerance;
    if residual.is_nan() || residual > bound {
        return Err(numerical_error(
            py,
            format!(
                "the Liouville check failed: residual {residual:.3e} > {bound:.1e} (1e3 × tolerance); the multipliers are not trustworthy ({what})"
            ),
        ));
    }
    Ok(())
}

#[pyfunction]
#[pyo3(signature = (case, rpm, tolerance))]
fn floquet(
    py: Python<'_>,
    case: &PyCase,
    rpm: Option<f64>,
    tolerance: Option<f64>,
) -> PyResult<PyFloquet> {
    let opts = options(py, tolerance)?;
    let c = case.case.clone();
    let r = detached(py, || strutt_study::floquet::floquet_study(&c, rpm, &opts))?;
    liouville_check(
        py,
        r.liouville_residual,
        opts.tolerance,
        &format!("{} rpm", r.rpm),
    )?;
    Ok(PyFloquet {
        case: c,
        source: case.source.clone(),
        r,
    })
}

/// `n` Floquet analyses at `rpm` inside Rust (no Python between them): the time (s) the
/// computation alone takes, to measure the Python layer's overhead against.
#[pyfunction]
#[pyo3(signature = (case, rpm, n, tolerance))]
fn _time_floquet(
    py: Python<'_>,
    case: &PyCase,
    rpm: Option<f64>,
    n: usize,
    tolerance: Option<f64>,
) -> PyResult<f64> {
    let opts = options(py, tolerance)?;
    let c = case.case.clone();
    detached(py, || {
        let t0 = Instant::now();
        for _ in 0..n {
            std::hint::black_box(strutt_study::floquet::floquet_study(&c, rpm, &opts)?);
        }
        Ok(t0.elapsed().as_secs_f64())
    })
}

// ---------------------------------------------------------------------------------------
// map.

/// A stability map over input speed × one parameter.
#[pyclass(name = "MapResult", module = "strutt", frozen)]
struct PyMap {
    case: Arc<TrainCase>,
    source: String,
    options: FloquetOptions,
    m: TrainMap,
}

#[pymethods]
impl PyMap {
    /// The second axis: a dict {"kind": "mesh_phase" | "variation" | "kappa" |
    /// "spring_stiffness", and the mesh or spring names}.
    #[getter]
    fn parameter<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.m.parameter)
    }
    /// Axis label of the parameter, with its unit.
    #[getter]
    fn parameter_label(&self) -> String {
        self.m.parameter.label()
    }
    /// Input speeds (rpm): the columns.
    #[getter]
    fn rpm<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        f64s(py, &self.m.rpm)
    }
    /// Parameter values: the rows.
    #[getter]
    fn values<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        f64s(py, &self.m.values)
    }
    /// ρ[row, column] (rows: values, columns: rpm).
    #[getter]
    fn spectral_radius<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        grid2(py, &self.m.spectral_radius, self.m.rpm.len())
    }
    /// δρ[row, column].
    #[getter]
    fn spectral_radius_error<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        grid2(py, &self.m.spectral_radius_error, self.m.rpm.len())
    }
    /// ln ρ / T (per unit τ = ω_ref t).
    #[getter]
    fn exponent<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        grid2(py, &self.m.exponent, self.m.rpm.len())
    }
    /// Verdict class grid (int8): 0 stable, 1 marginal, 2 unstable (`strutt.VERDICTS`).
    #[getter]
    fn verdict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<i8>>> {
        let rows: Vec<Vec<i8>> = self
            .m
            .verdict
            .iter()
            .map(|r| r.iter().map(|&v| verdict_code(v)).collect())
            .collect();
        if rows.is_empty() {
            return Ok(PyArray2::zeros(py, [0, self.m.rpm.len()], false));
        }
        PyArray2::from_vec2(py, &rows).map_err(|e| PyValueError::new_err(e.to_string()))
    }
    /// Instability class grid (int8): 0 none, 1 flip, 2 divergence, 3 neimark_sacker
    /// (`strutt.INSTABILITIES`).
    #[getter]
    fn instability<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<i8>>> {
        let rows: Vec<Vec<i8>> = self
            .m
            .instability
            .iter()
            .map(|r| r.iter().map(|s| instability_code(s)).collect())
            .collect();
        if rows.is_empty() {
            return Ok(PyArray2::zeros(py, [0, self.m.rpm.len()], false));
        }
        PyArray2::from_vec2(py, &rows).map_err(|e| PyValueError::new_err(e.to_string()))
    }
    /// The refined boundaries ρ = 1 as arrays: value, rpm, rpm_error (bracket, rpm), entering
    /// (bool: stable below, unstable above), instability (int8 class).
    #[getter]
    fn boundaries<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let b = &self.m.boundaries;
        let d = PyDict::new(py);
        d.set_item("value", PyArray1::from_iter(py, b.iter().map(|x| x.value)))?;
        d.set_item("rpm", PyArray1::from_iter(py, b.iter().map(|x| x.rpm)))?;
        d.set_item(
            "rpm_error",
            PyArray1::from_iter(py, b.iter().map(|x| x.rpm_error)),
        )?;
        d.set_item(
            "entering",
            PyArray1::from_iter(py, b.iter().map(|x| x.entering)),
        )?;
        d.set_item(
            "instability",
            PyArray1::from_iter(
                py,
                b.iter()
                    .map(|x| instability_code(instability_name(x.instability).unwrap_or("none"))),
            ),
        )?;
        Ok(d)
    }
    /// Fraction of stable grid points.
    #[getter]
    fn stable_fraction(&self) -> f64 {
        self.m.stable_fraction
    }
    /// Largest Liouville residual over the grid.
    #[getter]
    fn liouville_residual_max(&self) -> f64 {
        self.m.liouville_residual_max
    }
    /// The text of `map.json` that `strutt map CASE … --out DIR` writes (same bytes).
    /// `to_json()` as Python objects (dicts, lists, floats: the same values).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let text = self.to_json(py)?;
        py.import("json")?.call_method1("loads", (text,))
    }
    /// The JSON text of the CLI.
    fn to_json(&self, py: Python<'_>) -> PyResult<String> {
        strutt_study::json::compact(&strutt_study::json::map(
            &self.case,
            &self.source,
            &self.options,
            &self.m,
        ))
        .map_err(|e| json_error(py, e))
    }
    fn __repr__(&self) -> String {
        format!(
            "<strutt.MapResult {} values × {} speeds, stable fraction {}>",
            self.m.values.len(),
            self.m.rpm.len(),
            self.m.stable_fraction
        )
    }
}

#[pyfunction]
#[pyo3(signature = (case, rpm, kind, values, names, tolerance, threads, refine))]
#[allow(clippy::too_many_arguments)]
fn map(
    py: Python<'_>,
    case: &PyCase,
    rpm: PyReadonlyArray1<'_, f64>,
    kind: &str,
    values: PyReadonlyArray1<'_, f64>,
    names: Option<Vec<String>>,
    tolerance: Option<f64>,
    threads: Option<usize>,
    refine: bool,
) -> PyResult<PyMap> {
    let opts = options(py, tolerance)?;
    let rpm = rpm.as_slice()?.to_vec();
    let values = values.as_slice()?.to_vec();
    let train = &case.case.train;
    let mesh_names: Vec<String> = train.meshes.iter().map(|m| m.name.clone()).collect();
    // The CLI's defaults for each axis.
    let parameter = match kind {
        "mesh_phase" => MapParameter::MeshPhase {
            mesh: match names.as_deref() {
                Some([one]) => one.clone(),
                Some(more) => {
                    return Err(input_error(
                        py,
                        format!("invalid `mesh` = {more:?}: a mesh-phase map varies one mesh"),
                        Some("mesh".into()),
                        Some(format!("{more:?}")),
                        Some("one mesh name".into()),
                    ));
                }
                None => {
                    let m = case
                        .case
                        .phase_mesh(None, "mesh")
                        .map_err(|e| study_error(py, e))?;
                    mesh_names[m].clone()
                }
            },
        },
        "variation" => MapParameter::Variation {
            meshes: names.unwrap_or_else(|| vec![mesh_names[0].clone()]),
        },
        "kappa" => MapParameter::Kappa {
            meshes: names.unwrap_or_else(|| {
                let cosine: Vec<String> = train
                    .meshes
                    .iter()
                    .filter(|m| matches!(m.shape, strutt_model::MeshStiffness::Cosine { .. }))
                    .map(|m| m.name.clone())
                    .collect();
                if cosine.len() == train.meshes.len() {
                    cosine
                } else {
                    mesh_names.clone()
                }
            }),
        },
        "spring_stiffness" => {
            let springs: Vec<String> = train.springs.iter().map(|s| s.name.clone()).collect();
            MapParameter::SpringStiffness {
                springs: names.unwrap_or_else(|| {
                    if case.case.form == strutt_study::CaseForm::Drive {
                        springs.clone()
                    } else {
                        springs.iter().take(1).cloned().collect()
                    }
                }),
            }
        }
        other => {
            return Err(input_error(
                py,
                format!("unknown map parameter {other:?}"),
                Some("parameter".into()),
                Some(other.into()),
                Some("mesh_phase, variation, kappa or spring_stiffness".into()),
            ));
        }
    };
    if threads == Some(0) {
        return Err(input_error(
            py,
            "invalid `threads` = 0: must be ≥ 1".into(),
            Some("threads".into()),
            Some("0".into()),
            Some("≥ 1".into()),
        ));
    }
    let c = case.case.clone();
    let m = detached(py, || {
        strutt_map::in_pool(threads, || {
            strutt_study::map::map_study_with(&c, &rpm, parameter, &values, &opts, refine)
        })
        .map_err(|e| {
            StudyError::Input(ModelError::OutOfRange {
                field: "threads".into(),
                value: format!("{threads:?}"),
                allowed: e.to_string(),
            })
        })?
    })?;
    liouville_check(
        py,
        m.liouville_residual_max,
        opts.tolerance,
        "the map's largest",
    )?;
    Ok(PyMap {
        case: c,
        source: case.source.clone(),
        options: opts,
        m,
    })
}

// ---------------------------------------------------------------------------------------
// response.

/// The periodic forced response at one speed with its validity check.
#[pyclass(name = "ResponseResult", module = "strutt", frozen)]
struct PyResponse {
    case: Arc<TrainCase>,
    source: String,
    r: ResponseResult,
}

#[pymethods]
impl PyResponse {
    /// Input speed (rpm).
    #[getter]
    fn rpm(&self) -> f64 {
        self.r.response.rpm
    }
    /// Common period (s).
    #[getter]
    fn period_s(&self) -> f64 {
        self.r.response.period_s
    }
    /// Pre-load magnitude (N m).
    #[getter]
    fn preload(&self) -> f64 {
        self.r.response.preload
    }
    /// Every engaged mesh closed over the whole period: the linear orbit is the response.
    #[getter]
    fn valid(&self) -> bool {
        self.r.valid
    }
    /// The meshes that open on the linear orbit, with their minimum force (N).
    #[getter]
    fn opening(&self) -> Vec<(String, f64)> {
        self.r.opening.clone()
    }
    /// Mesh names (the order of the per-mesh arrays).
    #[getter]
    fn mesh_names(&self) -> Vec<String> {
        self.r
            .response
            .meshes
            .iter()
            .map(|m| m.name.clone())
            .collect()
    }
    /// Smallest mesh force over the period (N), per mesh.
    #[getter]
    fn force_min<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_iter(py, self.r.response.meshes.iter().map(|m| m.force.min))
    }
    /// Largest mesh force over the period (N), per mesh.
    #[getter]
    fn force_max<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_iter(py, self.r.response.meshes.iter().map(|m| m.force.max))
    }
    /// Static mesh force at mean stiffness (N), per mesh.
    #[getter]
    fn static_force<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_iter(py, self.r.response.meshes.iter().map(|m| m.static_force))
    }
    /// Dynamic factor K_v = max F / static F per mesh (NaN where the static force is ≤ 0).
    #[getter]
    fn dynamic_factor<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_iter(
            py,
            self.r
                .response
                .meshes
                .iter()
                .map(|m| m.dynamic_factor.unwrap_or(f64::NAN)),
        )
    }
    /// Smallest and largest mesh deflection (m), per mesh: shape (meshes, 2).
    #[getter]
    fn deflection<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let rows: Vec<Vec<f64>> = self
            .r
            .response
            .meshes
            .iter()
            .map(|m| vec![m.deflection.min, m.deflection.max])
            .collect();
        grid2(py, &rows, 2)
    }
    /// Position error about the kinematic motion (arcsec), per body: shape (bodies, 2) of
    /// (min, max).
    #[getter]
    fn angle_arcsec<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let rows: Vec<Vec<f64>> = self
            .r
            .response
            .bodies
            .iter()
            .map(|b| vec![b.angle_arcsec.min, b.angle_arcsec.max])
            .collect();
        grid2(py, &rows, 2)
    }
    /// The JSON text `strutt response CASE --rpm RPM --json` prints.
    /// `to_json()` as Python objects (dicts, lists, floats: the same values).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let text = self.to_json(py)?;
        py.import("json")?.call_method1("loads", (text,))
    }
    /// The JSON text of the CLI.
    fn to_json(&self, py: Python<'_>) -> PyResult<String> {
        strutt_study::json::pretty(&strutt_study::json::response(
            &self.case,
            &self.source,
            &self.r,
        ))
        .map_err(|e| json_error(py, e))
    }
    fn __repr__(&self) -> String {
        format!(
            "<strutt.ResponseResult {} rpm, {}>",
            self.r.response.rpm,
            if self.r.valid {
                "valid"
            } else {
                "a mesh opens"
            }
        )
    }
}

#[pyfunction]
#[pyo3(signature = (case, rpm))]
fn response(py: Python<'_>, case: &PyCase, rpm: Option<f64>) -> PyResult<PyResponse> {
    let c = case.case.clone();
    let r = detached(py, || strutt_study::response::response_study(&c, rpm))?;
    Ok(PyResponse {
        case: c,
        source: case.source.clone(),
        r,
    })
}

// ---------------------------------------------------------------------------------------
// preload.

/// Arrays of one pre-load sweep: required, upper end, feasible.
fn sweep_arrays<'py>(py: Python<'py>, w: &PreloadSweep) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item(
        "rpm",
        PyArray1::from_iter(py, w.points.iter().map(|p| p.rpm)),
    )?;
    d.set_item(
        "required",
        PyArray1::from_iter(py, w.points.iter().map(|p| p.required.unwrap_or(f64::NAN))),
    )?;
    d.set_item(
        "upper",
        PyArray1::from_iter(
            py,
            w.points.iter().map(|p| match &p.feasibility {
                Feasibility::Interval { hi: Some(h), .. } => h.value,
                Feasibility::Interval { hi: None, .. } => f64::INFINITY,
                Feasibility::Empty { .. } => f64::NAN,
            }),
        ),
    )?;
    d.set_item(
        "feasible",
        PyArray1::from_iter(
            py,
            w.points
                .iter()
                .map(|p| matches!(p.feasibility, Feasibility::Interval { .. })),
        ),
    )?;
    Ok(d)
}

/// Pre-load sizing over a speed sweep, or over speed × one mesh's phase.
#[pyclass(name = "PreloadResult", module = "strutt", frozen)]
struct PyPreload {
    case: Arc<TrainCase>,
    source: String,
    r: PreloadResult,
}

#[pymethods]
impl PyPreload {
    /// "sweep" (the case's phases) or "map" (speed × one mesh's phase).
    #[getter]
    fn kind(&self) -> &'static str {
        match self.r {
            PreloadResult::Sweep { .. } => "sweep",
            PreloadResult::Map(_) => "map",
        }
    }
    /// Input speeds (rpm).
    #[getter]
    fn rpm<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        match &self.r {
            PreloadResult::Sweep { sweep, .. } => {
                PyArray1::from_iter(py, sweep.points.iter().map(|p| p.rpm))
            }
            PreloadResult::Map(m) => f64s(py, &m.rpms),
        }
    }
    /// Required pre-load (N m) per speed (sweep: shape (speeds,); map: shape (phases,
    /// speeds)); NaN where no pre-load keeps every mesh closed.
    #[getter]
    fn required<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let row = |w: &PreloadSweep| -> Vec<f64> {
            w.points
                .iter()
                .map(|p| p.required.unwrap_or(f64::NAN))
                .collect()
        };
        match &self.r {
            PreloadResult::Sweep { sweep, .. } => Ok(PyArray1::from_vec(py, row(sweep)).into_any()),
            PreloadResult::Map(m) => {
                let rows: Vec<Vec<f64>> = m.sweeps.iter().map(row).collect();
                Ok(grid2(py, &rows, m.rpms.len())?.into_any())
            }
        }
    }
    /// Upper end of the feasible interval (N m) per speed (inf: unbounded, NaN: empty);
    /// shapes as `required`.
    #[getter]
    fn upper<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let row = |w: &PreloadSweep| -> Vec<f64> {
            w.points
                .iter()
                .map(|p| match &p.feasibility {
                    Feasibility::Interval { hi: Some(h), .. } => h.value,
                    Feasibility::Interval { hi: None, .. } => f64::INFINITY,
                    Feasibility::Empty { .. } => f64::NAN,
                })
                .collect()
        };
        match &self.r {
            PreloadResult::Sweep { sweep, .. } => Ok(PyArray1::from_vec(py, row(sweep)).into_any()),
            PreloadResult::Map(m) => {
                let rows: Vec<Vec<f64>> = m.sweeps.iter().map(row).collect();
                Ok(grid2(py, &rows, m.rpms.len())?.into_any())
            }
        }
    }
    /// Mesh phases γ (mesh cycles) of a map; None for a sweep.
    #[getter]
    fn gammas<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        match &self.r {
            PreloadResult::Sweep { .. } => None,
            PreloadResult::Map(m) => Some(f64s(py, &m.gammas)),
        }
    }
    /// Sweep: the empty bands (from_rpm, to_rpm, reason); map: per phase, its bands.
    #[getter]
    fn bands<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        match &self.r {
            PreloadResult::Sweep { sweep, .. } => to_py(py, &sweep.bands),
            PreloadResult::Map(m) => {
                let all: Vec<_> = m.sweeps.iter().map(|w| &w.bands).collect();
                to_py(py, &all)
            }
        }
    }
    /// Sweep: the largest required pre-load outside the empty bands (dict), or None.
    /// Map: the best placement (dict: gamma, largest, has_empty_band …), or None.
    #[getter]
    fn largest<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        match &self.r {
            PreloadResult::Sweep { sweep, .. } => {
                sweep.largest.as_ref().map(|l| to_py(py, l)).transpose()
            }
            PreloadResult::Map(m) => m.best.as_ref().map(|b| to_py(py, b)).transpose(),
        }
    }
    /// Sweep: the case's pre-load keeps every mesh closed at every speed; None for a map.
    #[getter]
    fn case_preload_sufficient(&self) -> Option<bool> {
        match &self.r {
            PreloadResult::Sweep {
                case_preload_sufficient,
                ..
            } => Some(*case_preload_sufficient),
            PreloadResult::Map(_) => None,
        }
    }
    /// Sweep arrays by name (rpm, required, upper, feasible); for a map, one dict per phase.
    fn arrays<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        match &self.r {
            PreloadResult::Sweep { sweep, .. } => Ok(sweep_arrays(py, sweep)?.into_any()),
            PreloadResult::Map(m) => {
                let l = pyo3::types::PyList::empty(py);
                for w in &m.sweeps {
                    l.append(sweep_arrays(py, w)?)?;
                }
                Ok(l.into_any())
            }
        }
    }
    /// The JSON text `strutt preload CASE --rpm … --json` prints (and preload.json holds).
    /// `to_json()` as Python objects (dicts, lists, floats: the same values).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let text = self.to_json(py)?;
        py.import("json")?.call_method1("loads", (text,))
    }
    /// The JSON text of the CLI.
    fn to_json(&self, py: Python<'_>) -> PyResult<String> {
        strutt_study::json::pretty(&strutt_study::json::preload(
            &self.case,
            &self.source,
            &self.r,
        ))
        .map_err(|e| json_error(py, e))
    }
    fn __repr__(&self) -> String {
        format!("<strutt.PreloadResult {}>", self.kind())
    }
}

#[pyfunction]
#[pyo3(signature = (case, rpm, mesh_phase, mesh))]
fn preload(
    py: Python<'_>,
    case: &PyCase,
    rpm: PyReadonlyArray1<'_, f64>,
    mesh_phase: Option<PyReadonlyArray1<'_, f64>>,
    mesh: Option<String>,
) -> PyResult<PyPreload> {
    let rpm = rpm.as_slice()?.to_vec();
    let gammas = match &mesh_phase {
        Some(a) => Some(a.as_slice()?.to_vec()),
        None => None,
    };
    let c = case.case.clone();
    let r = detached(py, || {
        let phase = match gammas {
            None => {
                if mesh.is_some() {
                    return Err(ModelError::Missing {
                        field: "mesh_phase".into(),
                        hint: "`mesh` names the mesh of `mesh_phase`".into(),
                    }
                    .into());
                }
                None
            }
            Some(g) => Some((c.phase_mesh(mesh.as_deref(), "mesh")?, g)),
        };
        strutt_study::preload::preload_study(&c, &rpm, phase)
    })?;
    Ok(PyPreload {
        case: c,
        source: case.source.clone(),
        r,
    })
}

// ---------------------------------------------------------------------------------------

/// The values of an axis `MIN:MAX:N` as the CLI makes them: N points from MIN to MAX
/// inclusive, or, `periodic`, N points of [MIN, MAX) (MAX excluded: a phase axis).
#[pyfunction]
#[pyo3(signature = (min, max, n, periodic))]
fn grid<'py>(
    py: Python<'py>,
    min: f64,
    max: f64,
    n: usize,
    periodic: bool,
) -> Bound<'py, PyArray1<f64>> {
    // x_i = MIN + (MAX − MIN) i / N (periodic) or / (N − 1); one point: MIN.
    let v: Vec<f64> = if periodic {
        (0..n)
            .map(|i| min + (max - min) * i as f64 / n as f64)
            .collect()
    } else if n == 1 {
        vec![min]
    } else {
        (0..n)
            .map(|i| min + (max - min) * i as f64 / (n - 1) as f64)
            .collect()
    };
    PyArray1::from_vec(py, v)
}

#[pymodule]
fn _strutt(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyCase>()?;
    m.add_class::<PyModes>()?;
    m.add_class::<PyFloquet>()?;
    m.add_class::<PyMap>()?;
    m.add_class::<PyResponse>()?;
    m.add_class::<PyPreload>()?;
    m.add_function(wrap_pyfunction!(load_case, m)?)?;
    m.add_function(wrap_pyfunction!(case_from_text, m)?)?;
    m.add_function(wrap_pyfunction!(modes, m)?)?;
    m.add_function(wrap_pyfunction!(floquet, m)?)?;
    m.add_function(wrap_pyfunction!(_time_floquet, m)?)?;
    m.add_function(wrap_pyfunction!(map, m)?)?;
    m.add_function(wrap_pyfunction!(response, m)?)?;
    m.add_function(wrap_pyfunction!(preload, m)?)?;
    m.add_function(wrap_pyfunction!(grid, m)?)?;
    m.add("VERSION", strutt_model::VERSION)?;
    m.add("DEFAULT_TOLERANCE", strutt_floquet::DEFAULT_TOLERANCE)?;
    Ok(())
}
