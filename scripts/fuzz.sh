#!/usr/bin/env bash
# Runs each cargo-fuzz target of fuzz/ for a bounded time. Not part of the
# normal test suite (scripts/test.sh, .ci/run): run it by hand, e.g. before a
# release or after touching a parser.
#
#   scripts/fuzz.sh [SECONDS] [TARGET...]     # default: 60 s for every target
#   FUZZ_PLATEAU=1800 scripts/fuzz.sh 14400 mjcf   # until a plateau, at most 4 h
#   FUZZ_NICE=19 ...                             # the niceness (default 10)
#
# Do not SIGSTOP a running fuzzer: its per-input timeout is wall-clock time,
# and the input in flight when it resumes is reported as a hang. Niceness
# orders processes within one session's autogroup only: run detached
# (setsid), also nice the group (echo 19 > /proc/$PID/autogroup).
#
# With FUZZ_PLATEAU=N a target stops as soon as its fuzzer has spent N CPU
# seconds without a new input (libFuzzer's NEW lines: new coverage edges or
# features), or after SECONDS, whichever comes first; the CPU time is the
# fuzzing process's own (/proc), so other work on the machine does not count.
#
# Needs the nightly toolchain and cargo-fuzz (installed from crates.io when
# missing). Builds into fuzz/target (not the main target/), with debug
# assertions, overflow checks and AddressSanitizer (cargo-fuzz's defaults).
#
# Each target's corpus is fuzz/corpus/TARGET (not in git), seeded from
# fuzz/seeds/TARGET, the shipped humanoid URDF or demo log, and every input in
# tests/fuzz-regressions/TARGET. A crash, a hang over 10 s, an RSS over 2 GB or
# a single allocation over 512 MB is a failure: the input lands in
# fuzz/artifacts/TARGET/. Keep it as tests/fuzz-regressions/TARGET/NAME and fix
# it; the hostile_inputs tests replay that directory in the normal suite.
#
# Prints one line per target (runs, seconds, CPU seconds, libFuzzer's final
# cov: and ft:, how long before the end the last new coverage came, result)
# and exits 1 if any target failed; each run's log, every line stamped with
# the Unix time, is kept as fuzz/artifacts/TARGET/last-run.log.
#
# The mjcf corpus is also seeded from gymnasium's and dm_control's MJCF files
# when the Python environment has them ($VIRTUAL_ENV, else .venv).
set -uo pipefail

secs="${1:-60}"
shift || true
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root/fuzz"

all_targets=(urdf mjcf mesh osim motion control_config cdr_joint_state cdr_tf_message cdr_pose_stamped cdr_odometry cdr_string reduce reduced db3 bag_metadata)
if [ "$#" -gt 0 ]; then targets=("$@"); else targets=("${all_targets[@]}"); fi

if ! cargo +nightly --version >/dev/null 2>&1; then
    echo "fuzz.sh: the nightly toolchain is needed (rustup toolchain install nightly)" >&2
    exit 2
fi
if ! cargo +nightly fuzz --version >/dev/null 2>&1; then
    echo "fuzz.sh: installing cargo-fuzz" >&2
    cargo install cargo-fuzz --locked || exit 2
fi

nice -n "${FUZZ_NICE:-10}" cargo +nightly fuzz build || exit 2

