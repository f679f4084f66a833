//! Stability maps of the whole drive (docs/theory.md §5): a grid over the mesh-frequency ratio Ω
//! (pinion speed) × one of κ (cosine meshes), the mesh phase γ, or the worm stiffness k_w;
//! at every point the drive's Floquet solver ([`strutt_floquet::analyze_drive`]: Taylor
//! monodromy, one eigen-solve) gives ρ, the instability type and the tongue.
//!
//! - Rows (fixed y) run in parallel with rayon; results are collected in index order, so
//!   the map is identical for any thread count.
//! - For identical meshes and chains, ρ(γ) = ρ(1 − γ) exactly (a time shift by γT and the
//!   mirror A ↔ B map one system onto the other): a γ row whose mirror is on the grid is
//!   copied from it instead of computed.
//! - Boundaries: along each row, every sign change of ln ρ between neighbouring speeds is
//!   refined by the Illinois method to |ΔΩ| ≤ `speed_tolerance` · Ω, and labelled with the
//!   instability type and tongue of its unstable side.

use crate::MapError;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use strutt_floquet::drive::{
    DriveInstability, DriveWorkspace, TongueLabel, drive_instability_field, label_tongue,
};
use strutt_floquet::{FloquetOptions, drive_point};
use strutt_model::{DriveModel, MeshStiffness};

/// The second axis of a drive map.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DriveY {
    /// κ of every cosine mesh, in [0, 1].
    Kappa,
    /// Mesh phase γ in [0, 1).
    MeshPhase,
    /// Worm stiffness k_w (N m/rad, > 0); c_w follows from the worm damping ratio.
    WormStiffness,
}

impl DriveY {
    /// The axis as a reader names it (text and chart labels).
    pub fn label(self) -> &'static str {
        match self {
            DriveY::Kappa => "stiffness variation κ",
            DriveY::MeshPhase => "mesh phase γ",
            DriveY::WormStiffness => "worm stiffness k_w (N m/rad)",
        }
    }
}

/// Largest number of grid points of one drive map (memory ≈ 120 bytes per point).
pub const MAX_POINTS: usize = 4_000_000;
/// Bytes held per grid point (ρ, λ, type, Liouville, and the JSON text).
pub const BYTES_PER_POINT: usize = 120;
/// Most Illinois iterations per boundary.
const MAX_REFINE: usize = 100;

/// What to compute.
#[derive(Debug, Clone, PartialEq)]
pub struct DriveMapSpec {
    /// The drive (its mesh phase, κ or k_w is replaced by the y value).
    pub model: DriveModel,
    /// Engaged meshes (the static contact state).
    pub engaged: [bool; 2],
    /// Ω values (ascending).
    pub omega: Vec<f64>,
    /// y axis kind.
    pub y_kind: DriveY,
    /// y values (ascending).
    pub y: Vec<f64>,
    /// Floquet options.
    pub opts: FloquetOptions,
    /// Refine boundaries (ρ = 1) along Ω.
    pub refine: bool,
    /// Relative tolerance in Ω of refined boundaries (default 1e-9).
    pub speed_tolerance: f64,
    /// Use ρ(γ) = ρ(1 − γ) when the meshes and chains are identical.
    pub symmetry: bool,
}

/// A boundary point ρ = 1 on a row.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DriveBoundary {
    /// y of the row.
    pub y: f64,
    /// Ω where ρ = 1.
    pub omega: f64,
    /// Bracket width |ΔΩ| at the end of the refinement.
    pub omega_error: f64,
    /// true: stability is lost with increasing speed (stable below, unstable above).
    pub entering: bool,
    /// Instability type on the unstable side.
    pub instability: DriveInstability,
    /// Tongue on the unstable side.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tongue: Option<TongueLabel>,
}

