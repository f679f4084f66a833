//! Shards and resume chunks of drive maps ([`crate::drive`]): the unit of work is a
//! computed row (a γ, κ or k_w row with all its speeds and refined boundaries; mirror rows
//! are copied at assembly), so a shard or a chunk is a contiguous run of
//! [`computed_rows`](crate::drive::computed_rows). Rows have the same speed grid, so the
//! cut is by row count: shard k of n holds rows ⌊(k−1)·R/n⌋ .. ⌊k·R/n⌋ of the R computed
//! rows.
//!
//! # Drive block files
//!
//! ```text
//! magic     8 bytes   "STRUTTDR"
//! format    u32 LE    DRIVE_BLOCK_FORMAT
//! hlen      u64 LE    length of the header
//! header    hlen      JSON BlockHeader (the single-mesh header: kind, grid [n_Ω, n_y],
//!                     range = [first, end) of the computed-row list, identity)
//! plen      u64 LE    length of the payload
//! payload   plen      per row: iy u64, evaluations u64, Liouville max f64, then per speed
//!                     ρ, ln ρ, ln ρ / T (f64) and the type (u8: 0 none, 1 flip,
//!                     2 divergence, 3 neimark_sacker), then the boundary count u64 and per
//!                     boundary Ω, ΔΩ, Ω of its unstable side (f64), entering (u8), type (u8)
//! checksum  u64 LE    FNV-1a 64 of every byte above
//! ```
//!
//! Floats travel as their bits (little-endian), so a merged or resumed map is bitwise the
//! one a single process computes. Files are written atomically (temporary name, rename).

use crate::drive::{DriveMapSpec, DrivePt, DriveRow, RowBoundary, compute_row, computed_rows};
use crate::resume::{ResumeStats, chunk_file_name};
use crate::shard::{BlockHeader, BlockKind, CostModel, ShardError, ShardId, fingerprint, fnv1a64};
use rayon::prelude::*;
use std::ops::Range;
use std::path::{Path, PathBuf};
use strutt_floquet::DriveInstability;

/// File magic of drive block files.
pub const DRIVE_BLOCK_MAGIC: &[u8; 8] = b"STRUTTDR";
/// Version of the drive block layout.
pub const DRIVE_BLOCK_FORMAT: u32 = 1;
/// Largest header accepted when reading.
const MAX_HEADER_BYTES: u64 = 64 << 20;

/// Whether `bytes` start like a drive block file.
pub fn is_drive_block(bytes: &[u8]) -> bool {
    bytes.len() >= 8 && &bytes[..8] == DRIVE_BLOCK_MAGIC
}

fn type_code(t: Option<DriveInstability>) -> u8 {
    match t {
        None => 0,
        Some(DriveInstability::Flip) => 1,
        Some(DriveInstability::Divergence) => 2,
        Some(DriveInstability::NeimarkSacker) => 3,
    }
}

fn type_of(c: u8) -> Option<Option<DriveInstability>> {
    Some(match c {
        0 => None,
        1 => Some(DriveInstability::Flip),
        2 => Some(DriveInstability::Divergence),
        3 => Some(DriveInstability::NeimarkSacker),
        _ => return None,
    })
}

/// Encode a drive block file.
pub fn encode(header: &BlockHeader, rows: &[DriveRow]) -> Vec<u8> {
    let h = serde_json::to_vec(header).unwrap_or_default();
    let mut payload = Vec::new();
    let f = |out: &mut Vec<u8>, v: f64| out.extend_from_slice(&v.to_bits().to_le_bytes());
    let u = |out: &mut Vec<u8>, v: u64| out.extend_from_slice(&v.to_le_bytes());
    for r in rows {
        u(&mut payload, r.iy as u64);
        u(&mut payload, r.evaluations as u64);
        f(&mut payload, r.liouville);
        for p in &r.pts {
            f(&mut payload, p.rho);
            f(&mut payload, p.ln_rho);
            f(&mut payload, p.exponent);
            payload.push(type_code(p.instability));
        }
        u(&mut payload, r.bounds.len() as u64);
        for b in &r.bounds {
            f(&mut payload, b.omega);
            f(&mut payload, b.omega_error);
            f(&mut payload, b.unstable_omega);
            payload.push(u8::from(b.entering));
            payload.push(type_code(Some(b.instability)));
        }
    }
    let mut out = Vec::with_capacity(8 + 4 + 8 + h.len() + 8 + payload.len() + 8);
    out.extend_from_slice(DRIVE_BLOCK_MAGIC);
    out.extend_from_slice(&DRIVE_BLOCK_FORMAT.to_le_bytes());
    out.extend_from_slice(&(h.len() as u64).to_le_bytes());
    out.extend_from_slice(&h);
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&payload);
    let sum = fnv1a64(&out);
    out.extend_from_slice(&sum.to_le_bytes());
    out
}

