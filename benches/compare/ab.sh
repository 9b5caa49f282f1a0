#!/usr/bin/env bash
# Before/after timing of two rmp_compare builds, interleaved (A B A B ...) so
# that load from other processes hits both alike. Used for the before/after
# numbers in the optimization commits.
#
#   benches/compare/ab.sh OLD_BIN NEW_BIN [URDF...]
#
# Keep a copy of the old binary first: cp target/dist/rmp_compare bench-out/rmp_compare.old
# Prints, per model and algorithm, the median over ROUNDS (default 5) of each
# side's medians and the new/old ratio.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
OLD="$1"; NEW="$2"; shift 2
ROUNDS="${ROUNDS:-5}"
export RMP_COMPARE_MEASURE_MS="${RMP_COMPARE_MEASURE_MS:-400}"
if [[ $# -gt 0 ]]; then
    URDFS=("$@")
else
    ROBOTS="$ROOT/.venv/lib/python3.11/site-packages/cmeel.prefix/share/example-robot-data/robots"
    URDFS=("$ROOT/crates/rmp-core/models/humanoid.urdf" "$ROBOTS/talos_data/robots/talos_reduced.urdf")
fi
OUT="$ROOT/bench-out/ab"
mkdir -p "$OUT"
RAW="$OUT/raw.txt"
: >"$RAW"
for urdf in "${URDFS[@]}"; do
    id="$(basename "$urdf" .urdf)"
    "$NEW" configs "$urdf" "$OUT/$id.csv"
    for _ in $(seq 1 "$ROUNDS"); do
        "$OLD" time "$urdf" "$OUT/$id.csv" | sed 's/^RESULT rmp/RESULT old/' | grep '^RESULT' >>"$RAW"
        "$NEW" time "$urdf" "$OUT/$id.csv" | sed 's/^RESULT rmp/RESULT new/' | grep '^RESULT' >>"$RAW"
    done
done
python3 - "$RAW" <<'EOF'
import statistics, sys
from collections import defaultdict
t = defaultdict(list)
order = []
for line in open(sys.argv[1]):
    _, side, model, algo, med = line.split()[:5]
    t[(side, model, algo)].append(float(med))
    if (model, algo) not in order:
        order.append((model, algo))
print(f"{'model':<18}{'algo':<10}{'old ns':>10}{'new ns':>10}{'new/old':>9}")
for model, algo in order:
    o, n = statistics.median(t[('old', model, algo)]), statistics.median(t[('new', model, algo)])
    print(f"{model:<18}{algo:<10}{o:>10.0f}{n:>10.0f}{n / o:>9.2f}")
EOF
