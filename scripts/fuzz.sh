#!/usr/bin/env bash
# Builds the libFuzzer targets (fuzz/) in build-fuzz with clang-14 and runs each on the seed
# corpus in tests/fuzz_corpus/, after replaying the saved regressions. Exit status 1 when
# something was found (a crash, leak, timeout or out-of-memory input), 2 when clang is missing.
#
#   scripts/fuzz.sh [SECONDS]        exploratory (default): each target runs SECONDS (default 30)
#                                    in fork mode, random seed; every new crash input is copied to
#                                    tests/fuzz_corpus/regressions/TARGET-HASH, to be replayed by
#                                    this script and turned into a test case. Different every run.
#   scripts/fuzz.sh --ci [SECONDS]   deterministic, for CI; also chosen when CI=true is set in the
#                                    environment (as CI services do), with the same SECONDS argument.
#                                    Replays the regressions and the seed corpus, then runs each
#                                    target in one process on one CPU with -seed=1 from a fresh
#                                    working corpus, for a fixed number of executions: SECONDS times
#                                    the target's nominal rate below (about SECONDS of wall time on
#                                    a 2-core machine), never a time limit. The same commit gives the
#                                    same executions, coverage and findings every time, so a red CI
#                                    fuzz stage is a real, reproducible bug: `scripts/fuzz.sh --ci`
#                                    finds the same input locally. Nothing is written to tests/; a
#                                    crash input stays in build-fuzz/artifacts/TARGET and is printed
#                                    in base64 (the CI log keeps it even when artifacts are lost).
#
# needs: apt-get install clang-14 libclang-rt-14-dev (and taskset, from util-linux, for --ci)
set -euo pipefail
ci=0
if [[ "${1:-}" == --ci ]]; then
    ci=1
    shift
elif [[ "${CI:-}" == true ]]; then
    ci=1
fi
seconds="${1:-30}"
if ! [[ "$seconds" =~ ^[0-9]+$ ]] || ((seconds == 0)); then
    echo "usage: scripts/fuzz.sh [--ci] [SECONDS]" >&2
    exit 2
fi
root="$(cd "$(dirname "$0")/.." && pwd)"
build="$root/build-fuzz"
corpus="$root/tests/fuzz_corpus"

# --ci: executions per second of each target, single process, measured on the 2-core dev machine
# (runs = SECONDS * rate, so SECONDS=30 takes about 30 s per target there).
declare -A ci_rate=([adf]=15000 [gltf]=23000 [scene]=30000)

if ! command -v clang++-14 >/dev/null; then
    echo "fuzz.sh: clang++-14 not found; install it with" >&2
    echo "  apt-get install -y --no-install-recommends clang-14 libclang-rt-14-dev" >&2
    exit 2
fi
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++-14 \
      -DVKADF_FUZZ=ON -DVKADF_BUILD_TESTS=OFF >/dev/null
ninja -C "$build" fuzz_adf fuzz_gltf fuzz_scene >/dev/null

found=0
mkdir -p "$corpus/regressions"