/// A computed drive map. Grids are row-major: `grid[iy][ix]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DriveMap {
    /// y axis kind.
    pub y_kind: DriveY,
    /// Ω values.
    pub omega: Vec<f64>,
    /// y values.
    pub y: Vec<f64>,
    /// Spectral radius ρ.
    pub spectral_radius: Vec<Vec<f64>>,
    /// Leading exponent ln ρ / T (per unit τ = ω_n t).
    pub exponent: Vec<Vec<f64>>,
    /// Instability type (`"none"` in JSON where stable).
    #[serde(with = "drive_instability_field::grid")]
    pub instability: Vec<Vec<Option<DriveInstability>>>,
    /// Traced boundaries.
    pub boundaries: Vec<DriveBoundary>,
    /// Largest Liouville residual over all points and refinements.
    pub liouville_residual_max: f64,
    /// Rows copied from their mirror γ ↔ 1 − γ.
    pub mirrored_rows: usize,
    /// Floquet evaluations made (grid points computed plus refinement evaluations).
    pub evaluations: usize,
    /// Fraction of stable grid points.
    pub stable_fraction: f64,
}

impl DriveMapSpec {
    /// Validate (axes, y domain, memory) before any work.
    pub fn validate(&self) -> Result<(), MapError> {
        let axis_err = |field: &str, allowed: &str, v: f64| MapError::Axis {
            field: field.into(),
            value: format!("{v}"),
            allowed: allowed.into(),
        };
        if self.omega.is_empty() || self.y.is_empty() {
            return Err(MapError::Options("empty axis".into()));
        }
        for w in self.omega.windows(2) {
            if w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater) {
                return Err(axis_err("speed axis", "strictly increasing", w[1]));
            }
        }
        for &w in &self.omega {
            if !(w.is_finite() && w > 0.0) {
                return Err(axis_err("speed axis", "finite and > 0", w));
            }
        }
        for &y in &self.y {
            let ok = match self.y_kind {
                DriveY::Kappa => y.is_finite() && (0.0..=1.0).contains(&y),
                DriveY::MeshPhase => y.is_finite() && (0.0..1.0).contains(&y),
                DriveY::WormStiffness => y.is_finite() && y > 0.0,
            };
            if !ok {
                let (f, a) = match self.y_kind {
                    DriveY::Kappa => ("--kappa", "in [0, 1]"),
                    DriveY::MeshPhase => ("--mesh-phase", "in [0, 1)"),
                    DriveY::WormStiffness => ("--worm-stiffness", "finite and > 0"),
                };
                return Err(axis_err(f, a, y));
            }
        }
        if self.y_kind == DriveY::Kappa
            && self
                .model
                .meshes
                .iter()
                .flatten()
                .any(|m| !matches!(m.shape, MeshStiffness::Cosine { .. }))
        {
            return Err(MapError::NotCosine);
        }
        let points = self.omega.len() * self.y.len();
        if points > MAX_POINTS {
            return Err(MapError::TooLarge {
                nx: self.omega.len(),
                ny: self.y.len(),
                estimate: (points * BYTES_PER_POINT) as u64,
                cap: (MAX_POINTS * BYTES_PER_POINT) as u64,
            });
        }
        if !(self.speed_tolerance.is_finite() && self.speed_tolerance >= 1e-14) {
            return Err(MapError::Options(format!(
                "speed_tolerance = {}: must be ≥ 1e-14",
                self.speed_tolerance
            )));
        }
        self.opts
            .validate()
            .map_err(|e| MapError::Options(e.to_string()))?;
        Ok(())
    }

    /// The model at y.
    pub fn model_at(&self, y: f64) -> DriveModel {
        let mut m = self.model.clone();
        match self.y_kind {
            DriveY::Kappa => {
                for mesh in m.meshes.iter_mut().flatten() {
                    if let MeshStiffness::Cosine { phase, .. } = mesh.shape {
                        mesh.shape = MeshStiffness::Cosine { kappa: y, phase };
                    }
                }
            }
            DriveY::MeshPhase => m.mesh_phase = y,
            DriveY::WormStiffness => {
                m.worm_stiffness = y;
                let z = m.worm_damping_ratio;
                m.worm_damping = [
                    2.0 * z * (y * m.inertia[0]).sqrt(),
                    2.0 * z * (y * m.inertia[1]).sqrt(),
                ];
            }
        }
        m
    }

    /// Whether ρ(γ) = ρ(1 − γ) holds exactly (identical meshes and chains).
    pub fn mirror_symmetric(&self) -> bool {
        let m = &self.model;
        self.y_kind == DriveY::MeshPhase
            && self.engaged == [true, true]
            && m.meshes[0].is_some()
            && m.meshes[0] == m.meshes[1]
            && m.inertia[0] == m.inertia[1]
            && m.worm_damping[0] == m.worm_damping[1]
    }
}

