//! Sharded maps: a deterministic, cost-balanced cut of a map's work into `N` parts, the
//! block files that carry each part's raster values with a checksum and provenance, and
//! their verification and reassembly into the [`Raster`] a single-process run computes.
//!
//! # The cut
//! The work of a map is its grid points in row-major order (row i = Ω_i, column j = y_j),
//! point index p = i · n_y + j. A shard is one contiguous block of that sequence: whole Ω
//! rows, except that its first and last row may be split at a column. The blocks are cut at
//! equal *cost*, not equal size: the Floquet kernel integrates over one period T = 2π/Ω with
//! a step count chosen from the natural and the excitation periods, so the cost of a point
//! grows with 1/Ω ([`CostModel`]: a constant plus T^{3/4}, calibrated on the kernel). Cutting at a column as well as between rows is what keeps
//! the shards within a few percent of each other: on the issue-3 grid (Ω ∈ [0.2, 4],
//! 200 rows) one row at Ω = 0.2 costs about 3 × the mean row, a fifth of what each of 16
//! shards should cost, so whole-row cuts alone cannot be balanced (see `benches/shard_balance.rs`).
//!
//! The cut is a pure function of the Ω values, n_y, N and the cost model, computed in a fixed
//! order of IEEE operations, so every array task computes the same cut independently.
//!
//! # Block files
//! One format for shard files and for resume chunks ([`crate::resume`]):
//!
//! ```text
//! magic     8 bytes   "STRUTTBK"
//! format    u32 LE    BLOCK_FORMAT
//! hlen      u64 LE    length of the header
//! header    hlen      JSON BlockHeader (provenance: tool version, identity, kind, grid, range)
//! plen      u64 LE    length of the payload = 33 · (end − start)
//! payload   plen      columns over the block's points: tr Φ, det Φ, ρ, Liouville residual
//!                     (f64 LE bits each), then the point classes (one byte each:
//!                     0 unstable, 1 stable, 2 marginal, 3 inaccurate; `raster::class`)
//! checksum  u64 LE    FNV-1a 64 of every byte above
//! ```
//!
//! Floats travel as their bits, so a merged raster is bitwise the computed one. A file cut
//! short, padded or altered anywhere fails the length or checksum check and is rejected
//! with its path; files are written to a temporary name and renamed, so a process killed
//! mid-write leaves at most a `.tmp` file, which nothing reads.

use crate::floquet;
use crate::raster::{Raster, class, point_class, push_classes};
use crate::spec::{MapSpec, set_y};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::str::FromStr;
use thiserror::Error;

/// File magic of block files.
pub const BLOCK_MAGIC: &[u8; 8] = b"STRUTTBK";
/// Version of the block-file layout (bumped on any change of the layout above).
pub const BLOCK_FORMAT: u32 = 2;
/// Extension of shard files.
pub const SHARD_EXT: &str = "shard";
/// Payload bytes per grid point: four f64 columns and one flag byte.
pub const BYTES_PER_POINT: usize = 4 * 8 + 1;
/// Largest header accepted when reading (a corrupt length must not allocate gigabytes).
const MAX_HEADER_BYTES: u64 = 64 << 20;

/// Cost model of one grid point: c(Ω) = `overhead` + T^{3/4}, T = 2π/Ω.
///
/// The Floquet kernel's step count is n = ⌈ω_eff · L / ρ⌉ over the integrated span L (half
/// a period with the symmetry), so it grows like T; but its variable-order Taylor steps
/// get cheaper per unit length as they get shorter, and a per-point constant (setup, the
/// damping-shift exponential, the closed-form multipliers, the Liouville residual) does not
/// scale with T at all. Timing `strutt_floquet::trace_det` per Ω row over Ω ∈ [0.2, 4]
/// (κ ∈ [0, 1], ζ = 0.05, tolerance 1e-10) and fitting t = a + b · T^p gives p ≈ 0.75–0.8,
/// a / b ≈ 2.5 at p = 3/4 (`benches/shard_balance.rs` reports the fit). The exponent 3/4 is
/// evaluated as √T · ⁴√T: square roots are correctly rounded in IEEE 754, so every array
/// task on any machine computes the same cut (a `powf` from the system libm might not).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CostModel {
    /// Per-point cost independent of the period, in units of T^{3/4}.
    pub overhead: f64,
}

/// Calibrated [`CostModel::overhead`] (see [`CostModel`]).
pub const DEFAULT_COST_OVERHEAD: f64 = 2.5;

impl Default for CostModel {
    fn default() -> Self {
        CostModel {
            overhead: DEFAULT_COST_OVERHEAD,
        }
    }
}

impl CostModel {
    /// Cost of one point at Ω.
    #[inline]
    pub fn point_cost(&self, omega: f64) -> f64 {
        let t = 2.0 * std::f64::consts::PI / omega;
        let r = t.sqrt();
        self.overhead + r * r.sqrt()
    }
}

