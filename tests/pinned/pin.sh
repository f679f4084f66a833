#!/usr/bin/env bash
# Pin the JSON results of every shipped case's main commands.
#
#   tests/pinned/pin.sh BINARY OUTDIR [CASES_DIR]
#
# Runs BINARY (a strutt executable) on every CASES_DIR/*.toml (default reports/cases) for the
# commands params, floquet, map, response, frc, margin, campbell, modes, preload, reverse,
# simulate, check and report, with fixed small arguments (small grids, few points, short
# simulations) so that the whole pin takes well under a minute. For each (case, command) it
# writes into OUTDIR/<case>/:
#   <command>.exit            the exit code (a command that refuses a case form pins its exit 2)
#   <command>.json            stdout, when it is JSON (every command is run with --json)
#   <command>.stdout          stdout otherwise
#   <command>.stderr          stderr (not compared: messages may change wording)
#   <command>.<file>.json     every JSON file the command wrote into its output directory
#                             (sub-directories joined by '.')
# Compare two pins with tests/pinned/compare.py OLD NEW.
set -u

if [ $# -lt 2 ]; then
    echo "usage: $0 BINARY OUTDIR [CASES_DIR]" >&2
    exit 2
fi
BIN=$1
OUT=$2
HERE=$(cd "$(dirname "$0")" && pwd)
CASES=${3:-$HERE/../../reports/cases}
if [ ! -x "$BIN" ]; then
    echo "error: $BIN is not an executable" >&2
    exit 2
fi
BIN=$(cd "$(dirname "$BIN")" && pwd)/$(basename "$BIN")
mkdir -p "$OUT" || exit 2
OUT=$(cd "$OUT" && pwd)
SCRATCH=$(mktemp -d)
trap 'rm -rf "$SCRATCH"' EXIT

# Per-command wall-clock bound (s): a command that hangs is pinned as exit 124.
TIMEOUT=${PIN_TIMEOUT:-60}

# Small fixed grids.
SINGLE_MAP_ARGS=(--omega 0.2:4:24 --kappa 0:1:12)
DRIVE_MAP_ARGS=(--mesh-phase 0:1:6)
DRIVE_POINTS=12
SINGLE_SIM_TAU=300
DRIVE_SIM_PERIODS=10
DRIVE_SAMPLES=64
REVERSE_SAMPLES=400
CHECK_POINTS=15
FALLBACK_OMEGA_MIN=0.5
FALLBACK_OMEGA_MAX=1.5

has_table() { grep -Eq "^[[:space:]]*\[$1\][[:space:]]*(#.*)?$" "$2"; }

# "MIN MAX" of the case's [margin] rpm_range, or nothing.
rpm_min_max() {
    sed -n 's/^[[:space:]]*rpm_range[[:space:]]*=[[:space:]]*\[[[:space:]]*\([^],[:space:]]*\)[[:space:]]*,[[:space:]]*\([^][:space:]]*\)[[:space:]]*\].*/\1 \2/p' "$1" | head -n 1
}

# run CASE_NAME COMMAND ARGS... : run and collect.
run() {
    local name=$1 cmd=$2
    shift 2
    local dir=$OUT/$name work=$SCRATCH/$name/$cmd
    mkdir -p "$dir" "$work"
    local t0
    t0=$(date +%s.%N)
    (cd "$work" && timeout "$TIMEOUT" "$BIN" "$cmd" "$@" >"$SCRATCH/stdout" 2>"$dir/$cmd.stderr")
    local rc=$?
    local t1
    t1=$(date +%s.%N)
    echo "$rc" >"$dir/$cmd.exit"
    # JSON when its first non-blank character opens an object or an array (compare.py parses it).
    if [ "$(tr -d ' \t\r\n' <"$SCRATCH/stdout" | head -c 1)" = "{" ] ||
        [ "$(tr -d ' \t\r\n' <"$SCRATCH/stdout" | head -c 1)" = "[" ]; then
        mv "$SCRATCH/stdout" "$dir/$cmd.json"
    else
        mv "$SCRATCH/stdout" "$dir/$cmd.stdout"
    fi
    if [ -d "$work/out" ]; then
        (cd "$work/out" && find . -type f -name '*.json' | sort) | while read -r f; do
            local rel=${f#./}
            cp "$work/out/$rel" "$dir/$cmd.${rel//\//.}"
        done
    fi
    awk -v n="$name" -v c="$cmd" -v r="$rc" -v s="$t0" -v e="$t1" \
        'BEGIN { printf "%-14s %-9s exit %-3s %6.2f s\n", n, c, r, e - s }'
}

start=$(date +%s.%N)
for case in "$CASES"/*.toml; do
    [ -e "$case" ] || continue
    case=$(cd "$(dirname "$case")" && pwd)/$(basename "$case")
    name=$(basename "$case" .toml)
    drive=0
    has_table drive "$case" && drive=1
    read -r rmin rmax <<<"$(rpm_min_max "$case")"

    run "$name" params "$case" --json
    run "$name" floquet "$case" --json
    if [ $drive = 1 ]; then
        run "$name" map "$case" --rpm "${rmin:-5}:${rmax:-160}:$DRIVE_POINTS" "${DRIVE_MAP_ARGS[@]}" \
            --no-plots --no-resume --json --out out
        run "$name" response "$case" --samples "$DRIVE_SAMPLES" --json
        run "$name" frc "$case" --points "$DRIVE_POINTS" --no-charts --json --out out
        run "$name" simulate "$case" --periods "$DRIVE_SIM_PERIODS" --no-plots --json --out out
    else
        run "$name" map "$case" "${SINGLE_MAP_ARGS[@]}" --no-plots --no-resume --json --out out
        run "$name" response "$case" --json
        if has_table frc "$case"; then
            run "$name" frc "$case" --no-charts --json --out out
        elif has_table gear "$case" && [ -n "${rmin:-}" ]; then
            run "$name" frc "$case" --rpm-min "$rmin" --rpm-max "$rmax" --no-charts --json --out out
        else
            run "$name" frc "$case" --omega-min "$FALLBACK_OMEGA_MIN" --omega-max "$FALLBACK_OMEGA_MAX" \
                --no-charts --json --out out
        fi
        run "$name" simulate "$case" --tau-end "$SINGLE_SIM_TAU" --no-plots --json --out out
    fi
    run "$name" margin "$case" --json
    run "$name" campbell "$case" --no-plots --json --out out
    run "$name" modes "$case" --json
    if [ -n "${rmin:-}" ]; then
        run "$name" preload "$case" --rpm "$rmin:$rmax:$DRIVE_POINTS" --no-charts --json --out out
    else
        run "$name" preload "$case" --rpm "5:160:$DRIVE_POINTS" --no-charts --json --out out
    fi
    run "$name" reverse "$case" --samples "$REVERSE_SAMPLES" --no-charts --json --out out
    run "$name" check "$case" --points "$CHECK_POINTS" --no-plots --json --out out
    run "$name" report "$case" --json --out out
done
end=$(date +%s.%N)
awk -v s="$start" -v e="$end" -v o="$OUT" 'BEGIN { printf "pinned into %s in %.1f s\n", o, e - s }'
