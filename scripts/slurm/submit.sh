#!/usr/bin/env bash
# Submits a job list to Slurm: a job array of `skinfit batch` tasks (C jobs
# each, at most P running at once), then `skinfit batch-report` once they
# have all ended. Prints the two job ids.
#
#   bash scripts/slurm/submit.sh JOBS.jsonl OUT_DIR [--chunk C] [--parallel P] [--cpus T] [--skinfit PATH]
#
# The report depends on the array with afterany, not afterok: a task whose
# jobs include a bad input exits 2, and afterok would then never run it. Tasks
# that exit 4 (retry: could not write, preempted, over --max-seconds) can be
# resubmitted as they are: finished jobs are skipped.
set -euo pipefail
jobs=${1:?JOBS.jsonl}
out=${2:?OUT_DIR}
shift 2
chunk=1 parallel=8 cpus=1 skinfit=skinfit
while [ $# -gt 0 ]; do
  case "$1" in
  --chunk) chunk=$2; shift 2 ;;
  --parallel) parallel=$2; shift 2 ;;
  --cpus) cpus=$2; shift 2 ;;
  --skinfit) skinfit=$2; shift 2 ;;
  *) echo "unknown option $1" >&2; exit 1 ;;
  esac
done
count=$(grep -cv -e '^[[:space:]]*$' -e '^[[:space:]]*#' "$jobs")
tasks=$(( (count + chunk - 1) / chunk ))
mkdir -p "$out/slurm"
array=$(sbatch --parsable --job-name=skinfit-batch --array="0-$((tasks - 1))%$parallel" --cpus-per-task="$cpus" \
  --output="$out/slurm/task-%a.log" \
  --wrap "'$skinfit' batch '$jobs' --out-dir '$out' --chunk $chunk")
report=$(sbatch --parsable --job-name=skinfit-report --dependency="afterany:$array" \
  --output="$out/slurm/report.log" --wrap "'$skinfit' batch-report '$out'")
echo "$array $report"
