#!/usr/bin/env bash
# Regenerates the committed path-traced references used by
# tests/integrators_test.cpp: 48x48, 32768 samples per pixel, max depth 8.
# Takes a few minutes per scene on 2 cores (PoCL).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
mlt="${MLT:-$root/build/mlt}"
for s in cornell caustic door; do
  "$mlt" render "$root/scenes/$s.gltf" --width 48 --height 48 --spp 32768 --max-depth 8 --seed 99 --quiet \
    -o "$root/tests/data/ref_${s}_48.exr"
done
