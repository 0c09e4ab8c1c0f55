#!/usr/bin/env bash
# Installs what skinfit needs to build and test on Debian 12, as root (and
# three.js from npm into build/npm, for the HTML report), then configures and
# builds it in ./build. Safe to run again. Extra arguments go
# to cmake's configure step; SKINFIT_TARGETS (space-separated) limits the
# build to those targets (default: everything, tests and bench included).
set -euo pipefail
cd "$(dirname "$0")/.."
export DEBIAN_FRONTEND=noninteractive
packages=(cmake g++ ninja-build pkg-config
          libceres-dev libeigen3-dev libtinygltf-dev nlohmann-json3-dev libcli11-dev
          libgtest-dev libbenchmark-dev libassimp-dev)
missing=()
for p in "${packages[@]}"; do
  dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
# three.js (npm), which the HTML report inlines (CMake finds it in build/npm).
if [ ! -f build/npm/node_modules/three/build/three.module.js ]; then
  if ! command -v npm >/dev/null 2>&1; then
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends nodejs npm
  fi
  mkdir -p build/npm
  for attempt in 1 2 3; do
    npm install --prefix build/npm --no-audit --no-fund --loglevel=error three@0.187.0 && break
    echo "npm install three failed (attempt $attempt)" >&2
    sleep 5
  done
  [ -f build/npm/node_modules/three/build/three.module.js ] ||
    echo "warning: three.js not installed: skinfit is built without the HTML report (--html)" >&2
fi
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release "$@"
if [ -n "${SKINFIT_TARGETS:-}" ]; then
  # shellcheck disable=SC2086
  cmake --build build --target $SKINFIT_TARGETS
else
  cmake --build build
fi
