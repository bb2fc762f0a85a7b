#!/usr/bin/env bash
# Regenerates the committed path-traced references used by
# tests/integrators_test.cpp: 48x48, 32768 samples per pixel in 16 independent
# parts, max depth 8, with the per-pixel variance of each reference
# (ref_SCENE_48_var.exr) estimated from the spread of its parts.
# Takes a few minutes per scene on 2 cores (PoCL).
#   tools/make_references.sh [SCENE...]   (default: cornell caustic door pool)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
mlt="${MLT:-$root/build/mlt}"
out="${REF_DIR:-$root/tests/data}"
scenes=("$@")
[ ${#scenes[@]} -gt 0 ] || scenes=(cornell caustic door pool)
for s in "${scenes[@]}"; do
  "$mlt" reference "$root/scenes/$s.gltf" --width 48 --height 48 --spp 32768 --parts 16 --max-depth 8 --seed 99 --quiet \
    -o "$out/ref_${s}_48.exr" --variance "$out/ref_${s}_48_var.exr"
done
