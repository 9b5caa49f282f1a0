#!/usr/bin/env bash
# The whole test suite of rmp, runnable on a fresh machine with only the
# toolchains (cargo, python3):
#   0. style: cargo fmt --check, clippy -D warnings, rustdoc -D warnings
#   1. cargo test --workspace            (Rust unit, integration and doc tests,
#      among them every Rust block of the README and of the guide)
#   2. a venv at .venv (created if missing, in the background while steps 0
#      and 1 compile) with the test requirements
#      (maturin, numpy, pytest, pytest-xdist, Pinocchio `pin`,
#      example-robot-data, mcap, MuJoCo, ...)
#   3. the abi3 wheel of crates/rmp-py built with maturin in the dev
#      profile, whose settings `cargo test` uses too, so that it reuses every
#      crate step 1 compiled (it compiles only the pyo3 crates and rmp-py),
#      and installed into the venv
#   4. the .pyi stub checked against the module (mypy's stubtest)
#   5. the docs: the user guide (mdbook build docs/book -> target/book; mdbook
#      is installed into ~/.cargo/bin when it is not on PATH) and the Python
#      API reference rendered by pdoc from the installed wheel's docstrings
#      and stubs (-> target/pydoc)
#   6. pytest on crates/rmp-py/tests, on every core (pytest-xdist); the
#      tests that run the rmp-cli binary use the one step 1 built (they
#      include every Python block of the README and of the guide)
# Exits non-zero as soon as any step fails, and prints the time of each step
# at the end.
#
# Environment knobs: PYTHON (interpreter used to create the venv, default
# python3), RMP_VENV (venv path, default .venv), RMP_SKIP_CARGO_TEST=1 (only
# the Python half, for quick iteration on the bindings; it skips the style
# checks too), RMP_PYTEST_WORKERS (pytest-xdist's -n, default auto).
# Arguments are passed on to pytest.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"

PYTHON="${PYTHON:-python3}"
VENV="${RMP_VENV:-$ROOT/.venv}"
REQS="$ROOT/crates/rmp-py/requirements-test.txt"
TARGET="${CARGO_TARGET_DIR:-$ROOT/target}"

start=$(date +%s)
phase_names=()
phase_starts=()
step() {
    phase_names+=("$*")
    phase_starts+=("$(date +%s)")
    printf '\n=== %s (t=%ss) ===\n' "$*" "$(( $(date +%s) - start ))"
}
report_times() {
    local rc=$? now i next
    # a failure before step 2 leaves no pip running behind
    if [[ -n "${venv_pid:-}" ]]; then
        pkill -P "$venv_pid" 2>/dev/null || true
        kill "$venv_pid" 2>/dev/null || true
    fi
    now=$(date +%s)
    printf '\n=== time per step ===\n'
    for i in "${!phase_names[@]}"; do
        next="${phase_starts[$((i + 1))]:-$now}"
        printf '%6ss  %s\n' "$(( next - phase_starts[i] ))" "${phase_names[$i]}"
    done
    printf '%6ss  total\n' "$(( now - start ))"
    return "$rc"
}
trap report_times EXIT

# The venv (step 2) is made in the background from the start: pip mostly
# downloads and unpacks while cargo compiles; step 2 waits for it.
VPY="$VENV/bin/python"
setup_venv() {
    if [[ ! -x "$VPY" ]]; then
        "$PYTHON" -m venv "$VENV"
    fi
    # Install only when the requirements changed since the last successful install.
    local stamp="$VENV/.rmp-requirements.sha256" want
    want="$(sha256sum "$REQS" | cut -d' ' -f1)"
    if [[ ! -f "$stamp" || "$(cat "$stamp")" != "$want" ]]; then
        "$VPY" -m pip install --quiet --disable-pip-version-check --upgrade pip
        "$VPY" -m pip install --quiet --disable-pip-version-check -r "$REQS"
        echo "$want" >"$stamp"
    fi
}
venv_log="$(mktemp)"
setup_venv >"$venv_log" 2>&1 &
venv_pid=$!

# --- 0. style ----------------------------------------------------------------
if [[ "${RMP_SKIP_CARGO_TEST:-0}" != 1 ]]; then
    step "style: cargo fmt --check, clippy, rustdoc"
    cargo fmt --all --check
    cargo clippy --workspace --all-targets --quiet -- -D warnings
    RUSTDOCFLAGS="-D warnings" cargo doc --no-deps --workspace --lib --quiet
    echo "style: clean"
fi

