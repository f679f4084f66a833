#!/usr/bin/env bash
# Submit a sharded stability map to Slurm: a job array of N shards and a merge job that
# starts when every shard succeeded (--dependency=afterok).
#
#   deploy/slurm/submit.sh [options] -- CASE_OR_FLAGS…
#
# options:
#   -n N            shards (default 4)
#   -o DIR          output root (default strutt-map-out): DIR/shards, DIR/map, DIR/logs
#   -c CPUS         cpus per shard task (default 2)
#   -m MEM          memory per CPU of a shard task (default 256M)
#   -t TIME         time limit of one shard task (default 00:30:00)
#   -p PARTITION    partition (default: the cluster's default)
#   -s STRUTT       path of the strutt binary (default: $STRUTT, else `strutt` on PATH)
#
# Prints "ARRAY_JOB_ID MERGE_JOB_ID" on stdout. Run it from the directory the case path is
# relative to: the jobs run there (Slurm's default working directory is the submit dir).
set -euo pipefail
HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)

N=4
OUT=strutt-map-out
CPUS=2
MEM=256M
TIME=00:30:00
PARTITION=
STRUTT_BIN=${STRUTT:-strutt}
usage() { sed -n '2,18p' "${BASH_SOURCE[0]}" >&2; exit 2; }
while getopts "n:o:c:m:t:p:s:h" opt; do
    case $opt in
        n) N=$OPTARG ;;
        o) OUT=$OPTARG ;;
        c) CPUS=$OPTARG ;;
        m) MEM=$OPTARG ;;
        t) TIME=$OPTARG ;;
        p) PARTITION=$OPTARG ;;
        s) STRUTT_BIN=$OPTARG ;;
        *) usage ;;
    esac
done
shift $((OPTIND - 1))
[[ ${1:-} == -- ]] && shift
[[ $# -ge 1 ]] || usage
[[ $N =~ ^[1-9][0-9]*$ ]] || { echo "submit.sh: -n must be a positive integer" >&2; exit 2; }

# Absolute binary path: the jobs may start in another environment.
if [[ $STRUTT_BIN == */* ]]; then
    STRUTT_BIN=$(cd "$(dirname "$STRUTT_BIN")" && pwd)/$(basename "$STRUTT_BIN")
else
    STRUTT_BIN=$(command -v "$STRUTT_BIN") || { echo "submit.sh: no strutt binary (set -s or STRUTT)" >&2; exit 2; }
fi
mkdir -p "$OUT/shards" "$OUT/logs"
part=()
[[ -n $PARTITION ]] && part=(--partition "$PARTITION")

array=$(STRUTT=$STRUTT_BIN sbatch --parsable "${part[@]}" \
    --array="0-$((N - 1))" --cpus-per-task="$CPUS" --mem-per-cpu="$MEM" --time="$TIME" \
    --output="$OUT/logs/map-%A_%a.out" \
    "$HERE/strutt-map.sbatch" "$N" "$OUT/shards" "$@")
array=${array%%;*}
merge=$(STRUTT=$STRUTT_BIN sbatch --parsable "${part[@]}" \
    --dependency="afterok:$array" --kill-on-invalid-dep=yes --cpus-per-task="$CPUS" \
    --output="$OUT/logs/merge-%j.out" \
    "$HERE/merge.sbatch" "$OUT/map" "$OUT/shards")
merge=${merge%%;*}
echo "submit.sh: array job $array ($N shards), merge job $merge -> $OUT/map" >&2
echo "$array $merge"
