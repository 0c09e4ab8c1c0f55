#!/usr/bin/env bash
# The main job on a bundled example: sets up and builds, makes an example set
# with a known answer from CesiumMan (30 poses of its walk, deformed by dual
# quaternion skinning, which no LBS weights reproduce exactly; every 5th pose
# held out), fits LBS weights to it, writes the fitted rig, the report, a
# heatmap of the held-out error and the report page (HTML: open it in a
# browser), and prints the summary with the page's path.
set -euo pipefail
cd "$(dirname "$0")/.."
# Only the skinfit executable: the tests and the benchmark are not needed here.
SKINFIT_TARGETS=skinfit bash scripts/setup.sh
out=${SKINFIT_DEMO_OUT:-build/demo}
rm -rf "$out/cesium_dqs"
mkdir -p "$out"
./build/skinfit synth --rig fixtures/gltf/CesiumMan.glb --clip 0 --count 30 --deform dqs --out "$out/cesium_dqs" --quiet
./build/skinfit fit "$out/cesium_dqs/manifest.json" --out "$out/cesium_fitted.glb" \
  --report "$out/cesium_report.json" --heatmap "$out/cesium_heatmap.glb" --html "$out/cesium_report.html"
