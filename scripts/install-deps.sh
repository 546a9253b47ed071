#!/usr/bin/env bash
# Installs exactly what hmtkit needs to build, test and plot, from Debian packages.
# Idempotent: packages already present are not touched; apt-get runs only when something is missing.
#   install-deps.sh               the build, the tests, the plots
#   install-deps.sh --sanitizers  also clang 14 with its sanitizer runtimes and libFuzzer
#                                 (scripts/sanitize.sh, scripts/fuzz.sh, scripts/tsan.sh; CI)
# The Python module (pybind11, NumPy, pytest, pip's venv) and MPI (OpenMPI) are part of the
# build and the tests.
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config
  libeigen3-dev libnlopt-cxx-dev coinor-libipopt-dev libceres-dev catch2
  libcli11-dev libtomlplusplus-dev nlohmann-json3-dev libfmt-dev libsundials-dev
  gnuplot-nox
  pybind11-dev python3-dev python3-numpy python3-pytest python3-venv python3-pip python3-setuptools python3-wheel
  libopenmpi-dev openmpi-bin
)
for arg in "$@"; do
  case "$arg" in
    --sanitizers) packages+=(clang-14 libclang-rt-14-dev libfuzzer-14-dev) ;;
    *) echo "install-deps: unknown option $arg (--sanitizers)" >&2; exit 2 ;;
  esac
done

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0

echo "install-deps: installing ${missing[*]}" >&2
sudo_cmd=()
[ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get update -qq
"${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}" >&2
