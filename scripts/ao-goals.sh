#!/usr/bin/env bash
# The occlusion goals of issue 18, measured on the bunny (docs/performance-log.md): `vkadf render
# --view ao` at 512x512 against the Embree peer's AO of the same radius (8 cosine-weighted rays
# per hit), and how continuous vkadf's image is where the surface is: `vkadf compare --occlusion`
# prints the fraction of depth-continuous neighbour pairs whose occlusion differs by more than
# 0.1 (goal < 0.5 %) and the mean |vkadf - Embree| over vkadf's hit pixels (goal <= 0.1).
#   bash scripts/ao-goals.sh [BUILD] [OUT]     (defaults: build, a temporary folder)
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-build}
out=${2:-}
if [ -z "$out" ]; then
    out=$(mktemp -d)
    trap 'rm -rf "$out"' EXIT
fi
mkdir -p "$out"
lvp=/usr/share/vulkan/icd.d/lvp_icd.x86_64.json
[ -f "$lvp" ] && export VK_DRIVER_FILES="$lvp"
# vkadf's occlusion radius is 0.05 root units: the root cube's side over the bbox diagonal makes
# it 0.0320662 diagonals for the bunny at the default level (vkadf info shows both).
"$bin/vkadf" build samples/bunny.glb -o "$out/bunny.adf" --quiet > /dev/null
"$bin/vkadf" render "$out/bunny.adf" --view ao --size 512x512 -o "$out/vk-ao.png" --depth "$out/vk-depth.exr" \
    --normal "$out/vk-normal.exr" > /dev/null
"$bin/vkadf-embree-peer" samples/bunny.glb --trace shaded --size 512x512 --frames 1 --ao-radius 0.0320662 \
    --ao "$out/e-ao.png" --depth "$out/e-depth.exr" > /dev/null
"$bin/vkadf" compare "$out/vk-depth.exr" "$out/e-depth.exr" --diag-of samples/bunny.glb \
    --occlusion "$out/vk-ao.png" --occlusion-ref "$out/e-ao.png"
