#!/usr/bin/env bash
# Issue 25's check on third-party files: every sample model of
# ../shared/gltf-samples (and its lights_reconstructed_bin/) rendered by pt,
# mlt and pmc --pmc-paths mlt under its own lights or the default studio
# light, at WxW (default 64) with max depth 8: the exit code, and the image
# mean of mlt and pmc against pt's (pt at SPP samples per pixel, the chains
# for SECONDS each). Prints one row per model.
# Usage: tools/sample_models_mlt.sh [OUT_DIR, default /tmp/sample_models] [SECONDS, default 10] [SPP, default 4096] [W, default 64]
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
mlt="${MLT:-$root/build/mlt}"
out="${1:-/tmp/sample_models}"
secs="${2:-10}"
spp="${3:-4096}"
w="${4:-64}"
samples="$root/../shared/gltf-samples"
mkdir -p "$out"
mean() { "$mlt" compare "$1" "$1" 2>/dev/null | sed -n 's/.*mean luminance \([0-9.eE+-]*\) vs.*/\1/p'; }
printf "%-28s %10s %14s %14s\n" model pt_mean "mlt/pt (rc)" "pmc/pt (rc)"
for f in "$samples"/*.gltf "$samples"/lights_reconstructed_bin/*.gltf; do
  [ -f "$f" ] || continue
  name=$(basename "$f" .gltf)
  common=(--width "$w" --height "$w" --max-depth 8 --quiet)
  "$mlt" render "$f" --integrator pt --spp "$spp" "${common[@]}" -o "$out/$name.pt.exr" > "$out/$name.pt.txt" 2>&1
  rc_pt=$?
  if [ $rc_pt -ne 0 ]; then
    printf "%-28s %10s %s\n" "$name" "-" "pt exit $rc_pt: $(tail -1 "$out/$name.pt.txt")"
    continue
  fi
  "$mlt" render "$f" --integrator mlt --time "$secs" "${common[@]}" -o "$out/$name.mlt.exr" > "$out/$name.mlt.txt" 2>&1
  rc_mlt=$?
  "$mlt" render "$f" --integrator pmc --pmc-paths mlt --time "$secs" "${common[@]}" -o "$out/$name.pmc.exr" > "$out/$name.pmc.txt" 2>&1
  rc_pmc=$?
  p=$(mean "$out/$name.pt.exr")
  m=$([ $rc_mlt -eq 0 ] && mean "$out/$name.mlt.exr" || echo "float('nan')")
  q=$([ $rc_pmc -eq 0 ] && mean "$out/$name.pmc.exr" || echo "float('nan')")
  printf "%-28s %10.5f %10.4f (%d) %10.4f (%d)\n" "$name" "$p" "$(python3 -c "print($m/$p if $p > 0 else float('nan'))")" $rc_mlt \
    "$(python3 -c "print($q/$p if $p > 0 else float('nan'))")" $rc_pmc
done
