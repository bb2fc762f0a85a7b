#!/bin/bash
# Three independent 30 s renders of pt, pssmlt and pmc on the door and the
# caustic (256x256, every other option at its default: max depth 64, the
# default population), each compared with its long reference. Prints one line
# per run (scene, integrator, seed, then mlt compare's figures).
# Usage: bash tools/three_seeds.sh [OUT_DIR] [SECONDS]
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-/tmp/three_seeds}
secs=${2:-30}
mkdir -p "$out"
for scene in door caustic; do for seed in 11 12 13; do for it in pt pssmlt pmc; do
  o=$out/${scene}_${it}_${seed}
  build/mlt scenes/$scene.gltf --integrator $it --width 256 --height 256 --time "$secs" --seed $seed --quiet \
    -o $o.exr --stats $o.json > /dev/null 2>&1
  echo "$scene $it $seed $(build/mlt compare $o.exr docs/results/refs/$scene.exr | tr '\n' ' ')"
done; done; done
