#!/usr/bin/env bash
# Installs what is missing, configures and builds, then renders or tests.
#   tools/setup.sh render [mlt render options...]   (no options: the Cornell box to out.png)
#   tools/setup.sh test                             (builds and runs the whole suite with ctest)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
mode="${1:-render}"
shift || true
bash "$root/tools/install_deps.sh"
build="${MLT_BUILD_DIR:-$root/build}"
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" -j"$(nproc)"
export POCL_CACHE_DIR="$build/pocl-cache" MLT_CACHE_DIR="$build/cl-cache"
case "$mode" in
  render)
    "$build/mlt" render "$@"
    ;;
  test)
    cd "$build"
    ctest --output-on-failure -j"$(nproc)" --timeout 900 "$@"
    ;;
  *)
    echo "usage: tools/setup.sh render [options] | test" >&2
    exit 2
    ;;
esac
