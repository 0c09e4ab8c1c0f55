#!/usr/bin/env bash
# Sets up, builds and runs every test. The glTF-Validator and three.js (npm)
# are installed into build/npm: every glTF the tests write is validated, and
# three.js plays the fitted rigs with baked helper bones (and is inlined in
# the HTML report, which headless Chromium opens: label "browser"). Blender (Debian's
# 3.4) runs the Blender-made examples (label "blender"; `ctest -LE blender`
# in build/ runs the rest).
set -euo pipefail
cd "$(dirname "$0")/.."
export DEBIAN_FRONTEND=noninteractive
# npm for the glTF-Validator and three.js; Blender (and the numpy its Python
# needs) for the Blender-made examples (ctest label "blender").
missing=()
command -v npm >/dev/null 2>&1 || missing+=(nodejs npm)
command -v blender >/dev/null 2>&1 || missing+=(blender)
# Chromium (headless) and Firefox (on a virtual X display, Mesa's software
# OpenGL) open the HTML report (ctest label "browser").
command -v chromium >/dev/null 2>&1 || missing+=(chromium)
command -v firefox-esr >/dev/null 2>&1 || missing+=(firefox-esr)
command -v xvfb-run >/dev/null 2>&1 || missing+=(xvfb xauth)
dpkg -s libgl1-mesa-dri >/dev/null 2>&1 || missing+=(libgl1-mesa-dri)
/usr/bin/python3 -c "import numpy" >/dev/null 2>&1 || missing+=(python3-numpy)
# The Python module (pybind11) and its tests (pytest).
/usr/bin/python3 -c "import pytest" >/dev/null 2>&1 || missing+=(python3-pytest)
[ -f /usr/include/pybind11/pybind11.h ] || missing+=(pybind11-dev)
[ -f /usr/include/python3.11/Python.h ] || missing+=(python3-dev)
# A local Slurm for the batch test (label "slurm").
command -v slurmctld >/dev/null 2>&1 || missing+=(slurmctld slurmd slurm-client munge)
if [ ${#missing[@]} -gt 0 ]; then
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
validator=build/npm/node_modules/gltf-validator
if [ ! -f "$validator/index.js" ] || [ ! -d build/npm/node_modules/three ]; then
  mkdir -p build/npm
  for attempt in 1 2 3; do
    npm install --prefix build/npm --no-audit --no-fund --loglevel=error gltf-validator@2.0.0-dev.3.10 three@0.187.0 && break
    echo "npm install failed (attempt $attempt)" >&2
    sleep 5
  done
fi
[ -f "$validator/index.js" ] && [ -d build/npm/node_modules/three ] ||
  { echo "error: could not install gltf-validator and three" >&2; exit 1; }
bash scripts/setup.sh -DSKINFIT_GLTF_VALIDATOR_MODULES="$PWD/build/npm/node_modules"
cd build
ctest --output-on-failure -j2
