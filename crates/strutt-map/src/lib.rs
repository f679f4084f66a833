//! strutt-map — stability maps of the gear mesh over two parameters.
//!
//! A map is a grid over Ω × κ (cosine stiffness k = 1 + κ cos Ωτ) or Ω × ζ; at every
//! point the Floquet solver gives tr Φ(T) and det Φ(T) of the monodromy of
//! x'' + 2ζx' + k(Ωτ) x = 0, whence the multipliers μ = (tr ± sqrt(tr² − 4 det)) / 2, the
//! spectral radius ρ and the verdict (stable iff |tr Φ| < 1 + det Φ, docs/theory.md §2).
//!
//! - [`raster`]: the grid, parallel over Ω rows with rayon, results in index order, so a
//!   map is bitwise identical for any thread count. The memory estimate is checked before
//!   any work starts ([`MapSpec::validate`]).
//! - [`trace_tongues`]: the instability tongues n = 1, 2, … (Ω ≈ 2/n) traced as curves,
//!   zeros of the smooth boundary functions g± (not of ρ − 1), with each tongue's critical
//!   κ (or ζ) and its Ω; see [`tongue`].
//! - [`compute`]: both; [`json`]: the streamed map file; [`chart`]: chart descriptions for
//!   `strutt-plot` (heat map of the Floquet exponent, boundaries, labels, Ince–Strutt pair).
//!
//! - [`drive`]: maps of the whole drive (two meshes, docs/theory.md §5) over speed × κ, mesh
//!   phase γ or worm stiffness, with the γ ↔ 1 − γ mirror and boundaries refined in speed.
//!
//! Forcing and backlash do not enter: the map is the stability of the zero-backlash linear
//! mesh (and of the linearisation about any periodic orbit that keeps contact).

pub mod drive;
pub mod drive_shard;
pub mod error;
pub mod json;
pub mod raster;
pub mod resume;
pub mod roots;
pub mod rotation;
pub mod shard;
pub mod spec;
pub mod stack;
pub mod tongue;

/// The Floquet kernel: `trace_det` (allocation-free) and the closed-form 2×2 helpers.
pub(crate) use strutt_floquet as floquet;

pub use error::MapError;
pub use raster::{Raster, raster};
pub use spec::{FieldNames, MapOptions, MapSpec, MemoryCap, Plane, TraceOptions};
pub use strutt_model::case::Axis;
pub use tongue::{Boundary, Critical, Edge, TongueKind, Tongues, trace_tongues};

/// A computed stability map: the raster and the traced tongues.
#[derive(Debug, Clone, PartialEq)]
pub struct StabilityMap {
    /// The grid values.
    pub raster: Raster,
    /// Traced boundaries and critical points (empty when tracing is disabled).
    pub tongues: Tongues,
}

/// Validate `spec`, compute its raster (in the current rayon pool; `progress` is called
/// once per Ω row) and trace its tongues.
pub fn compute(spec: &MapSpec, progress: &(dyn Fn() + Sync)) -> Result<StabilityMap, MapError> {
    spec.validate()?;
    let raster = raster::raster_unchecked(spec, progress);
    Ok(assemble(spec, raster))
}

/// Trace the tongues of a validated `spec` (when its options ask for it) and pair them with
/// its computed `raster` — however the raster was made (in one run, resumed, or merged from
/// shards), so every path traces the same way.
pub fn assemble(spec: &MapSpec, raster: Raster) -> StabilityMap {
    let tongues = if spec.options.trace.enabled {
        let orders = tongue::orders_in(spec.x.min, spec.x.max, spec.options.trace.max_order);
        tongue::trace_orders(spec, &orders)
    } else {
        Tongues::default()
    };
    StabilityMap { raster, tongues }
}

/// The cores available to this process (at least 1): the cap on every `--threads`.
pub fn available_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// Run `f` in a rayon pool of `threads` workers (`None`: rayon's default, one per core;
/// more than [`available_threads`] are capped to it). The result does not depend on the
/// thread count.
pub fn in_pool<R: Send>(
    threads: Option<usize>,
    f: impl FnOnce() -> R + Send,
) -> Result<R, MapError> {
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        if n == 0 {
            return Err(MapError::Options("threads = 0: must be ≥ 1".into()));
        }
        // More threads than cores only costs memory and start-up (the results do not
        // depend on the count): capped to the cores.
        b = b.num_threads(n.min(available_threads()));
    }
    let pool = b
        .build()
        .map_err(|e| MapError::Options(format!("cannot start {threads:?} threads: {e}")))?;
    Ok(pool.install(f))
}