/// Errors of sharding and merging. Every message names the shard file involved.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ShardError {
    /// `--shard` is not `K/N` with 1 ≤ K ≤ N.
    #[error("invalid `--shard` = `{value}`: {reason}")]
    Spec {
        /// As given.
        value: String,
        /// What is wrong.
        reason: String,
    },
    /// More parts than grid points.
    #[error("cannot cut {points} grid points into {parts} shards: use at most {points} shards")]
    TooManyParts {
        /// Grid points.
        points: usize,
        /// Requested parts.
        parts: usize,
    },
    /// A file cannot be read or written.
    #[error("{path}: {message}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        message: String,
    },
    /// The output directory cannot be one (a file, a device such as /dev/null or a dangling
    /// symbolic link is in the way): bad input, nothing written.
    #[error("invalid output directory: {message}")]
    NotADirectory {
        /// Which component is in the way, and what it is.
        message: String,
    },
    /// A file is cut short, altered or not a block file at all.
    #[error("shard {path} is truncated or corrupt: {reason}")]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What failed (length, checksum, header).
        reason: String,
    },
    /// A block file written by another version of strutt (or another file layout).
    #[error(
        "shard {path} is foreign: written by strutt {found}, this is strutt {expected} (recompute it with this version)"
    )]
    Version {
        /// The file.
        path: PathBuf,
        /// Its version.
        found: String,
        /// This version.
        expected: String,
    },
    /// A shard of another map: another case, parameters, options, grid or shard count.
    #[error(
        "shard {path} is foreign: its `{field}` is {found}, but {reference} has {expected} (shards of another case, options or grid)"
    )]
    Foreign {
        /// The file.
        path: PathBuf,
        /// The shard it was compared with.
        reference: PathBuf,
        /// The differing field (dotted path into the identity).
        field: String,
        /// Its value.
        found: String,
        /// The reference's value.
        expected: String,
    },
    /// Two files hold the same shard.
    #[error("shard {k}/{n} is duplicated: {first} and {second} (remove one)")]
    Duplicate {
        /// Shard index.
        k: usize,
        /// Shard count.
        n: usize,
        /// One file.
        first: PathBuf,
        /// The other.
        second: PathBuf,
    },
    /// Shards are missing.
    #[error("{} of {n} shards missing: {} (expected files {}; found {found} in {dirs})",
        missing.len(),
        missing.iter().map(|k| format!("{k}/{n}")).collect::<Vec<_>>().join(", "),
        missing.iter().map(|&k| shard_file_name(k, *n)).collect::<Vec<_>>().join(", "),
    )]
    Missing {
        /// Missing shard indices (1-based).
        missing: Vec<usize>,
        /// Shard count.
        n: usize,
        /// Shards found.
        found: usize,
        /// Where they were looked for.
        dirs: String,
    },
    /// A shard's row range is not the one its index implies under this version's cut.
    #[error("shard {path} covers points {found:?}, but shard {k}/{n} of this grid is {expected:?}")]
    Range {
        /// The file.
        path: PathBuf,
        /// Shard index.
        k: usize,
        /// Shard count.
        n: usize,
        /// Its range.
        found: Range<usize>,
        /// The expected range.
        expected: Range<usize>,
    },
    /// No shard file in the given places.
    #[error("no shard files (*.{SHARD_EXT}) in {0}")]
    NoShards(String),
}

/// Which part of a sharded map: shard `k` of `n`, 1 ≤ k ≤ n (`--shard K/N`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct ShardId {
    /// 1-based index.
    pub k: usize,
    /// Number of shards.
    pub n: usize,
}

impl FromStr for ShardId {
    type Err = ShardError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = |reason: &str| ShardError::Spec {
            value: s.into(),
            reason: reason.into(),
        };
        let (k, n) = s
            .split_once('/')
            .ok_or_else(|| bad("expected K/N, e.g. 3/16 (shard 3 of 16)"))?;
        let k: usize = k
            .trim()
            .parse()
            .map_err(|_| bad("K is not a positive integer"))?;
        let n: usize = n
            .trim()
            .parse()
            .map_err(|_| bad("N is not a positive integer"))?;
        if n == 0 {
            return Err(bad("N must be ≥ 1"));
        }
        if k == 0 || k > n {
            return Err(bad("K must be in 1..=N (shards count from 1)"));
        }
        Ok(ShardId { k, n })
    }
}

impl fmt::Display for ShardId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.k, self.n)
    }
}

/// File name of shard k of n: `shard-0003-of-0016.shard` (sorts in shard order).
pub fn shard_file_name(k: usize, n: usize) -> String {
    format!("shard-{k:04}-of-{n:04}.{SHARD_EXT}")
}

/// Cut the points `range` (row-major indices into an `omega.len()` × `ny` grid) into
/// `parts` contiguous blocks of equal cost under `model`. Every block is non-empty.
pub fn partition_range(
    omega: &[f64],
    ny: usize,
    range: Range<usize>,
    parts: usize,
    model: &CostModel,
) -> Result<Vec<Range<usize>>, ShardError> {
    let len = range.end.saturating_sub(range.start);
    if parts == 0 || parts > len {
        return Err(ShardError::TooManyParts { points: len, parts });
    }
    // Cost of the points before point p, from row prefix sums (fixed order of operations).
    let cost_before = |p: usize, row_prefix: &[f64]| -> f64 {
        let (i, j) = (p / ny, p % ny);
        let c = if i < omega.len() {
            j as f64 * model.point_cost(omega[i])
        } else {
            0.0
        };
        row_prefix[i] + c
    };
    let mut row_prefix = Vec::with_capacity(omega.len() + 1);
    row_prefix.push(0.0);
    let mut acc = 0.0;
    for &w in omega {
        acc += ny as f64 * model.point_cost(w);
        row_prefix.push(acc);
    }
    let c0 = cost_before(range.start, &row_prefix);
    let total = cost_before(range.end, &row_prefix) - c0;
    let mut cuts = Vec::with_capacity(parts + 1);
    cuts.push(range.start);
    for k in 1..parts {
        let target = c0 + total * (k as f64) / (parts as f64);
        // Row i with row_prefix[i] ≤ target < row_prefix[i + 1], then the nearest column.
        let i = row_prefix
            .partition_point(|&c| c <= target)
            .saturating_sub(1)
            .min(omega.len().saturating_sub(1));
        let pc = model.point_cost(omega[i]);
        let j = ((target - row_prefix[i]) / pc)
            .round()
            .clamp(0.0, ny as f64) as usize;
        let p = (i * ny + j).clamp(range.start, range.end);
        cuts.push(p);
    }
    cuts.push(range.end);
    // Keep every block non-empty (only matters when points are very few): each cut at least
    // one past the previous and leaving one point per remaining block.
    for k in 1..parts {
        let lo = cuts[k - 1] + 1;
        let hi = range.end - (parts - k);
        cuts[k] = cuts[k].clamp(lo, hi);
    }
    Ok(cuts.windows(2).map(|w| w[0]..w[1]).collect())
}

