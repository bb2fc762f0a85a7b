#!/usr/bin/env bash
# Regenerates docs/results: for every test scene, pt, pssmlt and pmc for 100 s
# each on this machine's first OpenCL device, with the error logged every second
# against docs/results/refs (tools/make_results_refs.sh makes those).
# One command: bash tools/results.sh   (about 20 minutes on 2 cores)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/tools/install_deps.sh" --tools
[ -x "$root/build/mlt" ] || { cmake -S "$root" -B "$root/build" -G Ninja >/dev/null && cmake --build "$root/build"; }
[ -f "$root/docs/results/refs/cornell.exr" ] || bash "$root/tools/make_results_refs.sh"
secs="${RESULT_SECONDS:-100}"
for s in cornell caustic door furnace; do
  /usr/bin/python3 "$root/tools/error_vs_time.py" "$root/scenes/$s.gltf" --reference "$root/docs/results/refs/$s.exr" \
    --time "$secs" --at 10,30,100 --out "$root/docs/results"
done
