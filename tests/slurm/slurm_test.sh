#!/usr/bin/env bash
# The batch on a real scheduler: a local Slurm (scripts/slurm/local_cluster.sh)
# runs an array of 3 tasks over 6 jobs (one with a bad manifest, one already
# done); the report says 4 fitted, 1 skipped, 1 bad input; a resubmission
# fits nothing; the same list through --task-index in a loop writes the same
# bytes. Exit 77 (skipped) when Slurm is not installed.
#   bash tests/slurm/slurm_test.sh SKINFIT_BINARY FIXTURES_DIR WORK_DIR
set -euo pipefail
skinfit=$1 fixtures=$2 work=$3
here=$(cd "$(dirname "$0")/../.." && pwd)
# Where every tool is required (SKINFIT_REQUIRE_TOOLS=1: CI), a missing one fails.
for p in slurmctld slurmd munged sbatch; do
  command -v $p >/dev/null && continue
  if [ "${SKINFIT_REQUIRE_TOOLS:-}" = 1 ]; then echo "no $p: Slurm is required (SKINFIT_REQUIRE_TOOLS=1)"; exit 1; fi
  echo "no $p: skipped"; exit 77
done
rm -rf "$work" && mkdir -p "$work"
cluster="$work/cluster"
trap 'bash "$here/scripts/slurm/local_cluster.sh" stop "$cluster"' EXIT
eval "$(bash "$here/scripts/slurm/local_cluster.sh" start "$cluster")"
cd "$work"
for s in a b c d; do "$skinfit" synth -q --rig "$fixtures/gltf/RiggedSimple.glb" --clip 0 --count 10 --out "sets/$s"; done
echo '{"skinfit_examples": 1, "rig": "missing.glb", "examples": []}' > sets/bad.json
cat > jobs.jsonl <<JOBS
{"name": "a", "manifest": "sets/a/manifest.json", "options": {"smooth": 0}}
{"name": "b", "manifest": "sets/b/manifest.json"}
{"name": "bad", "manifest": "sets/bad.json"}
{"name": "c", "manifest": "sets/c/manifest.json", "options": {"max-influences": 2}}
{"name": "d", "manifest": "sets/d/manifest.json"}
{"name": "done", "manifest": "sets/a/manifest.json", "options": {"max-influences": 3}}
JOBS
# "done" is fitted beforehand (the same manifest and options hash the same).
grep '"done"' jobs.jsonl > done.jsonl
"$skinfit" batch -q done.jsonl --out-dir out
wait_for() {  # until the report job has written its log
  for _ in $(seq 1 300); do
    [ -z "$(squeue -h -o %i)" ] && [ -s "$1" ] && return 0
    sleep 0.2
  done
  echo "slurm jobs did not finish:"; squeue; cat out/slurm/*.log; return 1
}
read -r array report < <(bash "$here/scripts/slurm/submit.sh" jobs.jsonl out --chunk 2 --parallel 3 --skinfit "$skinfit")
wait_for out/slurm/report.log
cat out/slurm/report.log
python3 - <<'PY'
import json
s = json.load(open("out/batch_summary.json"))
assert s["jobs"] == 6, s["jobs"]
assert s["counts"] == {"fitted": 4, "skipped": 1, "bad_input": 1}, s["counts"]
PY
for f in out/a.glb out/b.glb out/c.glb out/d.glb; do cp "$f" "$f.first"; done
# A resubmission fits nothing.
rm out/slurm/report.log
read -r array report < <(bash "$here/scripts/slurm/submit.sh" jobs.jsonl out --chunk 2 --parallel 3 --skinfit "$skinfit")
wait_for out/slurm/report.log
python3 - <<'PY'
import json
s = json.load(open("out/batch_summary.json"))
assert s["counts"] == {"skipped": 5, "bad_input": 1}, s["counts"]
PY
for f in out/a.glb out/b.glb out/c.glb out/d.glb; do cmp "$f" "$f.first"; done
# Without Slurm: the same list, task by task, the same bytes.
for t in 0 1 2; do "$skinfit" batch -q jobs.jsonl --out-dir loop --chunk 2 --task-index $t || [ $? -eq 2 ]; done
for n in a b c d; do cmp out/$n.glb loop/$n.glb; done
# SIGTERM (preemption) mid-fit: no partial output, a status that the rerun redoes.
"$skinfit" synth -q --rig "$fixtures/gltf/CesiumMan.glb" --clip 0 --count 16 --deform dqs --out sets/slow
echo '{"name": "slow", "manifest": "sets/slow/manifest.json", "options": {"helpers": "auto"}}' > slow.jsonl
"$skinfit" batch -q slow.jsonl --out-dir pre --threads 1 & pid=$!
sleep 1.5
kill -TERM $pid
code=0; wait $pid || code=$?
[ $code -eq 4 ] || { echo "SIGTERM: exit $code, expected 4"; exit 1; }
grep -q '"status": "interrupted"' pre/slow.status.json
# (The job's lock file stays: the kernel released the lock with the process.)
[ ! -e pre/slow.glb ] && [ ! -e pre/slow.report.json ] && [ -z "$(ls pre | grep -v -e status.json -e '^slow.lock$')" ]
"$skinfit" batch -q slow.jsonl --out-dir pre --threads 2
grep -q '"status": "fitted"' pre/slow.status.json && [ -s pre/slow.glb ]
# Two tasks given one job at once (a resubmission while the first runs): one
# fits it, the other finds its lock held and moves on (exit 0).
"$skinfit" batch slow.jsonl --out-dir twice --threads 1 2> twice1.log & pid=$!
sleep 0.5
"$skinfit" batch slow.jsonl --out-dir twice --threads 1 2> twice2.log
wait $pid
grep -q "slow: busy" twice2.log || { echo "second task: $(cat twice2.log)"; exit 1; }
grep -q "slow: fitted" twice1.log || { echo "first task: $(cat twice1.log)"; exit 1; }
echo "slurm test: passed"
