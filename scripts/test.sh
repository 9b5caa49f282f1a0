#!/usr/bin/env bash
# The whole test suite of rmp, runnable on a fresh machine with only the
# toolchains (cargo, python3):
#   0. style: cargo fmt --check, clippy -D warnings, rustdoc -D warnings
#   1. cargo test --workspace            (Rust unit, integration and doc tests)
#   2. a venv at .venv (created if missing) with the test requirements
#      (maturin, numpy, pytest, Pinocchio `pin`, example-robot-data, mcap)
#   3. the abi3 wheel of crates/rmp-py built with maturin (same target/ as
#      cargo) and installed into the venv
#   4. the .pyi stub checked against the module (mypy's stubtest)
#   5. pytest on crates/rmp-py/tests (Pinocchio cross-checks included)
# Exits non-zero as soon as any step fails.
#
# Environment knobs: PYTHON (interpreter used to create the venv, default
# python3), RMP_VENV (venv path, default .venv), RMP_SKIP_CARGO_TEST=1 (only
# the Python half, for quick iteration on the bindings; it skips the style
# checks too).
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"

PYTHON="${PYTHON:-python3}"
VENV="${RMP_VENV:-$ROOT/.venv}"
REQS="$ROOT/crates/rmp-py/requirements-test.txt"
start=$(date +%s)

step() { printf '\n=== %s (t=%ss) ===\n' "$*" "$(( $(date +%s) - start ))"; }

# --- 0. style ----------------------------------------------------------------
if [[ "${RMP_SKIP_CARGO_TEST:-0}" != 1 ]]; then
    step "style: cargo fmt --check, clippy, rustdoc"
    cargo fmt --all --check
    cargo clippy --workspace --all-targets --quiet -- -D warnings
    RUSTDOCFLAGS="-D warnings" cargo doc --no-deps --workspace --quiet
    echo "style: clean"
fi

# --- 1. Rust -----------------------------------------------------------------
if [[ "${RMP_SKIP_CARGO_TEST:-0}" != 1 ]]; then
    step "cargo test --workspace"
    log="$(mktemp)"
    trap 'rm -f "$log"' EXIT
    # Full output goes to the log; the summary lines are printed below. On
    # failure the whole log is shown.
    if ! cargo test --workspace --no-fail-fast --color never >"$log" 2>&1; then
        cat "$log"
        echo "cargo test --workspace FAILED" >&2
        exit 1
    fi
    grep -E '^(     Running|   Doc-tests|test result:)' "$log" || true
    awk '/^test result:/ { for (i = 1; i <= NF; i++) { if ($(i+1) ~ /^passed/) p += $i; if ($(i+1) ~ /^failed/) f += $i; if ($(i+1) ~ /^ignored/) s += $i } }
         END { printf "cargo: %d passed, %d failed, %d ignored\n", p, f, s }' "$log"
fi

# --- 2. venv -----------------------------------------------------------------
step "python venv at $VENV"
if [[ ! -x "$VENV/bin/python" ]]; then
    "$PYTHON" -m venv "$VENV"
fi
VPY="$VENV/bin/python"
# Install only when the requirements changed since the last successful install.
stamp="$VENV/.rmp-requirements.sha256"
want="$(sha256sum "$REQS" | cut -d' ' -f1)"
if [[ ! -f "$stamp" || "$(cat "$stamp")" != "$want" ]]; then
    "$VPY" -m pip install --quiet --disable-pip-version-check --upgrade pip
    "$VPY" -m pip install --quiet --disable-pip-version-check -r "$REQS"
    echo "$want" >"$stamp"
fi
"$VPY" -m pip --disable-pip-version-check list 2>/dev/null \
    | grep -iE '^(maturin|numpy|pytest|pin|example-robot-data|mcap|mcap-ros2-support) ' || true

# --- 3. wheel ----------------------------------------------------------------
step "maturin build --release (abi3 wheel)"
wheels="$ROOT/target/wheels"
rm -f "$wheels"/reaction_mass_pendulum-*.whl
"$VENV/bin/maturin" build --release --quiet -m crates/rmp-py/Cargo.toml \
    --interpreter "$VPY" --out "$wheels"
wheel="$(ls -t "$wheels"/reaction_mass_pendulum-*.whl | head -n1)"
echo "built $(basename "$wheel")"
"$VPY" -m pip install --quiet --disable-pip-version-check --no-deps --force-reinstall "$wheel"

# --- 4. stub ------------------------------------------------------------------
step "stubtest rmp (the .pyi against the module)"
# Run from outside the source tree so that `import rmp` is the installed wheel.
(cd "$ROOT/crates/rmp-py/tests" && "$VPY" -m mypy.stubtest rmp)

# --- 5. pytest -----------------------------------------------------------------
step "pytest crates/rmp-py/tests"
# Run from outside the source tree so that `import rmp` is the installed wheel.
cd "$ROOT/crates/rmp-py"
# pytest's summary line is the last line of the run.
"$VPY" -m pytest -q -p no:cacheprovider tests "$@"
