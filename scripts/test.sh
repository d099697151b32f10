#!/usr/bin/env bash
# The README's second command (and what CI runs): install, build, run every test.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
# The test suite's reference device is lavapipe (software Vulkan). Naming its driver skips
# probing the others; set VKADF_TEST_ANY_DEVICE=1 to test on the system's default device.
lvp=/usr/share/vulkan/icd.d/lvp_icd.x86_64.json
if [ -z "${VKADF_TEST_ANY_DEVICE:-}" ] && [ -f "$lvp" ]; then export VK_DRIVER_FILES="$lvp"; fi
cd build
ctest --output-on-failure -j"$(nproc)" --timeout 900
