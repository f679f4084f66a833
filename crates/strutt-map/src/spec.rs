//! What to compute: the plane, the two axes, the base operating point and the options,
//! validated (including a memory estimate) before any work starts.

use crate::error::MapError;
use crate::floquet::FloquetOptions;
use serde::{Deserialize, Serialize};
use strutt_model::case::Axis;
use strutt_model::{MeshStiffness, Params};

/// Default cap on the memory a map may take (4 GiB); checked before any work starts.
pub const DEFAULT_MEMORY_CAP: u64 = 4 << 30;
/// Bytes held per raster cell: ρ, tr Φ, det Φ (f64 each) and the stable flag (bool).
pub const RASTER_BYTES_PER_CELL: u64 = 3 * 8 + 1;
/// Bytes held per Ω row besides its cells (four `Vec` headers plus allocator slack).
pub const RASTER_BYTES_PER_ROW: u64 = 4 * 24 + 64;
/// Largest κ of a map: k = 1 + κ cos Ωτ stays non-negative for κ ≤ 1.
pub const KAPPA_MAX: f64 = 1.0;
/// Largest ζ of a map (critical damping: no oscillation, hence no tongue, beyond it).
pub const ZETA_MAX: f64 = 1.0;
/// Default highest tongue order traced: every tongue whose centre 2/n lies in the Ω window
/// is traced, whatever n (tracing is local, near Ω = 2/n, so a tongue the grid cannot
/// resolve is still found); this cap only bounds the work of a window reaching Ω → 0
/// (the cost of one order grows like n, since T = 2π/Ω).
pub const DEFAULT_MAX_ORDER: u32 = 100_000;
/// Samples of one mesh period used to find the peak-to-peak variation of a Fourier
/// stiffness (error ≤ (2π/N)²/8 · Σ j²κ_j, ≈ 2e-8 · Σ j²κ_j).
pub const FOURIER_PP_SAMPLES: usize = 16_384;

/// Peak-to-peak variation (k_max − k_min)/k_m of a stiffness shape (mean 1): 2κ for the
/// cosine, k_d − k_s for the rectangular wave (exact), sampled for a Fourier series.
pub fn peak_to_peak(s: &MeshStiffness) -> f64 {
    match s {
        MeshStiffness::Cosine { kappa, .. } => 2.0 * kappa,
        MeshStiffness::Rectangular { .. } => {
            let (lo, hi) = s.bounds();
            hi - lo
        }
        MeshStiffness::Fourier { .. } => {
            let (lo, hi) = fourier_extremes(s);
            hi - lo
        }
        MeshStiffness::Tabulated(t) => {
            let (lo, hi) = t.bounds();
            hi - lo
        }
    }
}

fn fourier_extremes(s: &MeshStiffness) -> (f64, f64) {
    let n = FOURIER_PP_SAMPLES;
    (0..n).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), i| {
        let k = s.eval(2.0 * std::f64::consts::PI * i as f64 / n as f64);
        (lo.min(k), hi.max(k))
    })
}

/// Whether the κ axis of an Ω × κ map is κ of the cosine stiffness (`true`) or, for any
/// other shape, the peak-to-peak variation y = (k_max − k_min)/k_m of the whole shape
/// scaled about the mean, k = 1 + s (k̃(θ) − 1), s = y / y₀ (`false`).
pub fn kappa_is_cosine(s: &MeshStiffness) -> bool {
    matches!(s, MeshStiffness::Cosine { .. })
}

/// Largest y of an Ω × κ map for this shape (the stiffness stays non-negative): 1 for the
/// cosine κ; for the scaled shape the y where min k reaches 0.
pub fn kappa_axis_max(s: &MeshStiffness) -> f64 {
    match s {
        MeshStiffness::Cosine { .. } => KAPPA_MAX,
        MeshStiffness::Rectangular { contact_ratio, .. } => {
            // k_s = 1 − (ε − 1) y ≥ 0.
            1.0 / (contact_ratio - 1.0)
        }
        MeshStiffness::Tabulated(t) => {
            let (lo, hi) = t.bounds();
            if hi > lo && lo < 1.0 {
                (hi - lo) / (1.0 - lo)
            } else {
                f64::INFINITY
            }
        }
        MeshStiffness::Fourier { .. } => {
            let pp = peak_to_peak(s);
            let (lo, _) = fourier_extremes(s);
            if pp > 0.0 && lo < 1.0 {
                pp / (1.0 - lo)
            } else {
                f64::INFINITY
            }
        }
    }
}
/// Default number of traced points per tongue edge.
pub const DEFAULT_POINTS_PER_EDGE: usize = 64;
/// Default root tolerance of traced boundary points (in Ω) and of the critical value (in y).
pub const DEFAULT_TRACE_TOLERANCE: f64 = 1e-10;

