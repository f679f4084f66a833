#!/usr/bin/env bash
# One array task = one shard of a stability map: `strutt map … --shard K/N`.
#
#   sbatch --array=0-$((N-1)) strutt-map.sbatch N SHARD_DIR CASE_OR_FLAGS…
#
# Array task i computes shard K = i + 1 of N into SHARD_DIR/shard-000K-of-000N.shard
# (written atomically; a task killed or preempted halfway leaves no shard file, and its
# completed chunks in SHARD_DIR/.progress-shard-… let a requeued task continue).
# Usually submitted by submit.sh, which also queues the dependent merge job; see README.md
# for the resource requests. The defaults below are overridden by sbatch's command line.
#SBATCH --job-name=strutt-map
#SBATCH --cpus-per-task=2
#SBATCH --mem-per-cpu=256M
#SBATCH --time=00:30:00
#SBATCH --requeue
set -euo pipefail

if [[ $# -lt 2 || -z ${SLURM_ARRAY_TASK_ID:-} ]]; then
    echo "usage: sbatch --array=0-\$((N-1)) strutt-map.sbatch N SHARD_DIR CASE_OR_FLAGS…" >&2
    exit 2
fi
N=$1
SHARD_DIR=$2
shift 2
K=$((SLURM_ARRAY_TASK_ID + 1))
STRUTT=${STRUTT:-strutt}
# One rayon worker per allocated CPU (the map's bytes do not depend on it).
THREADS=${SLURM_CPUS_PER_TASK:-1}

echo "strutt-map: shard $K/$N on $(hostname -s), $THREADS threads, job ${SLURM_ARRAY_JOB_ID:-?}_${SLURM_ARRAY_TASK_ID}" >&2
exec "$STRUTT" map "$@" --shard "$K/$N" --threads "$THREADS" --out "$SHARD_DIR"
