#!/usr/bin/env bash
# Builds vkadf-reproduce and regenerates the chapter's results:
#   bash scripts/reproduce.sh [--quick] [--out DIR] [--shared DIR] [--openvdb-peer PATH]
# writes DIR/REPORT.md (default results/), its PNGs and results.json. BUILD_DIR (default
# build) is the CMake build folder; the OpenVDB peer is compared when it was built there.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${BUILD_DIR:-$root/build}"
cd "$root"
if [ ! -f "$build/build.ninja" ]; then
  cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
fi
targets=(vkadf_reproduce)
# The OpenVDB peer exists as a target only when libopenvdb-dev is installed.
if ninja -C "$build" -t targets all 2>/dev/null | grep -q '^vkadf_openvdb_peer:'; then targets+=(vkadf_openvdb_peer); fi
ninja -C "$build" "${targets[@]}"
exec "$build/vkadf-reproduce" --shared "$root/../shared" "$@"
