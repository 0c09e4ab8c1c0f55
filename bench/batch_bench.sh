#!/usr/bin/env bash
# One task fitting N small jobs in process (skinfit batch --chunk N) against N
# separate `skinfit fit` processes, on CesiumMan-size jobs (24 DQS examples).
# Run it, it is not a test:  bash bench/batch_bench.sh [N] [SKINFIT]
set -euo pipefail
n=${1:-20}
skinfit=${2:-$(cd "$(dirname "$0")/.." && pwd)/build/skinfit}
fixtures=$(cd "$(dirname "$0")/.." && pwd)/fixtures
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"
"$skinfit" synth -q --rig "$fixtures/gltf/CesiumMan.glb" --clip 0 --count 24 --deform dqs --out set
for i in $(seq 1 "$n"); do
  echo "{\"name\": \"job$i\", \"manifest\": \"set/manifest.json\", \"options\": {\"max-influences\": $((i % 4 + 1))}}"
done > jobs.jsonl
t0=$(date +%s.%N)
"$skinfit" batch -q jobs.jsonl --out-dir batch --chunk "$n" --threads 2 > /dev/null || true
t1=$(date +%s.%N)
for i in $(seq 1 "$n"); do
  "$skinfit" fit -q set/manifest.json -k $((i % 4 + 1)) --threads 2 --out "sep$i.glb" > /dev/null
done
t2=$(date +%s.%N)
python3 -c "
b, s = $t1 - $t0, $t2 - $t1
print('%d jobs: one batch task %.2f s, %d fit processes %.2f s, ratio %.3f' % ($n, b, $n, s, s / b))"
for i in $(seq 1 "$n"); do cmp -s "batch/job$i.glb" "sep$i.glb" || echo "job$i: batch and fit differ"; done