/// One point's result (what a computed row stores per speed).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DrivePt {
    /// ρ.
    pub rho: f64,
    /// ln ρ.
    pub ln_rho: f64,
    /// ln ρ / T.
    pub exponent: f64,
    /// `None` when stable.
    pub instability: Option<DriveInstability>,
}

impl DrivePt {
    fn stable(&self) -> bool {
        self.instability.is_none()
    }
}

/// A refined boundary of a computed row, before labelling (the tongue follows from the
/// type, `unstable_omega` and the row's modes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RowBoundary {
    /// Ω where ρ = 1 (bracket midpoint).
    pub omega: f64,
    /// Bracket width.
    pub omega_error: f64,
    /// Stable below, unstable above.
    pub entering: bool,
    /// Type on the unstable side.
    pub instability: DriveInstability,
    /// The unstable speed nearest to the boundary that was evaluated (labels the tongue).
    pub unstable_omega: f64,
}

/// One computed γ (or κ, k_w) row: everything the map keeps of it. Rows are the unit of
/// work of shards and resume chunks ([`crate::drive_shard`]).
#[derive(Debug, Clone, PartialEq)]
pub struct DriveRow {
    /// Row index (into the y axis).
    pub iy: usize,
    /// Per speed.
    pub pts: Vec<DrivePt>,
    /// Refined boundaries along the row.
    pub bounds: Vec<RowBoundary>,
    /// Largest Liouville residual of the row (grid points and refinements).
    pub liouville: f64,
    /// Floquet evaluations of the row.
    pub evaluations: usize,
}

/// Evaluate one point (the drive's map kernel, in the row's workspace); also its
/// Liouville residual.
fn point(
    model: &DriveModel,
    engaged: [bool; 2],
    omega: f64,
    opts: &FloquetOptions,
    ws: &mut DriveWorkspace,
) -> Result<(DrivePt, f64), MapError> {
    let sys = model.system(omega, engaged);
    let r = drive_point(&sys, opts, ws).map_err(|e| MapError::Options(e.to_string()))?;
    Ok((
        DrivePt {
            rho: r.spectral_radius,
            ln_rho: r.ln_rho,
            exponent: r.exponent,
            instability: r.instability,
        },
        r.liouville_residual,
    ))
}

