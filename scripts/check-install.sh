#!/usr/bin/env bash
# Installs the built hmtkit (build/, from scripts/build.sh) into a scratch prefix, then builds
# the example project examples/consumer against it, once through find_package(hmtkit) and
# once through pkg-config, and runs both programs. CI runs this after scripts/test.sh.
#   scripts/check-install.sh [PREFIX]     (default: a scratch folder outside the build tree, so
#                                          that the installed binaries find the installed kernel
#                                          modules, not the build tree's; removed after)
set -euo pipefail
cd "$(dirname "$0")/.."
if [ $# -ge 1 ]; then
  prefix=$1
else
  prefix=$(mktemp -d "${TMPDIR:-/tmp}/hmtkit-install-check.XXXXXX")
  trap 'rm -rf "$prefix"' EXIT
fi
[ -d build ] || scripts/build.sh
rm -rf "$prefix" build/consumer
cmake --install build --prefix "$prefix" >/dev/null
echo "check-install: installed into $prefix ($(find "$prefix" -type f | wc -l) files)" >&2

# Nothing of this machine's instruction set reaches consumers of a portable build.
if grep -q -- "-march" "$prefix"/lib/cmake/hmtkit/hmtkitTargets.cmake "$prefix"/lib/pkgconfig/hmtkit.pc &&
   ! grep -q "HMT_NATIVE_BUILD 1" "$prefix"/include/hmt/version.hpp; then
  echo "check-install: a portable build exports -march flags" >&2
  exit 1
fi

# The installed hmt finds the installed kernel modules (lib/hmtkit, wherever the prefix is),
# and a consumer program loads them too (HMT_KERNEL_DIR: it lives outside the prefix).
widest=$(build/cli/hmt --version | sed -n 's/.*kernel: \([a-z0-9]*\) .*/\1/p')
installed=$("$prefix"/bin/hmt --version)
echo "check-install: $installed" >&2
case "$installed" in *"kernel: $widest "*) ;; *) echo "check-install: the installed hmt does not run the $widest kernel" >&2; exit 1 ;; esac

cmake -S examples/consumer -B build/consumer -DCMAKE_PREFIX_PATH="$prefix" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build/consumer -j "$(nproc 2>/dev/null || echo 2)" >/dev/null
HMT_KERNEL_DIR="$prefix/lib/hmtkit" HMT_ISA=$widest build/consumer/core_only
HMT_KERNEL_DIR="$prefix/lib/hmtkit" HMT_ISA=$widest build/consumer/steady_check problems/thesis_output_coupled.toml | tail -n 3

# pkg-config: the same core program, compiled and linked by hand.
PKG_CONFIG_PATH="$prefix/lib/pkgconfig" c++ -O2 examples/consumer/core_only.cpp -o build/consumer/core_only_pc \
  $(PKG_CONFIG_PATH="$prefix/lib/pkgconfig" pkg-config --cflags --libs hmtkit)
build/consumer/core_only_pc
echo "check-install: find_package(hmtkit) and pkg-config consumers built and ran" >&2
