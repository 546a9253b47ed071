#!/usr/bin/env bash
# The threaded tests (batch evaluation over threads, the thread pool's stop and cancel)
# under ThreadSanitizer (clang 14, -O1), built into build-tsan/ without the rest of the suite.
# CI runs this after scripts/sanitize.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/clang-build.sh build-tsan thread -DHMT_THREADED_TESTS=ON -- hmt_threaded_tests
export TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1
build-tsan/tests/hmt_threaded_tests "[threads],[parallel],[batch]"
