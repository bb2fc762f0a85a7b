#!/usr/bin/env bash
# Long references for docs/results (256x256, max depth 64, in 4 independent
# parts with their per-pixel variance), and the analytic one for the furnace
# (L_e / (1 - rho) = 2 everywhere). Path-traced, except the caustic: there the
# path tracer's reference after 3000 s still had relMSE 0.0069 (more than the
# peer figure it is compared against), so it is rendered with bdpt; so is
# door_sun (the door lit by a distant light: pt's samples of it are rare).
# Usage: tools/make_results_refs.sh [SECONDS per scene, default 3600] [SCENE...]
# The committed door reference took 3600 s, the caustic 2700 s (bdpt), door_sun 1500 s (bdpt).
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
  integrator=pt
  case "$s" in caustic|door_sun) integrator=bdpt ;; esac
  "$mlt" reference "$root/scenes/$s.gltf" --integrator $integrator --width 256 --height 256 --max-depth 64 --time "$secs" --parts 4 --seed 4242 \
    --quiet -o "$out/$s.exr" --variance "$out/${s}_var.exr" | tee "$out/$s.txt"
done
if [ $# -eq 0 ]; then  # all scenes: the furnace's analytic image too
  oiiotool --pattern constant:color=2,2,2 256x256 3 -d float -o "$out/furnace.exr"
  echo "analytic: L_e / (1 - rho) = 1 / (1 - 0.5) = 2" > "$out/furnace.txt"
fi
