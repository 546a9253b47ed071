#!/usr/bin/env bash
# The threaded tests (batch evaluation over threads, the thread pool's stop and cancel)
# under ThreadSanitizer (clang 14, -O1), built into build-tsan/ without the rest of the suite.
# CI runs this after scripts/sanitize.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh --sanitizers
jobs=$(nproc 2>/dev/null || echo 2)
cmake -S . -B build-tsan -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_COMPILER=clang++-14 -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1" \
  -DHMT_SANITIZE=thread -DHMT_THREADED_TESTS=ON -DHMT_BUILD_TESTS=ON -DHMT_BUILD_BENCHMARKS=OFF >/dev/null
cmake --build build-tsan -j "$jobs" --target hmt_threaded_tests
export TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1
build-tsan/tests/hmt_threaded_tests "[threads],[parallel],[batch]"