/// The points (row-major range) of shard `id` of `spec`'s grid under `model`.
pub fn shard_range(
    spec: &MapSpec,
    id: ShardId,
    model: &CostModel,
) -> Result<Range<usize>, ShardError> {
    let omega = spec.x.values();
    let ny = spec.y.n;
    let parts = partition_range(&omega, ny, 0..omega.len() * ny, id.n, model)?;
    Ok(parts[id.k - 1].clone())
}

/// Cost of the points `range` under `model` (for balance reports).
pub fn range_cost(omega: &[f64], ny: usize, range: Range<usize>, model: &CostModel) -> f64 {
    range.map(|p| model.point_cost(omega[p / ny])).sum()
}

/// Raster values of a contiguous block of points (row-major indices `range`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Block {
    /// The points covered.
    pub range: Range<usize>,
    /// tr Φ(T) per point.
    pub trace: Vec<f64>,
    /// det Φ(T) per point.
    pub det: Vec<f64>,
    /// ρ per point.
    pub rho: Vec<f64>,
    /// Liouville residual |det Φ / e^{−2ζT} − 1| per point.
    pub residual: Vec<f64>,
    /// Point class per point (`raster::class`).
    pub class: Vec<u8>,
}

impl Block {
    fn with_capacity(range: Range<usize>) -> Self {
        let n = range.len();
        Block {
            range,
            trace: Vec::with_capacity(n),
            det: Vec::with_capacity(n),
            rho: Vec::with_capacity(n),
            residual: Vec::with_capacity(n),
            class: Vec::with_capacity(n),
        }
    }
    /// Append `other`, which must start where `self` ends.
    pub fn append(&mut self, other: Block) {
        debug_assert_eq!(self.range.end, other.range.start);
        self.range.end = other.range.end;
        self.trace.extend(other.trace);
        self.det.extend(other.det);
        self.rho.extend(other.rho);
        self.residual.extend(other.residual);
        self.class.extend(other.class);
    }
    /// Concatenate contiguous blocks (in order) into one.
    pub fn concat(blocks: Vec<Block>) -> Block {
        let start = blocks.first().map_or(0, |b| b.range.start);
        let mut out = Block::with_capacity(start..start);
        let n: usize = blocks.iter().map(Block::len).sum();
        out.trace.reserve(n);
        out.det.reserve(n);
        out.rho.reserve(n);
        out.residual.reserve(n);
        out.class.reserve(n);
        for b in blocks {
            out.append(b);
        }
        out
    }
    /// Points held.
    pub fn len(&self) -> usize {
        self.range.len()
    }
    /// No points.
    pub fn is_empty(&self) -> bool {
        self.range.is_empty()
    }
}

/// Compute the points `range` of `spec` (validated by the caller) sequentially in the calling
/// thread: exactly the per-point work of [`crate::raster()`], so the values are bitwise the
/// same (tested). `progress(points)` is called after each finished row piece.
pub fn compute_range_seq(
    spec: &MapSpec,
    range: Range<usize>,
    progress: &(dyn Fn(usize) + Sync),
) -> Block {
    let ny = spec.y.n;
    let y = spec.y.values();
    let base = spec.stability_base();
    let mut p = base.clone();
    let opts = &spec.options.floquet;
    let mut out = Block::with_capacity(range.clone());
    let mut pt = range.start;
    while pt < range.end {
        let i = pt / ny;
        let j_end = ((i + 1) * ny).min(range.end) - i * ny;
        let j0 = pt - i * ny;
        // Same statements, in the same order, as the raster's row kernel.
        p.omega = spec.x.value(i);
        for &yj in &y[j0..j_end] {
            set_y(&mut p, &base, spec.kind, yj);
            let pt = floquet::map_point(&p, opts);
            out.trace.push(pt.trace);
            out.det.push(pt.det);
            out.rho.push(pt.spectral_radius);
            out.class.push(point_class(&pt, opts.tolerance));
            out.residual.push(pt.residual);
        }
        progress(j_end - j0);
        pt = i * ny + j_end;
    }
    out
}

/// Compute the points `range` of `spec` in the current rayon pool, one task per row piece,
/// results in index order (bitwise independent of the thread count).
pub fn compute_range(
    spec: &MapSpec,
    range: Range<usize>,
    progress: &(dyn Fn(usize) + Sync),
) -> Block {
    let ny = spec.y.n;
    if range.is_empty() {
        return Block {
            range,
            ..Block::default()
        };
    }
    let first = range.start / ny;
    let last = (range.end - 1) / ny;
    let pieces: Vec<Range<usize>> = (first..=last)
        .map(|i| (i * ny).max(range.start)..((i + 1) * ny).min(range.end))
        .collect();
    let blocks: Vec<Block> = pieces
        .into_par_iter()
        .map(|r| compute_range_seq(spec, r, progress))
        .collect();
    let mut out = Block::with_capacity(range.start..range.start);
    for b in blocks {
        out.append(b);
    }
    out
}

