#!/bin/bash
# Throughput of 1, 2 and 4 MPI ranks on this machine, each rank one PoCL
# device of one thread (POCL_MAX_PTHREAD_COUNT=1; 4 ranks oversubscribe a
# 2-core machine), and the merge cost: an error log every second makes the
# ranks merge their images once a second (rank 0's figures in --stats).
# Usage: bash tools/mpi_scaling.sh [SECONDS] [INTEGRATOR...]   (default 10 s, pt pssmlt)
set -euo pipefail
cd "$(dirname "$0")/.."
secs=${1:-10}
shift || true
its=("$@")
[ ${#its[@]} -gt 0 ] || its=(pt pssmlt)
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 POCL_MAX_PTHREAD_COUNT=1
out=/tmp/mpi_scaling
mkdir -p $out
printf "%-8s %5s %14s %14s %10s %14s %12s\n" integrator ranks "work/s" "per rank/s" merges "bytes/merge" "s/merge"
for it in "${its[@]}"; do
  for np in 1 2 4; do
    mpirun --oversubscribe -np $np build/mlt scenes/cornell.gltf --integrator $it --width 256 --height 256 --time "$secs" \
      --reference docs/results/refs/cornell.exr --log-every 1 --quiet -o $out/${it}_$np.exr --stats $out/${it}_$np.json \
      > $out/${it}_$np.log 2>&1
    python3 - "$out/${it}_$np.json" "$it" "$np" <<'PY'
import json, sys
j = json.load(open(sys.argv[1])); np_ = int(sys.argv[3])
w = j["samples"] / j["seconds"]
m = j.get("merge", {"merges": 0, "bytes_per_rank": 0})
spm = j["ranks"][0]["seconds_per_merge"] if "ranks" in j else 0
print("%-8s %5d %14.4g %14.4g %10d %14.4g %12.4g" % (sys.argv[2], np_, w, w / np_, m["merges"], m["bytes_per_rank"], spm))
PY
  done
done
