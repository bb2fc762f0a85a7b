#!/usr/bin/env bash
# Long path-traced references for docs/results (128x128, max depth 8), and the
# analytic one for the furnace (L_e / (1 - rho) = 2 everywhere).
# Usage: tools/make_results_refs.sh [SECONDS per scene, default 240]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
mlt="${MLT:-$root/build/mlt}"
secs="${1:-240}"
out="$root/docs/results/refs"
mkdir -p "$out"
for s in cornell caustic door; do
  "$mlt" reference "$root/scenes/$s.gltf" --width 128 --height 128 --max-depth 8 --time "$secs" --seed 4242 --quiet \
    -o "$out/$s.exr" | tee "$out/$s.txt"
done
oiiotool --pattern constant:color=2,2,2 128x128 3 -d float -o "$out/furnace.exr"
echo "analytic: L_e / (1 - rho) = 1 / (1 - 0.5) = 2" > "$out/furnace.txt"
