#!/usr/bin/env bash
# Merge the shards of a map into the map a single `strutt map` run writes (same bytes):
#
#   sbatch --dependency=afterok:ARRAY_JOB merge.sbatch FINAL_DIR SHARD_DIR…
#
# `strutt merge` verifies that the shards are complete, consistent (same case, options,
# grid, version) and not duplicated, and checks each file's checksum; it then traces the
# tongue boundaries, draws the charts and writes FINAL_DIR/map.json (+ charts).
#SBATCH --job-name=strutt-merge
#SBATCH --cpus-per-task=2
#SBATCH --mem=2G
#SBATCH --time=00:30:00
set -euo pipefail

if [[ $# -lt 2 ]]; then
    echo "usage: sbatch --dependency=afterok:JOB merge.sbatch FINAL_DIR SHARD_DIR…" >&2
    exit 2
fi
FINAL=$1
shift
STRUTT=${STRUTT:-strutt}
THREADS=${SLURM_CPUS_PER_TASK:-1}
echo "strutt-merge: $* -> $FINAL on $(hostname -s), $THREADS threads" >&2
exec "$STRUTT" merge "$@" --out "$FINAL" --threads "$THREADS"
