//! Resumable maps: the work is computed in chunks (equal-cost contiguous blocks of points,
//! the cut of [`crate::shard`]), each written on completion as a block file in a progress
//! directory, atomically (temporary name, then rename). Rerunning the same computation
//! reads back every chunk that is complete, intact (length and checksum) and of the same
//! map (fingerprint of the identity), recomputes the rest, and returns the values a single
//! uninterrupted run computes, bitwise.
//!
//! Interrupts: Ctrl-C or kill -9 lose at most the chunks in flight (one per worker). After
//! a power loss a renamed chunk may hold garbage (its data was not flushed): its checksum
//! fails and it is recomputed, so chunks need no fsync; only final outputs are synced.

use crate::shard::{
    Block, BlockHeader, BlockKind, CostModel, ShardError, compute_range_seq, fingerprint,
    partition_range, read_block, write_block,
};
use crate::spec::MapSpec;
use rayon::prelude::*;
use std::ops::Range;
use std::path::Path;

/// Default name of the progress directory inside a map's output directory.
pub const PROGRESS_DIR: &str = ".progress";

/// The progress directory of a map written to `out_dir`: `OUT/.progress` for a whole map,
/// `OUT/.progress-shard-K-of-N` for shard K of N (shards may share an output directory).
pub fn progress_dir(out_dir: &Path, shard: Option<crate::shard::ShardId>) -> std::path::PathBuf {
    match shard {
        Some(id) => out_dir.join(format!(
            "{}-{}",
            PROGRESS_DIR,
            crate::shard::shard_file_name(id.k, id.n).trim_end_matches(".shard")
        )),
        None => out_dir.join(PROGRESS_DIR),
    }
}
/// Extension of chunk files.
pub const CHUNK_EXT: &str = "chunk";
/// Default number of chunks of a run: fine enough that an interrupt loses little and that
/// 2–16 workers stay busy, coarse enough that the files cost nothing (a 200 × 200 map:
/// 64 files of about 20 kB).
pub const DEFAULT_CHUNKS: usize = 64;

/// File name of chunk `index` (0-based) of `count`.
pub fn chunk_file_name(index: usize, count: usize) -> String {
    format!("chunk-{index:04}-of-{count:04}.{CHUNK_EXT}")
}

/// What a resumable run did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ResumeStats {
    /// Chunks of the run.
    pub chunks: usize,
    /// Chunks read back from an earlier run.
    pub reused: usize,
    /// Chunks computed now.
    pub computed: usize,
    /// Chunk files rejected (corrupt, another map, another cut) and removed.
    pub discarded: usize,
}

/// Where and how to checkpoint.
#[derive(Debug, Clone, Copy)]
pub struct Checkpoint<'a> {
    /// Progress directory (created if missing).
    pub dir: &'a Path,
    /// Identity of the map (see [`BlockHeader::identity`]); chunks of another identity are
    /// discarded.
    pub identity: &'a serde_json::Value,
}

/// Compute the points `range` of `spec` (validated by the caller) in `chunks` equal-cost
/// chunks under `cost`, in the current rayon pool (one task per chunk), reusing and
/// writing chunk files when `checkpoint` is given. `progress(points)` is called as points
/// are read back or computed. The returned block is bitwise independent of the thread
/// count, of the chunk count and of any interruption. The chunks are returned in order
/// (contiguous, covering `range`): see [`crate::shard::assemble`] and [`Block::concat`].
pub fn compute_resumable(
    spec: &MapSpec,
    range: Range<usize>,
    chunks: usize,
    cost: &CostModel,
    checkpoint: Option<Checkpoint<'_>>,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<(Vec<Block>, ResumeStats), ShardError> {
    let omega = spec.x.values();
    let ny = spec.y.n;
    let grid = [omega.len(), ny];
    let count = chunks.clamp(1, range.len().max(1));
    let plan = partition_range(&omega, ny, range.clone(), count, cost)?;
    let mut stats = ResumeStats {
        chunks: count,
        ..ResumeStats::default()
    };
    let mut done: Vec<Option<Block>> = vec![None; count];
    let fp = checkpoint.map(|c| fingerprint(c.identity));
    if let Some(c) = checkpoint {
        let wanted = open_progress_dir(c.dir, count, &mut stats.discarded)?;
        for (i, r) in plan.iter().enumerate() {
            let path = c.dir.join(&wanted[i]);
            if !path.exists() {
                continue;
            }
            let ok = match read_block(&path) {
                Ok((h, b)) => {
                    let good = Some(&h.fingerprint) == fp.as_ref()
                        && h.tool_version == strutt_model::VERSION
                        && h.kind == (BlockKind::Chunk { index: i, count })
                        && h.grid == grid
                        && b.range == *r;
                    good.then_some(b)
                }
                Err(_) => None,
            };
            match ok {
                Some(b) => {
                    progress(b.len());
                    done[i] = Some(b);
                    stats.reused += 1;
                }
                None => {
                    let _ = std::fs::remove_file(&path);
                    stats.discarded += 1;
                }
            }
        }
    }
    let todo: Vec<usize> = (0..count).filter(|&i| done[i].is_none()).collect();
    stats.computed = todo.len();
    let computed: Vec<(usize, Result<Block, ShardError>)> = todo
        .into_par_iter()
        .map(|i| {
            let r = plan[i].clone();
            let block = compute_range_seq(spec, r.clone(), progress);
            if let Some(c) = checkpoint {
                let h = BlockHeader::new(
                    BlockKind::Chunk { index: i, count },
                    grid,
                    r,
                    *cost,
                    c.identity.clone(),
                );
                let path = c.dir.join(chunk_file_name(i, count));
                if let Err(e) = write_block(&path, &h, &block, false) {
                    return (i, Err(e));
                }
            }
            (i, Ok(block))
        })
        .collect();
    for (i, b) in computed {
        done[i] = Some(b?);
    }
    Ok((done.into_iter().flatten().collect(), stats))
}

