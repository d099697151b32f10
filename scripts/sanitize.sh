#!/usr/bin/env bash
# Builds the tests with AddressSanitizer + UndefinedBehaviorSanitizer (-DVKADF_SANITIZE=ON) in
# build-asan and runs the CPU-side test executables, then the GPU ones on lavapipe. Any
# sanitizer report fails the test that triggers it (UBSan is built with -fno-sanitize-recover).
# Prints the time each part took. Exit status: the number of failing executables.
#
#   scripts/sanitize.sh
set -uo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="$root/build-asan"
# Each run is "EXECUTABLE[:GTEST_FILTER]". CPU runs keep LeakSanitizer on. Runs that create a
# Vulkan device turn it off: lavapipe's LLVM JIT leaves allocations behind that LSan reports
# from the unloaded driver ("<unknown module>"), measured in test_gpu and in test_hostile's
# upload test; none of them have a vkadf frame.
cpu_runs=(test_reconstruct test_build test_adf_file test_present test_mesh test_distance "test_hostile:-*Upload*:*Control*")
gpu_runs=("test_hostile:*Upload*:*Control*" test_gpu)

start=$(date +%s)
# -O1 with line tables, as the ASan documentation suggests: half the compile time of -O2 -g (the
# CI's longest build), and reports still name each frame's file and line.
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" \
      -DVKADF_SANITIZE=ON >/dev/null || exit 100
targets=()
for run in "${cpu_runs[@]}" "${gpu_runs[@]}"; do targets+=("${run%%:*}"); done
if ! ninja -C "$build" $(printf '%s\n' "${targets[@]}" | sort -u) >"$build/sanitize_build.log" 2>&1; then
    echo "sanitize.sh: build failed (see $build/sanitize_build.log)"; exit 100
fi
built=$(date +%s)
echo "sanitize.sh: build $((built - start)) s"

# halt_on_error: the first report ends the process, so a report can never pass unnoticed.
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
failed=0
run_one() {  # RUN LEAKS [MORE_ASAN_OPTIONS]
    local exe="${1%%:*}" filter="" log
    [[ "$1" == *:* ]] && filter="${1#*:}"
    log="$build/$exe${filter:+.$(tr -c 'A-Za-z0-9' '_' <<<"$filter")}.log"
    local t0=$(date +%s) status=ok
    ASAN_OPTIONS="halt_on_error=1:detect_leaks=$2${3:+:$3}" "$build/tests/$exe" ${filter:+--gtest_filter="$filter"} \
        >"$log" 2>&1 || { status=FAILED; failed=$((failed + 1)); }
    local reports=$(grep -cE 'ERROR: (Address|Leak)Sanitizer|runtime error:' "$log")
    echo "sanitize.sh: $1 $status in $(($(date +%s) - t0)) s (leak check $2), sanitizer reports: $reports (log $log)"
}
for run in "${cpu_runs[@]}"; do run_one "$run" 1; done
# Debian's validation layer frees with free() what it allocated with operator new(nothrow), both
# inside the layer (libVkLayer_khronos_validation.so, under vkCreateComputePipelines of the
# hostile-upload test): its bug, reported as alloc-dealloc-mismatch; the CPU runs keep the check.
for run in "${gpu_runs[@]}"; do run_one "$run" 0 alloc_dealloc_mismatch=0; done
echo "sanitize.sh: total $(($(date +%s) - start)) s, $failed failing executable(s)"
exit "$failed"