/// Compute row `iy` of `spec` (validated by the caller) in the calling thread.
pub fn compute_row(spec: &DriveMapSpec, iy: usize) -> Result<DriveRow, MapError> {
    let y = spec.y[iy];
    let model = spec.model_at(y);
    let mut ws = DriveWorkspace::default();
    let mut pts = Vec::with_capacity(spec.omega.len());
    let mut liouville: f64 = 0.0;
    let mut evaluations = 0;
    for &w in &spec.omega {
        let (p, l) = point(&model, spec.engaged, w, &spec.opts, &mut ws)?;
        liouville = liouville.max(l);
        evaluations += 1;
        pts.push(p);
    }
    let mut bounds = Vec::new();
    if spec.refine {
        for ix in 0..pts.len().saturating_sub(1) {
            let (sa, sb) = (pts[ix].stable(), pts[ix + 1].stable());
            if sa == sb {
                continue;
            }
            let iu = if sa { ix + 1 } else { ix };
            let Some(mut unstable_type) = pts[iu].instability else {
                continue;
            };
            // The tongue is labelled at the unstable point nearest to the boundary.
            let mut unstable_omega = spec.omega[iu];
            // Illinois on f(Ω) = ln ρ(Ω) over the bracket [Ω_ix, Ω_ix+1].
            let (mut a, mut b) = (spec.omega[ix], spec.omega[ix + 1]);
            let (mut fa, mut fb) = (pts[ix].ln_rho, pts[ix + 1].ln_rho);
            let mut side = 0i32;
            for _ in 0..MAX_REFINE {
                if (b - a).abs() <= spec.speed_tolerance * a.abs() {
                    break;
                }
                let mut c = (a * fb - b * fa) / (fb - fa);
                if !(c > a.min(b) && c < a.max(b)) {
                    c = 0.5 * (a + b);
                }
                let (p, l) = point(&model, spec.engaged, c, &spec.opts, &mut ws)?;
                evaluations += 1;
                liouville = liouville.max(l);
                let fc = p.ln_rho;
                if let Some(t) = p.instability {
                    unstable_type = t;
                    unstable_omega = c;
                }
                if fc == 0.0 {
                    a = c;
                    b = c;
                    break;
                }
                if (fc > 0.0) == (fb > 0.0) {
                    b = c;
                    fb = fc;
                    if side == 1 {
                        fa *= 0.5;
                    }
                    side = 1;
                } else {
                    a = c;
                    fa = fc;
                    if side == -1 {
                        fb *= 0.5;
                    }
                    side = -1;
                }
            }
            bounds.push(RowBoundary {
                omega: 0.5 * (a + b),
                omega_error: (b - a).abs(),
                entering: sa,
                instability: unstable_type,
                unstable_omega,
            });
        }
    }
    Ok(DriveRow {
        iy,
        pts,
        bounds,
        liouville,
        evaluations,
    })
}

/// For every row, the earlier row it copies (ρ(γ) = ρ(1 − γ), identical meshes and
/// chains, `spec.symmetry`): row i copies row j < i when y_j = 1 − y_i (mod 1) to 1e-12.
pub fn mirror_rows(spec: &DriveMapSpec) -> Vec<Option<usize>> {
    let on = spec.symmetry && spec.mirror_symmetric();
    (0..spec.y.len())
        .map(|i| {
            if !on {
                return None;
            }
            let target = (1.0 - spec.y[i]).rem_euclid(1.0);
            (0..i).find(|&j| {
                let d = (spec.y[j] - target).abs();
                d <= 1e-12 || (1.0 - d) <= 1e-12
            })
        })
        .collect()
}

/// The rows that are computed (not mirrors), ascending: the work list that shards and
/// resume chunks cut.
pub fn computed_rows(spec: &DriveMapSpec) -> Vec<usize> {
    mirror_rows(spec)
        .iter()
        .enumerate()
        .filter_map(|(i, m)| m.is_none().then_some(i))
        .collect()
}

/// Compute `rows` (row indices) of `spec` in the current rayon pool, one task per row,
/// results in the order of `rows` (independent of the thread count). `progress` is called
/// once per computed row.
pub fn compute_rows(
    spec: &DriveMapSpec,
    rows: &[usize],
    progress: &(dyn Fn() + Sync),
) -> Result<Vec<DriveRow>, MapError> {
    rows.par_iter()
        .map(|&i| {
            let r = compute_row(spec, i);
            progress();
            r
        })
        .collect()
}

