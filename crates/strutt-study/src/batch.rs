//! The batch engine of gear-train maps: a map is a list of independent rows (one parameter
//! value each, every speed and its refined boundaries), so a shard is a contiguous run of
//! rows and a resume chunk is a shorter one. Both are the same block: the serialized study
//! ([`MapJob`]) with its fingerprint, the row range, the rows, and a checksum. Floats travel
//! through JSON as their shortest round-trip decimal (serde_json), so a merged or resumed map
//! is bitwise the one a single process computes.
//!
//! Shard k of n (1 ≤ k ≤ n ≤ rows) holds rows ⌊(k−1)R/n⌋ .. ⌊kR/n⌋ of the R rows (rows share
//! the speed grid, so their costs are alike). The identity of a block is the fingerprint of
//! its study; merging checks that every block carries the same study and that the ranges
//! cover every row exactly once.

use crate::StudyError;
use crate::map::{MapJob, MapRow, fnv1a64, map_rows};
use serde::{Deserialize, Serialize};
use std::ops::Range;
use std::path::{Path, PathBuf};
use strutt_model::error::ModelError;

/// The `format` of a block file.
pub const BLOCK_FORMAT: &str = "strutt-train-map-block";
/// The layout version.
pub const BLOCK_VERSION: u32 = 1;
/// Largest block file read (bytes).
pub const MAX_BLOCK_BYTES: u64 = 1 << 30;
/// Resume chunks per map (at least one row each).
pub const RESUME_CHUNKS: usize = 16;

/// A block of rows of one map study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Block {
    /// [`BLOCK_FORMAT`].
    pub format: String,
    /// [`BLOCK_VERSION`].
    pub version: u32,
    /// The study's fingerprint.
    pub fingerprint: String,
    /// The study.
    pub job: MapJob,
    /// Rows [start, end).
    pub range: [usize; 2],
    /// The rows, in order.
    pub rows: Vec<MapRow>,
    /// FNV-1a 64 (hex) of the JSON of `rows`.
    pub checksum: String,
}

fn checksum(rows: &[MapRow]) -> String {
    let bytes = serde_json::to_vec(rows).expect("rows serialize");
    format!("{:016x}", fnv1a64(&bytes))
}

fn bad(path: &Path, why: impl std::fmt::Display) -> StudyError {
    StudyError::Input(ModelError::OutOfRange {
        field: path.display().to_string(),
        value: "(block file)".into(),
        allowed: format!("a complete gear-train map block: {why}"),
    })
}

impl Block {
    /// The block of `rows` of `job`.
    pub fn new(job: &MapJob, range: Range<usize>, rows: Vec<MapRow>) -> Block {
        Block {
            format: BLOCK_FORMAT.into(),
            version: BLOCK_VERSION,
            fingerprint: job.fingerprint(),
            job: job.clone(),
            range: [range.start, range.end],
            checksum: checksum(&rows),
            rows,
        }
    }

    /// The block's bytes (JSON).
    pub fn to_bytes(&self) -> Vec<u8> {
        serde_json::to_vec(self).expect("a block serializes")
    }

    /// Read and check a block file: format, version, checksum, fingerprint of its study,
    /// rows matching the range.
    pub fn read(path: &Path) -> Result<Block, StudyError> {
        let meta = std::fs::metadata(path).map_err(|e| bad(path, e))?;
        if !meta.is_file() || meta.len() > MAX_BLOCK_BYTES {
            return Err(bad(
                path,
                format!("a regular file of at most {MAX_BLOCK_BYTES} bytes"),
            ));
        }
        let bytes = std::fs::read(path).map_err(|e| bad(path, e))?;
        let b: Block = serde_json::from_slice(&bytes).map_err(|e| bad(path, e))?;
        if b.format != BLOCK_FORMAT || b.version != BLOCK_VERSION {
            return Err(bad(path, format!("format {BLOCK_FORMAT} v{BLOCK_VERSION}")));
        }
        if checksum(&b.rows) != b.checksum {
            return Err(bad(
                path,
                "its checksum does not match (truncated or edited)",
            ));
        }
        if b.job.fingerprint() != b.fingerprint {
            return Err(bad(path, "its study does not match its fingerprint"));
        }
        let [a, e] = b.range;
        let ok = a <= e
            && e <= b.job.values.len()
            && b.rows.len() == e - a
            && b.rows.iter().enumerate().all(|(i, r)| {
                r.index == a + i
                    && r.points.len() == b.job.rpm.len()
                    && r.exponent.len() == b.job.rpm.len()
            });
        if !ok {
            return Err(bad(path, "its rows do not match its range"));
        }
        Ok(b)
    }
}

