#!/bin/bash
# The bidirectional integrators beside the simpler ones on the scenes they
# exist for, one after another in one run (256x256, max depth 64 by default,
# SECONDS each): caustic pt / bdpt / mmlt / mmlt --hybrid 0.5, door pssmlt /
# mmlt, Cornell pt / bdpt.
# Prints one line per render: scene, integrator, then `mlt compare` against
# docs/results/refs. Usage: bash tools/bidir_side_by_side.sh [OUT_DIR] [SECONDS] [SEED]
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-/tmp/bidir}
secs=${2:-30}
seed=${3:-1}
mkdir -p "$out"
runs=("caustic:pt" "caustic:bdpt" "caustic:mmlt" "caustic:mmlt --hybrid 0.5" "door:pssmlt" "door:mmlt" "cornell:pt"
      "cornell:bdpt")
for pair in "${runs[@]}"; do
  scene=${pair%%:*}; it=${pair#*:}
  o=$out/${scene}_$(echo "$it" | tr -d ' -')
  build/mlt scenes/$scene.gltf --integrator $it --width 256 --height 256 --time "$secs" --seed "$seed" --quiet \
    -o $o.exr --stats $o.json > /dev/null 2>&1
  var=docs/results/refs/${scene}_var.exr
  opt=""
  [ -f "$var" ] && opt="--variance $var"
  echo "$scene $it $(build/mlt compare $o.exr docs/results/refs/$scene.exr $opt | tr '\n' ' ')"
done