# Exploratory mode for one target.
explore() {
    local target="$1" exe="$build/fuzz/fuzz_$1"
    # Replay the saved regressions first: each must now pass.
    shopt -s nullglob
    local regressions=("$corpus/regressions/$target"-*)
    shopt -u nullglob
    local known_failure=0
    if ((${#regressions[@]})); then
        if "$exe" -runs=1 "${regressions[@]}" >"$build/replay_$target.log" 2>&1; then
            echo "fuzz_$target: ${#regressions[@]} saved regression input(s) pass"
        else
            echo "fuzz_$target: a saved regression input still fails (see $build/replay_$target.log)"
            found=1 known_failure=1
        fi
    fi
    # Generated inputs go to a working corpus in the build folder, not into the repository.
    local work="$build/corpus/$target" artifacts="$build/artifacts/$target"
    # Only this run's findings count: an earlier run's artifacts were reported (and saved) then.
    rm -rf "$artifacts"
    mkdir -p "$work" "$artifacts"
    local log="$build/fuzz_$target.log"
    set +e
    # Fork mode with -ignore_crashes: a known bug does not end the run, so the whole time is
    # spent exploring and every distinct crash input is kept.
    "$exe" -fork=1 -ignore_crashes=1 -ignore_ooms=1 -ignore_timeouts=1 -max_total_time="$seconds" \
           -timeout=10 -rss_limit_mb=2048 -artifact_prefix="$artifacts/" "$work" "$corpus/$target" >"$log" 2>&1
    local rc=$?
    set -e
    # Fork-mode status lines: "#EXECS: cov: N ft: N corp: N exec/s N oom/timeout/crash: a/b/c ..."
    local last execs cov failures units
    last=$(grep -E '^#[0-9]+: cov:' "$log" | tail -1)
    execs=$(sed -E 's/^#([0-9]+):.*/\1/' <<<"$last")
    cov=$(sed -E 's/.* cov: ([0-9]+).*/\1/' <<<"$last")
    failures=$(sed -E 's#.*oom/timeout/crash: ([0-9/]+).*#\1#' <<<"$last")
    units=$(find "$work" -type f | wc -l)
    shopt -s nullglob
    local crashes=("$artifacts"/*)
    shopt -u nullglob
    if ((rc != 0 || ${#crashes[@]})); then
        found=1
        echo "fuzz_$target: FOUND something: $execs executions in ${seconds} s, coverage $cov edges," \
             "oom/timeout/crash $failures, ${#crashes[@]} input(s) in $artifacts (log $log)"
        # A few of them become regressions (they are usually the same bug many times over);
        # while a saved regression still fails, new inputs stay in $artifacts instead, so an
        # unfixed bug does not fill the repository with copies of itself.
        ((known_failure)) && crashes=()
        local f
        for f in "${crashes[@]:0:3}"; do
            cp "$f" "$corpus/regressions/$target-$(basename "$f")"
            echo "  saved tests/fuzz_corpus/regressions/$target-$(basename "$f")"
        done
        grep -E 'SUMMARY|property violated' "$log" | sort | uniq -c | sed 's/^/  /' || true
    else
        echo "fuzz_$target: nothing found in ${seconds} s: $execs executions, coverage $cov edges, corpus $units inputs"
    fi
}

# Deterministic (CI) mode for one target. What would make two runs differ, and is pinned here:
#  - the seed (-seed=1) and the amount of work (-runs, not a time limit);
#  - the starting corpus: a fresh, empty working corpus, the seeds passed by name in sorted order
#    (-seed_inputs) rather than in the file system's directory order;
#  - threads: Embree builds its BVH with TBB threads, and the BVH (so the number of callbacks
#    into the instrumented distance code, so the coverage counters) depends on their timing.
#    On one CPU (taskset) TBB runs no worker threads, and neither does vkadf's own pool
#    (hardware_threads() counts the CPUs the process may use): its loops' instrumented edges
#    would otherwise count differently with each interleaving of the two threads;
#  - Embree's ISA: its BVH differs between SSE, AVX2 and AVX-512, so the fuzz build pins it to
#    SSE4.2 whatever the CPU (fuzz/CMakeLists.txt);
#  - addresses: -use_cmp=0, because compared pointers (different with every ASLR layout) would
#    otherwise end up in the mutation dictionary. (fuzz/CMakeLists.txt also leaves out the
#    stack-depth coverage, which depends on the stack's address.)
ci_run() {
    local target="$1" exe="$build/fuzz/fuzz_$1"
    local runs=$((seconds * ci_rate[$1]))
    local log="$build/fuzz_$target.log" replay_log="$build/replay_$target.log"
    shopt -s nullglob
    local regressions=("$corpus/regressions/$target"-*) seeds=("$corpus/$target"/*)
    shopt -u nullglob
    # 1. Every saved regression and every seed input, once each: all must pass.
    if ((${#regressions[@]} + ${#seeds[@]} == 0)); then
        echo "fuzz_$target: no saved regressions and no seed inputs in $corpus"
    elif "$exe" -runs=1 "${regressions[@]}" "${seeds[@]}" >"$replay_log" 2>&1; then
        echo "fuzz_$target: ${#regressions[@]} saved regression(s) and ${#seeds[@]} seed input(s) pass"
    else
        found=1
        local failing
        failing=$(grep -E '^Running: ' "$replay_log" | tail -1 | sed 's/^Running: //')
        echo "fuzz_$target: FOUND: a saved input fails: $failing (log $replay_log)"
        echo "  reproduce: $exe $failing"
        grep -E 'SUMMARY|property violated' "$replay_log" | sed 's/^/  /' || true
    fi
    # 2. The fixed fuzzing run.
    local work="$build/corpus-ci/$target" artifacts="$build/artifacts/$target"
    rm -rf "$work" "$artifacts"
    mkdir -p "$work" "$artifacts"
    local seed_list
    seed_list=$(printf '%s\n' "${seeds[@]}" | LC_ALL=C sort | paste -sd, -)
    local pin=()
    if command -v taskset >/dev/null; then
        local cpu
        cpu=$(taskset -pc $$ | sed -E 's/.*: *([0-9]+).*/\1/')  # the first CPU this job may use
        pin=(taskset -c "$cpu")
    else
        echo "fuzz_$target: warning: taskset not found; Embree's threads can make this run differ from others"
    fi
    local start end rc
    start=$(date +%s%N)
    set +e
    "${pin[@]}" "$exe" -seed=1 -runs="$runs" -use_cmp=0 -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
        -artifact_prefix="$artifacts/" -seed_inputs="$seed_list" "$work" >"$log" 2>&1
    rc=$?
    set -e
    end=$(date +%s%N)
    local wall execs last cov ft units
    wall=$(awk -v a="$start" -v b="$end" 'BEGIN { printf "%.1f", (b - a) / 1e9 }')
    execs=$(sed -nE 's/^stat::number_of_executed_units: *([0-9]+).*/\1/p' "$log")
    last=$(grep -E '^#[0-9]+[[:space:]]+(DONE|NEW|REDUCE|INITED|pulse)' "$log" | tail -1 || true)
    cov=$(sed -nE 's/.* cov: ([0-9]+).*/\1/p' <<<"$last")
    ft=$(sed -nE 's/.* ft: ([0-9]+).*/\1/p' <<<"$last")
    units=$(find "$work" -type f | wc -l)
    shopt -s nullglob
    local crashes=("$artifacts"/*)
    shopt -u nullglob
    if ((rc != 0 || ${#crashes[@]})); then
        found=1
        echo "fuzz_$target: FOUND something after ${execs:-?} of $runs executions (seed 1, ${wall} s; log $log)"
        grep -E 'SUMMARY|property violated|Assertion' "$log" | sed 's/^/  /' || true
        local f
        for f in "${crashes[@]}"; do
            echo "  input: $f"
            echo "  reproduce: $exe $f"
            echo "  save it as a regression: cp $f tests/fuzz_corpus/regressions/$target-WHAT-IT-IS"
            if (($(stat -c %s "$f") <= 16384)); then
                echo "  the input in base64 (decode with: base64 -d > $target.input):"
                base64 "$f" | sed 's/^/    /'
            fi
        done
    else
        echo "fuzz_$target: nothing found in $runs executions (seed 1, ${wall} s): coverage $cov edges," \
             "$ft features, corpus $units inputs"
    fi
}

if ((ci)); then
    echo "fuzz.sh: deterministic mode: seed 1, ${seconds} s worth of executions per target at nominal rates"
fi
for target in adf gltf scene; do
    if ((ci)); then ci_run "$target"; else explore "$target"; fi
done
exit "$found"
