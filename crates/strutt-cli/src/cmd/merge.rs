//! `strutt merge`: join the shards of a sharded map (`strutt map … --shard K/N`) into the
//! map a single `strutt map …` run writes, byte for byte.
//!
//! Every shard carries the identity of its map (tool version, the map command's arguments,
//! case, parameters, options, plane and axes) and a checksum. Merge refuses, naming the
//! shard file: a missing, duplicated, truncated or corrupt shard, a shard of another map
//! (foreign case, options, grid or shard count) or of another version. It then rebuilds the
//! map command from the identity, checks that the case still resolves to the same map (the
//! case file did not change since), reassembles the raster and hands it to the map
//! command's own output stage: the same tracing, charts and JSON writer.

use crate::cmd::map;
use crate::common::CliError;
use clap::Parser;
use std::path::PathBuf;
use strutt_map::shard::{self, ShardError};

/// Merge the shards of a map (`strutt map … --shard K/N --out DIR`) into the map a single
/// process writes (same map.json and chart bytes), single-mesh or [drive] maps alike (the
/// shard files say which). DIR… are shard directories (every *.shard file in them) or
/// shard files. Exit code 2 if a shard is missing, duplicated,
/// truncated, corrupt or of another map or version; the error names the shard file.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Shard directories or shard files.
    #[arg(required = true, value_name = "DIR")]
    inputs: Vec<PathBuf>,
    /// Output directory of the merged map (default: the map command's default,
    /// reports/out/<case>/map).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads for tracing and charts (default: one per core).
    #[arg(long)]
    threads: Option<usize>,
    /// Print a JSON summary instead of a table.
    #[arg(long)]
    json: bool,
    /// Gear-train maps: write map.json only (single-mesh maps take this from the shards'
    /// own command).
    #[arg(long)]
    no_plots: bool,
}

/// `strutt map`'s arguments, parsed from the argument list stored in a shard.
#[derive(Debug, Parser)]
#[command(name = "map", no_binary_name = false)]
struct MapCommand {
    #[command(flatten)]
    args: map::Args,
}

fn shard_error(e: ShardError) -> CliError {
    CliError::Input(e.to_string())
}

/// Run.
pub fn run(args: Args) -> Result<u8, CliError> {
    if args.threads == Some(0) {
        return Err(CliError::Input(
            "invalid `--threads` = 0: must be ≥ 1".into(),
        ));
    }
    if let Some(paths) = train_block_paths(&args.inputs)? {
        return merge_train(&args, &paths);
    }
    let shards = shard::read_shards(&args.inputs).map_err(shard_error)?;
    let (identity, cost, shards) =
        shard::check_shards(shards, &args.inputs).map_err(shard_error)?;
    let first = shards[0].path.clone();
    let fingerprint = shards[0].header.fingerprint.clone();

    // The map command the shards were cut from, with this run's output flags.
    let cmd = map_command(&args, &identity, &first)?;
    let prepared = map::prepare(&cmd.args)?;
    if shard::fingerprint(&prepared.identity) != fingerprint {
        let what = shard::identity_difference(&identity, &prepared.identity)
            .map(|(field, then, now)| format!("`{field}` was {then}, is now {now}"))
            .unwrap_or_else(|| "the identity differs".into());
        return Err(CliError::Input(format!(
            "the shards in {} were computed for another state of the case (was the case file edited since?): {what}",
            first.parent().unwrap_or(&first).display()
        )));
    }
    let blocks = shard::blocks_for(&prepared.spec, &cost, shards).map_err(shard_error)?;
    let raster = shard::assemble(&prepared.spec, blocks);
    map::finish(&cmd.args, &prepared, raster)
}

/// The `*.shard` files of `inputs` (directories scanned, not recursively; files as given),
/// in path order.
fn shard_paths(inputs: &[PathBuf]) -> Result<Vec<PathBuf>, CliError> {
    let mut paths = Vec::new();
    for input in inputs {
        if input.is_dir() {
            let rd = std::fs::read_dir(input)
                .map_err(|e| CliError::Io(format!("{}: cannot list: {e}", input.display())))?;
            for e in rd.flatten() {
                let p = e.path();
                if p.extension().is_some_and(|x| x == shard::SHARD_EXT) {
                    paths.push(p);
                }
            }
        } else {
            paths.push(input.clone());
        }
    }
    paths.sort();
    Ok(paths)
}

/// The shard files of `inputs` when they are gear-train map blocks (the first bytes say so);
/// `None` when none is; an error when only some are.
fn train_block_paths(inputs: &[PathBuf]) -> Result<Option<Vec<PathBuf>>, CliError> {
    let paths = shard_paths(inputs)?;
    let head_len = 64;
    let mut train = 0;
    for p in &paths {
        let mut head = vec![0u8; head_len];
        let n = std::fs::File::open(p)
            .and_then(|mut f| std::io::Read::read(&mut f, &mut head))
            .unwrap_or(0);
        train += usize::from(strutt_study::batch::is_block(&head[..n]));
    }
    if train == 0 {
        return Ok(None);
    }
    if train != paths.len() {
        return Err(CliError::Input(
            "the inputs mix gear-train map shards with other shards: merge the shards of one map"
                .into(),
        ));
    }
    Ok(Some(paths))
}

/// Merge gear-train map shards: each block checked (format, checksum, its study's
/// fingerprint), every block of one study, every row once; then the map command's own
/// output stage writes the bytes of a one-shot run.
fn merge_train(args: &Args, paths: &[PathBuf]) -> Result<u8, CliError> {
    let mut blocks = Vec::with_capacity(paths.len());
    for p in paths {
        blocks.push((p.clone(), strutt_study::batch::Block::read(p)?));
    }
    let (job, rows) = strutt_study::batch::merge(blocks)?;
    let case = job.case()?;
    let map = strutt_study::map::assemble(&job, rows);
    let out_dir = args
        .out
        .clone()
        .unwrap_or_else(|| crate::common::default_out_named(&case.name, "map"));
    crate::cmd::map_train::finish(&case, &job, &map, &out_dir, args.no_plots, args.json)
}

/// The map command stored in a shard identity, with this merge's output flags.
fn map_command(
    args: &Args,
    identity: &serde_json::Value,
    first: &std::path::Path,
) -> Result<MapCommand, CliError> {
    let argv: Vec<String> = identity
        .get(map::IDENTITY_ARGV)
        .and_then(|v| serde_json::from_value(v.clone()).ok())
        .ok_or_else(|| {
            CliError::Input(format!(
                "shard {} is corrupt: its identity has no map command",
                first.display()
            ))
        })?;
    let mut full = vec!["map".to_string()];
    full.extend(argv);
    if let Some(o) = &args.out {
        full.push("--out".into());
        full.push(o.display().to_string());
    }
    if let Some(t) = args.threads {
        full.push("--threads".into());
        full.push(t.to_string());
    }
    if args.json {
        full.push("--json".into());
    }
    MapCommand::try_parse_from(&full).map_err(|e| {
        CliError::Input(format!(
            "shard {}: its map command `{}` does not parse in this build: {e}",
            first.display(),
            full.join(" ")
        ))
    })
}
