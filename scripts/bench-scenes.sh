#!/usr/bin/env bash
# Scenes of N instances, Embree against vkadf, as docs/benchmarks.md ("Scenes") reports: for
# each N, vkadf-scene-gen writes a scene of N instances of the shared meshes over one fixed
# footprint, vkadf-embree-peer ray-casts it with a flat and an instanced BVH (primary rays, and
# primary + 1 shadow + 8 AO rays per hit), and, where `vkadf build --scene` exists, vkadf builds
# and benchmarks the same scene (with and without --effects).
#
#   scripts/bench-scenes.sh
#
# Environment: BUILD (build directory with vkadf, vkadf-scene-gen and vkadf-embree-peer,
# default build), OUT (default $BUILD/out/bench-scenes: scenes, JSON, AO images), COUNTS
# (default "10 100 1000 10000"), SIZE (default 512x512), FRAMES (default 10), CAMERA (default
# orbit:30,35,0.9: close enough that even 10 instances cover part of the image), SEED
# (default 1), MESH_DIR (default ../shared/meshes), MESHES (default "bunny teapot fandisk duck
# suzanne knot"), FLAT_MAX_TRIANGLES (scenes with more triangles get no flat BVH: it needs
# ~130 bytes per triangle and about a second per million triangles to build; default 20000000), GPU_INSTANCING=1 (write the
# scenes with EXT_mesh_gpu_instancing), VKADF_SCENE_EXT (the extension of `vkadf build --scene`'s
# output, default adf: scene files are .adf files), VKADF (the vkadf CLI, default $BUILD/vkadf),
# VKADF_FRAMES / VKADF_WARMUP (vkadf bench's --frames / --warmup, default 3 / 1: on lavapipe a
# frame of 10,000 instances takes ~12 s), VKADF_MAX_INSTANCES (larger scenes get no vkadf run,
# default 10000), VKADF_EFFECTS_MAX_INSTANCES (larger scenes are timed without --effects, which
# takes ~8 s a frame at 1,000 instances on lavapipe; default 1000).
# Needs jq. Prints one Markdown table on stdout and writes $OUT/bench-scenes.json; progress on stderr.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${BUILD:-build}
out=${OUT:-$build/out/bench-scenes}
read -r -a counts <<< "${COUNTS:-10 100 1000 10000}"
size=${SIZE:-512x512}
frames=${FRAMES:-10}
camera=${CAMERA:-orbit:30,35,0.9}
seed=${SEED:-1}
mesh_dir=${MESH_DIR:-../shared/meshes}
read -r -a mesh_names <<< "${MESHES:-bunny teapot fandisk duck suzanne knot}"
flat_max=${FLAT_MAX_TRIANGLES:-20000000}
scene_ext=${VKADF_SCENE_EXT:-adf}
vkadf=${VKADF:-$build/vkadf}
vkadf_frames=${VKADF_FRAMES:-3}
vkadf_warmup=${VKADF_WARMUP:-1}
vkadf_max=${VKADF_MAX_INSTANCES:-10000}
vkadf_effects_max=${VKADF_EFFECTS_MAX_INSTANCES:-1000}
gen="$build/vkadf-scene-gen"
peer="$build/vkadf-embree-peer"

die() { echo "bench-scenes: $*" >&2; exit 1; }
# to FILE COMMAND...: COMMAND's stdout into FILE, which appears only if COMMAND succeeds (no
# half-written JSON for a later run to read).
to() {
  local file=$1; shift
  if "$@" > "$file.tmp"; then mv "$file.tmp" "$file"; else rm -f "$file.tmp"; die "failed: $*"; fi
}
command -v jq >/dev/null || die "needs jq (apt-get install jq)"
for tool in "$gen" "$peer"; do
  [ -x "$tool" ] || die "no $tool: build it first (ninja -C $build vkadf_scene_gen vkadf_embree_peer) or set BUILD"
done
meshes=()
for name in "${mesh_names[@]}"; do
  [ -f "$mesh_dir/$name.glb" ] || die "no mesh '$mesh_dir/$name.glb' (set MESH_DIR or MESHES)"
  meshes+=("$mesh_dir/$name.glb")
done
for n in "${counts[@]}"; do
  [[ "$n" =~ ^[1-9][0-9]*$ ]] || die "COUNTS must be positive integers, not '$n'"