/// Whether `bytes` start like a block file.
pub fn is_block(bytes: &[u8]) -> bool {
    let head = format!("{{\"format\":\"{BLOCK_FORMAT}\"");
    bytes.starts_with(head.as_bytes())
}

/// Rows of shard `k` of `n` (1-based) over `rows` rows.
pub fn shard_rows(rows: usize, k: usize, n: usize) -> Result<Range<usize>, StudyError> {
    if !(1..=n).contains(&k) || n > rows {
        return Err(ModelError::range(
            "--shard",
            n as f64,
            format!("K/N with 1 ≤ K ≤ N ≤ {rows} (the map's rows: one row is the smallest shard)"),
        )
        .into());
    }
    Ok((k - 1) * rows / n..k * rows / n)
}

/// The file name of shard `k` of `n`.
pub fn shard_file_name(k: usize, n: usize) -> String {
    format!("shard-{k:04}-of-{n:04}.shard")
}

/// What a resumable computation did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ResumeStats {
    /// Chunks found complete and reused.
    pub reused_chunks: usize,
    /// Chunks computed.
    pub computed_chunks: usize,
}

/// Write `bytes` to `path` atomically (temporary name in the same directory, then rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), StudyError> {
    let dir = path.parent().unwrap_or_else(|| Path::new("."));
    std::fs::create_dir_all(dir).map_err(|e| bad(dir, e))?;
    let tmp = dir.join(format!(
        ".{}.tmp-{}",
        path.file_name()
            .map_or("block".into(), |n| n.to_string_lossy()),
        std::process::id()
    ));
    std::fs::write(&tmp, bytes).map_err(|e| bad(&tmp, e))?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        bad(path, e)
    })
}

/// The rows `range` of `job`, in chunks kept in `progress` (a directory; `None`: no chunks):
/// a chunk whose file exists and carries this study is reused, the others are computed and
/// written. The rows are the same bits as one uninterrupted computation.
pub fn rows_resumable(
    job: &MapJob,
    range: Range<usize>,
    progress: Option<&Path>,
) -> Result<(Vec<MapRow>, ResumeStats), StudyError> {
    let Some(dir) = progress else {
        return Ok((map_rows(job, range)?, ResumeStats::default()));
    };
    let len = range.end - range.start;
    let chunks = RESUME_CHUNKS.min(len.max(1));
    let fp = job.fingerprint();
    let mut rows = Vec::with_capacity(len);
    let mut stats = ResumeStats::default();
    for c in 0..chunks {
        let r = range.start + c * len / chunks..range.start + (c + 1) * len / chunks;
        if r.is_empty() {
            continue;
        }
        let path: PathBuf = dir.join(format!("rows-{:06}-{:06}.block", r.start, r.end));
        let reused = Block::read(&path)
            .ok()
            .filter(|b| b.fingerprint == fp && b.range == [r.start, r.end]);
        match reused {
            Some(b) => {
                stats.reused_chunks += 1;
                rows.extend(b.rows);
            }
            None => {
                let part = map_rows(job, r.clone())?;
                write_atomic(&path, &Block::new(job, r, part.clone()).to_bytes())?;
                stats.computed_chunks += 1;
                rows.extend(part);
            }
        }
    }
    Ok((rows, stats))
}

/// Join the blocks of one study: the same fingerprint everywhere, every row exactly once.
pub fn merge(blocks: Vec<(PathBuf, Block)>) -> Result<(MapJob, Vec<MapRow>), StudyError> {
    let Some((first_path, first)) = blocks.first() else {
        return Err(ModelError::Missing {
            field: "shards".into(),
            hint: "no shard files were given".into(),
        }
        .into());
    };
    let fp = first.fingerprint.clone();
    let job = first.job.clone();
    let first_path = first_path.clone();
    let mut blocks = blocks;
    for (p, b) in &blocks {
        if b.fingerprint != fp {
            return Err(bad(
                p,
                format!(
                    "another study than {} (case {:?} vs {:?}, or other axes, options or case contents)",
                    first_path.display(),
                    b.job.case,
                    job.case
                ),
            ));
        }
    }
    blocks.sort_by_key(|(_, b)| b.range[0]);
    let mut next = 0;
    let mut rows = Vec::with_capacity(job.values.len());
    for (p, b) in blocks {
        if b.range[0] != next {
            return Err(bad(
                &p,
                if b.range[0] < next {
                    format!("rows {}.. overlap another shard", b.range[0])
                } else {
                    format!(
                        "rows {next}..{} are in no shard (missing shard files?)",
                        b.range[0]
                    )
                },
            ));
        }
        next = b.range[1];
        rows.extend(b.rows);
    }
    if next != job.values.len() {
        return Err(bad(
            &first_path,
            format!(
                "rows {next}..{} are in no shard (missing shard files?)",
                job.values.len()
            ),
        ));
    }
    Ok((job, rows))
}
