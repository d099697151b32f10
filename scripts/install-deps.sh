#!/usr/bin/env bash
# Installs everything vkadf needs to build, run and test, from Debian 12 packages.
# Safe to run again; needs root (or sudo).
set -euo pipefail
packages=(
  build-essential cmake ninja-build pkg-config
  mesa-vulkan-drivers libvulkan-dev vulkan-tools vulkan-validationlayers
  glslang-tools glslang-dev spirv-tools
  libglfw3-dev libglm-dev libtinygltf-dev libopenimageio-dev libembree-dev
  libimgui-dev libstb-dev  # the viewer's panel (pkg-config imgui requires stb)
  nlohmann-json3-dev zlib1g-dev libcli11-dev
  libmeshoptimizer-dev libdraco-dev  # compressed glTF: EXT_meshopt_compression, KHR_draco_mesh_compression
  libgtest-dev xvfb xauth jq
  libopenvdb-dev libboost-dev libboost-iostreams-dev libtbb-dev
  clang-14 libclang-rt-14-dev  # libFuzzer for scripts/fuzz.sh (a stage of scripts/test.sh)
  clang-format-14  # scripts/format.sh --check (a stage of scripts/test.sh)
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi
sudo=""
[ "$(id -u)" -eq 0 ] || sudo="sudo"
echo "install-deps: installing ${missing[*]}"
$sudo apt-get update -qq
DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "install-deps: done"