# --- 1. Rust -----------------------------------------------------------------
if [[ "${RMP_SKIP_CARGO_TEST:-0}" != 1 ]]; then
    step "cargo test --workspace"
    log="$(mktemp)"
    # Full output goes to the log; the summary lines are printed below. On
    # failure the whole log is shown.
    if ! cargo test --workspace --no-fail-fast --color never >"$log" 2>&1; then
        cat "$log"
        rm -f "$log"
        echo "cargo test --workspace FAILED" >&2
        exit 1
    fi
    grep -E '^(     Running|   Doc-tests|test result:)' "$log" || true
    read -r cargo_passed cargo_failed cargo_ignored < <(awk '/^test result:/ { for (i = 1; i <= NF; i++) { if ($(i+1) ~ /^passed/) p += $i; if ($(i+1) ~ /^failed/) f += $i; if ($(i+1) ~ /^ignored/) s += $i } }
         END { printf "%d %d %d\n", p, f, s }' "$log")
    echo "cargo: $cargo_passed passed, $cargo_failed failed, $cargo_ignored ignored"
    rm -f "$log"
fi

# --- 2. venv -----------------------------------------------------------------
step "python venv at $VENV"
if ! wait "$venv_pid"; then
    cat "$venv_log"
    echo "python venv at $VENV FAILED" >&2
    exit 1
fi
cat "$venv_log"
rm -f "$venv_log"
"$VPY" -m pip --disable-pip-version-check list 2>/dev/null \
    | grep -iE '^(maturin|numpy|pytest|pytest-xdist|pin|example-robot-data|mcap|mujoco) ' || true

# --- 3. wheel ----------------------------------------------------------------
# The dev profile (opt-level 1, as `cargo test`) shares its compiled crates
# with step 1; a user's `pip install ./crates/rmp-py` builds the optimized
# release instead.
step "maturin build --profile dev (abi3 wheel)"
wheels="$TARGET/wheels"
rm -f "$wheels"/reaction_mass_pendulum-*.whl
"$VENV/bin/maturin" build --profile dev --quiet -m crates/rmp-py/Cargo.toml \
    --interpreter "$VPY" --out "$wheels"
wheel="$(ls -t "$wheels"/reaction_mass_pendulum-*.whl | head -n1)"
echo "built $(basename "$wheel")"
"$VPY" -m pip install --quiet --disable-pip-version-check --no-deps --force-reinstall "$wheel"

# --- 4. stub ------------------------------------------------------------------
step "stubtest rmp (the .pyi against the module)"
# Run from outside the source tree so that `import rmp` is the installed wheel.
(cd "$ROOT/crates/rmp-py/tests" && "$VPY" -m mypy.stubtest rmp)

# --- 5. docs -------------------------------------------------------------------
step "docs: mdbook build docs/book, pdoc rmp"
if ! command -v mdbook >/dev/null 2>&1; then
    export PATH="$HOME/.cargo/bin:$PATH"
    if ! command -v mdbook >/dev/null 2>&1; then
        cargo install mdbook --version 0.5.4 --locked --no-default-features --features search \
            --root "$HOME/.cargo" --quiet
    fi
fi
mdbook build docs/book                                  # -> target/book (docs/book/book.toml)
# From outside the source tree, so that pdoc documents the installed wheel.
(cd "$ROOT/crates/rmp-py/tests" && "$VPY" -m pdoc rmp -o "$ROOT/target/pydoc")
echo "docs: target/book/index.html, target/pydoc/rmp.html"

# --- 6. pytest -----------------------------------------------------------------
step "pytest crates/rmp-py/tests"
# The rmp-cli binary the Python tests run: step 1's (cargo test builds it for
# the CLI's integration tests); without step 1, the tests build it themselves.
if [[ -z "${RMP_CLI:-}" && -x "$TARGET/debug/rmp-cli" && "${RMP_SKIP_CARGO_TEST:-0}" != 1 ]]; then
    export RMP_CLI="$TARGET/debug/rmp-cli"
fi
# Run from outside the source tree so that `import rmp` is the installed wheel.
cd "$ROOT/crates/rmp-py"
pylog="$(mktemp)"
set +e
"$VPY" -m pytest -q -p no:cacheprovider -n "${RMP_PYTEST_WORKERS:-auto}" tests "$@" 2>&1 | tee "$pylog"
py_status=${PIPESTATUS[0]}
set -e
count() { { grep -Eo "[0-9]+ $1" "$pylog" || true; } | tail -n1 | cut -d' ' -f1; }
pytest_passed=$(count passed)
pytest_failed=$(( $(count failed) + $(count 'errors?') + 0 ))
pytest_skipped=$(count skipped)
rm -f "$pylog"
report_times
trap - EXIT
# The suite's closing line: cargo's and pytest's counts together.
printf 'suite: %d passed, %d failed, %d skipped\n' \
    "$(( ${cargo_passed:-0} + ${pytest_passed:-0} ))" \
    "$(( ${cargo_failed:-0} + ${pytest_failed:-0} ))" \
    "$(( ${cargo_ignored:-0} + ${pytest_skipped:-0} ))"
exit "$py_status"