seed() {
    local t="$1" dir="corpus/$1"
    mkdir -p "$dir"
    [ -d "seeds/$t" ] && cp -n seeds/"$t"/* "$dir"/ 2>/dev/null
    [ -d "$root/tests/fuzz-regressions/$t" ] && find "$root/tests/fuzz-regressions/$t" -maxdepth 1 -type f ! -name '*.md' -exec cp -n {} "$dir"/ \;
    case "$t" in
        urdf)
            cp -n "$root/crates/rmp-core/models/humanoid.urdf" "$dir"/ 2>/dev/null
            for f in "$root"/crates/rmp-py/tests/data/*.urdf; do [ -f "$f" ] && cp -n "$f" "$dir"/; done ;;
        mjcf)
            # rmp's MJCF test models; gymnasium's and dm_control's, when the venv has them
            for f in "$root"/crates/rmp-core/tests/data/*.xml \
                "${VIRTUAL_ENV:-$root/.venv}"/lib/python3*/site-packages/gymnasium/envs/mujoco/assets/*.xml \
                "${VIRTUAL_ENV:-$root/.venv}"/lib/python3*/site-packages/dm_control/suite/*.xml; do
                [ -f "$f" ] && cp -n "$f" "$dir"/
            done ;;
        reduce)
            [ -f "$root/crates/rmp-cli/data/demo.mcap" ] && cp -n "$root/crates/rmp-cli/data/demo.mcap" "$dir"/ ;;
    esac
    true
}

# Stops the fuzzer of target $1 (log $2) once it has spent $3 CPU seconds
# since its last NEW line; notes the stop in $2.plateau.
watch_plateau() {
    local t="$1" log="$2" plateau="$3" pid="" news=-1 n cpu last=0 tck
    tck="$(getconf CLK_TCK)"
    while sleep 5; do
        if [ -z "$pid" ]; then
            pid="$(pgrep -n -f "/release/$t( |$)")" || pid=""
            continue
        fi
        [ -r "/proc/$pid/stat" ] || return 0
        cpu="$(awk -v tck="$tck" '{print int(($14 + $15) / tck)}' "/proc/$pid/stat")" || return 0
        n="$(grep -cE '[[:space:]]NEW[[:space:]]' "$log")"
        if [ "$n" != "$news" ]; then news="$n"; last="$cpu"; fi
        if [ $((cpu - last)) -ge "$plateau" ]; then
            echo "plateau: no new coverage in $((cpu - last)) CPU s (stopped at $cpu CPU s)" >"$log.plateau"
            kill -USR1 "$pid"  # libFuzzer: a graceful exit, final stats, status 0
            return 0
        fi
    done
}

failed=0
summary=()
# Prefixes each line with the Unix time, so that the log tells when coverage last grew.
stamp() {
    local line
    while IFS= read -r line; do printf '%(%s)T %s\n' -1 "$line"; done
}

for t in "${targets[@]}"; do
    seed "$t"
    mkdir -p "artifacts/$t"
    log="artifacts/$t/last-run.log"
    cpu="$(mktemp)"
    start="$(date +%s)"
    rm -f "$log.plateau"
    watcher=""
    if [ -n "${FUZZ_PLATEAU:-}" ]; then
        watch_plateau "$t" "$log" "$FUZZ_PLATEAU" &
        watcher=$!
    fi
    { TIMEFORMAT='%U %S'; time {
        nice -n "${FUZZ_NICE:-10}" cargo +nightly fuzz run "$t" "corpus/$t" -- \
            -max_total_time="$secs" -timeout=10 -rss_limit_mb=2048 -malloc_limit_mb=512 \
            -print_final_stats=1 2>&1 | stamp >"$log"
        echo "${PIPESTATUS[0]}" >"$cpu.rc"
    }; } 2>"$cpu"
    rc="$(cat "$cpu.rc")"
    [ -n "$watcher" ] && kill "$watcher" 2>/dev/null
    plateau=""
    if [ -n "${FUZZ_PLATEAU:-}" ]; then
        plateau="; $(cat "$log.plateau" 2>/dev/null || echo "no plateau of $FUZZ_PLATEAU CPU s within $secs s")"
    fi
    end="$(date +%s)"
    cpu_s="$(awk '{printf "%.0f", $1 + $2}' "$cpu")"
    rm -f "$cpu" "$cpu.rc"
    runs="$(grep -oE 'Done [0-9]+ runs' "$log" | grep -oE '[0-9]+' | tail -1)"
    [ -z "$runs" ] && runs="$(grep -oE 'stat::number_of_executed_units: *[0-9]+' "$log" | grep -oE '[0-9]+$' | tail -1)"
    cov="$(grep -oE 'cov: [0-9]+ ft: [0-9]+' "$log" | tail -1)"
    last_new="$(grep -E '[[:space:]]NEW[[:space:]]' "$log" | tail -1 | cut -d' ' -f1)"
    since="${last_new:+last new coverage $((end - last_new)) s before the end}"
    if [ "$rc" -eq 0 ]; then
        result="ok"
    else
        result="FAILED (exit $rc): $(grep -E '(==[0-9]+==ERROR|SUMMARY|thread .* panicked)' "$log" | head -2 | cut -d' ' -f2- | tr '\n' ' ')"
        result="$result; input: $(grep -oE 'artifacts/[^ ]+' "$log" | grep -v last-run | tail -1)"
        failed=1
    fi
    line="$t: ${runs:-?} runs in $((end - start)) s ($cpu_s s CPU), ${cov:-cov: ?}, ${since:-no new coverage}$plateau, corpus $(ls "corpus/$t" | wc -l) inputs: $result"
    echo "$line"
    summary+=("$line")
done

echo "---- fuzz summary (${secs} s per target)"
printf '%s\n' "${summary[@]}"
exit "$failed"
