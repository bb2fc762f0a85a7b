#!/usr/bin/env bash
# Issue 25 item 5's check: `--integrator auto` against each of its candidates
# run alone for the same --time, one after the other on this machine, on the
# door, the glass caustic, the Cornell box and two sample models (256x256,
# max depth 64; relMSE against the references in docs/results/refs, raw: the
# reference's own noise included). One row per scene: auto's relMSE and
# choice, each candidate's relMSE, the best of them and auto / best.
# Usage: tools/auto_check.sh [SECONDS, default 30] [SEED, default 1] [OUT_DIR, default /tmp/auto_check]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
mlt="${MLT:-$root/build/mlt}"
secs="${1:-30}"
seed="${2:-1}"
out="${3:-/tmp/auto_check}"
mkdir -p "$out"
refs="$root/docs/results/refs"
samples="$root/../shared/gltf-samples"
declare -A file=(
  [cornell]="$root/scenes/cornell.gltf" [caustic]="$root/scenes/caustic.gltf" [door]="$root/scenes/door.gltf"
  [sample_BoxTextured]="$samples/BoxTextured.gltf" [sample_LightsPoint]="$samples/lights_reconstructed_bin/LightsPoint.gltf")
relmse() { "$mlt" compare "$1" "$2" | sed -n 's/^relMSE \([0-9.eE+-]*\).*/\1/p' | head -1; }
echo "$secs s, 256x256, max depth 64, seed $seed; raw relMSE against docs/results/refs"
echo "| scene | auto: relMSE (chosen) | each candidate alone | best alone | auto / best |"
echo "|---|---|---|---|---|"
for s in cornell caustic door sample_BoxTextured sample_LightsPoint; do
  common=(--width 256 --height 256 --max-depth 64 --time "$secs" --seed "$seed" --quiet)
  "$mlt" render "${file[$s]}" --integrator auto "${common[@]}" --stats "$out/$s.auto.json" -o "$out/$s.auto.exr" > /dev/null 2>&1
  a=$(relmse "$out/$s.auto.exr" "$refs/$s.exr")
  mapfile -t cands < <(python3 -c "
import json, sys
j = json.load(open('$out/$s.auto.json'))
print(j['auto']['chosen'])
for p in j['auto']['pilots']: print(p['integrator'])")
  chosen="${cands[0]}"
  row="" best="" bestname=""
  for c in "${cands[@]:1}"; do
    tag=$(echo "$c" | tr ' ' '_')
    # shellcheck disable=SC2086
    "$mlt" render "${file[$s]}" --integrator $c "${common[@]}" -o "$out/$s.$tag.exr" > /dev/null 2>&1
    e=$(relmse "$out/$s.$tag.exr" "$refs/$s.exr")
    row+="$c $e; "
    if [ -z "$best" ] || python3 -c "import sys; sys.exit(0 if $e < $best else 1)"; then best=$e; bestname=$c; fi
  done
  echo "| $s | $a ($chosen) | ${row% } | $best ($bestname) | $(python3 -c "print(f'{$a / $best:.2f}')") |"
done
