#!/usr/bin/env bash
# Prints the CMake generator option for a new build directory: Ninja, which keeps both cores
# busy across the libraries (Make waits for each library before the next one's sources;
# the build takes about 15 % less wall time). A directory configured before keeps its
# generator (CMake refuses to switch one).   generator.sh BUILD_DIR
if [ ! -f "$1/CMakeCache.txt" ] && command -v ninja >/dev/null 2>&1; then echo "-G Ninja"; fi