/// Assemble the map from its computed rows (every row of [`computed_rows`], any order;
/// checked): mirrors copied, boundaries labelled. The same bytes however the rows were
/// computed (one process, shards, resumed chunks).
pub fn assemble(spec: &DriveMapSpec, rows: Vec<DriveRow>) -> Result<DriveMap, MapError> {
    let ny = spec.y.len();
    let nx = spec.omega.len();
    let mirror = mirror_rows(spec);
    let mut computed: Vec<Option<DriveRow>> = (0..ny).map(|_| None).collect();
    for r in rows {
        if r.iy >= ny || mirror[r.iy].is_some() || r.pts.len() != nx {
            return Err(MapError::Options(format!(
                "row {} does not belong to this map",
                r.iy
            )));
        }
        let iy = r.iy;
        computed[iy] = Some(r);
    }
    let mut out = DriveMap {
        y_kind: spec.y_kind,
        omega: spec.omega.clone(),
        y: spec.y.clone(),
        spectral_radius: Vec::with_capacity(ny),
        exponent: Vec::with_capacity(ny),
        instability: Vec::with_capacity(ny),
        boundaries: Vec::new(),
        liouville_residual_max: 0.0,
        mirrored_rows: 0,
        evaluations: 0,
        stable_fraction: 0.0,
    };
    let mut stable = 0usize;
    // Labels need the row's modes: once per computed row.
    let mut modes: Vec<Option<Vec<f64>>> = (0..ny).map(|_| None).collect();
    for (i, mi) in mirror.iter().enumerate() {
        let src = mi.unwrap_or(i);
        let row = computed[src]
            .as_ref()
            .ok_or_else(|| MapError::Options(format!("row {src} of the map is missing")))?;
        if mi.is_some() {
            out.mirrored_rows += 1;
        } else {
            out.evaluations += row.evaluations;
        }
        out.spectral_radius
            .push(row.pts.iter().map(|p| p.rho).collect());
        out.exponent
            .push(row.pts.iter().map(|p| p.exponent).collect());
        out.instability
            .push(row.pts.iter().map(|p| p.instability).collect());
        stable += row.pts.iter().filter(|p| p.stable()).count();
        out.liouville_residual_max = out.liouville_residual_max.max(row.liouville);
        if !row.bounds.is_empty() && modes[src].is_none() {
            modes[src] = Some(
                spec.model_at(spec.y[src])
                    .modes(spec.engaged)
                    .iter()
                    .map(|m| m.omega)
                    .collect(),
            );
        }
        let m = modes[src].as_deref().unwrap_or(&[]);
        for b in &row.bounds {
            out.boundaries.push(DriveBoundary {
                y: spec.y[i],
                omega: b.omega,
                omega_error: b.omega_error,
                entering: b.entering,
                instability: b.instability,
                tongue: label_tongue(b.instability, b.unstable_omega, m),
            });
        }
    }
    out.stable_fraction = stable as f64 / (ny * nx) as f64;
    Ok(out)
}

/// Compute the map in the current rayon pool. `progress` is called once per computed row.
pub fn drive_map(spec: &DriveMapSpec, progress: &(dyn Fn() + Sync)) -> Result<DriveMap, MapError> {
    spec.validate()?;
    let rows = compute_rows(spec, &computed_rows(spec), progress)?;
    assemble(spec, rows)
}

/// Mesh phases γ of `map` (a γ map) whose row is stable at every speed of the grid inside
/// `[omega_lo, omega_hi]`, with the row's worst (largest) ρ there. Empty when no grid speed
/// lies in the range (see [`covers`]).
pub fn clear_phases(map: &DriveMap, omega_lo: f64, omega_hi: f64) -> Vec<(f64, f64)> {
    map.y
        .iter()
        .enumerate()
        .filter_map(|(iy, &g)| {
            let inside: Vec<f64> = map
                .omega
                .iter()
                .zip(&map.spectral_radius[iy])
                .filter(|(w, _)| **w >= omega_lo && **w <= omega_hi)
                .map(|(_, r)| *r)
                .collect();
            let worst = inside.iter().copied().fold(0.0, f64::max);
            // A row with no grid speed inside the range says nothing about it.
            (!inside.is_empty() && worst < 1.0).then_some((g, worst))
        })
        .collect()
}

/// Whether some grid speed of `map` lies in `[omega_lo, omega_hi]`.
pub fn covers(map: &DriveMap, omega_lo: f64, omega_hi: f64) -> bool {
    map.omega.iter().any(|w| *w >= omega_lo && *w <= omega_hi)
}
