#!/usr/bin/env bash
# The README's first command: install, build, build an ADF of the bundled sample mesh and
# render it (shaded PNG plus depth and normal EXR), printing the build statistics and the
# frame time. Output goes to ./out/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
mkdir -p out
./build/vkadf build samples/bunny.glb -o out/bunny.adf
./build/vkadf render out/bunny.adf -o out/bunny.png --depth out/bunny.depth.exr --normal out/bunny.normal.exr
echo "open out/bunny.png to see the result"