/// Assemble the full raster of `spec` from `blocks` (sorted by start, contiguous, covering
/// the grid; checked by the caller, e.g. [`blocks_for`]). The result is bitwise the raster
/// [`crate::raster()`] computes. Each block is dropped once copied, so the peak memory is
/// about the blocks' plus one chunk, not blocks plus raster.
pub fn assemble(spec: &MapSpec, blocks: Vec<Block>) -> Raster {
    let omega = spec.x.values();
    let y = spec.y.values();
    let (nx, ny) = (omega.len(), y.len());
    let mut out = Raster {
        plane: spec.kind,
        omega,
        y,
        spectral_radius: Vec::with_capacity(nx),
        stable: Vec::with_capacity(nx),
        marginal: Vec::with_capacity(nx),
        inaccurate_points: 0,
        first_inaccurate: None,
        trace: Vec::with_capacity(nx),
        det: Vec::with_capacity(nx),
        liouville_residual_max: 0.0,
    };
    let (mut rho, mut classes, mut trace, mut det) = (
        Vec::with_capacity(ny),
        Vec::with_capacity(ny),
        Vec::with_capacity(ny),
        Vec::with_capacity(ny),
    );
    let mut row_res = 0.0f64;
    for b in blocks {
        for q in 0..b.len() {
            rho.push(b.rho[q]);
            classes.push(b.class[q]);
            trace.push(b.trace[q]);
            det.push(b.det[q]);
            row_res = row_res.max(b.residual[q]);
            if rho.len() == ny {
                // Row complete: the same in-order max reduction as the raster.
                out.liouville_residual_max = out.liouville_residual_max.max(row_res);
                row_res = 0.0;
                out.spectral_radius
                    .push(std::mem::replace(&mut rho, Vec::with_capacity(ny)));
                push_classes(&mut out, &classes);
                classes.clear();
                out.trace
                    .push(std::mem::replace(&mut trace, Vec::with_capacity(ny)));
                out.det
                    .push(std::mem::replace(&mut det, Vec::with_capacity(ny)));
            }
        }
    }
    out
}

/// What a block file holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "type")]
pub enum BlockKind {
    /// Shard k of n of a sharded map (`strutt map --shard K/N`).
    Shard {
        /// Which shard.
        shard: ShardId,
    },
    /// Chunk `index` of `count` of a resumable run (see [`crate::resume`]).
    Chunk {
        /// 0-based chunk index.
        index: usize,
        /// Chunks of the run.
        count: usize,
    },
}

/// Header of a block file: provenance and what the payload covers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BlockHeader {
    /// Always `"strutt-block"`.
    pub format: String,
    /// Version of the tool that wrote it.
    pub tool_version: String,
    /// Shard or chunk.
    pub kind: BlockKind,
    /// Grid shape [n_Ω, n_y].
    pub grid: [usize; 2],
    /// Points covered, row-major [start, end).
    pub range: [usize; 2],
    /// Ω rows touched, [first, last] (informational).
    pub rows: [usize; 2],
    /// Cost model of the cut.
    pub cost_model: CostModel,
    /// 64-bit FNV-1a of the identity's JSON, in hex (quick equality).
    pub fingerprint: String,
    /// Everything that determines the map's bytes: tool version, the map command's
    /// arguments, case, parameters, options, plane and axes (built by the caller).
    pub identity: serde_json::Value,
}

/// The `format` field of every block header.
pub const BLOCK_FORMAT_NAME: &str = "strutt-block";

impl BlockHeader {
    /// Header for `range` of a `grid` map with `identity`.
    pub fn new(
        kind: BlockKind,
        grid: [usize; 2],
        range: Range<usize>,
        cost_model: CostModel,
        identity: serde_json::Value,
    ) -> Self {
        let ny = grid[1].max(1);
        BlockHeader {
            format: BLOCK_FORMAT_NAME.into(),
            tool_version: strutt_model::VERSION.into(),
            kind,
            grid,
            range: [range.start, range.end],
            rows: [range.start / ny, range.end.saturating_sub(1) / ny],
            cost_model,
            fingerprint: fingerprint(&identity),
            identity,
        }
    }
    /// The covered points.
    pub fn range(&self) -> Range<usize> {
        self.range[0]..self.range[1]
    }
}

/// 64-bit FNV-1a (Fowler–Noll–Vo) of `bytes`: offset basis 0xcbf29ce484222325, prime
/// 0x100000001b3. Detects truncation and corruption (not an adversary).
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    const OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
    const PRIME: u64 = 0x0000_0100_0000_01b3;
    bytes
        .iter()
        .fold(OFFSET, |h, &b| (h ^ u64::from(b)).wrapping_mul(PRIME))
}

/// Hex FNV-1a 64 of the canonical JSON of `identity`.
pub fn fingerprint(identity: &serde_json::Value) -> String {
    let bytes = serde_json::to_vec(identity).unwrap_or_default();
    format!("{:016x}", fnv1a64(&bytes))
}

/// Encode a block file (see the module docs for the layout).
pub fn encode(header: &BlockHeader, block: &Block) -> Vec<u8> {
    let h = serde_json::to_vec(header).unwrap_or_default();
    let n = block.len();
    let mut out = Vec::with_capacity(8 + 4 + 8 + h.len() + 8 + n * BYTES_PER_POINT + 8);
    out.extend_from_slice(BLOCK_MAGIC);
    out.extend_from_slice(&BLOCK_FORMAT.to_le_bytes());
    out.extend_from_slice(&(h.len() as u64).to_le_bytes());
    out.extend_from_slice(&h);
    out.extend_from_slice(&((n * BYTES_PER_POINT) as u64).to_le_bytes());
    for col in [&block.trace, &block.det, &block.rho, &block.residual] {
        for v in col.iter() {
            out.extend_from_slice(&v.to_bits().to_le_bytes());
        }
    }
    out.extend_from_slice(&block.class);
    let sum = fnv1a64(&out);
    out.extend_from_slice(&sum.to_le_bytes());
    out
}

