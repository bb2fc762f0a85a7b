#!/usr/bin/env bash
# Regenerates docs/results: for every test scene, pt, pssmlt and pmc for 60 s
# each at 256x256, max depth 64, on this machine's first OpenCL device, with the
# error logged every second against docs/results/refs
# (tools/make_results_refs.sh makes those), then the PSSMLT population curve.
# One command: bash tools/results.sh   (about 25 minutes on 2 cores)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/tools/install_deps.sh" --tools
[ -x "$root/build/mlt" ] || { cmake -S "$root" -B "$root/build" -G Ninja >/dev/null && cmake --build "$root/build"; }
[ -f "$root/docs/results/refs/cornell.exr" ] || bash "$root/tools/make_results_refs.sh"
secs="${RESULT_SECONDS:-60}"
for s in cornell caustic door furnace; do
  /usr/bin/python3 "$root/tools/error_vs_time.py" "$root/scenes/$s.gltf" --reference "$root/docs/results/refs/$s.exr" \
    --time "$secs" --at "10,30,$secs" --out "$root/docs/results"
done
/usr/bin/python3 "$root/tools/population_curve.py" --scenes door,caustic --time 30 --out "$root/docs/results"