/// The parameter plane of a map: Ω always on x; κ or ζ on y.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Plane {
    /// Ω × κ (cosine stiffness k = 1 + κ cos Ωτ, ζ from the base point).
    #[default]
    OmegaKappa,
    /// Ω × ζ (stiffness from the base point).
    OmegaZeta,
}

impl Plane {
    /// JSON key of the y axis: `"kappa"` or `"zeta"`.
    pub fn y_key(self) -> &'static str {
        match self {
            Plane::OmegaKappa => "kappa",
            Plane::OmegaZeta => "zeta",
        }
    }
    /// Allowed y domain `[lo, hi]`.
    pub fn y_domain(self) -> (f64, f64) {
        match self {
            Plane::OmegaKappa => (0.0, KAPPA_MAX),
            Plane::OmegaZeta => (0.0, ZETA_MAX),
        }
    }
    /// Direction in y in which a tongue opens: +1 for κ (wider with more stiffness
    /// variation), −1 for ζ (narrower with more damping).
    pub fn opening_direction(self) -> f64 {
        match self {
            Plane::OmegaKappa => 1.0,
            Plane::OmegaZeta => -1.0,
        }
    }
}

/// Options of boundary tracing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TraceOptions {
    /// Trace the tongue boundaries at all (default true).
    pub enabled: bool,
    /// Highest tongue order n traced (default [`DEFAULT_MAX_ORDER`]); only orders with
    /// 2/n inside the Ω range are traced.
    pub max_order: u32,
    /// Points per edge (default [`DEFAULT_POINTS_PER_EDGE`], at least 2).
    pub points_per_edge: usize,
    /// Root tolerance: boundary points to this in Ω, the critical value to this in y
    /// (default [`DEFAULT_TRACE_TOLERANCE`]).
    pub tolerance: f64,
}

impl Default for TraceOptions {
    fn default() -> Self {
        TraceOptions {
            enabled: true,
            max_order: DEFAULT_MAX_ORDER,
            points_per_edge: DEFAULT_POINTS_PER_EDGE,
            tolerance: DEFAULT_TRACE_TOLERANCE,
        }
    }
}

/// All options of a map, serialized into every map file.
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct MapOptions {
    /// Floquet solver options used at every grid point and by the tracer.
    pub floquet: FloquetOptions,
    /// Boundary tracing.
    pub trace: TraceOptions,
    /// Memory cap in bytes (default [`DEFAULT_MEMORY_CAP`]).
    #[serde(skip)]
    pub memory_cap: MemoryCap,
}

/// Memory cap in bytes (newtype so that its default is [`DEFAULT_MEMORY_CAP`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MemoryCap(pub u64);

impl Default for MemoryCap {
    fn default() -> Self {
        MemoryCap(DEFAULT_MEMORY_CAP)
    }
}

/// A stability map to compute: Ω on `x`, κ or ζ on `y`, everything else from `base`.
#[derive(Debug, Clone, PartialEq)]
pub struct MapSpec {
    /// Ω axis (endpoints included).
    pub x: Axis,
    /// κ or ζ axis (endpoints included).
    pub y: Axis,
    /// Which plane.
    pub kind: Plane,
    /// The base point: ζ (Ω × κ) or the stiffness (Ω × ζ); its Ω is the operating point only.
    /// Forcing and backlash do not enter (stability of the zero-backlash linear mesh).
    pub base: Params,
    /// Options.
    pub options: MapOptions,
}

/// Field names used in validation messages (CLI flags or case-file keys).
#[derive(Debug, Clone, Copy)]
pub struct FieldNames<'a> {
    /// Name of the Ω axis, e.g. `--omega` or `map.omega`.
    pub x: &'a str,
    /// Name of the y axis, e.g. `--kappa` or `map.zeta`.
    pub y: &'a str,
}

