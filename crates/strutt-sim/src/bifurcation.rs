//! Bifurcation diagrams: Poincaré samples x(jT) of the recorded steady state against Ω (or
//! another parameter, [`SweepParameter`]), for an upward and a downward sweep.
//!
//! **Parallelism with state carry-over.** The Ω grid is split into `chunks` contiguous
//! chunks (a fixed option, not the thread count). Each chunk is swept in the sweep
//! direction with its own warm start: it begins `warmup_points` grid points before its first
//! point (in sweep order), from `initial`, and discards those warm-up points; inside the
//! chunk every point starts from the previous end state. The 2 × `chunks` chunk sweeps are
//! independent rayon tasks whose results are collected in grid order, so the diagram is
//! bitwise identical whatever the number of threads. With `chunks = 1` it is one continuous
//! sweep per direction.

use crate::poincare::Periodicity;
use crate::simulate::WorkCounts;
use crate::sweep::{Direction, PointOptions, PointOutcome, StudyError, sweep_params};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use strutt_model::Params;
use strutt_model::case::Axis;

/// Default number of chunks per direction.
pub const DEFAULT_CHUNKS: usize = 8;
/// Default warm-up grid points per chunk.
pub const DEFAULT_WARMUP_POINTS: usize = 3;

/// The parameter swept by a bifurcation diagram.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SweepParameter {
    /// Mesh frequency ratio Ω (default).
    #[default]
    Omega,
    /// Cosine stiffness variation κ (cosine stiffness only).
    Kappa,
    /// Mean force F̄.
    Fbar,
    /// First STE harmonic η₁.
    Eta,
    /// Damping ratio ζ.
    Zeta,
}

impl SweepParameter {
    /// `params` with this parameter set to `v`; an error names the parameter when it does
    /// not apply (κ of a non-cosine stiffness, η without a first STE harmonic) or when the
    /// result is invalid.
    pub fn apply(&self, params: &Params, v: f64) -> Result<Params, StudyError> {
        let mut p = params.clone();
        match self {
            SweepParameter::Omega => p.omega = v,
            SweepParameter::Fbar => p.fbar = v,
            SweepParameter::Zeta => p.zeta = v,
            SweepParameter::Kappa => match &mut p.stiffness {
                strutt_model::MeshStiffness::Cosine { kappa, .. } => *kappa = v,
                _ => {
                    return Err(StudyError::invalid(
                        "parameter",
                        "kappa",
                        "a cosine stiffness (this case has another shape)",
                    ));
                }
            },
            SweepParameter::Eta => match p.ste.iter_mut().find(|h| h.order == 1) {
                Some(h) => h.amplitude = v,
                None => {
                    return Err(StudyError::invalid(
                        "parameter",
                        "eta",
                        "a case with a first STE harmonic",
                    ));
                }
            },
        }
        p.validate("").map_err(|e| {
            StudyError::invalid("axis", v, &format!("valid for {}: {e}", self.symbol()))
        })?;
        Ok(p)
    }
    /// Axis label symbol.
    pub fn symbol(&self) -> &'static str {
        match self {
            SweepParameter::Omega => "Ω",
            SweepParameter::Kappa => "κ",
            SweepParameter::Fbar => "F̄",
            SweepParameter::Eta => "η",
            SweepParameter::Zeta => "ζ",
        }
    }
}

/// Options of a bifurcation diagram.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BifurcationOptions {
    /// The swept parameter (default Ω).
    pub parameter: SweepParameter,
    /// Its grid (ascending).
    pub axis: Axis,
    /// Per-point options (transient, record, steps, periodicity).
    pub point: PointOptions,
    /// Contiguous chunks per direction, each swept independently (default 8).
    pub chunks: usize,
    /// Warm-up grid points before each chunk (default 3; the first chunk has none).
    pub warmup_points: usize,
    /// Initial state of each chunk's warm-up (default: the static equilibrium,
    /// [`crate::sweep::static_state`]).
    pub initial: [f64; 2],
}

impl BifurcationOptions {
    /// Defaults for an Ω diagram over `omega` for `params`.
    pub fn new(params: &Params, omega: Axis) -> Self {
        BifurcationOptions {
            parameter: SweepParameter::Omega,
            axis: omega,
            point: PointOptions::default(),
            chunks: DEFAULT_CHUNKS,
            warmup_points: DEFAULT_WARMUP_POINTS,
            initial: crate::sweep::static_state(params),
        }
    }

    /// Validate.
    pub fn validate(&self) -> Result<(), StudyError> {
        self.axis.validate("axis").map_err(|e| {
            StudyError::invalid(
                "axis",
                format!("{}:{}:{}", self.axis.min, self.axis.max, self.axis.n),
                &e.to_string(),
            )
        })?;
        self.point.validate()?;
        if self.chunks == 0 {
            return Err(StudyError::invalid("chunks", 0, "≥ 1"));
        }
        if !(self.initial[0].is_finite() && self.initial[1].is_finite()) {
            return Err(StudyError::invalid(
                "initial",
                format!("{:?}", self.initial),
                "finite",
            ));
        }
        Ok(())
    }
}

