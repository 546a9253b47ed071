#!/usr/bin/env bash
# The whole test suite under AddressSanitizer + UndefinedBehaviorSanitizer (clang 14, -O1),
# built into build-asan/ with the libFuzzer targets (coverage-instrumented alike), then run
# by CTest. Every finding aborts the test that made it. CI runs this after scripts/test.sh.
#   scripts/sanitize.sh [--no-tests]   (--no-tests: build only, for scripts/fuzz.sh)
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh --sanitizers
jobs=$(nproc 2>/dev/null || echo 2)
# -O1: the templated kernels inline (always_inline) at any level, and at -O0 the sanitizer
# instrumentation of the inlined code compiles twice as slowly as at -O1 (measured on batch.cpp).
cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_COMPILER=clang++-14 -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1" \
  -DHMT_SANITIZE=address,undefined -DHMT_FUZZ=ON -DHMT_BUILD_BENCHMARKS=OFF >/dev/null
cmake --build build-asan -j "$jobs"
[ "${1:-}" = "--no-tests" ] && exit 0
# detect_leaks: LeakSanitizer on; halt_on_error: a finding fails the test.
export ASAN_OPTIONS=detect_leaks=1:halt_on_error=1:abort_on_error=1:strict_string_checks=1
export UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1
ctest --test-dir build-asan --output-on-failure -j "$jobs"