/// Decode a block file read from `path` (named in errors): checks the magic, the layout
/// version, every length, the checksum and the header.
pub fn decode(path: &Path, bytes: &[u8]) -> Result<(BlockHeader, Block), ShardError> {
    let corrupt = |reason: String| ShardError::Corrupt {
        path: path.to_path_buf(),
        reason,
    };
    let size = bytes.len();
    if size < 8 + 4 + 8 + 8 + 8 {
        return Err(corrupt(format!(
            "{size} bytes, shorter than any block file"
        )));
    }
    if &bytes[..8] != BLOCK_MAGIC {
        return Err(corrupt("not a strutt block file (bad magic)".into()));
    }
    let u64_at = |o: usize| -> Option<u64> {
        bytes
            .get(o..o + 8)
            .map(|s| u64::from_le_bytes(s.try_into().unwrap_or([0; 8])))
    };
    let format = u32::from_le_bytes(bytes[8..12].try_into().unwrap_or([0; 4]));
    let (body, sum) = bytes.split_at(size - 8);
    let sum = u64::from_le_bytes(sum.try_into().unwrap_or([0; 8]));
    let actual = fnv1a64(body);
    let hlen = u64_at(12).unwrap_or(u64::MAX);
    if hlen > MAX_HEADER_BYTES || 20 + hlen as usize + 8 > body.len() {
        return Err(corrupt(format!(
            "header length {hlen} does not fit in the {size}-byte file (cut short?)"
        )));
    }
    let h_end = 20 + hlen as usize;
    let plen = u64_at(h_end).unwrap_or(u64::MAX);
    let p_start = h_end + 8;
    if (body.len() - p_start) as u64 != plen {
        return Err(corrupt(format!(
            "payload is {} bytes, its header says {plen} (cut short?)",
            body.len() - p_start
        )));
    }
    if sum != actual {
        return Err(corrupt(format!(
            "checksum mismatch (stored {sum:016x}, computed {actual:016x})"
        )));
    }
    if format != BLOCK_FORMAT {
        return Err(ShardError::Version {
            path: path.to_path_buf(),
            found: format!("with block format {format}"),
            expected: format!("{} (block format {BLOCK_FORMAT})", strutt_model::VERSION),
        });
    }
    let header: BlockHeader = serde_json::from_slice(&bytes[20..h_end])
        .map_err(|e| corrupt(format!("unreadable header: {e}")))?;
    if header.format != BLOCK_FORMAT_NAME {
        return Err(corrupt(format!("header format is `{}`", header.format)));
    }
    let range = header.range();
    let n = range.len();
    if range.start > range.end || plen as usize != n * BYTES_PER_POINT {
        return Err(corrupt(format!(
            "payload of {plen} bytes does not hold points {range:?}"
        )));
    }
    let payload = &bytes[p_start..p_start + n * BYTES_PER_POINT];
    let col = |c: usize| -> Vec<f64> {
        payload[c * 8 * n..(c + 1) * 8 * n]
            .chunks_exact(8)
            .map(|s| f64::from_bits(u64::from_le_bytes(s.try_into().unwrap_or([0; 8]))))
            .collect()
    };
    let class_bytes = &payload[32 * n..];
    if class_bytes.iter().any(|&b| b > class::INACCURATE) {
        return Err(corrupt("point class not 0, 1, 2 or 3".into()));
    }
    let block = Block {
        range,
        trace: col(0),
        det: col(1),
        rho: col(2),
        residual: col(3),
        class: class_bytes.to_vec(),
    };
    Ok((header, block))
}

/// An I/O error on `path`: [`ShardError::NotADirectory`] when the output directory cannot
/// be one (strutt-io names the component in the way), [`ShardError::Io`] otherwise.
pub(crate) fn io_error(path: &Path, what: &str, e: std::io::Error) -> ShardError {
    if e.kind() == std::io::ErrorKind::NotADirectory {
        ShardError::NotADirectory {
            message: e.to_string(),
        }
    } else {
        ShardError::Io {
            path: path.to_path_buf(),
            message: format!("{what}: {e}"),
        }
    }
}

/// Largest payload of a single-mesh block file (bytes): every point of the largest map the
/// raster memory cap admits ([`crate::spec::DEFAULT_MEMORY_CAP`] /
/// [`crate::spec::RASTER_BYTES_PER_CELL`] points of [`BYTES_PER_POINT`] bytes).
pub const MAX_BLOCK_PAYLOAD_BYTES: u64 =
    crate::spec::DEFAULT_MEMORY_CAP / crate::spec::RASTER_BYTES_PER_CELL * BYTES_PER_POINT as u64;