/// Remove a progress directory and its chunk files (after the final output is written).
pub fn clear(dir: &Path) -> Result<(), ShardError> {
    match std::fs::remove_dir_all(dir) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(ShardError::Io {
            path: dir.to_path_buf(),
            message: format!("cannot remove the progress directory: {e}"),
        }),
    }
}

/// Create the progress directory `dir` for `count` chunks and remove what is not one of their
/// files (leftovers of another cut or an interrupted write; `discarded` counts the finished
/// files among them). Returns the chunk file names, by index. Shared by the single-mesh and
/// the drive maps' resume.
pub(crate) fn open_progress_dir(
    dir: &std::path::Path,
    count: usize,
    discarded: &mut usize,
) -> Result<Vec<String>, ShardError> {
    // strutt-io's creation names a file, device or dangling link in the way.
    strutt_io::create_dir_all(dir)
        .map_err(|e| crate::shard::io_error(dir, "cannot create the progress directory", e))?;
    let wanted: Vec<String> = (0..count).map(|i| chunk_file_name(i, count)).collect();
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if !wanted.contains(&name) {
                let _ = std::fs::remove_file(e.path());
                *discarded += usize::from(!name.ends_with(".tmp"));
            }
        }
    }
    Ok(wanted)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Axis;
    use strutt_model::Params;

    #[test]
    fn resumed_run_is_bitwise_the_uninterrupted_one() {
        let spec = MapSpec::omega_kappa(
            Axis {
                min: 0.3,
                max: 3.0,
                n: 19,
            },
            Axis {
                min: 0.0,
                max: 0.8,
                n: 11,
            },
            Params::mathieu(0.05, 0.1, 1.0),
        );
        let all = 0..19 * 11;
        let cost = CostModel::default();
        let run = |cp: Option<Checkpoint<'_>>| {
            let (b, s) = compute_resumable(&spec, all.clone(), 8, &cost, cp, &|_| {}).unwrap();
            (Block::concat(b), s)
        };
        let (plain, _) = compute_resumable(&spec, all.clone(), 1, &cost, None, &|_| {}).unwrap();
        let plain = Block::concat(plain);
        let dir = std::env::temp_dir().join(format!("strutt-resume-{}", std::process::id()));
        let _ = clear(&dir);
        let id = serde_json::json!({"test": 1});
        let cp = Some(Checkpoint {
            dir: &dir,
            identity: &id,
        });
        let (a, s) = run(cp);
        assert_eq!(a, plain);
        assert_eq!((s.reused, s.computed), (0, 8));
        // Simulate an interrupt: lose two chunks, truncate one, leave a temp file.
        let name = |i| dir.join(chunk_file_name(i, 8));
        std::fs::remove_file(name(2)).unwrap();
        std::fs::remove_file(name(7)).unwrap();
        let bytes = std::fs::read(name(4)).unwrap();
        std::fs::write(name(4), &bytes[..bytes.len() / 2]).unwrap();
        std::fs::write(dir.join(".chunk-0005-of-0008.chunk.1.tmp"), b"partial").unwrap();
        let (b, s) = run(cp);
        assert_eq!(b, plain);
        assert_eq!((s.reused, s.computed, s.discarded), (5, 3, 1));
        // Chunks of another map are not reused.
        let other = serde_json::json!({"test": 2});
        let cp2 = Some(Checkpoint {
            dir: &dir,
            identity: &other,
        });
        let (_, s) = run(cp2);
        assert_eq!((s.reused, s.computed, s.discarded), (0, 8, 8));
        clear(&dir).unwrap();
        assert!(!dir.exists());
    }
}
