#!/usr/bin/env bash
# GPU readiness check (issue 19): on a machine with a GPU and only what scripts/install-deps.sh
# installs, in at most 5 minutes: a Release build, the GPU tests under the validation layer
# (synchronization validation on: tests/support.cpp), then `vkadf bench` of every scheme on both
# corner paths (the hash and the 3D image) at 512x512, 1920x1080 and 3840x2160, and of a
# generated scene of the sample's instances. Writes one JSON and a markdown table, both naming the
# device.
#   bash scripts/gpu-check.sh [--short] [--out DIR]      (default DIR: build/gpu-check)
# --short: lavapipe, one small size, few frames, the GPU tests' quick subset: under ~2 minutes,
# what CI runs (ctest -L gpu-check). VK_DRIVER_FILES picks the device otherwise (default: the
# system's; vkadf prefers a discrete GPU). Exits non-zero if a stage fails.
set -euo pipefail
cd "$(dirname "$0")/.."

short=0 out=build/gpu-check build=build prebuilt=0
while (($#)); do
    case $1 in
        --short) short=1 ;;
        --out) out=$2; shift ;;
        --build) build=$2; prebuilt=1; shift ;;  # an up-to-date build folder (ctest passes its own)
        *) echo "gpu-check.sh: unknown argument $1" >&2; exit 2 ;;
    esac
    shift
done
mkdir -p "$out"
lvp=/usr/share/vulkan/icd.d/lvp_icd.x86_64.json
if ((short)) && [ -f "$lvp" ]; then export VK_DRIVER_FILES="$lvp"; fi

if ((short)); then
    sizes=(128x128) frames=3 warmup=1 level=6 scene_instances=10 scene_level=5
    tests="TraceApi.AxisAligned*:TraceApi.DeviceLimits*:TraceApi.OnlyTheColourTargetIsRequired:Gpu.HalvesDecode*:Scene.EachAdfOfAGpuAdfRendersAsItRendersAlone"
else
    sizes=(512x512 1920x1080 3840x2160) frames=20 warmup=3 level=8 scene_instances=100 scene_level=7
    tests="*"
fi
schemes=trilinear,pseudo-tricubic,tricubic,trilinear-normals

t0=$SECONDS
step() { echo "==== gpu-check: $* ($((SECONDS - t0)) s) ===="; }

# The build (not under ctest, which passes its own finished build with --build).
gpu_tests=(test_gpu test_trace_api test_scene)
if ((!prebuilt)); then
    step "configure and build $build (Release): vkadf vkadf-scene-gen ${gpu_tests[*]}"
    cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
    cmake --build "$build" --target vkadf_cli vkadf_scene_gen "${gpu_tests[@]}" -j"$(nproc)" >/dev/null
fi

step "GPU tests under validation ($tests)"
for t in "${gpu_tests[@]}"; do
    "$build/tests/$t" --gtest_filter="$tests" --gtest_brief=1 >"$out/$t.log" 2>&1 ||
        { tail -40 "$out/$t.log"; echo "gpu-check: $t FAILED (log: $out/$t.log)" >&2; exit 1; }
    grep -E '^\[  PASSED  \]|tests? ran' "$out/$t.log" | tail -1 | sed "s/^/  $t: /"
done

# The ADFs once per scheme (the bench builds them otherwise, per size).
for mode in ${schemes//,/ }; do
    adf="$out/bunny-$mode-l$level.adf"
    [ -f "$adf" ] || "$build/vkadf" build samples/bunny.glb -o "$adf" --mode "$mode" --max-level "$level" >/dev/null
done
adfs=("$out"/bunny-*-l$level.adf)
for size in "${sizes[@]}"; do
    step "bench $size"
    "$build/vkadf" bench "${adfs[@]}" --corners hash,image --size "$size" --frames "$frames" --warmup "$warmup" \
        --validation --json "$out/bench-$size.json" | sed 's/^/  /'
done
# A scene: instances of the sample over a footprint (vkadf-scene-gen), one ADF, one trace.
scene="$out/scene$scene_instances"
[ -f "$scene.adf" ] || {
    "$build/vkadf-scene-gen" samples/bunny.glb -o "$scene.glb" --instances "$scene_instances" --seed 1 >/dev/null
    "$build/vkadf" build "$scene.glb" --scene --max-level "$scene_level" -o "$scene.adf" >/dev/null
}
step "scene bench ($scene_instances instances, ${sizes[0]})"
"$build/vkadf" bench "$scene.adf" --corners hash,image --size "${sizes[0]}" --frames "$frames" --warmup "$warmup" \
    --validation --json "$out/bench-scene.json" | sed 's/^/  /'

# One JSON and one markdown table of every size.
python3 - "$out" "${sizes[@]}" <<'PY'
import json, os, sys
out, sizes = sys.argv[1], sys.argv[2:]
runs = {s: json.load(open(os.path.join(out, f"bench-{s}.json"))) for s in sizes}
scene = json.load(open(os.path.join(out, "bench-scene.json")))
device = next(iter(runs.values()))["device"]
json.dump({"device": device, "sizes": runs, "scene": scene}, open(os.path.join(out, "gpu-check.json"), "w"), indent=2)
lines = [f"# vkadf GPU check: {device}", "",
         "| size | input | corners | median ms | p95 ms | Mrays/s | steps/ray | cells/ray | hits |",
         "|---|---|---|---:|---:|---:|---:|---:|---:|"]
for s, r in list(runs.items()) + [(sizes[0] + " scene", scene)]:
    for m in r["modes"]:
        lines.append(f"| {s} | {m['mode']} | {m.get('corners', 'hash')} | {m['median_ms']:.2f} | {m['p95_ms']:.2f} "
                     f"| {m['mrays_per_s']:.1f} | {m['mean_steps']:.1f} | {m['mean_cells']:.1f} "
                     f"| {m['hit_fraction']:.3f} |")
open(os.path.join(out, "gpu-check.md"), "w").write("\n".join(lines) + "\n")
print("\n".join(lines))
PY
step "done: $out/gpu-check.json, $out/gpu-check.md"