impl Default for FieldNames<'_> {
    fn default() -> Self {
        FieldNames { x: "omega", y: "y" }
    }
}

fn axis_error(field: &str, a: &Axis, allowed: impl Into<String>) -> MapError {
    MapError::Axis {
        field: field.into(),
        value: format!("{}:{}:{}", a.min, a.max, a.n),
        allowed: allowed.into(),
    }
}

impl MapSpec {
    /// An Ω × κ map around `base` (ζ from `base`) with default options.
    pub fn omega_kappa(x: Axis, y: Axis, base: Params) -> Self {
        MapSpec {
            x,
            y,
            kind: Plane::OmegaKappa,
            base,
            options: MapOptions::default(),
        }
    }

    /// An Ω × ζ map around `base` (stiffness from `base`) with default options.
    pub fn omega_zeta(x: Axis, y: Axis, base: Params) -> Self {
        MapSpec {
            kind: Plane::OmegaZeta,
            ..MapSpec::omega_kappa(x, y, base)
        }
    }

    /// Validate with the default field names (`omega`, `kappa`/`zeta`).
    pub fn validate(&self) -> Result<(), MapError> {
        self.validate_named(FieldNames {
            x: "omega",
            y: self.kind.y_key(),
        })
    }

    /// Validate everything (axes, base point, options, memory estimate); messages name
    /// `names`.
    pub fn validate_named(&self, names: FieldNames<'_>) -> Result<(), MapError> {
        for (field, a) in [(names.x, &self.x), (names.y, &self.y)] {
            if !a.min.is_finite() || !a.max.is_finite() {
                return Err(axis_error(field, a, "finite MIN and MAX"));
            }
            if a.n < 2 {
                return Err(axis_error(
                    field,
                    a,
                    "N ≥ 2 points (a map needs both endpoints)",
                ));
            }
            if a.min >= a.max {
                return Err(axis_error(field, a, "MIN < MAX (an increasing range)"));
            }
        }
        if self.x.min <= 0.0 {
            return Err(axis_error(names.x, &self.x, "Ω > 0 (MIN > 0)"));
        }
        self.base.validate("base.")?;
        let (lo, hi) = self.y_domain();
        if self.y.min < lo || self.y.max > hi {
            let what = if self.kind == Plane::OmegaKappa && !kappa_is_cosine(&self.base.stiffness) {
                format!(
                    "within [{lo}, {hi}] (peak-to-peak stiffness variation (k_max − k_min)/k_m of the scaled {} shape; above {hi} the stiffness would be negative)",
                    shape_name(&self.base.stiffness)
                )
            } else {
                format!("within [{lo}, {hi}]")
            };
            return Err(axis_error(names.y, &self.y, what));
        }
        if self.kind == Plane::OmegaKappa
            && !kappa_is_cosine(&self.base.stiffness)
            && peak_to_peak(&self.base.stiffness) == 0.0
        {
            return Err(MapError::NotCosine);
        }
        if self.kind == Plane::OmegaKappa
            && matches!(self.base.stiffness, MeshStiffness::Tabulated(_))
        {
            return Err(MapError::Options(
                "an Ω × κ map cannot scale a tabulated stiffness yet: use an Ω × ζ map".into(),
            ));
        }
        self.options
            .floquet
            .validate()
            .map_err(|e| MapError::Options(e.to_string()))?;
        let t = &self.options.trace;
        if t.points_per_edge < 2 {
            return Err(MapError::Options(format!(
                "trace.points_per_edge = {}: must be ≥ 2",
                t.points_per_edge
            )));
        }
        if !(t.tolerance > 0.0 && t.tolerance < 1e-3) {
            return Err(MapError::Options(format!(
                "trace.tolerance = {}: must be in (0, 1e-3)",
                t.tolerance
            )));
        }
        let estimate = self.memory_estimate();
        let cap = self.options.memory_cap.0;
        if estimate.is_none_or(|e| e > cap) {
            return Err(MapError::TooLarge {
                nx: self.x.n,
                ny: self.y.n,
                estimate: estimate.unwrap_or(u64::MAX),
                cap,
            });
        }
        Ok(())
    }