/// Read a block file (single-mesh or drive, told by `magic`) with every length bounded
/// before it is read: the 20-byte prefix (magic, layout version, header length) first, so
/// that a device such as /dev/zero or a foreign file is refused after 20 bytes; then the
/// header (at most `MAX_HEADER_BYTES`), the payload length (at most `max_payload`), and
/// exactly the payload and checksum it announces (a longer file is refused). The bytes
/// returned are the whole file, for `decode`.
pub(crate) fn read_block_bytes(
    path: &Path,
    magic: &[u8; 8],
    max_payload: u64,
) -> Result<Vec<u8>, ShardError> {
    use std::io::Read;
    let io = |e: std::io::Error| ShardError::Io {
        path: path.to_path_buf(),
        message: format!("cannot read: {e}"),
    };
    let corrupt = |reason: String| ShardError::Corrupt {
        path: path.to_path_buf(),
        reason,
    };
    let mut f = std::fs::File::open(path).map_err(io)?;
    let mut bytes = Vec::new();
    let mut read_more = |bytes: &mut Vec<u8>, n: u64| -> Result<(), ShardError> {
        let before = bytes.len() as u64;
        (&mut f).take(n).read_to_end(bytes).map_err(io)?;
        if bytes.len() as u64 - before != n {
            return Err(corrupt(format!(
                "{} bytes, cut short (its lengths announce more)",
                bytes.len()
            )));
        }
        Ok(())
    };
    const PREFIX: u64 = 8 + 4 + 8;
    read_more(&mut bytes, PREFIX)?;
    if &bytes[..8] != magic {
        return Err(corrupt(format!(
            "not a strutt {} file (bad magic)",
            if magic == BLOCK_MAGIC {
                "block"
            } else {
                "drive block"
            }
        )));
    }
    let hlen = u64::from_le_bytes(bytes[12..20].try_into().unwrap_or([0; 8]));
    if hlen > MAX_HEADER_BYTES {
        return Err(corrupt(format!(
            "header length {hlen} is over the cap of {MAX_HEADER_BYTES} bytes"
        )));
    }
    read_more(&mut bytes, hlen + 8)?;
    let at = bytes.len() - 8;
    let plen = u64::from_le_bytes(bytes[at..].try_into().unwrap_or([0; 8]));
    if plen > max_payload {
        return Err(corrupt(format!(
            "payload length {plen} is over the block-file cap of {max_payload} bytes"
        )));
    }
    read_more(&mut bytes, plen + 8)?;
    let mut extra = [0u8; 1];
    if f.read(&mut extra).map_err(io)? != 0 {
        return Err(corrupt(format!(
            "longer than its lengths announce ({} bytes)",
            bytes.len()
        )));
    }
    Ok(bytes)
}

/// Read and decode the block file at `path` (lengths bounded before reading, see
/// [`MAX_BLOCK_PAYLOAD_BYTES`]).
pub fn read_block(path: &Path) -> Result<(BlockHeader, Block), ShardError> {
    let bytes = read_block_bytes(path, BLOCK_MAGIC, MAX_BLOCK_PAYLOAD_BYTES)?;
    decode(path, &bytes)
}

/// Write a block file atomically: to a `.NAME.XXXXXX.tmp` beside `path`, then rename over `path`
/// (with `sync`, the data is flushed to disk before the rename). A process killed at any
/// point leaves either no file at `path` or a complete one.
pub fn write_block(
    path: &Path,
    header: &BlockHeader,
    block: &Block,
    sync: bool,
) -> Result<(), ShardError> {
    write_atomic(path, &encode(header, block), sync)
}

/// Write `bytes` to `path` through a temporary file and a rename (strutt-io's writer).
pub fn write_atomic(path: &Path, bytes: &[u8], sync: bool) -> Result<(), ShardError> {
    strutt_io::write_atomic(path, bytes, sync).map_err(|e| io_error(path, "cannot write", e))
}

/// One shard file read from disk.
#[derive(Debug, Clone)]
pub struct ShardFile {
    /// Where it was read from.
    pub path: PathBuf,
    /// Its header.
    pub header: BlockHeader,
    /// Its values.
    pub block: Block,
}

/// Read every `*.shard` file in `inputs` (directories are scanned, not recursively; files
/// are taken as given), in path order.
pub fn read_shards(inputs: &[PathBuf]) -> Result<Vec<ShardFile>, ShardError> {
    let mut paths = Vec::new();
    for input in inputs {
        if input.is_dir() {
            let rd = std::fs::read_dir(input).map_err(|e| ShardError::Io {
                path: input.clone(),
                message: format!("cannot list: {e}"),
            })?;
            let mut here: Vec<PathBuf> = rd
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.is_file() && p.extension().is_some_and(|x| x == SHARD_EXT))
                .collect();
            here.sort();
            paths.extend(here);
        } else {
            paths.push(input.clone());
        }
    }
    let dirs = inputs
        .iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(", ");
    if paths.is_empty() {
        return Err(ShardError::NoShards(dirs));
    }
    paths
        .into_iter()
        .map(|path| {
            let (header, block) = read_block(&path)?;
            Ok(ShardFile {
                path,
                header,
                block,
            })
        })
        .collect()
}

/// First differing field of two identities (dotted path) and the two values, if any.
pub fn identity_difference(
    a: &serde_json::Value,
    b: &serde_json::Value,
) -> Option<(String, String, String)> {
    first_difference(a, b, "")
}

fn first_difference(
    a: &serde_json::Value,
    b: &serde_json::Value,
    path: &str,
) -> Option<(String, String, String)> {
    use serde_json::Value;
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            for (k, va) in x {
                let p = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                match y.get(k) {
                    Some(vb) => {
                        if let Some(d) = first_difference(va, vb, &p) {
                            return Some(d);
                        }
                    }
                    None => return Some((p, va.to_string(), "nothing".into())),
                }
            }
            y.keys()
                .find(|k| !x.contains_key(*k))
                .map(|k| (format!("{path}.{k}"), "nothing".into(), y[k].to_string()))
        }
        _ if a == b => None,
        _ => Some((path.to_string(), a.to_string(), b.to_string())),
    }
}

