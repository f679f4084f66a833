#!/usr/bin/env bash
# End-to-end test of the sharded map on a real single-node Slurm (`make test-slurm`):
# stand up slurmctld + slurmd + munge on localhost (setup.sh), submit a 4-shard map as a job
# array plus a dependent merge (deploy/slurm/submit.sh), wait for the merge (with a
# timeout), and compare the merged map.json and charts with a local run, byte for byte.
set -euo pipefail
cd "$(dirname "$0")/../.."
ROOT=$PWD
STRUTT=${STRUTT:-$ROOT/target/release/strutt}
TIMEOUT=${SLURM_TEST_TIMEOUT:-150}
SHARDS=4
# Small grid (the whole test in well under 3 minutes), Ω down to 0.2 so that the cost
# balance matters.
MAP_ARGS=(--omega 0.2:4:40 --kappa 0:1:30 --zeta 0.05)
start=$SECONDS

[[ -x $STRUTT ]] || { echo "test-slurm: no binary at $STRUTT (make build)" >&2; exit 1; }
WORK=$(mktemp -d "${TMPDIR:-/tmp}/strutt-slurm-test.XXXXXX")
chmod 755 "$WORK"
fail() {
    echo "test-slurm: FAIL: $*" >&2
    for f in "$WORK"/slurm/logs/*; do [[ -f $f ]] && { echo "--- $f" >&2; cat "$f" >&2; }; done
    echo "test-slurm: 0 passed, 1 failed"
    exit 1
}

bash tests/slurm/setup.sh

# The reference: one local process.
"$STRUTT" map "${MAP_ARGS[@]}" --out "$WORK/local" >/dev/null

# The cluster run, from the work directory (the jobs start in the submit directory).
ids=$(cd "$WORK" && "$ROOT/deploy/slurm/submit.sh" -n "$SHARDS" -o "$WORK/slurm" -c 1 -m 200M \
    -t 00:05:00 -s "$STRUTT" -- "${MAP_ARGS[@]}")
read -r array merge <<<"$ids"
echo "test-slurm: array $array, merge $merge" >&2

state=
deadline=$((SECONDS + TIMEOUT))
while (( SECONDS < deadline )); do
    state=$(scontrol show job "$merge" 2>/dev/null | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p' | head -n1)
    case $state in
        COMPLETED) break ;;
        FAILED|CANCELLED|TIMEOUT|NODE_FAIL|OUT_OF_MEMORY|BOOT_FAIL|DEADLINE|PREEMPTED)
            fail "merge job $merge ended $state" ;;
    esac
    sleep 1
done
[[ $state == COMPLETED ]] || { scancel "$array" "$merge" 2>/dev/null || true; fail "merge job $merge not done after ${TIMEOUT}s (state '$state')"; }

# Every array task ran and succeeded.
for i in $(seq 0 $((SHARDS - 1))); do
    s=$(scontrol show job "${array}_$i" 2>/dev/null | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p' | head -n1)
    [[ $s == COMPLETED ]] || fail "array task ${array}_$i is '$s'"
done
n=$(ls "$WORK"/slurm/shards/*.shard | wc -l)
[[ $n -eq $SHARDS ]] || fail "$n shard files, expected $SHARDS"

# Byte-for-byte: map.json and every chart.
for f in "$WORK"/local/*; do
    name=$(basename "$f")
    cmp "$f" "$WORK/slurm/map/$name" || fail "$name differs between the local run and the Slurm merge"
done
[[ $(ls "$WORK/local" | wc -l) -eq $(ls "$WORK/slurm/map" | wc -l) ]] || fail "different file sets"

echo "test-slurm: $SHARDS shards on $(hostname -s) merged into $(ls "$WORK/local" | tr '\n' ' ')— identical to the local run ($((SECONDS - start)) s)"
rm -rf "$WORK"
echo "test-slurm: 1 passed, 0 failed"
