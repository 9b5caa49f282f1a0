#!/usr/bin/env bash
# Instructions per call, ours vs Pinocchio, under callgrind: a load-independent
# companion of run.sh for a shared, busy machine (instruction counts are not
# time: libm calls, IPC and cache behaviour differ, so run.sh's wall-clock
# ratios are the measure of record; these say where the work is).
#
#   benches/compare/icount.sh [URDF...]      (after run.sh has built everything)
#
# For each algorithm: Ir(N iterations) - Ir(0 iterations), divided by N, for
# target/dist/rmp_profile and bench-out/compare/pin_harness_hdr
# (PIN_PROFILE=<algo>:<N>), on the same seeded configurations.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
OUT="$ROOT/bench-out/compare"
RMP="${RMP_PROFILE_BIN:-$ROOT/target/dist/rmp_profile}"
PIN="$OUT/pin_harness_hdr"
N="${N:-2000}"
if [[ $# -gt 0 ]]; then
    URDFS=("$@")
else
    ROBOTS="$ROOT/.venv/lib/python3.11/site-packages/cmeel.prefix/share/example-robot-data/robots"
    URDFS=("$ROOT/crates/rmp-core/models/humanoid.urdf" "$ROBOTS/talos_data/robots/talos_reduced.urdf"
        "$ROBOTS/simple_humanoid_description/urdf/simple_humanoid.urdf")
fi
ir() { valgrind --tool=callgrind --callgrind-out-file=/dev/null "$@" 2>&1 | sed -n 's/.*I *refs: *//p' | tr -d ,; }
per_call() { # <iterations> <command for N> <command for 0>
    local n="$1" a b
    a="$(eval "$2")"; b="$(eval "$3")"
    echo $(( (a - b) / n ))
}
# ours / Pinocchio pairs: <our algorithm> <Pinocchio algorithm> <our iterations> <Pinocchio's>
PAIRS=("forward_kinematics fk $N $N" "crb_inertia ccrba $N $N" "centroidal_momentum_matrix cmm $N $N"
    "com_jacobian com_jac $N $N" "crb_inertia_jacobian ccrba $N $N" "crb_inertia_jacobian ccrba_fd $N $((N / 40 + 1))"
    "mass_matrix crba $N $N" "bias_forces rnea $N $N")
printf '| model | ours | Pinocchio | ours Ir/call | Pinocchio Ir/call | ratio |\n| --- | --- | --- | ---: | ---: | ---: |\n'
for urdf in "${URDFS[@]}"; do
    id="$(basename "$urdf" .urdf)"
    csv="$OUT/$id.csv"
    [[ -f "$csv" ]] || "$ROOT/target/dist/rmp_compare" configs "$urdf" "$csv"
    for pair in "${PAIRS[@]}"; do
        read -r ours theirs n m <<<"$pair"
        a="$(per_call "$n" "ir '$RMP' $ours $n '$urdf'" "ir '$RMP' $ours 0 '$urdf'")"
        b="$(per_call "$m" "PIN_PROFILE=$theirs:$m ir '$PIN' '$urdf' '$csv' $id x" "PIN_PROFILE=$theirs:0 ir '$PIN' '$urdf' '$csv' $id x")"
        printf '| %s | %s | %s | %d | %d | %s |\n' "$id" "$ours" "$theirs" "$a" "$b" "$(python3 -c "print(f'{$a/$b:.2f}x')")"
    done
done