/// Verify that `shards` (read from `inputs`) are the complete, consistent and unduplicated
/// shards of one map; return their common identity and cost model and the shards in order.
///
/// Checks, each error naming the file: version, identity (case, arguments, parameters,
/// options, grid), shard count, duplicates and missing shards. The ranges are checked
/// against the cut by [`blocks_for`], once the caller has rebuilt the spec.
pub fn check_shards(
    shards: Vec<ShardFile>,
    inputs: &[PathBuf],
) -> Result<(serde_json::Value, CostModel, Vec<ShardFile>), ShardError> {
    let Some(first) = shards.first() else {
        return Err(ShardError::NoShards(String::new()));
    };
    let version = strutt_model::VERSION;
    for s in &shards {
        if s.header.tool_version != version {
            return Err(ShardError::Version {
                path: s.path.clone(),
                found: s.header.tool_version.clone(),
                expected: version.into(),
            });
        }
    }
    let shard_of = |s: &ShardFile| match s.header.kind {
        BlockKind::Shard { shard } => Ok(shard),
        BlockKind::Chunk { .. } => Err(ShardError::Corrupt {
            path: s.path.clone(),
            reason: "a resume chunk, not a shard file".into(),
        }),
    };
    let reference = first;
    let ref_id = shard_of(reference)?;
    for s in &shards[1..] {
        let id = shard_of(s)?;
        if s.header.fingerprint != reference.header.fingerprint {
            let (field, found, expected) =
                first_difference(&s.header.identity, &reference.header.identity, "")
                    .unwrap_or_else(|| {
                        (
                            "fingerprint".into(),
                            s.header.fingerprint.clone(),
                            reference.header.fingerprint.clone(),
                        )
                    });
            return Err(ShardError::Foreign {
                path: s.path.clone(),
                reference: reference.path.clone(),
                field,
                found,
                expected,
            });
        }
        let others = [
            ("shard count N", id.n.to_string(), ref_id.n.to_string()),
            (
                "grid",
                format!("{:?}", s.header.grid),
                format!("{:?}", reference.header.grid),
            ),
            (
                "cost_model",
                format!("{:?}", s.header.cost_model),
                format!("{:?}", reference.header.cost_model),
            ),
        ];
        for (field, found, expected) in others {
            if found != expected {
                return Err(ShardError::Foreign {
                    path: s.path.clone(),
                    reference: reference.path.clone(),
                    field: field.into(),
                    found,
                    expected,
                });
            }
        }
    }
    let keyed = shards
        .into_iter()
        .map(|s| Ok((shard_of(&s)?.k, s.path.clone(), s)))
        .collect::<Result<Vec<_>, ShardError>>()?;
    let shards = in_shard_order(ref_id.n, keyed, inputs)?;
    let identity = shards[0].header.identity.clone();
    let cost = shards[0].header.cost_model;
    Ok((identity, cost, shards))
}

/// Put shards 1…n in order: `keyed` holds each file's shard number k, its path and its
/// contents. A k seen twice is [`ShardError::Duplicate`] (naming both files), a k never seen
/// [`ShardError::Missing`] (naming the input directories). Shared by the single-mesh and the
/// drive shard files, whose headers differ.
pub(crate) fn in_shard_order<T>(
    n: usize,
    keyed: Vec<(usize, PathBuf, T)>,
    inputs: &[PathBuf],
) -> Result<Vec<T>, ShardError> {
    let mut slots: Vec<Option<(PathBuf, T)>> = (0..n).map(|_| None).collect();
    for (k, path, item) in keyed {
        if let Some((prev, _)) = &slots[k - 1] {
            return Err(ShardError::Duplicate {
                k,
                n,
                first: prev.clone(),
                second: path,
            });
        }
        slots[k - 1] = Some((path, item));
    }
    let missing: Vec<usize> = (1..=n).filter(|k| slots[k - 1].is_none()).collect();
    if !missing.is_empty() {
        return Err(ShardError::Missing {
            found: n - missing.len(),
            missing,
            n,
            dirs: inputs
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", "),
        });
    }
    Ok(slots.into_iter().flatten().map(|(_, item)| item).collect())
}

