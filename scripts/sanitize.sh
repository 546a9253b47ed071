#!/usr/bin/env bash
# The whole test suite under AddressSanitizer (with LeakSanitizer) + UndefinedBehaviorSanitizer
# (clang 14, -O1), built into build-asan/ with the libFuzzer targets, then run by CTest. Every
# finding aborts the test that made it. CI runs this after scripts/test.sh.
#   scripts/sanitize.sh [--no-tests]   (--no-tests: build only, for scripts/fuzz.sh)
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/clang-build.sh build-asan address,undefined -DHMT_FUZZ=ON
[ "${1:-}" = "--no-tests" ] && exit 0
export ASAN_OPTIONS=detect_leaks=1:halt_on_error=1:abort_on_error=1:strict_string_checks=1
export UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1
ctest --test-dir build-asan --output-on-failure -j "$(nproc 2>/dev/null || echo 2)"
