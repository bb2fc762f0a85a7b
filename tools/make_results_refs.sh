#!/usr/bin/env bash
# Long path-traced references for docs/results (256x256, max depth 64, in 4
# independent parts with their per-pixel variance), and the analytic one for
# the furnace (L_e / (1 - rho) = 2 everywhere).
# Usage: tools/make_results_refs.sh [SECONDS per scene, default 3600] [SCENE...]
# The committed caustic and door references took 3000 s and 3600 s.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
mlt="${MLT:-$root/build/mlt}"
secs="${1:-3600}"
shift || true
scenes=("$@")
[ ${#scenes[@]} -gt 0 ] || scenes=(cornell caustic door)
out="$root/docs/results/refs"
mkdir -p "$out"
for s in "${scenes[@]}"; do
  "$mlt" reference "$root/scenes/$s.gltf" --width 256 --height 256 --max-depth 64 --time "$secs" --parts 4 --seed 4242 \
    --quiet -o "$out/$s.exr" --variance "$out/${s}_var.exr" | tee "$out/$s.txt"
done
oiiotool --pattern constant:color=2,2,2 256x256 3 -d float -o "$out/furnace.exr"
echo "analytic: L_e / (1 - rho) = 1 / (1 - 0.5) = 2" > "$out/furnace.txt"
