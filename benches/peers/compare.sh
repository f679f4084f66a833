#!/usr/bin/env bash
# Time strutt against the plain vectorized-numpy RK4 peer (rk4_map.py) on the same grid at
# the same accuracy, and print the ratio.
#
#   benches/peers/compare.sh            # 200 x 200 grid, accuracy target 1e-8
#   GRID=400 TARGET=1e-10 benches/peers/compare.sh
#
# 1. Reference: strutt at tolerance 1e-13 on a check subset (12 x 6 points, Ω ∈ [0.2, 4],
#    κ ∈ [0, 1], ζ = 0.05; Ω = 0.2 is the hardest point for fixed steps per period).
# 2. strutt's error at its default tolerance (1e-10) on that subset, for the record.
# 3. The peer's step count N per period: doubled from 250 until its max relative error in ρ
#    on the subset is ≤ TARGET, then trimmed with the RK4 error law (error ∝ N⁻⁴) and
#    verified.
# 4. Timing on GRID x GRID: strutt end-to-end (`strutt map --no-plots`: process start, all
#    points, tongue tracing, map.json written), best of 5; the peer's numpy compute alone
#    (no interpreter start-up or import), best of 3 — both choices favour the peer.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
GRID=${GRID:-200}
TARGET=${TARGET:-1e-8}
ZETA=0.05
CHECK=(--omega 0.2:4:12 --kappa 0:1:6)
FULL=(--omega "0.2:4:$GRID" --kappa "0:1:$GRID")
python3 -c "import numpy" 2>/dev/null || { echo "numpy missing: pip install -r $here/requirements.txt" >&2; exit 2; }
[ -n "${SKIP_BUILD:-}" ] || cargo build --release -q -p strutt-cli --manifest-path "$root/Cargo.toml"
bin="$root/target/release/strutt"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

"$bin" map --zeta $ZETA "${CHECK[@]}" --tolerance 1e-13 --no-plots --out "$tmp/ref" >/dev/null
"$bin" map --zeta $ZETA "${CHECK[@]}" --no-plots --out "$tmp/def" >/dev/null
strutt_err=$(python3 - "$tmp/ref/map.json" "$tmp/def/map.json" <<'PY'
import json, sys
import numpy as np
r = np.array(json.load(open(sys.argv[1]))["spectral_radius"])
d = np.array(json.load(open(sys.argv[2]))["spectral_radius"])
print(f"{np.max(np.abs(d - r) / r):.3e}")
PY
)
echo "check subset 12 x 6, ζ = $ZETA: strutt (default tolerance 1e-10) max relative error in ρ = $strutt_err"

peer_err() {
    python3 "$here/rk4_map.py" --zeta $ZETA "${CHECK[@]}" --steps "$1" --reference "$tmp/ref/map.json" |
        python3 -c "import json,sys; print(json.load(sys.stdin)['max_rel_error_rho'])"
}
n=250
err=$(peer_err $n)
while python3 -c "import sys; sys.exit(0 if float('$err') > float('$TARGET') else 1)"; do
    fail_n=$n
    fail_err=$err
    n=$((n * 2))
    err=$(peer_err $n)
done
# Trim: N = N_fail · (err_fail / target)^(1/4) · 1.02, kept if it meets the target.
trim=$(python3 -c "import math; print(math.ceil($fail_n * ($fail_err / $TARGET) ** 0.25 * 1.02))")
if [ "$trim" -lt "$n" ]; then
    e2=$(peer_err "$trim")
    if python3 -c "import sys; sys.exit(0 if float('$e2') <= float('$TARGET') else 1)"; then
        n=$trim
        err=$e2
    fi
fi
echo "peer: N = $n RK4 steps per period reach max relative error in ρ = $err (target $TARGET)"

# Timing on the full grid.
best_strutt=$(python3 - "$bin" "$tmp/t" $ZETA "${FULL[@]}" <<'PY'
import subprocess, sys, time
bin, out, zeta, *full = sys.argv[1:]
best = float("inf")
for _ in range(5):
    t0 = time.perf_counter()
    subprocess.run([bin, "map", "--zeta", zeta, *full, "--no-plots", "--out", out],
                   check=True, stdout=subprocess.DEVNULL)
    best = min(best, time.perf_counter() - t0)
print(f"{best:.4f}")
PY
)
best_peer=inf
for _ in 1 2 3; do
    # Current numpy is slowed by these OpenBLAS overrides (see the env docs): unset here only.
    s=$(env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE python3 "$here/rk4_map.py" --zeta $ZETA \
        "${FULL[@]}" --steps "$n" | python3 -c "import json,sys; print(json.load(sys.stdin)['seconds'])")
    best_peer=$(python3 -c "print(min(float('$best_peer'), $s))")
done
echo "grid $GRID x $GRID, ζ = $ZETA:"
echo "  strutt map (whole process, JSON written): ${best_strutt} s"
echo "  numpy RK4 peer, N = $n (compute only):    $(printf '%.4f' "$best_peer") s"
python3 -c "print(f'  ratio peer / strutt = {$best_peer / $best_strutt:.1f}x')"
