#!/usr/bin/env bash
# Runs pamip's cargo-fuzz targets (fuzz/fuzz_targets: obj, gltf, measure), each for a bounded
# time, one after another on one core, starting from the seed corpus (fuzz/seeds/<target>) and
# any corpus earlier runs grew (fuzz/corpus/<target>, not in git). Not part of CI.
#
#   scripts/fuzz.sh                 every target, 600 s each
#   scripts/fuzz.sh 60 measure      60 s, only the named targets
#
# Needs cargo-fuzz (`cargo install cargo-fuzz`) and a nightly toolchain; without nightly it uses
# the stable one with RUSTC_BOOTSTRAP=1 (cargo-fuzz passes -Z flags for the sanitizer).
# Builds with debug assertions (integer overflow checks) and AddressSanitizer. A crash, a
# timeout (10 s per input) or an out-of-memory (2 GiB) stops that target, leaves the input in
# fuzz/artifacts/<target>/ and makes the script fail: copy it to fuzz/regressions/<target>/ (the
# test fuzz_seeds_and_regressions in tests/robustness.rs then runs it), fix, and rerun.
# Prints, per target, the executions, executions per second and the corpus size.
# FUZZ_TARGET_DIR=DIR builds in DIR instead of fuzz/target (e.g. to reuse one build cache when
# fuzzing a copy of the tree).
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
SECS="${1:-600}"
shift || true
TARGETS=("$@")
[ ${#TARGETS[@]} -gt 0 ] || TARGETS=(obj gltf measure)

command -v cargo-fuzz >/dev/null 2>&1 || {
    echo "fuzz: cargo-fuzz not found; install it with: cargo install cargo-fuzz" >&2
    exit 2
}
if rustup toolchain list 2>/dev/null | grep -q '^nightly'; then
    CARGO=(cargo +nightly)
else
    echo "fuzz: no nightly toolchain; using stable with RUSTC_BOOTSTRAP=1" >&2
    export RUSTC_BOOTSTRAP=1
    CARGO=(cargo)
fi

cd "$ROOT/fuzz"
DIR_ARGS=()
[ -z "${FUZZ_TARGET_DIR:-}" ] || DIR_ARGS=(--target-dir "$FUZZ_TARGET_DIR")
for t in "${TARGETS[@]}"; do
    "${CARGO[@]}" fuzz build --debug-assertions "${DIR_ARGS[@]}" "$t" 2>&1 | tail -n 3
done
status=0
summary=()
for t in "${TARGETS[@]}"; do
    mkdir -p "corpus/$t" "artifacts/$t"
    cp -n seeds/"$t"/* "corpus/$t/" 2>/dev/null || true
    log="$(mktemp "${TMPDIR:-/tmp}/pamip-fuzz-$t.XXXXXX")"
    echo "==> $t for ${SECS}s (log: $log)"
    set +e
    nice "${CARGO[@]}" fuzz run --debug-assertions "${DIR_ARGS[@]}" "$t" "corpus/$t" -- \
        -max_total_time="$SECS" -timeout=10 -rss_limit_mb=2048 -max_len=65536 \
        -print_final_stats=1 -artifact_prefix="artifacts/$t/" >"$log" 2>&1
    rc=$?
    set -e
    execs="$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo '?')"
    rate="$(grep -o 'stat::average_exec_per_sec: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo '?')"
    units="$(ls "corpus/$t" | wc -l)"
    if [ "$rc" -ne 0 ]; then
        status=1
        echo "fuzz: $t found a problem (exit $rc); see $log and fuzz/artifacts/$t/" >&2
        grep -E 'panicked|ERROR|SUMMARY|Test unit written' "$log" | head -n 8 >&2 || true
        summary+=("$t: FAILED after $execs executions ($rate/s); see $log")
    else
        summary+=("$t: ${SECS}s, $execs executions, $rate executions/s, corpus $units inputs, no findings")
    fi
done
printf '\n'
printf '%s\n' "${summary[@]}"
exit "$status"
