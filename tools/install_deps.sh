#!/usr/bin/env bash
# The one list of what the project needs from Debian 12. Both README commands
# (tools/setup.sh render|test) and .ci/run go through here. Installs only what
# is missing, so it is quick when everything is there.
#   install_deps.sh          build, render and test
#   install_deps.sh --tools  also what tools/ needs for plots (matplotlib)
set -euo pipefail
PACKAGES=(
  build-essential cmake ninja-build pkg-config
  pocl-opencl-icd ocl-icd-opencl-dev opencl-headers opencl-clhpp-headers clinfo
  libembree-dev libopenimageio-dev openimageio-tools libtinygltf-dev nlohmann-json3-dev libgtest-dev
  openmpi-bin libopenmpi-dev
  python3
)
TOOL_PACKAGES=(python3-matplotlib)
if [ "${1:-}" = "--tools" ]; then PACKAGES+=("${TOOL_PACKAGES[@]}"); fi
missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "installing: ${missing[*]}" >&2
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
