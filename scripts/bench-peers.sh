#!/usr/bin/env bash
# vkadf against its peer, OpenVDB 10, on one mesh and one view, as docs/benchmarks.md reports:
# build time, memory, frame time, Mrays/s and the image error against exact ray casting.
#
#   scripts/bench-peers.sh [MESH.glb]        (default samples/bunny.glb)
#
# Environment: BUILD (build directory with vkadf and vkadf-openvdb-peer, default build),
# OUT (where the ADFs, JSON and EXRs go, default out/bench-peers), CAMERA (default
# orbit:30,20,1.6), SIZE (default 512x512), FRAMES (default 20), THREADS (OpenVDB's, default 2),
# RUNS (the ADFs, as MODE@MAX_ERROR, default "trilinear@1e-3 pseudo-tricubic@1e-3
# pseudo-tricubic@2e-4": the last is the one that beats OpenVDB's image in a tenth of its memory).
# Needs jq. Prints one Markdown table on stdout; progress goes to stderr.
set -euo pipefail
cd "$(dirname "$0")/.."
mesh=${1:-samples/bunny.glb}
build=${BUILD:-build}
out=${OUT:-out/bench-peers}
camera=${CAMERA:-orbit:30,20,1.6}
size=${SIZE:-512x512}
frames=${FRAMES:-20}
threads=${THREADS:-2}
vkadf="$build/vkadf"
peer="$build/vkadf-openvdb-peer"

die() { echo "bench-peers: $*" >&2; exit 1; }
command -v jq >/dev/null || die "needs jq (apt-get install jq)"
[ -f "$mesh" ] || die "no mesh '$mesh'"
[ -x "$vkadf" ] || die "no $vkadf: build first (scripts/build.sh) or set BUILD"
[ -x "$peer" ] || die "no $peer: install libopenvdb-dev libboost-iostreams-dev libtbb-dev (scripts/install-deps.sh), then reconfigure and build"
mkdir -p "$out"
view=(--camera "$camera" --size "$size")

echo "bench-peers: exact reference" >&2
"$vkadf" render "$mesh" --exact --quiet --json "${view[@]}" -o "$out/exact.png" \
  --depth "$out/exact.depth.exr" --normal "$out/exact.normal.exr" > "$out/exact.json"

# compare NAME: the NAME.depth/normal.exr images against the exact ones, as JSON.
compare() {
  "$vkadf" compare "$out/$1.depth.exr" "$out/exact.depth.exr" --diag-of "$mesh" --json \
    --normal-a "$out/$1.normal.exr" --normal-b "$out/exact.normal.exr" > "$out/$1.compare.json"
}

read -r -a runs <<< "${RUNS:-trilinear@1e-3 pseudo-tricubic@1e-3 pseudo-tricubic@2e-4}"
for run in "${runs[@]}"; do
  mode=${run%@*} error=${run#*@} name=${run/@/-}
  echo "bench-peers: vkadf $mode ADF (level 8, max error $error)" >&2
  "$vkadf" build "$mesh" -o "$out/$name.adf" --mode "$mode" --max-level 8 --max-error "$error" --quiet --json \
    > "$out/$name.build.json"
  "$vkadf" render "$out/$name.adf" --quiet "${view[@]}" -o "$out/$name.png" \
    --depth "$out/$name.depth.exr" --normal "$out/$name.normal.exr" > /dev/null
  compare "$name"
  # One bench run per ADF: each starts from a fresh context, so neither pays for the other.
  "$vkadf" bench "$out/$name.adf" "${view[@]}" --frames "$frames" --json "$out/$name.bench.json" \
    > "$out/$name.bench.txt"
done

echo "bench-peers: OpenVDB level set (voxel = root/256, band 3)" >&2
"$peer" "$mesh" --voxels-per-root 256 --band 3 "${view[@]}" --frames "$frames" --threads "$threads" --json \
  --depth "$out/openvdb.depth.exr" --normal "$out/openvdb.normal.exr" > "$out/openvdb.json"
compare openvdb

# One row: renderer, build s, MiB, frame ms, Mrays/s, then the four error columns.
errors() {
  jq -r '"\(.hit_miss | . * 1e6 | round / 1e6) | \(.depth_p99 | . * 1e7 | round / 1e7) | \(.normal_mean_deg * 100 | round / 100)° | \(.normal_p99_deg * 10 | round / 10)°"' \
    "$out/$1.compare.json"
}
fmt() { printf '%.*f' "$1" "$2"; }
echo "| renderer | build s | MiB | frame ms | Mrays/s | hit/miss | depth p99 | normal mean | normal p99 |"
echo "|---|---:|---:|---:|---:|---:|---:|---:|---:|"
for run in "${runs[@]}"; do
  mode=${run%@*} error=${run#*@} name=${run/@/-}
  b="$out/$name.bench.json"
  echo "| vkadf $mode, max error $error | $(fmt 2 "$(jq .build_seconds "$out/$name.build.json")") |" \
       "$(fmt 2 "$(jq '.modes[0].bytes / 1048576' "$b")") | $(fmt 1 "$(jq '.modes[0].median_ms' "$b")") |" \
       "$(fmt 2 "$(jq '.modes[0].mrays_per_s' "$b")") | $(errors "$name") |"
done
j="$out/openvdb.json"
echo "| OpenVDB 10 level set ($threads threads) | $(fmt 2 "$(jq .build_seconds "$j")") |" \
     "$(fmt 2 "$(jq '.mem_bytes / 1048576' "$j")") | $(fmt 1 "$(jq .median_ms "$j")") |" \
     "$(fmt 2 "$(jq .mrays_per_s "$j")") | $(errors openvdb) |"
echo
first=${runs[0]/@/-}
device=$(jq -r .device "$out/$first.bench.json")
echo "$(basename "$mesh"), $camera, $size; vkadf on $device (median of $frames frames, GPU timestamps);" \
     "OpenVDB $(jq -r .active_voxels "$j") active voxels, median wall time of $frames frames" \
     "($(fmt 1 "$(jq .cpu_ms_per_frame "$j")") ms CPU per frame); exact ray casting $(fmt 1 "$(jq .cpu_ms "$out/exact.json")") ms."