/// A bounds-checked reader over a payload.
struct Reader<'a> {
    b: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn take(&mut self, n: usize) -> Option<&[u8]> {
        let s = self.b.get(self.at..self.at.checked_add(n)?)?;
        self.at += n;
        Some(s)
    }
    fn u64(&mut self) -> Option<u64> {
        self.take(8)
            .map(|s| u64::from_le_bytes(s.try_into().unwrap_or([0; 8])))
    }
    fn f64(&mut self) -> Option<f64> {
        self.u64().map(f64::from_bits)
    }
    fn u8(&mut self) -> Option<u8> {
        self.take(1).map(|s| s[0])
    }
}

/// Decode a drive block file read from `path` (named in errors): magic, layout version,
/// lengths, checksum, header; the rows' lengths against the header's grid.
pub fn decode(path: &Path, bytes: &[u8]) -> Result<(BlockHeader, Vec<DriveRow>), ShardError> {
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
    if !is_drive_block(bytes) {
        return Err(corrupt("not a strutt drive block file (bad magic)".into()));
    }
    let (body, sum) = bytes.split_at(size - 8);
    let sum = u64::from_le_bytes(sum.try_into().unwrap_or([0; 8]));
    let mut rd = Reader { b: body, at: 8 };
    let format = rd
        .take(4)
        .map(|s| u32::from_le_bytes(s.try_into().unwrap_or([0; 4])))
        .unwrap_or(0);
    let hlen = rd.u64().unwrap_or(u64::MAX);
    if hlen > MAX_HEADER_BYTES || 20 + hlen as usize + 8 > body.len() {
        return Err(corrupt(format!(
            "header length {hlen} does not fit in the {size}-byte file (cut short?)"
        )));
    }
    let h_end = 20 + hlen as usize;
    rd.at = h_end;
    let plen = rd.u64().unwrap_or(u64::MAX);
    if (body.len() - rd.at) as u64 != plen {
        return Err(corrupt(format!(
            "payload is {} bytes, its header says {plen} (cut short?)",
            body.len() - rd.at
        )));
    }
    let actual = fnv1a64(body);
    if sum != actual {
        return Err(corrupt(format!(
            "checksum mismatch (stored {sum:016x}, computed {actual:016x})"
        )));
    }
    if format != DRIVE_BLOCK_FORMAT {
        return Err(ShardError::Version {
            path: path.to_path_buf(),
            found: format!("with drive block format {format}"),
            expected: format!(
                "{} (drive block format {DRIVE_BLOCK_FORMAT})",
                strutt_model::VERSION
            ),
        });
    }
    let header: BlockHeader = serde_json::from_slice(&bytes[20..h_end])
        .map_err(|e| corrupt(format!("unreadable header: {e}")))?;
    let nx = header.grid[0];
    let count = header.range().len();
    let bad = || corrupt("payload does not hold the rows its header names".into());
    let mut rows = Vec::with_capacity(count);
    for _ in 0..count {
        let iy = rd.u64().ok_or_else(bad)? as usize;
        let evaluations = rd.u64().ok_or_else(bad)? as usize;
        let liouville = rd.f64().ok_or_else(bad)?;
        let mut pts = Vec::with_capacity(nx.min(plen as usize / 25));
        for _ in 0..nx {
            let rho = rd.f64().ok_or_else(bad)?;
            let ln_rho = rd.f64().ok_or_else(bad)?;
            let exponent = rd.f64().ok_or_else(bad)?;
            let instability = rd.u8().and_then(type_of).ok_or_else(bad)?;
            pts.push(DrivePt {
                rho,
                ln_rho,
                exponent,
                instability,
            });
        }
        let nb = rd.u64().ok_or_else(bad)? as usize;
        if nb > nx {
            return Err(bad());
        }
        let mut bounds = Vec::with_capacity(nb);
        for _ in 0..nb {
            let omega = rd.f64().ok_or_else(bad)?;
            let omega_error = rd.f64().ok_or_else(bad)?;
            let unstable_omega = rd.f64().ok_or_else(bad)?;
            let entering = rd.u8().ok_or_else(bad)? != 0;
            let instability = rd.u8().and_then(type_of).flatten().ok_or_else(bad)?;
            bounds.push(RowBoundary {
                omega,
                omega_error,
                entering,
                instability,
                unstable_omega,
            });
        }
        rows.push(DriveRow {
            iy,
            pts,
            bounds,
            liouville,
            evaluations,
        });
    }
    if rd.at != body.len() {
        return Err(bad());
    }
    Ok((header, rows))
}

