#!/usr/bin/env bash
# Builds the libFuzzer targets (fuzz/) in build-fuzz with clang-14 and runs each for SECONDS
# (default 30) on the seed corpus in tests/fuzz_corpus/. Prints executions per target and
# whether anything was found; every crash, leak, timeout or out-of-memory input is copied to
# tests/fuzz_corpus/regressions/TARGET-HASH, to be replayed by this script and turned into a
# case in tests/test_hostile.cpp. Exit status 1 when something was found.
#
#   scripts/fuzz.sh [SECONDS]        needs: apt-get install clang-14 libclang-rt-14-dev
set -euo pipefail
seconds="${1:-30}"
root="$(cd "$(dirname "$0")/.." && pwd)"
build="$root/build-fuzz"
corpus="$root/tests/fuzz_corpus"

if ! command -v clang++-14 >/dev/null; then
    echo "fuzz.sh: clang++-14 not found; install it with" >&2
    echo "  apt-get install -y --no-install-recommends clang-14 libclang-rt-14-dev" >&2
    exit 2
fi
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++-14 \
      -DVKADF_FUZZ=ON -DVKADF_BUILD_TESTS=OFF >/dev/null
ninja -C "$build" fuzz_adf fuzz_gltf >/dev/null

found=0
mkdir -p "$corpus/regressions"
for target in adf gltf; do
    exe="$build/fuzz/fuzz_$target"
    # Replay the saved regressions first: each must now pass.
    shopt -s nullglob
    regressions=("$corpus/regressions/$target"-*)
    shopt -u nullglob
    known_failure=0
    if ((${#regressions[@]})); then
        if "$exe" -runs=1 "${regressions[@]}" >"$build/replay_$target.log" 2>&1; then
            echo "fuzz_$target: ${#regressions[@]} saved regression input(s) pass"
        else
            echo "fuzz_$target: a saved regression input still fails (see $build/replay_$target.log)"
            found=1 known_failure=1
        fi
    fi
    # Generated inputs go to a working corpus in the build folder, not into the repository.
    work="$build/corpus/$target" artifacts="$build/artifacts/$target"
    # Only this run's findings count: an earlier run's artifacts were reported (and saved) then.
    rm -rf "$artifacts"
    mkdir -p "$work" "$artifacts"
    log="$build/fuzz_$target.log"
    set +e
    # Fork mode with -ignore_crashes: a known bug does not end the run, so the whole time is
    # spent exploring and every distinct crash input is kept.
    "$exe" -fork=1 -ignore_crashes=1 -ignore_ooms=1 -ignore_timeouts=1 -max_total_time="$seconds" \
           -timeout=10 -rss_limit_mb=2048 -artifact_prefix="$artifacts/" "$work" "$corpus/$target" >"$log" 2>&1
    rc=$?
    set -e
    # Fork-mode status lines: "#EXECS: cov: N ft: N corp: N exec/s N oom/timeout/crash: a/b/c ..."
    last=$(grep -E '^#[0-9]+: cov:' "$log" | tail -1)
    execs=$(sed -E 's/^#([0-9]+):.*/\1/' <<<"$last")
    cov=$(sed -E 's/.* cov: ([0-9]+).*/\1/' <<<"$last")
    failures=$(sed -E 's#.*oom/timeout/crash: ([0-9/]+).*#\1#' <<<"$last")
    units=$(find "$work" -type f | wc -l)
    shopt -s nullglob
    crashes=("$artifacts"/*)
    shopt -u nullglob
    if ((rc != 0 || ${#crashes[@]})); then
        found=1
        echo "fuzz_$target: FOUND something: $execs executions in ${seconds} s, coverage $cov edges," \
             "oom/timeout/crash $failures, ${#crashes[@]} input(s) in $artifacts (log $log)"
        # A few of them become regressions (they are usually the same bug many times over);
        # while a saved regression still fails, new inputs stay in $artifacts instead, so an
        # unfixed bug does not fill the repository with copies of itself.
        ((known_failure)) && crashes=()
        for f in "${crashes[@]:0:3}"; do
            cp "$f" "$corpus/regressions/$target-$(basename "$f")"
            echo "  saved tests/fuzz_corpus/regressions/$target-$(basename "$f")"
        done
        grep -E 'SUMMARY|property violated' "$log" | sort | uniq -c | sed 's/^/  /' || true
    else
        echo "fuzz_$target: nothing found in ${seconds} s: $execs executions, coverage $cov edges, corpus $units inputs"
    fi
done
exit "$found"
