#!/usr/bin/env bash
# Fuzzes the glTF loader with libFuzzer (clang from Debian) for a bounded time.
# Inputs that crash are copied to tests/data/fuzz/, which tests/gltf_test.cpp
# (GltfFuzzRegression) loads on every test run.
#   tools/fuzz_gltf.sh [SECONDS, default 300]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
secs="${1:-300}"
for p in clang libfuzzer-14-dev libtinygltf-dev nlohmann-json3-dev; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || \
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "$p"
done
out="$root/build/fuzz"
mkdir -p "$out/corpus" "$out/artifacts"
clang++ -std=c++17 -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined \
  -DCL_TARGET_OPENCL_VERSION=120 -I"$root/host" -I"$root/host/scene" -I"$root/kernels" \
  "$root/tools/fuzz/gltf_fuzz.cpp" "$root/host/scene/gltf_load.cpp" "$root/host/scene/gltf_materials.cpp" \
  "$root/host/scene/lights.cpp" "$root/host/error.cpp" -ltinygltf -o "$out/gltf_fuzz"
# Seeds: the committed scenes and the loader tests' regression inputs.
cp "$root"/scenes/*.gltf "$out/corpus/" 2>/dev/null || true
cp "$root"/tests/data/fuzz/* "$out/corpus/" 2>/dev/null || true
set +e
"$out/gltf_fuzz" "$out/corpus" -max_total_time="$secs" -max_len=131072 -rss_limit_mb=4096 -timeout=10 \
  -artifact_prefix="$out/artifacts/" -print_final_stats=1 2>&1 | tail -25
rc=${PIPESTATUS[0]}
set -e
n=0
for f in "$out"/artifacts/*; do
  [ -f "$f" ] || continue
  cp "$f" "$root/tests/data/fuzz/$(basename "$f").gltf"
  n=$((n + 1))
done
echo "fuzz_gltf: exit $rc, $n finding(s) copied to tests/data/fuzz/"