done
# vkadf's column only where its build takes scenes (another branch adds --scene).
with_vkadf=0
if [ -x "$vkadf" ] && "$vkadf" build --help 2>/dev/null | grep -q -- --scene; then with_vkadf=1; fi
mkdir -p "$out"
view=(--camera "$camera" --size "$size" --frames "$frames")
gpu_flag=()
[ "${GPU_INSTANCING:-0}" = 1 ] && gpu_flag=(--gpu-instancing)

for n in "${counts[@]}"; do
  scene="$out/scene$n.glb"
  echo "bench-scenes: $n instances" >&2
  "$gen" "${meshes[@]}" -o "$scene" --instances "$n" --seed "$seed" "${gpu_flag[@]}" >&2
  to "$out/scene$n.instanced.json" "$peer" "$scene" --accel instanced "${view[@]}" --seed "$seed" \
    --ao "$out/scene$n.ao.png" --depth "$out/scene$n.embree.depth.exr" --normal "$out/scene$n.embree.normal.exr" --json
  if [ "$(jq .triangles "$out/scene$n.instanced.json")" -le "$flat_max" ]; then
    to "$out/scene$n.flat.json" "$peer" "$scene" --accel flat "${view[@]}" --seed "$seed" --json
  else
    echo "bench-scenes: $n instances: more than $flat_max triangles, no flat BVH" >&2
    rm -f "$out/scene$n.flat.json"
  fi
  # never stale ones from an earlier run
  rm -f "$out/scene$n.vkadf-bench.json" "$out/scene$n.vkadf-build.json" "$out/scene$n.vkadf-compare.json"
  if [ "$with_vkadf" = 1 ] && [ "$n" -gt "$vkadf_max" ]; then
    echo "bench-scenes: $n instances: more than VKADF_MAX_INSTANCES=$vkadf_max, no vkadf run" >&2
  elif [ "$with_vkadf" = 1 ]; then
    to "$out/scene$n.vkadf-build.json" "$vkadf" build "$scene" --scene -o "$out/scene$n.$scene_ext" --quiet --json
    effects=(--effects)
    [ "$n" -gt "$vkadf_effects_max" ] && effects=()
    # vkadf bench writes its --json file whole (or not at all) itself.
    to "$out/scene$n.vkadf-bench.txt" "$vkadf" bench "$out/scene$n.$scene_ext" --camera "$camera" --size "$size" \
      --frames "$vkadf_frames" --warmup "$vkadf_warmup" "${effects[@]}" --json "$out/scene$n.vkadf-bench.json"
    # The image against Embree's (exact ray casting of the same triangles, the same rays).
    to "$out/scene$n.vkadf-render.json" "$vkadf" render "$out/scene$n.$scene_ext" --camera "$camera" --size "$size" \
      --quiet --json -o "$out/scene$n.vkadf.png" --depth "$out/scene$n.vkadf.depth.exr" \
      --normal "$out/scene$n.vkadf.normal.exr"
    to "$out/scene$n.vkadf-compare.json" "$vkadf" compare "$out/scene$n.vkadf.depth.exr" "$out/scene$n.embree.depth.exr" \
      --diag "$(jq .diag "$out/scene$n.instanced.json")" --json \
      --normal-a "$out/scene$n.vkadf.normal.exr" --normal-b "$out/scene$n.embree.normal.exr"
  fi
done