    /// Bytes the raster will hold (`None` on overflow):
    /// n_x · n_y · [`RASTER_BYTES_PER_CELL`] + n_x · [`RASTER_BYTES_PER_ROW`].
    pub fn memory_estimate(&self) -> Option<u64> {
        let nx = self.x.n as u64;
        let ny = self.y.n as u64;
        nx.checked_mul(ny)?
            .checked_mul(RASTER_BYTES_PER_CELL)?
            .checked_add(nx.checked_mul(RASTER_BYTES_PER_ROW)?)
    }

    /// Allowed y domain: the plane's, with the top of an Ω × κ map at
    /// [`kappa_axis_max`] of the base shape.
    pub fn y_domain(&self) -> (f64, f64) {
        match self.kind {
            Plane::OmegaKappa => (0.0, kappa_axis_max(&self.base.stiffness)),
            Plane::OmegaZeta => self.kind.y_domain(),
        }
    }

    /// The base point stripped to what stability depends on (no forcing, no backlash), so
    /// that cloning it allocates nothing for the cosine stiffness. For an Ω × κ map of a
    /// Fourier stiffness the harmonics are normalised to a unit peak-to-peak variation, so
    /// that [`set_y`] scales them by y.
    pub fn stability_base(&self) -> Params {
        let mut p = Params {
            fbar: 0.0,
            ste: Vec::new(),
            backlash: 0.0,
            ..self.base.clone()
        };
        if self.kind == Plane::OmegaKappa
            && let MeshStiffness::Fourier { harmonics } = &mut p.stiffness
        {
            let pp = peak_to_peak(&self.base.stiffness);
            if pp > 0.0 {
                for h in harmonics.iter_mut() {
                    h.amplitude /= pp;
                }
            }
        }
        p
    }
}

fn shape_name(s: &MeshStiffness) -> &'static str {
    match s {
        MeshStiffness::Cosine { .. } => "cosine",
        MeshStiffness::Fourier { .. } => "Fourier",
        MeshStiffness::Rectangular { .. } => "rectangular",
        MeshStiffness::Tabulated(_) => "tabulated",
    }
}

/// Set the plane's y coordinate of `p` to `y`: ζ, κ of the cosine stiffness, or the
/// peak-to-peak variation of any other shape, k = 1 + s (k̃ − 1) (rectangular: the levels
/// k_d = 1 + (2 − ε_α) y, k_s = 1 − (ε_α − 1) y keep the mean 1, so r = k_s / k_d; Fourier:
/// the harmonics of `base` — normalised to unit peak-to-peak by
/// [`MapSpec::stability_base`] — times y). Allocation-free.
#[inline]
pub(crate) fn set_y(p: &mut Params, base: &Params, plane: Plane, y: f64) {
    match plane {
        Plane::OmegaKappa => match (&mut p.stiffness, &base.stiffness) {
            (MeshStiffness::Cosine { kappa, .. }, _) => *kappa = y,
            (
                MeshStiffness::Rectangular {
                    contact_ratio,
                    stiffness_ratio,
                    ..
                },
                _,
            ) => {
                let e = *contact_ratio;
                *stiffness_ratio = (1.0 - (e - 1.0) * y) / (1.0 + (2.0 - e) * y);
            }
            (MeshStiffness::Fourier { harmonics }, MeshStiffness::Fourier { harmonics: b }) => {
                for (h, hb) in harmonics.iter_mut().zip(b) {
                    h.amplitude = hb.amplitude * y;
                }
            }
            _ => {}
        },
        Plane::OmegaZeta => p.zeta = y,
    }
}

/// The y coordinate of `p` in `plane` (ζ, κ of a cosine stiffness, or the peak-to-peak
/// variation (k_max − k_min)/k_m of another shape).
pub fn y_of(p: &Params, plane: Plane) -> Option<f64> {
    match plane {
        Plane::OmegaKappa => match p.stiffness {
            MeshStiffness::Cosine { kappa, .. } => Some(kappa),
            _ => Some(peak_to_peak(&p.stiffness)),
        },
        Plane::OmegaZeta => Some(p.zeta),
    }
}