/// Check each shard's range against the cut of `spec` (a shard from a build with another
/// cut, or a renamed file, is caught here) and return the blocks in order.
pub fn blocks_for(
    spec: &MapSpec,
    cost: &CostModel,
    shards: Vec<ShardFile>,
) -> Result<Vec<Block>, ShardError> {
    let omega = spec.x.values();
    let ny = spec.y.n;
    let n = shards.len();
    let cut = partition_range(&omega, ny, 0..omega.len() * ny, n, cost)?;
    let mut out = Vec::with_capacity(n);
    for (k, s) in shards.into_iter().enumerate() {
        if s.header.grid != [omega.len(), ny] || s.block.range != cut[k] {
            return Err(ShardError::Range {
                path: s.path,
                k: k + 1,
                n,
                found: s.block.range,
                expected: cut[k].clone(),
            });
        }
        out.push(s.block);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Axis;
    use strutt_model::Params;

    fn spec(nx: usize, ny: usize) -> MapSpec {
        MapSpec::omega_kappa(
            Axis {
                min: 0.2,
                max: 4.0,
                n: nx,
            },
            Axis {
                min: 0.0,
                max: 1.0,
                n: ny,
            },
            Params::mathieu(0.05, 0.1, 1.0),
        )
    }

    #[test]
    fn shard_id_parses_and_rejects() {
        assert_eq!("3/16".parse::<ShardId>().unwrap(), ShardId { k: 3, n: 16 });
        for bad in ["0/4", "5/4", "1/0", "x/4", "4", "1/-2"] {
            let e = bad.parse::<ShardId>().unwrap_err().to_string();
            assert!(e.contains("--shard") && e.contains(bad), "{e}");
        }
    }

    #[test]
    fn partition_is_contiguous_and_balanced() {
        let s = spec(200, 200);
        let omega = s.x.values();
        let m = CostModel::default();
        for n in [1, 2, 4, 8, 16, 64] {
            let parts = partition_range(&omega, 200, 0..40_000, n, &m).unwrap();
            assert_eq!(parts.len(), n);
            assert_eq!(parts[0].start, 0);
            assert_eq!(parts[n - 1].end, 40_000);
            for w in parts.windows(2) {
                assert_eq!(w[0].end, w[1].start);
            }
            let costs: Vec<f64> = parts
                .iter()
                .map(|r| range_cost(&omega, 200, r.clone(), &m))
                .collect();
            let mean = costs.iter().sum::<f64>() / n as f64;
            let max = costs.iter().cloned().fold(0.0, f64::max);
            assert!(max / mean < 1.01, "n = {n}: max/mean = {}", max / mean);
        }
        // More parts than points: an error; as many: one point each.
        assert!(partition_range(&omega, 200, 0..3, 4, &m).is_err());
        let p = partition_range(&omega, 200, 10..14, 4, &m).unwrap();
        assert_eq!(p, vec![10..11, 11..12, 12..13, 13..14]);
    }

    #[test]
    fn blocks_reassemble_bitwise_to_the_raster() {
        let s = spec(23, 17);
        let full = crate::raster(&s, &|| {}).unwrap();
        let m = CostModel::default();
        let total = 23 * 17;
        for n in [1, 3, 7] {
            let parts = partition_range(&s.x.values(), 17, 0..total, n, &m).unwrap();
            let blocks: Vec<Block> = parts
                .into_iter()
                .map(|r| compute_range(&s, r, &|_| {}))
                .collect();
            let r = assemble(&s, blocks);
            // Bitwise: compare the bits, not the values (NaN-safe, −0 vs 0).
            let bits = |v: &Vec<Vec<f64>>| -> Vec<u64> {
                v.iter().flatten().map(|x| x.to_bits()).collect()
            };
            assert_eq!(bits(&r.spectral_radius), bits(&full.spectral_radius));
            assert_eq!(bits(&r.trace), bits(&full.trace));
            assert_eq!(bits(&r.det), bits(&full.det));
            assert_eq!(r.stable, full.stable);
            assert_eq!(
                r.liouville_residual_max.to_bits(),
                full.liouville_residual_max.to_bits()
            );
            assert_eq!(r, full);
        }
    }

    #[test]
    fn encode_decode_round_trip_and_corruption() {
        let s = spec(5, 4);
        let b = compute_range(&s, 3..13, &|_| {});
        let h = BlockHeader::new(
            BlockKind::Shard {
                shard: ShardId { k: 2, n: 3 },
            },
            [5, 4],
            3..13,
            CostModel::default(),
            serde_json::json!({"case": "x"}),
        );
        let bytes = encode(&h, &b);
        let p = Path::new("t.shard");
        let (h2, b2) = decode(p, &bytes).unwrap();
        assert_eq!(h2, h);
        assert_eq!(b2, b);
        // Truncated anywhere, or one bit flipped anywhere: rejected, naming the file.
        for cut in [0, 7, 20, bytes.len() / 2, bytes.len() - 1] {
            let e = decode(p, &bytes[..cut]).unwrap_err().to_string();
            assert!(e.contains("t.shard") && e.contains("truncated"), "{e}");
        }
        for at in [9, 30, bytes.len() - 40, bytes.len() - 3] {
            let mut c = bytes.clone();
            c[at] ^= 0x10;
            assert!(decode(p, &c).is_err(), "flip at {at} accepted");
        }
    }

    #[test]
    fn fnv_reference_values() {
        // Published FNV-1a 64 test vectors.
        assert_eq!(fnv1a64(b""), 0xcbf29ce484222325);
        assert_eq!(fnv1a64(b"a"), 0xaf63dc4c8601ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x85944171f73967e8);
    }

    #[test]
    fn block_reads_are_bounded_before_reading() {
        // /dev/zero (endless) is refused at its magic, after 20 bytes.
        if Path::new("/dev/zero").exists() {
            let e = read_block(Path::new("/dev/zero")).unwrap_err().to_string();
            assert!(e.contains("bad magic"), "{e}");
        }
        let d = std::env::temp_dir().join(format!("strutt-shard-cap-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let p = d.join("big.shard");
        // A payload length over the cap is refused from the lengths alone.
        let mut b = BLOCK_MAGIC.to_vec();
        b.extend_from_slice(&BLOCK_FORMAT.to_le_bytes());
        b.extend_from_slice(&2u64.to_le_bytes());
        b.extend_from_slice(b"{}");
        b.extend_from_slice(&(MAX_BLOCK_PAYLOAD_BYTES + 1).to_le_bytes());
        std::fs::write(&p, &b).unwrap();
        let e = read_block(&p).unwrap_err().to_string();
        assert!(e.contains("over the block-file cap"), "{e}");
        // A header length over its cap likewise.
        let mut b = BLOCK_MAGIC.to_vec();
        b.extend_from_slice(&BLOCK_FORMAT.to_le_bytes());
        b.extend_from_slice(&(MAX_HEADER_BYTES + 1).to_le_bytes());
        std::fs::write(&p, &b).unwrap();
        let e = read_block(&p).unwrap_err().to_string();
        assert!(e.contains("header length"), "{e}");
        // A good block with trailing bytes is refused; the block itself reads back.
        let h = BlockHeader::new(
            BlockKind::Shard {
                shard: ShardId { k: 1, n: 1 },
            },
            [1, 1],
            0..1,
            CostModel::default(),
            serde_json::json!({"t": 1}),
        );
        let blk = Block {
            range: 0..1,
            trace: vec![1.0],
            det: vec![0.5],
            rho: vec![0.9],
            residual: vec![0.0],
            class: vec![0],
        };
        let good = encode(&h, &blk);
        std::fs::write(&p, &good).unwrap();
        assert_eq!(read_block(&p).unwrap().1.rho, vec![0.9]);
        let mut longer = good.clone();
        longer.push(0);
        std::fs::write(&p, &longer).unwrap();
        let e = read_block(&p).unwrap_err().to_string();
        assert!(e.contains("longer than"), "{e}");
        let _ = std::fs::remove_dir_all(&d);
    }
}