# One JSON object per scene: the peer's runs, and vkadf's when there.
rows=()
for n in "${counts[@]}"; do
  row="$out/scene$n.row.json"
  flat="$out/scene$n.flat.json"
  vk="$out/scene$n.vkadf-bench.json"
  vkb="$out/scene$n.vkadf-build.json"
  vkc="$out/scene$n.vkadf-compare.json"
  to "$row" jq -n --argjson n "$n" --slurpfile inst "$out/scene$n.instanced.json" \
    --slurpfile flat <( [ -f "$flat" ] && cat "$flat" || true ) \
    --slurpfile vkadf <( [ -f "$vk" ] && cat "$vk" || true ) \
    --slurpfile vkadf_build <( [ -f "$vkb" ] && cat "$vkb" || true ) \
    --slurpfile vkadf_compare <( [ -f "$vkc" ] && cat "$vkc" || true ) \
    '{instances: $n, triangles: $inst[0].triangles, embree: {instanced: $inst[0], flat: ($flat[0] // null)},
      vkadf: ($vkadf[0] // null), vkadf_build: ($vkadf_build[0] // null),
      vkadf_vs_embree: ($vkadf_compare[0] // null)}'
  rows+=("$row")
done
to "$out/bench-scenes.json" jq -s --arg size "$size" --arg camera "$camera" --argjson frames "$frames" \
  '{size: $size, camera: $camera, frames: $frames, scenes: .}' "${rows[@]}"

# The faster BVH for a workload, by CPU time per frame (steadier than the wall clock on a
# shared machine): "WALL ms / CPU ms (flat|instanced)".
best() {
  jq -r --arg w "$1" '.embree | [.instanced, .flat] | map(select(. != null)) | min_by(.[$w].cpu_ms_per_frame)
    | "\(.[$w].median_ms * 10 | round / 10) / \(.[$w].cpu_ms_per_frame * 10 | round / 10) (\(.accel))"' "$2"
}
vkadf_ms() {
  jq -r --arg sel "$1" 'if .vkadf == null then "n/a" else
    ([.vkadf.modes[] | select((.mode | test("[+]shadows")) == ($sel == "effects"))][0].median_ms // null)
    | if . == null then "n/a" else (. * 10 | round / 10 | tostring) end end' "$2"
}
echo "| instances | triangles | Embree primary ms (wall / CPU) | Embree primary+shadow+AO ms (wall / CPU) | Embree MiB (inst / flat) | Embree build s (inst / flat) | vkadf ms | vkadf +effects ms | vkadf hits / instances entered / steps per ray | vkadf MiB / build s | vkadf hit/miss, depth p99 vs Embree |"
echo "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
for n in "${counts[@]}"; do
  row="$out/scene$n.row.json"
  mib=$(jq -r '.embree | "\(.instanced.mem_bytes / 1048576 | . * 10 | round / 10) / \(if .flat == null then "-" else (.flat.mem_bytes / 1048576 | . * 10 | round / 10 | tostring) end)"' "$row")
  vk_size=$(jq -r 'if .vkadf_build == null then "n/a" else "\(.vkadf_build.bytes / 1048576 * 100 | round / 100) / \(.vkadf_build.build_seconds * 100 | round / 100)" end' "$row")
  vk_error=$(jq -r 'if .vkadf_vs_embree == null then "n/a" else .vkadf_vs_embree |
    "\(.hit_miss * 1e5 | round / 1e5), \(.depth_p99 * 1e5 | round / 1e5)" end' "$row")
  build_s=$(jq -r '.embree | "\(.instanced.build_seconds * 100 | round / 100) / \(if .flat == null then "-" else (.flat.build_seconds * 100 | round / 100 | tostring) end)"' "$row")
  # What the frame time follows: the share of rays that hit, the instances each ray enters, the steps.
  vk_work=$(jq -r 'if .vkadf == null then "n/a" else ([.vkadf.modes[] | select(.mode | test("[+]shadows") | not)][0]
    | "\(.hit_fraction * 100 | round / 100) / \(.mean_instances_entered * 100 | round / 100) / \(.mean_steps * 10 | round / 10)") end' "$row")
  echo "| $n | $(jq .triangles "$row") | $(best primary "$row") | $(best shaded "$row") | $mib | $build_s | $(vkadf_ms plain "$row") | $(vkadf_ms effects "$row") | $vk_work | $vk_size | $vk_error |"
done
echo
threads=$(jq -r '.scenes[0].embree.instanced.threads' "$out/bench-scenes.json")
echo "$camera, $size; Embree $(jq -r '.scenes[0].embree.instanced.embree_version' "$out/bench-scenes.json"): median of $frames frames after 1 warm-up" \
     "on $threads threads: median wall time and CPU time per frame of the BVH (flat or instanced, in brackets) with less CPU time;" \
     "$( [ "$with_vkadf" = 1 ] && echo "vkadf: median of $vkadf_frames frames after $vkadf_warmup warm-up on $(jq -r '[.scenes[].vkadf | select(. != null) | .device][0] // "no device"' "$out/bench-scenes.json") (GPU timestamps), up to $vkadf_max instances" || echo "vkadf: no \`vkadf build --scene\` in this build")." \
     "JSON: $out/bench-scenes.json"
