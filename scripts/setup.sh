#!/usr/bin/env bash
# Installs what skinfit needs to build and test on Debian 12, as root, then
# configures and builds it in ./build. Safe to run again. Extra arguments go
# to cmake's configure step; SKINFIT_TARGETS (space-separated) limits the
# build to those targets (default: everything, tests and bench included).
set -euo pipefail
cd "$(dirname "$0")/.."
export DEBIAN_FRONTEND=noninteractive
packages=(cmake g++ ninja-build pkg-config
          libceres-dev libeigen3-dev libtinygltf-dev nlohmann-json3-dev libcli11-dev
          libgtest-dev libbenchmark-dev)
missing=()
for p in "${packages[@]}"; do
  dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release "$@"
if [ -n "${SKINFIT_TARGETS:-}" ]; then
  # shellcheck disable=SC2086
  cmake --build build --target $SKINFIT_TARGETS
else
  cmake --build build
fi
