#!/usr/bin/env bash
# Installs every Debian package mapprior needs (skipping what is present), then configures and builds.
# Usage: scripts/setup.sh [--no-build] [--build-dir DIR] [--build-type Release|Debug]
set -euo pipefail
cd "$(dirname "$0")/.."

build=1
build_dir=build
build_type=Release
while [ $# -gt 0 ]; do
  case "$1" in
    --no-build) build=0 ;;
    --build-dir) build_dir="$2"; shift ;;
    --build-type) build_type="$2"; shift ;;
    -h|--help) sed -n 2,3p "$0"; exit 0 ;;
    *) echo "setup.sh: unknown option '$1' (see --help)" >&2; exit 2 ;;
  esac
  shift
done

packages=(
  build-essential cmake pkg-config ninja-build
  libtorch-dev libopenblas0-openmp
  libeigen3-dev libopencv-dev
  libgdal-dev gdal-bin python3-gdal python3-numpy
  libtinygltf-dev libcli11-dev libgif-dev libpugixml-dev nlohmann-json3-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  clang libclang-rt-14-dev
  sumo sumo-tools
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${#missing[@]} missing packages: ${missing[*]}"
  sudo_cmd=""
  [ "$(id -u)" -ne 0 ] && sudo_cmd="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $sudo_cmd apt-get update -qq
  $sudo_cmd apt-get install -y -qq --no-install-recommends "${missing[@]}"
else
  echo "setup: all ${#packages[@]} packages present"
fi

# DESIGN §8: LibTorch must use the OpenMP OpenBLAS, not the reference BLAS.
for alt in libblas.so.3 liblapack.so.3; do
  target=$(update-alternatives --list "$alt-x86_64-linux-gnu" 2>/dev/null | grep openblas-openmp | head -1 || true)
  if [ -n "$target" ]; then
    update-alternatives --set "$alt-x86_64-linux-gnu" "$target" >/dev/null 2>&1 || true
  fi
done

if [ "$build" -eq 1 ]; then
  cmake -S . -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE="$build_type"
  cmake --build "$build_dir" -j "$(nproc)"
fi
