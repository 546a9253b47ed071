#!/usr/bin/env bash
# Configures and builds hmtkit with clang 14 under sanitizers (-O1 -g1) — shared by
# sanitize.sh and tsan.sh:  clang-build.sh BUILD_DIR SANITIZERS [CMAKE_ARGS...] [-- TARGETS...]
set -euo pipefail
cd "$(dirname "$0")/.."
dir=$1 sanitizers=$2
shift 2
args=() targets=()
while [ $# -gt 0 ] && [ "$1" != "--" ]; do args+=("$1"); shift; done
[ $# -gt 0 ] && shift && targets=("$@")
scripts/install-deps.sh --sanitizers
# -O1: the kernels inline at any level, and instrumenting them at -O0 is no faster
# (docs/hardening.md has the compile times).
cmake -S . -B "$dir" $(scripts/generator.sh "$dir") -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++-14 \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1" -DHMT_SANITIZE="$sanitizers" -DHMT_BUILD_BENCHMARKS=OFF "${args[@]}" >/dev/null
jobs=$(nproc 2>/dev/null || echo 2)
if [ ${#targets[@]} -gt 0 ]; then
  for t in "${targets[@]}"; do cmake --build "$dir" -j "$jobs" --target "$t"; done
else
  cmake --build "$dir" -j "$jobs"
fi
