#!/usr/bin/env bash
# Configures and builds hmtkit (Release, portable; HMT_CMAKE_ARGS=-DHMT_NATIVE=ON for this
# machine's instruction set) into build/, with the Python module. Used by demo.sh and test.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
"$PWD/scripts/install-deps.sh"
jobs=$(nproc 2>/dev/null || echo 2)
cmake -S . -B build $(scripts/generator.sh build) -DCMAKE_BUILD_TYPE=Release -DHMT_PYTHON=ON ${HMT_CMAKE_ARGS:-} >/dev/null
cmake --build build -j "$jobs"