/// The samples at one parameter value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BifurcationColumn {
    /// Value of the swept parameter.
    pub value: f64,
    /// Recorded Poincaré samples x(jT).
    pub x: Vec<f64>,
    /// Period of the recorded motion (absent: not periodic within the record; `outcome`
    /// says how the run ended).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub period: Option<usize>,
    /// How the run ended.
    pub outcome: PointOutcome,
    /// Half peak-to-peak of x over the record (NaN, absent from JSON, for a diverged
    /// column: a growing response has no amplitude).
    #[serde(
        default = "crate::sweep::nan_value",
        skip_serializing_if = "crate::sweep::is_nan_value"
    )]
    pub amplitude: f64,
}

/// One direction of the diagram.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BifurcationSweep {
    /// Direction.
    pub direction: Direction,
    /// Columns in ascending parameter value (whatever the direction).
    pub columns: Vec<BifurcationColumn>,
}

/// A bifurcation diagram.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Bifurcation {
    /// Options used.
    pub options: BifurcationOptions,
    /// The transient criterion in words.
    pub transient_criterion: String,
    /// Upward sweep.
    pub up: BifurcationSweep,
    /// Downward sweep.
    pub down: BifurcationSweep,
    /// RK4 work (warm-up included).
    pub work: WorkCounts,
}

/// Chunk c of n points split into `chunks`: index range [a, b).
fn chunk_range(n: usize, chunks: usize, c: usize) -> (usize, usize) {
    (c * n / chunks, (c + 1) * n / chunks)
}

/// Compute the diagram (up and down, chunks in parallel).
pub fn bifurcation(params: &Params, opts: &BifurcationOptions) -> Result<Bifurcation, StudyError> {
    params
        .validate("")
        .map_err(|e| StudyError::invalid("params", "", &e.to_string()))?;
    opts.validate()?;
    // Worst case: the smallest Ω when Ω is swept (the period, hence the steps, is longest).
    let worst = match opts.parameter {
        SweepParameter::Omega => params.with_omega(opts.axis.min.max(strutt_model::MIN_OMEGA)),
        _ => params.clone(),
    };
    crate::sweep::check_study_work(
        &worst,
        opts.axis.n + opts.chunks * opts.warmup_points,
        2,
        &opts.point,
        "omega",
    )?;
    let grid = opts.axis.values();
    let sets: Vec<Params> = grid
        .iter()
        .map(|&v| opts.parameter.apply(params, v))
        .collect::<Result<_, _>>()?;
    crate::sweep::check_fixed_steps(&sets, &opts.point)?;
    let n = grid.len();
    let chunks = opts.chunks.min(n).max(1);
    let tasks: Vec<(Direction, usize)> = [Direction::Up, Direction::Down]
        .into_iter()
        .flat_map(|d| (0..chunks).map(move |c| (d, c)))
        .collect();
    let results: Vec<(Direction, Vec<BifurcationColumn>, WorkCounts)> = tasks
        .par_iter()
        .map(|&(dir, c)| {
            let (a, b) = chunk_range(n, chunks, c);
            // Sweep order indices: warm-up before the chunk in sweep order.
            let order: Vec<usize> = match dir {
                Direction::Up => (a.saturating_sub(opts.warmup_points)..b).collect(),
                Direction::Down => (a..(b + opts.warmup_points).min(n)).rev().collect(),
            };
            let chunk_params: Vec<&Params> = order.iter().map(|&i| &sets[i]).collect();
            let states = sweep_params(&chunk_params, opts.initial, &opts.point);
            let mut work = WorkCounts {
                steps: 0,
                rhs_evals: 0,
                crossings: 0,
            };
            let mut cols = Vec::with_capacity(b - a);
            for (s, &i) in states.into_iter().zip(&order) {
                work.steps += s.work.steps;
                work.rhs_evals += s.work.rhs_evals;
                work.crossings += s.work.crossings;
                if i < a || i >= b {
                    continue;
                }
                cols.push(BifurcationColumn {
                    value: grid[i],
                    x: s.poincare.iter().skip(1).map(|p| p[0]).collect(),
                    period: match s.periodicity {
                        Periodicity::Periodic { period, .. } => Some(period),
                        Periodicity::NotPeriodic { .. } => None,
                    },
                    outcome: s.outcome,
                    amplitude: s.amplitude,
                });
            }
            if dir == Direction::Down {
                cols.reverse();
            }
            (dir, cols, work)
        })
        .collect();
    let mut up = Vec::with_capacity(n);
    let mut down = Vec::with_capacity(n);
    let mut work = WorkCounts {
        steps: 0,
        rhs_evals: 0,
        crossings: 0,
    };
    for (dir, cols, w) in results {
        work.steps += w.steps;
        work.rhs_evals += w.rhs_evals;
        work.crossings += w.crossings;
        match dir {
            Direction::Up => up.extend(cols),
            Direction::Down => down.extend(cols),
        }
    }
    Ok(Bifurcation {
        options: *opts,
        transient_criterion: opts.point.transient_definition(),
        up: BifurcationSweep {
            direction: Direction::Up,
            columns: up,
        },
        down: BifurcationSweep {
            direction: Direction::Down,
            columns: down,
        },
        work,
    })
}