/// Largest payload of a drive block file (bytes): the largest drive map
/// ([`crate::drive::MAX_POINTS`] points) at twice its per-point memory estimate
/// ([`crate::drive::BYTES_PER_POINT`]), more than its rows, points and boundaries encode to.
pub const MAX_DRIVE_BLOCK_PAYLOAD_BYTES: u64 =
    2 * crate::drive::MAX_POINTS as u64 * crate::drive::BYTES_PER_POINT as u64;

/// Read and decode the drive block file at `path` (lengths bounded before reading, see
/// [`MAX_DRIVE_BLOCK_PAYLOAD_BYTES`]).
pub fn read_block(path: &Path) -> Result<(BlockHeader, Vec<DriveRow>), ShardError> {
    let bytes =
        crate::shard::read_block_bytes(path, DRIVE_BLOCK_MAGIC, MAX_DRIVE_BLOCK_PAYLOAD_BYTES)?;
    decode(path, &bytes)
}

/// Write a drive block file atomically (strutt-io's writer; `sync` flushes first).
pub fn write_block(
    path: &Path,
    header: &BlockHeader,
    rows: &[DriveRow],
    sync: bool,
) -> Result<(), ShardError> {
    crate::shard::write_atomic(path, &encode(header, rows), sync)
}

/// Positions [start, end) in the computed-row list of part `k` (1-based) of `n`.
pub fn part(rows: usize, k: usize, n: usize) -> Range<usize> {
    (k - 1) * rows / n..k * rows / n
}

/// The computed-row positions of shard `id` (an error when there are fewer rows than
/// shards).
pub fn shard_range(spec: &DriveMapSpec, id: ShardId) -> Result<Range<usize>, ShardError> {
    let rows = computed_rows(spec).len();
    if id.n > rows {
        return Err(ShardError::Spec {
            value: id.to_string(),
            reason: format!(
                "a drive map is cut by rows and this one computes {rows} (mirror rows γ ↔ 1 − γ are copied): use at most {rows} shards"
            ),
        });
    }
    Ok(part(rows, id.k, id.n))
}

/// Where and how to checkpoint (as [`crate::resume::Checkpoint`]).
pub use crate::resume::Checkpoint;

