#!/usr/bin/env bash
# The main job on a bundled example: sets up, builds, then inspects CesiumMan
# and poses it (every key time of its clip, in the three.js/Blender reference
# layout, and one time as an OBJ).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
out=${SKINFIT_DEMO_OUT:-build/demo}
mkdir -p "$out"
./build/skinfit inspect fixtures/gltf/CesiumMan.glb
./build/skinfit pose --rig fixtures/gltf/CesiumMan.glb --clip 0 --out "$out/cesium_keys.json"
./build/skinfit pose --rig fixtures/gltf/CesiumMan.glb --clip 0 --times 1.0 --out "$out/cesium_t1.obj"
./build/skinfit pose --rig fixtures/bvh/pymo_AV_8Walk_Meredith_HVHA_Rep1.bvh --frames 0:120 --out "$out/walk_joints.json"
echo "wrote $out/cesium_keys.json, $out/cesium_t1.obj and $out/walk_joints.json"
