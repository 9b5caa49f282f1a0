#!/usr/bin/env bash
# Instructions per configuration of the batch calls (rmp_core::batch) against
# the single calls in a loop, under callgrind: a load-independent companion of
# criterion's forward_kinematics_batch, crb_inertia_batch and rmp_sample_batch.
#
#   cargo build --release -p rmp-benches --bin rmp_profile
#   benches/compare/icount_batch.sh humanoid [URDF...]
#
# Per configuration: (Ir(64 B configurations) - Ir(none)) / 64 B, B batches of
# the 64 seeded configurations. Valgrind hides AVX-512, so the dispatched
# kernels run their AVX2 build here.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
BIN="${RMP_PROFILE_BIN:-${CARGO_TARGET_DIR:-$ROOT/target}/release/rmp_profile}"
# Valgrind stops at an instruction it does not know (it says which on stderr): say so.
ir() {
    local out
    out="$(valgrind --tool=callgrind --callgrind-out-file=/dev/null "$@" 2>&1)" || {
        echo "icount_batch.sh: '$*' failed under valgrind:" >&2
        grep -E "unhandled|Unrecognised" <<<"$out" >&2 || true
        exit 1
    }
    sed -n 's/.*I *refs: *//p' <<<"$out" | tr -d ,
}
B=${B:-5}   # batches of 64
printf '| model | group | loop Ir/config | batch Ir/config | batch / loop |\n| --- | --- | ---: | ---: | ---: |\n'
for model in "$@"; do
  arg=(); [[ "$model" != humanoid ]] && arg=("$model")
  id=$(basename "$model" .urdf)
  for pair in "forward_kinematics forward_kinematics_batch" "crb_inertia crb_inertia_batch" "rmp_sample rmp_sample_batch"; do
    read -r single batch <<<"$pair"
    s1=$(ir "$BIN" $single $((64*B)) "${arg[@]}"); s0=$(ir "$BIN" $single 0 "${arg[@]}")
    b1=$(ir "$BIN" $batch $B "${arg[@]}"); b0=$(ir "$BIN" $batch 0 "${arg[@]}")
    s=$(( (s1 - s0) / (64*B) )); b=$(( (b1 - b0) / (64*B) ))
    printf '| %s | %s | %d | %d | %s |\n' "$id" "$batch" "$s" "$b" "$(python3 -c "print(f'{$b/$s:.2f}x')")"
  done
done