/// Why a resumable drive computation failed: a point (numerics, options) or a file.
#[derive(Debug, thiserror::Error)]
pub enum DriveRunError {
    /// A point of the map.
    #[error(transparent)]
    Map(#[from] crate::MapError),
    /// A chunk file.
    #[error(transparent)]
    Shard(#[from] ShardError),
}

/// Compute the computed rows at positions `range` of `spec` (validated by the caller) in
/// `chunks` chunks of rows in the current rayon pool (one task per chunk), reusing and
/// writing chunk files when `checkpoint` is given (as the single-mesh
/// [`crate::resume::compute_resumable`]). The rows are returned in order; bitwise
/// independent of threads, chunk count and interruptions. `progress` once per row.
pub fn compute_resumable(
    spec: &DriveMapSpec,
    range: Range<usize>,
    chunks: usize,
    checkpoint: Option<Checkpoint<'_>>,
    progress: &(dyn Fn() + Sync),
) -> Result<(Vec<DriveRow>, ResumeStats), DriveRunError> {
    let all = computed_rows(spec);
    let rows = &all[range.clone()];
    let grid = [spec.omega.len(), spec.y.len()];
    let count = chunks.clamp(1, rows.len().max(1));
    let plan: Vec<Range<usize>> = (1..=count)
        .map(|k| {
            let r = part(rows.len(), k, count);
            range.start + r.start..range.start + r.end
        })
        .collect();
    let mut stats = ResumeStats {
        chunks: count,
        ..ResumeStats::default()
    };
    let mut done: Vec<Option<Vec<DriveRow>>> = vec![None; count];
    let fp = checkpoint.map(|c| fingerprint(c.identity));
    if let Some(c) = checkpoint {
        let wanted = crate::resume::open_progress_dir(c.dir, count, &mut stats.discarded)?;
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
                        && h.range() == *r
                        && b.iter().map(|x| x.iy).eq(all[r.clone()].iter().copied());
                    good.then_some(b)
                }
                Err(_) => None,
            };
            match ok {
                Some(b) => {
                    b.iter().for_each(|_| progress());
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
    let computed: Vec<(usize, Result<Vec<DriveRow>, DriveRunError>)> = todo
        .into_par_iter()
        .map(|i| {
            let r = plan[i].clone();
            let mut out = Vec::with_capacity(r.len());
            for &iy in &all[r.clone()] {
                match compute_row(spec, iy) {
                    Ok(row) => out.push(row),
                    Err(e) => return (i, Err(e.into())),
                }
                progress();
            }
            if let Some(c) = checkpoint {
                let h = BlockHeader::new(
                    BlockKind::Chunk { index: i, count },
                    grid,
                    r,
                    CostModel::default(),
                    c.identity.clone(),
                );
                let path = c.dir.join(chunk_file_name(i, count));
                if let Err(e) = write_block(&path, &h, &out, false) {
                    return (i, Err(e.into()));
                }
            }
            (i, Ok(out))
        })
        .collect();
    for (i, b) in computed {
        done[i] = Some(b?);
    }
    Ok((done.into_iter().flatten().flatten().collect(), stats))
}

/// One drive shard file read from disk.
#[derive(Debug, Clone)]
pub struct DriveShardFile {
    /// Where it was read from.
    pub path: PathBuf,
    /// Its header.
    pub header: BlockHeader,
    /// Its rows.
    pub rows: Vec<DriveRow>,
}

/// Verify that `shards` are the complete, consistent, unduplicated shards of one drive map
/// (same tool version and identity, one shard count, none missing, none twice); return the
/// identity and the shards in order. Each error names a file.
pub fn check_shards(
    shards: Vec<DriveShardFile>,
    inputs: &[PathBuf],
) -> Result<(serde_json::Value, Vec<DriveShardFile>), ShardError> {
    let Some(first) = shards.first() else {
        return Err(ShardError::NoShards(String::new()));
    };
    let reference = first.clone();
    let shard_of = |s: &DriveShardFile| match s.header.kind {
        BlockKind::Shard { shard } => Ok(shard),
        BlockKind::Chunk { .. } => Err(ShardError::Corrupt {
            path: s.path.clone(),
            reason: "a resume chunk, not a shard file".into(),
        }),
    };
    let n = shard_of(&reference)?.n;
    let mut keyed = Vec::with_capacity(shards.len());
    for s in shards {
        if s.header.tool_version != strutt_model::VERSION {
            return Err(ShardError::Version {
                path: s.path.clone(),
                found: s.header.tool_version.clone(),
                expected: strutt_model::VERSION.into(),
            });
        }
        let id = shard_of(&s)?;
        if s.header.fingerprint != reference.header.fingerprint || id.n != n {
            return Err(ShardError::Foreign {
                path: s.path.clone(),
                reference: reference.path.clone(),
                field: if id.n != n {
                    "shard count N".into()
                } else {
                    "identity".into()
                },
                found: if id.n != n {
                    id.n.to_string()
                } else {
                    s.header.fingerprint.clone()
                },
                expected: if id.n != n {
                    n.to_string()
                } else {
                    reference.header.fingerprint.clone()
                },
            });
        }
        keyed.push((id.k, s.path.clone(), s));
    }
    let shards = crate::shard::in_shard_order(n, keyed, inputs)?;
    Ok((shards[0].header.identity.clone(), shards))
}

/// Check each shard against the cut of `spec` (its grid, its row positions and row
/// indices) and return all rows in order.
pub fn rows_for(
    spec: &DriveMapSpec,
    shards: Vec<DriveShardFile>,
) -> Result<Vec<DriveRow>, ShardError> {
    let all = computed_rows(spec);
    let n = shards.len();
    let grid = [spec.omega.len(), spec.y.len()];
    let mut out = Vec::with_capacity(all.len());
    for (k, s) in shards.into_iter().enumerate() {
        let want = part(all.len(), k + 1, n);
        let ok = s.header.grid == grid
            && s.header.range() == want
            && s.rows
                .iter()
                .map(|r| r.iy)
                .eq(all[want.clone()].iter().copied());
        if !ok {
            return Err(ShardError::Range {
                path: s.path,
                k: k + 1,
                n,
                found: s.header.range(),
                expected: want,
            });
        }
        out.extend(s.rows);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::drive::{DriveY, assemble, drive_map};
    use crate::resume::clear;
    use strutt_floquet::FloquetOptions;
    use strutt_model::DriveCase;

    fn spec() -> DriveMapSpec {
        let case = DriveCase::load(std::path::Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../reports/cases/dual_pinion.toml"
        )))
        .unwrap()
        .unwrap();
        let s = case.model.scales();
        DriveMapSpec {
            model: case.model.clone(),
            engaged: case.engaged(),
            omega: (0..14)
                .map(|i| s.omega_from_rpm(600.0 + 80.0 * i as f64 / 13.0))
                .collect(),
            y_kind: DriveY::MeshPhase,
            y: (0..10).map(|i| i as f64 / 10.0).collect(),
            opts: FloquetOptions::default(),
            refine: true,
            speed_tolerance: 1e-9,
            symmetry: true,
        }
    }

    #[test]
    fn encode_decode_is_bitwise_and_rejects_damage() {
        let sp = spec();
        let rows: Vec<DriveRow> = computed_rows(&sp)[..3]
            .iter()
            .map(|&i| compute_row(&sp, i).unwrap())
            .collect();
        assert!(rows.iter().any(|r| !r.bounds.is_empty()));
        let h = BlockHeader::new(
            BlockKind::Shard {
                shard: ShardId { k: 1, n: 2 },
            },
            [sp.omega.len(), sp.y.len()],
            0..3,
            CostModel::default(),
            serde_json::json!({"t": 1}),
        );
        let bytes = encode(&h, &rows);
        let p = Path::new("x.shard");
        let (h2, back) = decode(p, &bytes).unwrap();
        assert_eq!(h2, h);
        assert_eq!(back, rows);
        for cut in [bytes.len() - 1, bytes.len() / 2, 30] {
            assert!(decode(p, &bytes[..cut]).is_err(), "cut {cut}");
        }
        let mut flipped = bytes.clone();
        let mid = flipped.len() - 40;
        flipped[mid] ^= 1;
        let e = decode(p, &flipped).unwrap_err().to_string();
        assert!(e.contains("x.shard") && e.contains("checksum"), "{e}");
    }

    #[test]
    fn shards_and_resumed_chunks_assemble_to_the_one_shot_map() {
        let sp = spec();
        let one = drive_map(&sp, &|| {}).unwrap();
        let rows = computed_rows(&sp).len();
        for n in [1, 2, 3, rows] {
            let mut all = Vec::new();
            for k in 1..=n {
                let r = shard_range(&sp, ShardId { k, n }).unwrap();
                let (part, _) = compute_resumable(&sp, r, 4, None, &|| {}).unwrap();
                all.extend(part);
            }
            assert_eq!(assemble(&sp, all).unwrap(), one, "n = {n}");
        }
        assert!(shard_range(&sp, ShardId { k: 1, n: rows + 1 }).is_err());
        // Resume: interrupt (lose, truncate chunks; a temp file), rerun, same map.
        let dir = std::env::temp_dir().join(format!("strutt-drive-resume-{}", std::process::id()));
        let _ = clear(&dir);
        let id = serde_json::json!({"drive": 1});
        let cp = Some(Checkpoint {
            dir: &dir,
            identity: &id,
        });
        let run = |cp| compute_resumable(&sp, 0..rows, 4, cp, &|| {}).unwrap();
        let (a, s) = run(cp);
        assert_eq!(assemble(&sp, a).unwrap(), one);
        assert_eq!((s.reused, s.computed), (0, 4));
        let name = |i| dir.join(chunk_file_name(i, 4));
        std::fs::remove_file(name(1)).unwrap();
        let bytes = std::fs::read(name(2)).unwrap();
        std::fs::write(name(2), &bytes[..bytes.len() / 2]).unwrap();
        std::fs::write(dir.join(".chunk-0003-of-0004.chunk.1.tmp"), b"partial").unwrap();
        let (b, s) = run(cp);
        assert_eq!(assemble(&sp, b).unwrap(), one);
        assert_eq!((s.reused, s.computed, s.discarded), (2, 2, 1));
        // Chunks of another map are not reused.
        let other = serde_json::json!({"drive": 2});
        let (_, s) = run(Some(Checkpoint {
            dir: &dir,
            identity: &other,
        }));
        assert_eq!((s.reused, s.computed, s.discarded), (0, 4, 4));
        clear(&dir).unwrap();
    }
}
