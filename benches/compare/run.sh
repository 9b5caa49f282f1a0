#!/usr/bin/env bash
# Side by side with Pinocchio: the same URDFs, the same seeded configurations,
# the same timing loop, in one run; prints ratios of medians.
#
#   benches/compare/run.sh [URDF...]
#
# Without arguments: the shipped humanoid, Talos (talos_reduced) and
# simple_humanoid from the installed example-robot-data package.
#
# Steps:
#   1. a venv (RMP_VENV, default .venv at the repository root; created if
#      missing) with pin, example-robot-data, and the header-only packages the
#      pin wheel lacks for C++ use (cmeel-eigen, cmeel-urdfdom-headers);
#   2. our timing binary: cargo build --profile dist -p rmp-benches --bin rmp_compare
#      (the dist profile: fat LTO, codegen-units = 1; default
#      x86-64 target, no target-cpu=native);
#   3. the C++ harness against the wheel's headers and libraries, with
#      g++ -O3 -DNDEBUG and no -march=native (the same spirit as rustc's
#      default target), twice: header-only (every algorithm inlined into the
#      harness) and with PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION (the
#      algorithms called in the wheel's precompiled libpinocchio_default);
#      Pinocchio's time is the faster of the two, per algorithm;
#   4. per model: `rmp_compare configs` writes bench-out/compare/<id>.csv,
#      then ROUNDS rounds (default 5) of [ours, Pinocchio header-only,
#      Pinocchio library], each reading that file; a round's time is the
#      median over batches of time per call; the headline is each side's best
#      round (other processes only ever slow a round down), the median over
#      rounds is reported beside it;
#   5. compare.py checks that both sides computed the same mass, CoM, Ig and
#      Jacobian norms at configuration 0, and prints the ratio tables
#      (markdown) to stdout and bench-out/compare/results.md.
#
# Profiling: PIN_PROFILE=<algo>:<iterations> bench-out/compare/pin_harness_hdr <urdf> <csv> <id> x
# runs one Pinocchio algorithm in a loop (for callgrind), as rmp_profile does ours.
#
# On a shared machine run it as `nice -n -10 benches/compare/run.sh` (root).
#
# Knobs: RMP_VENV, ROUNDS, RMP_COMPARE_MEASURE_MS (per algorithm and round,
# default 1000), CXX (default g++), CXXFLAGS_EXTRA.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
cd "$ROOT"
OUT="$ROOT/bench-out/compare"
mkdir -p "$OUT"
VENV="${RMP_VENV:-$ROOT/.venv}"
ROUNDS="${ROUNDS:-5}"
CXX="${CXX:-g++}"

# --- 1. venv -------------------------------------------------------------------
if [[ ! -x "$VENV/bin/python" ]]; then
    python3 -m venv "$VENV"
fi
VPY="$VENV/bin/python"
if ! "$VPY" -c 'import pinocchio, example_robot_data' 2>/dev/null; then
    "$VPY" -m pip install --quiet --disable-pip-version-check pin==4.1.0 example-robot-data==6.0.0
fi
PREFIX="$("$VPY" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')/cmeel.prefix"
if [[ ! -d "$PREFIX/include/eigen3" || ! -d "$PREFIX/include/urdfdom_headers" ]]; then
    "$VPY" -m pip install --quiet --disable-pip-version-check cmeel-eigen==3.4.1 cmeel-urdfdom-headers==3.0.0
fi

if [[ $# -gt 0 ]]; then
    URDFS=("$@")
else
    ROBOTS="$PREFIX/share/example-robot-data/robots"
    URDFS=(
        "$ROOT/crates/rmp-core/models/humanoid.urdf"
        "$ROBOTS/talos_data/robots/talos_reduced.urdf"
        "$ROBOTS/simple_humanoid_description/urdf/simple_humanoid.urdf"
    )
fi

# --- 2. our side -----------------------------------------------------------------
echo "== cargo build --profile dist -p rmp-benches --bin rmp_compare" >&2
cargo build --profile dist --quiet -p rmp-benches --bin rmp_compare
RMP="$ROOT/target/dist/rmp_compare"

# --- 3. Pinocchio's side ------------------------------------------------------------
# Rebuilt only when the source or the flags change. The definitions are those
# of the pinocchio CMake target (pinocchioTargets.cmake), which the wheel ships.
FLAGS=(-std=c++17 -O3 -DNDEBUG
    -DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30 -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS -DBOOST_FUSION_INVOKE_MAX_ARITY=12
    -DPINOCCHIO_WITH_URDFDOM -DPINOCCHIO_URDFDOM_HEADERS_MAJOR_VERSION=3
    -DPINOCCHIO_URDFDOM_HEADERS_MINOR_VERSION=0 -DPINOCCHIO_URDFDOM_HEADERS_PATCH_VERSION=0
    -I"$PREFIX/include" -I"$PREFIX/include/eigen3" -I"$PREFIX/include/urdfdom_headers" -I"$PREFIX/include/urdfdom"
    ${CXXFLAGS_EXTRA:-})
LIBS=(-L"$PREFIX/lib" -Wl,-rpath,"$PREFIX/lib" -lpinocchio_parsers -lpinocchio_default -lurdfdom_model)
build_harness() { # <output> <extra flags...>
    local out="$1"; shift
    local stamp
    stamp="$( (cat "$ROOT/benches/compare/harness.cpp"; echo "$CXX ${FLAGS[*]} $* ${LIBS[*]}") | sha256sum | cut -d' ' -f1)"
    if [[ ! -x "$out" || ! -f "$out.stamp" || "$(cat "$out.stamp")" != "$stamp" ]]; then
        echo "== $CXX -O3 -DNDEBUG $* harness.cpp -> $(basename "$out")" >&2
        "$CXX" "${FLAGS[@]}" "$@" "$ROOT/benches/compare/harness.cpp" -o "$out" "${LIBS[@]}"
        echo "$stamp" >"$out.stamp"
    fi
}
build_harness "$OUT/pin_harness_hdr"
build_harness "$OUT/pin_harness_lib" -DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION

# --- 4. run ---------------------------------------------------------------------------
RAW="$OUT/raw.txt"
: >"$RAW"
{
    echo "MACHINE $(lscpu | sed -n 's/^Model name: *//p' | head -n1), $(nproc) CPUs"
    echo "LOAD $(cut -d' ' -f1-3 /proc/loadavg)"
    echo "TOOLS $(rustc -V) | $("$CXX" --version | head -n1) | pin $("$VPY" -c 'import pinocchio; print(pinocchio.__version__)')"
} >>"$RAW"
for urdf in "${URDFS[@]}"; do
    id="$(basename "$urdf" .urdf)"
    csv="$OUT/$id.csv"
    "$RMP" configs "$urdf" "$csv"
    for round in $(seq 1 "$ROUNDS"); do
        echo "== $id: round $round/$ROUNDS" >&2
        "$RMP" time "$urdf" "$csv" | sed "s/^/ROUND $round /" >>"$RAW"
        "$OUT/pin_harness_hdr" "$urdf" "$csv" "$id" _hdr | sed "s/^/ROUND $round /" >>"$RAW"
        "$OUT/pin_harness_lib" "$urdf" "$csv" "$id" _lib | sed "s/^/ROUND $round /" >>"$RAW"
    done
done
echo "LOAD_END $(cut -d' ' -f1-3 /proc/loadavg)" >>"$RAW"

# --- 5. report ---------------------------------------------------------------------------
"$VPY" "$ROOT/benches/compare/compare.py" "$RAW" | tee "$OUT/results.md"
